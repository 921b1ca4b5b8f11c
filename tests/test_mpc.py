"""The predictive controller (armocp.closed_loop.mpc) and task mpc, on one-mode arms (fast)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import armocp
from armocp.closed_loop import simulate_closed_loop
from armocp.closed_loop.mpc import QP_SOLVERS, design_mpc
from armocp.errors import InvalidArgument, InvalidType, ProblemError
from armocp.problems import load_problem

ANGLE, DURATION = math.radians(22.5), 2.0


@pytest.fixture(scope="module")
def model1():
    return armocp.ArmModel(armocp.ArmParameters.paper(), (1,))


@pytest.fixture(scope="module")
def soft1():
    """The arm 20 % softer: a model error the controller does not know."""
    return armocp.ArmModel(armocp.ArmParameters.paper().with_rigidity_error(0.8), (1,))


@pytest.fixture(scope="module")
def ff(model1):
    return armocp.cycloidal_torque(model1, angle=ANGLE, duration=DURATION)


@pytest.fixture(scope="module")
def ff_on_soft(soft1, ff):
    return simulate_closed_loop(soft1, ff, 3.0, sample_time=0.005, noise=False)


def test_without_model_error_or_noise_it_reproduces_the_nominal_run(model1, ff):
    # the tracking error starts at 0 and nothing disturbs it: the QP's answer is dT = 0 at every sample, so the run
    # is the feedforward's to the QP's accuracy (an independent route: the loop without controller)
    nominal = simulate_closed_loop(model1, ff, 3.0, sample_time=0.005, noise=False)
    run = simulate_closed_loop(model1, ff, 3.0, controller=design_mpc(model1, torque_bound=50.0), noise=False)
    assert run.success and run.configuration == "mpc"
    assert np.abs(run.torque - nominal.torque).max() <= 1e-8
    assert np.abs(run.tip_deflection - nominal.tip_deflection).max() <= 1e-9
    assert np.abs(run.hub_angle - nominal.hub_angle).max() <= 1e-9
    s = run.stats["controller"]
    assert s["failures"] == 0 and s["steps"] == run.t.size and s["solve_time_median"] > 0.0


@pytest.mark.slow
def test_it_holds_torque_and_rate_bounds_the_feedforward_violates_on_a_plant_with_error(model1, soft1, ff, ff_on_soft):
    peak = np.abs(ff_on_soft.torque).max()
    bound, rate = 0.9 * peak, 150.0                  # the cycloid's own rate peaks near 87 N m/s
    c = design_mpc(model1, torque_bound=bound, torque_rate_bound=rate)
    run = simulate_closed_loop(soft1, ff, 3.0, controller=c, seed=1)    # no saturation in the loop: the plan's
    assert run.success and run.saturated_samples == 0
    assert np.abs(run.torque).max() <= bound * (1 + 1e-9) < peak
    assert np.abs(np.diff(run.torque)).max() / 0.005 <= rate * (1 + 1e-9)
    assert run.stats["controller"]["failures"] == 0


@pytest.mark.slow
def test_it_holds_a_tip_bound_the_feedforward_alone_exceeds(model1):
    # 22.5 deg in 5 s: a manoeuvre whose tip bound the plan can hold with the torque it has (in 2 s, 0.8 of the
    # cycloid's peak cannot be held from the start: the QP's slack takes 2.6 % and says so in max_slack)
    slow = armocp.cycloidal_torque(model1, angle=ANGLE, duration=5.0)
    alone = simulate_closed_loop(model1, slow, 5.5, sample_time=0.005, noise=False)
    bound = 0.8 * np.abs(alone.tip_deflection).max()
    run = simulate_closed_loop(model1, slow, 5.5, controller=design_mpc(model1, tip_bound=bound), seed=2)
    assert run.success
    # the bound on the design model, with the sensors' noise: the estimate's error is what is left (< 0.1 %)
    assert np.abs(run.tip_deflection).max() <= 1.001 * bound
    assert run.stats["controller"]["failures"] == 0 and run.stats["controller"]["max_slack"] == 0.0


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_the_qp_solvers_agree(model1, soft1, ff, ff_on_soft, solver):
    opts = dict(torque_bound=0.9 * np.abs(ff_on_soft.torque).max(), torque_rate_bound=150.0)
    ref = simulate_closed_loop(soft1, ff, 1.5, controller=design_mpc(model1, solver="qpoases", **opts), seed=1)
    run = simulate_closed_loop(soft1, ff, 1.5, controller=design_mpc(model1, solver=solver, **opts), seed=1)
    assert run.stats["controller"]["failures"] == ref.stats["controller"]["failures"] == 0
    # osqp (ADMM, eps 1e-9 and polished) is the least accurate: 2e-5 N m on a 25 N m torque
    np.testing.assert_allclose(run.torque, ref.torque, rtol=0, atol=1e-4 if solver == "osqp" else 1e-7)


@pytest.mark.parametrize("disturbance", ["torque", "tip_force"])
def test_the_unconstrained_controller_system_is_what_command_does(model1, disturbance):
    # two routes: the QP solved at each sample (no bound, so none active) and the linear system controller_system
    # derives from the QP's matrices, on the same measurements after the manoeuvre's end
    c = design_mpc(model1, disturbance_noise=0.01, bias_noise=1e-4, disturbance=disturbance)
    n = 200
    ref = simulate_closed_loop(model1, None, (n - 1) * 0.005, sample_time=0.005, noise=False)
    c.reset(ref.t, np.zeros(n), ref, math.inf)
    y = np.random.default_rng(0).standard_normal((n, 2)) * [1e-3, 0.1]
    torques = []
    for k in range(n):
        torques.append(c.command(k, {"hub_angle": y[k, 0], "root_moment": y[k, 1]}))
        c.applied(k, torques[-1])
    K = c.controller_system(0)
    xc, linear = np.zeros(K.nstates), []
    for k in range(n):
        linear.append(float((K.C @ xc + K.D @ y[k])[0]))
        xc = K.A @ xc + K.B @ y[k]
    np.testing.assert_allclose(linear, torques, rtol=0, atol=1e-9 * np.abs(torques).max())


def test_a_tip_force_held_by_the_hub_deflects_the_tip_as_the_cantilever_formula_says():
    # statics of the sampled model with the tip-force input: F at the tip and the torque -(R_H + l) F that balances
    # its moment leave the hub at rest, and the arm, clamped to it, deflects F l^3 / (3 EI) (Euler-Bernoulli; five
    # modes converge to 3e-4 of it); the equilibrium (I - A) x = B T + E F must exist (the hub's integrator balanced)
    import control

    from armocp.closed_loop import design_linear_model
    from armocp.closed_loop.mpc import tip_force_input

    p = armocp.ArmParameters.paper()
    model = armocp.ArmModel(p, (1, 2, 3, 4, 5))
    e = tip_force_input(model, 0.005)
    d = control.c2d(design_linear_model(model), 0.005, "zoh")
    A, B, C = np.asarray(d.A), np.asarray(d.B).ravel(), np.asarray(d.C)
    rhs = B * (-(p.hub_radius + p.length)) + e
    x = np.linalg.lstsq(np.eye(A.shape[0]) - A, rhs, rcond=None)[0]
    assert np.linalg.norm((np.eye(A.shape[0]) - A) @ x - rhs) < 1e-10 * np.linalg.norm(rhs)
    cantilever = p.length**3 / (3.0 * p.flexural_rigidity)
    assert abs(C[0] @ x - cantilever) < 1e-3 * cantilever
    with pytest.raises(InvalidArgument, match="setting_angle"):
        tip_force_input(armocp.ArmModel(p.replace(setting_angle=0.1), (1,)), 0.005)


def _linear_run_with_a_constant_torque_disturbance(model, d, **kwargs):
    """The MPC on its own zero-order-hold model (no noise) from rest, a constant torque d [N m] added to its command at
    the hub, after the manoeuvre's end (no feedforward): the hub angles phi_k [rad] and the last command [N m]."""
    import types
    c = design_mpc(model, angle_error=3e-4, blocks=(1,) * 4 + (25,) * 4, **kwargs)
    n = 1000
    ref = types.SimpleNamespace(state_names=("theta", "q1", "theta_dot", "q1_dot"), x=np.zeros((4, n)),
                                tip_deflection=np.zeros(n), measurements={s: np.zeros(n) for s in c.sensors})
    c.reset(np.arange(n) * c.sample_time, np.zeros(n), ref, math.inf)
    x, phi = np.zeros(c.A_d.shape[0]), []
    for k in range(n):
        torque = c.command(k, dict(zip(c.sensors, c.C @ x)))
        c.applied(k, torque)
        x = c.A_d @ x + c.B_d * (torque + d)
        phi.append(x[c.state_names.index("phi")])
    return np.array(phi), torque


def test_the_disturbance_state_makes_it_offset_free(model1):
    # a constant torque the model does not have: without the disturbance state the loop settles with the hub off its
    # target (the angle weight's gain balances d); with it the filter estimates d, the plan cancels it, the hub
    # returns to the target and the command to -d
    d = 0.2
    standing, _ = _linear_run_with_a_constant_torque_disturbance(model1, d)
    phi, torque = _linear_run_with_a_constant_torque_disturbance(model1, d, disturbance_noise=0.1)
    assert abs(standing[-100:].mean()) > 1e-3 and np.ptp(standing[-100:]) < 0.1 * abs(standing[-100:].mean())
    assert np.abs(phi[-100:]).max() < 0.02 * abs(standing[-100:].mean())
    assert abs(torque + d) < 0.05 * d


def test_a_state_noise_far_above_the_states_steps_is_the_filters_high_gain_limit(model1):
    # the default 1e-2 per state and sample against modal steps of ~1e-6: ten times more changes the gain by less
    # than 1e-3 of itself (the limit where the filter's poles sit at the model's zeros); at 1e-6 the gain is another
    gain = {sn: design_mpc(model1, state_noise=sn).estimator_gain for sn in (1e-1, 1e-2, 1e-6)}
    scale = np.abs(gain[1e-1]).max()
    assert np.abs(gain[1e-2] - gain[1e-1]).max() < 1e-3 * scale
    assert np.abs(gain[1e-6] - gain[1e-1]).max() > 0.5 * scale


@pytest.fixture(scope="module")
def long_reference(model1, ff):
    return simulate_closed_loop(model1, ff, 10.0, sample_time=0.005, noise=False)


def _innovation_response(c, ref, samples):
    """Run the filter on measurements equal to the reference for ``samples`` samples, then step every sensor's
    reading by 1 at once: with the prediction at 0 the estimate is the gain in use times that step."""
    c.reset(ref.t, np.zeros(ref.t.size), ref, 50.0)
    for k in range(samples):
        c.command(k, {s: ref.measurements[s][k] for s in c.sensors})
        c.applied(k, 0.0)
    c.command(samples, {s: ref.measurements[s][samples] + 1.0 for s in c.sensors})
    return c.estimate()


def test_the_rest_filter_s_gain_moves_from_the_design_s_to_its_own_steady_state(model1, long_reference):
    # two routes to one gain: the Kalman recursion run sample by sample from filter_switch on, and the steady state
    # of the rest noise levels' Riccati equation; with the design's own noise levels the design's steady state is
    # the recursion's fixed point, so the gain does not move (to the Riccati solution's own accuracy, about 2e-9 of
    # the gain here: process noise 1e-11 per state against sensors' 1e-12 and 1e-6)
    ones = np.ones(2)
    same = design_mpc(model1, torque_bound=50.0, state_noise=3e-6, filter_switch=0.0, rest_state_noise=3e-6,
                      blocks=(1, 5))
    z = _innovation_response(same, long_reference, 50)
    assert np.abs(z - same.estimator_gain @ ones).max() <= 1e-7 * np.abs(same.estimator_gain @ ones).max()
    rest = design_mpc(model1, torque_bound=50.0, state_noise=3e-6, filter_switch=0.0, rest_state_noise=1e-7,
                      rest_noise_std={"hub_angle": 1e-5}, blocks=(1, 5))
    want, before = rest.rest_estimator_gain @ ones, rest.estimator_gain @ ones
    assert np.abs(want - before).max() > 0.1 * np.abs(want).max()           # the two filters differ
    z = _innovation_response(rest, long_reference, 1900)
    assert np.abs(z - want).max() <= 1e-6 * np.abs(want).max()


def test_the_fade_leaves_the_loop_as_it_is_before_and_the_feedforward_alone_after(model1, soft1, ff):
    # the same seed, the same plant: up to fade_start the two runs are one; after the fade has ended the torque is
    # the feedforward's (0 after the manoeuvre's end) exactly; at the first sample after fade_start the feedback is
    # the raised cosine's factor times the unfaded controller's (the same history up to it)
    plain = simulate_closed_loop(soft1, ff, 2.4, controller=design_mpc(model1, torque_bound=50.0), seed=0)
    start, span = 2.1, 0.2
    faded = simulate_closed_loop(soft1, ff, 2.4, controller=design_mpc(model1, torque_bound=50.0, fade_start=start,
                                                                        fade_duration=span), seed=0)
    before = plain.t <= start
    assert np.abs(faded.torque[before] - plain.torque[before]).max() <= 1e-12
    assert np.all(faded.torque[faded.t >= start + span] == 0.0)
    k = int(np.flatnonzero(~before)[0])
    factor = 0.5 * (1.0 + math.cos(math.pi * (plain.t[k] - start) / span))
    assert abs(plain.torque[k]) > 1e-6
    assert faded.torque[k] == pytest.approx(factor * plain.torque[k], rel=1e-9)


def test_during_the_fade_the_torque_rate_stays_within_the_bound_plus_the_fades_own_rate(model1, soft1, ff):
    # the plan's moves stay one sequence under the rate bound and the fade scales it: the applied rate is at most
    # R + |dT| pi / (2 fade_duration) (the docstring's allowance; fading the moves twice once reached 93.6 N m/s here)
    R, start, span = 40.0, DURATION + 0.05, 0.3
    run = simulate_closed_loop(soft1, ff, DURATION + 0.5, seed=0, controller=design_mpc(
        model1, torque_bound=50.0, torque_rate_bound=R, torque_rate_weight=5.0, fade_start=start, fade_duration=span))
    t, h = run.t, run.t[1] - run.t[0]
    dT = run.torque - np.asarray(ff(t), dtype=float)
    rate = np.abs(np.diff(run.torque)) / h
    fading = (t[1:] > start) & (t[1:] <= start + span + h)
    assert rate[~fading].max() <= R * (1 + 1e-9)
    assert rate[fading].max() > R                       # the fade's own rate is there: the check can fail
    allowance = R + np.abs(dT[(t >= start - h) & (t <= start + span)]).max() * math.pi / (2 * span)
    assert rate[fading].max() <= allowance
    assert run.stats["controller"]["failures"] == 0


def test_the_tip_band_projects_the_cost_onto_the_low_modes(model1):
    from armocp.closed_loop.controller import design_linear_model
    from armocp.closed_loop.mpc import _modal_projector
    two = armocp.ArmModel(armocp.ArmParameters.paper(), (1, 2))
    A = np.asarray(design_linear_model(two, damping_ratio=0.005).A)
    w = np.sort(np.abs(np.linalg.eigvals(A)))
    band = 0.5 * (w[-1] + w[-3])                       # between the two flexible modes: the hub's and mode 1's
    P = _modal_projector(A, band)
    assert np.abs(P @ P - P).max() <= 1e-9 and np.abs(P @ A - A @ P).max() <= 1e-9 * np.abs(A).max()
    assert np.trace(P) == pytest.approx(np.count_nonzero(w < band), abs=1e-9)
    # a band above every mode is the whole tip: the same controller as none
    one, wide = (design_mpc(model1, torque_bound=50.0, tip_band=b).controller_system(0) for b in (None, 1e5))
    assert np.abs(np.asarray(one.D) - np.asarray(wide.D)).max() <= 1e-9 * np.abs(np.asarray(one.D)).max()


def test_a_scenario_mpc_is_the_mean_of_its_models_costs(model1, soft1):
    # the plan minimises the mean of the cost over the design model and each scenario: the design model given as
    # its own scenario leaves the controller as it is, and the arm 20 % softer changes it (an independent route to
    # the same mean: the Hessians of the two one-model controllers, averaged, are the scenario controller's)
    one = design_mpc(model1, torque_bound=50.0).controller_system(0)
    same = design_mpc(model1, torque_bound=50.0, scenarios=(model1,)).controller_system(0)
    for a, b in ((one.A, same.A), (one.B, same.B), (one.C, same.C), (one.D, same.D)):
        assert np.abs(np.asarray(a) - np.asarray(b)).max() <= 1e-9 * max(1.0, np.abs(np.asarray(a)).max())
    both = design_mpc(model1, torque_bound=50.0, scenarios=(soft1,))
    h_nom, h_soft = design_mpc(model1, torque_bound=50.0)._H_all, design_mpc(soft1, torque_bound=50.0)._H_all
    assert np.abs(both._H_all - 0.5 * (h_nom + h_soft)).max() <= 1e-9 * np.abs(h_nom).max()
    assert np.abs(h_soft - h_nom).max() > 1e-3 * np.abs(h_nom).max()
    with pytest.raises(InvalidArgument, match=r"scenarios\[0\] has modes \(1, 2\)"):
        design_mpc(model1, scenarios=(armocp.ArmModel(armocp.ArmParameters.paper(), (1, 2)),))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"solver": "gurobi"}, "solver='gurobi'"),
    ({"blocks": []}, "blocks=\\[\\]"),
    ({"blocks": [1, 0]}, "blocks\\[1\\]=0"),
    ({"tip_bound": -1.0}, "tip_bound=-1.0"),
    ({"disturbance_noise": -0.1}, "disturbance_noise=-0.1"),
    ({"design_damping": 1.0}, "design_damping=1.0"),
    ({"torque_noise": 0.0, "state_noise": 0.0}, "torque_noise=0 and state_noise=0"),
    ({"sensors": ("tip",)}, "sensors"),
    ({"disturbance": "hub"}, "disturbance='hub'"),
    ({"rest_state_noise": 1e-6}, "rest_state_noise=1e-06 without filter_switch"),
    ({"filter_switch": 1.0, "rest_noise_std": {"tip": 1e-6}}, "rest_noise_std="),
    ({"filter_switch": -1.0}, "filter_switch=-1.0"),
    ({"fade_duration": 0.0}, "fade_duration=0.0"),
    ({"fade_start": -1.0}, "fade_start=-1.0"),
    ({"tip_band": -5.0}, "tip_band=-5.0"),
    ({"tip_band": 1.0}, "tip_band=1.0 rad/s lies below every mode"),
])
def test_bad_input_is_refused_naming_the_key(model1, kwargs, match):
    with pytest.raises(InvalidArgument, match=match):
        design_mpc(model1, **kwargs)


def test_weights_without_a_finite_riccati_solution_are_an_analysis_error(model1):
    from armocp.errors import AnalysisError
    with pytest.raises(AnalysisError, match="Riccati equation has no finite solution"):
        design_mpc(armocp.ArmModel(armocp.ArmParameters.paper().replace(tip_mass=1.20375), (1, 2, 3, 4, 5)),
                   tip_error=1e-4, angle_error=0.003, torque_weight=0.05, design_damping=0.02)


def test_qp_solvers_are_the_ones_casadi_has():
    import casadi as ca
    assert all(ca.has_conic(name) for name in QP_SOLVERS)


def test_the_bundled_problem_runs_the_benchmarks_mpc():
    # problems/mpc.toml and benchmarks/closed_loop_mpc.py's MPC_OPTIONS are the one controller the guide's acceptance
    # table reports (run by the benchmark, armocp run mpc by the other): a value changed in one of them shows here
    import importlib.util
    import inspect
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "closed_loop_mpc.py"
    if not path.is_file():
        pytest.skip("benchmarks/ is not beside the tests")
    spec = importlib.util.spec_from_file_location("closed_loop_mpc", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    defaults = {k: p.default for k, p in inspect.signature(design_mpc).parameters.items()}
    controller = load_problem("mpc").options["mpc"]["controller"]
    assert {k: controller.get(k, defaults[k]) for k in bench.MPC_OPTIONS} == bench.MPC_OPTIONS
    # and the other way: what the file sets beyond MPC_OPTIONS is what the benchmark's design_mpc defaults to
    assert {k: v for k, v in controller.items() if k not in bench.MPC_OPTIONS} == {
        k: defaults.get(k, "not a design_mpc argument") for k in controller if k not in bench.MPC_OPTIONS}
    assert bench.MPC_OPTIONS["torque_bound"] == controller["torque_bound"] == 10.0


_PROBLEM = """
[problem]
name = "mpc_small"
task = "mpc"
[parameters]
preset = "paper"
[model]
modes = [1]
[ocp]
angle_deg = 22.5
duration = 2.0
[mpc]
torque_bound = 40.0
delay = 0.5
window = 0.5
blocks = [1, 1, 1, 5, 5, 20, 20]
[mpc.plant]
modes = [1, 2]
rigidity_factor = 0.9
damping_ratio = 0.005
"""


@pytest.mark.slow
def test_the_task_runs_and_writes_its_files(tmp_path):
    path = tmp_path / "mpc_small.toml"
    path.write_text(_PROBLEM)
    summary = armocp.tasks.run_problem(path, tmp_path / "out")
    s = summary["mpc"]
    assert s["status"] == "done" and [r["configuration"] for r in s["rows"]] == ["feedforward", "mpc"]
    assert s["plant_peaks"]["torque_Nm"] <= 40.0 and s["controller"]["failures"] == 0
    for name in ("mpc.csv", "mpc.npz", "mpc.png", "summary.json"):
        assert (tmp_path / "out" / name).is_file()
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["mpc"]["solver"] == "qpoases"


@pytest.mark.parametrize(("line", "match"), [
    ("solver = 'hpipm'", "mpc.solver"),
    ("blocks = [1, 0]", r"mpc.blocks\[1\]"),
    ("tip_bound = 0.0", "mpc.tip_bound"),
    ("sample_time = -1.0", "mpc.sample_time"),
    ("unknown_key = 1.0", "unknown_key"),
    ("t_end = -1.0", "mpc.t_end"),
    ("fade_duration = 0.0", "mpc.fade_duration"),
])
def test_bad_problem_keys_are_refused_naming_them(tmp_path, line, match):
    path = tmp_path / "bad.toml"
    text = _PROBLEM.replace("blocks = [1, 1, 1, 5, 5, 20, 20]\n", "")
    path.write_text(text.replace("[mpc]\n", f"[mpc]\n{line}\n"))
    with pytest.raises(ProblemError, match=match):
        load_problem(path)


def test_loop_analysis_closes_the_unconstrained_mpc_and_refuses_a_controller_without_a_linear_model(model1):
    from armocp.closed_loop import SampledController, loop_analysis

    c = design_mpc(model1)
    a = loop_analysis(c, model1)
    # the loop holds the controller's own states beside the plant's (the hub, the arm mode, the base)
    assert a.poles.size > c.controller_system().nstates and np.all(np.isfinite(a.poles))
    assert np.isclose(a.largest_pole_magnitude, np.abs(a.poles).max()) and "max |z|" in a.message

    class NoModel(SampledController):
        sample_time, sensors, noise_std = 0.005, ("hub_angle",), (1e-6,)

        def reset(self, t, feedforward, reference, torque_bound):
            pass

        def command(self, k, measured):
            return 0.0

    with pytest.raises(InvalidType, match="SampledController with controller_system"):
        loop_analysis(NoModel(), model1)
