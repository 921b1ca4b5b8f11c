"""Single shooting with path constraints, a start mid-manoeuvre and the vibration objective (armocp.ocp.shooting)."""

import math
import re

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate
from armocp.ocp import RestToRest, SingleShooting, Status, solve_rest_to_rest

ANGLE = math.radians(22.5)


@pytest.fixture(scope="module")
def rigid2():
    return ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1, 2))


def _solve(model, cons, duration=5.0, **kw):
    return solve_rest_to_rest(RestToRest(model, ANGLE, duration, constraints=cons, **kw), SingleShooting(),
                              richer_modes=0)


def test_an_active_tip_bound_holds_in_the_verification_and_the_arm_still_stops(rigid2):
    """The unconstrained optimum peaks at 15.5 mm; bounded at 10 mm, the re-simulation on the verification's grid
    touches the bound (it is active, so the test fails if the bound is ignored or met by stopping short) and
    exceeds it by less than the verification's tolerance, with the residual at the verification's floor."""
    free = _solve(rigid2, {})
    assert np.abs(free.verification.trajectory.tip_deflection).max() > 0.015
    r = _solve(rigid2, {"tip_deflection": 0.01})
    assert r.status == Status.SOLVED, r.message
    (chk,) = r.verification.constraints
    assert chk.name == "tip_deflection" and chk.satisfied
    assert max(chk.largest, -chk.smallest) <= 0.01 * (1 + 1e-4)
    assert max(chk.largest, -chk.smallest) >= 0.01 * (1 - 1e-4)          # active
    assert r.verification.residual_tip_amplitude < 1e-8 and r.verification.final_angle_error < 1e-8
    assert r.cost > free.cost                                             # a bound can only cost


def test_a_start_mid_manoeuvre_reaches_rest_with_the_torque_continuous(rigid2):
    """From the state the paper's torque reaches at t = 2.5 s (and its torque and rate there) to rest at 22.5 deg
    at 2.5 s later: the verification replays from that state, the torque starts where the paper's was."""
    paper = cycloidal_torque(rigid2, ANGLE, 5.0)
    x0 = simulate(rigid2, paper, 2.5, t_eval=[0.0, 2.5], rtol=1e-11, atol=1e-14).x[:, -1]
    T0 = float(paper(np.array([2.5]))[0])
    dT0 = paper.amplitude * 2 * math.pi / 5.0 * math.cos(math.pi)
    r = solve_rest_to_rest(RestToRest(rigid2, ANGLE, 2.5, initial_state=x0, initial_torque=(T0, dT0)), richer_modes=0)
    assert r.status == Status.SOLVED, r.message
    np.testing.assert_allclose(r.verification.trajectory.x[:, 0], x0, rtol=0, atol=1e-15)
    assert r.torque(np.array([0.0]))[0] == pytest.approx(T0, abs=1e-12)
    assert r.torque.rate(np.array([0.0]))[0] == pytest.approx(dT0, rel=1e-12)
    assert r.verification.residual_tip_amplitude < 1e-8 and r.verification.final_angle_error < 1e-8


def test_a_tip_bound_too_tight_is_infeasible_naming_it_and_the_tightest_bound_is_met(rigid2):
    """|tip| <= 1 mm for 22.5 deg in 5 s: infeasible (after one simulation), with the tightest bound the
    linearised problem could meet. Two routes to that bound: 2 % above it the iterations solve the problem
    (and touch the bound), 2 % below it is infeasible again."""
    r = _solve(rigid2, {"tip_deflection": 0.001})
    assert r.status == Status.INFEASIBLE and r.verification is None
    assert "|tip_deflection| <= 0.001 m" in r.message
    tight = float(re.search(r"the tightest it could meet: \|tip_deflection\| <= ([0-9.e-]+) m", r.message).group(1))
    assert 0.001 < tight < 0.0155
    above = _solve(rigid2, {"tip_deflection": 1.02 * tight})
    assert above.status == Status.SOLVED, above.message
    assert above.verification.constraints[0].satisfied and above.verification.residual_tip_amplitude < 1e-8
    assert _solve(rigid2, {"tip_deflection": 0.98 * tight}).status == Status.INFEASIBLE


def test_the_vibration_objective_lowers_the_tip_deflection_during_the_move(rigid2):
    r0 = solve_rest_to_rest(RestToRest(rigid2, ANGLE, 5.0), richer_modes=0)
    r1 = solve_rest_to_rest(RestToRest(rigid2, ANGLE, 5.0, objective={"jerk": 1.0, "vibration": 100.0}),
                            richer_modes=0)
    assert r1.status == Status.SOLVED, r1.message

    def tip2(r):
        tr = r.verification.trajectory
        m = tr.t <= 5.0
        return np.trapezoid(tr.tip_deflection[m] ** 2, tr.t[m])
    assert tip2(r1) < 0.9 * tip2(r0)
    assert r1.verification.residual_tip_amplitude < 1e-8


def test_the_motor_energy_objective_is_refused_naming_collocation(rigid2):
    pr = RestToRest(rigid2, ANGLE, 5.0, objective={"jerk": 1.0, "motor_energy": 1.0})
    with pytest.raises(ValueError, match=r"motor_energy.*Collocation\(\)"):
        solve_rest_to_rest(pr, SingleShooting())


def test_a_bound_on_the_base_is_met_where_the_hub_speed_drives_it():
    """The base's displacement under the arm is driven by the centrifugal load of the hub speed (quadratic in
    it), which the model linearised at rest does not see (it predicted 3e-7 m where the arm does 2.9e-5 m, and
    a bound the unconstrained optimum meets was called infeasible): the rows are linearised along each
    iterate. |base X| <= 80 % of the unconstrained peak on an anisotropic base is met, and active."""
    model = ArmModel(ArmParameters.paper(S1=1e3, S2=1e5), (1, 2))
    free = solve_rest_to_rest(RestToRest(model, ANGLE, 5.0), richer_modes=0)
    tr = free.verification.trajectory
    bound = 0.8 * np.abs(tr.outputs["base_X"][tr.t <= 5.0]).max()
    r = _solve(model, {"base_X": bound})
    assert r.status == Status.SOLVED, r.message
    (chk,) = r.verification.constraints
    assert chk.satisfied and max(chk.largest, -chk.smallest) >= bound * (1 - 1e-4)
    # at rest as well as the unconstrained design on this base (its residual measured 2.6e-8 m, this one 3.9e-8 m)
    assert r.verification.residual_tip_amplitude < 1e-7


@pytest.mark.parametrize("kw", [dict(constraints={"tip_deflection": 0.01}), dict(objective={"vibration": 1.0}),
                                dict(initial_torque=(0.5, 0.0))], ids=["constraints", "vibration", "start"])
def test_multiple_shooting_refuses_what_it_does_not_solve(rigid2, kw):
    from armocp.ocp import solve_multiple_shooting
    with pytest.raises(ValueError, match=r"multiple shooting .* use SingleShooting\(\) or Collocation\(\)"):
        solve_multiple_shooting(RestToRest(rigid2, ANGLE, 5.0, **kw), 10)
