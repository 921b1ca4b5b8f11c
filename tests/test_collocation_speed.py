"""Direct collocation's cheaper derivatives: the motion rows' Jacobian and Hessian on fewer span nodes
(armocp.ocp.collocation.derivatives) are the model's along a manoeuvre and give the same solution."""

import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate
from armocp.ocp import Collocation, RestToRest, resolving_intervals, solve_rest_to_rest
from armocp.ocp.collocation import derivatives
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


def test_the_condensed_prototype_solves_the_same_discrete_equations():
    """benchmarks/condensed_collocation.py eliminates each interval's collocation-point states and accelerations
    (Newton on the interval's block, the implicit function theorem's derivatives): IPOPT sees the mesh states and
    the jerk only, 670 variables instead of 4870 on one mode, 60 x Radau-5, the compliant base in the NLP. The
    discrete equations are the same, so the optimum is: the torque to 1e-8 of its peak (measured 2e-14) and the
    cost to 1e-9."""
    import importlib.util
    import pathlib

    path = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "condensed_collocation.py"
    spec = importlib.util.spec_from_file_location("condensed_collocation", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    model = ArmModel(ArmParameters.paper(), (1,))
    full = solve_rest_to_rest(RestToRest(model, ANGLE, 5.0), Collocation(60, 5), base="flexible", richer_modes=0)
    torque, stats = module.solve_condensed(model, ANGLE, 5.0, 60, base="flexible")
    assert full.success and stats["ipopt_status"] == "Solve_Succeeded", (full.message, stats)
    assert stats["n_variables"] < full.stats["n_variables"] / 5
    t = np.linspace(0.0, 5.0, 2001)
    peak = np.abs(full.torque(t)).max()
    assert np.abs(torque(t) - full.torque(t)).max() <= 1e-8 * peak
    assert stats["cost"] == pytest.approx(full.cost, rel=1e-9)
