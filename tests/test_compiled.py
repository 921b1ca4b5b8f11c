"""Compiled CasADi functions (armocp._compiled): same values as CasADi's virtual machine, a fallback
with a warning when the compiler fails, nothing written where the user works."""

import math
import multiprocessing
import os
import subprocess
import sys
import textwrap
import time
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


# --- libraries kept between processes (armocp._compiled.library), through simulate ---------------

def _one_mode_run():
    import armocp
    model = armocp.ArmModel(armocp.ArmParameters.paper(), (1,))
    return armocp.simulate(model, armocp.cycloidal_torque(model, 0.3, 1.0), 1.5, rtol=1e-8)


def _kept(cache):
    """The files in the cache directory but the markers of functions used without a library yet (``.used``)."""
    return [p for p in cache.iterdir() if p.suffix != ".used"]


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty cache directory and no library uses, pending compiles or failures yet in this process."""
    monkeypatch.setenv("ARMOCP_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(_compiled, "_uses", {})
    monkeypatch.setattr(_compiled, "_pending", {})
    monkeypatch.setattr(_compiled, "_failed", set())
    monkeypatch.setattr(_compiled, "_loaded", {})
    monkeypatch.setattr(_compiled, "_rebuilt", set())
    monkeypatch.setattr(_compiled, "_queue", {})
    return tmp_path / "cache"


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_a_simulation_runs_on_a_kept_library_from_its_third_use_and_another_process_finds_it(fresh_cache):
    runs = [_one_mode_run() for _ in range(_compiled.REUSE)]
    assert [r.stats["compiled"] for r in runs] == [False] * _compiled.REUSE
    assert _compiled.wait(120)
    fast = _one_mode_run()
    assert fast.stats["compiled"] is True
    assert _compiled.wait(120)                      # the energy's library, started by this fourth run
    assert {p.suffix for p in _kept(fresh_cache)} == {".so"}           # no C source or partial file left
    # the same trajectory (here to the last bit: no fused multiply-adds, the same libm)
    np.testing.assert_allclose(fast.x, runs[0].x, rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(fast.work, runs[0].work, rtol=1e-12, atol=1e-16)
    assert fast.stats["nsteps"] == runs[0].stats["nsteps"]
    code = ("import armocp, json; m = armocp.ArmModel(armocp.ArmParameters.paper(), (1,)); "
            "print(json.dumps(armocp.simulate(m, armocp.cycloidal_torque(m, 0.3, 1.0), 1.5).stats['compiled']))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=dict(os.environ))
    assert out.stdout.strip() == "true"


def test_under_a_piecewise_torque_the_one_mode_run_is_the_same_to_the_last_bit_compiled_or_not(fresh_cache):
    """The interpreted run uses the library's own Jacobian: the integrator's would order some sums otherwise."""
    import armocp
    from armocp.inputs import PiecewiseQuadraticTorque
    model = armocp.ArmModel(armocp.ArmParameters.paper(), (1,))
    torque = PiecewiseQuadraticTorque(np.linspace(0.0, 1.0, 13), 0.0, 0.0, 40.0 * np.sin(np.arange(12.0)))

    def run():
        return armocp.simulate(model, torque, 1.5, rtol=1e-10, atol=1e-12)

    runs = [run() for _ in range(_compiled.REUSE)]
    assert _compiled.wait(120)
    fast = run()
    assert fast.stats["compiled"] is True and not runs[0].stats["compiled"]
    np.testing.assert_array_equal(fast.x, runs[0].x)
    np.testing.assert_array_equal(fast.work, runs[0].work)
    assert fast.stats["rhs_evaluations"] == runs[0].stats["rhs_evaluations"]
    assert fast.stats["jacobian_evaluations"] == runs[0].stats["jacobian_evaluations"]


def test_with_compiling_turned_off_a_simulation_stays_interpreted_and_writes_nothing(fresh_cache, monkeypatch):
    monkeypatch.setenv("ARMOCP_JIT", "0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        runs = [_one_mode_run() for _ in range(_compiled.REUSE + 1)]
    assert not any(r.stats["compiled"] for r in runs)
    assert not fresh_cache.exists()


def test_a_failing_compiler_leaves_the_simulation_interpreted_with_one_warning(fresh_cache, monkeypatch):
    monkeypatch.setattr(_compiled, "_broken", set())
    monkeypatch.setenv("CC", "false")                     # exists, always fails
    if compiler() is None:
        pytest.skip("no `false` command on the PATH")
    reference = [_one_mode_run() for _ in range(_compiled.REUSE)][0]
    assert _compiled.wait(60)
    with pytest.warns(RuntimeWarning, match="compiling a simulation's right-hand side failed.*virtual machine"):
        run = _one_mode_run()
    assert run.stats["compiled"] is False
    np.testing.assert_array_equal(run.x, reference.x)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                    # not tried again in this process
        assert _one_mode_run().stats["compiled"] is False
    assert not fresh_cache.exists() or not _kept(fresh_cache)


_NEXT_RUN = ("import armocp, json; m = armocp.ArmModel(armocp.ArmParameters.paper(), (1,)); "
             "print(json.dumps(armocp.simulate(m, armocp.cycloidal_torque(m, 0.3, 1.0), 1.5, rtol=1e-8).stats['compiled']))")


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_a_damaged_library_is_removed_rebuilt_and_reported_once(fresh_cache):
    reference = [_one_mode_run() for _ in range(_compiled.REUSE)][0]
    assert _compiled.wait(120)
    (library,) = _kept(fresh_cache)
    library.write_bytes(b"not a shared library")                 # overwritten with garbage
    with pytest.warns(RuntimeWarning, match=r"the kept library .*armocp_rhs_.*\.so does not load \(.*\): removed "
                      "and compiled again in the background") as said:
        run = _one_mode_run()
    assert len([w for w in said if "does not load" in str(w.message)]) == 1
    assert run.stats["compiled"] is False                         # this run interpreted, and right
    np.testing.assert_array_equal(run.x, reference.x)
    assert _compiled.wait(120)                                    # the rebuild, started by that run
    assert library.exists() and library.read_bytes()[:4] == b"\x7fELF"
    with warnings.catch_warnings():
        warnings.simplefilter("error")                            # said once: not again in this process
        fast = _one_mode_run()
    assert fast.stats["compiled"] is True
    np.testing.assert_allclose(fast.x, reference.x, rtol=1e-12, atol=1e-16)
    assert _compiled.wait(120)
    # nor in the next run: a new process loads the rebuilt library, and says nothing
    out = subprocess.run([sys.executable, "-W", "error", "-c", _NEXT_RUN], capture_output=True, text=True, check=True,
                         env=dict(os.environ))
    assert out.stdout.strip() == "true" and out.stderr == ""


def test_a_library_that_does_not_load_after_its_rebuild_stays_interpreted_with_one_more_warning(
        fresh_cache, tmp_path, monkeypatch):
    """A compiler whose output never loads: one rebuild, then the interpreter for the rest of the process."""
    junk = tmp_path / "junk-cc"                                   # "compiles" by writing garbage to its -o
    junk.write_text('#!/bin/sh\nout=\nwhile [ $# -gt 0 ]; do [ "$1" = -o ] && out=$2; shift; done\n'
                    '[ -n "$out" ] || exit 1\nprintf garbage > "$out"\n')
    junk.chmod(0o755)
    monkeypatch.setattr(_compiled, "_broken", set())
    monkeypatch.setenv("CC", str(junk))
    if compiler() is None or not _compiled.shutil.which("sh"):
        pytest.skip("no shell on this machine")
    x = ca.SX.sym("x", 2)
    f = ca.Function("armocp_test_junk", [x], [ca.sin(x) * x[0]])
    assert [_compiled.library(f) for _ in range(_compiled.REUSE)] == [None] * _compiled.REUSE
    assert _compiled.wait(60)
    (library,) = fresh_cache.glob("armocp_test_junk_*.so")
    with pytest.warns(RuntimeWarning, match="does not load .*compiled again in the background"):
        assert _compiled.library(f) is None
    assert _compiled.wait(60) and library.exists()                # compiled again, into garbage again
    with pytest.warns(RuntimeWarning, match="compiled again, .* does not load either: .*virtual machine"):
        assert _compiled.library(f) is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")                            # and no more compiling, nor warnings
        assert _compiled.library(f) is None
    assert _compiled._pending == {} and not list(fresh_cache.glob("armocp_test_junk_*"))


def _wait_for(path, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not path.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    return path.exists()


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_a_function_used_once_in_each_of_two_processes_is_compiled_when_the_second_exits(fresh_cache, monkeypatch):
    """A baseline replayed once per run gets its library from the third run on, compiled after the second."""
    x = ca.SX.sym("x", 2)
    f = ca.Function("armocp_test_twice", [x], [ca.sin(x) * x[0]])
    assert _compiled.library(f) is None                          # the first process: marked as used
    (used,) = fresh_cache.glob("armocp_test_twice_*.used")
    monkeypatch.setattr(_compiled, "_uses", {})                  # the second process
    assert _compiled.library(f) is None and len(_compiled._queue) == 1
    assert not list(fresh_cache.glob("*.c"))                     # nothing compiled while it runs
    _compiled._compile_queued(os.getpid())                       # at its exit
    assert _compiled._queue == {} and not used.exists()
    library = used.with_suffix(".so")
    assert _wait_for(library)
    monkeypatch.setattr(_compiled, "_uses", {})                  # the third process
    g = _compiled.library(f)
    assert g is not None
    np.testing.assert_allclose(np.array(g([0.3, -1.2])), np.array(f([0.3, -1.2])), rtol=1e-15)
    assert {p.suffix for p in fresh_cache.iterdir()} == {".so"}


@pytest.mark.skipif(not HAVE_COMPILER or "fork" not in multiprocessing.get_all_start_methods(),
                    reason="no C compiler or no fork on this machine")
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")     # Python 3.12+
def test_a_forked_child_compiles_what_it_queued_when_it_leaves_and_leaves_its_parents_queue_to_it(fresh_cache,
                                                                                                 monkeypatch):
    """The OCP task's replays' child (tasks.ocp._serve): after _compiled.forked, the parent's queue is not the
    child's, and what the child queued is compiled when it leaves through multiprocessing (which skips atexit)."""
    x = ca.SX.sym("x", 2)
    parents = ca.Function("armocp_test_parents", [x], [ca.sin(x) * x[1]])
    childs = ca.Function("armocp_test_childs", [x], [ca.cos(x) * x[0]])
    assert _compiled.library(parents) is None and _compiled.library(childs) is None     # an earlier process's uses
    monkeypatch.setattr(_compiled, "_uses", {})                                          # this process
    assert _compiled.library(parents) is None and len(_compiled._queue) == 1

    def child():
        _compiled.forked()
        assert _compiled._queue == {}
        assert _compiled.library(childs) is None and len(_compiled._queue) == 1

    (used,) = fresh_cache.glob("armocp_test_childs_*.used")
    run = multiprocessing.get_context("fork").Process(target=child)
    run.start()
    run.join(120)
    assert run.exitcode == 0
    assert _wait_for(used.with_suffix(".so"))
    assert not list(fresh_cache.glob("armocp_test_parents_*.so")) and len(_compiled._queue) == 1   # still this one's


def test_a_killed_compiles_source_is_removed_and_the_function_compiled_again(fresh_cache):
    """A source older than STALE_SOURCE (its compile was killed: no library, no failure marker) stands for a compile
    no longer: running_compiles drops it and its log, and the function is marked used again as if it were new; a
    fresh source still stands for a running compile."""
    x = ca.SX.sym("x", 2)
    f = ca.Function("armocp_test_killed", [x], [ca.cos(x) * x[1]])
    assert _compiled.library(f) is None
    (used,) = fresh_cache.glob("armocp_test_killed_*.used")
    used.unlink()                                                # as before its first use
    stem = used.with_suffix("").name
    src, log = fresh_cache / f"{stem}_4242.c", fresh_cache / f"{stem}_4242.failed.log"
    src.write_text("/* a compile that never ended */")
    log.write_text("")
    assert _compiled.running_compiles(fresh_cache) == [src]      # fresh: a compile in progress
    assert _compiled._used_before(used.with_suffix(".so")) is False and not used.exists()
    old = time.time() - _compiled.STALE_SOURCE - 60
    os.utime(src, (old, old))
    assert _compiled.running_compiles(fresh_cache) == []
    assert not src.exists() and not log.exists()
    assert _compiled._used_before(used.with_suffix(".so")) is False and used.exists()   # marked used: compiled later


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_the_queued_compile_starts_when_the_process_exits(fresh_cache):
    code = ("import casadi as ca; from armocp import _compiled; x = ca.SX.sym('x'); "
            "print(_compiled.library(ca.Function('armocp_test_exit', [x], [ca.cos(x) * x])) is None)")
    env = dict(os.environ, ARMOCP_CACHE_DIR=str(fresh_cache))
    for _ in range(2):                                           # two processes use it once each
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
        assert out.stdout.strip() == "True"
    deadline = time.monotonic() + 120
    while not list(fresh_cache.glob("armocp_test_exit_*.so")) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(list(fresh_cache.glob("armocp_test_exit_*.so"))) == 1


def test_a_cache_directory_that_cannot_be_made_gives_one_warning_for_every_model(fresh_cache, monkeypatch):
    import armocp
    blocker = fresh_cache.parent / "a_file"
    blocker.write_text("")
    monkeypatch.setenv("ARMOCP_CACHE_DIR", str(blocker / "cache"))         # below a file: mkdir fails
    if compiler() is None:
        pytest.skip("no C compiler on this machine")
    with pytest.warns(RuntimeWarning, match="cannot use the cache directory"):
        for _ in range(_compiled.REUSE):
            assert _one_mode_run().stats["compiled"] is False
    other = armocp.ArmModel(armocp.ArmParameters.paper(setting_angle=0.4), (1,))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(_compiled.REUSE):
            assert armocp.simulate(other, 1.0, 0.5).stats["compiled"] is False


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_the_node_form_value_under_the_rest_jacobian_runs_on_a_kept_library_with_the_same_trajectory(fresh_cache):
    """The MX node form: its dense products generated as column updates (DENSE_PRODUCT), same sums."""
    import armocp
    model = armocp.ArmModel(armocp.ArmParameters.paper(), (1, 2, 3))
    torque = armocp.cycloidal_torque(model, 0.3, 1.0)

    def run():
        return armocp.simulate(model, torque, 1.5, rtol=1e-8)

    runs = [run() for _ in range(_compiled.REUSE)]
    assert runs[0].stats["jacobian"] == "rest" and not any(r.stats["compiled"] for r in runs)
    assert _compiled.wait(120)
    fast = run()
    assert fast.stats["compiled"] is True
    np.testing.assert_allclose(fast.x, runs[0].x, rtol=1e-12, atol=1e-16)
    assert fast.stats["nsteps"] == runs[0].stats["nsteps"]
    assert _compiled.wait(120)                      # the energy's library, started by the fourth run
    assert sorted(p.name.split("_")[0] for p in _kept(fresh_cache)) == ["armocp", "energy"]
    assert {p.suffix for p in _kept(fresh_cache)} == {".so"}
    exact = armocp.simulate(model, torque, 1.5, rtol=1e-8, jacobian="exact")      # not this path: interpreted
    assert exact.stats["compiled"] is False


def test_under_a_python_torque_the_node_form_runs_on_a_kept_library_of_the_model_alone(fresh_cache, monkeypatch):
    """A Python torque cannot be compiled: the library holds model.ode, and the torque is called back."""
    import armocp
    model = armocp.ArmModel(armocp.ArmParameters.paper(), (1, 2))
    torque = armocp.CallableTorque(lambda t: 0.5 * math.sin(2.0 * math.pi * t) if t < 1.0 else 0.0, breakpoints=[1.0])

    def run():
        return armocp.simulate(model, torque, 1.5, rtol=1e-8)

    runs = [run() for _ in range(_compiled.REUSE)]
    assert _compiled.wait(120)
    fast = run()
    assert fast.stats["compiled"] is True and not runs[0].stats["compiled"]
    np.testing.assert_allclose(fast.x, runs[0].x, rtol=1e-12, atol=1e-16)
    assert fast.stats["nsteps"] == runs[0].stats["nsteps"]
    assert _compiled.wait(120)
    assert sorted(p.name.split("_")[0] for p in _kept(fresh_cache)) == ["energy", "ode"]
    # the model's library serves any other torque from its first use, until that torque has its own
    cycloid = armocp.cycloidal_torque(model, 0.3, 1.0)
    first = armocp.simulate(model, cycloid, 1.5, rtol=1e-8)
    assert first.stats["compiled"] is True
    monkeypatch.setenv("ARMOCP_JIT", "0")
    interpreted = armocp.simulate(model, cycloid, 1.5, rtol=1e-8)
    assert interpreted.stats["compiled"] is False
    np.testing.assert_allclose(first.x, interpreted.x, rtol=1e-12, atol=1e-16)


def test_the_dense_product_rewrite_matches_what_casadi_generates():
    """If CasADi's generated text changes, the rewrite would silently not apply: this says so."""
    x, y = ca.MX.sym("x", 4, 3), ca.MX.sym("y", 3, 2)
    gen = ca.CodeGenerator("armocp_test_dense.c", {"with_header": False})
    gen.add(ca.Function("f", [x, y], [ca.mtimes(x, y)]))
    assert _compiled.DENSE_PRODUCT[0] in gen.dump()


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_one_compile_runs_at_a_time_and_the_next_starts_at_a_later_use(fresh_cache):
    import armocp
    models = [armocp.ArmModel(armocp.ArmParameters.paper(setting_angle=a), (1,)) for a in (0.1, 0.2)]
    for model in models:
        for _ in range(_compiled.REUSE):
            armocp.simulate(model, 1.0, 0.2)
    assert len(_compiled._pending) == 1                  # the second waits for the first
    assert _compiled.wait(120)
    armocp.simulate(models[1], 1.0, 0.2)                  # the slot is free: its compile starts now
    assert len(_compiled._pending) == 2
    assert _compiled.wait(120)
    assert all(armocp.simulate(m, 1.0, 0.2).stats["compiled"] for m in models)
    assert _compiled.wait(120)                            # and the energies' libraries after them
    assert {p.suffix for p in _kept(fresh_cache)} == {".so"}
    assert len(list(fresh_cache.glob("armocp_rhs_*.so"))) == 2


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_libraries_are_compiled_for_this_processor_where_the_compiler_can_and_without_where_it_cannot(
        fresh_cache, tmp_path, monkeypatch):
    cc = compiler()
    assert _compiled._flags(cc)[:len(_compiled.FLAGS)] == _compiled.FLAGS
    if _compiled._target(cc):                            # gcc and clang say what -march=native means
        assert _compiled._flags(cc) == _compiled.FLAGS + _compiled.NATIVE
    # a compiler that refuses -march=native (an old or a cross compiler): the plain flags, still compiled
    picky = tmp_path / "picky-cc"
    picky.write_text('#!/bin/sh\nfor a in "$@"; do [ "$a" = -march=native ] && exit 1; done\n'
                     f'exec {cc} "$@"\n')
    picky.chmod(0o755)
    monkeypatch.setenv("CC", str(picky))
    assert _compiled._target(str(picky)) == "" and _compiled._flags(str(picky)) == _compiled.FLAGS
    reference = [_one_mode_run() for _ in range(_compiled.REUSE)][0]
    assert _compiled.wait(120)
    fast = _one_mode_run()
    assert fast.stats["compiled"] is True
    np.testing.assert_allclose(fast.x, reference.x, rtol=1e-12, atol=1e-16)


@pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler on this machine")
def test_the_cache_keeps_the_most_recently_used_libraries(fresh_cache, monkeypatch):
    monkeypatch.setattr(_compiled, "MAX_LIBRARIES", 3)
    fresh_cache.mkdir(parents=True)
    for k in range(4):                                    # four old libraries, the oldest first
        old = fresh_cache / f"armocp_rhs_old{k}.so"
        old.write_bytes(b"")
        os.utime(old, (1_000_000 + k, 1_000_000 + k))
    runs = [_one_mode_run() for _ in range(_compiled.REUSE)]
    assert _compiled.wait(120)
    assert _one_mode_run().stats["compiled"] and runs
    assert _compiled.wait(120)                            # the energy's library, started by that run
    names = sorted(p.name for p in _kept(fresh_cache))
    assert len(names) == 3 and "armocp_rhs_old3.so" in names and "armocp_rhs_old0.so" not in names
