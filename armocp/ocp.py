"""Rest-to-rest optimal control by direct collocation (first part of the OCP capability).

Declare, transcribe, solve, inspect:

    problem = RestToRest(model, angle, duration, torque_bound=..., objective={"jerk": 1.0})
    result = solve_rest_to_rest(problem, Collocation(intervals=60, degree=5, scheme="radau"))
    result.torque(t); result.verification

The torque is a state: T and T' are states and the jerk T'' is piecewise constant on the mesh, so
T is a C1 piecewise quadratic that :class:`PiecewiseQuadraticTorque` replays *exactly* in
:func:`armocp.simulate` (which restarts at every knot). The dynamics are collocated in the implicit
form M(g) a = f(g, g') + B T with the accelerations a as algebraic unknowns at the collocation
points (no symbolic inverse of M), the per-interval constraints built once and applied with
CasADi ``map`` so the NLP grows linearly with the number of intervals. Every result is verified by
re-simulating the replayed torque with CVODES at rtol 1e-10 over the manoeuvre and a coast.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PPoly

from .inputs import PiecewisePolynomialTorque, TorqueInput, cycloidal_torque
from .model import ArmModel
from .simulate import Trajectory, simulate

__all__ = ["RestToRest", "Collocation", "OcpResult", "Verification", "PiecewiseQuadraticTorque", "minimum_time", "solve_refined",
           "solve_multiple_shooting",
           "solve_rest_to_rest", "verify"]

OBJECTIVES = ("effort", "rate", "jerk", "time")


class PiecewiseQuadraticTorque(PiecewisePolynomialTorque):
    """C1 piecewise-quadratic torque on [t_0, t_n], zero outside: the exact torque an OCP optimised.

    Built from knot times, the torque and its rate at the first knot, and the constant second
    derivative (jerk) on each interval; ``simulate`` restarts at every knot.
    """

    def __init__(self, knots: ArrayLike, T0: float, dT0: float, jerk: ArrayLike) -> None:
        knots = np.asarray(knots, dtype=float)
        jerk = np.asarray(jerk, dtype=float)
        if knots.ndim != 1 or knots.size != jerk.size + 1 or np.any(np.diff(knots) <= 0):
            raise ValueError("knots must be increasing with one more entry than jerk")
        h = np.diff(knots)
        c = np.zeros((3, jerk.size))
        T, dT = float(T0), float(dT0)
        for k in range(jerk.size):
            c[:, k] = (0.5 * jerk[k], dT, T)
            T, dT = T + dT * h[k] + 0.5 * jerk[k] * h[k] ** 2, dT + jerk[k] * h[k]
        super().__init__(PPoly(c, knots))
        self.knots, self.jerk = knots, jerk
        self.end_torque, self.end_rate = T, dT

    def rate(self, t: ArrayLike) -> NDArray[np.float64]:
        """T' [N m/s] at t."""
        t = np.asarray(t, dtype=float)
        inside = (t >= self.knots[0]) & (t < self.knots[-1])
        return np.where(inside, self._pp.derivative()(np.where(inside, t, self.knots[0])), 0.0)

    def __repr__(self) -> str:
        return f"PiecewiseQuadraticTorque({self.jerk.size} pieces on [{self.knots[0]:g}, {self.knots[-1]:g}] s)"


@dataclasses.dataclass(frozen=True)
class RestToRest:
    """Turn the arm from rest at theta = 0 to rest at theta = angle in ``duration`` seconds.

    Parameters
    ----------
    model : ArmModel
    angle : float
        Rotation [rad].
    duration : float
        Manoeuvre time [s].
    torque_bound : float
        |T| <= torque_bound [N m] (inf: none), enforced on the whole interval, not only at the
        collocation points (see :func:`solve_rest_to_rest`).
    rate_bound : float
        |T'| <= rate_bound [N m/s] (inf: none).
    zero_end_torque : bool
        T = T' = 0 at both ends (default), so the torque is continuous with zero outside.
    objective : dict
        Weights of "effort" (int T^2 dt), "rate" (int T'^2 dt), "jerk" (int T''^2 dt) and, with
        ``free_time``, "time" (t_f / duration). The rest conditions (all modal coordinates, base
        displacements and velocities zero at the end) are constraints.
    free_time : bool
        The final time is a decision variable (``duration`` is the initial guess); with a "time"
        weight and a torque bound this is the minimum-time problem.
    robust_models : tuple of ArmModel
        Further models (e.g. EI +- 10 %, other S or Psi) driven by the *same* torque. ``model``
        keeps the exact rest-to-rest constraints; for each robust model the mechanical energy
        left at the end, E_j(t_f), is penalised, measured in units of E_1um, the strain energy of
        a 1 um tip deflection in the first mode (so sqrt(E_j / E_1um) reads as an equivalent
        residual amplitude in um).
    robust_measure : {"worst", "sum"}
        Minimise the largest (epigraph form) or the summed E_j / E_1um.
    robust_weight : float
        Weight of that term against the other objective terms (each O(1) for a smooth manoeuvre).
    """

    model: ArmModel
    angle: float
    duration: float
    torque_bound: float = math.inf
    rate_bound: float = math.inf
    zero_end_torque: bool = True
    objective: dict[str, float] = dataclasses.field(default_factory=lambda: {"jerk": 1.0})
    free_time: bool = False
    robust_models: tuple[ArmModel, ...] = ()
    robust_measure: Literal["worst", "sum"] = "worst"
    robust_weight: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.model, ArmModel):
            raise TypeError(f"model must be an ArmModel, got {type(self.model).__name__}")
        for name in ("angle", "duration"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name}={v!r} must be a finite number")
        if self.duration <= 0:
            raise ValueError(f"duration={self.duration!r} must be > 0 [s]")
        if self.angle == 0:
            raise ValueError("angle=0 is not a manoeuvre: give a nonzero rotation [rad]")
        for name in ("torque_bound", "rate_bound"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v) or v <= 0:
                raise ValueError(f"{name}={v!r} must be > 0 (math.inf for no bound)")
        if not isinstance(self.objective, dict):
            raise TypeError(f"objective must be a dict of weights, got {type(self.objective).__name__}")
        if "time" in self.objective and not self.free_time:
            raise ValueError("objective 'time' needs free_time=True")
        if self.free_time and "time" in self.objective and math.isinf(self.torque_bound):
            raise ValueError("a minimum-time problem needs a finite torque_bound (the time can shrink without limit)")
        if not self.objective or any(k not in OBJECTIVES for k in self.objective):
            raise ValueError(f"objective={self.objective!r}: give weights for {', '.join(OBJECTIVES)}")
        if any(not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0) for w in self.objective.values()) \
                or not any(w > 0 for w in self.objective.values()):
            raise ValueError(f"objective={self.objective!r}: weights must be finite, >= 0, not all zero")
        if isinstance(self.robust_models, ArmModel):
            raise TypeError("robust_models must be a sequence of ArmModel (wrap a single model in a tuple)")
        object.__setattr__(self, "robust_models", tuple(self.robust_models))
        for k, m in enumerate(self.robust_models):
            if not isinstance(m, ArmModel):
                raise TypeError(f"robust_models[{k}] must be an ArmModel, got {type(m).__name__}")
        if self.robust_measure not in ("worst", "sum"):
            raise ValueError(f"robust_measure={self.robust_measure!r}: allowed 'worst', 'sum'")
        w = self.robust_weight
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w > 0):
            raise ValueError(f"robust_weight={w!r} must be a finite number > 0")

    @property
    def models(self) -> tuple[ArmModel, ...]:
        """The nominal model first, then the robust models."""
        return (self.model, *self.robust_models)


@dataclasses.dataclass(frozen=True)
class Collocation:
    """Direct collocation on ``intervals`` equal intervals with ``degree`` points (Radau IIA or Legendre)."""

    intervals: int = 60
    degree: int = 5
    scheme: Literal["radau", "legendre"] = "radau"

    def __post_init__(self) -> None:
        if isinstance(self.intervals, bool) or not isinstance(self.intervals, int) or self.intervals < 2:
            raise ValueError(f"intervals={self.intervals!r} must be an integer >= 2")
        if isinstance(self.degree, bool) or not isinstance(self.degree, int) or not 1 <= self.degree <= 7:
            raise ValueError(f"degree={self.degree!r} must be an integer in 1..7")
        if self.scheme not in ("radau", "legendre"):
            raise ValueError(f"scheme={self.scheme!r}: allowed 'radau', 'legendre'")


@dataclasses.dataclass(frozen=True)
class Verification:
    """The optimal torque re-simulated by CVODES (rtol 1e-10) over the manoeuvre and a coast.

    residual_tip_amplitude [m]: largest |tip deflection| over the coast (the amplitude about the
    rest state; :func:`armocp.manoeuvre_summary` reports the largest |tip - mean|, which differs by
    the coast's mean offset, ~1 % here), residual_base_amplitude [m] likewise, final_angle_error
    [rad] at the end of the manoeuvre, state_mismatch: largest |x_collocation - x_simulated| at the
    mesh points, each state scaled by its largest magnitude along the manoeuvre (dimensionless).
    """

    residual_tip_amplitude: float
    residual_base_amplitude: float
    final_angle_error: float
    state_mismatch: float
    coast: float
    trajectory: Trajectory


@dataclasses.dataclass(frozen=True)
class OcpResult:
    """Result of :func:`solve_rest_to_rest`: status, cost, statistics, the torque and its verification.

    ``cost`` is the NLP's objective [s]: time integrals of dimensionless ratios, each normalised by the manoeuvre's own
    magnitudes (T_n = 2 pi I angle / duration^2, T'_n = 2 pi T_n / duration, T''_n = 2 pi T'_n /
    duration), e.g. int (T'' / T''_n)^2 dt for the jerk objective.

    ``robust`` holds the verification of each robust model (same torque), in the order given.
    """

    status: str                    # "solved", "infeasible", "iteration_limit", "time_limit", "failed", "not_converged"
    message: str
    cost: float
    torque: PiecewiseQuadraticTorque
    t: NDArray[np.float64]          # mesh times (n_intervals + 1,)
    x: NDArray[np.float64]          # model states at the mesh times (n_states, n_intervals + 1)
    stats: dict[str, Any]
    verification: Verification | None
    robust: tuple[Verification, ...] = ()

    @property
    def success(self) -> bool:
        return self.status == "solved"

    @property
    def final_time(self) -> float:
        return float(self.t[-1])


@functools.cache
def _lagrange_tables(d: int, scheme: str) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Collocation points tau (with 0), derivative matrix C[j, r] = l_j'(tau_r), D[j] = l_j(1), B[j] = int l_j (read-only)."""
    tau = np.array([0.0] + ca.collocation_points(d, scheme))
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    B = np.zeros(d + 1)
    for j in range(d + 1):
        p = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = p(1.0)
        C[j] = np.polyder(p)(tau)
        B[j] = np.polyint(p)(1.0)
    for a in (tau, C, D, B):
        a.flags.writeable = False
    return tau, C, D, B


@dataclasses.dataclass
class _Nlp:
    """A built collocation NLP (reused for every problem with the same structure and mesh)."""

    solver: Any
    models: tuple[ArmModel, ...]
    sizes: dict[str, tuple[int, int]]
    layout: dict[str, Any]
    build_time: float
    n_variables: int
    n_constraints: int


def _structure(problem: RestToRest, method: Collocation) -> tuple:
    return (method.intervals, method.degree, method.scheme, problem.free_time, math.isfinite(problem.torque_bound),
            problem.robust_measure if problem.robust_models else None)


def _motion_rows(model: ArmModel) -> tuple[ca.Function, ca.Function, ca.Function]:
    """One collocation point's equations of motion (M(g) a - f(g, g') - B T) / rs in scaled variables
    (x / ys, a / an, T / yT), with their Jacobian and the Hessian of lambda . rows (cached on the model)."""
    cache = model.__dict__
    if "_motion_rows" not in cache:
        n, nd = model.n_states, model.n_dof
        X, A, Tq = ca.SX.sym("X", n), ca.SX.sym("A", nd), ca.SX.sym("T")
        ys, an, yT, rs = ca.SX.sym("ys", n), ca.SX.sym("an", nd), ca.SX.sym("yT"), ca.SX.sym("rs", nd)
        x, a = X * ys, A * an
        g, gd = x[:nd], x[nd:]
        res = (ca.mtimes(model.mass_matrix(g), a) - model.forces(g, gd) - model.input_matrix * (Tq * yT)) / rs
        wrt, lam = ca.vertcat(X, A, Tq), ca.SX.sym("lam", nd)
        pars = [X, A, Tq, ys, an, yT, rs]
        cache["_motion_rows"] = (ca.Function("motion", pars, [res]),
                                 ca.Function("motion_jac", pars, [ca.jacobian(res, wrt)]),
                                 ca.Function("motion_hess", pars + [lam], [ca.hessian(ca.dot(lam, res), wrt)[0]]))
    return cache["_motion_rows"]


def _build_nlp(problem: RestToRest, models: tuple[ArmModel, ...], method: Collocation, opts: dict,
               derivatives: str = "structured") -> _Nlp:
    """Transcribe: the per-interval constraints as one SX function, mapped over the mesh.

    Everything that changes between problems of the same structure (duration, scales, weights)
    is an NLP parameter, so the solver is built once per model set, mesh and option set.

    ``derivatives="structured"`` (default) hands IPOPT derivatives assembled from one interval's
    SX Jacobian and Lagrangian Hessian, mapped over the mesh (see :func:`_structured_derivatives`);
    ``"casadi"`` lets nlpsol derive them from the mapped graph (the same numbers, several times
    slower to build and to evaluate; kept for the cross-check in the tests).
    """
    if derivatives not in ("structured", "casadi"):
        raise ValueError(f"derivatives={derivatives!r}: allowed 'structured', 'casadi'")
    t0 = time.perf_counter()
    N, d = method.intervals, method.degree
    tau, C, D, Bq = _lagrange_tables(d, method.scheme)
    ns = [m.n_states for m in models]
    nds = [m.n_dof for m in models]
    xo = np.r_[0, np.cumsum(ns)]                     # state offsets of each model in y
    ao = np.r_[0, np.cumsum(nds)]                    # acceleration offsets
    nx, na = int(xo[-1]), int(ao[-1])
    iT, idT = nx, nx + 1
    ny = nx + 2                                      # y = (x_1, ..., x_m, T, T'), u = T''

    # parameters (SX inside the interval function, MX outside)
    Y0, Yc, Ac, U = ca.SX.sym("Y0", ny), ca.SX.sym("Yc", ny, d), ca.SX.sym("Ac", na, d), ca.SX.sym("U")
    h, ys, an, us, rs, w = (ca.SX.sym("h"), ca.SX.sym("ys", ny), ca.SX.sym("an", na), ca.SX.sym("us"),
                            ca.SX.sym("rs", na), ca.SX.sym("w", 3))
    y0, yc, ac, u = Y0 * ys, Yc * ca.repmat(ys, 1, d), Ac * ca.repmat(an, 1, d), U * us
    yall = ca.horzcat(y0, yc)
    points = [_motion_rows(m) for m in models]       # each model's equations of motion at one point, scaled
    eqs, pieces = [], []                             # pieces: how each block of rows depends on the variables
    for r in range(1, d + 1):
        ydot = ca.mtimes(yall, C[:, r]) / h
        rhs = []
        for k, m in enumerate(models):
            x_r = yc[xo[k]:xo[k + 1], r - 1]
            rhs.append(ca.vertcat(x_r[m.n_dof:], ac[ao[k]:ao[k + 1], r - 1]))
        rhs.append(ca.vertcat(yc[idT, r - 1], u))
        eqs.append((ydot - ca.vertcat(*rhs)) / ys)                        # collocation rows, scaled
        pieces.append(("linear", eqs[-1]))
        for k in range(len(models)):
            args = (Yc[xo[k]:xo[k + 1], r - 1], Ac[ao[k]:ao[k + 1], r - 1], Yc[iT, r - 1], ys[xo[k]:xo[k + 1]],
                    an[ao[k]:ao[k + 1]], ys[iT], rs[ao[k]:ao[k + 1]])
            eqs.append(points[k][0](*args))                                # equations of motion, scaled
            cols = np.r_[ny + (r - 1) * ny + np.arange(xo[k], xo[k + 1]),
                         ny + ny * d + (r - 1) * na + np.arange(ao[k], ao[k + 1]), ny + (r - 1) * ny + iT]
            pieces.append(("motion", points[k], args, cols))
    y_end = ca.mtimes(yall, D)

    def lag(T_, dT_):
        return w[0] * (T_ / ys[iT]) ** 2 + w[1] * (dT_ / ys[idT]) ** 2 + w[2] * (u / us) ** 2

    quad = h * (Bq[0] * lag(y0[iT], y0[idT]) + sum(Bq[r] * lag(yc[iT, r - 1], yc[idT, r - 1]) for r in range(1, d + 1)))
    # |T| between the knots: T is quadratic with T'' = u, so |T(s)| <= max(|T_k|, |T_k+1|) + |u| h^2 / 8
    dev = u * h**2 / 8
    bound_rows = ca.vertcat(y0[iT] + dev, y0[iT] - dev, y_end[iT] + dev, y_end[iT] - dev) / ys[iT]
    interval = ca.Function("interval", [Y0, Yc, Ac, U, h, ys, an, us, rs, w],
                           [ca.vertcat(*eqs), y_end / ys, quad, bound_rows])

    # the NLP
    n_w = 3 + 2 + max(len(models) - 1, 0)            # weights(3), time weight, robust weight, E_1um per robust model
    P = ca.MX.sym("P", 1 + ny + na + 1 + na + n_w)
    off = np.cumsum([0, 1, ny, na, 1, na])
    duration, ysP, anP, usP, rsP = (P[off[0]], P[off[1]:off[2]], P[off[2]:off[3]], P[off[3]], P[off[4]:off[5]])
    wP = P[off[5]:off[5] + 3]
    w_time, w_rob, e_ref = P[off[5] + 3], P[off[5] + 4], P[off[5] + 5:]
    free, bounded, measure = problem.free_time, math.isfinite(problem.torque_bound), \
        (problem.robust_measure if len(models) > 1 else None)
    Ys, Ycs, Acs, Us = (ca.MX.sym("Ys", ny, N + 1), ca.MX.sym("Ycs", ny, N * d), ca.MX.sym("Acs", na, N * d),
                        ca.MX.sym("Us", 1, N))
    tfs = ca.MX.sym("tf", 1 if free else 0)
    tf = tfs * duration if free else duration
    s = ca.MX.sym("s", 1 if measure == "worst" else 0)
    rep = lambda v: ca.repmat(v, 1, N)  # noqa: E731
    ceq, yend, q, brows = interval.map(N)(Ys[:, :N], Ycs, Acs, Us, rep(tf / N), rep(ysP), rep(anP), rep(usP), rep(rsP),
                                          rep(wP))
    groups = [("equations", ca.vec(ceq)), ("continuity", ca.vec(yend - Ys[:, 1:]))]
    if bounded:
        groups.append(("torque_bound", ca.vec(brows)))
    n_interval_rows = sum(int(gr.shape[0]) for _, gr in groups)
    cost_rest = w_time * tfs if free else ca.MX(0)  # the objective beyond the interval quadratures
    if len(models) > 1:
        xend = Ys[:, N] * ysP
        rel = ca.vertcat(*[m.energy(xend[xo[k]:xo[k + 1]]) / e_ref[k - 1] for k, m in enumerate(models) if k > 0])
        if measure == "worst":
            groups.append(("robust", s - rel))
            cost_rest = cost_rest + w_rob * s
        else:
            cost_rest = cost_rest + w_rob * ca.sum1(rel)
    cost = ca.sum2(q) + cost_rest
    z = ca.vertcat(ca.vec(Ys), ca.vec(Ycs), ca.vec(Acs), ca.vec(Us), tfs, s)
    g = ca.vertcat(*[gr for _, gr in groups])
    nlp = {"x": z, "f": cost, "g": g, "p": P}
    if derivatives == "structured":
        pieces += [("linear", y_end / ys)] + ([("linear", bound_rows)] if bounded else [])
        sx = dict(Y0=Y0, Yc=Yc, Ac=Ac, U=U, h=h, pars=[ys, an, us, rs, w], pieces=pieces, quad=quad)
        mx = dict(z=z, P=P, g=g, cost=cost, Ys=Ys, Ycs=Ycs, Acs=Acs, Us=Us, tf_over_N=tf / N,
                  h_per_tfs=duration / N if free else None, pars=[ysP, anP, usP, rsP, wP],
                  rest=g[n_interval_rows:], cost_rest=cost_rest,
                  n_interval_rows=n_interval_rows, n_eq=int(ceq.shape[0]))
        opts = {**opts, **_structured_derivatives(sx, mx, N, ny, na, d, bounded), "calc_lam_p": False}
    solver = ca.nlpsol("rest_to_rest", "ipopt", nlp, opts)
    sizes = dict(Ys=(ny, N + 1), Ycs=(ny, N * d), Acs=(na, N * d), Us=(1, N), tf=(1, int(free)),
                 s=(1, int(measure == "worst")))
    layout = dict(tau=tau, xo=xo, ao=ao, iT=iT, idT=idT, ny=ny, na=na, groups=[(nm, gr.shape[0]) for nm, gr in groups],
                  n_eq_interval=int(ceq.shape[0]))
    return _Nlp(solver=solver, models=models, sizes=sizes, layout=layout, build_time=time.perf_counter() - t0,
                n_variables=int(z.shape[0]), n_constraints=int(g.shape[0]))


def _structured_derivatives(sx: dict, mx: dict, N: int, ny: int, na: int, d: int, bounded: bool) -> dict[str, ca.Function]:
    """IPOPT's derivative functions assembled from one interval's SX derivatives.

    Per interval k the decision variables are v_k = (Y_k, vec Yc_k, vec Ac_k, U_k) and, for a free
    final time, t_f (through h = t_f / N); the rows are c_k = (collocation and motion equations,
    y_end / ys, torque-bound rows) and the quadrature of the objective. One SX Jacobian of c_k, one
    gradient of the quadrature and one Hessian of sigma quad_k + lambda_k . c_k are built for a
    single interval and mapped over the mesh; their blocks are placed in the NLP's matrices by
    constant sparse selections (rows R, variables S): J = R blkdiag(J_k) S + the continuity -I,
    H = S^T blkdiag(H_k) S. What couples the intervals otherwise (the robust epigraph rows, the
    time weight) is differentiated by CasADi on its small MX expression. This is what nlpsol
    would compute from the mapped graph, but its forward derivatives of the whole interval
    function in dozens of directions are large SX functions, slow to generate and to evaluate.
    """
    free = mx["h_per_tfs"] is not None
    v = ca.vertcat(sx["Y0"], ca.vec(sx["Yc"]), ca.vec(sx["Ac"]), sx["U"])
    nv = int(v.shape[0])
    wrt = ca.vertcat(v, sx["h"]) if free else v
    nvh = nv + int(free)
    dh = ca.SX.sym("dh")                             # dh / dtfs (free time), 1 otherwise
    scale = ca.vertcat(ca.DM.ones(nv), dh) if free else ca.DM.ones(nv)
    quad = sx["quad"]
    # the rows block by block: linear ones (collocation, end value, bounds) differentiated here, the
    # equations of motion through each model's one-point derivatives, placed at their columns
    blocks, lams, lin_lag = [], [], 0
    hess_motion = ca.SX(nvh, nvh)
    for piece in sx["pieces"]:
        if piece[0] == "linear":
            rows_ = piece[1]
            lam_ = ca.SX.sym("lam", rows_.shape[0])
            blocks.append(ca.jacobian(rows_, wrt))
            lin_lag = lin_lag + ca.dot(lam_, rows_)
        else:
            _, (_, jac_k, hess_k), args, cols = piece
            lam_ = ca.SX.sym("lam", jac_k.size1_out(0))
            J_ = ca.SX(jac_k.size1_out(0), nvh)
            J_[:, cols.tolist()] = jac_k(*args)
            blocks.append(J_)
            hess_motion[cols.tolist(), cols.tolist()] += hess_k(*args, lam_)
        lams.append(lam_)
    lam, sigma = ca.vertcat(*lams), ca.SX.sym("sigma")
    nc = int(lam.shape[0])
    ins = [sx["Y0"], sx["Yc"], sx["Ac"], sx["U"], sx["h"], *sx["pars"], dh]
    jac = ca.vertcat(*blocks) * ca.repmat(scale.T, nc, 1)
    gq = ca.gradient(quad, wrt) * scale
    hess = (ca.hessian(sigma * quad + lin_lag, wrt)[0] + hess_motion) * ca.mtimes(scale, scale.T)
    f_jac = ca.Function("interval_jac", ins, [jac])
    f_grad = ca.Function("interval_grad", ins, [gq])
    f_hess = ca.Function("interval_hess", ins + [lam, sigma], [hess])

    # selection of each interval's variables in z (rows k * nvh + j) and of its rows in g
    n_eq = mx["n_eq"]
    nb = 4 if bounded else 0
    oYc = ny * (N + 1)
    oAc = oYc + ny * N * d
    oU = oAc + na * N * d
    otf = oU + N
    nz = int(mx["z"].shape[0])
    local = np.r_[np.arange(ny), oYc + np.arange(ny * d), oAc + np.arange(na * d), oU]
    step = np.r_[np.full(ny, ny), np.full(ny * d, ny * d), np.full(na * d, na * d), 1]
    cols = (local[None, :] + np.arange(N)[:, None] * step[None, :])
    if free:
        cols = np.hstack([cols, np.full((N, 1), otf)])
    S = ca.DM(ca.Sparsity.triplet(N * nvh, nz, list(range(N * nvh)), cols.ravel().tolist()), 1.0)
    k, i = np.divmod(np.arange(N * nc), nc)
    grow = np.where(i < n_eq, k * n_eq + i,
                    np.where(i < n_eq + ny, n_eq * N + k * ny + (i - n_eq), (n_eq + ny) * N + k * nb + (i - n_eq - ny)))
    n_rows = mx["n_interval_rows"]
    R = ca.DM(ca.Sparsity.triplet(n_rows, N * nc, grow.tolist(), list(range(N * nc))), 1.0)
    kk, ii = np.divmod(np.arange(N * ny), ny)        # continuity: - Y_{k+1}
    cont = ca.DM(ca.Sparsity.triplet(n_rows, nz, (n_eq * N + kk * ny + ii).tolist(), ((kk + 1) * ny + ii).tolist()), -1.0)
    blk = lambda f: ca.diagcat(*[ca.DM(f.sparsity_out(0), 1.0)] * N).sparsity()  # noqa: E731
    sp_jac, sp_hess = blk(f_jac), blk(f_hess)

    z, P, g = mx["z"], mx["P"], mx["g"]
    rep = lambda x: ca.repmat(x, 1, N)  # noqa: E731
    args = [mx["Ys"][:, :N], mx["Ycs"], mx["Acs"], mx["Us"], rep(mx["tf_over_N"]), *[rep(p) for p in mx["pars"]],
            rep(mx["h_per_tfs"] if free else ca.MX(1))]
    rest, cost_rest = mx["rest"], mx["cost_rest"]

    J = ca.mtimes(R, ca.mtimes(ca.sparsity_cast(f_jac.map(N)(*args), sp_jac), S)) + cont
    if rest.shape[0]:
        J = ca.vertcat(J, ca.jacobian(rest, z))
    grad = ca.mtimes(S.T, ca.vec(f_grad.map(N)(*args))) + ca.gradient(cost_rest, z)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    parts = [ca.reshape(lam_g[:n_eq * N], n_eq, N), ca.reshape(lam_g[n_eq * N:(n_eq + ny) * N], ny, N)]
    if bounded:
        parts.append(ca.reshape(lam_g[(n_eq + ny) * N:n_rows], nb, N))
    Hb = ca.sparsity_cast(f_hess.map(N)(*args, ca.vertcat(*parts), rep(lam_f)), sp_hess)
    H = ca.mtimes(S.T, ca.mtimes(Hb, S))
    lag_rest = lam_f * cost_rest + (ca.dot(lam_g[n_rows:], rest) if rest.shape[0] else 0)
    H = H + ca.hessian(lag_rest, z)[0]
    return {"jac_g": ca.Function("nlp_jac_g", [z, P], [g, J], ["x", "p"], ["g", "jac_g_x"]),
            "grad_f": ca.Function("nlp_grad_f", [z, P], [mx["cost"], grad], ["x", "p"], ["f", "grad_f_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [z, P, lam_f, lam_g], [ca.triu(H)],
                                    ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])}


def _nlp_for(problem: RestToRest, models: tuple[ArmModel, ...], method: Collocation, opts: dict) -> tuple[_Nlp, bool]:
    """The cached NLP for this structure (built on the first request); True if it was cached."""
    cache = problem.model.__dict__.setdefault("_ocp_nlp_cache", [])
    key = (_structure(problem, method), tuple(sorted(opts.items())))
    for entry_models, entry_key, nlp in cache:
        if entry_key == key and len(entry_models) == len(models) and all(a is b for a, b in zip(entry_models, models)):
            return nlp, True
    nlp = _build_nlp(problem, models, method, opts)
    cache.append((models, key, nlp))
    del cache[:-8]                                   # keep the last few meshes
    return nlp, False


def _bounds(problem: RestToRest, nlp: _Nlp, scale_y: NDArray, free_base_end: bool = False
            ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Variable and constraint bounds (scaled); ``free_base_end``: no end condition on the base (see _nlp_model)."""
    sizes, lay = nlp.sizes, nlp.layout
    iT, idT, xo = lay["iT"], lay["idT"], lay["xo"]
    lo = {k: np.full(v, -np.inf) for k, v in sizes.items()}
    hi = {k: np.full(v, np.inf) for k, v in sizes.items()}
    for key in ("Ys", "Ycs"):
        lo[key][iT], hi[key][iT] = -problem.torque_bound / scale_y[iT], problem.torque_bound / scale_y[iT]
        lo[key][idT], hi[key][idT] = -problem.rate_bound / scale_y[idT], problem.rate_bound / scale_y[idT]
    lo["Ys"][: xo[-1], 0] = hi["Ys"][: xo[-1], 0] = 0.0          # every model starts at rest
    nominal = nlp.models[0]                                      # the model the NLP carries
    end = np.zeros(nominal.n_states)
    end[nominal.i_theta] = problem.angle / scale_y[nominal.i_theta]
    lo["Ys"][: xo[1], -1] = hi["Ys"][: xo[1], -1] = end          # the nominal model ends at rest at the angle
    if free_base_end:
        for i in range(nominal.i_base.start, nominal.i_base.stop):
            lo["Ys"][[i, nominal.n_dof + i], -1], hi["Ys"][[i, nominal.n_dof + i], -1] = -np.inf, np.inf
    if problem.zero_end_torque:
        for i in (iT, idT):
            lo["Ys"][i, [0, -1]] = hi["Ys"][i, [0, -1]] = 0.0
    lo["tf"][:], hi["tf"][:] = 0.05, 10.0                         # t_f in [0.05, 10] x the guessed duration
    lo["s"][:] = 0.0
    order = ("Ys", "Ycs", "Acs", "Us", "tf", "s")
    lbz = np.concatenate([lo[k].ravel(order="F") for k in order])
    ubz = np.concatenate([hi[k].ravel(order="F") for k in order])
    lbg, ubg = [], []
    for name, size in lay["groups"]:
        if name == "torque_bound":
            lbg.append(np.full(size, -problem.torque_bound / scale_y[iT]))
            ubg.append(np.full(size, problem.torque_bound / scale_y[iT]))
        elif name == "robust":
            lbg.append(np.zeros(size))
            ubg.append(np.full(size, np.inf))
        else:
            lbg.append(np.zeros(size))
            ubg.append(np.zeros(size))
    return lbz, ubz, np.concatenate(lbg), np.concatenate(ubg)


def _guess_torque(problem: RestToRest, initial_guess: Any) -> tuple[TorqueInput, float]:
    """The warm-start torque and its duration."""
    if initial_guess is None:
        return cycloidal_torque(problem.model, problem.angle, problem.duration), problem.duration
    if isinstance(initial_guess, OcpResult):
        T = initial_guess.torque
        tf = initial_guess.final_time
        # the previous torque scaled in amplitude to this angle and stretched to this duration:
        # T_new(t) = k T(t / s) turns k s^2 times the previous angle (for the rigid arm)
        s = 1.0 if problem.free_time else problem.duration / tf
        k = problem.angle / initial_guess.stats.get("angle", problem.angle) / s**2
        if s == 1.0 and k == 1.0:
            return T, tf
        return PiecewiseQuadraticTorque(T.knots * s, k * T(T.knots[0]), k * T.rate(T.knots[:1])[0] / s,
                                        k * T.jerk / s**2), tf * s
    if isinstance(initial_guess, TorqueInput):
        return initial_guess, problem.duration
    raise TypeError(f"initial_guess must be None, an OcpResult or a TorqueInput, got {type(initial_guess).__name__}")


def _torque_rate(torque: TorqueInput, t: NDArray, tf: float) -> NDArray:
    if isinstance(torque, PiecewiseQuadraticTorque):
        return torque.rate(t)
    dt = 1e-6
    hi, lo = np.minimum(t + dt, tf - 1e-12), np.maximum(t - dt, 0.0)
    return (torque(hi) - torque(lo)) / (hi - lo)


def _torque_jerk(torque: TorqueInput, tm: NDArray) -> NDArray:
    mid = 0.5 * (tm[1:] + tm[:-1])
    if isinstance(torque, PiecewiseQuadraticTorque):
        return torque._pp.derivative(2)(mid)
    d2 = np.gradient(np.gradient(torque(tm), tm), tm)
    return 0.5 * (d2[1:] + d2[:-1])                   # at the interval midpoints


def _scales(problem: RestToRest, models: tuple[ArmModel, ...], warms: list[Trajectory], torque_scale: float,
            tf: float) -> tuple[NDArray, NDArray, float, NDArray]:
    """Variable scales (state, acceleration, jerk) and equation-of-motion row scales from the warm start."""
    ys, an, rs = [], [], []
    for m, warm in zip(models, warms):
        nominal = np.maximum(np.abs(warm.x).max(axis=1), 1e-12)
        nominal[m.i_theta] = max(nominal[m.i_theta], abs(problem.angle))
        xdot = np.array(m.ode.map(warm.t.size)(warm.x, warm.u))
        acc = xdot[m.n_dof:]
        nom_acc = np.maximum(np.abs(acc).max(axis=1), 1e-12)
        # equation-of-motion rows scaled by the largest of their inertia, force and torque terms
        Ma = _inertia_force(m, warm.x[:m.n_dof], acc)
        fr = np.array(m.forces.map(warm.t.size)(warm.x[:m.n_dof], warm.x[m.n_dof:]))
        row = np.maximum(np.maximum(np.abs(Ma).max(axis=1), np.abs(fr).max(axis=1)),
                         np.abs(np.outer(m.input_matrix, warm.u)).max(axis=1))
        ys.append(nominal)
        an.append(nom_acc)
        rs.append(np.maximum(row, 1e-12 * row.max()))
    dT = torque_scale / tf * 2 * math.pi
    us = dT / tf * 2 * math.pi
    return np.concatenate(ys + [[torque_scale, dT]]), np.concatenate(an), us, np.concatenate(rs)


def _inertia_force(model: ArmModel, G: NDArray, A: NDArray) -> NDArray:
    """M(g) a for every column of G, A."""
    cache = model.__dict__
    if "_inertia_force" not in cache:
        g, a = ca.SX.sym("g", model.n_dof), ca.SX.sym("a", model.n_dof)
        cache["_inertia_force"] = ca.Function("Ma", [g, a], [ca.mtimes(model.mass_matrix(g), a)])
    return np.array(cache["_inertia_force"].map(G.shape[1])(G, A))


def _initial_point(nlp: _Nlp, warms: list[Trajectory], torque: TorqueInput, tf: float, ys: NDArray, an: NDArray,
                   us: float, models: tuple[ArmModel, ...]) -> NDArray:
    sizes, lay = nlp.sizes, nlp.layout
    N = sizes["Us"][1]
    h = tf / N
    tau = lay["tau"]
    tm = np.arange(N + 1) * h
    tc = (np.arange(N)[:, None] * h + tau[None, 1:] * h).ravel()

    def states(t):
        rows = []
        for m, warm in zip(models, warms):
            x = np.array([np.interp(t, warm.t, warm.x[i]) for i in range(m.n_states)])
            # the base ringing of the warm start (hundreds of rad/s) is not something the mesh can
            # carry: start the base at rest and let the solver find its quasi-static response
            nb = m.i_base.stop
            x[:nb] = 0.0
            x[m.n_dof:m.n_dof + nb] = 0.0
            rows.append(x)
        return np.vstack(rows + [torque(t), _torque_rate(torque, t, tf)])

    Y = states(tm) / ys[:, None]
    Yc = states(tc) / ys[:, None]
    acc = []
    for m, warm in zip(models, warms):
        a = np.array([np.interp(tc, warm.t, np.gradient(warm.x[m.n_dof + i], warm.t)) for i in range(m.n_dof)])
        a[:m.i_base.stop] = 0.0
        acc.append(a)
    Ac = np.vstack(acc) / an[:, None]
    jerk = _torque_jerk(torque, tm) / us
    parts = [Y, Yc, Ac, jerk, np.ones(sizes["tf"][1]), np.zeros(sizes["s"][1])]
    return np.concatenate([np.ravel(p, order="F") for p in parts])


def _torque_scale(model: ArmModel, angle: float, duration: float) -> float:
    """T_n = 2 pi I angle / duration^2 [N m] (at least 1): the peak of the cycloid, the torque unit of the NLP."""
    return max(1.0, model.params.rigid_inertia * abs(angle) / duration**2 * 2 * math.pi)


def cycloid_duration(model: ArmModel, angle: float, torque_bound: float) -> float:
    """The duration [s] at which the paper's cycloidal torque for ``angle`` peaks at ``torque_bound``."""
    return math.sqrt(2 * math.pi * model.params.rigid_inertia * abs(angle) / torque_bound)


def _rigid_twin(model: ArmModel) -> ArmModel:
    """The same arm on a rigid base (cached on the model)."""
    if model.rigid_base:
        return model
    cache = model.__dict__
    if "_rigid_twin" not in cache:
        cache["_rigid_twin"] = ArmModel(model.params.replace(S1=math.inf, S2=math.inf), model.modes, model.formulation,
                                        nodes=model.nodes)
    return cache["_rigid_twin"]


#: a base mode with omega h above this is not resolved by the mesh (see _nlp_model)
UNRESOLVED_OMEGA_H = 10.0


def _nlp_model(model: ArmModel, duration: float, intervals: int, base: str = "auto") -> tuple[ArmModel, str, bool]:
    """The model the NLP is built on, a note on how the base is treated, and whether the base's end state is free.

    Base modes far above what the mesh resolves (omega h > 10; with S = 1e6 they sit near
    700 rad/s) cannot be carried by the mesh. By default ("auto") the transcription then uses the
    rigid base; the verification always re-simulates the full model, so what the base does is
    measured (with S = 1e6 it leaves ~1e-7 m at the tip: the compliance detunes the arm's mode).
    ``base="flexible"`` keeps the compliant base: the L-stable Radau scheme damps the unresolved
    base modes, so what the mesh carries is the base's quasi-static response, and an end
    condition on it would only repeat the arm's rest conditions in ill-conditioned form (IPOPT
    stalls in restoration, measured); the base's end state is then left free, and the residual
    falls to a few nm at 60 x Radau-5 (measured; the Legendre scheme, A- but not L-stable, converged
    too: 60 x Legendre-5, 2 iterations, 0.22 nm verified). With one direction resolved (e.g. S1 = 100,
    S2 = 1e6) the full model is used with its end conditions (IPOPT converges in 5-6 iterations).
    """
    if model.rigid_base:
        return model, "rigid", False
    p = model.params
    omega = math.sqrt(min(p.K_X, p.K_Y) / (p.arm_mass + p.hub_mass))      # the softest direction decides
    wh = omega * duration / intervals
    resolved = wh <= UNRESOLVED_OMEGA_H
    if resolved and base in ("auto", "flexible"):
        return model, f"flexible (softest base frequency {omega:.4g} rad/s, omega h = {wh:.3g})", False
    if base == "flexible":
        return model, (f"flexible in the transcription: base frequency {omega:.4g} rad/s, omega h = {wh:.3g} > "
                       f"{UNRESOLVED_OMEGA_H:g} is not resolved by the mesh, so the base's end state is free"), True
    note = (f"rigid in the transcription: base frequency {omega:.4g} rad/s, omega h = {wh:.3g} > "
            f"{UNRESOLVED_OMEGA_H:g} is not resolved by the mesh; the verification re-simulates the flexible base"
            if base == "auto" else "rigid in the transcription (requested); the verification re-simulates the flexible base")
    return _rigid_twin(model), note, False


def _energy_1um(model: ArmModel) -> float:
    """Strain energy of a 1 um tip deflection in the model's first mode [J] (robust-objective unit)."""
    x = np.zeros(model.n_states)
    x[model.i_q.start] = 1e-6
    return float(model.energy(x))


def solve_rest_to_rest(problem: RestToRest, method: Collocation | None = None, *, coast: float = 5.0,
                       initial_guess: OcpResult | TorqueInput | None = None, base: str = "auto", max_iter: int = 500,
                       tol: float = 1e-9, max_time: float = 120.0, verbose: bool = False,
                       verify_result: bool = True) -> OcpResult:
    """Solve the rest-to-rest problem by direct collocation with IPOPT, then verify by re-simulation.

    ``initial_guess``: None (the cycloidal torque), a previous :class:`OcpResult` (any mesh; its
    final time too for a free-time problem) or any TorqueInput; the warm start is its forward
    simulation. ``verbose`` prints IPOPT's iteration log live.

    The torque bound holds on the whole manoeuvre: besides |T| <= bound at every mesh and
    collocation point, |T_k| + |T''| h^2 / 8 <= bound at both ends of every interval, a sufficient
    condition for the quadratic piece (conservative by at most |T''| h^2 / 8, which vanishes as h^2).

    The NLP is built once per model set, mesh and option set, and cached on the model: later
    problems with the same structure (other angles, durations, bounds, weights) reuse it
    (``stats["nlp_cached"]``, ``stats["nlp_build_time"]``).

    ``base``: how a compliant base enters the NLP (the verification always simulates the full
    model): "auto" takes a base the mesh does not resolve (omega h > 10) as rigid, "flexible"
    keeps it (an unresolved base's end state is then free: see :func:`_nlp_model`), "rigid"
    always takes it as rigid.

    Never raises for solver failures: the status says what happened and the last iterate is returned.
    """
    if not isinstance(problem, RestToRest):
        raise TypeError(f"problem must be a RestToRest, got {type(problem).__name__}")
    method = method or Collocation()
    if not isinstance(method, Collocation):
        raise TypeError(f"method must be a Collocation, got {type(method).__name__}")
    if base not in ("auto", "flexible", "rigid"):
        raise ValueError(f"base={base!r}: allowed 'auto', 'flexible', 'rigid'")
    t0 = time.perf_counter()
    guess, tf0 = _guess_torque(problem, initial_guess)
    pairs = [_nlp_model(m, tf0, method.intervals, base) for m in problem.models]
    models = tuple(m for m, _, _ in pairs)
    warms = [simulate(m, guess, tf0, t_eval=np.linspace(0, tf0, 20 * method.intervals + 1), rtol=1e-8, atol=1e-11)
             for m in models]
    Tn = _torque_scale(problem.model, problem.angle, tf0)
    ys, an, us, rs = _scales(problem, models, warms, Tn, tf0)
    opts = {"ipopt.max_iter": int(max_iter), "ipopt.tol": float(tol), "ipopt.constr_viol_tol": float(tol),
            "ipopt.mu_strategy": "adaptive", "ipopt.max_cpu_time": float(max_time),
            "ipopt.print_level": 5 if verbose else 0, "ipopt.sb": "yes", "print_time": False,
            "ipopt.linear_solver": "mumps",
            "ipopt.hessian_approximation": "exact"}
    nlp, cached = _nlp_for(problem, models, method, opts)
    w = problem.objective
    e_ref = [_energy_1um(m) for m in problem.robust_models]
    # the objective is normalised by the problem's own magnitudes (not the warm start's), so it is
    # the same function whatever the guess: (T / T_n)^2, (T' / T'_n)^2, (T'' / T''_n)^2, t_f / duration
    T_n = _torque_scale(problem.model, problem.angle, problem.duration)
    dT_n = T_n / problem.duration * 2 * math.pi
    u_n = dT_n / problem.duration * 2 * math.pi
    iT = nlp.layout["iT"]
    weights = [w.get("effort", 0.0) * (ys[iT] / T_n) ** 2, w.get("rate", 0.0) * (ys[iT + 1] / dT_n) ** 2,
               w.get("jerk", 0.0) * (us / u_n) ** 2, w.get("time", 0.0) * tf0 / problem.duration, problem.robust_weight]
    P = np.concatenate([[tf0], ys, an, [us], rs, weights, e_ref])
    lbz, ubz, lbg, ubg = _bounds(problem, nlp, ys, free_base_end=pairs[0][2])
    z0 = _initial_point(nlp, warms, guess, tf0, ys, an, us, models)
    if nlp.sizes["s"][1]:           # the epigraph variable starts feasible: the warm start's worst E_j / E_1um
        ny_, n1_ = nlp.sizes["Ys"]
        y_end = z0[: ny_ * n1_].reshape((ny_, n1_), order="F")[:, -1] * ys
        xo_ = nlp.layout["xo"]
        z0[-1] = max(float(m.energy(y_end[xo_[k + 1]:xo_[k + 2]])) / e for k, (m, e) in enumerate(zip(models[1:], e_ref)))
    t_build = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        sol = nlp.solver(x0=np.clip(z0, lbz, ubz), p=P, lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
    except RuntimeError as err:      # an evaluation error IPOPT could not recover from: report, keep the guess
        sol = {"x": np.clip(z0, lbz, ubz), "f": np.nan, "g": np.full(nlp.n_constraints, np.nan)}
        solver_error = str(err).strip().splitlines()[-1]
    else:
        solver_error = ""
    t_solve = time.perf_counter() - t1
    st = nlp.solver.stats()
    ret = st.get("return_status", "") if not solver_error else f"evaluation error: {solver_error}"
    status = {"Solve_Succeeded": "solved", "Solved_To_Acceptable_Level": "solved",
              "Infeasible_Problem_Detected": "infeasible", "Maximum_Iterations_Exceeded": "iteration_limit",
              "Maximum_CpuTime_Exceeded": "time_limit",
              "Restoration_Failed": "failed"}.get(ret, "failed")
    zs = np.array(sol["x"]).ravel()
    sizes, lay = nlp.sizes, nlp.layout
    ny, N1 = sizes["Ys"]
    N = N1 - 1
    Y = zs[: ny * N1].reshape((ny, N1), order="F") * ys[:, None]
    off = ny * N1 + ny * N * method.degree + lay["na"] * N * method.degree
    jerk = zs[off: off + N] * us
    tf = zs[off + N] * tf0 if problem.free_time else tf0
    tm = np.linspace(0.0, tf, N1)
    torque = PiecewiseQuadraticTorque(tm, Y[lay["iT"], 0], Y[lay["idT"], 0], jerk)
    message = _message(status, ret, np.array(sol["g"]).ravel(), nlp, problem, tf / N)
    stats = {"ipopt_status": ret, "iterations": int(st.get("iter_count", -1)), "construction_time": t_build,
             "solve_time": t_solve, "nlp_cached": cached, "nlp_build_time": nlp.build_time,
             "n_variables": nlp.n_variables, "n_constraints": nlp.n_constraints,
             "intervals": N, "degree": method.degree, "scheme": method.scheme,
             "transcription_base": pairs[0][1], "base_in_nlp": "rigid" if models[0].rigid_base else "flexible",
             "final_time": tf, "angle": problem.angle,
             "peak_torque": float(np.abs(torque(np.linspace(0.0, tf, 20 * N + 1))).max())}
    w_arm = _highest_arm_frequency(problem.model)
    stats["arm_omega_h"] = w_arm * tf / N
    if status != "solved" and w_arm * tf / N > UNRESOLVED_OMEGA_H:
        message += (f"; the arm's highest mode ({w_arm:.4g} rad/s) is not resolved by the mesh (omega h = "
                    f"{w_arm * tf / N:.3g}): use at least {resolving_intervals(problem):d} intervals")
    full_tf = dataclasses.replace(problem, duration=tf) if tf != problem.duration else problem
    ver, robust = None, ()
    if verify_result:
        xo = lay["xo"]
        ver = verify(full_tf, torque, Y[: xo[1]], tm, coast=coast, state_names=models[0].state_names)
        robust = tuple(verify(dataclasses.replace(full_tf, model=m, robust_models=()), torque,
                              Y[xo[k + 1]: xo[k + 2]], tm, coast=coast, state_names=models[k + 1].state_names)
                       for k, m in enumerate(problem.robust_models))
    return OcpResult(status=status, message=message, cost=float(sol["f"]), torque=torque, t=tm,
                     x=Y[: lay["xo"][1]], stats=stats, verification=ver, robust=robust)


def _message(status: str, ret: str, gval: NDArray, nlp: _Nlp, problem: RestToRest, h: float) -> str:
    if status == "solved":
        return "optimal solution found"
    lay = nlp.layout
    N = nlp.sizes["Us"][1]
    per = lay["n_eq_interval"]
    what = "the constraint values are not available"
    if np.all(np.isfinite(gval)) and gval.size:
        ceq = np.abs(gval[: per * N].reshape((per, N), order="F"))
        worst = np.unravel_index(np.argmax(ceq), ceq.shape)
        block = lay["ny"] + lay["na"]
        row = worst[0] % block
        if row < lay["ny"]:
            kind = "collocation (state continuity inside an interval)"
        else:
            k = int(np.searchsorted(lay["ao"], row - lay["ny"], side="right")) - 1
            kind = "equations of motion" + (f" of model {k} (0 = nominal)" if len(nlp.models) > 1 else "")
        what = (f"the largest remaining violation ({ceq[worst]:.3g}, scaled) is in the {kind} on interval {worst[1]} "
                f"(t = {worst[1] * h:.3g} s)")
    hint = ""
    if status == "infeasible":
        hint = (f": turning {math.degrees(problem.angle):.4g} deg in {problem.duration:g} s at rest at both ends is not "
                f"possible within |T| <= {problem.torque_bound:g} N m, |T'| <= {problem.rate_bound:g} N m/s; "
                "raise the bounds or the duration")
    return f"IPOPT: {ret}{hint}; {what}"


def verify(problem: RestToRest, torque: TorqueInput, x_mesh: NDArray | None = None,
           t_mesh: NDArray | None = None, *, coast: float = 5.0,
           state_names: tuple[str, ...] | None = None) -> Verification:
    """Re-simulate ``torque`` at rtol 1e-10 to t = duration + coast and measure what it leaves."""
    model = problem.model
    tf = problem.duration
    t_eval = np.union1d(np.linspace(0.0, tf + coast, int(200 * (tf + coast)) + 1),
                        t_mesh if t_mesh is not None else [])
    traj = simulate(model, torque, tf + coast, t_eval=t_eval, rtol=1e-10, atol=1e-13)
    after = traj.t >= tf
    tip = traj.tip_deflection[after]
    base = np.hypot(traj.outputs["base_X"][after], traj.outputs["base_Y"][after])
    i_end = int(np.argmin(np.abs(traj.t - tf)))
    angle_error = abs(float(traj.hub_angle[i_end]) - problem.angle)
    mismatch = float("nan")
    if x_mesh is not None and t_mesh is not None:
        names = state_names or model.state_names
        sim = np.array([np.interp(t_mesh, traj.t, traj.state(nm)) for nm in names])
        scale = np.maximum(np.abs(sim).max(axis=1, keepdims=True), 1e-300)
        mismatch = float(np.abs((x_mesh - sim) / scale).max())
    return Verification(residual_tip_amplitude=float(np.abs(tip).max()), residual_base_amplitude=float(base.max()),
                        final_angle_error=angle_error, state_mismatch=mismatch, coast=coast, trajectory=traj)


def _highest_arm_frequency(model: ArmModel) -> float:
    """Largest free-hub arm frequency at rest, rigid base [rad/s] (what the mesh must resolve)."""
    cache = model.__dict__
    if "_highest_arm_frequency" not in cache:
        from .linear import campbell
        cache["_highest_arm_frequency"] = float(np.nanmax(campbell(_rigid_twin(model), [0.0], hub="free").frequencies))
    return cache["_highest_arm_frequency"]


def resolving_intervals(problem: RestToRest, omega_h: float = 8.0) -> int:
    """Intervals for which the arm's highest mode has omega h <= omega_h (IPOPT stalls on unresolved modes)."""
    return max(2, math.ceil(_highest_arm_frequency(problem.model) * problem.duration / omega_h))


def solve_refined(problem: RestToRest, method: Collocation | None = None, *, residual_tol: float = 1e-6,
                  max_intervals: int = 640, progress: bool = False, **kwargs: Any) -> OcpResult:
    """Solve, verify, and double the number of intervals until the verified residual tip amplitude
    (of the nominal model) is below ``residual_tol`` [m] (or ``max_intervals`` is reached; then the
    status says so). Each mesh is warm-started from the solution on the previous one; a mesh on
    which the NLP is not solved (infeasible, iteration or time limit) ends the loop with its status.

    The first mesh has at least :func:`resolving_intervals` intervals (omega h <= 8 for the arm's
    highest free-hub mode): on coarser meshes unresolved arm modes make IPOPT stall.

    ``result.stats["refinement"]`` lists (intervals, verified residual [m]) for every mesh tried;
    ``progress`` shows a progress bar (one step per mesh) on stderr.

    With ``base="auto"`` (the default) a stiff base the mesh does not resolve is rigid in the NLP,
    which leaves a floor (~1e-7 m for the paper's case: the compliance detunes the arm's mode).
    When doubling the mesh no longer halves the verified residual above the tolerance, the same
    mesh is solved again with the compliant base in the NLP (``base="flexible"``, warm-started) and
    the refinement goes on from there; ``stats["base_switch"]`` is the mesh where that happened.
    """
    from tqdm.std import tqdm

    method = method or Collocation(intervals=20)
    start = resolving_intervals(problem)
    if start > max_intervals:
        raise ValueError(f"resolving the arm's highest mode over {problem.duration:g} s needs at least {start} intervals, "
                         f"more than max_intervals={max_intervals}: shorten the manoeuvre, use fewer modes or raise "
                         "max_intervals")
    if method.intervals < start:            # never start on a mesh that cannot carry the arm's modes
        method = dataclasses.replace(method, intervals=start)
    history = []
    guess = kwargs.pop("initial_guess", None)
    kwargs.setdefault("base", "auto")
    base_switch = None
    steps = 2 + max(0, math.floor(math.log2(max_intervals / method.intervals)))
    with tqdm(total=steps, desc="mesh refinement", unit="mesh", disable=not progress, leave=False) as bar:
        while True:
            res = solve_rest_to_rest(problem, method, initial_guess=guess, **kwargs)
            resid = res.verification.residual_tip_amplitude if res.verification else math.inf
            history.append((method.intervals, resid))
            bar.update(1)
            bar.set_postfix(intervals=method.intervals, residual=f"{resid:.2e} m")
            # a finer mesh does not make an infeasible or failed NLP solvable: stop and report it
            if not res.success or resid <= residual_tol:
                break
            guess = res
            stalled = len(history) >= 2 and resid > 0.5 * history[-2][1]
            rigid_floor = kwargs["base"] == "auto" and not problem.model.rigid_base and res.stats["base_in_nlp"] == "rigid"
            if stalled and rigid_floor:
                kwargs["base"] = "flexible"            # the rigid-base floor: carry the compliant base, same mesh
                base_switch = method.intervals
                continue
            if 2 * method.intervals > max_intervals:
                break
            method = dataclasses.replace(method, intervals=2 * method.intervals)
    stats = {**res.stats, "refinement": history, "base_switch": base_switch}
    status, message = res.status, res.message
    if res.success and resid > residual_tol:
        status = "not_converged"
        message = (f"verified residual {resid:.3g} m is above residual_tol = {residual_tol:g} m at the largest mesh "
                   f"({method.intervals} intervals); raise max_intervals or the degree")
    return dataclasses.replace(res, status=status, message=message, stats=stats)


def solve_multiple_shooting(problem: RestToRest, intervals: int = 40, *, rtol: float = 1e-10, atol: float = 1e-12,
                            max_iter: int = 200, max_time: float = 120.0, coast: float = 5.0,
                            verify_result: bool = True) -> OcpResult:
    """The same problem by multiple shooting with CVODES on each interval: the cross-check route.

    Same torque parametrisation as the collocation (T, T' states, jerk constant per interval), so
    both converge to the same optimum; the integrator resolves every mode, the stiff base included.
    IPOPT uses a limited-memory Hessian (second-order integrator sensitivities are costly).
    Demonstrated on a rigid base; on the paper's stiff base the iterates wander until the
    integrator fails (status "failed"), which is not solved yet.
    """
    if not isinstance(problem, RestToRest):
        raise TypeError(f"problem must be a RestToRest, got {type(problem).__name__}")
    if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 2:
        raise ValueError(f"intervals={intervals!r} must be an integer >= 2")
    model = problem.model
    n = model.n_states
    N = intervals
    h = problem.duration / N
    t0 = time.perf_counter()
    x = ca.SX.sym("x", n + 2)
    u = ca.SX.sym("u")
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
    nlp = {"x": ca.vertcat(ca.vec(Xs), Us), "f": cost, "g": ca.vec(gap)}
    solver = ca.nlpsol("shooting", "ipopt", nlp, {
        "ipopt.max_iter": max_iter, "ipopt.tol": 1e-10, "ipopt.print_level": 0, "print_time": False,
        "ipopt.hessian_approximation": "limited-memory", "ipopt.sb": "yes", "ipopt.max_cpu_time": float(max_time)})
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
    t_build = time.perf_counter() - t0
    t1 = time.perf_counter()
    z0 = np.r_[np.clip(X0, lb, ub).ravel(order="F"), np.zeros(N)]
    try:
        sol = solver(x0=z0, lbx=np.r_[lb.ravel(order="F"), np.full(N, -np.inf)],
                     ubx=np.r_[ub.ravel(order="F"), np.full(N, np.inf)], lbg=0.0, ubg=0.0)
        ret = solver.stats().get("return_status", "")
    except RuntimeError as err:      # e.g. the integrator failing at a wild iterate: report, keep the guess
        sol = {"x": z0, "f": np.nan}
        ret = "evaluation error: " + str(err).strip().splitlines()[-1]
    t_solve = time.perf_counter() - t1
    st = solver.stats()
    status = {"Solve_Succeeded": "solved", "Solved_To_Acceptable_Level": "solved",
              "Infeasible_Problem_Detected": "infeasible", "Maximum_Iterations_Exceeded": "iteration_limit",
              "Maximum_CpuTime_Exceeded": "time_limit"}.get(ret, "failed")
    z = np.array(sol["x"]).ravel()
    X = z[: (n + 2) * (N + 1)].reshape((n + 2, N + 1), order="F") * scale[:, None]
    jerk = z[(n + 2) * (N + 1):] * un
    tm = np.arange(N + 1) * h
    torque = PiecewiseQuadraticTorque(tm, X[n, 0], X[n + 1, 0], jerk)
    stats = {"ipopt_status": ret, "iterations": int(st.get("iter_count", -1)), "construction_time": t_build,
             "solve_time": t_solve, "intervals": N, "method": "multiple shooting (CVODES)"}
    ver = verify(problem, torque, X[:n], tm, coast=coast) if verify_result else None
    return OcpResult(status=status, message="optimal solution found" if status == "solved" else f"IPOPT: {ret}",
                     cost=float(sol["f"]), torque=torque, t=tm, x=X[:n], stats=stats, verification=ver)


def minimum_time(model: ArmModel, angle: float, torque_bound: float, *, rate_bound: float = math.inf,
                 residual_tol: float = 1e-6, method: Collocation | None = None,
                 smoothing: tuple[float, ...] = (1e-6, 1e-5, 1e-4, 1e-3, 1e-2), **kwargs: Any) -> OcpResult:
    """The shortest rest-to-rest manoeuvre under |T| <= torque_bound whose *verified* residual tip
    amplitude is below ``residual_tol`` [m].

    Solves the free-final-time problem with the objective t_f / t_guess + w int (T''/T''_n)^2 dt for
    the smoothing weights w in ``smoothing``, smallest first, and returns the first whose
    re-simulation (flexible base included) meets the tolerance: the time-optimal torque is
    bang-bang-like, and the faster its switches the more it excites what the NLP does not carry
    (the stiff base when it is rigid in the transcription). The initial guess is the cycloidal
    torque at the duration where its peak equals the bound (feasible for the rigid arm).

    ``result.stats["smoothing"]`` lists (w, t_f [s], verified residual [m], status) for each try;
    the status is "not_converged" when no weight meets the tolerance (the last result is returned).
    """
    if isinstance(torque_bound, bool) or not isinstance(torque_bound, (int, float)) or \
            not (math.isfinite(torque_bound) and torque_bound > 0):
        raise ValueError(f"torque_bound={torque_bound!r} must be a finite number > 0 [N m]")
    if not smoothing or any(not (isinstance(w, (int, float)) and w > 0 and math.isfinite(w)) for w in smoothing):
        raise ValueError(f"smoothing={smoothing!r} must be a non-empty sequence of weights > 0")
    if isinstance(angle, bool) or not isinstance(angle, (int, float)) or not math.isfinite(angle) or angle == 0:
        raise ValueError(f"angle={angle!r} must be a finite, nonzero rotation [rad]")
    method = method or Collocation(80, 5)
    guess = cycloid_duration(model, angle, torque_bound) * 1.05
    history, res = [], None
    for w in sorted(smoothing):
        problem = RestToRest(model, angle, guess, torque_bound=torque_bound, rate_bound=rate_bound, free_time=True,
                             objective={"time": 1.0, "jerk": float(w)})
        res = solve_rest_to_rest(problem, method, **kwargs)
        resid = res.verification.residual_tip_amplitude if res.verification else math.inf
        history.append((float(w), res.final_time, resid, res.status))
        if res.success and resid <= residual_tol:
            break
    stats = {**res.stats, "smoothing": history}
    status, message = res.status, res.message
    if not (res.success and history[-1][2] <= residual_tol):
        status = "not_converged"
        message = (f"no smoothing weight in {tuple(smoothing)} met residual_tol = {residual_tol:g} m "
                   f"(last: {history[-1][2]:.3g} m, {history[-1][3]}); raise the weights or the mesh")
    return dataclasses.replace(res, status=status, message=message, stats=stats)
