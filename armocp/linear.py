"""Linear analysis around steady rotation: python-control state-space models, Campbell diagrams,
stability maps, Southwell coefficients and Floquet analysis of the anisotropic base.

All matrices come from the model's CasADi functions by automatic differentiation.

Rotating frame. With the hub turning at a steady speed Omega, write theta = Omega t + phi and the
base displacement in hub-fixed axes, (X, Y)/l = R(theta) (r, s). Then

    g''_inertial = S(h) h'' + c(h, h'),   S = [[R, R J (r, s)], [0, 1], [0, I]],
    c = R (2 theta' J (r', s') - theta'^2 (r, s)),

and the model's M g'' = f + B T becomes (S^T M S) h'' = S^T (f + B T - M c), an exact change of
variables for any formulation. For a rigid or isotropic base (S1 = S2) the result does not depend
on t: steady rotation is a relative equilibrium and the linearisation is time-invariant. For
S1 != S2 it is periodic in theta and :func:`floquet` applies.

Hub. ``hub="prescribed"``: an ideal drive holds theta' = Omega; the input is the hub angular
acceleration phi'' [rad/s^2] (zero in steady rotation), and phi is not a state.
``hub="free"``: the hub spins without torque at Omega; phi, phi' are states, the input is T [N m].
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Literal

import casadi as ca
import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from .model import ArmModel
from .modes import mode_shape

__all__ = ["RotatingFrame", "linearize", "equilibrium", "campbell", "CampbellResult", "stability_map",
           "StabilityMap", "southwell", "floquet", "FloquetResult", "monodromy", "floquet_sweep", "FloquetSweep",
           "linearize_trajectory"]

Hub = Literal["prescribed", "free"]


def _check_speed(hub_speed: float) -> float:
    if isinstance(hub_speed, bool) or not isinstance(hub_speed, (int, float, np.floating)) or not math.isfinite(hub_speed):
        raise ValueError(f"hub_speed={hub_speed!r} must be a finite number [rad/s]")
    return float(hub_speed)


def _check_hub(hub: str) -> str:
    if hub not in ("prescribed", "free"):
        raise ValueError(f"hub={hub!r}: allowed 'prescribed' (ideal drive holds the speed) or 'free' (torque-free spin)")
    return hub


def _frame_kinematics(model: ArmModel, h: ca.SX, hd: ca.SX, Om: ca.SX, t: ca.SX):
    """Inertial (g, g') of rotating-frame (h, h') with h = (r, s, phi, q): theta = Omega t + phi."""
    n_base = 0 if model.rigid_base else 2
    phi, phid = h[n_base], hd[n_base]
    q, qd = h[n_base + 1:], hd[n_base + 1:]
    theta, theta_d = Om * t + phi, Om + phid
    c, s_ = ca.cos(theta), ca.sin(theta)
    R = ca.vertcat(ca.horzcat(c, -s_), ca.horzcat(s_, c))
    Jm = ca.DM([[0, -1], [1, 0]])
    g, gd = [], []
    if n_base:
        g.append(ca.mtimes(R, h[:2]))
        gd.append(ca.mtimes(R, hd[:2] + theta_d * ca.mtimes(Jm, h[:2])))
    return ca.vertcat(*g, theta, q), ca.vertcat(*gd, theta_d, qd), R, Jm, theta_d


class RotatingFrame:
    """The model's equations in the hub-fixed frame at hub speed Omega.

    Coordinates h = ("r", "s" (base in hub axes / l; absent for a rigid base), "phi", "q1", ...),
    state z = (h, h'). ``hub="free"``: the input u is the torque T [N m]; ``"prescribed"``: the drive
    imposes phi'' = u [rad/s^2] and the other equations carry the reaction.

    ``ode(z, u, Omega, t)`` is the exact transformed ODE (any formulation; periodic in t for an
    anisotropic base). ``second_order(h, Omega)`` gives the linearisation matrices (M, D, K) of the
    derived formulation's rotating-frame Lagrangian at (h, h' = 0), by automatic differentiation.
    """

    def __init__(self, model: ArmModel, hub: Hub) -> None:
        self.model = model
        self.hub = _check_hub(hub)
        n_base = 0 if model.rigid_base else 2
        names = (["r", "s"] if n_base else []) + ["phi"] + [f"q{m}" for m in model.modes]
        self.coordinate_names = tuple(names)
        self.state_names = tuple(names + [f"{n}_dot" for n in names])
        self.n = n = len(names)
        self.n_base = n_base
        self.i_phi = n_base
        self.i_q = slice(n_base + 1, n)
        self.input_name = "T" if hub == "free" else "hub_acceleration"

        h, hd = ca.SX.sym("h", n), ca.SX.sym("h_dot", n)
        u, Om, t = ca.SX.sym("u"), ca.SX.sym("Omega"), ca.SX.sym("t")
        g, gd, R, Jm, theta_d = _frame_kinematics(model, h, hd, Om, t)
        # exact ODE: g'' = S h'' + c
        nd = model.n_dof
        S = ca.SX.zeros(nd, n)
        cvec = ca.SX.zeros(nd)
        if n_base:
            S[:2, :2] = R
            S[:2, n_base] = ca.mtimes(R, ca.mtimes(Jm, h[:2]))
            cvec[:2] = ca.mtimes(R, 2 * theta_d * ca.mtimes(Jm, hd[:2]) - theta_d**2 * h[:2])
        for k in range(n_base, n):
            S[k, k] = 1
        M = model.mass_matrix(g)
        f = model.forces(g, gd)
        Mh = ca.mtimes([S.T, M, S])
        if hub == "free":
            acc = ca.solve(Mh, ca.mtimes(S.T, f + model.input_matrix * u - ca.mtimes(M, cvec)))
        else:
            rhs = ca.mtimes(S.T, f - ca.mtimes(M, cvec))
            keep = [i for i in range(n) if i != n_base]
            acc_k = ca.solve(Mh[keep, keep], rhs[keep] - Mh[keep, n_base] * u)
            parts = [acc_k[i] for i in range(n - 1)]          # (CasADi reads an empty slice [:0] as [0])
            acc = ca.vertcat(*parts[:n_base], u, *parts[n_base:])
        z = ca.vertcat(h, hd)
        self.ode = ca.Function("rot_ode", [z, u, Om, t], [ca.vertcat(hd, acc)], ["z", "u", "Omega", "t"], ["z_dot"])
        self._sym = (h, hd, u, Om, t)

        # outputs: tip deflection [m], hub angle perturbation phi [rad], root moment [N m], base r, s [m]
        p = model.params
        d2 = np.array([mode_shape(m)(0.0, 2) for m in model.modes])
        C = np.zeros((3 + n_base, 2 * n))
        C[0, n_base + 1:n] = p.length
        C[1, n_base] = 1.0
        C[2, n_base + 1:n] = p.flexural_rigidity / p.length * d2
        if n_base:
            C[3, 0] = C[4, 1] = p.length
        self.C = C
        self.output_names = ("tip_deflection", "hub_angle", "root_moment") + (
            ("base_radial", "base_tangential") if n_base else ())

        if model.formulation == "derived":
            # Lagrangian route (t = 0; the isotropic-base Lagrangian does not depend on t)
            gq, gdq, *_ = _frame_kinematics(model, h, hd, Om, ca.SX(0))
            L = model.lagrangian(gq, gdq, quadratic=True)
            x = ca.vertcat(h, hd)
            H = ca.hessian(L, x)[0]
            zero = np.zeros(n)
            blocks = [ca.substitute(H[:n, :n], hd, zero), ca.substitute(H[n:, :n], hd, zero),
                      ca.substitute(H[n:, n:], hd, zero), ca.substitute(ca.gradient(L, h), hd, zero)]
            self._second = ca.Function("second_order", [h, Om], blocks, ["h", "Omega"], ["Lhh", "Lvh", "Lvv", "Lh"])
        else:
            self._second = None
            A = ca.jacobian(ca.vertcat(hd, acc), z)
            self._ode_jac = ca.Function("rot_jac", [z, u, Om, t], [A, ca.jacobian(ca.vertcat(hd, acc), u)])

    def _second_eval(self, h: NDArray, Om: float) -> tuple[NDArray, ...]:
        key = (h.tobytes(), float(Om))
        if getattr(self, "_last_key", None) != key:             # Newton's last step and the linearisation share it
            self._last = tuple(np.array(v) for v in self._second(h, Om))
            self._last_key = key
        return self._last

    def second_order(self, h: NDArray, Om: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """(M, D, K, L_h) at (h, h' = 0): M h'' + D h' + K h = B u to first order; L_h the static residual."""
        Lhh, Lvh, Lvv, Lh = self._second_eval(h, Om)
        D = Lvh - Lvh.T
        D[self.i_q, self.i_q] += np.diag(self.model.damping_coefficients)
        return Lvv, D, -Lhh, Lh.ravel()

    def state_space(self, h: NDArray, Om: float) -> tuple[NDArray, NDArray]:
        """(A, B) of the first-order system in z = (h, h') at the equilibrium h."""
        n = self.n
        if self._second is None:
            z = np.r_[h, np.zeros(n)]
            A, B = (np.array(v) for v in self._ode_jac(z, 0.0, Om, 0.0))
            return A, B
        M, D, K, _ = self.second_order(h, Om)
        A = np.zeros((2 * n, 2 * n))
        B = np.zeros((2 * n, 1))
        A[:n, n:] = np.eye(n)
        if self.hub == "free":
            Minv = np.linalg.inv(M)
            A[n:, :n], A[n:, n:] = -Minv @ K, -Minv @ D
            B[n:, 0] = Minv[:, self.i_phi]
        else:
            k = [i for i in range(n) if i != self.i_phi]
            Mk = np.linalg.inv(M[np.ix_(k, k)])
            rows = n + np.array(k)
            A[np.ix_(rows, range(n))] = -Mk @ K[k, :]
            A[np.ix_(rows, range(n, 2 * n))] = -Mk @ D[k, :]
            B[rows, 0] = -Mk @ M[k, self.i_phi]
            B[n + self.i_phi, 0] = 1.0
        return A, B

    def static_residual(self, h: NDArray, Om: float) -> tuple[NDArray, NDArray]:
        """Residual of steady rotation at h and its Jacobian (for Newton), over all coordinates."""
        n = self.n
        if self._second is None:
            z = np.r_[h, np.zeros(n)]
            zd = np.array(self.ode(z, 0.0, Om, 0.0)).ravel()
            A = np.array(self._ode_jac(z, 0.0, Om, 0.0)[0])
            return zd[n:], A[n:, :n]
        Lhh, _, _, Lh = self._second_eval(h, Om)
        return Lh.ravel(), Lhh


def _frame(model: ArmModel, hub: Hub) -> RotatingFrame:
    cache = model.__dict__.setdefault("_rotating_frames", {})
    if hub not in cache:
        cache[hub] = RotatingFrame(model, hub)
    return cache[hub]


def _solve_equilibrium(fr: RotatingFrame, Om: float, h0: NDArray, *, tol: float = 1e-11, max_iter: int = 50) -> NDArray:
    h = h0.copy()
    unknown = [i for i in range(fr.n) if i != fr.i_phi]      # phi is cyclic: any value is steady
    for _ in range(max_iter):
        res, J = fr.static_residual(h, Om)
        r = res[unknown]
        if np.abs(r).max() <= tol * max(1.0, np.abs(J).max() * max(1.0, np.abs(h).max())):
            return h
        h[unknown] -= np.linalg.solve(J[np.ix_(unknown, unknown)], r)
    raise ValueError(f"no relative equilibrium found at hub_speed={Om:g} rad/s (Newton did not converge): the "
                     "speed may be beyond a divergence (buckling) speed of the rotating arm")


def equilibrium(model: ArmModel, hub_speed: float, hub: Hub = "prescribed") -> NDArray[np.float64]:
    """Relative equilibrium of steady rotation at hub_speed: rotating-frame coordinates h, shape (n,).

    The base is displaced radially by the centrifugal load of the arm (solved for, not assumed
    zero); the arm stays straight (no lateral load in steady rotation).
    """
    Om = _check_speed(hub_speed)
    _check_isotropic(model, "equilibrium", [Om])
    fr = _frame(model, _check_hub(hub))
    return _solve_equilibrium(fr, Om, np.zeros(fr.n))


def _check_isotropic(model: ArmModel, what: str, speeds: ArrayLike = (1.0,)) -> None:
    p = model.params
    at_rest = np.all(np.asarray(speeds, dtype=float) == 0.0)     # at rest the frames coincide: LTI for any base
    if not p.rigid_base and p.S1 != p.S2 and not at_rest:
        raise ValueError(f"{what} needs a rigid or isotropic base (S1 == S2); S1={p.S1:g}, S2={p.S2:g} makes steady "
                         "rotation periodic in the rotating frame: use armocp.floquet(model, hub_speed) instead")


def linearize(model: ArmModel, hub_speed: float = 0.0, hub: Hub = "prescribed", *,
              operating_point: ArrayLike | None = None) -> control.StateSpace:
    """Linear time-invariant model about steady rotation, as a python-control ``StateSpace``.

    Parameters
    ----------
    model : ArmModel
    hub_speed : float
        Steady hub speed Omega [rad/s] (0: at rest).
    hub : {"prescribed", "free"}
        Ideal drive (input: hub angular acceleration [rad/s^2]) or free hub (input: torque T [N m]).
    operating_point : array, optional
        Rotating-frame coordinates h to linearise about (default: the relative equilibrium).
        Raises ValueError when it is not an equilibrium.

    Returns
    -------
    control.StateSpace
        States (r, s, phi, q_i, and their rates; r, s: base displacement in hub axes / l, phi: hub
        angle relative to Omega t), outputs tip_deflection [m], hub_angle [rad] (phi),
        root_moment [N m], base_radial, base_tangential [m]. Modal damping, if set, is in A.

    Examples
    --------
    >>> import armocp
    >>> sys = armocp.linearize(armocp.ArmModel(armocp.ArmParameters.paper(), (1,)), 0.0, hub="free")
    >>> sys.input_labels, sys.nstates
    (['T'], 8)
    """
    Om = _check_speed(hub_speed)
    hub = _check_hub(hub)
    _check_isotropic(model, "linearize", [Om])
    fr = _frame(model, hub)
    if operating_point is None:
        h = _solve_equilibrium(fr, Om, np.zeros(fr.n))
    else:
        h = np.asarray(operating_point, dtype=float).ravel()
        if h.shape != (fr.n,) or not np.all(np.isfinite(h)):
            raise ValueError(f"operating_point must be finite with shape ({fr.n},) ordered as {fr.coordinate_names}")
        res, J = fr.static_residual(h, Om)
        res[fr.i_phi] = 0.0
        if np.abs(res).max() > 1e-8 * max(1.0, np.abs(J).max()):
            raise ValueError(f"operating_point is not an equilibrium at hub_speed={Om:g} rad/s (static residual "
                             f"{np.abs(res).max():.3g}); omit it to use the relative equilibrium, or use "
                             "armocp.linear.linearize_trajectory for a point along a trajectory")
    A, B = fr.state_space(h, Om)
    D = np.zeros((fr.C.shape[0], 1))
    return control.ss(A, B, fr.C, D, states=list(fr.state_names), inputs=[fr.input_name],
                      outputs=list(fr.output_names), name=f"arm_{hub}_{Om:g}")


def linearize_trajectory(model: ArmModel, x: ArrayLike, torque: float = 0.0) -> tuple[NDArray, NDArray]:
    """Jacobians (A, B) of the inertial-frame ODE x' = f(x, T) at a state x (e.g. along an OCP solution).

    For time-varying linear analysis along a trajectory; shapes (n_states, n_states) and (n_states, 1).
    """
    x = np.asarray(x, dtype=float).ravel()
    if x.shape != (model.n_states,):
        raise ValueError(f"x must have shape ({model.n_states},)")
    cache = model.__dict__
    if "_ode_jac" not in cache:
        xs, T = ca.SX.sym("x", model.n_states), ca.SX.sym("T")
        e = model.ode(xs, T)
        cache["_ode_jac"] = ca.Function("ode_jac", [xs, T], [ca.jacobian(e, xs), ca.jacobian(e, T)])
    A, B = cache["_ode_jac"](x, float(torque))
    return np.array(A), np.array(B)


# --------------------------------------------------------------------------- Campbell diagrams
@dataclasses.dataclass(frozen=True)
class CampbellResult:
    """Natural frequencies against hub speed, modes tracked by shape continuity.

    hub_speeds : (n_speeds,) [rad/s]; frequencies : (n_speeds, n_modes) [rad/s] (imaginary parts);
    growth : (n_speeds, n_modes) real parts [1/s] (> 0: unstable); column k follows one mode.
    """

    hub_speeds: NDArray[np.float64]
    frequencies: NDArray[np.float64]
    growth: NDArray[np.float64]
    hub: str

    def plot(self, path=None, *, ax=None, speed_line: bool = True, title: str = ""):
        import matplotlib
        matplotlib.use("Agg") if path is not None and ax is None else None
        import matplotlib.pyplot as plt
        own = ax is None
        if own:
            fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
        for k in range(self.frequencies.shape[1]):
            ax.plot(self.hub_speeds, self.frequencies[:, k], lw=1.2, label=f"mode {k + 1}")
        if speed_line:
            for n in (1, 2):
                ax.plot(self.hub_speeds, n * self.hub_speeds, "k:", lw=0.8)
        ax.set_xlabel("hub speed Ω [rad/s]")
        ax.set_ylabel("natural frequency ω [rad/s]")
        ax.set_title(title or f"Campbell diagram ({self.hub} hub)")
        ax.grid(alpha=0.3)
        if own and path is not None:
            ax.figure.savefig(path, dpi=120)
            plt.close(ax.figure)
        return ax


def _modes_of(A: NDArray, n: int, n_modes: int) -> tuple[NDArray, NDArray, NDArray]:
    """The n_modes modes of A (one per conjugate pair, or a divergent real pair): frequency [rad/s],
    real part [1/s] and the position part of the eigenvector (unit norm)."""
    lam, V = np.linalg.eig(A)
    scale = max(1.0, np.abs(lam).max())
    rigid = np.abs(lam) <= 1e-7 * scale
    osc = (lam.imag > 1e-9 * scale) & ~rigid
    real = (np.abs(lam.imag) <= 1e-9 * scale) & ~rigid
    idx = list(np.flatnonzero(osc))
    if len(idx) < n_modes:            # divergence: real pairs +-sigma, take the growing one of each
        r = np.flatnonzero(real)
        idx += list(r[np.argsort(-lam[r].real)][: n_modes - len(idx)])
    idx = idx[:n_modes]
    vec = V[:n, idx]
    vec = vec / np.maximum(np.linalg.norm(vec, axis=0, keepdims=True), 1e-300)
    return np.abs(lam[idx].imag), lam[idx].real, vec


def _reduced(A: NDArray, fr: RotatingFrame) -> tuple[NDArray, int]:
    """Drop phi and phi' for a prescribed hub (phi'' = u decouples); keep them for a free hub."""
    if fr.hub == "free":
        return A, fr.n
    k = [i for i in range(fr.n) if i != fr.i_phi]
    kk = k + [fr.n + i for i in k]
    return A[np.ix_(kk, kk)], fr.n - 1


def campbell(model: ArmModel, hub_speeds: ArrayLike, hub: Hub = "prescribed") -> CampbellResult:
    """Natural frequencies [rad/s] at each hub speed, tracked by eigenvector continuity (MAC).

    Each speed is linearised about its own relative equilibrium (continued from the previous one).
    Modes are matched between neighbouring speeds by the modal assurance criterion (Hungarian
    assignment), not sorted by value, so crossings and veerings stay visible. Column k of the result
    follows the mode that is k-th lowest at the first speed.
    """
    speeds = np.asarray(hub_speeds, dtype=float).ravel()
    if speeds.size == 0 or not np.all(np.isfinite(speeds)):
        raise ValueError("hub_speeds must be a non-empty array of finite speeds [rad/s]")
    hub = _check_hub(hub)
    _check_isotropic(model, "campbell", speeds)
    fr = _frame(model, hub)
    n_modes = fr.n - 1                       # phi is a rigid-body (free) or driven (prescribed) coordinate
    freqs = np.full((speeds.size, n_modes), np.nan)
    growth = np.full((speeds.size, n_modes), np.nan)
    prev = None
    h = np.zeros(fr.n)
    for i, Om in enumerate(speeds):
        h = _solve_equilibrium(fr, Om, h)
        A, n = _reduced(fr.state_space(h, Om)[0], fr)
        w, sig, vec = _modes_of(A, n, n_modes)
        if prev is None:
            order = np.argsort(w)
            cols = np.arange(order.size)
        else:
            mac = np.abs(prev.conj().T @ vec) ** 2
            cols, order = linear_sum_assignment(-mac)
        freqs[i, cols] = w[order]
        growth[i, cols] = sig[order]
        new = np.zeros((n, n_modes), complex) if prev is None else prev.copy()
        new[:, cols] = vec[:, order]
        prev = new
    return CampbellResult(hub_speeds=speeds, frequencies=freqs, growth=growth, hub=hub)


# --------------------------------------------------------------------------- Southwell
def southwell(model: ArmModel, *, hub: Hub = "prescribed", step: float | None = None) -> NDArray[np.float64]:
    """Southwell coefficients K_i = d(omega_i^2)/d(Omega^2) at Omega = 0, one per mode (sorted by omega_0).

    Richardson extrapolation of (omega^2(Omega) - omega^2(0)) / Omega^2 from two small speeds cancels
    the Omega^4 term. Dimensionless: omega^2 = omega_0^2 + K Omega^2.
    """
    hub = _check_hub(hub)
    h = step if step is not None else 1e-3 * model.params.beta
    res = campbell(model, [0.0, h, 2 * h], hub)
    w2 = res.frequencies**2
    k1 = (w2[1] - w2[0]) / h**2
    k2 = (w2[2] - w2[0]) / (2 * h) ** 2
    k = (4 * k1 - k2) / 3
    return k[np.argsort(res.frequencies[0])]


# --------------------------------------------------------------------------- stability maps
@dataclasses.dataclass(frozen=True)
class StabilityMap:
    """Largest real part of the eigenvalues [1/s] over a grid of hub speed and a parameter."""

    hub_speeds: NDArray[np.float64]
    parameter: str
    values: NDArray[np.float64]
    max_real: NDArray[np.float64]          # (n_values, n_speeds)
    first_unstable_speed: NDArray[np.float64]   # (n_values,), nan when stable over the grid
    hub: str

    def plot(self, path=None, *, title: str = ""):
        import matplotlib
        if path is not None:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
        im = ax.pcolormesh(self.hub_speeds, self.values, np.maximum(self.max_real, 0.0), shading="auto", cmap="magma_r")
        fig.colorbar(im, ax=ax, label="largest Re(λ) [1/s] (0: stable)")
        ax.plot(self.first_unstable_speed, self.values, "c.", ms=4, label="first unstable speed")
        ax.set_xlabel("hub speed Ω [rad/s]")
        ax.set_ylabel(self.parameter)
        ax.set_title(title or f"stability map ({self.hub} hub)")
        if path is not None:
            fig.savefig(path, dpi=120)
            plt.close(fig)
        return fig


def stability_map(model_factory, hub_speeds: ArrayLike, parameter: str, values: Sequence[float],
                  hub: Hub = "prescribed", *, tol: float = 1e-8) -> StabilityMap:
    """Largest Re(lambda) over (Omega, value) for models ``model_factory(value)`` (e.g. Psi or S).

    ``tol`` [1/s] is the growth rate counted as unstable (round-off gives ~1e-12).
    """
    speeds = np.asarray(hub_speeds, dtype=float).ravel()
    vals = np.asarray(values, dtype=float).ravel()
    out = np.empty((vals.size, speeds.size))
    first = np.full(vals.size, np.nan)
    for i, v in enumerate(vals):
        res = campbell(model_factory(v), speeds, hub)
        out[i] = np.nanmax(res.growth, axis=1)
        unstable = np.flatnonzero(out[i] > tol)
        if unstable.size:
            first[i] = speeds[unstable[0]]
    return StabilityMap(hub_speeds=speeds, parameter=parameter, values=vals, max_real=out,
                        first_unstable_speed=first, hub=hub)


# --------------------------------------------------------------------------- Floquet
def monodromy(rhs: ca.Function, n: int, period: float, *, rtol: float = 1e-12, atol: float = 1e-14) -> NDArray:
    """Monodromy matrix of the linear periodic system z' = A(t) z, with A given by ``rhs(z, t) -> A(t) z``.

    Integrates the n x n fundamental matrix over one period with CVODES (all columns at once).
    """
    Z = ca.SX.sym("Z", n, n)
    t = ca.SX.sym("t")
    cols = [rhs(Z[:, j], t) for j in range(n)]
    ode = ca.vec(ca.horzcat(*cols))
    F = ca.integrator("monodromy", "cvodes", {"x": ca.vec(Z), "t": t, "ode": ode}, 0.0, period,
                      {"reltol": rtol, "abstol": atol, "max_num_steps": 10**6})
    return np.array(F(x0=np.eye(n).ravel(order="F"))["xf"]).reshape((n, n), order="F")


@dataclasses.dataclass(frozen=True)
class FloquetResult:
    """Floquet multipliers (eigenvalues of the monodromy matrix) and exponents of a periodic system."""

    period: float
    monodromy: NDArray[np.float64]
    multipliers: NDArray[np.complex128]

    @property
    def exponents(self) -> NDArray[np.complex128]:
        """Floquet exponents log(mu) / period [1/s]."""
        return np.log(self.multipliers.astype(complex)) / self.period

    @property
    def max_multiplier(self) -> float:
        return float(np.abs(self.multipliers).max())

    @property
    def stable(self) -> bool:
        return self.max_multiplier <= 1.0 + 1e-7


def _frozen_equilibrium(fr: RotatingFrame, Om: float) -> NDArray:
    """Equilibrium of the rotating-frame equations frozen at t = 0 (a starting guess for shooting)."""
    try:
        return _solve_equilibrium(fr, Om, np.zeros(fr.n))
    except ValueError:
        return np.zeros(fr.n)


def floquet(model: ArmModel, hub_speed: float, hub: Hub = "prescribed", *, rtol: float = 1e-10,
            atol: float = 1e-12, max_newton: int = 20) -> FloquetResult:
    """Floquet analysis of steady rotation on an anisotropic base (S1 != S2).

    In the rotating frame the base springs vary with 2 theta, so the equations are periodic with
    period pi / Omega (half a revolution; the multipliers over a revolution are the squares). The
    steady rotation is a periodic orbit (the base oscillates at 2 Omega), found by Newton shooting
    on the state and its variational equations integrated together by CVODES; the monodromy matrix
    is their fundamental matrix over one period along that orbit. |multiplier| > 1: unstable.
    For an isotropic base the multipliers equal exp(lambda T) of :func:`linearize`.
    """
    Om = _check_speed(hub_speed)
    if Om <= 0:
        raise ValueError(f"hub_speed={Om!r}: Floquet analysis needs a positive speed (period pi / Omega)")
    fr = _frame(model, _check_hub(hub))
    period = math.pi / Om
    n2 = 2 * fr.n
    z = ca.SX.sym("z", n2)
    Z = ca.SX.sym("Z", n2, n2)
    t = ca.SX.sym("t")
    zd = fr.ode(z, 0.0, Om, t)
    A = ca.jacobian(zd, z)
    F = ca.integrator("floquet", "cvodes", {"x": ca.vertcat(z, ca.vec(Z)), "t": t,
                                            "ode": ca.vertcat(zd, ca.vec(ca.mtimes(A, Z)))},
                      0.0, period, {"reltol": rtol, "abstol": atol, "max_num_steps": 10**7})
    # Newton shooting for the periodic orbit, from the frozen-time (t = 0) equilibrium, with step
    # halving. phi(0) = 0 (phi is cyclic); a prescribed hub also has phi' = 0; on a free hub
    # phi(T) = 0 asks for a mean hub speed of Omega.
    n = fr.n
    x = np.zeros(n2)
    x[:n] = _frozen_equilibrium(fr, Om)
    fixed = {fr.i_phi} | ({n + fr.i_phi} if fr.hub == "prescribed" else set())
    free = [i for i in range(n2) if i not in fixed]
    eye = np.eye(n2).ravel(order="F")

    def shoot(x0):
        out = np.array(F(x0=np.r_[x0, eye])["xf"]).ravel()
        return out[:n2] - x0, out[n2:].reshape((n2, n2), order="F")

    r, Mo = shoot(x)
    for _ in range(max_newton):
        if np.abs(r).max() <= 1e-10 * max(1e-3, np.abs(x).max()):
            break
        step = np.zeros(n2)
        step[free] = np.linalg.lstsq((Mo - np.eye(n2))[:, free], -r, rcond=None)[0]
        for _ in range(20):
            r_new, Mo_new = shoot(x + step)
            if np.abs(r_new).max() < np.abs(r).max():
                break
            step *= 0.5
        x, r, Mo = x + step, r_new, Mo_new
    else:
        raise ValueError(f"no periodic steady rotation found at hub_speed={Om:g} rad/s (shooting did not converge; "
                         f"residual {np.abs(r).max():.2e})")
    return FloquetResult(period=period, monodromy=Mo, multipliers=np.linalg.eigvals(Mo))


@dataclasses.dataclass(frozen=True)
class FloquetSweep:
    """Largest Floquet multiplier over hub speeds, and the unstable speed ranges."""

    hub_speeds: NDArray[np.float64]
    max_multiplier: NDArray[np.float64]
    growth: NDArray[np.float64]            # log(max |mu|) / period [1/s]
    unstable_ranges: list[tuple[float, float]]
    hub: str

    @property
    def no_orbit(self) -> NDArray[np.float64]:
        """Speeds where no periodic steady rotation was found."""
        return self.hub_speeds[np.isnan(self.max_multiplier)]


def floquet_sweep(model: ArmModel, hub_speeds: ArrayLike, hub: Hub = "prescribed", *, tol: float = 1e-5,
                  rtol: float = 1e-10, atol: float = 1e-12) -> FloquetSweep:
    """:func:`floquet` at each speed; speeds whose growth rate exceeds ``tol`` [1/s] are unstable.

    ``unstable_ranges`` lists (first, last) grid speeds of each run of unstable speeds. Where no
    periodic steady rotation exists (shooting fails near a resonance of the 2 Omega base forcing)
    the multiplier is nan; ``no_orbit`` lists those speeds.
    """
    speeds = np.asarray(hub_speeds, dtype=float).ravel()
    if speeds.size == 0 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
        raise ValueError("hub_speeds must be finite and > 0 [rad/s]")
    mu = np.full(speeds.size, np.nan)
    for i, s in enumerate(speeds):
        try:
            mu[i] = floquet(model, float(s), hub, rtol=rtol, atol=atol).max_multiplier
        except ValueError:
            pass                     # no periodic steady state (a forced resonance): reported as nan
    growth = np.log(mu) * speeds / math.pi
    bad = growth > tol
    ranges, start = [], None
    for i, b in enumerate(bad):
        if b and start is None:
            start = i
        if start is not None and (not b or i == bad.size - 1):
            end = i if b else i - 1
            ranges.append((float(speeds[start]), float(speeds[end])))
            start = None
    return FloquetSweep(hub_speeds=speeds, max_multiplier=mu, growth=growth, unstable_ranges=ranges, hub=hub)
