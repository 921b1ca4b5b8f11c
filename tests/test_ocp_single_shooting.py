"""armocp.ocp.shooting.single: the method, against collocation and the physics, and its failure modes."""

import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters
from armocp.ocp import (
    Collocation,
    RestToRest,
    SingleShooting,
    Status,
    default_method,
    minimum_time,
    richer_model,
    solve_converged,
    solve_rest_to_rest,
)
from armocp.ocp.shooting import linear_feasible, torque_knots

ANGLE = math.radians(22.5)


@pytest.fixture(scope="module")
def rigid2():
    return ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1, 2))


def test_the_knots_vary_and_cover_the_manoeuvre():
    k = torque_knots(5.0, 60)
    h = np.diff(k)
    assert k[0] == 0.0 and k[-1] == pytest.approx(5.0, abs=1e-14) and np.all(h > 0)
    assert 0.7 < h.min() / h.mean() < 0.8 and 1.2 < h.max() / h.mean() < 1.3      # +-25 %: no uniform grid


def test_single_shooting_brings_two_modes_to_rest_and_agrees_with_collocation(rigid2):
    """The same objective, two transcriptions: costs within the difference the torque grids allow."""
    pr = RestToRest(rigid2, ANGLE, 5.0)
    s = solve_rest_to_rest(pr, SingleShooting(), richer_modes=0)
    assert s.success, s.message
    assert s.verification.residual_tip_amplitude < 1e-8 and s.verification.final_angle_error < 1e-8
    c = solve_rest_to_rest(pr, Collocation(80, 5), richer_modes=0)
    assert c.success
    # 60 shooting pieces against 80 x 5 collocation points: the optimum's cost, to a few per cent
    assert s.cost == pytest.approx(c.cost, rel=0.05)
    assert np.abs(s.torque(np.linspace(0, 5, 201)) - c.torque(np.linspace(0, 5, 201))).max() < 0.05 * 5.3


def test_the_residual_on_the_design_model_is_not_the_one_on_the_richer_model(rigid2):
    r = solve_rest_to_rest(RestToRest(rigid2, ANGLE, 5.0))
    assert isinstance(default_method(RestToRest(rigid2, ANGLE, 5.0)), SingleShooting)
    assert r.richer_modes == (1, 2, 3, 4) and richer_model(rigid2).modes == (1, 2, 3, 4)
    # two modes: the design is at rest; on modes 1-4 the truncation of the two-mode basis shows (~1e-6 m)
    assert r.verification.residual_tip_amplitude < 1e-8 < r.richer.residual_tip_amplitude
    assert r.mode_converged is False


def test_a_torque_bound_holds_between_the_knots(rigid2):
    r = solve_rest_to_rest(RestToRest(rigid2, ANGLE, 5.0, torque_bound=5.0), SingleShooting(), richer_modes=0)
    assert r.success, r.message
    peak = np.abs(r.torque(np.linspace(0, 5, 200001))).max()
    assert 4.99 < peak <= 5.0 * (1 + 1e-8)
    assert r.verification.residual_tip_amplitude < 1e-8


def test_an_infeasible_bound_is_reported_before_any_simulation(rigid2):
    r = solve_rest_to_rest(RestToRest(rigid2, ANGLE, 5.0, torque_bound=1.0), SingleShooting())
    assert r.status == Status.INFEASIBLE and r.verification is None
    assert "not possible within |T| <= 1 N m" in r.message and "bang-bang" in r.message
    assert not linear_feasible(RestToRest(rigid2, ANGLE, 3.9, torque_bound=5.0))
    assert linear_feasible(RestToRest(rigid2, ANGLE, 5.0, torque_bound=5.0))


def test_minimum_time_lies_between_the_bang_bang_and_the_cycloid(rigid2):
    J = rigid2.params.rigid_inertia
    r = minimum_time(rigid2, ANGLE, 5.0, richer_modes=0)
    assert r.success, r.message
    assert 2 * math.sqrt(ANGLE * J / 5.0) < r.final_time < math.sqrt(2 * math.pi * J * ANGLE / 5.0)
    assert np.abs(r.torque(np.linspace(0, r.final_time, 100001))).max() <= 5.0 * (1 + 1e-8)
    assert r.verification.residual_tip_amplitude < 1e-6
    lo, hi = r.stats["bisection"][-1]
    assert hi - lo <= 1e-4 * hi


def test_a_robust_design_brings_every_model_to_rest(rigid2):
    p = rigid2.params
    others = tuple(ArmModel(p.with_rigidity_error(f), rigid2.modes) for f in (0.9, 1.1))
    r = solve_rest_to_rest(RestToRest(rigid2, ANGLE, 5.0, robust_models=others, robust_measure="sum"), richer_modes=0)
    assert r.success and len(r.robust) == 2
    assert all(v.residual_tip_amplitude < 1e-7 for v in (r.verification, *r.robust))
    assert isinstance(default_method(RestToRest(rigid2, ANGLE, 5.0, robust_models=others)), SingleShooting)


def _worst_case(factors, *, weight, method, target=None):
    """One mode on a rigid base, the nominal arm at rest and EI x ``factors`` by the worst case (by default at
    ``robust_weight`` alone, ``robust_target=None``, as collocation weighs it)."""
    p = ArmParameters.paper(S1=math.inf, S2=math.inf)
    others = tuple(ArmModel(p.with_rigidity_error(f), (1,)) for f in factors)
    problem = RestToRest(ArmModel(p, (1,)), ANGLE, 5.0, robust_models=others, robust_measure="worst",
                         robust_weight=weight, robust_target=target)
    return solve_rest_to_rest(problem, method, richer_modes=0)


def test_the_worst_case_by_single_shooting_leaves_its_worst_models_at_one_residual():
    """The minimax property: at the optimum of max_j E_j the models that set it are active, their residuals equal.
    EI x 0.8 and 1.2 with a weight (1e-3) that leaves the worst well above both the verification's floor and the
    iterations' settling (measured: 2.6072 um on both). The nominal model stays at rest."""
    r = _worst_case((0.8, 1.2), weight=1e-3, method=SingleShooting(linear_modes=0))
    assert r.success, r.message
    lo, hi = sorted(v.residual_tip_amplitude for v in r.robust)
    assert lo > 1e-6 and hi - lo <= 1e-3 * hi, (lo, hi)
    assert r.verification.residual_tip_amplitude < 1e-8
    assert "robust models 1, 2 at the largest energy" in r.message and f"worst residual is {hi:.3g} m" in r.message


def test_the_worst_case_is_driven_to_its_target_whatever_the_weight():
    """robust_target: the worst model's residual is brought to the target, not traded against the objective at
    robust_weight. The same problem as above (at the weight alone: 2.61 um on both models) with a target of 1 um:
    both worst models verified at the target (within the iterations' settling), still equal; a target below what
    the torque grid can reach (1 pm) is reported missed, the worst then near the floor of the target's weight (far
    below the 1 um design's). Measured: 1.00002 and 0.99998 um; missed, 0.10 nm and 0.035 nm; the objective 8.2987, 8.2996 and
    8.3002 (the weight alone traded 2.6 um for 1e-4 of it)."""
    method = SingleShooting(linear_modes=0)
    free = _worst_case((0.8, 1.2), weight=1e-3, method=method)
    aimed = _worst_case((0.8, 1.2), weight=1e-3, method=method, target=1e-6)
    assert free.success and aimed.success, (free.message, aimed.message)
    lo, hi = sorted(v.residual_tip_amplitude for v in aimed.robust)
    assert max(v.residual_tip_amplitude for v in free.robust) > 2e-6
    assert hi == pytest.approx(1e-6, rel=0.02) and hi - lo <= 1e-3 * hi, (lo, hi)
    assert aimed.stats["robust_target_met"] and "within robust_target=1e-06 m" in aimed.message
    assert aimed.verification.residual_tip_amplitude < 1e-8
    floor = _worst_case((0.8, 1.2), weight=1e-3, method=method, target=1e-12)
    assert floor.success and not floor.stats["robust_target_met"], floor.message
    assert "robust_target=1e-12 m NOT met (out of reach" in floor.message
    assert 1e-12 < max(v.residual_tip_amplitude for v in floor.robust) < 0.5 * lo
    assert free.stats["robust_target"] is None and free.stats["robust_target_met"] is None     # no target: no verdict


def test_a_target_the_iterations_stopped_short_of_is_not_called_out_of_reach():
    """The same reachable 1 um target after one Newton iteration (measured: 2.06 um, iteration_limit): missed, but
    because the iterations stopped, which the message says (not the torque grid's floor)."""
    short = _worst_case((0.8, 1.2), weight=1e-3, method=SingleShooting(linear_modes=0, max_iter=1), target=1e-6)
    assert short.status == "iteration_limit" and short.stats["robust_target_met"] is False, short.message
    assert "robust_target=1e-06 m NOT met (the iterations stopped before" in short.message
    assert "out of reach" not in short.message


@pytest.mark.parametrize("bad", [-1e-7, 0.0, math.nan, "1e-7"])
def test_robust_target_is_validated(bad):
    from armocp.errors import InvalidArgument
    model = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))
    with pytest.raises(InvalidArgument, match=r"robust_target=.* allowed: \(0, inf\) m \(None: no target\)"):
        RestToRest(model, ANGLE, 5.0, robust_target=bad)
    assert RestToRest(model, ANGLE, 5.0).robust_target == 1e-7
    assert RestToRest(model, ANGLE, 5.0, robust_target=None).robust_target is None


@pytest.mark.slow
def test_the_worst_case_by_single_shooting_agrees_with_collocation():
    """Two transcriptions of one worst-case problem (the one above) on 120 torque pieces each (the optimum's worst
    moves with the torque grid: 2.61 um on 60 shooting pieces, 2.29 um on Collocation(80, 5)). Measured: worst
    2.1075 um (shooting) and 2.0989 um (collocation), costs 8.25942 and 8.25913, torques within 0.01 N m of 5.3."""
    s = _worst_case((0.8, 1.2), weight=1e-3, method=SingleShooting(intervals=120, linear_modes=0))
    c = _worst_case((0.8, 1.2), weight=1e-3, method=Collocation(120, 5))
    assert s.success and c.success, (s.message, c.message)
    ws, wc = (max(v.residual_tip_amplitude for v in r.robust) for r in (s, c))
    assert ws == pytest.approx(wc, rel=0.02) and s.cost == pytest.approx(c.cost, rel=1e-3)
    t = np.linspace(0, 5, 501)
    assert np.abs(s.torque(t) - c.torque(t)).max() < 0.005 * np.abs(c.torque(t)).max()


def test_the_worst_case_takes_the_robust_models_richer_models_too():
    """With linear_modes (the default) each robust model's richer model enters the worst case (its extra modes
    predicted by the linearised models): the richer models of the robust ones are then held within the worst
    residual, where the design over the one-mode models alone leaves them a hundred times above it (it excites their
    modes 2 and 3). Measured: worst 25.6 um, richer 25.1 and 8.7 um (with the models between the listed ones, the
    default); alone: worst 2.61 um, richer up to 311 um."""
    from armocp.ocp import verify
    p = ArmParameters.paper(S1=math.inf, S2=math.inf)
    richer = [richer_model(ArmModel(p.with_rigidity_error(f), (1,))) for f in (0.8, 1.2)]
    ratio = {}
    for modes in (0, 2):
        r = _worst_case((0.8, 1.2), weight=1e-3, method=SingleShooting(linear_modes=modes))
        assert r.success, r.message
        worst = max(v.residual_tip_amplitude for v in r.robust)
        ratio[modes] = max(verify(RestToRest(m, ANGLE, 5.0), r.torque).residual_tip_amplitude for m in richer) / worst
    assert ratio[2] <= 1.05 and ratio[0] > 30, ratio


def test_the_worst_case_holds_the_richer_models_between_the_listed_ones_too():
    """With linear_modes the worst case also takes richer models between neighbouring listed ones (EI x 0.8, 1, 1.2:
    33 models, their stiffness matrices interpolated, exact in EI; predicted, not simulated) on enough torque pieces
    to shape the spectrum above mode 2 (248): the richer models between the listed ones, verified, then stay within
    the worst case's level (the worst verified on the robust models), where the listed models alone let them swing
    above it (modes 2 and 3 change phase with EI faster than mode 1). Measured: 23.9 um between against a worst of
    25.6 um; alone 152 um against 36.6 um (at EI x 0.9)."""
    from armocp.ocp import verify
    p = ArmParameters.paper(S1=math.inf, S2=math.inf)
    between = [richer_model(ArmModel(p.with_rigidity_error(f), (1,))) for f in (0.9, 1.1, 1.15)]
    ratio = {}
    for count in (None, 0):
        r = _worst_case((0.8, 1.2), weight=1e-3, method=SingleShooting(robust_between=count))
        assert r.success, r.message
        worst = max(v.residual_tip_amplitude for v in r.robust)
        ratio[count] = max(verify(RestToRest(m, ANGLE, 5.0), r.torque).residual_tip_amplitude for m in between) / worst
    assert ratio[None] <= 1.05 and ratio[0] > 3, ratio


def test_a_linear_model_from_its_own_matrices_is_the_models_linearisation():
    """Two routes to the free-hub arm at rest: the linearisation (state_matrices) and the matrices M, D, K that the
    worst case's models between two listed ones are built from (:class:`_Linear` with ``matrices``)."""
    from armocp.ocp.shooting.linear_step import _Linear
    model = richer_model(ArmModel(ArmParameters.paper(damping_ratio=0.01), (1,)))
    a, b = _Linear(model), _Linear(model, model.linear_matrices())
    for x, y in ((a.A, b.A), (a.B, b.B), (a.Er, b.Er), (a.frequencies, b.frequencies)):
        assert np.abs(x - y).max() <= 1e-10 * np.abs(x).max()


def test_robust_between_is_validated():
    from armocp.errors import InvalidArgument
    with pytest.raises(InvalidArgument, match=r"robust_between=-1 .*allowed: an integer in \[0, 1000\]"):
        SingleShooting(robust_between=-1)
    assert SingleShooting(robust_between=3).robust_between == 3 and SingleShooting().robust_between is None


@pytest.mark.slow
def test_a_robust_design_returns_the_iterate_best_for_every_model_not_the_nominal_one():
    """EI x 0.80 ... 1.20 (eight models beside the nominal, one mode, the paper's base): the torque is the
    iterate with the smallest summed objective. Choosing it by the nominal model's residual alone returned
    the first iterate, 1.8e-7 m on EI x 0.8, against 2.7e-8 m."""
    p = ArmParameters.paper()
    nominal = ArmModel(p, (1,))
    others = tuple(ArmModel(p.with_rigidity_error(f), (1,)) for f in (0.80, 0.85, 0.90, 0.95, 1.05, 1.10, 1.15, 1.20))
    r = solve_rest_to_rest(RestToRest(nominal, ANGLE, 5.0, robust_models=others, robust_measure="sum"), richer_modes=0)
    assert r.success and r.stats["iterations"] >= 2
    assert max(v.residual_tip_amplitude for v in r.robust) < 5e-8
    assert r.verification.residual_tip_amplitude < 1e-8


def test_a_converged_design_adds_modes_until_the_richer_residual_settles():
    model = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))
    # the design modes only (no linearised extra modes): one mode leaves ~0.3 mm on three, so modes are added
    r = solve_converged(RestToRest(model, ANGLE, 5.0), SingleShooting(linear_modes=0), residual_tol=1e-6, max_modes=6)
    ladder = r.stats["mode_ladder"]
    assert r.success and len(ladder) >= 2 and ladder[0][0] == (1,)
    assert ladder[0][3] > 1e-4 and 1e-6 >= ladder[-1][3]
    assert r.richer.residual_tip_amplitude <= 1e-6
    # with the default, modes 2 and 3 are brought to rest through their linear model: one round suffices
    d = solve_converged(RestToRest(model, ANGLE, 5.0), residual_tol=1e-6, max_modes=6)
    assert d.success and len(d.stats["mode_ladder"]) == 1 and d.richer.residual_tip_amplitude <= 1e-6


def test_a_design_converged_in_modes_above_the_callers_bar_is_not_called_solved():
    """Psi = 75 deg, three modes: the design leaves ~1e-10 m and five modes ~5e-11 m, converged in modes (both
    at the verification's floor), so the ladder stops; with residual_tol = 1e-11 m the richer residual is above
    the caller's bar, and the status says so instead of "solved". At 1e-6 m the same design is solved."""
    p = ArmParameters.paper(setting_angle=math.radians(75.0))
    problem = RestToRest(ArmModel(p, (1, 2, 3)), math.radians(22.5), 5.0)
    strict = solve_converged(problem, residual_tol=1e-11)
    r = strict.richer.residual_tip_amplitude
    assert len(strict.stats["mode_ladder"]) == 1 and strict.mode_converged and r > 1e-11
    assert strict.status == Status.NOT_CONVERGED and not strict.success
    assert "has converged in modes" in strict.message and "above residual_tol = 1e-11 m" in strict.message
    assert f"{r:.3g} m" in strict.message
    assert solve_converged(problem, residual_tol=1e-6).status == Status.SOLVED


def test_the_mode_ladder_shares_max_time_and_stops_before_a_design_it_cannot_finish(monkeypatch):
    """The rigid-base 1-mode design leaves ~0.3 mm on three modes, so the ladder would climb; on a clock
    where each reading advances 40 s and max_time = 100 s, the first design gets the 60 s left, and the
    next one (predicted at twice the first's 40 s) is not started: TIME_LIMIT after one round."""
    import types

    from armocp.ocp import SolverOptions, drivers
    readings = iter(range(0, 4000, 40))
    monkeypatch.setattr(drivers, "time", types.SimpleNamespace(perf_counter=lambda: float(next(readings))))
    seen = []
    real = drivers.solve_rest_to_rest
    monkeypatch.setattr(drivers, "solve_rest_to_rest", lambda *a, **k: seen.append(k["options"].max_time) or real(*a, **k))
    model = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))
    r = solve_converged(RestToRest(model, ANGLE, 5.0), SingleShooting(linear_modes=0), residual_tol=1e-6,
                        options=SolverOptions(max_time=100.0))
    assert seen == [60.0]
    assert r.status == Status.TIME_LIMIT and "max_time = 100 s would be passed" in r.message
    assert "modes (1, 2, 3)" in r.message and len(r.stats["mode_ladder"]) == 1 and r.verification is not None


def test_free_time_is_refused_with_the_method_that_solves_it(rigid2):
    with pytest.raises(ValueError, match="free_time"):
        solve_rest_to_rest(RestToRest(rigid2, ANGLE, 5.0, torque_bound=5.0, free_time=True,
                                      objective={"time": 1.0, "jerk": 1e-3}), SingleShooting())


def test_the_sensitivities_along_a_trajectory_predict_the_nonlinear_change_of_the_terminal_state():
    """Two routes to d z(t_f) / d jerk_k: the model's exact Jacobian held over each torque interval
    along the simulated trajectory, and central differences of nonlinear simulations. At rest the first
    is the linearisation at rest itself; along a 1.5 rad turn on an anisotropic base the trajectory's
    agrees to 0.3-1.1 % (A frozen over each interval), the linearisation at rest to 7 %."""
    from armocp import simulate
    from armocp.ocp.shooting.linear_step import _linear, _sensitivity, _terminal, _trajectory_sensitivity
    from armocp.ocp.shooting.single import _torque

    model = ArmModel(ArmParameters.paper(S1=100.0, S2=1e6), (1, 2))
    knots = torque_knots(5.0, 40)
    h = np.diff(knots)
    at_rest = _trajectory_sensitivity(model, h, x_mid=np.zeros((model.n_states, h.size)), T_mid=np.zeros(h.size),
                                      x_end=np.zeros(model.n_states))
    np.testing.assert_allclose(at_rest, _sensitivity(_linear(model), h), rtol=0, atol=1e-12 * np.abs(at_rest).max())

    u_n = 1.0
    mid = 0.5 * (knots[1:] + knots[:-1])
    A = 6.0 * model.params.rigid_inertia / 5.0**2                    # T ~ A (1 - cos 2 pi t / 5) / 2: ~1.5 rad
    v = -0.5 * A * (2 * math.pi / 5.0) ** 3 * np.sin(2 * math.pi * mid / 5.0)
    torque = _torque(v, knots, u_n=u_n)
    tr = simulate(model, torque, 5.0, t_eval=np.r_[0.0, mid, 5.0], rtol=1e-11, atol=1e-14)
    assert abs(tr.hub_angle[-1]) > 1.0                                 # the hub turns by more than 57 deg
    S = _trajectory_sensitivity(model, h, x_mid=tr.x[:, 1:-1], T_mid=np.asarray(torque(mid)), x_end=tr.x[:, -1])
    S_rest = _sensitivity(_linear(model), h)
    rows = slice(0, model.n_states)
    for k in (3, 17, 33):
        eps = 1e-3
        ends = []
        for sign in (1.0, -1.0):
            w = v.copy()
            w[k] += sign * eps
            x = simulate(model, _torque(w, knots, u_n=u_n), 5.0, t_eval=[0.0, 5.0], rtol=1e-11, atol=1e-14).x[:, -1]
            ends.append(_terminal(model, x))
        fd = (ends[0] - ends[1]) / (2 * eps)
        err = np.linalg.norm(S[rows, k] - fd) / np.linalg.norm(fd)
        err_rest = np.linalg.norm(S_rest[rows, k] - fd) / np.linalg.norm(fd)
        assert err < 0.02 and err_rest > 4 * err, (k, err, err_rest)      # measured: 1.1 % against 7 %


def test_a_stalled_design_goes_on_with_sensitivities_along_its_trajectory():
    """An anisotropic base (S1 = 100, S2 = 1e6): the rotation turns the soft direction under the arm and
    the iterations on the linearisation at rest stalled at 24 um; linearised along the best iterate's
    trajectory they settle at the verification's floor, and the result says so."""
    model = ArmModel(ArmParameters.paper(S1=100.0, S2=1e6), (1, 2, 3))
    sol = solve_rest_to_rest(RestToRest(model, ANGLE, 5.0), richer_modes=0)
    assert sol.status == Status.SOLVED, sol.message
    assert sol.stats["relinearised"] and "linearised along the best iterate's trajectory" in sol.message
    assert sol.verification.residual_tip_amplitude < 1e-8
    paper = solve_rest_to_rest(RestToRest(ArmModel(ArmParameters.paper(), (1, 2, 3)), ANGLE, 5.0), richer_modes=0)
    assert paper.stats["relinearised"] == []                           # where the rest linearisation works


@pytest.mark.parametrize("case", [dict(modes=(1,)), dict(modes=(1, 2, 3, 4, 5)), dict(modes=(1, 2, 3, 4, 5, 6, 7)),
                                  dict(modes=(1, 2, 3), damping_ratio=0.02, tip_mass=5.0),
                                  dict(modes=(1, 2), S1=math.inf, S2=math.inf)],
                         ids=["one_mode", "five_modes", "seven_modes", "damped_payload", "rigid_base"])
def test_the_spectral_sensitivity_is_the_matrix_exponentials_one(case):
    """The range design's route to S (the linear model's spectral decomposition, no exponential per piece) against a
    matrix exponential per piece, on the arm's free-hub A (its rigid rotation a nilpotent block, the flexible modes
    diagonalisable): the same S to 1e-12 of its largest entry, on the +-25 % grid of 120 pieces."""
    from armocp.ocp.shooting.linear_step import _linear, _propagate, _spectral_sensitivity

    modes = case.pop("modes")
    model = ArmModel(ArmParameters.paper(**case), modes)
    lin = _linear(model)
    h = np.diff(torque_knots(5.0, 120))
    S = _spectral_sensitivity(lin.A, lin.B[:, 0], h)
    ref = _propagate(lambda k: (lin.A, lin.B[:, 0]), h, terminal=np.eye(2 * lin.n + 2), constant=True)
    assert S is not None
    assert np.abs(S - ref).max() <= 1e-12 * np.abs(ref).max()


def test_the_spectral_sensitivity_refuses_a_matrix_it_cannot_diagonalise():
    """A flexible part with a Jordan block (a double eigenvalue -1 with one eigenvector): None, and _sensitivity then
    takes the exponentials."""
    from armocp.ocp.shooting.linear_step import _propagate, _sensitivity, _spectral_sensitivity

    A = np.array([[-1.0, 1.0], [0.0, -1.0]])
    b = np.array([0.0, 1.0])
    h = np.diff(torque_knots(2.0, 10))
    assert _spectral_sensitivity(A, b, h) is None
    lin = type("Lin", (), {"A": A, "B": b[:, None], "n": 1})()
    ref = _propagate(lambda k: (A, b), h, terminal=np.eye(4), constant=True)
    np.testing.assert_array_equal(_sensitivity(lin, h, spectral=True), ref)
