"""One step of single shooting: the linearised model's sensitivities, the torque grid's maps, the objective and
the least-squares / QP step (:func:`_step`) that :mod:`armocp.ocp.single_shooting` iterates."""

from __future__ import annotations

import math
from collections.abc import Callable

import casadi as ca
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .._quiet import captured_output
from ..model import ArmModel
from .problem import RestToRest, _torque_scale


class _Linear:
    """The linearised free-hub model at rest in the hub-fixed frame (cached on the model)."""

    def __init__(self, model: ArmModel) -> None:
        from ..linear import linearize

        sys = linearize(model, 0.0, hub="free")
        self.A, self.B = np.asarray(sys.A), np.asarray(sys.B)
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
    return _propagate(lambda k: (lin.A, lin.B[:, 0]), h, np.eye(2 * lin.n + 2))


def _propagate(system: Callable[[int], tuple[NDArray, NDArray]], h: NDArray, terminal: NDArray) -> NDArray:
    """S (2 n + 2, P): ``terminal`` times the change of (x, T, T') at t_f per unit jerk on each interval.

    ``system(k)`` is (A, b) of x' = A x + b T held on interval k; T' = dT/dt and the jerk drives T'.
    Each interval by exact discretisation (a matrix exponential), from the last one back.
    """
    P = h.size
    nz = terminal.shape[1]
    n2 = nz - 2
    S = np.empty((terminal.shape[0], P))
    prop = terminal                      # the propagation from the end of interval k to t_f
    for k in range(P - 1, -1, -1):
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


def _objective(problem: RestToRest, h: NDArray, Lt: NDArray, Ld: NDArray, u_n: float) -> NDArray:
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


def _bound_rows(problem: RestToRest, Lt: NDArray, Ld: NDArray, h: NDArray, u_n: float) -> tuple[NDArray, NDArray]:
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


def _step(Hr: NDArray, v: NDArray, S: NDArray, r: NDArray, Qr: NDArray, exact: NDArray,
          L: NDArray, lim: NDArray, weight: float) -> tuple[NDArray, str]:
    """The step d of  min 1/2 |Hr (v + d)|^2 + weight/2 |Qr (r + S d)|^2  s.t. the exact rows of r + S d = 0
    and |L (v + d)| <= lim, with Hr' Hr = H and Qr' Qr = Q: solved as a least-squares problem (QR), whose
    conditioning is that of the square root of the normal equations'."""
    nz = Qr.shape[1]
    Ae, be = S[exact], -r[exact]
    d_p = np.linalg.lstsq(Ae, be, rcond=None)[0]
    Z = scipy.linalg.null_space(Ae)
    sw = math.sqrt(weight)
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
        solver = ca.conic("shooting_qp", "qpoases", qp, {"printLevel": "none", "error_on_fail": False, "nWSR": 20000})
        sol = solver(h=np.eye(sig.size), g=-(U.T @ b), a=M, lba=-lim - base, uba=lim - base)
    ok = solver.stats().get("success", False)
    w = np.array(sol["x"]).ravel()
    return d_p + Z @ (Vt.T @ (w / sig)), "" if ok else str(solver.stats().get("return_status", "QP failed"))


def _objective_value(Hr: NDArray, v: NDArray, Qr: NDArray, r: NDArray) -> float:
    """1/2 |Hr v|^2 + 1/2 |Qr r|^2 over the weighted rows of r: what :func:`_step` minimises, at v itself."""
    return 0.5 * float(np.sum((Hr @ v) ** 2)) + 0.5 * float(np.sum((Qr @ r[:Qr.shape[1]]) ** 2))


def _trajectory_sensitivity(model: ArmModel, x_mid: NDArray, T_mid: NDArray, x_end: NDArray, h: NDArray) -> NDArray:
    """S (2 n + 2, P): terminal (z, T, T') per unit jerk on each interval, linearised along a trajectory.

    The model's exact Jacobian (A, b) at the state and torque in the middle of each interval, held over
    the interval, propagates a jerk on it to t_f; the terminal map to the hub-fixed frame
    (:func:`armocp.ocp.single_shooting._terminal`) is linearised at ``x_end`` by central differences.
    What the Newton iterations fall back on when the linearisation at rest stops predicting the
    manoeuvre (a large rotation, an anisotropic base).

    Parameters
    ----------
    model : ArmModel
        The design model.
    x_mid : ndarray, shape (n_states, P)
        The state in the middle of each interval.
    T_mid : ndarray, shape (P,)
        The torque there [N m].
    x_end : ndarray, shape (n_states,)
        The state at t_f.
    h : ndarray, shape (P,)
        The interval lengths [s].

    Returns
    -------
    ndarray, shape (2 n + 2, P)
    """
    from .single_shooting import _terminal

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
    return _propagate(lambda k: (A_all[:, k * n2:(k + 1) * n2], b_all[:, k]), h, scipy.linalg.block_diag(Jz, np.eye(2)))
