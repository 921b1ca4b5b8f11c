"""Identification of the payload and EI in flight, re-planning, and the loop that does both (closed_loop.adaptive)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import armocp
from armocp.closed_loop import (
    closed_loop_metrics,
    design_tracking_controller,
    identify_arm,
    replan_feedforward,
    simulate_adaptive_loop,
    simulate_closed_loop,
)
from armocp.errors import InvalidArgument, InvalidType

ANGLE, DURATION, TS = math.radians(22.5), 5.0, 0.005


@pytest.fixture(scope="module")
def payload_design():
    """One mode of Table 1 with a tip payload of 0.1 m_b: the design model, its cycloidal torque and controller."""
    p = armocp.ArmParameters.paper()
    design = armocp.ArmModel(p.replace(tip_mass=0.1 * p.arm_mass), (1,))
    torque = armocp.cycloidal_torque(design, ANGLE, DURATION)
    return design, torque, design_tracking_controller(design)


@pytest.fixture(scope="module")
def heavier(payload_design):
    """The true arm: one mode, payload x 1.3, EI x 0.9 (physical base stiffness kept)."""
    design, _, _ = payload_design
    p = design.params
    return armocp.ArmModel(p.replace(tip_mass=1.3 * p.tip_mass).with_rigidity_error(0.9), (1,))


# --------------------------------------------------------------------------- the loop continued from a state
def test_a_loop_continued_from_its_state_is_the_loop_run_in_one_go(payload_design, heavier):
    """Stopping at t1 and going on from the plant's state and the controller's memory there gives the run that did not
    stop (no noise: the two differ only by the noise draws)."""
    design, torque, ctrl = payload_design
    whole = simulate_closed_loop(heavier, torque, 2.0, controller=ctrl, noise=False)
    first = simulate_closed_loop(heavier, torque, 1.0, controller=ctrl, noise=False)
    reference = simulate_closed_loop(design, torque, 2.0, sample_time=TS, noise=False)
    shifted = simulate_closed_loop(design, torque, 2.0, sample_time=TS, noise=False, t0=1.0, x0=reference.x[:, 200])
    second = simulate_closed_loop(heavier, torque, 2.0, controller=ctrl, noise=False, reference=shifted, t0=1.0,
                                  x0=first.x[:, -1], controller_state=first.controller_state)
    assert second.t[0] == pytest.approx(1.0) and second.t.size == 201
    # to the integrator's own tolerance (atol 1e-10: the base's rates, ~1e-7, differ by 4e-11)
    np.testing.assert_allclose(shifted.x, reference.x[:, 200:], rtol=1e-6, atol=1e-10)
    np.testing.assert_allclose(second.x, whole.x[:, 200:], rtol=1e-6, atol=1e-10)
    np.testing.assert_allclose(second.torque, whole.torque[200:], rtol=1e-6, atol=1e-8)


def test_a_run_from_a_state_with_a_controller_needs_its_reference(payload_design):
    design, torque, ctrl = payload_design
    with pytest.raises(InvalidArgument, match="x0 is given with a controller but no reference"):
        simulate_closed_loop(design, torque, 1.0, controller=ctrl, x0=np.zeros(design.n_states))
    with pytest.raises(InvalidArgument, match="x0 must be finite with shape"):
        simulate_closed_loop(design, torque, 1.0, sample_time=TS, x0=np.zeros(3))
    with pytest.raises(InvalidArgument, match="controller_state must be"):
        simulate_closed_loop(design, torque, 1.0, controller=ctrl, controller_state=(np.zeros(2), 0.0))
    reference = simulate_closed_loop(design, torque, 1.0, sample_time=TS, noise=False)
    with pytest.raises(InvalidArgument, match="from t0 = 0.5 s"):
        simulate_closed_loop(design, torque, 1.0, controller=ctrl, reference=reference, t0=0.5,
                             x0=np.zeros(design.n_states))


def test_a_controller_redesigned_from_its_options_is_the_same_controller(payload_design):
    design, _, ctrl = payload_design
    again = design_tracking_controller(design, **ctrl.options)
    np.testing.assert_array_equal(again.gain, ctrl.gain)
    np.testing.assert_array_equal(again.estimator_gain, ctrl.estimator_gain)
    other = design_tracking_controller(design, tip_error=3e-4, noise_std={"hub_angle": 2e-6, "root_moment": 2e-3})
    assert other.options["tip_error"] == 3e-4 and other.options["noise_std"]["hub_angle"] == 2e-6
    np.testing.assert_array_equal(design_tracking_controller(design, **other.options).gain, other.gain)


# --------------------------------------------------------------------------- identification
def test_the_fit_finds_the_tip_mass_and_ei_of_the_true_arm(payload_design, heavier):
    """A true arm in the fit's own family (one mode, payload x 1.3, EI x 0.9), sensor noise on: the first 1.5 s of the
    loop give both to 0.2 % (the fit's model is the linearisation at rest; the arm has turned 0.05 rad by then)."""
    design, torque, ctrl = payload_design
    run = simulate_closed_loop(heavier, torque, 1.5, controller=ctrl, seed=0)
    ident = identify_arm(run, ctrl)
    print(ident.message)
    assert ident.success
    assert ident.tip_mass == pytest.approx(heavier.params.tip_mass, rel=2e-3)
    assert ident.rigidity_factor == pytest.approx(0.9, rel=2e-3)
    assert ident.parameters.flexural_rigidity == pytest.approx(heavier.params.flexural_rigidity, rel=2e-3)
    assert ident.parameters.K_X == pytest.approx(heavier.params.K_X, rel=1e-12)       # the base is not refitted
    assert ident.window == (0.0, pytest.approx(1.5))
    assert all(s > 0 for s in ident.std)
    # on the design arm itself it finds the design's values
    same = identify_arm(simulate_closed_loop(design, torque, 1.5, controller=ctrl, seed=0), ctrl)
    assert same.tip_mass == pytest.approx(design.params.tip_mass, rel=2e-3)
    assert same.rigidity_factor == pytest.approx(1.0, rel=2e-3)


def test_the_fit_refuses_what_it_cannot_use(payload_design):
    design, torque, ctrl = payload_design
    run = simulate_closed_loop(design, torque, 0.5, controller=ctrl, seed=0)
    with pytest.raises(InvalidArgument, match="leaves 11 samples; allowed: at least 20"):
        identify_arm(run, ctrl, t_last=0.05)
    other = design_tracking_controller(design, sample_time=0.01)
    with pytest.raises(InvalidArgument, match="sample time"):
        identify_arm(run, other)
    reference = simulate_closed_loop(design, torque, 1.0, sample_time=TS, noise=False)
    late = simulate_closed_loop(design, torque, 1.0, sample_time=TS, t0=0.5, x0=reference.x[:, 100])
    with pytest.raises(InvalidArgument, match="a run from rest at t = 0"):
        identify_arm(late, ctrl)


def test_the_fit_finds_a_payload_on_a_design_that_has_none():
    """A design without a payload (Table 1 as it is), the true arm with 0.3 kg at the tip and EI x 0.8: the fit
    starts at m_t = 0, on its bound, and must still move off it (scipy's relative finite-difference step once
    shrank to nothing there, and the fit said the window did not determine the mass)."""
    p = armocp.ArmParameters.paper()
    design = armocp.ArmModel(p, (1,))
    true = armocp.ArmModel(p.with_rigidity_error(0.8).replace(tip_mass=0.3), (1,))
    ctrl = design_tracking_controller(design)
    run = simulate_closed_loop(true, armocp.cycloidal_torque(design, ANGLE, 3.0), 1.0, controller=ctrl, seed=0)
    ident = identify_arm(run, ctrl)
    print(ident.message)
    assert ident.success
    assert ident.tip_mass == pytest.approx(0.3, rel=1e-2)
    assert ident.rigidity_factor == pytest.approx(0.8, rel=1e-2)


def test_the_fit_finds_the_damping_the_design_model_lacks(payload_design, heavier):
    """The true arm of the fit's family with 1 % modal damping, the design undamped: with ``fit_damping`` the fit
    finds the damping ratio with the tip mass and EI; without it the damping stays the design's (0) and the others
    absorb it; a damped design is fitted from its own damping (the start is not the bound)."""
    design, torque, ctrl = payload_design
    damped = armocp.ArmModel(heavier.params.replace(damping_ratio=0.01), (1,))
    run = simulate_closed_loop(damped, torque, 1.5, controller=ctrl, seed=0)
    ident = identify_arm(run, ctrl, fit_damping=True)
    print(ident.message)
    assert ident.success and "damping ratio" in ident.message
    assert ident.damping_ratio == pytest.approx(0.01, rel=2e-3)
    assert ident.parameters.damping_ratio == ident.damping_ratio
    assert 0.0 < ident.damping_ratio_std < 1e-3
    assert ident.tip_mass == pytest.approx(heavier.params.tip_mass, rel=2e-3)
    assert ident.rigidity_factor == pytest.approx(0.9, rel=2e-3)
    plain = identify_arm(run, ctrl)
    assert plain.damping_ratio == 0.0 and plain.damping_ratio_std is None and "damping" not in plain.message
    assert plain.rms > 2.0 * ident.rms               # the undamped model explains the damped arm worse
    damped_ctrl = design_tracking_controller(armocp.ArmModel(design.params.replace(damping_ratio=0.02), (1,)))
    again = identify_arm(simulate_closed_loop(damped, torque, 1.5, controller=damped_ctrl, seed=0), damped_ctrl,
                         fit_damping=True)
    assert again.success and again.damping_ratio == pytest.approx(0.01, rel=2e-3)
    with pytest.raises(InvalidArgument, match="fit_damping='yes' is not a bool"):
        identify_arm(run, ctrl, fit_damping="yes")


def test_the_fit_refuses_a_run_that_does_not_start_from_rest(payload_design, heavier):
    design, torque, ctrl = payload_design
    x0 = np.zeros(heavier.n_states)
    x0[heavier.state_names.index("q1")] = 1e-3
    moving = simulate_closed_loop(heavier, torque, 0.5, sample_time=TS, x0=x0)
    with pytest.raises(InvalidArgument, match=r"does not start from rest \(q1 nonzero at t = 0\)"):
        identify_arm(moving, ctrl)


def test_the_models_the_loop_rebuilds_keep_the_design_models_basis():
    """The fit's models, the redesign's and the damped copy of design_linear_model are the design model at other
    parameters: with basis="clamped_free" and a payload they stay clamped-free (auto would pick the payload basis,
    whose first frequency differs by 2 %)."""
    from armocp.closed_loop import design_linear_model
    from armocp.closed_loop.controller import _model_like

    p = armocp.ArmParameters.paper().replace(tip_mass=1.0)
    design = armocp.ArmModel(p, (1,), basis="clamped_free")
    assert _model_like(design, p.with_rigidity_error(0.9)).basis == "clamped_free"
    undamped = np.sort(np.abs(np.linalg.eigvals(np.asarray(design_linear_model(design).A))))
    damped = np.sort(np.abs(np.linalg.eigvals(np.asarray(design_linear_model(design, damping_ratio=0.01).A))))
    np.testing.assert_allclose(damped, undamped, rtol=1e-9, atol=1e-9)     # light modal damping keeps |lambda| = omega
    auto = np.sort(np.abs(np.linalg.eigvals(np.asarray(design_linear_model(armocp.ArmModel(p, (1,))).A))))
    assert abs(auto[-1] / undamped[-1] - 1) > 1e-2


def test_without_the_roll_off_the_feedback_torque_is_handed_over_at_the_replan():
    """The feedback torque the first phase holds at replan_at goes into the new feedforward, so the motor torque
    stays continuous there (without the roll-off filter it was taken from the filter's state, always zero, and the
    torque stepped by the whole feedback, 1.26 N m here)."""
    p = armocp.ArmParameters.paper().replace(S1=math.inf, S2=math.inf)
    design = armocp.ArmModel(p, (1,))
    true = armocp.ArmModel(p.with_rigidity_error(0.8).replace(tip_mass=0.3), (1,))
    torque = armocp.cycloidal_torque(design, ANGLE, 3.0)
    steps = {}
    for rolloff in (None, 160.0):
        ctrl = design_tracking_controller(design, rolloff=rolloff)
        a = simulate_adaptive_loop(true, torque, 3.0, ANGLE, 3.5, controller=ctrl, replan_at=1.0, noise=False)
        assert a.replan is not None and a.replan.success, a.message
        k = int(round(1.0 / TS))
        jumps = np.abs(np.diff(a.run.torque[k - 5:k + 5]))
        steps[rolloff] = (jumps.max(), abs(a.run.torque[k - 2] - torque(a.run.t[k - 2])))
    for rolloff, (jump, feedback) in steps.items():
        print(f"rolloff {rolloff}: largest torque step around the re-plan {jump:.3g} N m (feedback there {feedback:.3g})")
        assert feedback > 0.5                   # the feedback torque being handed over is large
        assert jump < 0.1 * feedback            # and the torque does not step by it


# --------------------------------------------------------------------------- re-planning
@pytest.mark.parametrize("stiffness, bound", [(math.inf, 1e-10), (1e6, 2e-7)])
def test_a_replanned_torque_brings_the_arm_to_rest_at_the_angle_and_it_stays_there(stiffness, bound):
    """From a state 5 % too fast at 1.5 s, the correction brings the (nonlinear) model to the angle at rest at t_end to
    the tolerance, with a torque that starts where the old one is and ends at zero; after t_end, with no torque, the
    arm stays at rest (a plan that missed would ring at mm): on a rigid base the tip stays within 1e-10 m; on the
    paper's base (S = 1e6) within 2e-7 m, the base's own ringing at 734 rad/s (excited by the held torque's steps;
    the base is not among the plan's targets) measured at 7.5e-8 m."""
    p = armocp.ArmParameters.paper()
    design = armocp.ArmModel(p.replace(tip_mass=0.1 * p.arm_mass, S1=stiffness, S2=stiffness), (1,))
    torque = armocp.cycloidal_torque(design, ANGLE, DURATION)
    run = simulate_closed_loop(design, torque, 1.5, sample_time=TS, noise=False)
    x = run.x[:, -1].copy()
    x[design.state_names.index("theta_dot")] *= 1.05
    plan = replan_feedforward(design, x, 1.5, torque, DURATION, ANGLE, sample_time=TS, t_final=DURATION + 2.0)
    print(plan.message)
    assert plan.success and plan.iterations <= 4
    assert np.max(np.abs(plan.terminal_error)) <= 1e-9
    k_end = int(round((DURATION - 1.5) / TS))
    ref = plan.reference
    assert ref.hub_angle[k_end] == pytest.approx(ANGLE, abs=1e-9)
    assert np.max(np.abs(ref.tip_deflection[k_end:])) < bound
    t = np.array([1.5, DURATION])
    np.testing.assert_allclose(plan.torque(t), [float(torque(1.5)), 0.0], atol=1e-12)
    # the correction is small beside the torque it corrects
    assert np.max(np.abs(plan.torque(ref.t) - torque(ref.t))) < 0.5 * np.max(np.abs(torque(ref.t)))


def test_a_handover_torque_is_part_of_the_plan(payload_design):
    """A feedback torque of 0.3 N m handed over at t_start: the new feedforward starts at the old one plus it, and
    the plan still reaches rest."""
    design, torque, _ = payload_design
    run = simulate_closed_loop(design, torque, 2.0, sample_time=TS, noise=False)
    plan = replan_feedforward(design, run.x[:, -1], 2.0, torque, DURATION, ANGLE, sample_time=TS, handover=0.3)
    assert plan.success
    assert float(plan.torque(2.0)) == pytest.approx(float(torque(2.0)) + 0.3, abs=1e-12)


def test_a_plan_whose_model_run_fails_says_so_and_changes_nothing(payload_design, monkeypatch):
    """When the model's own run from x_start fails (CVODES stops), the re-plan returns that status, the old torque
    and the partial run, not an exception (here the failure is injected)."""
    import dataclasses

    import armocp.closed_loop.replan as replan_module

    design, torque, _ = payload_design
    run = simulate_closed_loop(design, torque, 1.5, sample_time=TS, noise=False)
    real = replan_module.simulate_closed_loop

    def failing(*args, **kwargs):
        r = real(*args, **kwargs)
        return dataclasses.replace(r, status="integrator_failure", message="CVODES stopped in [2, 2.005] s: injected")

    monkeypatch.setattr(replan_module, "simulate_closed_loop", failing)
    plan = replan_feedforward(design, run.x[:, -1], 1.5, torque, DURATION, ANGLE, sample_time=TS)
    assert plan.status == "integrator_failure" and not plan.success
    assert "injected" in plan.message and plan.iterations == 0
    assert np.all(np.isnan(plan.terminal_error)) and np.all(plan.correction == 0.0)
    np.testing.assert_allclose(plan.torque(plan.reference.t), torque(plan.reference.t), atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    ({"t_start": 1.5025}, "t_start=1.5025 s is not a sample time"),
    ({"n_basis": 3}, "n_basis"),
    ({"x_start": np.zeros(2)}, "x_start must be finite with shape"),
    ({"sample_time": 0.0}, "sample_time"),
    ({"t_final": 4.0}, "t_final"),
])
def test_replanning_refuses_bad_input_naming_it(payload_design, kwargs, match):
    design, torque, _ = payload_design
    args = dict(x_start=np.zeros(design.n_states), t_start=1.5, sample_time=TS)
    args.update(kwargs)
    with pytest.raises(InvalidArgument, match=match):
        replan_feedforward(design, args.pop("x_start"), args.pop("t_start"), torque, DURATION, ANGLE, **args)


# --------------------------------------------------------------------------- the adaptive loop
def test_the_adaptive_loop_removes_what_a_heavier_softer_arm_leaves(payload_design, heavier):
    """One mode, payload x 1.3 and EI x 0.9, noise on, |T| <= 10 N m: the cycloid alone leaves the arm short of its
    angle and ringing; the adaptive loop (identify at 1.5 s, re-plan, redesign) ends on the angle and leaves over 100x
    less vibration one second after the end."""
    design, torque, ctrl = payload_design
    ff = simulate_closed_loop(heavier, torque, DURATION + 3.0, sample_time=TS, noise=False)
    alone = closed_loop_metrics(ff, DURATION, ANGLE)
    adaptive = simulate_adaptive_loop(heavier, torque, DURATION, ANGLE, DURATION + 3.0, controller=ctrl,
                                      replan_at=1.5, torque_bound=10.0, seed=0)
    m = closed_loop_metrics(adaptive.run, DURATION, ANGLE)
    print(adaptive.message)
    print(f"FF alone {alone.residual_tip:.3e} m, angle error {alone.final_angle_error:.2e} rad; adaptive "
          f"{m.residual_tip:.3e} m, angle error {m.final_angle_error:.2e} rad, peak {m.peak_torque:.3f} N m")
    run = adaptive.run
    assert run.configuration == "lqg_replan" and run.success
    assert run.t.size == ff.t.size and np.all(np.diff(run.t) > 0)
    np.testing.assert_allclose(np.diff(run.t), TS, rtol=1e-9)
    assert adaptive.success and adaptive.status == "success"
    assert adaptive.replan.success and adaptive.identification.success and adaptive.controller.stable
    assert adaptive.controller.model.params.tip_mass == pytest.approx(heavier.params.tip_mass, rel=5e-3)
    assert abs(alone.final_angle_error) > 1e-2
    assert abs(m.final_angle_error) < 1e-4
    assert m.peak_torque <= 10.0
    assert alone.residual_tip / m.residual_tip >= 100.0
    # the motor torque is continuous where the second phase begins (the feedback torque is handed over)
    k = int(round(1.5 / TS))
    assert abs(run.torque[k] - run.torque[k - 1]) < 0.05


def test_an_unstable_redesign_is_reported_and_the_original_controller_kept(payload_design, heavier):
    """A second-phase gain of the wrong sign (positive feedback) makes the redesign unstable on the identified model:
    the run says so and goes on with the original controller, to the end and stable."""
    design, torque, ctrl = payload_design
    adaptive = simulate_adaptive_loop(heavier, torque, DURATION, ANGLE, DURATION + 1.0, controller=ctrl,
                                      second_options={"gain": -5.0 * ctrl.gain}, noise=False)
    assert adaptive.status == "unstable_redesign" and not adaptive.success
    assert "the redesign on the identified model is unstable" in adaptive.message
    assert adaptive.controller is ctrl
    assert adaptive.run.success and adaptive.run.t[-1] == pytest.approx(DURATION + 1.0)
    assert np.max(np.abs(adaptive.run.tip_deflection)) < 0.05


def test_the_adaptive_loop_refuses_bad_input(payload_design, heavier):
    design, torque, ctrl = payload_design
    with pytest.raises(InvalidArgument, match="replan_at"):
        simulate_adaptive_loop(heavier, torque, DURATION, ANGLE, DURATION + 1.0, controller=ctrl, replan_at=6.0)
    with pytest.raises(InvalidArgument, match="t_final"):
        simulate_adaptive_loop(heavier, torque, DURATION, ANGLE, DURATION - 1.0, controller=ctrl)
    with pytest.raises(InvalidArgument, match=r"leaves 11 samples for the fit; allowed: at least 20"):
        simulate_adaptive_loop(heavier, torque, DURATION, ANGLE, DURATION + 1.0, controller=ctrl, replan_at=0.05)
    with pytest.raises(InvalidArgument, match="second_options without redesign"):
        simulate_adaptive_loop(heavier, torque, DURATION, ANGLE, DURATION + 1.0, controller=ctrl, redesign=False,
                               second_options={"tip_error": 1e-3})
    # the second phase keeps the sample time and sensors; a misspelt option is named before anything runs
    for options, match in (({"sample_tim": 0.01}, r"second_options\['sample_tim'\]: not an option"),
                           ({"sample_time": 0.01}, r"second_options\['sample_time'\]: not an option .* sample time and "
                                                   r"sensors stay the first phase's")):
        with pytest.raises(InvalidArgument, match=match):
            simulate_adaptive_loop(heavier, torque, DURATION, ANGLE, DURATION + 1.0, controller=ctrl,
                                   second_options=options)
    with pytest.raises(InvalidType, match="second_options must be a mapping"):
        simulate_adaptive_loop(heavier, torque, DURATION, ANGLE, DURATION + 1.0, controller=ctrl, second_options=[1])
    with pytest.raises(InvalidArgument, match=r"replan_at=4.998 s is on or after the last sample before t_end=5.0 s"):
        simulate_adaptive_loop(heavier, torque, DURATION, ANGLE, DURATION + 1.0, controller=ctrl, replan_at=4.998)
    for t_end, t_final, name in ((5.0023, 6.0, "t_end"), (5.0, 6.0023, "t_final")):
        with pytest.raises(InvalidArgument, match=rf"{name}={t_final if name == 't_final' else t_end!r} s is not a "
                                                  "sample time of the controller"):
            simulate_adaptive_loop(heavier, torque, t_end, ANGLE, t_final, controller=ctrl)


def test_a_fit_that_does_not_determine_the_payload_is_not_used_for_a_replan():
    """A design without a payload, a plant with a 1 kg one, re-planned at 0.5 s. With the manoeuvre under way the fit
    finds the mass (this case once ended at the tip-mass bound, "not identifiable": the fit's finite-difference step
    had shrunk to nothing at m_t = 0). With the torque still zero at 0.5 s the window holds nothing but noise: the
    run says the fit did not determine the parameters and does not re-plan on them."""
    p = armocp.ArmParameters.paper()
    design, plant = armocp.ArmModel(p, (1,)), armocp.ArmModel(p.replace(tip_mass=1.0), (1,))
    ctrl = design_tracking_controller(design)
    cycloid = armocp.cycloidal_torque(design, 0.3, 1.0)
    moving = simulate_adaptive_loop(plant, cycloid, 1.0, 0.3, 1.5, controller=ctrl, replan_at=0.5)
    assert moving.identification.success
    assert moving.identification.tip_mass == pytest.approx(1.0, rel=0.05)  # a 1-mode linear fit of a 0.3 rad/s turn

    def late(t):
        t = np.asarray(t, dtype=float)
        return np.where(t >= 0.6, cycloid(t - 0.6), 0.0)

    adaptive = simulate_adaptive_loop(plant, late, 1.6, 0.3, 2.0, controller=ctrl, replan_at=0.5)
    ident = adaptive.identification
    assert ident.status == "not_identifiable" and not ident.success
    assert not (ident.std[0] <= 0.1 * p.arm_mass and ident.std[1] <= 1.0)
    assert adaptive.status == "identification_failed" and adaptive.replan is None
    assert "does not determine the tip mass and EI" in adaptive.message
