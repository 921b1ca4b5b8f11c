"""The rotating frame and the relative equilibria of steady rotation."""

from __future__ import annotations

from typing import Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from ..errors import AnalysisError, InvalidArgument
from ..model import ArmModel

Hub = Literal["prescribed", "free"]


def _check_speed(hub_speed: float) -> float:
    return _validate.real("hub_speed", hub_speed, unit="rad/s")


def _check_hub(hub: str) -> str:
    if hub not in ("prescribed", "free"):
        raise InvalidArgument(f"hub={hub!r}: allowed 'prescribed' (ideal drive holds the speed) or 'free' (torque-free spin)")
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


def _stack(value: ca.DM, n_points: int) -> NDArray[np.float64]:
    """A mapped CasADi output (rows, n_points * cols) as an array of shape (n_points, rows, cols)."""
    a = np.asarray(value)
    return a.reshape(a.shape[0], n_points, -1).transpose(1, 0, 2)


class RotatingFrame:
    """The model's equations in the hub-fixed frame at hub speed Omega.

    Coordinates h = ("r", "s" (base in hub axes / l; absent for a rigid base), "phi", "q1", ...),
    state z = (h, h'). ``hub="free"``: the input u is the torque T [N m]; ``"prescribed"``: the drive
    imposes phi'' = u [rad/s^2] and the other equations carry the reaction.

    ``ode(z, u, Omega, t)`` is the exact transformed ODE (any formulation; periodic in t for an
    anisotropic base), built on first use (it solves the transformed mass matrix symbolically and
    only the printed formulation and :func:`~armocp.linear.floquet` need it). ``second_order(h,
    Omega)`` gives the linearisation matrices (M, D, K) of the derived formulation's rotating-frame
    Lagrangian at (h, h' = 0), by automatic differentiation; :meth:`state_spaces` and
    :meth:`static_residuals` evaluate them at many speeds in one call (``casadi.Function.map``).

    Parameters
    ----------
    model : ArmModel
        The model (any base and formulation; ``second_order`` needs the derived formulation).
    hub : {"prescribed", "free"}
        Ideal drive (input: hub angular acceleration phi'' [rad/s^2]) or torque-free hub (input:
        torque T [N m]).

    Raises
    ------
    InvalidArgument
        ``hub`` is neither "prescribed" nor "free".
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
        # modal damping [kg m^2/s] on the q equations (zero without damping: skip the modal integrals)
        self.damping = np.zeros(n)
        if model.params.damping_ratio != 0.0:
            self.damping[self.i_q] = model.damping_coefficients
        self._ode: ca.Function | None = None
        self._ode_jac: ca.Function | None = None
        self._maps: dict[tuple[str, int], ca.Function] = {}

        # outputs: tip deflection [m], hub angle perturbation phi [rad], root moment [N m], base r, s [m]
        p = model.params
        d2 = np.array([s(0.0, 2) for s in model.mode_shapes])
        C = np.zeros((3 + n_base, 2 * n))
        C[0, n_base + 1:n] = p.length * model.tip_values
        C[1, n_base] = 1.0
        C[2, n_base + 1:n] = p.flexural_rigidity / p.length * d2
        if n_base:
            C[3, 0] = C[4, 1] = p.length
        self.C = C
        self.output_names = ("tip_deflection", "hub_angle", "root_moment") + (
            ("base_radial", "base_tangential") if n_base else ())

        self._second: ca.Function | None = None
        if model.formulation == "derived":
            # Lagrangian route (t = 0; the isotropic-base Lagrangian does not depend on t): the blocks
            # of its Hessian at h' = 0, differentiated in that order so that no block is formed twice
            h, hd, Om = ca.SX.sym("h", n), ca.SX.sym("h_dot", n), ca.SX.sym("Omega")
            gq, gdq, *_ = _frame_kinematics(model, h, hd, Om, ca.SX(0))
            L = model.lagrangian(gq, gdq, quadratic=True)
            zero = np.zeros(n)
            Lv = ca.gradient(L, hd)
            Lvv, Lvh = ca.jacobian(Lv, hd), ca.jacobian(Lv, h)
            Lh0 = ca.substitute(ca.gradient(L, h), hd, zero)
            blocks = [ca.jacobian(Lh0, h), ca.substitute(Lvh, hd, zero), ca.substitute(Lvv, hd, zero), Lh0]
            self._second = ca.Function("second_order", [h, Om], blocks, ["h", "Omega"], ["Lhh", "Lvh", "Lvv", "Lh"])

    # ------------------------------------------------------------------ the exact rotating-frame ODE
    @property
    def ode(self) -> ca.Function:
        """``ode(z, u, Omega, t) -> z'``: the exact rotating-frame ODE (built on first use, then kept)."""
        if self._ode is None:
            self._ode = self._build_ode()
        return self._ode

    def _build_ode(self) -> ca.Function:
        model, n, n_base = self.model, self.n, self.n_base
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
        if self.hub == "free":
            acc = ca.solve(Mh, ca.mtimes(S.T, f + model.input_matrix * u - ca.mtimes(M, cvec)))
        else:
            rhs = ca.mtimes(S.T, f - ca.mtimes(M, cvec))
            keep = [i for i in range(n) if i != n_base]
            acc_k = ca.solve(Mh[keep, keep], rhs[keep] - Mh[keep, n_base] * u)
            parts = [acc_k[i] for i in range(n - 1)]          # (CasADi reads an empty slice [:0] as [0])
            acc = ca.vertcat(*parts[:n_base], u, *parts[n_base:])
        z = ca.vertcat(h, hd)
        return ca.Function("rot_ode", [z, u, Om, t], [ca.vertcat(hd, acc)], ["z", "u", "Omega", "t"], ["z_dot"])

    def _jacobian_function(self) -> ca.Function:
        """(A, B, z') of the exact ODE at (z, u = 0, Omega, t = 0): the printed formulation's linearisation."""
        if self._ode_jac is None:
            z, Om = ca.SX.sym("z", 2 * self.n), ca.SX.sym("Omega")
            u = ca.SX.sym("u")
            zd = self.ode(z, u, Om, 0.0)
            A, B, zd = ca.substitute([ca.jacobian(zd, z), ca.jacobian(zd, u), zd], [u], [ca.SX(0)])
            self._ode_jac = ca.Function("rot_jac", [z, Om], [A, B, zd], ["z", "Omega"], ["A", "B", "z_dot"])
        return self._ode_jac

    # ------------------------------------------------------------------ evaluation at many speeds
    def _mapped(self, what: str, n_points: int) -> ca.Function:
        key = (what, n_points)
        if key not in self._maps:
            f = self._second if what == "second" else self._jacobian_function()
            self._maps[key] = f if n_points == 1 else f.map(n_points)
        return self._maps[key]

    def _points(self, h: ArrayLike, hub_speeds: ArrayLike) -> tuple[NDArray, NDArray]:
        H = np.atleast_2d(np.asarray(h, dtype=float))
        speeds = np.atleast_1d(np.asarray(hub_speeds, dtype=float)).ravel()
        if H.shape != (speeds.size, self.n):
            raise InvalidArgument(f"h must have shape ({speeds.size}, {self.n}) (one row of {self.coordinate_names} "
                                  f"per speed); got {H.shape}")
        return H, speeds

    def _second_blocks(self, H: NDArray, speeds: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """(L_hh, L_h'h, L_h'h', L_h) at (h, h' = 0), shapes (N, n, n) x 3 and (N, n)."""
        N = speeds.size
        Lhh, Lvh, Lvv, Lh = self._mapped("second", N)(H.T, speeds[None, :])
        return _stack(Lhh, N), _stack(Lvh, N), _stack(Lvv, N), np.asarray(Lh).T

    def _ode_blocks(self, H: NDArray, speeds: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """(A, B, z') of the exact ODE at (h, h' = 0), shapes (N, 2n, 2n), (N, 2n, 1), (N, 2n)."""
        N = speeds.size
        Z = np.hstack([H, np.zeros_like(H)])
        A, B, zd = self._mapped("ode", N)(Z.T, speeds[None, :])
        return _stack(A, N), _stack(B, N), np.asarray(zd).T

    def second_order(self, h: NDArray, Om: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """(M, D, K, L_h) at (h, h' = 0): M h'' + D h' + K h = B u to first order; L_h the static residual.

        Parameters
        ----------
        h : ndarray, shape (n,)
            Rotating-frame coordinates (``coordinate_names``).
        Om : float
            Hub speed [rad/s].

        Returns
        -------
        M, D, K : ndarray, shape (n, n)
            Mass, gyroscopic-plus-damping and stiffness matrices (SI per unit coordinate).
        L_h : ndarray, shape (n,)
            Gradient of the Lagrangian in h (zero at an equilibrium).

        Raises
        ------
        InvalidArgument
            The model has the printed formulation (no Lagrangian), or ``h`` does not have shape (n,).
        """
        if self._second is None:
            raise InvalidArgument("second_order needs the derived formulation (the printed equations have no Lagrangian)")
        H, speeds = self._points(h, Om)
        Lhh, Lvh, Lvv, Lh = self._second_blocks(H, speeds)
        D = Lvh[0] - Lvh[0].T + np.diag(self.damping)
        return Lvv[0], D, -Lhh[0], Lh[0]

    def state_spaces(self, h: ArrayLike, hub_speeds: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A, B) of the first-order system in z = (h, h') at N operating points, in one evaluation.

        Parameters
        ----------
        h : array, shape (N, n)
            Rotating-frame coordinates of each operating point (normally relative equilibria).
        hub_speeds : array, shape (N,)
            Hub speed of each point [rad/s].

        Returns
        -------
        A : ndarray, shape (N, 2n, 2n)
        B : ndarray, shape (N, 2n, 1)
            Input: torque T [N m] (free hub) or hub angular acceleration [rad/s^2] (prescribed hub).
        """
        H, speeds = self._points(h, hub_speeds)
        if self._second is None:
            A, B, _ = self._ode_blocks(H, speeds)
            return A, B
        return self._state_spaces_from(*self._second_blocks(H, speeds)[:3])

    def _state_spaces_from(self, Lhh: NDArray, Lvh: NDArray, Lvv: NDArray) -> tuple[NDArray, NDArray]:
        N, n = Lhh.shape[0], self.n
        M, K = Lvv, -Lhh
        D = Lvh - Lvh.transpose(0, 2, 1) + np.diag(self.damping)
        A = np.zeros((N, 2 * n, 2 * n))
        B = np.zeros((N, 2 * n, 1))
        A[:, :n, n:] = np.eye(n)
        if self.hub == "free":
            X = np.linalg.solve(M, np.concatenate([K, D, np.eye(n)[None, :, [self.i_phi]].repeat(N, 0)], axis=2))
            A[:, n:, :n], A[:, n:, n:], B[:, n:] = -X[:, :, :n], -X[:, :, n:2 * n], X[:, :, 2 * n:]
        else:
            k = [i for i in range(n) if i != self.i_phi]
            rows = [n + i for i in k]
            X = np.linalg.solve(M[:, k][:, :, k], np.concatenate([K[:, k], D[:, k], M[:, k][:, :, [self.i_phi]]], axis=2))
            A[:, rows, :n], A[:, rows, n:], B[:, rows] = -X[:, :, :n], -X[:, :, n:2 * n], -X[:, :, 2 * n:]
            B[:, n + self.i_phi, 0] = 1.0
        return A, B

    def state_space(self, h: NDArray, Om: float) -> tuple[NDArray, NDArray]:
        """(A, B) of the first-order system in z = (h, h') at the equilibrium h.

        Parameters
        ----------
        h : ndarray, shape (n,)
            Rotating-frame coordinates.
        Om : float
            Hub speed [rad/s].

        Returns
        -------
        A : ndarray, shape (2n, 2n)
        B : ndarray, shape (2n, 1)
        """
        A, B = self.state_spaces(np.reshape(h, (1, -1)), [Om])
        return A[0], B[0]

    def static_residuals(self, h: ArrayLike, hub_speeds: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Residuals of steady rotation at N points and their Jacobians (for Newton), over all coordinates.

        Parameters
        ----------
        h : array, shape (N, n)
            Rotating-frame coordinates.
        hub_speeds : array, shape (N,)
            Hub speeds [rad/s].

        Returns
        -------
        residual : ndarray, shape (N, n)
            Generalised forces of steady rotation (the derived formulation: dL/dh; the printed one:
            the accelerations); zero at a relative equilibrium.
        jacobian : ndarray, shape (N, n, n)
            Their derivatives in h.
        """
        H, speeds = self._points(h, hub_speeds)
        return self._residuals(H, speeds)[:2]

    def _residuals(self, H: NDArray, speeds: NDArray) -> tuple[NDArray, NDArray, tuple[NDArray, ...]]:
        """Residual, Jacobian and the blocks they came from (reused by the linearisation at the solution)."""
        n = self.n
        if self._second is None:
            A, B, zd = self._ode_blocks(H, speeds)
            return zd[:, n:], A[:, n:, :n], (A, B)
        blocks = self._second_blocks(H, speeds)
        return blocks[3], blocks[0], blocks

    def static_residual(self, h: NDArray, Om: float) -> tuple[NDArray, NDArray]:
        """Residual of steady rotation at h and its Jacobian (for Newton), over all coordinates.

        Parameters
        ----------
        h : ndarray, shape (n,)
        Om : float
            Hub speed [rad/s].

        Returns
        -------
        residual : ndarray, shape (n,)
        jacobian : ndarray, shape (n, n)
        """
        res, J = self.static_residuals(np.reshape(h, (1, -1)), [Om])
        return res[0], J[0]

    def _linearisations(self, blocks: tuple[NDArray, ...]) -> tuple[NDArray, NDArray]:
        """(A, B) from the blocks :meth:`_residuals` returned."""
        if self._second is None:
            return blocks[0], blocks[1]
        return self._state_spaces_from(*blocks[:3])


def _frame(model: ArmModel, hub: Hub) -> RotatingFrame:
    return model.cached(f"linear.rotating_frame.{hub}", lambda: RotatingFrame(model, hub))


def _newton(fr: RotatingFrame, speeds: NDArray, H0: NDArray, *, tol: float = 1e-11, max_iter: int = 50
            ) -> tuple[NDArray, NDArray, tuple[NDArray, ...]]:
    """Newton for the relative equilibria at all speeds at once.

    Returns the iterates (N, n), which of them converged (N,), and the blocks of the last evaluation
    (at the returned iterates: a converged row does not move afterwards), from which
    :meth:`RotatingFrame._linearisations` gives the state spaces without evaluating again.
    """
    H = np.array(H0, dtype=float)
    unknown = [i for i in range(fr.n) if i != fr.i_phi]      # phi is cyclic: any value is steady
    active = np.ones(speeds.size, bool)
    for it in range(max_iter + 1):
        res, J, blocks = fr._residuals(H, speeds)
        r = res[:, unknown]
        with np.errstate(invalid="ignore"):
            scale = np.maximum(1.0, np.abs(J).max(axis=(1, 2)) * np.maximum(1.0, np.abs(H).max(axis=1)))
            active &= ~(np.abs(r).max(axis=1) <= tol * scale)
        if not active.any() or it == max_iter:
            break
        Ju = J[active][:, unknown][:, :, unknown]
        try:
            step = np.linalg.solve(Ju, r[active][:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:                         # a singular Jacobian: that speed fails alone
            step = np.array([_solve_or_nan(a, b) for a, b in zip(Ju, r[active])])
        H[np.ix_(active, unknown)] -= step
    return H, ~active, blocks


def _solve_or_nan(a: NDArray, b: NDArray) -> NDArray:
    try:
        return np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        return np.full(b.shape, np.nan)


def _no_equilibrium(Om: float) -> AnalysisError:
    return AnalysisError(f"no relative equilibrium found at hub_speed={Om:g} rad/s (Newton did not converge): the "
                         "speed may be beyond a divergence (buckling) speed of the rotating arm")


def _solve_equilibria(fr: RotatingFrame, speeds: NDArray) -> tuple[NDArray, tuple[NDArray, ...]]:
    """Relative equilibria at every speed (N, n) and the blocks at them.

    Newton runs on all speeds at once from the undeflected arm; a speed where that fails is retried
    from the equilibrium of the speed before it (continuation), and raises AnalysisError if it fails again.
    """
    H, ok, blocks = _newton(fr, speeds, np.zeros((speeds.size, fr.n)))
    if ok.all():
        return H, blocks
    for i in np.flatnonzero(~ok):
        h, ok_i, _ = _newton(fr, speeds[i:i + 1], H[i - 1:i] if i > 0 else np.zeros((1, fr.n)))
        if not ok_i[0]:
            raise _no_equilibrium(float(speeds[i]))
        H[i] = h[0]
    return H, fr._residuals(H, speeds)[2]


def _solve_equilibrium(fr: RotatingFrame, Om: float, h0: NDArray, *, tol: float = 1e-11, max_iter: int = 50) -> NDArray:
    h, ok, _ = _newton(fr, np.array([float(Om)]), np.reshape(h0, (1, -1)), tol=tol, max_iter=max_iter)
    if not ok[0]:
        raise _no_equilibrium(Om)
    return h[0]


def equilibrium(model: ArmModel, hub_speed: float, hub: Hub = "prescribed") -> NDArray[np.float64]:
    """Relative equilibrium of steady rotation at hub_speed: rotating-frame coordinates h, shape (n,).

    The base is displaced radially by the centrifugal load of the arm (solved for, not assumed
    zero); the arm stays straight (no lateral load in steady rotation).

    Parameters
    ----------
    model : ArmModel
        A model with a rigid or isotropic base.
    hub_speed : float
        Steady hub speed Omega [rad/s].
    hub : {"prescribed", "free"}
        Ideal drive or torque-free hub.

    Returns
    -------
    ndarray, shape (n,)
        h ordered as ``RotatingFrame.coordinate_names``: base (r, s) / l, phi [rad], q_i.
    """
    Om = _check_speed(hub_speed)
    _check_isotropic(model, "equilibrium", [Om])
    fr = _frame(model, _check_hub(hub))
    return _solve_equilibrium(fr, Om, np.zeros(fr.n))


def _check_isotropic(model: ArmModel, what: str, speeds: ArrayLike = (1.0,)) -> None:
    p = model.params
    at_rest = np.all(np.asarray(speeds, dtype=float) == 0.0)     # at rest the frames coincide: LTI for any base
    if not p.rigid_base and p.S1 != p.S2 and not at_rest:
        raise InvalidArgument(f"{what} needs a rigid or isotropic base (S1 == S2); S1={p.S1:g}, S2={p.S2:g} makes steady "
                         "rotation periodic in the rotating frame: use armocp.floquet(model, hub_speed) instead")
