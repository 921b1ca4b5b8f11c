"""Single shooting's linear step: the linearised model's sensitivities, the torque grid and its maps, the
objective and bound rows, and the least-squares / QP step (:class:`_Step`) that :mod:`.single` iterates (by
the worst case over robust models, a minimax of their energies: :func:`_minimax`).

Also the question this step answers on its own, without a simulation: :func:`linear_feasible` (is there a
torque of the grid's pieces within the bounds that brings the linearised arm to rest?), which the minimum-time
bisection and collocation's second opinion on an infeasibility ask.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..._quiet import captured_output
from ...model import ArmModel
from ..problem import RestToRest, SingleShooting, _torque_scale

__all__ = ["default_intervals", "torque_knots", "linear_feasible", "jerk_unit"]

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
    """The linearised free-hub model at rest in the hub-fixed frame (cached on the model); with ``matrices`` =
    (M, D, K), the arm of ``model``'s coordinates and input with these linear matrices instead of its own (the
    worst case's models between two listed ones, :func:`_between`)."""

    def __init__(self, model: ArmModel, matrices: tuple[NDArray, NDArray, NDArray] | None = None) -> None:
        from ...linear import state_matrices

        n = model.n_dof
        if matrices is None:
            self.A, self.B = state_matrices(model, 0.0, hub="free")
            M, _, K = model.linear_matrices()
        else:
            M, D, K = matrices
            bq = np.asarray(model.input_matrix, dtype=float).ravel()
            Minv_K, Minv_D, Minv_b = np.split(np.linalg.solve(M, np.column_stack([K, D, bq])), [n, 2 * n], axis=1)
            self.A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_D]])
            self.B = np.r_[np.zeros(n), Minv_b.ravel()][:, None]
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
        # the same row pairs with 1/2 |Er z|^2 = the modes' energy, 1/2 (w^2 eta^2 + eta'^2) [J] (eta = Phi' M g)
        self.Er = np.vstack([np.hstack([w[:, None] * rows, np.zeros_like(rows)]),
                             np.hstack([np.zeros_like(rows), rows])])
        self.frequencies = w


def _linear(model: ArmModel) -> _Linear:
    return model.cached("ocp.single_shooting.linear", lambda: _Linear(model))


def _sensitivity(lin: _Linear, h: NDArray, *, spectral: bool = False) -> NDArray:
    """S (2 n + 2, P): terminal (z, T, T') per unit jerk on each interval, exact for the linear model.

    By a matrix exponential per piece (:func:`_propagate`), or with ``spectral`` by the linear model's spectral
    decomposition where it holds (:func:`_spectral_sensitivity`: no exponential per piece; the same S to 1e-13 of
    its largest entry, measured on the paper's arm on 1-7 modes, but not to the last bit, and single shooting's
    Newton iterations at the verification's floor take another path on it: the range design, which builds S at
    every point of its search grid, takes it; single shooting keeps the exponentials).
    """
    if spectral:
        S = _spectral_sensitivity(lin.A, lin.B[:, 0], h)
        if S is not None:
            return S
    return _propagate(lambda k: (lin.A, lin.B[:, 0]), h, terminal=np.eye(2 * lin.n + 2), constant=True)


#: the spectral route of :func:`_sensitivity` is taken where its basis's condition number is below this and the
#: decomposition reproduces A to SPECTRAL_RESIDUAL of its largest entry (else a matrix exponential per piece)
SPECTRAL_CONDITION, SPECTRAL_RESIDUAL = 1e8, 1e-12


def _phi3(z: NDArray) -> NDArray:
    """phi_3(z) = sum_j z^j / (j + 3)! = (e^z - 1 - z - z^2 / 2) / z^3, elementwise (complex), by its series where
    |z| < 1 (the closed form cancels there) and by the closed form elsewhere."""
    z = np.asarray(z, dtype=complex)
    out = np.empty_like(z)
    small = np.abs(z) < 1.0
    zs = z[small]
    term = np.full(zs.shape, 1.0 / 6.0, dtype=complex)
    acc = term.copy()
    for j in range(1, 22):                    # |z|^21 / 24! < 2e-24: the series to rounding
        term = term * zs / (j + 3)
        acc += term
    out[small] = acc
    zl = z[~small]
    out[~small] = (np.exp(zl) - 1.0 - zl - 0.5 * zl * zl) / zl**3
    return out


def _spectral_sensitivity(A: NDArray, b: NDArray, h: NDArray) -> NDArray | None:
    """:func:`_sensitivity` of x' = A x + b T by the spectral decomposition of A, or None where it does not hold.

    The unit jerk on piece k (from t_k to t_(k+1)) gives the torque T(s) = ((s - t_k)_+)^2 / 2 - ((s - t_(k+1))_+)^2 / 2,
    so x(t_f) = F(t_f - t_k) - F(t_f - t_(k+1)) with F(tau) = tau^3 phi_3(A tau) b, and T, T' at t_f follow in closed
    form. A = W diag(A_0, Lambda) W^-1: A_0 on the null space of A^2 (the free hub's rigid rotation, a nilpotent
    block, where phi_3(A_0 tau) = I / 6 + A_0 tau / 24 exactly) and the eigenvalues Lambda of the flexible modes
    (diagonalisable). None (the caller takes a matrix exponential per piece) where the nilpotent block is not one
    (A_0^2 != 0), the flexible part is not diagonalisable, or the basis is ill-conditioned (SPECTRAL_CONDITION,
    SPECTRAL_RESIDUAL). Cost O(n^3) once and O(n^2 P) for the pieces.
    """
    A = np.asarray(A, dtype=float)
    n2 = A.shape[0]
    scale = float(np.abs(A).max())
    if not np.all(np.isfinite(A)) or scale == 0.0:
        return None
    lam, V = np.linalg.eig(A)
    big = float(np.abs(lam).max())
    flexible = np.abs(lam) > 1e-5 * big
    r = n2 - int(np.count_nonzero(flexible))
    if r:
        _, sv, Vt = np.linalg.svd(A @ A)
        V0 = Vt[n2 - r:].T.astype(complex)     # the null space of A^2 (its r smallest singular values)
        if sv[n2 - r] > 1e-9 * sv[0]:
            return None
    else:
        V0 = np.zeros((n2, 0), dtype=complex)
    W = np.hstack([V0, V[:, flexible]])
    if np.linalg.cond(W) > SPECTRAL_CONDITION:
        return None
    Winv = np.linalg.inv(W)
    Bd = Winv @ A @ W                          # block diagonal: (A_0, Lambda)
    A0 = Bd[:r, :r]
    expected = np.zeros_like(Bd)
    expected[:r, :r] = A0
    expected[r:, r:] = np.diag(lam[flexible])
    if (np.abs(W @ expected @ Winv - A).max() > SPECTRAL_RESIDUAL * scale * max(1.0, np.linalg.cond(W))
            or (r and np.abs(A0 @ A0).max() > SPECTRAL_RESIDUAL * scale**2)):
        return None
    beta = Winv @ np.asarray(b, dtype=float)
    tau = np.r_[np.cumsum(h[::-1])[::-1], 0.0]          # t_f - t_k at the knots k = 0 .. P
    Y = np.empty((n2, tau.size), dtype=complex)
    if r:
        Y[:r] = (beta[:r, None] / 6.0 + (A0 @ beta[:r])[:, None] * (tau / 24.0)) * tau**3
    Y[r:] = beta[r:, None] * (tau**3 * _phi3(np.outer(lam[flexible], tau)))
    F = W @ Y
    if np.abs(F.imag).max() > 1e-9 * max(np.abs(F.real).max(), 1e-300):
        return None
    F = F.real
    S = np.empty((n2 + 2, h.size))
    S[:n2] = F[:, :-1] - F[:, 1:]
    S[n2] = 0.5 * (tau[:-1] ** 2 - tau[1:] ** 2)
    S[n2 + 1] = h
    return S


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
    S = np.empty((terminal.shape[0], P))
    prop = terminal                      # the propagation from the end of interval k to t_f
    E = None
    for k in range(P - 1, -1, -1):
        if E is None or not constant or h[k] != h[k + 1]:
            E = scipy.linalg.expm(_augmented(*system(k)) * h[k])
        S[:, k] = prop @ E[:nz, nz]
        prop = prop @ E[:nz, :nz]
    return S


def _augmented(A_k: NDArray, b_k: NDArray) -> NDArray:
    """The generator of (x, T, T', jerk) with x' = A x + b T, T' = dT/dt, the jerk driving T' (and constant)."""
    n2 = A_k.shape[0]
    nz = n2 + 2
    A = np.zeros((nz + 1, nz + 1))
    A[:n2, :n2] = A_k
    A[:n2, n2] = b_k
    A[n2, n2 + 1] = 1.0                  # T' = dT/dt
    A[n2 + 1, nz] = 1.0                  # jerk drives T'
    return A


def _free_response(lin: _Linear, a0: NDArray, duration: float) -> NDArray:
    """The linear model's (z, T, T') at t = duration from a0 = (z(0), T(0), T'(0)) with no jerk."""
    return scipy.linalg.expm(_augmented(lin.A, lin.B[:, 0]) * duration)[:-1, :-1] @ a0


class _SampleSensitivity:
    """(x, T, T') at the points of a uniform time grid as affine maps of the jerks, exact for a linear system.

    ``system(k)`` is (A, b) held on torque piece k (as in :func:`_propagate`); the state at t = 0 is ``a0``.
    :meth:`at` gives, for grid points i, the matrix [a_free(t_i) | d a(t_i) / d u_k] (column 0 the response to
    a0 and no jerk, then one column per unit jerk on each piece). Exact discretisation: the state at each knot by
    a forward pass (one exponential per piece), a grid point by the exponential of its offset in its piece
    (the first grid point of each piece by its own exponential, the next ones by powers of the grid step's:
    with a constant system, two exponentials per piece and one for the step).
    """

    def __init__(self, system: Callable[[int], tuple[NDArray, NDArray]], knots: NDArray, grid: NDArray, a0: NDArray,
                 *, constant: bool = False) -> None:
        self.system, self.knots, self.grid, self.constant = system, knots, grid, constant
        h = np.diff(knots)
        P = h.size
        na = a0.size
        self.na, self.P = na, P
        self.dt = float(grid[1] - grid[0])
        self.K = np.zeros((P + 1, na, P + 1))               # [free | per unit jerk] at each knot
        self.K[0, :, 0] = a0
        self._gen: dict[int, NDArray] = {}
        for k in range(P):
            E = scipy.linalg.expm(self._generator(k) * h[k])
            self.K[k + 1] = E[:na, :na] @ self.K[k]
            self.K[k + 1, :, 1 + k] += E[:na, na]
        self.piece = np.clip(np.searchsorted(knots, grid, side="right") - 1, 0, P - 1)
        self.first = np.searchsorted(grid, knots[:-1] - 1e-12 * self.dt, side="left")   # first grid point of each piece
        self._start: dict[int, NDArray] = {}
        self._powers: dict[int, list[NDArray]] = {}

    def _generator(self, k: int) -> NDArray:
        key = 0 if self.constant else k
        if key not in self._gen:
            self._gen[key] = _augmented(*self.system(k))
        return self._gen[key]

    def _offset(self, k: int, j: int) -> NDArray:
        """exp(generator_k (t_(first_k + j) - t_k))."""
        if k not in self._start:
            tau0 = max(0.0, float(self.grid[self.first[k]] - self.knots[k]))
            self._start[k] = scipy.linalg.expm(self._generator(k) * tau0)
        key = 0 if self.constant else k
        powers = self._powers.setdefault(key, [np.eye(self.na + 1)])
        while len(powers) <= j:
            if len(powers) == 1:
                powers.append(scipy.linalg.expm(self._generator(k) * self.dt))
            else:
                powers.append(powers[-1] @ powers[1])
        return powers[j] @ self._start[k]

    def at(self, indices: NDArray) -> NDArray:
        """shape (n, n_a, P + 1): [free | per unit jerk] at the grid points ``indices``."""
        out = np.empty((len(indices), self.na, self.P + 1))
        na = self.na
        for row, i in enumerate(indices):
            k = int(self.piece[i])
            E = self._offset(k, int(i - self.first[k]))
            out[row] = E[:na, :na] @ self.K[k]
            out[row, :, 1 + k] += E[:na, na]
        return out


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


def _objective(problem: RestToRest, h: NDArray, *, Lt: NDArray, Ld: NDArray, u_n: float) -> tuple[NDArray, NDArray]:
    """Rows R (n_rows, P) and offsets c with J = 1/2 |R v + c|^2, v = u / u_n: the collocation method's normalised
    objective (effort and rate by 3-point Gauss quadrature on each piece, exact; the torque starting at
    ``problem.initial_torque``, whence c)."""
    w = problem.objective
    T_n = _torque_scale(problem.model, problem.rotation, problem.duration)
    dT_n = T_n / problem.duration * 2 * math.pi
    T0, dT0 = problem.initial_torque
    P = h.size
    t0 = np.r_[0.0, np.cumsum(h)][:-1]
    rows, offsets = [], []
    if w.get("jerk", 0.0):
        rows.append(np.diag(np.sqrt(2 * w["jerk"] * h)))
        offsets.append(np.zeros(P))
    xg, wg = np.polynomial.legendre.leggauss(3)
    for name, scale in (("effort", T_n), ("rate", dT_n)):
        if not w.get(name, 0.0):
            continue
        R, c = np.zeros((3 * P, P)), np.zeros(3 * P)
        for k in range(P):
            for q, (sq, wq) in enumerate(zip(0.5 * (xg + 1.0) * h[k], 0.5 * h[k] * wg)):
                f = math.sqrt(2 * w[name] * wq) / scale
                if name == "effort":
                    R[3 * k + q] = f * (Lt[k] + Ld[k] * sq) * u_n
                    R[3 * k + q, k] += f * 0.5 * sq * sq * u_n
                    c[3 * k + q] = f * (T0 + dT0 * (t0[k] + sq))
                else:
                    R[3 * k + q] = f * Ld[k] * u_n
                    R[3 * k + q, k] += f * sq * u_n
                    c[3 * k + q] = f * dT0
        rows.append(R)
        offsets.append(c)
    if not rows:
        return np.zeros((0, P)), np.zeros(0)
    return np.vstack(rows), np.concatenate(offsets)


def _bound_rows(problem: RestToRest, h: NDArray, *, Lt: NDArray, Ld: NDArray, u_n: float
                ) -> tuple[NDArray, NDArray, NDArray]:
    """Rows L and limits (lower <= L v <= upper) of the torque and rate bounds, whole intervals included (the
    torque starting at ``problem.initial_torque``)."""
    P = Lt.shape[1]
    T0, dT0 = problem.initial_torque
    t = np.r_[0.0, np.cumsum(h)]
    rows, off, lim = [], [], []
    if math.isfinite(problem.torque_bound):
        # T is quadratic on each interval: |T| <= max(|T_k|, |T_k+1|) + |u| h^2 / 8 (as in collocation)
        for k in range(P):
            dev = np.zeros(P)
            dev[k] = h[k] ** 2 / 8
            for j, end in ((k, Lt[k]), (k + 1, Lt[k + 1])):
                for sgn in (1.0, -1.0):
                    rows.append((end + sgn * dev) * u_n)
                    off.append(T0 + dT0 * t[j])
                    lim.append(problem.torque_bound)
    if math.isfinite(problem.rate_bound):
        for k in range(1, P):
            rows.append(Ld[k] * u_n)
            off.append(dT0)
            lim.append(problem.rate_bound)
    if not rows:
        return np.zeros((0, P)), np.zeros(0), np.zeros(0)
    off_, lim_ = np.array(off), np.array(lim)
    return np.array(rows), -lim_ - off_, lim_ - off_


def _psd_sqrt(A: NDArray) -> NDArray:
    """R with R' R = A for a symmetric positive semidefinite A (negative round-off clipped)."""
    lam, V = np.linalg.eigh(0.5 * (A + A.T))
    return (V * np.sqrt(np.clip(lam, 0.0, None))).T


#: a bound in the QP that is not there (qpOASES's infinity)
_NO_BOUND = 1e20


@dataclasses.dataclass(frozen=True)
class _Step:
    """The quadratic programme of one step d from the jerks v (per unit u_n) with the terminal residual r:

        min 1/2 |Hr (v + d) + c|^2 + weight/2 |Qr (r + S d)|^2 + 1/2 |r_ls + G_ls d|^2
        s.t.  the ``exact`` rows of r + S d = 0,  lower <= L (v + d) <= upper,  lo <= G d <= hi,

    with 1/2 |Hr v + c|^2 the manoeuvre's objective and Qr' Qr = Q (the weighted residual tip amplitudes). The
    sensitivities S change from step to step (Broyden, relinearisation), and so do the rows of what is
    sampled along the trajectory (path constraints G, Gauss-Newton rows of the vibration G_ls): they are
    arguments of :meth:`solve`; the rest is fixed for a solve.

    Attributes
    ----------
    Hr : ndarray, shape (n_obj, P)
        Rows of the objective.
    c : ndarray, shape (n_obj,)
        Their offsets (the torque's start).
    Qr : ndarray, shape (n_q, n_z)
        Weighted rows of the residual tip amplitudes [um] over the first n_z rows of r.
    exact : ndarray of int
        Rows of r + S d that must vanish (the rigid-body conditions, T and T' at the end).
    L : ndarray, shape (n_bounds, P)
        Bound rows (none: shape (0, P)).
    lower, upper : ndarray, shape (n_bounds,)
        Their limits.
    weight : float
        Weight of the residual term.
    worst : tuple of ndarray, each shape (n_e, n_z)
        A robust design by the worst case: rows W_j over the first n_z rows of r, one matrix per robust model,
        with 1/2 |W_j r|^2 that model's weighted vibration energy; the step then minimises the worst cost
        :meth:`worst_cost` of the largest of them beside the terms above (a convex QCQP, :func:`_minimax`).
        Empty: none.
    worst_target : float
        The largest energy the worst case aims at (in the units of the energies; inf: none): above it, each unit
        of the largest energy costs ``worst_cap`` times as much as below it.
    worst_cap : float
        That factor (>= 1; 1: the largest energy at its weight alone).
    """

    Hr: NDArray
    c: NDArray
    Qr: NDArray
    exact: NDArray
    L: NDArray
    lower: NDArray
    upper: NDArray
    weight: float = 1.0
    worst: tuple[NDArray, ...] = ()
    worst_target: float = math.inf
    worst_cap: float = 1.0
    #: the last worst-case step's weights on the models ("weights", where the next step's dual iterations start) and
    #: the target it aimed at ("target": ``worst_target``, or above the floor where that is out of reach)
    _memo: dict[str, Any] = dataclasses.field(default_factory=dict, repr=False, compare=False)

    def solve(self, v: NDArray, r: NDArray, *, S: NDArray, rows: tuple[NDArray, NDArray, NDArray] | None = None,
              ls: tuple[NDArray, NDArray] | None = None) -> tuple[NDArray, str]:
        """The step d and "" (or the QP's failure), solved as a least-squares problem (QR), whose conditioning
        is that of the square root of the normal equations'.

        ``rows`` = (G, lo, hi): further rows lo <= G d <= hi (+-inf: none); ``ls`` = (G_ls, r_ls): further
        least-squares rows."""
        Hr, Qr, L = self.Hr, self.Qr, self.L
        nz = Qr.shape[1]
        Ae, be = S[self.exact], -r[self.exact]
        d_p = np.linalg.lstsq(Ae, be, rcond=None)[0]
        Z = scipy.linalg.null_space(Ae)
        sw = math.sqrt(self.weight)
        blocks = [Hr @ Z, sw * Qr @ S[:nz] @ Z]
        rhs = [-(Hr @ (v + d_p) + self.c), -sw * Qr @ (r[:nz] + S[:nz] @ d_p)]
        if ls is not None:
            blocks.append(ls[0] @ Z)
            rhs.append(-(ls[1] + ls[0] @ d_p))
        A, b = np.vstack(blocks), np.concatenate(rhs)
        Lv = L @ v
        G, lb, ub = L, self.lower - Lv, self.upper - Lv
        if rows is not None and rows[0].shape[0]:
            G, lb, ub = np.vstack([G, rows[0]]), np.r_[lb, rows[1]], np.r_[ub, rows[2]]
        if self.worst:
            # e_j = 1/2 |C_j y - c_j|^2, the robust models' energies predicted at d = d_p + Z y
            Cs = [W @ S[:nz] @ Z for W in self.worst]
            cs = [-(W @ (r[:nz] + S[:nz] @ d_p)) for W in self.worst]
            base = G @ d_p
            info: dict[str, float] = {}
            y, lam, error = _minimax(A, b, Cs, cs, G=G @ Z, lower=lb - base, upper=ub - base,
                                     target=self.worst_target, cap=self.worst_cap, start=self._memo.get("weights"),
                                     info=info)
            if not error:
                self._memo.update(weights=lam, target=info.get("target", self.worst_target))
            return d_p + Z @ y, error
        y = np.linalg.lstsq(A, b, rcond=1e-14)[0]
        if G.shape[0] == 0:
            return d_p + Z @ y, ""
        base = G @ d_p
        step = base + G @ (Z @ y)
        if np.all((step >= lb - 1e-9 * np.maximum(1.0, np.abs(lb))) & (step <= ub + 1e-9 * np.maximum(1.0, np.abs(ub)))):
            return d_p + Z @ y, ""            # the bounds are not active
        # with bounds: the QP in whitened coordinates w = Sigma V' y, whose Hessian is the identity (A = U Sigma V'):
        # the conditioning moves into the bound rows, which an active-set method takes well
        U, sig, Vt = np.linalg.svd(A, full_matrices=False)
        keep = sig > 1e-12 * sig[0]
        U, sig, Vt = U[:, keep], sig[keep], Vt[keep]
        M = (G @ Z) @ (Vt.T / sig)
        qp = {"h": ca.Sparsity.dense(sig.size, sig.size), "a": ca.Sparsity.dense(*M.shape)}
        with captured_output():              # qpOASES prints its banner to stdout
            solver = ca.conic("shooting_qp", "qpoases", qp, {"printLevel": "none", "error_on_fail": False,
                                                             "nWSR": 20000})
            sol = solver(h=np.eye(sig.size), g=-(U.T @ b), a=M, lba=np.clip(lb - base, -_NO_BOUND, _NO_BOUND),
                         uba=np.clip(ub - base, -_NO_BOUND, _NO_BOUND))
        ok = solver.stats().get("success", False)
        w = np.array(sol["x"]).ravel()
        return d_p + Z @ (Vt.T @ (w / sig)), "" if ok else str(solver.stats().get("return_status", "QP failed"))

    def objective(self, v: NDArray, r: NDArray) -> float:
        """1/2 |Hr v + c|^2 + 1/2 |Qr r|^2 over the weighted rows of r (and the largest robust energy, by the
        worst case): what :meth:`solve` minimises, at v itself."""
        nz = self.Qr.shape[1]
        return (0.5 * float(np.sum((self.Hr @ v + self.c) ** 2)) + 0.5 * float(np.sum((self.Qr @ r[:nz]) ** 2))
                + self.worst_cost(r))

    def energies(self, r: NDArray) -> list[float]:
        """The robust models' weighted energies 1/2 |W_j r|^2 at the residual r (by the worst case; else none)."""
        nz = self.Qr.shape[1]
        return [0.5 * float(np.sum((W @ r[:nz]) ** 2)) for W in self.worst]

    def worst_cost(self, r: NDArray, *, slack: float = 1.0) -> float:
        """What the largest energy at the residual r costs in the objective of the last step (0 without a worst
        case): above the target that step aimed at (:attr:`aimed_target`), raised by the factor ``slack``."""
        return _worst_cost(max(self.energies(r), default=0.0), slack * self.aimed_target, self.worst_cap)

    @property
    def aimed_target(self) -> float:
        """The target the last worst-case step aimed at: ``worst_target``, or above the floor where that was out of
        reach (:func:`_minimax`)."""
        return float(self._memo.get("target", self.worst_target))


def _worst_cost(e: float, target: float, cap: float) -> float:
    """The worst case's cost of its largest energy e: e, and beyond ``target`` (cap - 1) (e - target) more."""
    return e + (cap - 1.0) * max(0.0, e - target) if math.isfinite(target) and cap > 1.0 else e


#: the worst case's step: the dual Newton iterations of :func:`_minimax` stop when the duality gap (the largest
#: weighted energy less their lambda-weighted sum) is below MINIMAX_GAP of the objective, or after MINIMAX_ITER
MINIMAX_GAP, MINIMAX_ITER = 1e-10, 100
#: with a target, the search of the weights' sum s (:func:`_minimax`) stops when the largest energy is within
#: TARGET_TOL of the target in log e (the worst's amplitude within TARGET_TOL / 2), or after TARGET_ITER weights
TARGET_TOL, TARGET_ITER = 1e-3, 16
#: a target below the floor (the largest energy at the largest weight): the worst aimed at is this factor above the
#: floor in amplitude (its square in energy)
FLOOR_MARGIN = 1.1


def _minimax(A: NDArray, b: NDArray, Cs: list[NDArray], cs: list[NDArray], *, G: NDArray, lower: NDArray,
             upper: NDArray, target: float = math.inf, cap: float = 1.0, start: NDArray | None = None,
             info: dict[str, float] | None = None) -> tuple[NDArray, NDArray, str]:
    """y minimising 1/2 |A y - b|^2 + phi(max_j e_j(y)), e_j = 1/2 |C_j y - c_j|^2, subject to lower <= G y <= upper;
    the weights lambda of the models at the optimum and "" (or what failed). phi(e) = e, plus (cap - 1)(e - target)
    above ``target`` (:func:`_worst_cost`; with cap 1 or no target, the largest energy itself).

    A convex problem (a QCQP in epigraph form) solved through its dual, whose weights lambda >= 0 sum to s in
    [1, cap]: for given weights, y(lambda) minimises the weighted sum 1/2 |A y - b|^2 + sum_j lambda_j e_j (a
    least-squares problem, a QP with the bound rows), and phi(lambda), that minimum, is concave with gradient
    e_j(y(lambda)) and Hessian -Q, Q_ij = grad e_i' H^-1 grad e_j (H the weighted sum's Hessian). At a sum s, Newton's
    steps on the weights (a QP in the m weights, their sum kept), with a backtracking line search on phi, to a
    duality gap max_j s e_j - sum_j lambda_j e_j below :data:`MINIMAX_GAP` of the objective: the minimax at weight s,
    where the models with lambda_j > 0 (the worst case's active ones) have equal energies, the largest. Without a
    target s = 1. With one, s is the sum at which that largest energy is at the target (it falls as s grows): a
    secant search on log e against log s, bracketed, to :data:`TARGET_TOL`; s = 1 where the largest energy is below
    the target there. Where it is above the target even at s = cap (the floor of the torque grid and the models),
    the target is :data:`FLOOR_MARGIN` (in amplitude) above that floor instead: the least objective whose worst is
    within that margin of the least worst, not the least worst at any effort (near its floor the worst falls
    little while the effort grows). ``info["target"]``: the target aimed at. The iterations start from ``start``
    (the weights of the step before, the same models) or from equal weights. Everything is in whitened coordinates
    w = Sigma V' (y - y0) (A = U Sigma V', y0 the least-squares optimum of A y = b), where the first term is
    1/2 |w|^2 plus a constant.
    """
    U, sig, Vt = np.linalg.svd(A, full_matrices=False)
    keep = sig > 1e-12 * sig[0]
    U, sig, Vt = U[:, keep], sig[keep], Vt[keep]
    T = Vt.T / sig                                       # y = y0 + T w
    y0 = T @ (U.T @ b)
    CT = [C @ T for C in Cs]
    R = [c - C @ y0 for C, c in zip(Cs, cs)]             # e_j = 1/2 |CT_j w - R_j|^2
    CC = [C.T @ C for C in CT]
    Cr = [C.T @ r for C, r in zip(CT, R)]
    GT = G @ T
    lo, hi = lower - G @ y0, upper - G @ y0
    m, n = len(CT), T.shape[1]

    def inner(lam: NDArray) -> tuple[NDArray, NDArray, NDArray, float, str]:
        H = np.eye(n) + sum(li * cc for li, cc in zip(lam, CC))
        q = sum(li * cr for li, cr in zip(lam, Cr))
        w = scipy.linalg.solve(H, q, assume_a="pos")
        error = ""
        if GT.shape[0]:
            Gw = GT @ w
            tol_lo, tol_hi = 1e-9 * np.maximum(1.0, np.abs(lo)), 1e-9 * np.maximum(1.0, np.abs(hi))
            if not np.all((Gw >= lo - tol_lo) & (Gw <= hi + tol_hi)):
                w, error = _qp(H, -q, GT, lo, hi)
        e = np.array([0.5 * float(np.sum((C @ w - r) ** 2)) for C, r in zip(CT, R)])
        return w, e, H, 0.5 * float(w @ w) + float(lam @ e), error

    def at_sum(lam: NDArray) -> tuple[NDArray, NDArray, NDArray, str]:
        """The minimax at the weights' sum (lam's): w, the energies, the weights, "" or what failed."""
        w, e, H, phi, error = inner(lam)
        s = float(lam.sum())
        for _ in range(MINIMAX_ITER):
            if error or s * e.max() - lam @ e <= MINIMAX_GAP * (0.5 * float(w @ w) + s * e.max()):
                break
            grads = np.column_stack([C.T @ (C @ w - r) for C, r in zip(CT, R)])
            Q = grads.T @ scipy.linalg.solve(H, grads, assume_a="pos")
            delta = _simplex_step(e, Q, lam)
            slope, t = float(e @ delta), 1.0
            if slope <= 0.0:
                break
            while True:
                trial = inner(np.clip(lam + t * delta, 0.0, None))
                if trial[3] >= phi + 1e-4 * t * slope or t < 1e-6:
                    break
                t *= 0.5
            if trial[3] < phi:                   # no ascent left: at the optimum to round-off
                break
            lam = np.clip(lam + t * delta, 0.0, None)
            w, e, H, phi, error = trial
        else:
            error = error or f"the worst case's step: no duality gap below {MINIMAX_GAP:g} in {MINIMAX_ITER} iterations"
        return w, e, lam, error

    p = np.full(m, 1.0 / m)
    s = 1.0
    if start is not None and start.size == m and start.sum() > 0:
        p, s = start / start.sum(), float(start.sum())
    aimed = math.isfinite(target) and cap > 1.0
    s = min(max(s, 1.0), cap) if aimed else 1.0
    w, e, lam, error = at_sum(s * p)
    if aimed and not error:
        # the sum s at which the largest energy is at the target: f(s) = log(max e / target) falls with s
        lo_s, hi_s = (1.0, math.nan), (cap, math.nan)          # (s, f) with f > 0 and f < 0 once known
        floored = False
        for _ in range(TARGET_ITER):
            f = math.log(max(float(e.max()), 1e-300) / target)
            if f > TARGET_TOL and s >= cap and not floored:    # out of reach: the floor's margin is the target,
                floored = True                                 # the bracket anew
                target = FLOOR_MARGIN**2 * float(e.max())
                f = math.log(float(e.max()) / target)
                lo_s, hi_s = (1.0, math.nan), (cap, f)
            if abs(f) <= TARGET_TOL or (f < 0 and s <= 1.0) or (f > 0 and s >= cap):
                break
            if f > 0:
                lo_s = (s, f)
            else:
                hi_s = (s, f)
            if floored:                                        # near its floor e is flat in s: bisection in log s
                guess = math.sqrt(lo_s[0] * hi_s[0])
            elif math.isnan(lo_s[1]) or math.isnan(hi_s[1]):
                guess = s * math.exp(f)                        # e ~ 1 / s where the weight trades it for effort
            else:                                              # secant in log s between the bracket's ends
                (s0, f0), (s1, f1) = lo_s, hi_s
                guess = math.exp(math.log(s0) + f0 * (math.log(s1) - math.log(s0)) / (f0 - f1))
            if guess >= hi_s[0]:                               # at or past an end of the bracket: that end if it
                guess = hi_s[0] if math.isnan(hi_s[1]) else math.sqrt(lo_s[0] * hi_s[0])   # is untried, else
            elif guess <= lo_s[0]:                             # its middle in log s
                guess = lo_s[0] if math.isnan(lo_s[1]) else math.sqrt(lo_s[0] * hi_s[0])
            s = min(max(guess, 1.0), cap)
            w, e, lam, error = at_sum(lam * (s / lam.sum()))
            if error:
                break
    if info is not None:
        info["target"] = target
    return y0 + T @ w, lam, error


def _simplex_step(g: NDArray, Q: NDArray, lam: NDArray) -> NDArray:
    """The Newton step d on the weights: maximise g' d - 1/2 d' Q d subject to sum(d) = 0, lam + d >= 0 (qpOASES;
    Q regularised by 1e-12 of its trace)."""
    m = lam.size
    reg = 1e-12 * max(float(np.trace(Q)), 1e-300)
    qp = {"h": ca.Sparsity.dense(m, m), "a": ca.Sparsity.dense(1, m)}
    with captured_output():
        solver = ca.conic("minimax_weights", "qpoases", qp, {"printLevel": "none", "error_on_fail": False})
        sol = solver(h=Q + reg * np.eye(m), g=-g, a=np.ones((1, m)), lba=0.0, uba=0.0, lbx=-lam, ubx=_NO_BOUND)
    return np.array(sol["x"]).ravel()


def _qp(H: NDArray, g: NDArray, G: NDArray, lo: NDArray, hi: NDArray) -> tuple[NDArray, str]:
    """min 1/2 w' H w + g' w subject to lo <= G w <= hi (qpOASES): w and "" (or its failure)."""
    qp = {"h": ca.Sparsity.dense(*H.shape), "a": ca.Sparsity.dense(*G.shape)}
    with captured_output():
        solver = ca.conic("minimax_qp", "qpoases", qp, {"printLevel": "none", "error_on_fail": False, "nWSR": 20000})
        sol = solver(h=H, g=g, a=G, lba=np.clip(lo, -_NO_BOUND, _NO_BOUND), uba=np.clip(hi, -_NO_BOUND, _NO_BOUND))
    ok = solver.stats().get("success", False)
    return np.array(sol["x"]).ravel(), "" if ok else str(solver.stats().get("return_status", "QP failed"))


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
    system = _trajectory_system(model, x_mid=x_mid, T_mid=T_mid)
    steps = 1e-7 * np.maximum(1.0, np.abs(x_end))
    Jz = np.column_stack([(_terminal(model, x_end + e) - _terminal(model, x_end - e)) / (2 * e[i])
                          for i, e in enumerate(np.diag(steps))])
    return _propagate(system, h, terminal=scipy.linalg.block_diag(Jz, np.eye(2)))


def _trajectory_system(model: ArmModel, *, x_mid: NDArray, T_mid: NDArray) -> Callable[[int], tuple[NDArray, NDArray]]:
    """(A_k, b_k) of piece k: the model's exact Jacobian at the state and torque in the middle of the piece."""
    def build() -> ca.Function:
        x, T = ca.MX.sym("x", model.n_states), ca.MX.sym("T")
        ode = model.ode(x, T)
        return ca.Function("ode_jacobian", [x, T], [ca.jacobian(ode, x), ca.jacobian(ode, T)])
    jac = model.cached("ocp.single_shooting.ode_jacobian", build)
    P = x_mid.shape[1]
    A_all, b_all = (np.array(v) for v in jac.map(P)(x_mid, T_mid[None, :]))
    n2 = model.n_states
    return lambda k: (A_all[:, k * n2:(k + 1) * n2], b_all[:, k])


def linear_feasible(problem: RestToRest, method: SingleShooting | None = None, *, amplitude: float = 1e-9) -> bool:
    """Whether the linearised model has a torque of the method's pieces within the torque bounds that ends at rest
    (or at ``problem.x_final``) from ``problem.x0`` and its start torque (path constraints are not asked).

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
    u_n = jerk_unit(problem)
    Lt, Ld = _torque_maps(h)
    L, lower, upper = _bound_rows(problem, h, Lt=Lt, Ld=Ld, u_n=u_n)
    lin = _linear(model)
    S = _sensitivity(lin, h) * u_n
    nz = 2 * model.n_dof
    r = _free_response(lin, _start(problem), tf) - np.r_[_terminal(model, problem.x_final), 0.0, 0.0]
    exact = np.array([lin.i_phi, lin.n + lin.i_phi, nz, nz + 1])
    Hr, c = _objective(problem, h, Lt=Lt, Ld=Ld, u_n=u_n)
    step = _Step(Hr=Hr, c=c, Qr=math.sqrt(VIBRATION_WEIGHT) * lin.Qr, exact=exact, L=L, lower=lower, upper=upper)
    d, error = step.solve(np.zeros(P), r, S=S)
    left = r + S @ d
    return not error and float(np.linalg.norm(lin.Qr @ left[:nz])) * 1e-6 <= amplitude


def jerk_unit(problem: RestToRest) -> float:
    """u_n = T_n (2 pi / duration)^2 [N m/s^2]: the jerk per unit of the step's variables.

    Parameters
    ----------
    problem : RestToRest
        Its design model, rotation and duration set T_n (:func:`armocp.ocp.problem._torque_scale`).

    Returns
    -------
    float
    """
    return _torque_scale(problem.model, problem.rotation, problem.duration) / problem.duration**2 * (2 * math.pi) ** 2


def _start(problem: RestToRest, model: ArmModel | None = None) -> NDArray:
    """a0 = (z(0), T(0), T'(0)): the problem's start in the hub-fixed frame of ``model`` (default: the design
    model; another model's states matched by name, those the design model lacks at zero, or, for a start by a
    torque, simulated on that model)."""
    model = model or problem.model
    if problem.start is not None and model is not problem.model:
        # a start by a torque: where that torque brings this model (its extra modes too), as the verification has it
        x0 = problem.on_model(model).x0
    else:
        x0 = _by_name(problem.x0, problem.model, model)
    return np.r_[_terminal(model, x0), problem.initial_torque]


def _by_name(x: NDArray, source: ArmModel, model: ArmModel) -> NDArray:
    """A state of ``source`` as one of ``model``: matched by state name (what ``source`` lacks is zero)."""
    if source is model or source.state_names == model.state_names:
        return np.asarray(x, dtype=float)
    names = source.state_names
    return np.array([x[names.index(nm)] if nm in names else 0.0 for nm in model.state_names])
