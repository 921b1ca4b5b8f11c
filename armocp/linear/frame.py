"""The rotating frame and the relative equilibria of steady rotation."""

from __future__ import annotations

from typing import Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from ..errors import AnalysisError, InvalidArgument
from ..model import ArmModel
from ..modes import mode_shape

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
    return model.cached(f"linear.rotating_frame.{hub}", lambda: RotatingFrame(model, hub))


def _solve_equilibrium(fr: RotatingFrame, Om: float, h0: NDArray, *, tol: float = 1e-11, max_iter: int = 50) -> NDArray:
    h = h0.copy()
    unknown = [i for i in range(fr.n) if i != fr.i_phi]      # phi is cyclic: any value is steady
    for _ in range(max_iter):
        res, J = fr.static_residual(h, Om)
        r = res[unknown]
        if np.abs(r).max() <= tol * max(1.0, np.abs(J).max() * max(1.0, np.abs(h).max())):
            return h
        h[unknown] -= np.linalg.solve(J[np.ix_(unknown, unknown)], r)
    raise AnalysisError(f"no relative equilibrium found at hub_speed={Om:g} rad/s (Newton did not converge): the "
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
        raise InvalidArgument(f"{what} needs a rigid or isotropic base (S1 == S2); S1={p.S1:g}, S2={p.S2:g} makes steady "
                         "rotation periodic in the rotating frame: use armocp.floquet(model, hub_speed) instead")
