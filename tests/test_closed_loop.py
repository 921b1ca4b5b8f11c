"""Feedback around the optimal trajectory (armocp.closed_loop): design, loop analysis, nonlinear closed loop."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest

import armocp
from armocp.closed_loop import (
    SENSORS,
    closed_loop_metrics,
    compare_closed_loop,
    design_linear_model,
    design_tracking_controller,
    loop_analysis,
    pd_hub_controller,
    simulate_closed_loop,
    spillover_plant,
    torque_pulse,
)
from armocp.errors import InvalidArgument, InvalidType

ANGLE, DURATION = math.radians(22.5), 5.0


@pytest.fixture(scope="module")
def model1():
    return armocp.ArmModel(armocp.ArmParameters.paper(), (1,))


@pytest.fixture(scope="module")
def ctrl1(model1):
    return design_tracking_controller(model1)


@pytest.fixture(scope="module")
def payload3():
    p = armocp.ArmParameters.paper()
    return armocp.ArmModel(p.replace(tip_mass=0.15 * p.arm_mass).with_rigidity_error(0.8), (1, 2, 3))


@pytest.fixture(scope="module")
def cycloid(model1):
    return armocp.cycloidal_torque(model1, angle=ANGLE, duration=DURATION)


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, match", [
    (dict(noise_std={"hub_angle": -1e-6}), r"noise_std\['hub_angle'\]=-1e-06"),
    (dict(noise_std={"hub_angle": 0.0}), r"noise_std\['hub_angle'\]=0.0"),
    (dict(noise_std={"tip": 1e-3}), r"names \['tip'\]"),
    (dict(sensors=()), r"sensors=\(\) has no measurement"),
    (dict(sensors=("hub_angle", "strain")), r"sensors='strain' is not a choice; allowed: 'hub_angle', 'root_moment'"),
    (dict(sensors="hub_angle"), r"not a sequence of sensor names"),
    (dict(sensors=("hub_angle", "hub_angle")), r"names a sensor twice"),
    (dict(sample_time=0.0), r"sample_time=0.0 is out of range; allowed: \(0, inf\) s"),
    (dict(sample_time=-0.01), r"sample_time=-0.01 is out of range"),
    (dict(tip_error=0.0), r"tip_error=0.0"),
    (dict(rolloff=-1.0), r"rolloff=-1.0"),
    (dict(tip_rate_error=0.0), r"tip_rate_error=0.0"),
    (dict(method="hinf"), r"method='hinf' is not a choice"),
    (dict(Q=np.eye(3)), r"Q of shape \(3, 3\)"),
    (dict(R=[[-1.0]]), r"R is not symmetric positive semi-definite"),
    (dict(gain=[1.0, 2.0]), r"gain of shape \(2,\)"),
    (dict(torque_noise=0.0, state_noise=0.0), r"torque_noise=0 and state_noise=0"),
    (dict(tip_error=1e-300), r"tip_error=1e-300 m: its Bryson weight 1/tip_error\^2 is not a finite positive number"),
    (dict(torque_weight=1e200), r"torque_weight=1e\+200 N m: its Bryson weight"),
    (dict(torque_weight=1e-200), r"torque_weight=1e-200 N m: its Bryson weight"),
])
def test_design_refuses_bad_input_naming_it(model1, kwargs, match):
    with pytest.raises(InvalidArgument, match=match):
        design_tracking_controller(model1, **kwargs)


def test_unobservable_measurement_set_is_refused_naming_the_problem(model1):
    """The root moment alone does not see the hub's rigid-body angle."""
    with pytest.raises(InvalidArgument, match=r"observability matrix has rank 2 of 4; unobservable mode\(s\): .*phi"):
        design_tracking_controller(model1, sensors=("root_moment",))



@pytest.mark.parametrize("sample_time", [1e-4, 5e-3, 5e-2])
def test_observability_is_decided_on_the_modes_not_on_a_sampled_rank(payload3, sample_time):
    """At 10 kHz the sampled observability matrix's numerical rank refused the rigid-body angle of a 3-mode arm
    measured by its encoder; the PBH test does not depend on the sample rate. The strain gauge alone still
    misses the rigid-body angle and rate: rank 6 of 8 at every rate."""
    ctrl = design_tracking_controller(payload3, sample_time=sample_time)
    assert ctrl.state_names[0] == "phi" and ctrl.status in ("stable", "unstable")
    with pytest.raises(InvalidArgument, match=r"rank 6 of 8; unobservable mode\(s\): 0 rad/s \(mostly phi"):
        design_tracking_controller(payload3, sample_time=sample_time, sensors=("root_moment",))


def test_a_sample_time_that_aliases_a_mode_onto_itself_is_refused(model1):
    """Sampling at exactly twice a mode's frequency puts both eigenvalues of the pair on z = -1."""
    w = np.abs(np.linalg.eigvals(design_linear_model(model1).A).imag).max()
    with pytest.raises(InvalidArgument, match=r"sample_time=.* aliases the modes at .* rad/s onto one discrete pole"):
        design_tracking_controller(model1, sample_time=math.pi / w)

def test_design_refuses_a_model_that_is_not_one():
    with pytest.raises(InvalidType, match="model must be ArmModel"):
        design_tracking_controller("arm")


def test_a_riccati_equation_that_scipy_cannot_reorder_is_an_analysis_error(model1):
    """A prescribed degree of stability of 1e4 /s: scipy's Schur reordering fails (a ValueError inside
    control.dlqr); the design says which equation and which options."""
    from armocp.errors import AnalysisError

    with pytest.raises(AnalysisError, match=r"the LQR gain's Riccati equation has no finite solution .* decay_rate=10000"):
        design_tracking_controller(model1, decay_rate=1e4)


def test_the_analysis_and_metrics_refuse_arguments_of_the_wrong_type(model1, ctrl1, cycloid):
    pd = pd_hub_controller(model1)
    with pytest.raises(InvalidType, match="controller must be a TrackingController or a SampledController"):
        loop_analysis(pd, model1)
    with pytest.raises(InvalidType, match="controller must be TrackingController"):
        compare_closed_loop(pd, model1, cycloid, DURATION, ANGLE)
    with pytest.raises(InvalidType, match="plant must be ArmModel"):
        compare_closed_loop(ctrl1, "arm", cycloid, DURATION, ANGLE)
    with pytest.raises(InvalidType, match="run must be ClosedLoopRun"):
        closed_loop_metrics(None, 1.0, 0.1)
    with pytest.raises(InvalidType, match="reference must be ClosedLoopRun"):
        simulate_closed_loop(model1, cycloid, 0.1, controller=ctrl1, reference="x")


def test_a_comparison_whose_window_ends_between_samples_runs_to_the_next_sample(model1, cycloid):
    """t_end + delay + window = 0.404 s is 67.3 samples of 6 ms: the runs go on to the 68th, 0.408 s (they stopped
    at the nearest, 0.402 s, before the window's end, and the metrics refused them)."""
    ctrl = design_tracking_controller(model1, sample_time=0.006)
    cmp = compare_closed_loop(ctrl, model1, cycloid, 0.3, 0.0, delay=0.0, window=0.104)
    assert all(r.t[-1] == pytest.approx(0.408) for r in cmp.runs)
    assert all(np.isfinite(row.residual_tip) for row in cmp.rows)


@pytest.mark.parametrize("kwargs, match", [
    (dict(torque_bound=0.0), r"torque_bound=0.0 is out of range"),
    (dict(torque_bound=-5.0), r"torque_bound=-5.0 is out of range"),
    (dict(t_final=0.0), r"t_final=0.0"),
    (dict(sample_time=0.01), r"sample_time=0.01 differs from the controller's 0.005"),
    (dict(seed=-1), r"seed=-1 is out of range"),
])
def test_simulation_refuses_bad_input_naming_it(model1, ctrl1, cycloid, kwargs, match):
    args = dict(t_final=1.0, controller=ctrl1)
    args.update(kwargs)
    t_final = args.pop("t_final")
    with pytest.raises(InvalidArgument, match=match):
        simulate_closed_loop(model1, cycloid, t_final, **args)


@pytest.mark.parametrize("feedforward, disturbance, match", [
    (lambda t: float("nan"), None, r"the feedforward torque is nan at the sample t = 0 s"),
    (0.0, lambda t: math.inf if t > 0.02 else 0.0, r"the disturbance torque is inf at the sample t = 0.025 s"),
])
def test_a_torque_that_is_not_finite_is_named_before_the_run(model1, ctrl1, feedforward, disturbance, match):
    with pytest.raises(InvalidArgument, match=match):
        simulate_closed_loop(model1, feedforward, 0.05, controller=ctrl1, disturbance=disturbance)


def test_a_run_needs_one_sample_after_its_start_and_a_controller_state_is_a_pair(model1, ctrl1):
    with pytest.raises(InvalidArgument, match=r"t_final=0.1 s is less than half a sample time \(0.3 s\)"):
        simulate_closed_loop(model1, 1.0, 0.1, sample_time=0.3)
    with pytest.raises(InvalidArgument, match=r"controller_state must be a pair"):
        simulate_closed_loop(model1, 1.0, 0.05, controller=ctrl1, controller_state=(np.zeros(4),))


def test_simulation_needs_a_sample_time_without_a_controller(model1, cycloid):
    with pytest.raises(InvalidArgument, match="sample_time=None without a controller"):
        simulate_closed_loop(model1, cycloid, 1.0)


def test_pd_refuses_bad_input(model1):
    with pytest.raises(InvalidArgument, match=r"damping_ratio=0.0 is out of range"):
        pd_hub_controller(model1, damping_ratio=0.0)
    with pytest.raises(InvalidArgument, match=r"bandwidth=-1.0"):
        pd_hub_controller(model1, bandwidth=-1.0)


# --------------------------------------------------------------------------- the design
def test_lqr_gain_is_control_dlqr_on_the_zoh_model(model1):
    """Without the roll-off filter the gain is control.dlqr's on the c2d model; the Kalman gains are dlqe's."""
    ctrl = design_tracking_controller(model1, rolloff=None, sample_time=0.01, decay_rate=0.0)
    sys = design_linear_model(model1)
    d = control.c2d(sys, 0.01, "zoh")
    K, _, _ = control.dlqr(d.A, d.B, ctrl.Q, ctrl.R)
    np.testing.assert_allclose(ctrl.gain, np.ravel(K), rtol=1e-9)
    np.testing.assert_allclose(ctrl.A_d, d.A, rtol=1e-12, atol=1e-15)
    n = sys.nstates
    L, _, _ = control.dlqe(d.A, np.hstack([d.B, np.eye(n)]), ctrl.C,
                           np.diag([0.75**2] + [0.04**2] * n), np.diag(np.square(ctrl.noise_std)))
    np.testing.assert_allclose(ctrl.predictor_gain, L, rtol=1e-8)
    np.testing.assert_allclose(ctrl.A_d @ ctrl.estimator_gain, L, rtol=1e-8)



@pytest.mark.parametrize("torque_noise, decay_rate", [(1e3, 1.35), (1e4, 0.0), (0.75, 1.35)])
def test_kalman_gain_is_the_riccati_solution_for_any_process_noise(payload3, torque_noise, decay_rate):
    """The predictor gain solves the filter's Riccati equation (scipy), also where the process noise is large
    enough that control.dlqe's own G QN G' fails its absolute symmetry test (torque_noise 1e3 on this arm did)."""
    import scipy.linalg

    ctrl = design_tracking_controller(payload3, torque_noise=torque_noise, decay_rate=decay_rate)
    rho = math.exp(-decay_rate * ctrl.sample_time)
    n = ctrl.A_d.shape[0]
    G = np.hstack([ctrl.B_d, np.eye(n)])
    W = G @ np.diag([torque_noise**2] + [0.04**2] * n) @ G.T
    RN = np.diag(np.square(ctrl.noise_std))
    A = ctrl.A_d / rho
    P = scipy.linalg.solve_discrete_are(A.T, ctrl.C.T, 0.5 * (W + W.T) / rho**2, RN)
    L = A @ P @ ctrl.C.T @ np.linalg.inv(ctrl.C @ P @ ctrl.C.T + RN)
    np.testing.assert_allclose(ctrl.A_d @ ctrl.estimator_gain / rho, L, rtol=1e-6, atol=1e-9 * np.abs(L).max())
    assert ctrl.stable


def test_weights_without_a_riccati_solution_are_an_analysis_error_naming_them(model1):
    """Weights many decades apart (found by a random probe of the options) leave the LQR Riccati equation
    without a finite solution: an AnalysisError that names the options, not numpy's LinAlgError."""
    from armocp.errors import AnalysisError

    with pytest.raises(AnalysisError, match=r"the LQR gain's Riccati equation has no finite solution .*tip_error=5"):
        design_tracking_controller(model1, tip_error=5.736491122002766e-08, angle_error=6.2337, tip_rate_error=0.04664,
                                   torque_weight=12.03, rolloff=178.98, torque_noise=5.9468e-06, state_noise=2.6228,
                                   decay_rate=4.1803, sample_time=0.0015045)

def test_bryson_weights_are_in_physical_units(model1):
    """Q = C_tip' C_tip / tip^2 + C_phi' C_phi / angle^2 and R = 1 / T^2."""
    ctrl = design_tracking_controller(model1, rolloff=None, tip_error=2e-3, angle_error=1e-3, tip_rate_error=None,
                                      torque_weight=10.0)
    sys = design_linear_model(model1)
    C = sys.C
    np.testing.assert_allclose(ctrl.Q, np.outer(C[0], C[0]) / 2e-3**2 + np.outer(C[1], C[1]) / 1e-3**2)
    np.testing.assert_allclose(ctrl.R, [[0.01]])
    rated = design_tracking_controller(model1, rolloff=None, tip_error=2e-3, angle_error=1e-3, tip_rate_error=0.1,
                                       torque_weight=10.0)
    cv = C[0] @ sys.A                       # the tip's rate: l sum q_i_dot
    np.testing.assert_allclose(cv[2:], C[0][:2])
    np.testing.assert_allclose(rated.Q - ctrl.Q, np.outer(cv, cv) / 0.1**2)


def test_design_model_states_are_the_design_models_without_the_base(model1):
    sys = design_linear_model(model1)
    assert tuple(sys.state_labels) == ("phi", "q1", "phi_dot", "q1_dot")
    assert tuple(sys.output_labels) == ("tip_deflection", "hub_angle", "root_moment")
    np.testing.assert_allclose(sys.C[1], [1, 0, 0, 0])       # the hub angle is phi itself


def test_default_design_is_stable_with_its_poles_and_margins_in_units(ctrl1):
    an = ctrl1.analysis
    assert ctrl1.status == "stable" and ctrl1.stable and an.stable
    assert an.largest_pole_magnitude < 1
    assert np.all(np.abs(an.poles) < 1)
    np.testing.assert_allclose(an.frequencies, np.abs(np.log(an.poles.astype(complex))) / ctrl1.sample_time)
    assert np.all((an.damping_ratios > 0) & (an.damping_ratios <= 1 + 1e-12))
    assert np.isfinite(an.phase_margin_deg) and np.isfinite(an.gain_margin_db)
    assert an.decoupled_states == ("X", "X_dot") or an.decoupled_states == ("r", "r_dot")
    assert "dB" in an.message and "deg" in an.message and "rad/s" in an.message
    assert "freq [rad/s]" in an.table()


@pytest.mark.parametrize("kwargs", [
    dict(method="continuous", sample_time=0.3),          # control.lqr emulated far too slowly
    "positive feedback",
], ids=["emulated-at-0.3s", "positive-feedback"])
def test_an_unstable_design_is_reported_not_raised(model1, ctrl1, kwargs):
    if kwargs == "positive feedback":
        ctrl = design_tracking_controller(model1, gain=-ctrl1.gain)
    else:
        ctrl = design_tracking_controller(model1, **kwargs)
    assert ctrl.status == "unstable" and not ctrl.stable
    assert "UNSTABLE" in ctrl.message and ctrl.analysis.largest_pole_magnitude >= 1


@pytest.mark.parametrize("sample_time, rolloff", [(0.001, 160.0), (0.002, 160.0), (0.005, None)],
                         ids=["1ms", "2ms", "5ms-no-rolloff"])
def test_spillover_into_the_undamped_compliant_base_is_reported_with_the_mode_it_grows(model1, sample_time, rolloff):
    """The design model residualises the compliant base, whose tangential mode (734.7 rad/s on one mode) nothing
    damps: at 1 and 2 ms, or at 5 ms without the roll-off filter, the loop makes it grow very slowly. The design
    says so, naming the plant's open-loop mode at its own frequency (at 5 ms the pole's alias is 518 rad/s) and
    that the design model lacks it; on a rigid base the same design is stable."""
    ctrl = design_tracking_controller(model1, sample_time=sample_time, rolloff=rolloff)
    an = ctrl.analysis
    assert ctrl.status == "unstable" and 1.0 < an.largest_pole_magnitude < 1.0 + 1e-3
    open_loop = np.abs(np.linalg.eigvals(np.asarray(armocp.linearize(model1, 0.0, hub="free").A)))
    design = np.abs(np.linalg.eigvals(np.asarray(design_linear_model(model1).A)))
    assert np.min(np.abs(open_loop - an.largest_pole_open_loop_frequency)) < 1e-9 * an.largest_pole_open_loop_frequency
    assert an.largest_pole_open_loop_frequency > 10 * design.max()          # not an arm mode: the base's
    assert not an.largest_pole_in_design_model
    assert f"open-loop mode at {an.largest_pole_open_loop_frequency:.4g} rad/s" in ctrl.message
    assert "compliant base" in ctrl.message and "sample time" in ctrl.message
    rigid = armocp.ArmModel(model1.params.replace(S1=math.inf, S2=math.inf), model1.modes)
    assert design_tracking_controller(rigid, sample_time=sample_time, rolloff=rolloff).stable


@pytest.mark.parametrize("sample_time, top", [(0.005, 10), (0.002, 15), (0.001, 21), (0.05, 5)])
def test_the_spillover_plant_has_every_arm_mode_up_to_twice_the_nyquist_frequency(sample_time, top):
    """Modes 1 ... n, n the first clamped-free mode with beta p_n^2 > 2 pi / T_s, at least the plant's top + 2."""
    from armocp.modes import cantilever_root
    p = armocp.ArmParameters.paper()
    rich = spillover_plant(armocp.ArmModel(p, (1, 2, 3)), sample_time)
    assert rich.modes == tuple(range(1, top + 1)) and rich.params == p
    nyquist = math.pi / sample_time
    assert p.beta * cantilever_root(top) ** 2 > 2 * nyquist or top == 3 + 2
    assert p.beta * cantilever_root(top - 1) ** 2 <= 2 * nyquist or top == 3 + 2
    assert spillover_plant(armocp.ArmModel(p, tuple(range(1, 13))), 0.05).modes == tuple(range(1, 15))
    assert len(spillover_plant(armocp.ArmModel(p, (1,)), 1e-5).modes) == armocp.closed_loop.margins.SPILLOVER_MAX_MODE
    with pytest.raises(InvalidArgument, match="sample_time"):
        spillover_plant(rich, 0.0)


def test_a_loop_stable_on_a_five_mode_plant_grows_in_mode_seven_and_a_little_damping_removes_it():
    """The default design on modes 1-3 of the payload arm (m_t = 0.1 m_b), 5 ms: stable on the undamped 5-mode
    plant, but on the undamped plant with every mode up to twice the Nyquist frequency (1-10) the seventh arm mode
    (603 rad/s, below the 628 rad/s Nyquist frequency) grows at |z| = 1.0032 (0.64 /s: it doubles in about a second).
    The 5-mode plant hides it. With 0.2 % modal damping in the plant, which a real arm has and more, it decays."""
    p = armocp.ArmParameters.paper()
    payload = p.replace(tip_mass=0.1 * p.arm_mass)
    ctrl = design_tracking_controller(armocp.ArmModel(payload, (1, 2, 3)))
    assert ctrl.stable and loop_analysis(ctrl, armocp.ArmModel(payload, (1, 2, 3, 4, 5))).stable
    rich = spillover_plant(armocp.ArmModel(payload, (1, 2, 3, 4, 5)), ctrl.sample_time)
    assert rich.modes == tuple(range(1, 11))
    an = loop_analysis(ctrl, rich)
    assert not an.stable and not an.largest_pole_in_design_model
    assert 1.002 < an.largest_pole_magnitude < 1.005
    seventh = np.sort(np.abs(np.linalg.eigvals(np.asarray(armocp.linearize(rich, 0.0, hub="free").A))))
    assert abs(an.largest_pole_open_loop_frequency - 603.0) < 5.0 and an.largest_pole_open_loop_frequency < math.pi / 0.005
    assert np.min(np.abs(seventh - an.largest_pole_open_loop_frequency)) < 1e-6 * an.largest_pole_open_loop_frequency
    damped = armocp.ArmModel(payload.replace(damping_ratio=0.002), rich.modes)
    assert loop_analysis(ctrl, damped).stable


def test_at_the_default_sample_time_the_base_mode_is_the_slowest_pole_and_decays(model1, ctrl1):
    """At 5 ms the same undamped base mode is the loop's slowest pole, barely damped (zeta ~ 2e-5) but decaying,
    and the design does not warn; on a rigid base the slowest pole is one the design model has."""
    an = ctrl1.analysis
    assert ctrl1.stable and not an.largest_pole_in_design_model and an.largest_pole_open_loop_frequency > 700.0
    assert 0.0 < an.damping_ratios[np.argmax(np.abs(an.poles))] < 1e-3
    assert "compliant base" not in ctrl1.message
    rigid = design_tracking_controller(armocp.ArmModel(model1.params.replace(S1=math.inf, S2=math.inf), model1.modes))
    assert rigid.stable and rigid.analysis.largest_pole_in_design_model


def test_pd_is_tuned_on_the_rigid_hub_below_the_first_flexible_frequency(model1):
    pd = pd_hub_controller(model1)
    J = model1.params.rigid_inertia
    w1 = np.abs(np.linalg.eigvals(design_linear_model(model1).A)).max()     # one mode: its frequency
    assert pd.bandwidth == pytest.approx(w1 / 4)
    assert pd.kp == pytest.approx(J * pd.bandwidth**2) and pd.kd == pytest.approx(1.4 * pd.bandwidth * J)


# --------------------------------------------------------------------------- the loop on the nonlinear model
def test_nominal_plant_without_noise_tracks_the_reference(model1, ctrl1, cycloid):
    """On its own design model, without noise, the loop leaves the feedforward alone: the estimate stays ~0."""
    ref = simulate_closed_loop(model1, cycloid, 6.0, sample_time=ctrl1.sample_time, noise=False)
    run = simulate_closed_loop(model1, cycloid, 6.0, controller=ctrl1, reference=ref, noise=False)
    assert run.success and run.configuration == "lqg"
    scale = np.abs(ref.tip_deflection).max()
    assert np.abs(run.tip_deflection - ref.tip_deflection).max() < 1e-6 * scale
    assert np.abs(run.hub_angle - ref.hub_angle).max() < 1e-8
    assert np.abs(run.torque - cycloid(run.t)).max() < 1e-6 * np.abs(run.torque).max()


def test_feedback_rejects_a_disturbance_with_the_right_sign(model1, ctrl1, cycloid):
    """A 1 N m, 0.2 s torque pulse after the manoeuvre: the loop brings the hub back (a sign error would drive
    it away) and leaves less vibration than feedforward alone (whose late tip also holds the cycloid's residual)."""
    pulse = torque_pulse(1.0, 5.5, 0.2)
    common = dict(sample_time=ctrl1.sample_time, disturbance=pulse, noise=False)
    ref = simulate_closed_loop(model1, cycloid, 9.0, sample_time=ctrl1.sample_time, noise=False)
    ff = simulate_closed_loop(model1, cycloid, 9.0, **common)
    fb = simulate_closed_loop(model1, cycloid, 9.0, controller=ctrl1, reference=ref, **common)
    late = ff.t >= 8.0
    err = np.abs(fb.hub_angle[late] - ANGLE)
    assert err.max() < 0.2 * np.abs(ff.hub_angle[late] - ANGLE).max()
    assert err[-1] < 0.2 * err[0]                    # on its way back, at the loop's ~1/s
    assert np.abs(fb.tip_deflection[late]).max() < 0.5 * np.abs(ff.tip_deflection[late]).max()
    assert np.all(ff.disturbance[(ff.t >= 5.5) & (ff.t < 5.7 - 1e-9)] == 1.0) and ff.disturbance[-1] == 0.0


def test_torque_bound_is_held(model1, ctrl1, cycloid):
    run = simulate_closed_loop(model1, cycloid, 2.0, controller=ctrl1, torque_bound=1.0)
    assert np.abs(run.torque).max() <= 1.0
    assert run.saturated_samples > 0


def test_same_seed_same_noise(model1, ctrl1, cycloid):
    a = simulate_closed_loop(model1, cycloid, 0.5, controller=ctrl1, seed=3)
    b = simulate_closed_loop(model1, cycloid, 0.5, controller=ctrl1, seed=3)
    c = simulate_closed_loop(model1, cycloid, 0.5, controller=ctrl1, seed=4)
    np.testing.assert_array_equal(a.measurements["hub_angle"], b.measurements["hub_angle"])
    assert not np.array_equal(a.measurements["hub_angle"], c.measurements["hub_angle"])
    noise = a.measurements["hub_angle"] - a.hub_angle
    assert 0.3 * SENSORS["hub_angle"][1] < noise.std() < 3 * SENSORS["hub_angle"][1]


def test_metrics_follow_their_definitions(model1, ctrl1, cycloid):
    run = simulate_closed_loop(model1, cycloid, 8.0, sample_time=ctrl1.sample_time, noise=False)
    m = closed_loop_metrics(run, 5.0, ANGLE)
    tip = np.abs(run.tip_deflection)
    assert m.residual_tip == tip[(run.t >= 6.0 - 1e-9) & (run.t <= 8.0 + 1e-9)].max()
    assert m.settling_band == pytest.approx(0.01 * tip.max())
    assert m.settling_time == math.inf              # feedforward alone on one mode: the cycloid's residual stays
    assert m.peak_torque == np.abs(run.torque).max()
    assert m.final_angle_error == run.hub_angle[-1] - ANGLE
    with pytest.raises(InvalidArgument, match="before the residual's window ends"):
        closed_loop_metrics(run, 5.0, ANGLE, window=5.0)
    with pytest.raises(InvalidArgument, match=r"window=0.001 s holds no sample time .* allowed: window >= the sample"):
        closed_loop_metrics(run, 5.0, ANGLE, delay=0.0021, window=0.001)


def test_comparison_table_has_the_four_configurations(model1, ctrl1):
    """The table's rows, texts and ratios (on a 1 s cycloid, the rows compared over 0.1-0.3 s after its end)."""
    short = armocp.cycloidal_torque(model1, angle=ANGLE, duration=1.0)
    cmp = compare_closed_loop(ctrl1, model1, short, 1.0, ANGLE, torque_bound=10.0, delay=0.1, window=0.2)
    assert [r.configuration for r in cmp.rows] == ["feedforward", "pd", "lqg", "collocated"]
    text = cmp.table()
    assert "FF alone" in text and "PD alone" in text and "FF + LQR/Kalman" in text and "FF + collocated" in text
    assert "[N m]" in text
    assert all(dataclasses.is_dataclass(r) for r in cmp.rows)
    assert cmp.improvement == cmp.rows[0].residual_tip / cmp.rows[2].residual_tip
    assert cmp.collocated_improvement == cmp.rows[0].residual_tip / cmp.rows[3].residual_tip
    assert cmp.collocated.noise_std == ctrl1.noise_std          # the same sensors as the LQR/Kalman row
    assert cmp.pd.noise_std == dict(zip(ctrl1.sensors, ctrl1.noise_std))["hub_angle"]   # the same encoder


def test_the_default_pd_row_reads_the_controllers_encoder_or_the_default_one(model1):
    from armocp.closed_loop import SENSORS
    for sensors, noise, expected in ((("hub_angle", "root_moment"), {"hub_angle": 1e-2}, 1e-2),
                                     (("hub_angle",), None, SENSORS["hub_angle"][1])):
        ctrl = design_tracking_controller(model1, sensors=sensors, noise_std=noise)
        cmp = compare_closed_loop(ctrl, model1, 0.0, 0.1, 0.0, delay=0.0, window=0.05)
        assert cmp.pd.noise_std == expected


# --------------------------------------------------------------------------- the acceptance cases
# The loops designed on three modes and run on five-mode plants with model error (EI -20 % with the base half as
# stiff: the default loop >= 5x below the torque alone, DAMPING_FIRST >= 50x and, with precision sensors, >= 100x;
# the payload 50 % heavier with EI -20 %: the torque alone > 1e-2 rad short of the angle, the default loop on it, the
# adaptive loop with precision sensors >= 100x; both: the loops stable on the plant and within |T| <= 10 N m, no
# fixed loop at 100x with the default sensors) are the acceptance figures at their size:
# benchmarks/closed_loop_acceptance.py checks each of those bars. The mechanism stays here on one mode (the loop on
# the nonlinear model, the disturbance, the torque bound, the metrics, the comparison table) and in
# tests/test_closed_loop_adaptive.py (the heavier, softer arm: the torque alone short of the angle, the adaptive loop
# on it to 1e-4 rad and at 100x).
# The adaptive loop's 100x on the converged damped plant (modes 1-11: a three-mode design with the plant's damping,
# and a five-mode undamped design that fits it) is a study's figure: benchmarks/closed_loop_converged_plant.py
# prints it and says whether the bar is met. The mechanism stays here and in tests/test_closed_loop_adaptive.py; the
# five-mode fit on the eleven-mode plant also runs as the bundled problem closed_loop_adaptive
# (benchmarks/closed_loop_adaptive_problem.py).
