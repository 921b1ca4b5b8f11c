"""Direct collocation with path constraints, a start mid-manoeuvre and the output objectives (armocp.ocp.collocation)."""

import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate
from armocp.errors import InvalidArgument
from armocp.ocp import Collocation, RestToRest, SingleShooting, SolverOptions, Status, solve_rest_to_rest

ANGLE = math.radians(22.5)


@pytest.fixture(scope="module")
def rigid1():
    return ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))


def _collocation(model, cons, duration=5.0, mesh=Collocation(60, 5), **kw):
    return solve_rest_to_rest(RestToRest(model, ANGLE, duration, constraints=cons, **kw), mesh, richer_modes=0)


def _peak(check):
    return max(check.largest, -check.smallest)


def test_an_active_tip_bound_holds_in_the_verification_and_both_methods_agree(rigid1):
    """|tip| <= 10 mm (the unconstrained optimum peaks near 15 mm): bounded at every mesh and collocation point,
    the re-simulation touches the bound (active) and exceeds it by less than the verification's tolerance, and
    single shooting on the same problem (its torque pieces on the same 60 intervals, no extra linear modes) finds
    the same torque and cost: two transcriptions, one optimum."""
    r = _collocation(rigid1, {"tip_deflection": 0.01})
    assert r.status == Status.SOLVED, r.message
    (chk,) = r.verification.constraints
    assert chk.satisfied and chk.name == "tip_deflection"
    assert 0.01 * (1 - 1e-4) <= _peak(chk) <= 0.01 * (1 + 1e-3)
    assert r.verification.residual_tip_amplitude < 1e-8 and r.verification.final_angle_error < 1e-8
    ss = solve_rest_to_rest(RestToRest(rigid1, ANGLE, 5.0, constraints={"tip_deflection": 0.01}),
                            SingleShooting(60, linear_modes=0), richer_modes=0)
    assert ss.status == Status.SOLVED, ss.message
    t = np.linspace(0.0, 5.0, 2001)
    peak = np.abs(ss.torque(t)).max()
    assert np.abs(r.torque(t) - ss.torque(t)).max() <= 0.01 * peak      # measured 0.44 %
    assert r.cost == pytest.approx(ss.cost, rel=0.01)                      # measured 0.5 %


def test_a_cached_nlp_takes_the_new_problems_bounds(rigid1):
    """The NLP is built once per constraint set (the bounds are bounds, not structure): a second solve with a
    tighter bound reuses it and holds the tighter bound, touching it."""
    _collocation(rigid1, {"hub_speed": 0.13})
    r = _collocation(rigid1, {"hub_speed": 0.12})
    assert r.stats["nlp_cached"] and r.status == Status.SOLVED, r.message
    (chk,) = r.verification.constraints
    assert chk.satisfied and 0.12 * (1 - 1e-4) <= chk.largest <= 0.12 * (1 + 1e-3)


def test_a_start_mid_manoeuvre_reaches_rest_with_the_torque_continuous(rigid1):
    """From the state the paper's torque reaches at t = 2.5 s (its torque and rate there) to rest at 22.5 deg
    2.5 s later: the verification replays from that state and the torque starts where the paper's was."""
    paper = cycloidal_torque(rigid1, ANGLE, 5.0)
    x0 = simulate(rigid1, paper, 2.5, t_eval=[0.0, 2.5], rtol=1e-11, atol=1e-14).x[:, -1]
    T0 = float(paper(np.array([2.5]))[0])
    dT0 = paper.amplitude * 2 * math.pi / 5.0 * math.cos(math.pi)
    r = solve_rest_to_rest(RestToRest(rigid1, ANGLE, 2.5, initial_state=x0, initial_torque=(T0, dT0)),
                           Collocation(30, 5), richer_modes=0)
    assert r.status == Status.SOLVED, r.message
    np.testing.assert_allclose(r.verification.trajectory.x[:, 0], x0, rtol=0, atol=1e-15)
    assert r.torque(np.array([0.0]))[0] == pytest.approx(T0, abs=1e-12)
    assert r.torque.rate(np.array([0.0]))[0] == pytest.approx(dT0, rel=1e-12)
    assert r.verification.residual_tip_amplitude < 1e-8 and r.verification.final_angle_error < 1e-8


def test_a_tip_bound_too_tight_is_infeasible_naming_it(rigid1):
    """|tip| <= 1 mm for 22.5 deg in 5 s cannot be met (single shooting's linearised problem puts the tightest
    bound near 9 mm): infeasible, and the message names the constraint."""
    r = _collocation(rigid1, {"tip_deflection": 0.001})
    assert r.status == Status.INFEASIBLE and not r.success
    assert "|tip_deflection| <= 0.001 m" in r.message


def _delivered(result, model):
    """The energy the motor delivers, int max(T theta', 0) dt, and the largest mechanical energy, from the
    re-simulation [J]."""
    tr = result.verification.trajectory
    keep = tr.t <= result.final_time
    t, x = tr.t[keep], tr.x[:, keep]
    power = result.torque(t) * x[model.n_dof + model.i_theta]
    energy = np.array([float(model.energy(x[:, k])) for k in range(t.size)])
    return np.trapezoid(np.maximum(power, 0.0), t), energy.max()


def test_the_motor_energy_objective_lowers_the_energy_delivered(rigid1):
    """Weighing the motor's energy (a slack p >= T theta', p >= 0 at the collocation points) lowers the verified
    energy it delivers below the jerk optimum's, and never below the largest mechanical energy the arm holds on
    the way (dE/dt = T theta' <= max(T theta', 0), no damping), which bounds it from below."""
    jerk = _collocation(rigid1, {})
    energy = solve_rest_to_rest(RestToRest(rigid1, ANGLE, 5.0, objective={"jerk": 1e-3, "motor_energy": 1.0}),
                                Collocation(60, 5), richer_modes=0)
    assert energy.status == Status.SOLVED, energy.message
    e_jerk, _ = _delivered(jerk, rigid1)
    e_min, held = _delivered(energy, rigid1)
    assert e_min < 0.99 * e_jerk
    assert e_min >= held * (1 - 1e-3)
    assert energy.verification.residual_tip_amplitude < 1e-7


def test_fatrop_and_ipopt_reach_the_same_optimum_with_an_active_tip_bound(rigid1):
    """The same NLP handed to fatrop (stage by stage: armocp.ocp.collocation.fatrop) and to IPOPT, |tip| <= 10 mm
    active: two interior-point solvers, one optimum (the torques within 1e-6 of the peak, the costs within 1e-6,
    both measured at the solvers' tolerance 1e-9), and both verified within the bound."""
    pr = RestToRest(rigid1, ANGLE, 5.0, constraints={"tip_deflection": 0.01})
    ip = solve_rest_to_rest(pr, Collocation(60, 5), richer_modes=0)
    fa = solve_rest_to_rest(pr, Collocation(60, 5), richer_modes=0, options=SolverOptions(solver="fatrop"))
    assert ip.status == Status.SOLVED and fa.status == Status.SOLVED, (ip.message, fa.message)
    t = np.linspace(0.0, 5.0, 2001)
    peak = np.abs(ip.torque(t)).max()
    assert np.abs(fa.torque(t) - ip.torque(t)).max() <= 1e-6 * peak
    assert fa.cost == pytest.approx(ip.cost, rel=1e-6)          # measured 1.0e-7 (an active bound, tol 1e-9)
    (chk,) = fa.verification.constraints
    assert chk.satisfied and _peak(chk) >= 0.01 * (1 - 1e-4)


def test_fatrop_refuses_a_free_final_time_and_an_unknown_solver_is_refused(rigid1):
    """fatrop takes stage-wise variables only (a free t_f couples every interval): an error naming the option and
    what is allowed, before anything is built; a solver name outside NLP_SOLVERS likewise."""
    with pytest.raises(InvalidArgument, match="solver='fatrop'.*allowed: solver='ipopt'"):
        solve_rest_to_rest(RestToRest(rigid1, ANGLE, 5.0, free_time=True, torque_bound=5.0,
                                      objective={"effort": 1.0, "time": 1.0}), Collocation(20, 3),
                           richer_modes=0, options=SolverOptions(solver="fatrop"))
    with pytest.raises(InvalidArgument, match="solver='knitro'.*allowed"):
        SolverOptions(solver="knitro")
