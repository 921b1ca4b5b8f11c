"""Compiled CasADi functions (armocp._compiled): same values as CasADi's virtual machine, a fallback
with a warning when the compiler fails, nothing written where the user works."""

import os
import subprocess
import sys
import textwrap
import warnings

import casadi as ca
import numpy as np
import pytest

from armocp import _compiled
from armocp._compiled import compiled, compiler

HAVE_COMPILER = compiler() is not None


def _expression():
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p")
    return [x, p], [ca.vertcat(ca.sin(x[0]) * x[1] + p * x[2] ** 3, ca.exp(-x[2]) * ca.cosh(x[0]) - p)]


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_compiled_function_gives_the_interpreted_values_and_leaves_the_working_directory_alone(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    inputs, outputs = _expression()
    f, ok = compiled("armocp_test_f", inputs, outputs)
    vm = ca.Function("vm", inputs, outputs)
    assert ok
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, p = rng.normal(size=3), float(rng.normal())
        np.testing.assert_allclose(np.array(f(x, p)), np.array(vm(x, p)), rtol=1e-14, atol=1e-15)
    # its derivatives are CasADi's (interpreted), and right
    J, Jvm = (ca.Function("J", inputs, [ca.jacobian(g(*inputs), inputs[0])]) for g in (f, vm))
    np.testing.assert_allclose(np.array(J([0.3, -1.2, 0.7], 0.4)), np.array(Jvm([0.3, -1.2, 0.7], 0.4)), rtol=1e-13)
    assert os.listdir(tmp_path) == []


def test_turned_off_by_the_environment_it_is_the_interpreted_function_without_a_warning(monkeypatch):
    monkeypatch.setenv("ARMOCP_JIT", "0")
    assert compiler() is None
    inputs, outputs = _expression()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f, ok = compiled("armocp_test_off", inputs, outputs)
    assert not ok
    assert float(f([0.0, 1.0, 0.0], 2.0)[1]) == pytest.approx(-1.0)


def test_a_compiler_that_fails_falls_back_with_a_warning_that_says_so(monkeypatch):
    monkeypatch.setattr(_compiled, "_broken", set())
    monkeypatch.setenv("CC", "false")                     # a command that exists and always fails
    if compiler() is None:
        pytest.skip("no `false` command on the PATH")
    inputs, outputs = _expression()
    with pytest.warns(RuntimeWarning, match="compiling 'armocp_test_broken' with 'false' failed.*virtual machine"):
        f, ok = compiled("armocp_test_broken", inputs, outputs)
    assert not ok
    assert float(f([0.0, 1.0, 0.0], 2.0)[1]) == pytest.approx(-1.0)
    assert compiler() is None                             # not tried again in this process
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert compiled("armocp_test_again", inputs, outputs)[1] is False


def test_a_function_too_large_to_pay_for_its_compiling_stays_interpreted():
    x = ca.SX.sym("x")
    y = x
    for k in range(_compiled.MAX_INSTRUCTIONS):
        y = ca.sin(y) + k
    f, ok = compiled("armocp_test_large", [x], [y])
    assert not ok and f.n_instructions() > _compiled.MAX_INSTRUCTIONS


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_worker_processes_that_compiled_leave_no_directory_behind(tmp_path):
    """A process pool's workers leave by os._exit (no atexit): their directories go all the same."""
    script = tmp_path / "pool.py"
    script.write_text(textwrap.dedent("""
        import concurrent.futures as cf, multiprocessing as mp, sys
        import casadi as ca
        def work(k):
            from armocp._compiled import compiled, _directory
            x = ca.SX.sym("x")
            return compiled(f"armocp_test_w{k}", [x], [ca.sin(x) * k])[1], _directory()
        if __name__ == "__main__":
            with cf.ProcessPoolExecutor(2, mp_context=mp.get_context(sys.argv[1])) as ex:
                print("\\n".join(d for ok, d in ex.map(work, range(4)) if ok))
    """))
    for method in ("fork", "spawn"):
        out = subprocess.run([sys.executable, str(script), method], capture_output=True, text=True, check=True,
                             env=dict(os.environ, TMPDIR=str(tmp_path)))
        used = set(out.stdout.split())
        assert used and all(d.startswith(str(tmp_path)) for d in used)
        assert not any(os.path.exists(d) for d in used), method
