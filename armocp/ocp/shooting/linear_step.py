"""Single shooting's linear step: the linearised model's sensitivities, the torque grid and its maps, the
objective and bound rows, and the least-squares / QP step (:class:`_Step`) that :mod:`.single` iterates.

Also the question this step answers on its own, without a simulation: :func:`linear_feasible` (is there a
torque of the grid's pieces within the bounds that brings the linearised arm to rest?), which the minimum-time
bisection and collocation's second opinion on an infeasibility ask.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import casadi as ca
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..._quiet import captured_output
from ...model import ArmModel
from ..problem import RestToRest, SingleShooting, _torque_scale

__all__ = ["default_intervals", "torque_knots", "linear_feasible"]

#: weight of the squared residual tip amplitude (per um^2) against the O(1) manoeuvre objective
VIBRATION_WEIGHT = 1e10


def default_intervals(model: ArmModel) -> int:
    """Torque pieces by default: 60, or three per terminal condition (2 n_dof + 2) if more.

    Parameters
    ----------
    model : ArmModel
        The design model.

    Returns
    -------
    int
    """
    return max(60, 3 * (2 * model.n_dof + 2))


def torque_knots(duration: float, intervals: int) -> NDArray:
    """Knots of the torque grid [s]: ``intervals`` pieces whose lengths vary by +-25 % around the mean.

    On a uniform grid a piecewise polynomial has no content at omega h = 2 pi m: a mode at such a
    frequency cannot be reached by the torque (measured: mode 3 of the paper's arm, 106 rad/s, with
    42 pieces over 5 s needs a torque 30 times larger). Lengths that vary along the grid (by the
    golden-ratio sequence, deterministic) leave no frequency unreachable.

    Parameters
    ----------
    duration : float
        Length of the manoeuvre [s].
    intervals : int
        Number of pieces.

    Returns
    -------
    ndarray, shape (intervals + 1,)
        Knot times [s] from 0 to ``duration``.
    """
    k = np.arange(intervals)
    h = 1.0 + 0.25 * np.sin(2 * math.pi * ((k * 0.6180339887498949) % 1.0))
    return np.r_[0.0, np.cumsum(h)] * (duration / h.sum())


def _terminal(model: ArmModel, x: NDArray) -> NDArray:
    """The state at t_f in the hub-fixed frame of the linear model: (r, s, theta, q, rates)."""
    n = model.n_dof
    g, gd = x[:n].copy(), x[n:].copy()
    if not model.rigid_base:
        th, thd = g[model.i_theta], gd[model.i_theta]
        c, s = math.cos(th), math.sin(th)
        R = np.array([[c, -s], [s, c]])
        rs = R.T @ g[:2]
        g[:2] = rs
        gd[:2] = R.T @ gd[:2] - thd * np.array([-rs[1], rs[0]])
    return np.r_[g, gd]


class _Linear:
    """The linearised free-hub model at rest in the hub-fixed frame (cached on the model)."""

    def __init__(self, model: ArmModel) -> None:
        from ...linear import state_matrices

        self.A, self.B = state_matrices(model, 0.0, hub="free")
        M, _, K = model.linear_matrices()
        n = model.n_dof
        self.n = n
        self.i_phi = model.i_theta
        # the flexible modes of the free hub at rest (mass-normalised), each weighted by its tip deflection:
        # row pairs Qr with |Qr z| = the residual tip amplitudes [um] of the modes, root-sum-square
        lam, Phi = scipy.linalg.eigh(K, M)
        flexible = lam > 1e-9 * lam.max()
        w = np.sqrt(lam[flexible])
        Phi = Phi[:, flexible]
        tip = model.params.length * (model.tip_values @ Phi[model.i_q]) / 1e-6    # um per unit modal coordinate
        rows = Phi.T @ M
        self.Qr = np.vstack([np.hstack([tip[:, None] * rows, np.zeros_like(rows)]),
                             np.hstack([np.zeros_like(rows), (tip / w)[:, None] * rows])])
        self.frequencies = w


def _linear(model: ArmModel) -> _Linear:
    return model.cached("ocp.single_shooting.linear", lambda: _Linear(model))


def _sensitivity(lin: _Linear, h: NDArray) -> NDArray:
    """S (2 n + 2, P): terminal (z, T, T') per unit jerk on each interval, exact for the linear model."""
    return _propagate(lambda k: (lin.A, lin.B[:, 0]), h, terminal=np.eye(2 * lin.n + 2), constant=True)


def _propagate(system: Callable[[int], tuple[NDArray, NDArray]], h: NDArray, *, terminal: NDArray,
               constant: bool = False) -> NDArray:
    """S (2 n + 2, P): ``terminal`` times the change of (x, T, T') at t_f per unit jerk on each interval.

    ``system(k)`` is (A, b) of x' = A x + b T held on interval k; T' = dT/dt and the jerk drives T'.
    Each interval by exact discretisation (a matrix exponential), from the last one back; with
    ``constant`` (the same system on every interval) an interval as long as the one after it takes
    that one's exponential (the same matrix: on a uniform grid one exponential in all).
    """
    P = h.size
    nz = terminal.shape[1]
    n2 = nz - 2
    S = np.empty((terminal.shape[0], P))
    prop = terminal                      # the propagation from the end of interval k to t_f
    E = None
    for k in range(P - 1, -1, -1):
        if E is None or not constant or h[k] != h[k + 1]:
            A_k, b_k = system(k)
            A = np.zeros((nz + 1, nz + 1))
            A[:n2, :n2] = A_k
            A[:n2, n2] = b_k
            A[n2, n2 + 1] = 1.0                  # T' = dT/dt
            A[n2 + 1, nz] = 1.0                  # jerk drives T'
            E = scipy.linalg.expm(A * h[k])
        S[:, k] = prop @ E[:nz, nz]
        prop = prop @ E[:nz, :nz]
    return S


def _torque_maps(h: NDArray) -> tuple[NDArray, NDArray]:
    """T and T' at the knots as linear maps of the jerks (T(0) = T'(0) = 0), shapes (P + 1, P)."""
    P = h.size
    Lt, Ld = np.zeros((P + 1, P)), np.zeros((P + 1, P))
    for k in range(P):
        Ld[k + 1] = Ld[k]
        Ld[k + 1, k] += h[k]
        Lt[k + 1] = Lt[k] + Ld[k] * h[k]
        Lt[k + 1, k] += 0.5 * h[k] ** 2
    return Lt, Ld


def _objective(problem: RestToRest, h: NDArray, *, Lt: NDArray, Ld: NDArray, u_n: float) -> NDArray:
    """H (P, P) with J = 1/2 v^T H v, v = u / u_n: the collocation method's normalised objective."""
    w = problem.objective
    T_n = _torque_scale(problem.model, problem.angle, problem.duration)
    dT_n = T_n / problem.duration * 2 * math.pi
    P = h.size
    H = np.zeros((P, P))
    if w.get("jerk", 0.0):
        H += 2 * w["jerk"] * np.diag(h)
    xg, wg = np.polynomial.legendre.leggauss(3)
    for k in range(P):
        jk = np.zeros(P)
        jk[k] = 1.0
        for sq, wq in zip(0.5 * (xg + 1.0) * h[k], 0.5 * h[k] * wg):
            if w.get("effort", 0.0):
                row = (Lt[k] + Ld[k] * sq + 0.5 * jk * sq * sq) * u_n / T_n
                H += 2 * w["effort"] * wq * np.outer(row, row)
            if w.get("rate", 0.0):
                row = (Ld[k] + jk * sq) * u_n / dT_n
                H += 2 * w["rate"] * wq * np.outer(row, row)
    return H


def _bound_rows(problem: RestToRest, h: NDArray, *, Lt: NDArray, Ld: NDArray, u_n: float) -> tuple[NDArray, NDArray]:
    """Rows L and limits l (|L v| <= l) of the torque and rate bounds, whole intervals included."""
    P = Lt.shape[1]
    rows, lim = [], []
    if math.isfinite(problem.torque_bound):
        # T is quadratic on each interval: |T| <= max(|T_k|, |T_k+1|) + |u| h^2 / 8 (as in collocation)
        for k in range(P):
            dev = np.zeros(P)
            dev[k] = h[k] ** 2 / 8
            for end in (Lt[k], Lt[k + 1]):
                for sgn in (1.0, -1.0):
                    rows.append((end + sgn * dev) * u_n)
                    lim.append(problem.torque_bound)
    if math.isfinite(problem.rate_bound):
        for k in range(1, P):
            rows.append(Ld[k] * u_n)
            lim.append(problem.rate_bound)
    if not rows:
        return np.zeros((0, P)), np.zeros(0)
    return np.array(rows), np.array(lim)


def _psd_sqrt(A: NDArray) -> NDArray:
    """R with R' R = A for a symmetric positive semidefinite A (negative round-off clipped)."""
    lam, V = np.linalg.eigh(0.5 * (A + A.T))
    return (V * np.sqrt(np.clip(lam, 0.0, None))).T


@dataclasses.dataclass(frozen=True)
class _Step:
    """The quadratic programme of one step d from the jerks v (per unit u_n) with the terminal residual r:

        min 1/2 |Hr (v + d)|^2 + weight/2 |Qr (r + S d)|^2  s.t.  the ``exact`` rows of r + S d = 0,
                                                                  |L (v + d)| <= lim,

    with Hr' Hr = H (the manoeuvre's objective) and Qr' Qr = Q (the weighted residual tip amplitudes). The
    sensitivities S change from step to step (Broyden, relinearisation), so they are an argument of
    :meth:`solve`; the rest is fixed for a solve.

    Attributes
    ----------
    Hr : ndarray, shape (P, P)
        Square root of the objective's Hessian.
    Qr : ndarray, shape (n_q, n_z)
        Weighted rows of the residual tip amplitudes [um] over the first n_z rows of r.
    exact : ndarray of int
        Rows of r + S d that must vanish (the rigid-body conditions, T and T' at the end).
    L : ndarray, shape (n_bounds, P)
        Bound rows, |L (v + d)| <= lim (none: shape (0, P)).
    lim : ndarray, shape (n_bounds,)
        Their limits.
    weight : float
        Weight of the residual term.
    """

    Hr: NDArray
    Qr: NDArray
    exact: NDArray
    L: NDArray
    lim: NDArray
    weight: float = 1.0

    def solve(self, v: NDArray, r: NDArray, *, S: NDArray) -> tuple[NDArray, str]:
        """The step d and "" (or the QP's failure), solved as a least-squares problem (QR), whose conditioning
        is that of the square root of the normal equations'."""
        Hr, Qr, L, lim = self.Hr, self.Qr, self.L, self.lim
        nz = Qr.shape[1]
        Ae, be = S[self.exact], -r[self.exact]
        d_p = np.linalg.lstsq(Ae, be, rcond=None)[0]
        Z = scipy.linalg.null_space(Ae)
        sw = math.sqrt(self.weight)
        A = np.vstack([Hr @ Z, sw * Qr @ S[:nz] @ Z])
        b = np.r_[-Hr @ (v + d_p), -sw * Qr @ (r[:nz] + S[:nz] @ d_p)]
        y = np.linalg.lstsq(A, b, rcond=1e-14)[0]
        if L.shape[0] == 0:
            return d_p + Z @ y, ""
        base = L @ (v + d_p)
        if np.all(np.abs(base + L @ (Z @ y)) <= lim * (1 + 1e-9)):
            return d_p + Z @ y, ""            # the bounds are not active
        # with bounds: the QP in whitened coordinates w = Sigma V' y, whose Hessian is the identity (A = U Sigma V'):
        # the conditioning moves into the bound rows, which an active-set method takes well
        U, sig, Vt = np.linalg.svd(A, full_matrices=False)
        keep = sig > 1e-12 * sig[0]
        U, sig, Vt = U[:, keep], sig[keep], Vt[keep]
        M = (L @ Z) @ (Vt.T / sig)
        qp = {"h": ca.Sparsity.dense(sig.size, sig.size), "a": ca.Sparsity.dense(*M.shape)}
        with captured_output():              # qpOASES prints its banner to stdout
            solver = ca.conic("shooting_qp", "qpoases", qp, {"printLevel": "none", "error_on_fail": False,
                                                             "nWSR": 20000})
            sol = solver(h=np.eye(sig.size), g=-(U.T @ b), a=M, lba=-lim - base, uba=lim - base)
        ok = solver.stats().get("success", False)
        w = np.array(sol["x"]).ravel()
        return d_p + Z @ (Vt.T @ (w / sig)), "" if ok else str(solver.stats().get("return_status", "QP failed"))

    def objective(self, v: NDArray, r: NDArray) -> float:
        """1/2 |Hr v|^2 + 1/2 |Qr r|^2 over the weighted rows of r: what :meth:`solve` minimises, at v itself."""
        return 0.5 * float(np.sum((self.Hr @ v) ** 2)) + 0.5 * float(np.sum((self.Qr @ r[:self.Qr.shape[1]]) ** 2))


def _trajectory_sensitivity(model: ArmModel, h: NDArray, *, x_mid: NDArray, T_mid: NDArray, x_end: NDArray
                            ) -> NDArray:
    """S (2 n + 2, P): terminal (z, T, T') per unit jerk on each interval, linearised along a trajectory.

    The model's exact Jacobian (A, b) at the state and torque in the middle of each interval, held over
    the interval, propagates a jerk on it to t_f; the terminal map to the hub-fixed frame
    (:func:`_terminal`) is linearised at ``x_end`` by central differences.
    What the Newton iterations fall back on when the linearisation at rest stops predicting the
    manoeuvre (a large rotation, an anisotropic base).

    Parameters
    ----------
    model : ArmModel
        The design model.
    h : ndarray, shape (P,)
        The interval lengths [s].
    x_mid : ndarray, shape (n_states, P)
        The state in the middle of each interval.
    T_mid : ndarray, shape (P,)
        The torque there [N m].
    x_end : ndarray, shape (n_states,)
        The state at t_f.

    Returns
    -------
    ndarray, shape (2 n + 2, P)
    """
    def build() -> ca.Function:
        x, T = ca.MX.sym("x", model.n_states), ca.MX.sym("T")
        ode = model.ode(x, T)
        return ca.Function("ode_jacobian", [x, T], [ca.jacobian(ode, x), ca.jacobian(ode, T)])
    jac = model.cached("ocp.single_shooting.ode_jacobian", build)
    P = h.size
    A_all, b_all = (np.array(v) for v in jac.map(P)(x_mid, T_mid[None, :]))
    n2 = model.n_states
    steps = 1e-7 * np.maximum(1.0, np.abs(x_end))
    Jz = np.column_stack([(_terminal(model, x_end + e) - _terminal(model, x_end - e)) / (2 * e[i])
                          for i, e in enumerate(np.diag(steps))])
    return _propagate(lambda k: (A_all[:, k * n2:(k + 1) * n2], b_all[:, k]), h,
                      terminal=scipy.linalg.block_diag(Jz, np.eye(2)))


def linear_feasible(problem: RestToRest, method: SingleShooting | None = None, *, amplitude: float = 1e-9) -> bool:
    """Whether the linearised model has a torque of the method's pieces within the bounds that ends at rest.

    The question :func:`armocp.ocp.minimum_time` bisects on: it costs matrix exponentials and one
    QP, no simulation.

    Parameters
    ----------
    problem : RestToRest
        A fixed-time problem with bounds.
    method : SingleShooting, optional
        The torque grid.
    amplitude : float
        Residual tip amplitude [m] (root-sum-square over the modes) that counts as at rest.

    Returns
    -------
    bool
    """
    method = method or SingleShooting()
    model, tf = problem.model, problem.duration
    P = method.intervals or default_intervals(model)
    knots = torque_knots(tf, P)
    h = np.diff(knots)
    T_n = _torque_scale(model, problem.angle, tf)
    u_n = T_n / tf**2 * (2 * math.pi) ** 2
    Lt, Ld = _torque_maps(h)
    L, lim = _bound_rows(problem, h, Lt=Lt, Ld=Ld, u_n=u_n)
    lin = _linear(model)
    S = _sensitivity(lin, h) * u_n
    nz = 2 * model.n_dof
    r = np.zeros(nz + 2)
    r[model.i_theta] = -problem.angle
    exact = np.array([lin.i_phi, lin.n + lin.i_phi, nz, nz + 1])
    step = _Step(Hr=_psd_sqrt(_objective(problem, h, Lt=Lt, Ld=Ld, u_n=u_n)), Qr=math.sqrt(VIBRATION_WEIGHT) * lin.Qr,
                 exact=exact, L=L, lim=lim)
    d, error = step.solve(np.zeros(P), r, S=S)
    left = r + S @ d
    return not error and float(np.linalg.norm(lin.Qr @ left[:nz])) * 1e-6 <= amplitude
