"""The designed torque and the fixed loops' step as standalone C (armocp.export), compiled and checked against Python.

The compiled tests need the machine's C compiler (armocp's: ``CC``, ``cc``, ``gcc`` or ``clang``) and skip without
one. The C is compared with Python two ways: on 1,000 random inputs with the numbers Python computes (the torque's
``torque(t)``; the loop's step written out here line for line as ``simulate_closed_loop`` takes it), and on a closed
loop run that ``simulate_closed_loop`` made, whose torques the C reproduces sample by sample from the run's
measurements. The bar is 1e-12 relative to each output's largest magnitude over the inputs (the C adds the same
terms in another order than numpy's BLAS: a few units in the last place); the torque table is compared bit for bit,
which its header promises.
"""

from __future__ import annotations

import ctypes
import math
import subprocess

import casadi as ca
import numpy as np
import pytest

import armocp
from armocp._compiled import compiler
from armocp.closed_loop import design_tracking_controller, pd_hub_controller, simulate_closed_loop
from armocp.errors import InvalidArgument, InvalidType
from armocp.export import compile_library, export_controller, export_torque, step_function
from armocp.inputs import PiecewiseQuadraticTorque, TabulatedTorque
from armocp.shaping import ShapedTorque, zvd

needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler on this machine (CC, cc, gcc, clang)")

N_RANDOM = 1000
RTOL = 1e-12
ANGLE, DURATION = math.radians(22.5), 5.0


@pytest.fixture(scope="module")
def model1():
    return armocp.ArmModel(armocp.ArmParameters.paper(), (1,))


@pytest.fixture(scope="module")
def controllers(model1):
    return {"rolloff": design_tracking_controller(model1), "plain": design_tracking_controller(model1, rolloff=None),
            "pd": pd_hub_controller(model1)}


def _torques():
    rng = np.random.default_rng(1)
    knots = np.cumsum(np.r_[0.0, rng.uniform(0.02, 0.1, 60)])
    return {"quadratic": PiecewiseQuadraticTorque(knots, 0.0, 0.0, rng.normal(0.0, 50.0, 60)),
            "linear": TabulatedTorque(knots, rng.normal(0.0, 3.0, knots.size), fill=0.75),
            "cubic": TabulatedTorque(knots, rng.normal(0.0, 3.0, knots.size), kind="cubic", fill=-1.5),
            "shaped": ShapedTorque(TabulatedTorque(knots, rng.normal(0.0, 3.0, knots.size), fill=0.25),
                                   *zvd(20.0, 0.01))}


def _load_torque(export):
    lib = ctypes.CDLL(str(compile_library(export)[0]))
    f = getattr(lib, export.function)
    f.restype, f.argtypes = ctypes.c_double, [ctypes.c_double]
    return f


def _load_step(export, function=None):
    """The compiled ``name_step`` (or ``name_step_sample``: ``function``) as a Python function of numpy arrays,
    returning its outputs."""
    lib = ctypes.CDLL(str(compile_library(export)[0]))
    f = getattr(lib, function or export.function)
    arr = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    f.restype = ctypes.c_int
    f.argtypes = [arr if s.shape else ctypes.c_double for s in export.inputs] + [arr for _ in export.outputs]
    if function is not None:          # k, y, torque_bound, memory, then the outputs
        f.argtypes = [ctypes.c_long, arr, ctypes.c_double, arr] + [arr for _ in export.outputs]

    def call(*args):
        outs = [np.zeros(s.shape or (1,)) for s in export.outputs]
        cast = [np.ascontiguousarray(a, dtype=float) if np.ndim(a) else a if isinstance(a, int) else float(a)
                for a in args]
        assert f(*cast, *outs) == 0
        return outs
    return call


def _python_step(ctrl, *args):
    """The step simulate_closed_loop takes at one sample (armocp/closed_loop/loop.py), line for line; the
    arguments as the exported step takes them (the PD loop has no feedforward)."""
    if hasattr(ctrl, "kp"):
        y, y_ref, bound, memory = args
        theta_prev, started = memory
        rate = 0.0 if not started else (y[0] - theta_prev) / ctrl.sample_time
        command = ctrl.kp * (y_ref[0] - y[0]) - ctrl.kd * rate
        return [np.array([min(max(command, -bound), bound)]), np.array([y[0], 1.0])]
    y, y_ref, u_ff, bound, memory = args
    n = len(ctrl.state_names)
    xbar, f = memory[:n], memory[n]
    dy = y - y_ref
    xhat = xbar + ctrl.estimator_gain @ (dy - ctrl.C @ xbar)
    K = ctrl.gain
    if ctrl.rolloff is None:
        dT = -float(K @ xhat)
    else:
        a = ctrl.filter_pole
        dT = f
        f = a * f + (1.0 - a) * (-float(K[:-1] @ xhat) - float(K[-1]) * f)
    command = u_ff + dT
    applied = min(max(command, -bound), bound)
    xbar = ctrl.A_d @ xhat + ctrl.B_d[:, 0] * (applied - u_ff)
    return [np.array([applied]), np.r_[xbar, f], xhat]


def _random_inputs(ctrl, rng):
    """One random sample's inputs: hub angle within 1 rad, root moment within 20 N m, tracking errors of 1e-3 rad and
    0.2 N m, an estimate of the error's size, a feedforward within 10 N m, a bound from 1 to 15 N m (inf one time in
    four, so that both sides of the saturation are met)."""
    bound = math.inf if rng.random() < 0.25 else rng.uniform(1.0, 15.0)
    if hasattr(ctrl, "kp"):
        y = rng.uniform(-1.0, 1.0, 1)
        return y, y + rng.normal(0.0, 0.05, 1), bound, np.array([y[0] + rng.normal(0.0, 1e-3), float(rng.random() < 0.9)])
    scale = {"hub_angle": 1.0, "root_moment": 20.0}
    y = np.array([rng.uniform(-scale[s], scale[s]) for s in ctrl.sensors])
    y_ref = y + np.array([rng.normal(0.0, 1e-3 * scale[s] * 10) for s in ctrl.sensors])
    n = len(ctrl.state_names)
    memory = np.r_[rng.normal(0.0, 1e-3, n), rng.uniform(-5.0, 5.0)]
    return y, y_ref, rng.uniform(-10.0, 10.0), bound, memory


def _relative_error(c_out, py_out):
    """Per output: max |c - p| over the inputs divided by the output's largest |p| (per entry)."""
    errors = []
    for c, p in zip(c_out, py_out):
        scale = np.maximum(np.abs(p).max(axis=0), np.finfo(float).tiny)
        errors.append(float((np.abs(c - p).max(axis=0) / scale).max()))
    return errors


# --------------------------------------------------------------------------- the torque
@needs_cc
@pytest.mark.parametrize("kind", ["quadratic", "linear", "cubic", "shaped"])
def test_exported_torque_gives_pythons_values_bit_for_bit(tmp_path, kind):
    torque = _torques()[kind]
    export = export_torque(torque, tmp_path / kind)
    f = _load_torque(export)
    t0, t1 = export.constants["ARMOCP_TORQUE_T_START"], export.constants["ARMOCP_TORQUE_T_END"]
    rng = np.random.default_rng(2)
    span = t1 - t0
    t = np.r_[rng.uniform(t0 - 0.1 * span, t1 + 0.1 * span, N_RANDOM), torque.piece_times, np.nextafter(t1, 0.0),
              np.nan, -np.inf, np.inf]
    c = np.array([f(float(ti)) for ti in t])
    p = torque(t)
    assert np.array_equal(c, p), f"{np.count_nonzero(c != p)} of {t.size} differ, largest by {np.abs(c - p).max():.3g} N m"
    outside = export.constants["ARMOCP_TORQUE_FILL"]
    assert np.any(c == outside) and np.any(c != outside)                # both sides of the span were met


def test_exported_torque_header_states_span_fill_and_units(tmp_path):
    torque = _torques()["linear"]
    export = export_torque(torque, tmp_path / "t", name="rig_torque")
    text = export.header.read_text()
    assert "#define RIG_TORQUE_T_END " + repr(float(torque.t_table[-1])) in text
    assert "#define RIG_TORQUE_FILL 0.75" in text and "double rig_torque(double t);" in text
    assert "[N m]" in text and "t [s]" in text and "TabulatedTorque (linear interpolation of 61 points)" in text
    assert export.function == "rig_torque" and [s.unit for s in export.inputs + export.outputs] == ["s", "N m"]
    assert "#include <" not in export.source.read_text()               # not even math.h


# --------------------------------------------------------------------------- the loops' step
@needs_cc
@pytest.mark.parametrize("which", ["rolloff", "plain", "pd"])
def test_exported_step_gives_pythons_values_on_random_inputs(tmp_path, controllers, which):
    ctrl = controllers[which]
    export = export_controller(ctrl, tmp_path / which)
    c_step = _load_step(export)
    rng = np.random.default_rng(3)
    c_out, py_out, f_out, bounds = [], [], [], []
    for _ in range(N_RANDOM):
        args = _random_inputs(ctrl, rng)
        bounds.append(args[-2])
        c_out.append(c_step(*args))
        py_out.append(_python_step(ctrl, *args))
        f_out.append([np.array(v).ravel() for v in export.casadi_function(*args)])
    stack = [[np.array([o[i] for o in outs]) for i in range(len(export.outputs))] for outs in (c_out, py_out, f_out)]
    assert max(_relative_error(stack[0], stack[1])) <= RTOL
    assert max(_relative_error(stack[2], stack[1])) <= RTOL                 # CasADi's function, interpreted
    clipped = np.abs(stack[1][0][:, 0]) == np.array(bounds)
    assert 0 < np.count_nonzero(clipped) < N_RANDOM                           # both sides of the saturation


@pytest.fixture(scope="module")
def runs(model1):
    """The plant (EI x 1.2 against the design's Table 1), the feedforward and the reference runs on the design model
    and on the plant (the PD loop's, which has no model of its own), 1.5 s at 5 ms."""
    plant = armocp.ArmModel(armocp.ArmParameters.paper().with_rigidity_error(1.2), (1,))
    ff = armocp.cycloidal_torque(model1, angle=ANGLE, duration=DURATION)
    references = {m: simulate_closed_loop(model, ff, 1.5, sample_time=0.005, noise=False)
                  for m, model in (("design", model1), ("plant", plant))}
    return plant, ff, references


@needs_cc
@pytest.mark.parametrize("which", ["rolloff", "plain", "pd"])
def test_exported_step_reproduces_a_closed_loop_run_from_its_measurements(tmp_path, runs, controllers, which):
    """simulate_closed_loop on a stiffer plant than the design (EI x 1.2), with noise and a saturation that clips
    the command: the C, fed the run's measurements (and the reference run's outputs and the feedforward, or its
    own tables of them), gives the run's torques, its estimates and its final memory."""
    ctrl = controllers[which]
    plant, ff, references = runs
    reference = references["plant" if which == "pd" else "design"]
    peak = float(np.abs(ff(reference.t)).max())
    run = simulate_closed_loop(plant, ff, 1.5, controller=ctrl, reference=reference, torque_bound=0.8 * peak, seed=4)
    assert run.success and run.saturated_samples > 0
    export = export_controller(ctrl, tmp_path / which, reference=reference, feedforward=None if which == "pd" else ff)
    c_step, c_sample = _load_step(export), _load_step(export, "armocp_controller_step_sample")
    u_ff = np.asarray(ff(run.t), dtype=float)
    sensors = ctrl.sensors if which != "pd" else ("hub_angle",)
    memory = np.zeros(int(export.constants["ARMOCP_CONTROLLER_N_MEMORY"]))
    memory_tables = memory.copy()
    torque, torque_tables, estimate = np.zeros(run.t.size), np.zeros(run.t.size), []
    for k in range(run.t.size):
        y = np.array([run.measurements[s][k] for s in sensors])
        y_ref = np.array([reference.measurements[s][k] for s in sensors])
        args = (y, y_ref, u_ff[k]) if which != "pd" else (y, y_ref)
        outs = c_step(*args, run.torque_bound, memory)
        if k == run.t.size - 1 and which != "pd":
            n = len(ctrl.state_names)
            assert np.allclose(memory[:n], run.controller_state[0], rtol=RTOL, atol=RTOL * np.abs(memory[:n]).max())
            assert math.isclose(memory[n], run.controller_state[1], rel_tol=RTOL, abs_tol=RTOL * peak)
        torque[k], memory = outs[0][0], outs[1]
        if which != "pd":
            estimate.append(outs[2])
        outs = c_sample(k, y, run.torque_bound, memory_tables)
        torque_tables[k], memory_tables = outs[0][0], outs[1]
    assert np.abs(torque - run.torque).max() <= RTOL * np.abs(run.torque).max()
    assert np.array_equal(torque_tables, torque)                  # the tables hold the same doubles
    if which != "pd":
        est = np.array(estimate).T
        assert (np.abs(est - run.estimate).max(axis=1) <= RTOL * np.abs(run.estimate).max(axis=1)).all()


@needs_cc
def test_casadi_loads_the_exported_library_as_an_external(tmp_path, controllers):
    ctrl = controllers["rolloff"]
    export = export_controller(ctrl, tmp_path / "x", name="rig_loop")
    external = ca.external("rig_loop", str(compile_library(export)[0]))
    args = _random_inputs(ctrl, np.random.default_rng(5))
    for a, b in zip(external(*args), step_function(ctrl)(*args)):
        assert np.array_equal(np.array(a), np.array(b))


@needs_cc
def test_the_headers_compile_into_a_c_program_that_runs_the_loop(tmp_path, controllers):
    """A C harness that includes both headers, resets the memory, steps the loop in place and reads the torque
    table, compiled with warnings as errors (but the unused parameters of CasADi's entry point): the headers are
    what a rig's code can use as they are."""
    export = export_controller(controllers["rolloff"], tmp_path, name="loop")
    torque = export_torque(_torques()["quadratic"], tmp_path, name="ff", force=True)
    main = tmp_path / "main.c"
    main.write_text('#include <stdio.h>\n#include <math.h>\n#include "loop.h"\n#include "ff.h"\n'
                    "int main(void) {\n"
                    "    double memory[LOOP_N_MEMORY], y[LOOP_N_SENSORS] = {0.01, 0.5}, y_ref[LOOP_N_SENSORS] = {0.0, 0.0};\n"
                    "    double torque = 0.0; int k;\n"
                    "    loop_reset(memory);\n"
                    "    for (k = 0; k < 3; ++k)\n"
                    "        loop_step(y, y_ref, ff(k * LOOP_SAMPLE_TIME), INFINITY, memory, &torque, memory, NULL);\n"
                    '    printf("%.17g %.17g\\n", torque, ff(FF_T_END));\n'
                    "    return 0;\n}\n")
    exe = tmp_path / "main"
    cc = compiler().split()
    flags = ["-std=c99", "-Wall", "-Wextra", "-Wno-unused-parameter", "-pedantic", "-Werror", "-ffp-contract=off"]
    subprocess.run([*cc, *flags, "-o", str(exe), str(main), str(export.source), str(torque.source), "-lm"],
                   check=True, capture_output=True)
    printed = [float(v) for v in subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()]
    f = step_function(controllers["rolloff"])
    memory = np.zeros(int(export.constants["LOOP_N_MEMORY"]))
    torque_ff = _torques()["quadratic"]
    for k in range(3):
        out = f(np.array([0.01, 0.5]), np.zeros(2), torque_ff(k * 0.005), math.inf, memory)
        memory = np.array(out[1]).ravel()
    assert math.isclose(printed[0], float(out[0]), rel_tol=RTOL) and printed[1] == 0.0


# --------------------------------------------------------------------------- bad input
def test_a_torque_that_is_not_piecewise_polynomial_is_refused_naming_its_type(tmp_path, model1):
    cycloid = armocp.cycloidal_torque(model1, angle=ANGLE, duration=DURATION)
    with pytest.raises(InvalidType, match=r"torque must be a PiecewisePolynomialTorque .* got SinusoidalTorque;"):
        export_torque(cycloid, tmp_path / "t")
    with pytest.raises(InvalidType, match=r"got ShapedTorque shaping a SinusoidalTorque;"):
        export_torque(ShapedTorque(cycloid, *zvd(20.0, 0.01)), tmp_path / "t")
    assert not (tmp_path / "t").exists()


def test_a_controller_that_is_not_a_fixed_loop_is_refused_naming_its_type(tmp_path):
    with pytest.raises(InvalidType, match=r"controller must be TrackingController or PDController .* got str"):
        export_controller("lqr", tmp_path / "c")


@pytest.mark.parametrize("name", ["1torque", "my-torque", "int", "", "__torque", "_Torque", "casadi_torque", "x" * 41,
                                  "t\u00f6rque", 3])
def test_a_name_that_is_no_usable_c_identifier_is_refused(tmp_path, name):
    with pytest.raises(InvalidArgument, match=r"name=.* is not a usable C name; allowed: a C identifier"):
        export_torque(_torques()["linear"], tmp_path / "t", name=name)


def test_a_directory_with_files_is_refused_unless_forced(tmp_path, controllers):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(InvalidArgument, match=r"directory=.* holds files \(notes.txt\); allowed: .* force=True"):
        export_controller(controllers["pd"], out)
    first = export_torque(_torques()["linear"], out, force=True)
    export_torque(_torques()["cubic"], out, force=True)
    assert (out / "notes.txt").read_text() == "mine" and "cubic interpolation" in first.header.read_text()
    with pytest.raises(InvalidArgument, match=r"exists and is not a directory"):
        export_torque(_torques()["linear"], out / "notes.txt")


def test_a_reference_and_feedforward_that_do_not_fit_the_loop_are_refused(tmp_path, controllers, runs):
    _, ff, references = runs
    with pytest.raises(InvalidArgument, match=r"feedforward is given without a reference"):
        export_controller(controllers["rolloff"], tmp_path / "a", feedforward=ff)
    with pytest.raises(InvalidArgument, match=r"feedforward is given with a PDController"):
        export_controller(controllers["pd"], tmp_path / "b", reference=references["plant"], feedforward=ff)
    slow = design_tracking_controller(controllers["rolloff"].model, sample_time=0.01)
    with pytest.raises(InvalidArgument, match=r"reference has sample time 0.005 s; allowed: the controller's 0.01 s"):
        export_controller(slow, tmp_path / "c", reference=references["design"], feedforward=ff)
    with pytest.raises(InvalidType, match=r"reference must be ClosedLoopRun, got dict"):
        export_controller(controllers["pd"], tmp_path / "d", reference={})
    assert not any((tmp_path / d).exists() for d in "abcd")
