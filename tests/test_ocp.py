"""Rest-to-rest optimal control: verified residual, convergence order, failures, baselines."""

import math

import casadi as ca
import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate
from armocp.ocp import (
    Collocation,
    PiecewiseQuadraticTorque,
    RestToRest,
    SolverOptions,
    minimum_time,
    solve_refined,
    solve_rest_to_rest,
)
from armocp.report import manoeuvre_summary
from armocp.shaping import ShapedTorque, first_mode, shaped_torque, zv, zvd

ANGLE = math.radians(22.5)


@pytest.fixture(scope="module")
def paper():
    return ArmModel(ArmParameters.paper(), (1,))


@pytest.fixture(scope="module")
def paper_solution(paper):
    return solve_rest_to_rest(RestToRest(paper, ANGLE, 5.0), Collocation(40, 5, "radau"))


def test_paper_case_verified_below_one_micrometre(paper, paper_solution):
    r = paper_solution
    assert r.success, r.message
    v = r.verification
    assert v.residual_tip_amplitude < 1e-6 and v.final_angle_error < 1e-6
    assert v.coast >= 5.0 and v.trajectory.t[-1] >= 10.0
    # the paper's torque leaves ~1.5 mm: the optimal one is > 1000 times quieter
    tr = simulate(paper, cycloidal_torque(paper, ANGLE, 5.0), 10.0, t_eval=np.linspace(0, 10, 2001), rtol=1e-10, atol=1e-13)
    assert manoeuvre_summary(tr, 5.0)["residual_tip_amplitude_m"] > 1000 * v.residual_tip_amplitude
    assert "rigid in the transcription" in r.stats["transcription_base"]


def test_torque_is_replayed_exactly(paper_solution):
    T = paper_solution.torque
    t = np.linspace(0, 5, 2001)
    assert T(0.0) == pytest.approx(0.0, abs=1e-9) and T(5.0) == 0.0 and T(7.0) == 0.0
    assert abs(T.end_torque) < 1e-8 and abs(T.end_rate) < 1e-8            # zero at the end, continuous
    import casadi as ca
    ts = ca.SX.sym("t")
    f = ca.Function("f", [ts], [T.expression(ts)])
    np.testing.assert_allclose(np.array(f.map(t.size)(t)).ravel(), T(t), atol=1e-12)
    # the collocation states at the mesh equal the re-simulation of the replayed torque
    assert paper_solution.verification.state_mismatch < 1e-3


@pytest.mark.parametrize("scheme,degree,order", [("radau", 4, 7), ("legendre", 3, 6)])
def test_collocation_convergence_order(scheme, degree, order):
    """State mismatch at the mesh and verified residual fall at the scheme's order (2s - 1 Radau, 2s Legendre),
    rigid base."""
    m = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))
    pr = RestToRest(m, ANGLE, 5.0)
    v = [solve_rest_to_rest(pr, Collocation(n, degree, scheme)).verification for n in (80, 160)]
    slope = math.log2(v[0].state_mismatch / v[1].state_mismatch)
    assert order - 1.0 <= slope <= order + 1.0
    # the verified residual falls at the same order (measured 6.5 and 5.9)
    slope = math.log2(v[0].residual_tip_amplitude / v[1].residual_tip_amplitude)
    assert order - 1.0 <= slope <= order + 1.0


def test_refinement_reaches_the_tolerance(paper):
    from armocp.ocp import resolving_intervals
    pr = RestToRest(paper, ANGLE, 5.0)
    r = solve_refined(pr, Collocation(4, 5), residual_tol=1e-6)
    assert r.success and r.verification.residual_tip_amplitude <= 1e-6
    ns = [n for n, _ in r.stats["refinement"]]
    # starts on the first mesh that resolves the arm (omega h <= 8: 13 intervals for 20.6 rad/s), then doubles
    assert ns[0] == resolving_intervals(pr) == math.ceil(20.6105 * 5.0 / 8.0)
    assert all(b == 2 * a for a, b in zip(ns, ns[1:])) and len(ns) >= 2


def test_infeasible_request_reports_status():
    m = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))
    r = solve_rest_to_rest(RestToRest(m, ANGLE, 0.5, torque_bound=1.0), Collocation(20, 3), options=SolverOptions(max_iter=300))
    assert r.status == "infeasible" and not r.success
    assert "not possible within |T| <= 1 N m" in r.message and "interval" in r.message


@pytest.mark.parametrize("kw,match", [
    (dict(angle=math.nan), "angle"), (dict(duration=0.0), "duration"), (dict(torque_bound=-1.0), "torque_bound"),
    (dict(objective={"energy": 1.0}), "objective"), (dict(objective={"jerk": 0.0}), "objective")])
def test_bad_problem(paper, kw, match):
    args = dict(angle=ANGLE, duration=5.0) | kw
    with pytest.raises(ValueError, match=match):
        RestToRest(paper, **args)


@pytest.mark.parametrize("kw,match", [
    (dict(free_time="no", objective={"time": 1.0}, torque_bound=5.0), "free_time='no' is not a bool; allowed: True, False"),
    (dict(zero_end_torque="no"), "zero_end_torque='no' is not a bool; allowed: True, False"),
    (dict(objective={"jerk": True}), r"objective\['jerk'\]=True is not a real number; allowed: \[0, inf\)"),
    (dict(free_time=True, torque_bound=5.0, objective={"jerk": 1.0}), "a free final time needs a 'time' weight"),
])
def test_flags_and_weights_are_what_they_claim(paper, kw, match):
    with pytest.raises(ValueError, match=match):
        RestToRest(paper, ANGLE, 5.0, **kw)
    with pytest.raises(TypeError, match="robust_models must be a sequence of ArmModel, got int"):
        RestToRest(paper, ANGLE, 5.0, robust_models=5)


def test_numpy_numbers_are_numbers(paper):
    pr = RestToRest(paper, np.float32(0.4), np.int64(5), torque_bound=np.float64(20.0))
    assert (pr.angle, pr.duration, pr.torque_bound) == (pytest.approx(0.4), 5.0, 20.0)
    assert type(pr.duration) is float and Collocation(np.int64(40)).intervals == 40


def test_a_torque_free_at_the_ends_is_solved_by_collocation_and_refused_by_single_shooting(paper):
    """Single shooting's torque is zero with zero rate at both ends: with zero_end_torque=False the default method is
    collocation, whose optimum uses the freedom (the effort-optimal torque does not start at zero)."""
    from armocp.ocp import SingleShooting, default_method
    pr = RestToRest(paper, 0.4, 5.0, objective={"effort": 1.0}, zero_end_torque=False)
    assert isinstance(default_method(pr), Collocation)
    with pytest.raises(ValueError, match="zero_end_torque=False: single shooting's torque is zero"):
        solve_rest_to_rest(pr, SingleShooting())
    r = solve_rest_to_rest(pr, richer_modes=0)
    assert r.success and abs(r.torque(0.0)) > 1.0


def test_a_free_final_time_is_not_set_by_the_solvers_bracket(paper):
    """The NLP keeps t_f in [0.05, 10] x the guessed duration; a guess of 60 s for a manoeuvre whose minimum time
    is 1.27 s puts the optimum outside it, and the solve is repeated around the bracket's end until it is not."""
    from armocp.ocp.collocation.method import TF_BRACKET
    times = []
    for guess in (2.0, 60.0):
        r = solve_rest_to_rest(RestToRest(paper, 0.4, guess, objective={"time": 1.0}, free_time=True, torque_bound=50.0),
                               Collocation(40, 3), richer_modes=0)
        assert r.success
        times.append(r.final_time)
    assert times[1] == pytest.approx(times[0], rel=1e-6) and times[0] < TF_BRACKET[0] * 60.0


def test_a_local_infeasibility_is_not_called_impossible(paper):
    """Single shooting's first QP fails on 0.4 rad in 0.12 s under |T| <= 1e5 N m, which the cycloid does with
    7.8e3 N m: the status is not_converged with local_infeasibility, not infeasible."""
    r = solve_rest_to_rest(RestToRest(paper, 0.4, 0.12, torque_bound=1e5), richer_modes=0)
    assert r.status == "not_converged" and r.stats["local_infeasibility"]
    assert "not shown impossible" in r.message


def test_refinement_goes_on_past_a_mesh_that_ipopt_finds_locally_infeasible(paper, monkeypatch):
    """0.4 rad in 2 s under |T| <= 20 N m: IPOPT declares 40 x Radau-5 infeasible, the linearised arm can do it, and
    the refinement goes on to 80 intervals instead of stopping. The base stays rigid in the NLP and 80 intervals are
    the largest mesh: the test is about the step past the infeasible mesh, not the base switch or the meshes after
    (on the default base="auto" the 80-interval NLP then varies between runs: solved in one, IPOPT's iteration
    limit in another, docs/guide/ocp.md). Whatever it ends in is not "infeasible", and a success holds the bound and the
    tolerance. The meshes' own results are read where the refinement gets them (one solve of each mesh)."""
    import armocp.ocp.drivers as drivers
    seen = []

    def spy(*args, **kwargs):
        seen.append(drivers_solve(*args, **kwargs))
        return seen[-1]

    drivers_solve = drivers.solve_rest_to_rest
    monkeypatch.setattr(drivers, "solve_rest_to_rest", spy)
    r = solve_refined(RestToRest(paper, 0.4, 2.0, torque_bound=20.0), Collocation(40, 5), richer_modes=0,
                      base="rigid", max_intervals=80)
    first = seen[0]
    assert first.status == "not_converged" and first.stats["local_infeasibility"]
    assert r.status != "infeasible"
    assert r.stats["refinement"][0][0] == 40 and r.stats["refinement"][-1][0] > 40
    if r.success:
        assert r.verification.residual_tip_amplitude <= 1e-6 and r.stats["peak_torque"] <= 20.0 + 1e-6


def test_a_manoeuvre_too_short_to_simulate_is_a_status_not_an_exception(paper, monkeypatch):
    """0.4 rad in 1 ms: the first iterate simulates, CVODES cannot follow the second (CV_TOO_MUCH_WORK), and the
    solve returns that as its status. The iterates' simulations get 10 000 steps, 5 % of simulate's default budget:
    with the default CVODES takes 200 000 steps (14 s) to reach 0.73 ms and stop the same way; the test is the
    status, not the budget."""
    import functools

    import armocp.ocp.shooting.single as single
    monkeypatch.setattr(single, "simulate", functools.partial(single.simulate, max_steps=10_000))
    r = solve_rest_to_rest(RestToRest(paper, 0.4, 0.001), richer_modes=0)
    assert r.status == "failed" and "single shooting stopped" in r.message and "CV_TOO_MUCH_WORK" in r.message
    assert "of 0.001 s" in r.message


@pytest.mark.parametrize("kw,match", [(dict(intervals=1), "intervals"), (dict(degree=8), "degree"),
                                      (dict(scheme="trapezoid"), "scheme")])
def test_bad_collocation(kw, match):
    with pytest.raises(ValueError, match=match):
        Collocation(**kw)


def test_piecewise_quadratic_torque():
    T = PiecewiseQuadraticTorque([0.0, 1.0, 2.0], 0.0, 1.0, [2.0, -2.0])
    assert T(0.5) == pytest.approx(0.5 + 0.25) and T(1.0) == pytest.approx(2.0)
    assert T(1.5) == pytest.approx(2.0 + 3.0 * 0.5 - 0.25) and T(2.5) == 0.0


# ------------------------------------------------------------------ shapers
def test_shapers_cancel_the_linear_first_mode(paper):
    w, z = first_mode(paper)
    assert w == pytest.approx(20.6105, rel=1e-5) and z == 0.0
    A, t = zv(w)
    assert A.sum() == pytest.approx(1.0) and t[1] == pytest.approx(math.pi / w)
    A, t = zvd(w, 0.05)
    assert A.sum() == pytest.approx(1.0) and len(t) == 3
    base = cycloidal_torque(paper, ANGLE, 5.0)
    for kind in ("zv", "zvd"):
        S = shaped_torque(paper, base, kind)
        tf = S.duration
        tr = simulate(paper, S, tf + 5.0, t_eval=np.linspace(0, tf + 5, int(200 * (tf + 5)) + 1), rtol=1e-10, atol=1e-13)
        assert manoeuvre_summary(tr, tf)["residual_tip_amplitude_m"] < 1e-7     # 1.5 mm unshaped
    with pytest.raises(ValueError, match="kind"):
        shaped_torque(paper, base, "zvdd")
    with pytest.raises(ValueError):
        ShapedTorque(base, [0.5, 0.5], [0.0])
    with pytest.raises(ValueError, match="finite"):
        ShapedTorque(base, [0.5, 0.5], [0.0, math.nan])
    from armocp.ocp import cycloid_duration
    with pytest.raises(ValueError, match="torque_bound=0"):
        cycloid_duration(paper, ANGLE, 0)


def test_soft_anisotropic_base_solved_on_the_flexible_model():
    """S1 = 100, S2 = 1e6: the soft direction is resolved, so the NLP keeps the flexible base."""
    m = ArmModel(ArmParameters.paper(S1=100.0), (1,))
    r = solve_rest_to_rest(RestToRest(m, ANGLE, 5.0), Collocation(40, 5))
    assert r.success and r.stats["transcription_base"].startswith("flexible")
    v = r.verification
    assert v.residual_tip_amplitude < 1e-6 and v.final_angle_error < 1e-6 and v.residual_base_amplitude < 1e-8
    # the same problem with the base forced rigid in the NLP: the real base then spoils the manoeuvre
    rigid = solve_rest_to_rest(RestToRest(m, ANGLE, 5.0), Collocation(40, 5), base="rigid")
    assert rigid.success and rigid.stats["transcription_base"].startswith("rigid")
    assert rigid.verification.residual_tip_amplitude > 10 * v.residual_tip_amplitude
    with pytest.raises(ValueError, match="base="):
        solve_rest_to_rest(RestToRest(m, ANGLE, 5.0), Collocation(40, 5), base="soft")


@pytest.fixture(scope="module")
def bounded_multiple_shooting():
    """0.4 rad in 1.5 s under |T| <= 50 N m on a rigid base, one mode: multiple shooting on 20 intervals."""
    from armocp.ocp import solve_multiple_shooting
    m = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))
    pr = RestToRest(m, 0.4, 1.5, torque_bound=50.0)
    return pr, solve_multiple_shooting(pr, 20)


@pytest.mark.xdist_group("bounded_multiple_shooting")
def test_collocation_and_multiple_shooting_agree_on_the_cost(bounded_multiple_shooting):
    """Two routes to the same optimum (same torque parametrisation, the same torque bound): the cost difference
    shrinks as the collocation degree rises and is < 1e-5 relative at degree 5 on the same 20 intervals."""
    pr, ms = bounded_multiple_shooting
    assert ms.success and ms.verification.residual_tip_amplitude < 1e-8
    diff = [abs(solve_rest_to_rest(pr, Collocation(20, d), verify_result=False).cost - ms.cost) / ms.cost
            for d in (3, 5, 7)]
    assert diff[0] > diff[1] > diff[2] and diff[1] < 1e-5


@pytest.mark.slow
@pytest.mark.xdist_group("bounded_multiple_shooting")
def test_multiple_shooting_holds_the_torque_bound_between_its_knots_and_refuses_what_it_does_not_solve(
        bounded_multiple_shooting):
    """0.4 rad in 1.5 s under |T| <= 50 N m on a rigid base: the torque, quadratic on each interval, stays within
    the bound everywhere (|T_k| + |T''| h^2 / 8 at both ends, as in the collocation); a free-time or a robust
    problem is refused rather than solved as a fixed-time nominal one."""
    from armocp.ocp import solve_multiple_shooting
    pr, r = bounded_multiple_shooting
    m = pr.model
    assert r.success and r.verification.residual_tip_amplitude < 1e-8
    assert np.abs(r.torque(np.linspace(0.0, 1.5, 30001))).max() <= 50.0 + 1e-9
    for kw in (dict(free_time=True, objective={"time": 1.0, "jerk": 1e-3}),
               dict(robust_models=(ArmModel(m.params.with_rigidity_error(1.2), (1,)),))):
        with pytest.raises(ValueError, match="multiple shooting solves fixed-time problems on the nominal model"):
            solve_multiple_shooting(RestToRest(m, 0.4, 1.5, torque_bound=50.0, **kw), 20)


def test_multiple_shooting_builds_on_the_node_form():
    """The node form's ODE is MX with a numerical solve (no SX evaluation): multiple shooting builds its
    integrator in the model's own symbols and iterates (here two IPOPT iterations, then the limit; a 1 s manoeuvre
    on three intervals, as the integrator's build, not the manoeuvre, is what is tested)."""
    from armocp.ocp import solve_multiple_shooting
    m = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1, 2))
    assert m.symbolic is ca.MX
    res = solve_multiple_shooting(RestToRest(m, ANGLE, 1.0), 3, options=SolverOptions(max_iter=2))
    assert res.status == "iteration_limit" and res.stats["iterations"] == 2, res.message


def test_minimum_time_under_a_torque_bound(paper):
    """|T| <= 5 N m: the minimum rest-to-rest time lies above the rigid-body bang-bang time and below the
    time of the cycloid whose peak torque is 5 N m; the bound is active and holds *between* the knots."""
    J = paper.params.rigid_inertia
    pr = RestToRest(paper, ANGLE, 5.0, torque_bound=5.0, free_time=True, objective={"time": 1.0, "jerk": 1e-6})
    # 80 intervals (minimum_time's default): at 40, IPOPT's path from the cycloid is sensitive to rounding
    # (measured: with nlpsol's own derivatives 3 of 4 initial durations converge, with the structured ones,
    # equal to 1e-16 at the iterates, 0 of 4; at 80 all 8 converge in 32-46 iterations)
    r = solve_rest_to_rest(pr, Collocation(80, 5))
    assert r.success, r.message
    tf = r.stats["final_time"]
    assert 2 * math.sqrt(ANGLE * J / 5.0) < tf < math.sqrt(2 * math.pi * J * ANGLE / 5.0)
    peak = np.abs(r.torque(np.linspace(0, tf, 200001))).max()
    assert 5.0 * (1 - 1e-3) < peak <= 5.0 * (1 + 1e-8)      # active, and never exceeded on a fine sampling
    assert r.verification.final_angle_error < 1e-5


def test_minimum_time_meets_the_verified_residual_bar(paper):
    """armocp.ocp.minimum_time: the shortest slew whose re-simulation (flexible base) leaves < 1 um."""
    J = paper.params.rigid_inertia
    r = minimum_time(paper, ANGLE, 5.0, smoothing=(1e-5, 1e-3), method=Collocation(80, 5))
    assert r.success, r.message
    assert r.verification.residual_tip_amplitude < 1e-6 and r.verification.final_angle_error < 1e-6
    assert 2 * math.sqrt(ANGLE * J / 5.0) < r.final_time < math.sqrt(2 * math.pi * J * ANGLE / 5.0)
    tries = r.stats["smoothing"]
    # w = 1e-5 is faster but misses the bar (measured 3.5 um: the stiff base the NLP takes as rigid)
    assert len(tries) == 2 and tries[0][2] > 1e-6 and tries[1][2] < 1e-6
    # a smaller smoothing weight gives a shorter manoeuvre (the price of the residual bar)
    assert all(a[1] < b[1] for a, b in zip(tries, tries[1:]))


def test_robust_ocp_is_insensitive_to_stiffness_error(paper):
    """One torque for EI x (0.9, 1, 1.1): each model at rest to < 1 um, where the nominal optimum leaves
    tens of um at EI x 0.9."""
    others = tuple(ArmModel(paper.params.with_rigidity_error(f), (1,)) for f in (0.9, 1.1))
    r = solve_rest_to_rest(RestToRest(paper, ANGLE, 5.0, robust_models=others), Collocation(40, 5))
    assert r.success, r.message
    assert r.verification.residual_tip_amplitude < 1e-6 and r.verification.final_angle_error < 1e-6
    assert len(r.robust) == 2 and all(v.residual_tip_amplitude < 1e-6 for v in r.robust)
    from armocp.ocp import verify
    nominal = solve_rest_to_rest(RestToRest(paper, ANGLE, 5.0), Collocation(40, 5))
    off = verify(RestToRest(others[0], ANGLE, 5.0), nominal.torque)
    assert off.residual_tip_amplitude > 30 * r.robust[0].residual_tip_amplitude
    with pytest.raises(TypeError, match="robust_models"):
        RestToRest(paper, ANGLE, 5.0, robust_models=paper)
    with pytest.raises(ValueError, match="robust_measure"):
        RestToRest(paper, ANGLE, 5.0, robust_models=others, robust_measure="max")


def test_nlp_is_reused_for_problems_of_the_same_structure():
    """Problems that differ in angle, duration, bounds, weights and end conditions share one built NLP
    on a model, and each gives what a freshly built NLP (a new model) gives for it (the full transcription; the
    condensed one's reuse: tests/test_collocation_speed.py)."""
    m = ArmModel(ArmParameters.paper(), (1,))
    full = Collocation(30, 4, condensed=False)
    first = solve_rest_to_rest(RestToRest(m, ANGLE, 5.0), full, verify_result=False)
    assert first.success and not first.stats["nlp_cached"]
    variants = [dict(angle=math.radians(10.0), duration=4.0),
                dict(angle=ANGLE, duration=5.0, rate_bound=6.0, objective={"jerk": 1.0, "effort": 0.5}),
                dict(angle=-ANGLE, duration=6.0, zero_end_torque=False, objective={"rate": 1.0})]
    for kw in variants:
        reused = solve_rest_to_rest(RestToRest(m, **kw), full, verify_result=False)
        fresh = solve_rest_to_rest(RestToRest(ArmModel(ArmParameters.paper(), (1,)), **kw), full, verify_result=False)
        assert reused.stats["nlp_cached"] and not fresh.stats["nlp_cached"], kw
        assert reused.success and fresh.success, kw
        assert reused.cost == pytest.approx(fresh.cost, rel=1e-9), kw
        assert reused.cost != pytest.approx(first.cost, rel=1e-3), kw       # a different problem was solved
        np.testing.assert_allclose(reused.x, fresh.x, rtol=0, atol=1e-9 * np.abs(fresh.x).max())


@pytest.mark.parametrize("condensed", [False, True])
def test_threads_solving_on_one_model_take_turns(condensed):
    """Two threads solving by collocation on one model (its cached NLP one solver's state) give each problem's
    serial answer; unguarded, this aborted the process (malloc: corrupted list)."""
    import concurrent.futures

    method = Collocation(30, 4, condensed=condensed)
    shared = ArmModel(ArmParameters.paper(), (1,))
    angles = [math.radians(a) for a in (22.5, 10.0, 30.0, 15.0)]
    serial = {a: solve_rest_to_rest(RestToRest(shared, a, 5.0), method, verify_result=False, richer_modes=0).cost
              for a in angles}

    def one(a):
        return a, solve_rest_to_rest(RestToRest(shared, a, 5.0), method, verify_result=False, richer_modes=0)
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        for a, r in pool.map(one, angles * 2):
            assert r.success and r.stats["nlp_cached"], a
            assert r.cost == pytest.approx(serial[a], rel=1e-12), a


def test_warm_start_from_a_previous_mesh(paper, paper_solution):
    r = solve_rest_to_rest(RestToRest(paper, ANGLE, 5.0), Collocation(80, 5), initial_guess=paper_solution)
    assert r.success and r.stats["iterations"] <= 5
    assert r.verification.residual_tip_amplitude < 1e-6
    # a result stretched to another duration and angle is a valid warm start too
    other = solve_rest_to_rest(RestToRest(paper, 0.5 * ANGLE, 4.0), Collocation(40, 5), initial_guess=paper_solution)
    assert other.success and other.verification.residual_tip_amplitude < 1e-6
    with pytest.raises(TypeError, match="initial_guess"):
        solve_rest_to_rest(RestToRest(paper, ANGLE, 5.0), Collocation(20, 5), initial_guess=[1.0])


def test_zero_angle_and_unresolvable_meshes_are_rejected(paper):
    with pytest.raises(ValueError, match="nonzero"):
        RestToRest(paper, 0.0, 5.0)
    with pytest.raises(ValueError, match="nonzero"):
        minimum_time(paper, 0.0, 5.0)
    with pytest.raises(ValueError, match="max_intervals"):
        solve_refined(RestToRest(paper, ANGLE, 500.0), Collocation(20, 5), max_intervals=320)


def test_minimum_time_needs_a_bound(paper):
    with pytest.raises(ValueError, match="finite torque_bound"):
        RestToRest(paper, ANGLE, 5.0, free_time=True, objective={"time": 1.0})
    with pytest.raises(ValueError, match="free_time"):
        RestToRest(paper, ANGLE, 5.0, objective={"time": 1.0})


@pytest.mark.parametrize("variant", ["rigid_bounded", "flexible_free_time", "rigid_minimum_time", "robust_worst",
                                     "robust_sum_legendre", "constrained_energy", "robust_constrained"])
def test_structured_derivatives_equal_casadis(variant, monkeypatch):
    """The assembled Jacobian, gradient and Lagrangian Hessian equal what nlpsol derives from the mapped graph
    (the motion rows' derivatives on the model's own span nodes: the assembly is what is tested here, at random
    points far from any manoeuvre; the fewer nodes of the default are tested in tests/test_collocation_speed.py)."""
    import casadi as ca

    from armocp.ocp import _build_nlp
    from armocp.ocp.collocation import derivatives

    monkeypatch.setattr(derivatives, "DERIVATIVE_NODES", "model")

    soft = ArmModel(ArmParameters.paper(S1=100.0, S2=100.0), (1, 2))
    rigid = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))
    others = (ArmModel(rigid.params.with_rigidity_error(0.9), (1,)), ArmModel(rigid.params.with_rigidity_error(1.1), (1,)))
    problem, method = {
        "rigid_bounded": (RestToRest(rigid, 0.4, 5.0, torque_bound=5.0, objective={"jerk": 1.0, "effort": 0.3}),
                          Collocation(6, 3)),
        "flexible_free_time": (RestToRest(soft, 0.4, 5.0, torque_bound=5.0, free_time=True,
                                          objective={"time": 1.0, "rate": 0.1}), Collocation(5, 4)),
        "rigid_minimum_time": (RestToRest(rigid, 0.4, 5.0, torque_bound=5.0, free_time=True,
                                          objective={"time": 1.0, "jerk": 1e-6}), Collocation(5, 5)),
        "robust_worst": (RestToRest(rigid, 0.4, 5.0, robust_models=others), Collocation(4, 2)),
        "robust_sum_legendre": (RestToRest(rigid, 0.4, 5.0, robust_models=others, robust_measure="sum",
                                           torque_bound=5.0), Collocation(4, 3, "legendre")),
        # path constraints (a linear output, one through the equations of motion, one bounded squared) at the
        # mesh and collocation points, the motor-energy slack and the vibration term
        "constrained_energy": (RestToRest(soft, 0.4, 5.0, constraints={"tip_deflection": 0.01, "hub_acceleration": 0.2,
                                                                       "base_displacement": 1e-4},
                                          objective={"jerk": 1.0, "motor_energy": 1.0, "vibration": 0.5}),
                               Collocation(4, 3)),
        "robust_constrained": (RestToRest(rigid, 0.4, 5.0, robust_models=others, constraints={"root_moment": 50.0},
                                          objective={"jerk": 1.0, "motor_energy": 0.5}), Collocation(3, 2)),
    }[variant]
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    mine, ref = (_build_nlp(problem, problem.models, method=method, opts=opts, derivatives=kind)
                 for kind in ("structured", "casadi"))
    rng = np.random.default_rng(1)
    x = rng.uniform(0.5, 1.5, mine.n_variables)
    p = rng.uniform(0.5, 1.5, mine.solver.size1_in("p"))
    lam_g = rng.normal(size=mine.n_constraints)
    names = {"jac_g": ("nlp_jac_g", 1), "grad_f": ("nlp_grad_f", 1), "hess_lag": ("nlp_hess_l", 0)}
    for fn, (name, out) in names.items():
        f_mine, f_ref = mine.solver.get_function(name), ref.solver.get_function(name)
        args = [x, p] + ([0.7, lam_g] if fn == "hess_lag" else [])
        a, b = np.array(ca.densify(f_mine(*args)[out] if f_mine.n_out() > 1 else f_mine(*args))), \
            np.array(ca.densify(f_ref(*args)[out] if f_ref.n_out() > 1 else f_ref(*args)))
        assert a.shape == b.shape
        assert np.abs(a).max() > 0
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(b).max(), err_msg=fn)


def test_flexible_base_in_the_nlp_lowers_the_residual_floor(paper):
    """base="flexible" on the paper's stiff base: the unresolved base's end state is free, IPOPT converges in a
    few iterations, and the verified residual falls well below the ~1e-7 m floor of the rigid-base NLP
    (measured at 60 x Radau-5: 4.3 nm flexible, 1.0e-7 m rigid at 80 intervals)."""
    r = solve_rest_to_rest(RestToRest(paper, ANGLE, 5.0), Collocation(60, 5), base="flexible")
    assert r.success and r.stats["iterations"] <= 10, r.message
    assert "end state is free" in r.stats["transcription_base"]
    assert r.verification.residual_tip_amplitude < 2e-8
    assert r.verification.final_angle_error < 1e-7
    rigid = solve_rest_to_rest(RestToRest(paper, ANGLE, 5.0), Collocation(60, 5))
    assert rigid.stats["transcription_base"].startswith("rigid")
    assert r.verification.residual_tip_amplitude < 0.2 * rigid.verification.residual_tip_amplitude


def test_refinement_switches_to_the_flexible_base_at_the_rigid_floor(paper):
    """residual_tol = 1e-8 is below the rigid-base NLP's floor (~1e-7 m): doubling stalls (157 -> 101 nm
    measured), so the same mesh is solved with the compliant base in the NLP, which meets it (0.34 nm)."""
    r = solve_refined(RestToRest(paper, ANGLE, 5.0), Collocation(40, 5), residual_tol=1e-8)
    assert r.success, r.message
    meshes = [n for n, _ in r.stats["refinement"]]
    assert meshes == [40, 80, 80] and r.stats["base_switch"] == 80
    assert r.stats["refinement"][1][1] > 0.5 * r.stats["refinement"][0][1]       # the stall that triggered it
    assert r.verification.residual_tip_amplitude < 1e-8
    assert "flexible" in r.stats["transcription_base"]


def test_solver_and_warm_start_options_are_checked_for_every_method(paper):
    from armocp.ocp import SingleShooting
    from armocp.ocp.options import _hsl_available
    pr = RestToRest(paper, ANGLE, 5.0)
    with pytest.raises(TypeError, match="options"):
        solve_rest_to_rest(pr, SingleShooting(), options={"tol": 1e-6})
    with pytest.raises(ValueError, match="base='Rigid'"):
        solve_rest_to_rest(pr, SingleShooting(), base="Rigid")
    with pytest.raises(TypeError, match="initial_guess must be an OcpResult or a TorqueInput, got int"):
        solve_rest_to_rest(pr, SingleShooting(), initial_guess=5)
    with pytest.raises(TypeError, match="problem must be a RestToRest"):
        solve_refined("x")
    with pytest.raises(TypeError, match="model"):
        minimum_time("m", ANGLE, 5.0)
    if not _hsl_available():
        with pytest.raises(ValueError, match="linear_solver='ma27' needs the HSL library"):
            SolverOptions(linear_solver="ma27")
