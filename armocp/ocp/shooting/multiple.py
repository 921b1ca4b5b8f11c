"""Multiple shooting with CVODES on every interval: the cross-check route."""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from ... import _validate
from ...errors import InvalidArgument, InvalidType
from ...inputs import PiecewiseQuadraticTorque, cycloidal_torque
from ...simulation import simulate
from ..options import SolverOptions
from ..problem import RestToRest, _torque_scale
from ..result import OcpResult, Status, status_from_ipopt
from ..verification import verify

#: IPOPT settings of the shooting NLP unless given: a tighter tolerance and fewer iterations than collocation's
SHOOTING_OPTIONS = SolverOptions(tol=1e-10, max_iter=200)


def solve_multiple_shooting(problem: RestToRest, intervals: int = 40, *, rtol: float = 1e-10, atol: float = 1e-12,
                            options: SolverOptions | None = None, coast: float = 5.0,
                            verify_result: bool = True) -> OcpResult:
    """The same problem by multiple shooting with CVODES on each interval: the cross-check route.

    Same torque parametrisation as the collocation (T, T' states, jerk constant per interval), so
    both converge to the same optimum; the integrator resolves every mode, the stiff base included.
    IPOPT uses a limited-memory Hessian (second-order integrator sensitivities are costly).
    Demonstrated on a rigid base; on the paper's stiff base the iterates wander until the
    integrator fails (status "failed"), which is not solved yet.

    Parameters
    ----------
    problem : RestToRest
        A fixed-time problem.
    intervals : int
        Shooting intervals (one constant jerk each).
    rtol, atol : float
        CVODES tolerances on each interval.
    options : SolverOptions, optional
        IPOPT's settings (default :data:`SHOOTING_OPTIONS`).
    coast : float
        Coast of the verification [s].
    verify_result : bool
        Re-simulate the torque.

    Returns
    -------
    OcpResult

    Raises
    ------
    InvalidType
        ``problem`` is not a RestToRest.
    InvalidArgument
        A free-time or robust problem (use Collocation), path constraints, a start or an end other than rest, a
        "vibration" or "motor_energy" weight (use SingleShooting or Collocation), or a bad ``intervals``.
    """
    if not isinstance(problem, RestToRest):
        raise InvalidType(f"problem must be a RestToRest, got {type(problem).__name__}")
    if problem.free_time or problem.robust_models:
        raise InvalidArgument(("free_time=True" if problem.free_time else "robust_models") + ": multiple shooting "
                              "solves fixed-time problems on the nominal model; use Collocation()")
    taken = [what for what, there in (
        ("path constraints", bool(problem.constraints)), ("a start other than rest", not problem.from_rest),
        ("an end other than rest", not problem.to_rest),
        ("a 'vibration' or 'motor_energy' weight", any(problem.objective.get(k, 0.0) for k in ("vibration",
                                                                                                "motor_energy"))))
        if there]
    if taken:
        raise InvalidArgument(f"{', '.join(taken)}: multiple shooting (the cross-check) solves from rest to rest on "
                              "the torque's objectives only; use SingleShooting() or Collocation()")
    intervals = _validate.integer("intervals", intervals, low=2)
    options = _validate.instance("options", options if options is not None else SHOOTING_OPTIONS, SolverOptions)
    model = problem.model
    n = model.n_states
    N = intervals
    h = problem.duration / N
    t0 = time.perf_counter()
    sym = model.symbolic             # the node form's ODE (MX, a numerical solve) has no SX evaluation
    x = sym.sym("x", n + 2)
    u = sym.sym("u")
    w = problem.objective
    Tn = _torque_scale(model, problem.angle, problem.duration)
    dTn = Tn / problem.duration * 2 * math.pi
    un = dTn / problem.duration * 2 * math.pi
    ode = ca.vertcat(model.ode(x[:n], x[n]), x[n + 1], u)
    quad = (w.get("effort", 0.0) * (x[n] / Tn) ** 2 + w.get("rate", 0.0) * (x[n + 1] / dTn) ** 2
            + w.get("jerk", 0.0) * (u / un) ** 2)
    F = ca.integrator("shoot", "cvodes", {"x": x, "p": u, "ode": ode, "quad": quad}, 0.0, h,
                      {"reltol": rtol, "abstol": atol, "max_num_steps": 10**6})
    warm = simulate(model, cycloidal_torque(model, problem.angle, problem.duration), problem.duration,
                    t_eval=np.linspace(0, problem.duration, N + 1), rtol=1e-8, atol=1e-11)
    scale = np.r_[np.maximum(np.abs(warm.x).max(axis=1), 1e-12), Tn, dTn]
    scale[model.i_theta] = max(scale[model.i_theta], abs(problem.angle))
    Xs = ca.MX.sym("X", n + 2, N + 1)
    Us = ca.MX.sym("U", N)
    res = F.map(N, "serial")(x0=Xs[:, :N] * scale[:, None], p=Us.T * un)
    gap = (res["xf"] - Xs[:, 1:] * scale[:, None]) / scale[:, None]
    cost = ca.sum2(res["qf"])
    g = [ca.vec(gap)]
    if math.isfinite(problem.torque_bound):
        # T is quadratic on an interval (constant jerk): |T_k| + |T''| h^2 / 8 <= bound at both of its ends
        # bounds it on the whole interval, as in the collocation; |a| + |b| <= B is |a + b| <= B and |a - b| <= B
        c = un * h**2 / 8 / Tn
        for k0 in (slice(0, N), slice(1, N + 1)):
            g += [ca.vec(Xs[n, k0]) + c * Us, ca.vec(Xs[n, k0]) - c * Us]
    nlp = {"x": ca.vertcat(ca.vec(Xs), Us), "f": cost, "g": ca.vertcat(*g)}
    solver = ca.nlpsol("shooting", "ipopt", nlp, {**options.ipopt(), "ipopt.hessian_approximation": "limited-memory"})
    lb = np.full((n + 2, N + 1), -np.inf)
    ub = np.full((n + 2, N + 1), np.inf)
    lb[n], ub[n] = -problem.torque_bound / Tn, problem.torque_bound / Tn
    lb[n + 1], ub[n + 1] = -problem.rate_bound / dTn, problem.rate_bound / dTn
    fix = list(range(n)) + ([n, n + 1] if problem.zero_end_torque else [])
    end = np.zeros(n + 2)
    end[model.i_theta] = problem.angle / scale[model.i_theta]
    for i in fix:
        lb[i, 0] = ub[i, 0] = 0.0
        lb[i, -1] = ub[i, -1] = end[i]
    X0 = np.vstack([warm.x, warm.u, np.gradient(warm.u, warm.t)]) / scale[:, None]
    X0[n + 1, -1] = 0.0
    n_gap = (n + 2) * N
    b = problem.torque_bound / Tn
    lbg = np.r_[np.zeros(n_gap), np.full(4 * N if math.isfinite(b) else 0, -b)]
    ubg = np.r_[np.zeros(n_gap), np.full(4 * N if math.isfinite(b) else 0, b)]
    t_build = time.perf_counter() - t0
    t1 = time.perf_counter()
    z0 = np.r_[np.clip(X0, lb, ub).ravel(order="F"), np.zeros(N)]
    try:
        sol = solver(x0=z0, lbx=np.r_[lb.ravel(order="F"), np.full(N, -np.inf)],
                     ubx=np.r_[ub.ravel(order="F"), np.full(N, np.inf)], lbg=lbg, ubg=ubg)
        ret = solver.stats().get("return_status", "")
    except RuntimeError as err:      # e.g. the integrator failing at a wild iterate: report, keep the guess
        sol = {"x": z0, "f": np.nan}
        ret = "evaluation error: " + str(err).strip().splitlines()[-1]
    t_solve = time.perf_counter() - t1
    st = solver.stats()
    status = status_from_ipopt(ret)
    z = np.array(sol["x"]).ravel()
    X = z[: (n + 2) * (N + 1)].reshape((n + 2, N + 1), order="F") * scale[:, None]
    jerk = z[(n + 2) * (N + 1):] * un
    tm = np.arange(N + 1) * h
    torque = PiecewiseQuadraticTorque(tm, X[n, 0], X[n + 1, 0], jerk)
    stats = {"ipopt_status": ret, "iterations": int(st.get("iter_count", -1)), "construction_time": t_build,
             "solve_time": t_solve, "intervals": N, "method": "multiple shooting (CVODES)"}
    ver = verify(problem, torque, x_mesh=X[:n], t_mesh=tm, coast=coast) if verify_result else None
    return OcpResult(status=status, message="optimal solution found" if status == Status.SOLVED else f"IPOPT: {ret}",
                     cost=float(sol["f"]), torque=torque, t=tm, x=X[:n], stats=stats, verification=ver)
