import math
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from armocp import (
    ArmModel,
    ArmParameters,
    IntegrationError,
    TabulatedTorque,
    Trajectory,
    cycloidal_torque,
    simulate,
)
from armocp.errors import InvalidArgument


@pytest.fixture(scope="module")
def model():
    return ArmModel(ArmParameters.paper(), (1,))


@pytest.fixture(scope="module")
def rigid():
    return ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))


def test_breakpoint_restart_matches_split_integration(rigid):
    """A torque step at t = 2 s, integrated in one call, equals two calls split at the step."""
    step = TabulatedTorque([0.0, 2.0], [3.0, 3.0], fill=0.0)         # 3 N m on [0, 2), 0 after
    t_eval = np.r_[0.0, np.linspace(0.013, 3.913, 40), 4.0]            # 2.0 itself is not an output
    one = simulate(rigid, step, 4.0, t_eval=t_eval, t0=0.0, rtol=1e-11, atol=1e-13)
    assert 2.0 in one.stats["restarts_at"]
    first = simulate(rigid, 3.0, 2.0, t_eval=[0.0, 2.0], rtol=1e-11, atol=1e-13)
    second = simulate(rigid, 0.0, 4.0, t0=2.0, x0=first.x[:, -1], t_eval=[2.0, 4.0], rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(one.x[:, -1], second.x[:, -1], rtol=1e-8, atol=1e-11)
    # the work (the integrated ODE's last state) is carried across the restart, not begun again
    assert abs(first.work[-1]) > 1e-3
    assert one.work[-1] == pytest.approx(first.work[-1] + second.work[-1], rel=1e-8, abs=1e-13)


@pytest.mark.parametrize("method", ["cvodes_adams", "idas", "idas_implicit"])
def test_methods_agree(model, method):
    T = cycloidal_torque(model, math.radians(22.5), 5.0)
    ref = simulate(model, T, 7.0, rtol=1e-11, atol=1e-13)
    tr = simulate(model, T, 7.0, rtol=1e-11, atol=1e-13, method=method)
    assert np.abs(tr.tip_deflection - ref.tip_deflection).max() < 1e-8 * np.abs(ref.tip_deflection).max() * 100
    assert np.abs(tr.hub_angle - ref.hub_angle).max() < 1e-8


def test_trajectory_fields_and_shapes(model):
    tr = simulate(model, cycloidal_torque(model, 0.3, 2.0), 3.0)
    n = tr.t.size
    assert tr.x.shape == (model.n_states, n) and tr.u.shape == (n,) and tr.energy.shape == (n,)
    assert set(tr.outputs) == set(model.output_names)
    assert tr.stats["nsteps"] > 0 and tr.stats["method"] == "cvodes_adams"
    assert 0 < tr.max_slope < 0.05
    np.testing.assert_allclose(tr.tip_deflection, 3.0 * tr.state("q1"))
    assert tr.sample("hub_angle", 3.0) == pytest.approx(tr.hub_angle[-1])
    with pytest.raises(KeyError, match="unknown state"):
        tr.state("q7")


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_save_load_round_trip(model, tmp_path, suffix):
    tr = simulate(model, cycloidal_torque(model, 0.3, 2.0), 3.0)
    back = Trajectory.load(tr.save(tmp_path / f"traj{suffix}"))
    np.testing.assert_array_equal(back.t, tr.t)
    np.testing.assert_array_equal(back.x, tr.x)
    np.testing.assert_array_equal(back.u, tr.u)
    np.testing.assert_array_equal(back.energy, tr.energy)
    for k in tr.outputs:
        np.testing.assert_array_equal(back.outputs[k], tr.outputs[k])
    assert back.state_names == tr.state_names
    with pytest.raises(ValueError, match="unsupported suffix"):
        tr.save(tmp_path / "traj.txt")


def test_integrator_failure_carries_partial_trajectory(model):
    T = cycloidal_torque(model, math.radians(22.5), 5.0)
    with pytest.raises(IntegrationError) as err:
        simulate(model, T, 10.0, max_steps=50, t_eval=np.linspace(0, 10, 101))
    e = err.value
    assert 0.0 <= e.t_reached < 10.0 and e.status == "integrator_failure"
    assert e.partial.t[-1] <= e.t_reached + 1e-12 and e.partial.x.shape[1] == e.partial.t.size
    assert e.partial.status == "integrator_failure" and not e.partial.success
    assert f"{e.t_reached:.6g} s" in str(e)


@pytest.mark.parametrize("kwargs,match", [
    (dict(t_final=-1.0), "t_final"),
    (dict(t_final=math.nan), "t_final"),
    (dict(t_final=2.0, rtol=0.0), "rtol"),
    (dict(t_final=2.0, atol=-1.0), "atol"),
    (dict(t_final=2.0, method="rk45"), "method="),
    (dict(t_final=2.0, t_eval=[0.0, 3.0]), "t_eval"),
    (dict(t_final=2.0, t_eval=[1.0, 0.5]), "t_eval"),
    (dict(t_final=2.0, x0=np.zeros(3)), "x0"),
    (dict(t_final=2.0, x0=np.full(8, np.nan)), "x0"),
    (dict(t_final=2.0, max_steps=0), "max_steps"),
    (dict(t_final=2.0, jacobian="numeric"), "jacobian='numeric'"),
    (dict(t_final=2.0, jacobian="rest", method="idas_implicit"), "jacobian='rest'"),
    (dict(t_final=2.0, x0="abc"), r"x0='abc' is not an array of numbers"),
    (dict(t_final=2.0, t_eval="0.1"), r"t_eval='0.1' is not an array of times"),
])
def test_bad_simulate_arguments(model, kwargs, match):
    t_final = kwargs.pop("t_final")
    with pytest.raises(ValueError, match=match):
        simulate(model, 0.0, t_final, **kwargs)


def test_a_torque_function_that_raises_is_named_with_what_it_raised(model):
    with pytest.raises(InvalidArgument, match=r"the torque function raised TypeError: .*NoneType.* at t = 0 s"):
        simulate(model, lambda t: None, 0.1)


@pytest.mark.parametrize("value", [np.int64(1), np.float32(1.0), 1])
def test_a_numpy_number_is_a_constant_torque(model, value):
    tr = simulate(model, value, 0.1)
    np.testing.assert_array_equal(tr.u, 1.0)


def test_csv_header_names_every_unit_and_old_headers_still_load(model, tmp_path):
    tr = simulate(model, cycloidal_torque(model, math.radians(22.5), 5.0), 0.5, t_eval=np.linspace(0, 0.5, 6),
                  rtol=1e-10, atol=1e-12)
    header = (tr.save(tmp_path / "t.csv")).read_text().splitlines()[0].split(",")
    assert header == ["t [s]", "X [-]", "Y [-]", "theta [rad]", "q1 [-]", "X_dot [1/s]", "Y_dot [1/s]", "theta_dot [rad/s]",
                      "q1_dot [1/s]", "torque [N m]", "tip_deflection [m]", "hub_angle [rad]", "hub_speed [rad/s]",
                      "base_X [m]", "base_Y [m]", "root_moment [N m]", "energy [J]", "work [J]"]
    # tests/data/trajectory_header_v0.csv: this run (paper's arm, mode 1, 22.5 deg in 5 s, rtol 1e-10, atol 1e-12),
    # saved by Trajectory.save before the header had units ("t,X,Y,theta,...")
    path = Path(__file__).parent / "data" / "trajectory_header_v0.csv"
    old, table = Trajectory.load(path), np.loadtxt(path, delimiter=",", skiprows=1)
    assert old.state_names == tr.state_names and list(old.outputs) == list(tr.outputs)
    np.testing.assert_array_equal(old.t, table[:, 0])
    np.testing.assert_array_equal(old.x, table[:, 1:9].T)
    np.testing.assert_array_equal(old.u, table[:, 9])
    np.testing.assert_array_equal(old.outputs["tip_deflection"], table[:, 10])
    np.testing.assert_array_equal(old.outputs["root_moment"], table[:, 15])
    np.testing.assert_array_equal(old.work, table[:, 17])
    new = Trajectory.load(tmp_path / "t.csv")
    np.testing.assert_array_equal(new.x, tr.x)
    np.testing.assert_array_equal(new.work, tr.work)


def test_a_torque_returning_nan_says_so_and_keeps_casadi_quiet(model, capfd):
    def bad(t):
        return math.nan if t > 0.5 else 1.0
    with pytest.raises(IntegrationError) as info:
        simulate(model, bad, 1.0)
    err = info.value
    assert "the torque function returned nan at t = " in str(err) and err.cause.startswith("the torque function")
    assert 0.4 <= err.t_reached <= 0.6 and err.partial is not None and err.partial.t[-1] <= err.t_reached + 1e-12
    captured = capfd.readouterr()
    assert "CV_RHSFUNC_FAIL" not in captured.err and "rhs failed" not in captured.err


def test_one_integrator_covers_a_torque_of_many_pieces(model):
    from armocp.inputs import PiecewiseQuadraticTorque
    knots = np.linspace(0.0, 2.0, 201)
    jerk = np.sin(np.arange(200))
    T = PiecewiseQuadraticTorque(knots, 0.0, 0.0, jerk)
    tr = simulate(model, T, 3.0, rtol=1e-9, atol=1e-12)
    # its end torque is not zero: the one jump, where the integrator restarts
    assert tr.stats["integrators"] == 1 and tr.stats["pieces"] == 201 and tr.stats["restarts_at"] == [2.0]
    # the same run split by hand at t = 1 s: a second call from the first one's end state
    # at rtol 1e-12: at 1e-11 each run is within ~6e-11 of a 1e-13 reference in theta', so two runs that
    # restart at different times need not agree to the 1e-11 below
    a = simulate(model, T, 1.0, t_eval=[0.0, 1.0], rtol=1e-12, atol=1e-15)
    b = simulate(model, T, 3.0, t0=1.0, x0=a.x[:, -1], t_eval=[1.0, 3.0], rtol=1e-12, atol=1e-15)
    whole = simulate(model, T, 3.0, t_eval=[0.0, 1.0, 3.0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(whole.x[:, -1], b.x[:, -1], rtol=1e-7, atol=1e-11)   # the base rings at ~1e-12


_NEWTON_CASES = {
    "paper": ArmParameters.paper(),
    "anisotropic base, payload, setting angle, damping": ArmParameters.paper(
        S1=1e4, S2=3e6, tip_mass=6.0, tip_inertia=0.4, setting_angle=math.radians(50), damping_ratio=0.03),
    "rigid base": ArmParameters.paper(S1=math.inf, S2=math.inf),
}


@pytest.mark.parametrize("case", list(_NEWTON_CASES))
def test_the_rest_jacobian_is_the_exact_one_at_rest_turned_to_any_hub_angle(case):
    """The Newton Jacobian of jacobian="rest" equals the automatic-differentiation Jacobian of the
    equations wherever the arm is at rest, whatever the hub angle: M(theta) = P^T M0 P with the base
    springs fixed in space is what it assumes. Its value is the ODE's, to the last bit."""
    import casadi as ca

    from armocp._newton import rest_jacobian_ode

    model = ArmModel(_NEWTON_CASES[case], (1, 2, 3))
    x, T = ca.MX.sym("x", model.n_states), ca.MX.sym("T")
    ode = rest_jacobian_ode(model, x, T)
    rest = ca.Function("rest", [x, T], [ode, ca.jacobian(ode, x)])
    exact = ca.Function("exact", [x, T], [model.ode(x, T), ca.jacobian(model.ode(x, T), x)])
    for theta in (0.0, 0.4, 2.5, -1.9):
        at_rest = model.state(theta=theta)
        J_rest, J_exact = (np.array(f(at_rest, 0.0)[1]) for f in (rest, exact))
        assert np.abs(J_rest - J_exact).max() <= 1e-9 * np.abs(J_exact).max()
    rng = np.random.default_rng(3)
    for _ in range(5):
        moving = rng.standard_normal(model.n_states) * 1e-2
        value_rest, value_exact = (np.array(f(moving, 1.3)[0]) for f in (rest, exact))
        assert np.array_equal(value_rest, value_exact)
        J_rest, J_exact = (np.array(f(moving, 1.3)[1]) for f in (rest, exact))
        assert np.abs(J_rest - J_exact).max() > 1e-6 * np.abs(J_exact).max()   # a different Jacobian away from rest


def test_the_newton_jacobian_changes_the_cost_not_the_answer():
    """The paper's torque on three modes with either Newton Jacobian: both within their tolerance of a
    run at rtol 1e-12, with no failed Newton iteration; "auto" takes "rest" on the node form and
    "exact" on the one-mode scalar form, which takes "rest" when asked (through an MX wrapper)."""
    model = ArmModel(ArmParameters.paper(), (1, 2, 3))
    T = cycloidal_torque(model, math.radians(22.5), 5.0)
    ref = simulate(model, T, 7.0, rtol=1e-12, atol=1e-14, jacobian="exact")
    runs = {jac: simulate(model, T, 7.0, jacobian=jac) for jac in ("auto", "exact", "rest")}
    assert runs["auto"].stats["jacobian"] == "rest" and runs["exact"].stats["jacobian"] == "exact"
    scale = np.abs(ref.tip_deflection).max()
    for tr in runs.values():
        assert np.abs(tr.tip_deflection - ref.tip_deflection).max() < 1e-5 * scale
        assert np.abs(tr.hub_angle - ref.hub_angle).max() < 1e-7
        assert tr.stats["nncfails"] == 0
    for method in ("cvodes", "idas"):                                     # BDF and IDAS take it too
        tr = simulate(model, T, 7.0, method=method)
        assert tr.stats["jacobian"] == "rest"
        assert np.abs(tr.tip_deflection - ref.tip_deflection).max() < 1e-5 * scale
    assert simulate(model, T, 1.0, method="idas_implicit").stats["jacobian"] == "exact"
    one = ArmModel(ArmParameters.paper(), (1,))
    assert simulate(one, T, 1.0).stats["jacobian"] == "exact"
    forced = simulate(one, cycloidal_torque(one, math.radians(22.5), 5.0), 7.0, jacobian="rest")
    same = simulate(one, cycloidal_torque(one, math.radians(22.5), 5.0), 7.0, jacobian="exact")
    assert forced.stats["jacobian"] == "rest"
    assert np.abs(forced.tip_deflection - same.tip_deflection).max() < 1e-5 * np.abs(same.tip_deflection).max()


@pytest.fixture
def sigint_as_from_a_terminal():
    """Python's KeyboardInterrupt handler on SIGINT, as a Python started from a terminal has it. A command started
    in the background by a non-interactive shell (`cmd &`, as CI may start the suite) ignores SIGINT, and Python
    then installs no handler."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_ctrl_c_during_an_integration_is_a_keyboard_interrupt_not_an_integrator_failure(sigint_as_from_a_terminal):
    """CasADi takes the KeyboardInterrupt raised in its right-hand side for an evaluation failure and clears it
    (CV_RHSFUNC_FAIL): the interrupted simulation then came back as an IntegrationError after re-integrating the
    whole run to find the failure. It is a KeyboardInterrupt, at once."""
    model = ArmModel(ArmParameters.paper(), (1,))
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            simulate(model, cycloidal_torque(model, 0.4, 5.0), 600.0, rtol=1e-10)
    finally:
        timer.cancel()
    assert time.perf_counter() - start < 5.0


def test_an_ignored_sigint_stays_ignored_during_an_integration():
    """A process that ignores SIGINT (started in the background) is not interrupted: the simulation runs to its end."""
    model = ArmModel(ArmParameters.paper(), (1,))
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    timer = threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        traj = simulate(model, cycloidal_torque(model, 0.4, 5.0), 60.0, rtol=1e-10)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert not timer.is_alive() and traj.status == "success" and traj.t[-1] == 60.0


def test_a_swallowed_interrupt_inside_captured_stderr_is_raised_at_its_end(sigint_as_from_a_terminal):
    from armocp._quiet import captured_stderr

    previous = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        with captured_stderr():
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(1.0)                     # the handler runs here and raises
            except KeyboardInterrupt:
                pass                                # what CasADi does with it
    assert signal.getsignal(signal.SIGINT) is previous


# --- simulations side by side (armocp.report.replay_all) and the shared capture of descriptor 2 ---------

def test_replays_side_by_side_are_the_replays_one_after_another_bit_for_bit(model):
    from armocp.report import replay, replay_all
    from armocp.shaping import shaped_torque

    two = ArmModel(ArmParameters.paper(), (1, 2))
    paper = cycloidal_torque(model, math.radians(22.5), 2.0)
    zv = shaped_torque(model, paper, "zv")
    cases = [(model, paper, 2.0), (two, paper, 2.0), (model, zv, zv.duration), (two, zv, zv.duration)]
    alone = [replay(m, T, te, coast=1.0) for m, T, te in cases]
    together = replay_all(cases, coast=1.0, workers=2)
    assert len(together) == len(cases)
    for a, b in zip(alone, together):
        np.testing.assert_array_equal(b.t, a.t)
        np.testing.assert_array_equal(b.x, a.x)
        assert b.stats["nsteps"] == a.stats["nsteps"]
    assert [t.t[-1] for t in replay_all(cases[:2], coast=1.0, workers=1)] == [a.t[-1] for a in alone[:2]]


def test_a_failing_replay_side_by_side_raises_its_own_error_with_its_own_cause(model):
    from armocp.report import replay_all

    def bad(t):
        return math.nan if t > 0.5 else 1.0
    good = cycloidal_torque(model, 0.3, 1.0)
    with pytest.raises(IntegrationError) as info:
        replay_all([(model, good, 1.0), (model, bad, 1.0), (model, good, 1.0)], coast=0.5, workers=3)
    assert "the torque function returned nan at t = " in str(info.value)
    with pytest.raises(InvalidArgument, match="workers"):
        replay_all([(model, good, 1.0)], workers=0)


def test_overlapping_captures_in_threads_share_descriptor_2_and_each_gets_what_was_written_meanwhile(capfd):
    from armocp._quiet import captured_stderr

    inside, done, texts = threading.Event(), threading.Event(), {}

    def other():
        inside.wait(10)
        with captured_stderr(descriptor=True) as b:
            os.write(2, b"from b\n")
        texts["b"] = b
        done.set()

    thread = threading.Thread(target=other)
    thread.start()
    with captured_stderr(descriptor=True) as a:
        os.write(2, b"from a, first\n")
        inside.set()
        assert done.wait(10)
        os.write(2, b"from a, last\n")
    thread.join(10)
    assert texts["b"].text == "from b\n"                     # its own window only
    assert a.text == "from a, first\nfrom b\nfrom a, last\n"   # its window held the other block's too
    os.write(2, b"after\n")                                   # and descriptor 2 is back
    assert capfd.readouterr().err == "after\n"


def test_the_torque_energy_of_a_summary_is_scipys_trapezoidal_rule_bit_for_bit(model):
    from scipy.integrate import trapezoid

    from armocp.report import _trapezoid, manoeuvre_summary, replay

    rng = np.random.default_rng(3)
    for n in (2, 3, 17, 2001):
        x, y = np.sort(rng.uniform(0.0, 10.0, n)), rng.normal(size=n) ** 2
        assert _trapezoid(y, x) == float(trapezoid(y, x))
    tr = replay(model, cycloidal_torque(model, 0.3, 1.0), 1.0, coast=0.5)
    assert manoeuvre_summary(tr, 1.0)["torque_energy_N2m2s"] == float(trapezoid(tr.u ** 2, tr.t))


def test_the_linear_coast_is_cvodes_coast_to_the_nonlinear_remainder():
    """simulate_coasting's coast (the linearised arm from the manoeuvre's end) against CVODES at rtol 1e-12 through
    the coast, three modes after the paper's torque (540 um left): the largest tip error at most the nonlinear
    remainder it measured (2.6e-6) x the residual, the manoeuvre's samples those of simulate() at its tolerance."""
    from armocp.simulation import COAST_REMAINDER, simulate_coasting

    m = ArmModel(ArmParameters.paper(), (1, 2, 3))
    T = cycloidal_torque(m, math.radians(22.5), 5.0)
    grid = np.linspace(0.0, 10.0, 2001)
    tr = simulate_coasting(m, T, 5.0, grid, rtol=1e-10, atol=1e-13)
    ref = simulate(m, T, 10.0, t_eval=grid, rtol=1e-12, atol=1e-16)
    coast = grid >= 5.0
    residual = np.abs(ref.tip_deflection[coast]).max()
    assert tr.stats["coast"] == "linear" and 0 < tr.stats["coast_remainder"] <= COAST_REMAINDER
    np.testing.assert_array_equal(tr.t, grid)
    assert np.abs(tr.tip_deflection - ref.tip_deflection)[coast].max() <= tr.stats["coast_remainder"] * residual
    head = simulate(m, T, 5.0, t_eval=grid[~coast | (grid == 5.0)], rtol=1e-10, atol=1e-13)
    np.testing.assert_array_equal(tr.x[:, : head.t.size], head.x)
    np.testing.assert_allclose(tr.energy[coast], tr.energy[coast][0], rtol=1e-6)        # free and undamped


@pytest.mark.parametrize("case", ["torque_on_the_coast", "damped", "remainder"])
def test_a_coast_the_linear_arm_does_not_hold_is_integrated(case, monkeypatch):
    """A torque not zero after t_end, a damped arm, a nonlinear remainder above COAST_REMAINDER: the coast
    integrated, the trajectory simulate()'s bit for bit."""
    import armocp.simulation as sim

    params = ArmParameters.paper(damping_ratio=0.01) if case == "damped" else ArmParameters.paper()
    m = ArmModel(params, (1,))
    T = cycloidal_torque(m, math.radians(22.5), 1.0)
    t_end = 0.5 if case == "torque_on_the_coast" else 1.0
    if case == "remainder":
        monkeypatch.setattr(sim, "COAST_REMAINDER", 1e-9)
    grid = np.linspace(0.0, 1.5, 301)
    tr = sim.simulate_coasting(m, T, t_end, grid, rtol=1e-8, atol=1e-11)
    ref = simulate(m, T, 1.5, t_eval=grid, rtol=1e-8, atol=1e-11)
    assert tr.stats["coast"] == "integrated"
    np.testing.assert_array_equal(tr.x, ref.x)
