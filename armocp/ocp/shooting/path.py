"""Single shooting's rows of what is sampled along the trajectory: the path constraints and the vibration objective.

Each Newton iterate is simulated on the verification's own grid (:data:`CONSTRAINT_SAMPLES_PER_SECOND`, 1 ms),
so what the iterations bound is what the verification measures on the design model. A constraint
``lo <= c(x, T, T') <= hi`` enters the step's QP as linearised rows at some of those grid points,

    lo <= c_sim(t_i) + G_i d <= hi,    G_i = dc/d(x, T, T') at the iterate x (t_i)  times  d(x, T, T')(t_i) / d jerk,

the output's exact Jacobian at the simulated state times the sensitivity of the state at t_i to each jerk
(:class:`~.linear_step._SampleSensitivity`) of the model linearised along the iterate itself in the
hub-fixed frame (:func:`hub_system`: its exact Jacobian held over each torque piece), which also gives the
step's terminal sensitivities. The model at rest would do for the deflection and the hub speed, not for the
base, whose displacement is driven by the centrifugal load of the hub speed (quadratic in it: nothing at
rest). The value is measured, the sensitivity approximate: a fixed point of the iterations satisfies the
constraints of the simulated model exactly, and the approximation only slows the convergence.

Which grid points enter (only those near a bound, :data:`NEAR_ACTIVE`): every local extreme of the
iterate's own c on the 1 ms grid (so a peak between torque knots is bounded where it is, not where a
coarse grid happens to sample it), and the points of a coarse grid (:data:`SAMPLES_PER_PIECE` per torque
piece), which hold a boundary arc. The first step has no simulation: it bounds the prediction of the linear
model at rest at every coarse point (and says nothing about feasibility: that waits for the first iterate).
The first mode of the paper's arm (~15 rad/s) peaks between two coarse
points (~20 ms apart) at most (omega dt)^2 / 8 ~ 1 % above them; the iterations then bound the peaks themselves.

The "vibration" objective, w int (tip / tip_n)^2 dt, enters as Gauss-Newton rows (trapezoidal rule on
the grid every :data:`VIBRATION_STEP`), linearised the same way.

:func:`tightest` is the linearised problem's answer to "can the constraints be met at all, and how tight
can each be?": a linear programme on the step (no simulation), minimising the largest relative relaxation.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ...model import ArmModel
from ..constraints import PathConstraint
from ..problem import RestToRest
from ..verification import CONSTRAINT_SAMPLES_PER_SECOND
from .linear_step import _SampleSensitivity

#: coarse grid points per torque piece (beside the local extremes of the iterate on the 1 ms grid)
SAMPLES_PER_PIECE = 4
#: grid points either side of a local extreme that enter with it (the grid point of the extreme after a step)
NEIGHBOURS = 2
#: a grid point enters the QP when its value is within this fraction of the bound's magnitude of a bound
NEAR_ACTIVE = 0.25
#: an iterate meets the constraints when it exceeds none by more than this fraction of the bound's magnitude
#: on the 1 ms grid (the verification allows CONSTRAINT_TOLERANCE = 1e-3)
SETTLED_VIOLATION = 1e-4
#: [s] spacing of the trapezoidal rule of the vibration objective (the first mode, ~15 rad/s, is integrated
#: to (omega dt)^2 / 12 ~ 2e-3 of itself)
VIBRATION_STEP = 0.01
#: the rest the linear programme of :func:`tightest` demands: residual tip amplitude rows within this [um]
LP_REST = 1e-2


class _Sampled:
    """The path constraints and the vibration objective of a problem, on its grid (see the module).

    Attributes
    ----------
    grid : ndarray, shape (n_grid,)
        The 1 ms grid over [0, t_f] [s] that the iterates are simulated on.
    coarse : ndarray of int
        Its coarse points.
    vibration : ndarray of int
        The points of the vibration objective, with ``vibration_weights`` (the trapezoidal rule times the weight).
    """

    def __init__(self, problem: RestToRest, knots: NDArray, *, u_n: float) -> None:
        self.problem, self.model, self.u_n = problem, problem.model, u_n
        tf = problem.duration
        self.grid = np.linspace(0.0, tf, int(CONSTRAINT_SAMPLES_PER_SECOND * tf) + 1)
        n, dt = self.grid.size, float(self.grid[1] - self.grid[0])
        stride = max(1, int(np.min(np.diff(knots)) / SAMPLES_PER_PIECE / dt))
        self.coarse = np.unique(np.r_[np.arange(0, n, stride), n - 1])
        self.constraints: tuple[PathConstraint, ...] = problem.constraints
        self.bounds = []
        self.functions = []
        for c in self.constraints:
            f, lo, hi = c.nlp_function(self.model)
            scale = max([abs(b) for b in (lo, hi) if math.isfinite(b)] + [1e-300])
            self.bounds.append((lo, hi, scale))
            self.functions.append(_jacobians(self.model, f))
        self._maps: dict[tuple[int, int], ca.Function] = {}
        #: the bounds the rows hold, relaxed by this fraction of each bound's magnitude: set when the linearised
        #: arm can meet the bounds only within the verification's tolerance (:func:`tightest`)
        self.relax = 0.0
        self.values: list[NDArray] = []
        self.gradients: list[NDArray] = []
        w = float(problem.objective.get("vibration", 0.0))
        self.vibration = np.zeros(0, dtype=int)
        self.vibration_weights = np.zeros(0)
        if w:
            step = max(1, int(round(VIBRATION_STEP / dt)))
            idx = np.unique(np.r_[np.arange(0, n, step), n - 1])
            t = self.grid[idx]
            quad = np.zeros(idx.size)
            quad[1:] += 0.5 * np.diff(t)
            quad[:-1] += 0.5 * np.diff(t)
            self.vibration = idx
            self.vibration_weights = np.sqrt(2 * w * quad) / problem.tip_scale
            tip = PathConstraint("tip_deflection", upper=1.0).function(self.model)
            self.tip = _jacobians(self.model, tip)

    @property
    def active(self) -> bool:
        """Whether there is anything to sample."""
        return bool(self.constraints) or self.vibration.size > 0

    def _map(self, f: ca.Function, n: int) -> ca.Function:
        key = (id(f), n)
        if key not in self._maps:
            self._maps[key] = f.map(n)
        return self._maps[key]

    # measuring an iterate
    def measure(self, x: NDArray, T: NDArray, dT: NDArray, *, frame: str) -> None:
        """Evaluate every output and its gradient (in ``frame``'s states) on the iterate's grid trajectory."""
        z = _hub_frame(self.model, x) if frame == "hub" else x
        pick = 1 if frame == "hub" else 0
        self.values, self.gradients = [], []
        for fun in self.functions + ([self.tip] if self.vibration.size else []):
            val, J = self._map(fun[pick], self.grid.size)(z, T[None, :], dT[None, :])
            self.values.append(np.array(val).ravel())
            self.gradients.append(np.array(J).reshape(self.grid.size, -1))

    def violation(self) -> tuple[float, str]:
        """The measured iterate's largest excess over the bounds on the grid, relative to each bound's magnitude
        (as the verification measures it), and its constraint."""
        worst, name = 0.0, ""
        for c, v in zip(self.constraints, self.values):
            if c.output == "base_displacement":           # bounded squared
                v = np.sqrt(np.maximum(v, 0.0))
            ex = float(np.max(np.maximum(v - c.upper, c.lower - v))) / c.scale
            if ex > worst:
                worst, name = ex, c.name
        return worst, name

    def vibration_cost(self) -> float:
        """1/2 |rows|^2 of the vibration objective on the measured iterate (its objective value)."""
        if not self.vibration.size:
            return 0.0
        return 0.5 * float(np.sum((self.vibration_weights * self.values[-1][self.vibration]) ** 2))

    # the rows of a step
    def rows(self, sens: _SampleSensitivity, *, v: NDArray | None = None, select: bool = True
             ) -> tuple[tuple[NDArray, NDArray, NDArray], tuple[NDArray, NDArray] | None, list[NDArray]]:
        """The QP's constraint rows (G, lo - c, hi - c), its Gauss-Newton rows (G_ls, r_ls) or None, and each
        constraint's rows' values (c, per constraint).

        From the measured iterate (:meth:`measure`; near-active points only when ``select``) or, with ``v``, from
        the linear
        model's prediction along ``sens`` (the model at rest, hub-fixed frame) at every coarse point.
        """
        P = sens.P
        Gs, los, his, values = [np.zeros((0, P))], [np.zeros(0)], [np.zeros(0)], []
        for j, (lo, hi, scale) in enumerate(self.bounds):
            if v is not None:
                val, G = self._predicted(self.functions[j][1], sens, self.coarse, v)
            else:
                idx, val = self._near(self.values[j], lo, hi, scale) if select else (self.coarse,
                                                                                      self.values[j][self.coarse])
                G = self._rows(self.gradients[j], sens, idx)
            Gs.append(G)
            los.append(lo - self.relax * scale - val)
            his.append(hi + self.relax * scale - val)
            values.append(val)
        rows = (np.vstack(Gs), np.concatenate(los), np.concatenate(his))
        ls = None
        if self.vibration.size:
            i = self.vibration
            if v is not None:
                val, G = self._predicted(self.tip[1], sens, i, v)
            else:
                val, G = self.values[-1][i], self._rows(self.gradients[-1], sens, i)
            ls = (self.vibration_weights[:, None] * G, self.vibration_weights * val)
        return rows, ls, values

    def _near(self, c: NDArray, lo: float, hi: float, scale: float) -> tuple[NDArray, NDArray]:
        """The grid points that enter, and their values: each local extreme within NEAR_ACTIVE * scale of a bound
        with its NEIGHBOURS grid points either side (where the extreme moves to after a step), and the coarse
        points within that margin."""
        margin = NEAR_ACTIVE * scale
        near = (c > hi - margin) | (c < lo + margin)
        extreme = np.zeros(c.size, dtype=bool)
        extreme[1:-1] = ((c[1:-1] >= c[:-2]) & (c[1:-1] >= c[2:])) | ((c[1:-1] <= c[:-2]) & (c[1:-1] <= c[2:]))
        extreme[[0, -1]] = True
        peaks = np.flatnonzero(extreme & near)
        take = np.zeros(c.size, dtype=bool)
        for k in range(-NEIGHBOURS, NEIGHBOURS + 1):
            take[np.clip(peaks + k, 0, c.size - 1)] = True
        take[self.coarse[near[self.coarse]]] = True
        idx = np.flatnonzero(take)
        return idx, c[idx]

    def _rows(self, J: NDArray, sens: _SampleSensitivity, idx: NDArray) -> NDArray:
        """Rows per unit v at the grid points ``idx`` of an output whose gradient on the grid is J."""
        if idx.size == 0:
            return np.zeros((0, sens.P))
        return np.einsum("ia,iap->ip", J[idx], sens.at(idx)[:, :, 1:]) * self.u_n

    def _predicted(self, f: ca.Function, sens: _SampleSensitivity, idx: NDArray, v: NDArray
                   ) -> tuple[NDArray, NDArray]:
        """Values and rows per unit v of an output (f in the hub-fixed frame) at the grid points ``idx``, on the
        linear model's prediction at v."""
        S = sens.at(idx)                                     # (n, n_a, 1 + P)
        n2 = sens.na - 2
        a = S[:, :, 0] + S[:, :, 1:] @ (v * self.u_n)
        val, J = self._map(f, idx.size)(a[:, :n2].T, a[None, :, n2], a[None, :, n2 + 1])
        J = np.array(J).reshape(idx.size, sens.na)
        return np.array(val).ravel(), np.einsum("ia,iap->ip", J, S[:, :, 1:]) * self.u_n


def _jacobians(model: ArmModel, f: ca.Function) -> tuple[ca.Function, ca.Function]:
    """(value, gradient) of f(x, T, dT) with respect to (x, T, dT), and the same of f in the hub-fixed frame
    (states z: the base displacement and its rate in the frame turning with the hub)."""
    x, T, dT = ca.MX.sym("x", model.n_states), ca.MX.sym("T"), ca.MX.sym("dT")
    inertial = ca.Function("f_grad", [x, T, dT], [f(x, T, dT), ca.jacobian(f(x, T, dT), ca.vertcat(x, T, dT))])
    z = ca.MX.sym("z", model.n_states)
    xz = _inertial(model, z)
    hub = ca.Function("f_grad_hub", [z, T, dT], [f(xz, T, dT), ca.jacobian(f(xz, T, dT), ca.vertcat(z, T, dT))])
    return inertial, hub


def _inertial(model: ArmModel, z: ca.MX) -> ca.MX:
    """The inertial state of the hub-fixed one (the inverse of :func:`~.linear_step._terminal`), symbolic."""
    if model.rigid_base:
        return z
    n = model.n_dof
    th, thd = z[model.i_theta], z[n + model.i_theta]
    c, s = ca.cos(th), ca.sin(th)
    r, q = z[0], z[1]
    rd, qd = z[n] - thd * q, z[n + 1] + thd * r
    rows = [c * r - s * q, s * r + c * q] + [z[i] for i in range(2, n)]
    rows += [c * rd - s * qd, s * rd + c * qd] + [z[i] for i in range(n + 2, 2 * n)]
    return ca.vertcat(*rows)


def _hub_symbolic(model: ArmModel, x: ca.MX) -> ca.MX:
    """:func:`_hub_frame` of a symbolic state (the map of :func:`~.linear_step._terminal`)."""
    if model.rigid_base:
        return x
    n = model.n_dof
    th, thd = x[model.i_theta], x[n + model.i_theta]
    c, s = ca.cos(th), ca.sin(th)
    r, q = c * x[0] + s * x[1], -s * x[0] + c * x[1]
    rd, qd = c * x[n] + s * x[n + 1], -s * x[n] + c * x[n + 1]
    return ca.vertcat(r, q, x[2:n], rd + thd * q, qd - thd * r, x[n + 2:])


def hub_system(model: ArmModel, *, z_mid: NDArray, T_mid: NDArray):
    """(A_k, b_k) of piece k: the model's exact Jacobian in the hub-fixed frame (z' = A z + b T) at the state
    z_mid[:, k] and torque T_mid[k] in the middle of the piece (the frame in which the equations depend on
    the rotation only through the hub speed, so a Jacobian held over a piece stays close)."""
    def build() -> ca.Function:
        z, T = ca.MX.sym("z", model.n_states), ca.MX.sym("T")
        xs = ca.MX.sym("xs", model.n_states)
        J = ca.Function("hub_map_jacobian", [xs], [ca.jacobian(_hub_symbolic(model, xs), xs)])
        x = _inertial(model, z)
        zdot = ca.mtimes(J(x), model.ode(x, T))
        return ca.Function("hub_ode_jacobian", [z, T], [ca.jacobian(zdot, z), ca.jacobian(zdot, T)])
    jac = model.cached("ocp.single_shooting.hub_ode_jacobian", build)
    P = z_mid.shape[1]
    A_all, b_all = (np.array(v) for v in jac.map(P)(z_mid, T_mid[None, :]))
    n2 = model.n_states
    return lambda k: (A_all[:, k * n2:(k + 1) * n2], b_all[:, k])


def _hub_frame(model: ArmModel, x: NDArray) -> NDArray:
    """:func:`~.linear_step._terminal` of every column of x (n_states, n)."""
    if model.rigid_base:
        return x
    n = model.n_dof
    z = x.copy()
    th, thd = x[model.i_theta], x[n + model.i_theta]
    c, s = np.cos(th), np.sin(th)
    r = c * x[0] + s * x[1]
    q = -s * x[0] + c * x[1]
    rd = c * x[n] + s * x[n + 1]
    qd = -s * x[n] + c * x[n + 1]
    z[0], z[1] = r, q
    z[n], z[n + 1] = rd + thd * q, qd - thd * r
    return z


def tightest(step_rows: dict, path_rows: tuple[NDArray, NDArray, NDArray], values: list[NDArray],
             sampled: _Sampled, *, relax: int | None = None) -> float:
    """The smallest relaxation delta (relative to each bound's magnitude) with which the linearised problem
    has a torque: exact end conditions, rest within LP_REST um, the torque bounds, and every constraint's
    rows within [lo - delta scale, hi + delta scale] (only constraint ``relax``'s when given, the others as
    they are). inf: none even so.

    ``step_rows``: "Ae", "be" (exact rows, Ae d = be), "Qr", "qr" (rest rows, |Qr d + qr| <= LP_REST),
    "L", "lb", "ub" (torque rows, lb <= L d <= ub); ``path_rows`` and ``values`` as :meth:`_Sampled.rows` gives.
    """
    G, lo, hi = path_rows
    P = G.shape[1] if G.size else step_rows["Ae"].shape[1]
    counts = [vv.size for vv in values]
    scale = np.concatenate([np.full(k, b[2]) for k, b in zip(counts, sampled.bounds)]) if counts else np.zeros(0)
    which = np.concatenate([np.full(k, j) for j, k in enumerate(counts)]) if counts else np.zeros(0, int)
    coef = np.ones_like(scale) if relax is None else (which == relax).astype(float)
    A_ub, b_ub = [], []

    def add(rows: NDArray, rhs: NDArray, delta: NDArray) -> None:
        ok = np.isfinite(rhs)
        if np.any(ok):
            A = np.hstack([rows[ok], -delta[ok, None]])
            n = np.maximum(np.abs(A).max(axis=1), 1e-300)         # each row scaled to a largest entry of 1
            A_ub.append(A / n[:, None])
            b_ub.append(rhs[ok] / n)

    Gs = G / scale[:, None] if G.size else G
    add(Gs, hi / scale, coef)
    add(-Gs, -lo / scale, coef)
    L, lb, ub = step_rows["L"], step_rows["lb"], step_rows["ub"]
    if L.shape[0]:
        n = np.maximum(1.0, np.abs(np.r_[lb, ub]).max())
        add(L / n, ub / n, np.zeros(L.shape[0]))
        add(-L / n, -lb / n, np.zeros(L.shape[0]))
    Q, q = step_rows["Qr"], step_rows["qr"]
    add(Q, LP_REST - q, np.zeros(Q.shape[0]))
    add(-Q, LP_REST + q, np.zeros(Q.shape[0]))
    ne = np.maximum(np.abs(step_rows["Ae"]).max(axis=1), 1e-300)
    A_eq = np.hstack([step_rows["Ae"] / ne[:, None], np.zeros((step_rows["Ae"].shape[0], 1))])
    cost = np.zeros(P + 1)
    cost[-1] = 1.0
    import scipy.optimize

    res = scipy.optimize.linprog(cost, A_ub=np.vstack(A_ub), b_ub=np.concatenate(b_ub), A_eq=A_eq,
                                 b_eq=step_rows["be"] / ne, bounds=[(None, None)] * P + [(0.0, None)],
                                 method="highs-ds")
    return float(res.x[-1]) if res.status == 0 else math.inf
