"""The collocated loop: passive in continuous time, its sampled law, stability on an undamped many-mode plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

import armocp
from armocp.closed_loop import (
    CollocatedController,
    collocated_controller,
    compare_closed_loop,
    design_tracking_controller,
    simulate_closed_loop,
    torque_pulse,
)
from armocp.closed_loop.collocated import base_mode_frequencies
from armocp.errors import InvalidArgument, InvalidType

P = armocp.ArmParameters.paper()


@pytest.fixture(scope="module")
def design():
    return armocp.ArmModel(P, (1, 2, 3))


def _linear(model):
    sys = armocp.linearize(model, 0.0, hub="free")
    labels = list(sys.output_labels)
    return np.asarray(sys.A), np.asarray(sys.B), {o: np.asarray(sys.C)[labels.index(o)] for o in labels}


def test_the_continuous_hub_loop_is_passive_on_an_undamped_many_mode_plant():
    """T = -k_p theta - k_d theta_dot on the undamped 13-mode plant with a compliant base: dV/dt = -k_d theta_dot^2,
    so no closed-loop pole has a positive real part, and those the hub moves are damped, at any gains."""
    plant = armocp.ArmModel(P.with_rigidity_error(0.8).replace(tip_mass=1.8), tuple(range(1, 14)))
    A, B, C = _linear(plant)
    for kp, kd in ((1.0, 6.0), (300.0, 0.5), (1e4, 2e3)):
        hub_speed = C["hub_angle"] @ A                     # theta is a state: theta_dot = C_theta A x
        s = np.linalg.eigvals(A - B @ (kp * C["hub_angle"] + kd * hub_speed)[None, :])
        assert s.real.max() <= 1e-9 * np.abs(s).max()
        # every pole off the imaginary axis but those the loop cannot reach (the radial base mode at rest)
        assert np.sum(np.abs(s.real) <= 1e-9 * np.abs(s)) <= 2


def test_the_sampled_law_and_its_state_space_give_the_same_torque(design):
    """command() and controller_system() are two routes to one law: the same torque for the same readings."""
    ctrl = collocated_controller(design, rate_delay=2)
    rng = np.random.default_rng(4)
    n = 50
    theta, moment = rng.normal(0, 1e-3, n), rng.normal(0, 0.1, n)
    ff = rng.normal(0, 1.0, n)

    class Ref:
        measurements = {"hub_angle": np.zeros(n), "root_moment": np.zeros(n)}

    ctrl.reset(np.arange(n) * ctrl.sample_time, ff, Ref, math.inf)
    direct = np.array([ctrl.command(k, {"hub_angle": theta[k], "root_moment": moment[k]}) for k in range(n)]) - ff
    ss = ctrl.controller_system()
    x = np.zeros(ss.A.shape[0])
    via = np.zeros(n)
    for k in range(n):
        y = np.array([theta[k], moment[k]])
        via[k] = float((ss.C @ x + ss.D @ y)[0])
        x = ss.A @ x + ss.B @ y
    np.testing.assert_allclose(direct, via, rtol=1e-12, atol=1e-12)


def test_the_hold_and_the_difference_take_the_rate_terms_damping_away_above_a_quarter_of_the_sample_rate(design):
    """The band where the hub term damps: Im(C e^{-j Omega/2}) = (2 k_d / T_s) sin(Omega/2) cos(Omega) for a pure
    backward difference, which changes sign at pi / (2 T_s); a sample of delay moves it to pi / (4 T_s)."""
    Ts = 0.005
    w = np.array([0.9, 1.1]) * math.pi / (2 * Ts)
    c0 = collocated_controller(design, hub_gain=0.0, rate_gain=5.0, rate_delay=0)
    band = c0.damping_band(w)
    assert band[0] > 0 > band[1]
    np.testing.assert_allclose(band, 2 * 5.0 / Ts * np.sin(w * Ts / 2) * np.cos(w * Ts), rtol=1e-12)
    c1 = collocated_controller(design, hub_gain=0.0, rate_gain=5.0, rate_delay=1)
    band = c1.damping_band(np.array([0.9, 1.1]) * math.pi / (4 * Ts))
    assert band[0] > 0 > band[1]


def test_the_default_loop_is_stable_on_the_undamped_thirteen_mode_arm_where_the_unshaped_moment_term_pumps_the_base(
        design):
    """Table 1 with modes 1-13, no damping: the gauge reads the compliant base's tangential mode with the sign opposite
    to an arm mode's, so the moment term unshaped (base_frequencies=()) pumps it; shaped to do no work there, the loop
    is stable, and the LQR/Kalman loop is not (spillover into the seventh arm mode)."""
    plant = armocp.ArmModel(P, tuple(range(1, 14)))
    assert collocated_controller(design).analysis(plant).stable
    a = collocated_controller(design, base_frequencies=()).analysis(plant)
    assert not a.stable and not a.largest_pole_in_design_model
    assert abs(a.largest_pole_open_loop_frequency - base_mode_frequencies(design, 0.005)[0]) < 1.0
    assert not armocp.closed_loop.loop_analysis(design_tracking_controller(design), plant).stable


def test_the_moment_path_does_no_work_at_the_base_mode_and_damps_every_other_sampled_frequency(design):
    """The shaping's design property, on its frequency response alone: the moment damping function -Im(C_M e^{-j Omega/2})
    has a double zero at the base mode's alias (halving the offset quarters it), is >= 0 at every sampled frequency (no
    mode read with an arm mode's sign is pumped), keeps most of the unshaped value beyond twice the band, and the static
    gain is k_s (the inertia shaping); controller_system's moment input has that response (a second route)."""
    Ts = 0.005
    ctrl = collocated_controller(design)
    plain = collocated_controller(design, base_frequencies=())
    (wb,) = ctrl.base_frequencies
    assert wb > math.pi / Ts                                 # above Nyquist: what the loop sees is its alias
    w = np.linspace(0.5, math.pi / Ts, 20001)
    aliased = np.abs(np.angle(np.exp(1j * wb * Ts))) / Ts
    d, d0 = ctrl.moment_damping_band(w), plain.moment_damping_band(w)
    assert d.min() >= -1e-12 * d0.max()
    offsets = np.array([0.02, 0.04]) * ctrl.base_band
    near = ctrl.moment_damping_band(wb + offsets) / plain.moment_damping_band(wb + offsets)
    assert abs(near[1] / near[0] - 4.0) < 0.05 and near[1] < 1e-2
    far = np.abs(w - aliased) > 2.0 * ctrl.base_band
    assert np.all(d[far] >= 0.5 * d0[far])
    np.testing.assert_allclose(ctrl.moment_response(np.array([0.0])).real, ctrl.strain_gain, rtol=1e-12)
    ss = ctrl.controller_system()
    z = np.exp(1j * w[::4000] * Ts)
    via = [-(ss.C @ np.linalg.solve(zk * np.eye(ss.nstates) - ss.A, ss.B) + ss.D)[0, 1] for zk in z]
    np.testing.assert_allclose(via, ctrl.moment_response(w[::4000]), rtol=1e-10)


def test_the_base_mode_converges_with_the_arm_modes_and_a_rigid_base_has_none(design):
    """base_mode_frequencies (on the spillover plant of the design model, modes 1-10 at 5 ms) against the base mode of
    the 13-mode plant's own linearisation; on a rigid base the law is the unshaped one, and so it is by default at a
    sample time that aliases the base mode within the band of the Nyquist frequency (given, it is refused)."""
    (wb,) = base_mode_frequencies(design, 0.005)
    plant = armocp.ArmModel(P, tuple(range(1, 14)))
    A, B, C = _linear(plant)
    s = np.linalg.eigvals(A)
    assert np.min(np.abs(np.abs(s) - wb)) < 0.5
    rigid = armocp.ArmModel(armocp.ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))
    ctrl = collocated_controller(rigid)
    assert ctrl.base_frequencies == () and ctrl.controller_system().nstates == ctrl.rate_delay + 2
    Ts = math.pi / wb                                        # the base mode sampled at the Nyquist frequency
    assert collocated_controller(design, sample_time=Ts).base_frequencies == ()
    with pytest.raises(InvalidArgument, match="Nyquist"):
        collocated_controller(design, sample_time=Ts, base_frequencies=(wb,))


def test_two_modes_aliased_onto_one_sampled_frequency_stay_inside_the_unit_circle_with_a_weak_hub_loop():
    """The payload arm with modes 1-13 has arm mode 2 and the 1305 rad/s mode within 2 rad/s of each other at the
    5 ms sample (the plant's own eigenvalues). With the default weak hub loop every arm mode's first-order shift has the
    root-moment term's phase and both poles stay inside the unit circle; with hub gains comparable to the moment
    term (k_p = 3, k_d = 6, k_s = 0.7, b = 0.75) the two shifts differ in phase and the pair grows."""
    design = armocp.ArmModel(P.replace(tip_mass=1.20375), (1, 2, 3, 4, 5))
    plant = armocp.ArmModel(design.params, tuple(range(1, 14)))
    Ts = 0.005
    s = np.linalg.eigvals(_linear(plant)[0])
    sampled = np.sort(np.abs(np.angle(np.exp(s[s.imag > 1.0] * Ts))) / Ts)
    assert np.diff(sampled).min() < 2.0
    assert collocated_controller(design).analysis(plant).stable
    strong = collocated_controller(design, hub_gain=3.0, rate_gain=6.0, strain_gain=0.7, strain_filter=0.75)
    a = strong.analysis(plant)
    assert not a.stable and abs(a.largest_pole_open_loop_frequency - 1305.0) < 5.0


def test_the_loop_damps_a_disturbed_two_mode_arm():
    """A torque pulse of impulse I on the undamped two-mode arm, no feedforward: from two seconds after the pulse on, the
    loop leaves at least 10 x less tip deflection than the open loop (whose tip keeps oscillating); the weak hub loop
    lets the hub drift, but no further than the rate term's momentum balance allows, I / k_d."""
    model = armocp.ArmModel(P, (1, 2))
    ctrl = collocated_controller(model)
    pulse = torque_pulse(2.0, 0.1, 0.1)
    common = dict(sample_time=ctrl.sample_time, disturbance=pulse, noise=False)
    free = simulate_closed_loop(model, None, 4.2, **common)
    loop = simulate_closed_loop(model, None, 4.2, controller=ctrl, **common)
    assert loop.configuration == "collocated" and loop.success
    window = loop.t >= 2.2
    assert np.abs(loop.tip_deflection[window]).max() * 10 <= np.abs(free.tip_deflection[window]).max()
    assert np.abs(loop.hub_angle).max() < 2.0 * 0.1 / ctrl.rate_gain


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"strain_gain": 1.0}, r"strain_gain=1\.0"),
    ({"strain_gain": -0.1}, "strain_gain"),
    ({"rate_gain": 0.0}, "rate_gain"),
    ({"hub_gain": -1.0}, "hub_gain"),
    ({"rate_delay": 3}, "rate_delay"),
    ({"strain_filter": 1.0}, "strain_filter"),
    ({"sample_time": 0.0}, "sample_time"),
    ({"noise_std": {"tip": 1e-6}}, "'tip'"),
    ({"noise_std": {"hub_angle": -1e-6}}, "noise_std"),
    ({"base_band": 0.0}, r"base_band=0\.0"),
    ({"base_band": 400.0}, "base_band"),
    ({"base_frequencies": (-744.0,)}, r"base_frequencies\[0\]"),
    ({"base_frequencies": "744"}, "base_frequencies='744'"),
    ({"base_frequencies": (math.pi / 0.005 + 10.0,)}, "Nyquist"),
    ({"base_frequencies": (744.0, 760.0)}, "of 744 rad/s's"),
])
def test_bad_gains_are_refused_naming_them(design, kwargs, match):
    with pytest.raises(InvalidArgument, match=match):
        collocated_controller(design, **kwargs)


def test_bad_arguments_are_refused(design):
    with pytest.raises(InvalidType, match="model must be ArmModel"):
        collocated_controller("arm")
    ctrl = design_tracking_controller(design)
    other = collocated_controller(design, sample_time=0.01)
    assert isinstance(other, CollocatedController)
    with pytest.raises(InvalidArgument, match="collocated has sample time 0.01"):
        compare_closed_loop(ctrl, design, 0.0, 0.1, 0.0, collocated=other, delay=0.0, window=0.05)
    with pytest.raises(InvalidType, match="collocated must be CollocatedController"):
        compare_closed_loop(ctrl, design, 0.0, 0.1, 0.0, collocated=ctrl, delay=0.0, window=0.05)
