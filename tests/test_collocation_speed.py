"""Direct collocation's cheaper derivatives: the motion rows' Jacobian and Hessian on fewer span nodes
(armocp.ocp.collocation.derivatives) are the model's along a manoeuvre and give the same solution; the condensed
transcription (armocp.ocp.collocation.condensed) solves the full one's discrete equations."""

import dataclasses
import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate
from armocp.errors import InvalidArgument
from armocp.ocp import Collocation, RestToRest, SolverOptions, resolving_intervals, solve_rest_to_rest
from armocp.ocp.collocation import derivatives
from armocp.ocp.collocation.nlp_model import BASE_TRANSITION_ERROR, _base_carried
from armocp.ocp.collocation.nlp_model import _rigid_twin as rigid_twin
from armocp.ocp.collocation.warmstart import _scales
from armocp.ocp.problem import _torque_scale

ANGLE = math.radians(22.5)


@pytest.fixture(scope="module")
def three():
    return ArmModel(ArmParameters.paper(), (1, 2, 3))


def _scaled_point_derivatives(model, twin, n_points=60):
    """(J, H) of the motion rows on ``model`` and on ``twin`` at points of the cycloidal manoeuvre, in the NLP's
    scaled variables (its scales from that manoeuvre), with multipliers of unit size; shapes (n_rows, n_v, n)
    and (n_v, n_v, n)."""
    torque = cycloidal_torque(model, ANGLE, 5.0)
    tr = simulate(model, torque, 5.0, t_eval=np.linspace(0.0, 5.0, n_points), rtol=1e-8, atol=1e-11)
    pr = RestToRest(model, ANGLE, 5.0)
    ys, an, _, rs = _scales(pr, (model,), warms=[tr], torque_scale=_torque_scale(model, pr.rotation, 5.0), tf=5.0)
    n, nd = model.n_states, model.n_dof
    acc = np.array(model.ode.map(n_points)(tr.x, tr.u))[nd:]
    V = np.vstack([tr.x / ys[:n, None], acc / an[:, None], tr.u[None, :] / ys[n]])
    Q = np.repeat(np.r_[ys[:n], an, ys[n], rs][:, None], n_points, 1)
    lam = np.random.default_rng(0).standard_normal((nd, n_points))
    out = []
    for m in (model, twin):
        _, jac, hess = derivatives._motion_functions(m)
        nv = jac.size2_out(0)
        J = np.array(jac.map(n_points)(V, Q)).reshape(nd, nv, n_points, order="F")
        H = np.array(hess.map(n_points)(V, Q, lam)).reshape(nv, nv, n_points, order="F")
        out.append((J, H))
    return out


def test_the_derivatives_on_fewer_nodes_are_the_models_along_a_manoeuvre(three):
    """On 10 + ceil(p_3) = 18 span nodes (the model has 28) the Jacobian is the model's to 1e-9 of each row's
    largest entry and the Hessian to 1e-8 of each entry, in the scaled variables along the cycloidal
    manoeuvre (measured 6e-13 and 9e-10); on 12 nodes the Hessian is not (measured 2e-5): the nodes matter."""
    twin = derivatives._derivative_twin(three)
    assert twin.nodes == derivatives.derivative_nodes(three) == 18 < three.nodes
    assert twin.modes == three.modes and twin.params == three.params
    (J0, H0), (J1, H1) = _scaled_point_derivatives(three, twin)
    row = np.abs(J0).max(axis=1, keepdims=True)
    assert (np.abs(J1 - J0) / row).max() <= 1e-9
    big = np.abs(H0) > 1e-12 * np.abs(H0).max()
    assert (np.abs(H1 - H0)[big] / np.abs(H0)[big]).max() <= 1e-8
    with pytest.warns(RuntimeWarning, match="fewer than"):
        coarse = ArmModel(three.params, three.modes, nodes=12)
    _, (_, H2) = _scaled_point_derivatives(three, coarse)
    assert (np.abs(H2 - H0)[big] / np.abs(H0)[big]).max() > 1e-6


def test_one_mode_keeps_its_scalar_derivatives():
    """The scalar (monomial) form of one mode has no span nodes to spare: its twin is itself."""
    one = ArmModel(ArmParameters.paper(), (1,))
    assert derivatives._derivative_twin(one) is one


def test_the_derivatives_on_fewer_nodes_give_the_same_solution(monkeypatch):
    """Three modes on the mesh that resolves them (67 x Radau-5), the compliant base in the NLP: the motion rows'
    derivatives on 18 span nodes and on the model's 28 give the same torque, cost and verified residual to the
    solver's tolerance (the rows' values, which IPOPT makes zero, are the model's in both; measured: the
    torques 6e-14 of the peak apart, the costs 1e-13, both in 3 iterations)."""
    def solve(nodes):
        monkeypatch.setattr(derivatives, "DERIVATIVE_NODES", nodes)
        model = ArmModel(ArmParameters.paper(), (1, 2, 3))          # a model of its own: its own NLP cache
        problem = RestToRest(model, ANGLE, 5.0)
        return solve_rest_to_rest(problem, Collocation(resolving_intervals(problem), 5), base="flexible",
                                  richer_modes=0)

    fast, exact = solve("coarse"), solve("model")
    assert fast.success and exact.success, (fast.message, exact.message)
    t = np.linspace(0.0, 5.0, 2001)
    peak = np.abs(exact.torque(t)).max()
    assert np.abs(fast.torque(t) - exact.torque(t)).max() <= 1e-8 * peak
    assert fast.cost == pytest.approx(exact.cost, rel=1e-9)
    a, b = fast.verification.residual_tip_amplitude, exact.verification.residual_tip_amplitude
    assert abs(a - b) <= 0.01 * b + 1e-12


def test_the_threaded_point_functions_equal_the_serial_ones(three, monkeypatch):
    """The point rows mapped over threads (derivatives.POINT_THREADS) give the serial map's values, Jacobian and
    Hessian bit for bit: the points are split into blocks, each point evaluated by the same function."""
    import casadi as ca

    n_points, rng = 37, np.random.default_rng(1)
    functions = derivatives._motion_rows(three)
    nv, nq = functions[1].size2_out(0), functions[0].size1_in(1)
    nz = n_points * nv + 5
    cols = rng.permutation(nz)[: n_points * nv].reshape(n_points, nv).astype(np.int64)
    z, lam = ca.MX.sym("z", nz), ca.MX.sym("lam", n_points * functions[0].size1_out(0))
    pars = ca.DM(rng.uniform(0.5, 2.0, (nq, 1)))
    zv, lv = rng.uniform(-1.0, 1.0, nz), rng.standard_normal(lam.shape[0])

    def evaluate(threads):
        monkeypatch.setattr(derivatives, "POINT_THREADS", threads)
        pt = derivatives.PointRows("motion", functions, cols, pars)
        f = ca.Function("f", [z, lam], [pt.value(z), pt.jacobian(z, nz, lam.shape[0]), pt.hessian(z, lam, nz)])
        return [np.array(ca.densify(v)) for v in f(zv, lv)]

    serial, threaded = evaluate(1), evaluate(2)
    for a, b in zip(serial, threaded):
        assert np.abs(a).max() > 0
        np.testing.assert_array_equal(a, b)


def test_the_stats_split_the_solve_time():
    """``stats["evaluation_times"]`` (the NLP solver's own counters) and ``stats["warm_start_time"]`` split the
    call's time: each part is positive (the Hessian and the Jacobian are evaluated in every iteration, so a
    counter name that does not match gives 0 and fails here) and within the time it is part of."""
    model = ArmModel(ArmParameters.paper(), (1,))
    res = solve_rest_to_rest(RestToRest(model, ANGLE, 5.0), Collocation(20, 5), richer_modes=0)
    assert res.success, res.message
    ev = res.stats["evaluation_times"]
    assert set(ev) == {"hessian", "jacobian", "other"}
    assert all(v > 0 for v in ev.values()), ev
    assert sum(ev.values()) <= res.stats["solve_time"]
    assert 0 < res.stats["warm_start_time"] <= res.stats["construction_time"]


def _both(problem, method, **kw):
    """The problem solved by the full and by the condensed transcription (condensed=False, True)."""
    full = solve_rest_to_rest(problem, dataclasses.replace(method, condensed=False), richer_modes=0, **kw)
    cond = solve_rest_to_rest(problem, dataclasses.replace(method, condensed=True), richer_modes=0, **kw)
    assert (full.stats["transcription"], cond.stats["transcription"]) == ("full", "condensed")
    return full, cond


def _assert_same_torque(full, cond, duration=5.0):
    t = np.linspace(0.0, duration, 4001)
    peak = np.abs(full.torque(t)).max()
    assert np.abs(cond.torque(t) - full.torque(t)).max() <= 1e-8 * peak
    assert cond.cost == pytest.approx(full.cost, rel=1e-9)


@pytest.mark.parametrize("modes, intervals", [((1,), 60), ((1, 2, 3), 67)])
def test_the_condensed_transcription_solves_the_same_discrete_equations(modes, intervals):
    """Collocation(condensed=True) eliminates each interval's collocation-point states and accelerations (the
    block's root, the implicit function theorem's derivatives): IPOPT sees the mesh states and the jerk only
    (670 variables instead of 4870 on one mode at 60 x Radau-5, the compliant base in the NLP). The discrete
    equations are the same, so the optimum is: the torque to 1e-8 of its peak (measured 2e-14 on one mode, 7e-14
    on three at 67 intervals, the mesh that resolves them) and the cost to 1e-9, and the verified residual."""
    model = ArmModel(ArmParameters.paper(), modes)
    full, cond = _both(RestToRest(model, ANGLE, 5.0), Collocation(intervals, 5), base="flexible")
    assert full.success and cond.success, (full.message, cond.message)
    assert cond.stats["n_variables"] < full.stats["n_variables"] / 5
    _assert_same_torque(full, cond)
    a, b = cond.verification.residual_tip_amplitude, full.verification.residual_tip_amplitude
    assert abs(a - b) <= 0.01 * b + 1e-12


def test_the_condensed_transcription_takes_any_start_and_end_state():
    """From a state mid-manoeuvre (the cycloid's at 2 s, its torque and rate) to a given end state (rest at the
    angle with the hub still turning), a torque free at neither end, Legendre-3 on a rigid base: the condensed and
    the full transcription reach the same torque and cost, and the verification lands on the end state."""
    model = ArmModel(ArmParameters.paper(), (1,))
    guess = cycloidal_torque(model, ANGLE, 5.0)
    x_end = np.zeros(model.n_states)
    x_end[model.i_theta], x_end[model.n_dof + model.i_theta] = ANGLE, 0.01
    problem = RestToRest(model, ANGLE, 3.0, start=(guess, 2.0), final_state=tuple(x_end))
    assert not problem.from_rest and not problem.to_rest
    full, cond = _both(problem, Collocation(40, 3, "legendre"))
    assert full.success and cond.success, (full.message, cond.message)
    _assert_same_torque(full, cond, duration=3.0)
    nlp_states = rigid_twin(model).state_names                  # the NLP's model: the base rigid ("auto")
    assert cond.x.shape[0] == len(nlp_states)
    assert abs(cond.x[nlp_states.index("theta_dot"), -1] - 0.01) <= 1e-12


def test_condensed_auto_takes_what_it_can_and_true_refuses_what_it_cannot():
    """condensed="auto" condenses the paper's problem and transcribes a torque-bounded one in full; condensed=True
    on the bounded one is refused, naming what it cannot take; a value other than "auto", True, False is refused."""
    model = ArmModel(ArmParameters.paper(), (1,))
    plain = solve_rest_to_rest(RestToRest(model, ANGLE, 5.0), Collocation(20, 3, condensed="auto"), richer_modes=0)
    assert plain.success and plain.stats["transcription"] == "condensed"
    bounded = RestToRest(model, ANGLE, 5.0, torque_bound=8.0, objective={"jerk": 1.0, "effort": 0.1})
    auto = solve_rest_to_rest(bounded, Collocation(20, 3, condensed="auto"), richer_modes=0)
    assert auto.success and auto.stats["transcription"] == "full"
    with pytest.raises(InvalidArgument, match="torque_bound=8.*objective effort"):
        solve_rest_to_rest(bounded, Collocation(20, 3, condensed=True), richer_modes=0)
    with pytest.raises(InvalidArgument, match="condensed='yes'.*allowed"):
        Collocation(20, 3, condensed="yes")


def test_the_condensed_nlp_is_reused_and_fails_like_the_full_one():
    """A second problem on the same model and mesh (another angle and duration) reuses the condensed NLP and gives
    what a fresh one gives; an iteration limit ends both transcriptions with the same status, and the condensed
    message names IPOPT's return status."""
    model = ArmModel(ArmParameters.paper(), (1,))
    method = Collocation(30, 4, condensed=True)
    first = solve_rest_to_rest(RestToRest(model, ANGLE, 5.0), method, verify_result=False)
    assert first.success and not first.stats["nlp_cached"]
    other = dict(angle=math.radians(10.0), duration=4.0)
    reused = solve_rest_to_rest(RestToRest(model, **other), method, verify_result=False)
    fresh = solve_rest_to_rest(RestToRest(ArmModel(ArmParameters.paper(), (1,)), **other), method,
                               verify_result=False)
    assert reused.stats["nlp_cached"] and not fresh.stats["nlp_cached"]
    assert reused.success and reused.cost == pytest.approx(fresh.cost, rel=1e-9)
    assert reused.cost != pytest.approx(first.cost, rel=1e-3)
    full, cond = _both(RestToRest(model, ANGLE, 5.0), Collocation(30, 4), options=SolverOptions(max_iter=1))
    assert full.status == cond.status == "iteration_limit"
    assert cond.message.startswith("IPOPT: Maximum_Iterations_Exceeded; the largest remaining violation")


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_the_base_transition_is_the_schemes_stability_function(degree):
    """nlp_model._base_carried's one-interval map of y' = i omega y is Radau IIA's stability function, the (s-1, s)
    Pade approximant of exp (Hairer & Wanner IV.5): 1/(1 - z), (1 + z/3)/(1 - 2z/3 + z^2/6),
    (1 + 2z/5 + z^2/20)/(1 - 3z/5 + 3z^2/20 - z^3/60); Gauss-Legendre's is the (s, s) one, P(z)/P(-z) with
    P = 1 + z/2, 1 + z/2 + z^2/12, 1 + z/2 + z^2/10 + z^3/120 (of modulus 1 on the imaginary axis)."""
    pade = {1: lambda z: 1 / (1 - z), 2: lambda z: (1 + z / 3) / (1 - 2 * z / 3 + z**2 / 6),
            3: lambda z: (1 + 2 * z / 5 + z**2 / 20) / (1 - 3 * z / 5 + 3 * z**2 / 20 - z**3 / 60)}[degree]
    P = {1: lambda z: 1 + z / 2, 2: lambda z: 1 + z / 2 + z**2 / 12,
         3: lambda z: 1 + z / 2 + z**2 / 10 + z**3 / 120}[degree]
    for wh in (0.3, 2.0, 6.3):
        _, error = _base_carried(wh, 1, degree, "radau")
        assert error == pytest.approx(abs(pade(1j * wh) - np.exp(1j * wh)), rel=1e-10)
        _, error = _base_carried(wh, 1, degree, "legendre")
        z = 1j * wh
        assert error == pytest.approx(abs(P(z) / P(-z) - np.exp(z)), rel=1e-9)
    for wh, intervals in ((0.01, 100), (0.5, 100), (3.0, 500)):         # the flag is the error against the bound
        carried, error = _base_carried(wh, intervals, degree, "radau")
        assert carried == (error <= BASE_TRANSITION_ERROR)
        assert error == pytest.approx(intervals * abs(pade(1j * wh) - np.exp(1j * wh)), rel=1e-10)


def test_a_base_the_scheme_damps_away_keeps_no_end_condition():
    """One mode on a base with S = 1e5 (212.4 rad/s), 110 x Radau-5: omega h = 9.7, within UNRESOLVED_OMEGA_H, so
    the base is in the NLP, but Radau-5 damps its mode by a third per interval (|R(9.7 i)| = 0.65): its discrete
    end state is not the real base's. With an end condition on it (BASE_TRANSITION_ERROR patched to inf, measured)
    the full transcription stopped at its time limit after 252 iterations and the condensed one at 500, neither
    converged. Its end state is free: both take at most 4 iterations, to the same torque, and the base
    re-simulated on the compliant model rings below 1e-9 m (2.8e-10 m, as the stalled runs' last iterates)."""
    model = ArmModel(ArmParameters.paper(S1=1e5, S2=1e5), (1,))
    full, cond = _both(RestToRest(model, ANGLE, 5.0), Collocation(110, 5))
    assert full.success and cond.success, (full.message, cond.message)
    for r in (full, cond):
        assert r.stats["transcription_base"].startswith("flexible") and "end state is free" in r.stats[
            "transcription_base"]
        assert r.stats["iterations"] <= 4
        assert r.verification.residual_base_amplitude <= 1e-9
    _assert_same_torque(full, cond)
    carried, error = _base_carried(671.8 * 5.0 / 532, 532, 5, "radau")
    assert not carried and error > 10                           # the paper's base on the eight-mode mesh
    soft = ArmModel(ArmParameters.paper(S1=100.0), (1,))         # a base the mesh carries keeps its end conditions
    assert _base_carried(0.56, 60, 5, "radau")[0]
    assert "end state is free" not in solve_rest_to_rest(
        RestToRest(soft, ANGLE, 5.0), Collocation(60, 5), richer_modes=0).stats["transcription_base"]
