"""Parameter sweeps: same table in-process, in a process pool and on Dask; errors, CSV, order, validation.

The functions a process pool or Dask runs are defined at module level: the workers (started with
"spawn") import this module by name, as pytest did (tests/ is on sys.path, rootdir import).
"""

import concurrent.futures as cf
import logging
import math
import multiprocessing
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from armocp import ArmModel, ArmParameters, campbell, cantilever_root
from armocp.sweeps import SweepResult, sweep

# 50 cases: setting angle Psi [rad] x hub speed [rad/s]
PHYSICS_GRID = {"psi": list(np.linspace(0.0, math.pi / 2, 10)), "hub_speed": [0.0, 2.5, 5.0, 10.0, 15.0]}


def free_hub_frequencies(psi, hub_speed):
    """First linearised frequencies [rad/s] of the paper's arm (one mode, compliant base), free hub."""
    model = ArmModel(ArmParameters.paper(setting_angle=psi), modes=(1,))
    res = campbell(model, [hub_speed], hub="free")
    w, g = res.frequencies[0], res.growth[0]
    return {"omega_arm": w[0], "omega_base_1": w[1], "omega_base_2": w[2], "max_growth": g.max(),
            "stable": g.max() < 1e-8}


def clamped_frequency(mode, setting_angle):
    """omega_n = beta p_n^2 [rad/s] of the clamped arm at rest (independent of the setting angle)."""
    return {"omega": ArmParameters.paper(setting_angle=setting_angle).beta * cantilever_root(mode) ** 2,
            "mode_label": f"mode {mode}"}


class ArmError(RuntimeError):
    pass


def fragile(x):
    """Fails for x == 0 (builtin error), x < 0 (an error class of this module) and x == 99 (bad return)."""
    if x < 0:
        raise ArmError(f"negative x={x}")
    if x == 99:
        return [1.0, 2.0]
    return {"inverse": 1.0 / x, "even": x % 2 == 0}


def sleepy(i, n):
    """Finishes in the reverse order of i (the last case first)."""
    time.sleep(0.02 * (n - i))
    return {"square": i * i}


def bits(result):
    """Rows with each float as its exact hex (nan, -0.0 included) and each cell's type: equality is bitwise."""
    return [tuple((type(c).__name__, c.hex() if isinstance(c, float) else c) for c in row) for row in result.rows]


# --------------------------------------------------------------------------- acceptance: three executors agree
@pytest.fixture(scope="module")
def in_process():
    return sweep(free_hub_frequencies, PHYSICS_GRID, executor="serial", progress=False)


def test_in_process_sweep_is_physical(in_process):
    assert in_process.n_cases == 50 and in_process.success
    assert in_process.columns == ("psi", "hub_speed", "error", "omega_arm", "omega_base_1", "omega_base_2", "max_growth",
                                  "stable")
    w = in_process.column("omega_arm").reshape(10, 5)   # (psi, hub_speed)
    beta = ArmParameters.paper().beta
    assert w[0, 0] == pytest.approx(20.6105, abs=1e-4)   # in-plane at rest: the free-hub coupled mode (docs/guide/model.md)
    assert w[-1, 0] == pytest.approx(beta * cantilever_root(1) ** 2, rel=1e-10)   # flapwise at rest: the clamped arm
    assert np.all(np.diff(w[-1]) > 0)                    # flapwise: centrifugal stiffening
    assert np.all(in_process.column("omega_base_1") > 600)  # base modes near 670-735 rad/s
    assert in_process.column("stable").dtype == bool and in_process.column("stable").all()


def test_fifty_cases_identical_in_process_and_in_a_process_pool(in_process):
    pooled = sweep(free_hub_frequencies, PHYSICS_GRID, max_workers=2, progress=False)
    assert pooled.executor == "ProcessPoolExecutor(spawn, 2 workers)"
    assert bits(pooled) == bits(in_process)
    assert pooled == in_process and pooled.cases == in_process.cases


@pytest.mark.slow          # 12-13 s on 2 cores
def test_fifty_cases_identical_on_a_local_dask_cluster(in_process):
    distributed = pytest.importorskip("distributed")
    with (distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.CRITICAL) as cluster,
          distributed.Client(cluster) as client):
        on_dask = sweep(free_hub_frequencies, PHYSICS_GRID, executor=client, progress=False)
        failures = sweep(fragile, {"x": [2, 0, -1, 99]}, executor=client, progress=False)
        with pytest.raises(ArmError, match="negative x=-1") as info:
            sweep(fragile, {"x": [2, -1]}, executor=client, progress=False, errors="raise")
    assert on_dask.executor == "distributed.Client"
    assert bits(on_dask) == bits(in_process)
    assert on_dask == in_process
    # failures inside the worker processes come back as rows (or, with errors="raise", as the exception)
    assert failures == sweep(fragile, {"x": [2, 0, -1, 99]}, executor="serial", progress=False)
    assert failures.n_failed == 3 and failures.rows[2][1] == "test_sweep.ArmError: negative x=-1"
    assert "in sweep case 1 of 2 (distributed.Client): {'x': -1}" in info.value.__notes__


def test_thread_pool_gives_the_in_process_table():
    grid = {"mode": [1, 2, 3, 4], "setting_angle": [0.0, 0.5, 1.5]}
    serial = sweep(clamped_frequency, grid, executor="serial", progress=False)
    with cf.ThreadPoolExecutor(max_workers=3) as pool:
        threaded = sweep(clamped_frequency, grid, executor=pool, progress=False)
        assert not pool._shutdown                      # a given executor is left running
    assert threaded.executor == "ThreadPoolExecutor"
    assert bits(threaded) == bits(serial)
    beta = ArmParameters.paper().beta
    np.testing.assert_array_equal(serial.column("omega"), np.repeat([beta * cantilever_root(n) ** 2 for n in (1, 2, 3, 4)], 3))
    assert serial.column("mode_label")[3] == "mode 2"


# --------------------------------------------------------------------------- order
def test_cartesian_product_order_is_nested_loops_last_key_fastest():
    res = sweep(lambda a, b: {"ab": f"{a}{b}"}, {"a": [1, 2], "b": ["x", "y", "z"]}, executor="serial", progress=False)
    assert res.parameters == ("a", "b")
    assert res.column("ab").tolist() == ["1x", "1y", "1z", "2x", "2y", "2z"]
    assert [c["a"] for c in res.cases] == [1, 1, 1, 2, 2, 2]


def test_rows_come_back_in_grid_order_whatever_order_the_cases_finish_in():
    n = 8
    finished = []
    with cf.ThreadPoolExecutor(max_workers=n) as pool:
        def record(i, n):
            out = sleepy(i, n)
            finished.append(i)
            return out
        res = sweep(record, [{"i": i, "n": n} for i in range(n)], executor=pool, progress=False)
    assert finished != sorted(finished)              # they did finish out of order
    assert res.column("i").tolist() == list(range(n))
    assert res.column("square").tolist() == [i * i for i in range(n)]


def test_explicit_cases_keep_their_order_and_non_scalar_parameters_show_as_repr():
    cases = [{"modes": (1, 2), "k": 3}, {"k": 1, "modes": (1,)}]   # key order of the first case
    res = sweep(lambda modes, k: len(modes) * k, cases, executor="serial", progress=False)
    assert res.columns == ("modes", "k", "error", "value")
    assert res.rows == (("(1, 2)", 3, "", 6), ("(1,)", 1, "", 1))
    assert res.cases[1] == {"modes": (1,), "k": 1}


# --------------------------------------------------------------------------- failures
def test_a_failing_case_records_its_error_and_nan_results_and_the_sweep_goes_on():
    res = sweep(fragile, {"x": [2, 0, -1, 99, 4]}, executor="serial", progress=False)
    assert res.n_failed == 3 and not res.success
    err = res.column("error")
    assert err[0] == "" and err[4] == ""
    assert err[1].startswith("ZeroDivisionError: ")
    assert err[2] == "test_sweep.ArmError: negative x=-1"
    assert err[3].startswith("InvalidType: function returned list [1.0, 2.0]; return a mapping of scalar results")
    assert res.failed.tolist() == [False, True, True, True, False]
    inv = res.column("inverse")
    assert inv.dtype == np.float64 and inv[0] == 0.5 and inv[4] == 0.25 and np.isnan(inv[1:4]).all()
    assert res.column("even").dtype == object        # bools with nan where a case failed
    assert res.message.startswith("5 cases, 3 failed (first: case 1 {'x': 0}: ZeroDivisionError: ")


def test_errors_raise_reraises_the_first_failure_with_the_case():
    with pytest.raises(ZeroDivisionError) as info:
        sweep(fragile, {"x": [1, 0, 2]}, executor="serial", progress=False, errors="raise")
    assert info.value.__notes__ == ["in sweep case 1 of 3 (serial): {'x': 0}"]


@pytest.mark.parametrize(("returned", "message"), [
    ({"x": 1.0}, "result named 'x', which is the name of a parameter"),
    ({"error": 1.0}, "result named 'error', which is reserved"),
    ({"y": [1.0, 2.0]}, "result 'y': .* is not a float, int, str or bool"),
    ({"y": 1 + 2j}, "result 'y': .* is not a float, int, str or bool"),
    ({1: 1.0}, "result names must be non-empty strings"),
    (np.array([1.0, 2.0]), "function returned ndarray"),
])
def test_bad_results_are_errors_of_their_case(returned, message):
    with pytest.raises((TypeError, ValueError), match=message):
        sweep(lambda x: returned, {"x": [1.0]}, executor="serial", progress=False, errors="raise")
    res = sweep(lambda x: returned, {"x": [1.0]}, executor="serial", progress=False)
    assert res.n_failed == 1


def test_numpy_scalars_become_python_scalars_and_a_number_becomes_value():
    res = sweep(lambda x: {"f": np.float64(x) / 3, "i": np.int32(7), "b": np.bool_(True), "s": np.str_("a"), "z": np.array(2.5)},
                {"x": np.array([1.0, 2.0])}, executor="serial", progress=False)
    assert [type(c) for c in res.rows[0]] == [float, str, float, int, bool, str, float]
    assert res.rows[1][2] == 2.0 / 3
    single = sweep(lambda x: np.float32(x), [{"x": 0.1}], executor="serial", progress=False)
    assert single.rows == ((0.1, "", float(np.float32(0.1))),)


def test_a_result_missing_from_some_cases_is_nan():
    res = sweep(lambda k: {"a": 1} if k else {"b": 2.0}, {"k": [True, False]}, executor="serial", progress=False)
    assert res.outputs == ("a", "b")
    assert bits(res) == [(("bool", True), ("str", ""), ("int", 1), ("float", math.nan.hex())),
                         (("bool", False), ("str", ""), ("float", math.nan.hex()), ("float", (2.0).hex()))]


# --------------------------------------------------------------------------- CSV
TRICKY = [0.1, 1 / 3, 2**0.5, 1e-300, 5e-324, 1.7976931348623157e308, -0.0, math.inf, -math.inf, 1e16, 123456789.0]


def test_csv_round_trip_is_exact(tmp_path):
    cases = [{"k": i, "x": x} for i, x in enumerate(TRICKY)]
    res = sweep(lambda k, x: {"y": x * 3.0, "n": 2**62 + k, "ok": k % 2 == 0, "note": f'say "{k}", then\nstop'},
                cases + [{"k": -1, "x": math.nan}], executor="serial", progress=False)
    back = SweepResult.from_csv(res.to_csv(tmp_path / "sweep.csv"))
    assert bits(back) == bits(res)
    assert back.parameters == ("k", "x") and back.outputs == ("y", "n", "ok", "note") and back.n_failed == 0
    assert (tmp_path / "sweep.csv").read_text().splitlines()[:2] == ["k,x,error,y,n,ok,note", "0,0.1,,0.30000000000000004,"
                                                                      "4611686018427387904,True,\"say \"\"0\"\", then"]


def test_csv_round_trip_of_failures(tmp_path):
    res = sweep(fragile, {"x": [2, 0, -1]}, executor="serial", progress=False)
    back = SweepResult.from_csv(res.to_csv(tmp_path / "f.csv"))
    assert bits(back) == bits(res) and back.n_failed == 2 and back == SweepResult.from_csv(tmp_path / "f.csv")


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True) | st.integers() | st.booleans(), min_size=1, max_size=10))
def test_csv_round_trip_of_any_numbers(tmp_path_factory, values):
    res = SweepResult(parameters=("i",), outputs=("v",), rows=tuple((i, "", v) for i, v in enumerate(values)), n_failed=0)
    back = SweepResult.from_csv(res.to_csv(tmp_path_factory.mktemp("csv") / "t.csv"))
    assert bits(back) == bits(res)


def test_from_csv_rejects_a_file_without_the_error_column(tmp_path):
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match=r"needs exactly one 'error' column"):
        SweepResult.from_csv(tmp_path / "x.csv")


# --------------------------------------------------------------------------- progress
def test_progress_bar_goes_to_stderr_and_nothing_is_written_without_it(capsys):
    sweep(clamped_frequency, {"mode": [1, 2], "setting_angle": [0.0]}, executor="serial", progress=False)
    assert capsys.readouterr() == ("", "")
    sweep(clamped_frequency, {"mode": [1, 2], "setting_angle": [0.0]}, executor="serial")
    out, err = capsys.readouterr()
    assert out == "" and "sweep" in err and "2/2" in err
    with pytest.raises(ValueError):                   # a bad argument is reported before any bar is drawn
        sweep(clamped_frequency, {"mode": [1], "setting_angle": [0.0]}, executor="threads")
    assert capsys.readouterr() == ("", "")


# --------------------------------------------------------------------------- validation
def _local():
    def f(x):
        return x
    return f


class Unpicklable:
    def __reduce__(self):
        raise TypeError("no pickling")


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    (dict(function=3, grid={"x": [1]}), TypeError, "function must be callable; got int"),
    (dict(grid={}), ValueError, "grid is empty"),
    (dict(grid=[]), ValueError, "grid is an empty sequence of cases"),
    (dict(grid="x"), TypeError, "grid must be a mapping .* got str"),
    (dict(grid=5), TypeError, "grid must be a mapping .* got int"),
    (dict(grid={"x": "abc"}), TypeError, r"grid\['x'\] = 'abc' is a string, not a sequence of values; write \['abc'\]"),
    (dict(grid={"x": 1.5}), TypeError, r"grid\['x'\] = 1.5 \(float\) is not a sequence of values; to run one value write"),
    (dict(grid={"x": {1, 2}}), TypeError, r"\(set\) is not a sequence of values \(a set has no order"),
    (dict(grid={"x": (v for v in [1])}), TypeError, r"\(generator\) is not a sequence of values; use list"),
    (dict(grid={"x": []}), ValueError, r"grid\['x'\] has no values"),
    (dict(grid={"x": np.ones((2, 2))}), TypeError, r"array of shape \(2, 2\)"),
    (dict(grid=[{"x": 1}, 2]), TypeError, r"grid\[1\] is int 2; each case must be a mapping"),
    (dict(grid=[{"x": 1}, {"y": 1}]), ValueError, r"grid\[1\] has the parameters \['y'\], grid\[0\] has \['x'\] \(missing"),
    (dict(grid={"error": [1]}), ValueError, "parameter named 'error', which is reserved"),
    (dict(grid={1: [1]}), TypeError, "parameter name 1; parameter names must be non-empty strings"),
    (dict(grid={"y": [1]}), TypeError, r"function fragile\(x\) cannot be called with the grid's parameters \['y'\]"),
    (dict(errors="ignore"), ValueError, "errors='ignore'; allowed: 'record'"),
    (dict(executor="threads"), ValueError, "executor='threads'; the only string allowed is 'serial'"),
    (dict(executor=42), TypeError, "executor must be None .* got builtins.int"),
    (dict(max_workers=0), ValueError, "max_workers=0; allowed: a positive integer"),
    (dict(max_workers=2, executor="serial"), ValueError, "max_workers=2 applies to the default process pool"),
    (dict(function=lambda x: x), TypeError, "function <lambda> cannot be pickled for the process pool .* module level"),
    (dict(function=_local()), TypeError, "function _local.<locals>.f cannot be pickled .* module level"),
    (dict(grid={"x": [Unpicklable()]}), TypeError, "parameter 'x' of case 0 .* cannot be pickled for the process pool"),
])
def test_bad_arguments_are_reported_before_anything_runs(kwargs, error, message):
    args = dict(function=fragile, grid={"x": [1]}, progress=False) | kwargs
    with pytest.raises(error, match=message):
        sweep(**args)


def test_a_given_process_pool_is_checked_for_picklability_too():
    with cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        with pytest.raises(TypeError, match=r"<lambda> cannot be pickled for a ProcessPoolExecutor .* module level"):
            sweep(lambda x: x, {"x": [1]}, executor=pool, progress=False)


def test_column_names_an_unknown_column():
    res = sweep(fragile, {"x": [1]}, executor="serial", progress=False)
    with pytest.raises(ValueError, match=r"no column 'inv'; the columns are \['x', 'error', 'inverse', 'even'\]"):
        res.column("inv")
