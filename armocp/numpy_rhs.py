"""A hand-written numpy right-hand side of the derived equations: the second, independent route.

The CasADi model differentiates the Lagrangian automatically. Here the same equations are
written out by hand with the projection (Newton-Euler) form of Lagrange's equations: for a
material point whose hub-frame velocity is v = J(g) g', the generalised inertia force is
J^T A, with A the hub-frame components of the inertial acceleration,

    A = J g'' + h,   h_radial     = -g'^T (d2u/dq2) g' - 2 theta' b' - theta'^2 a
                     h_tangential =  2 theta' a' - theta'^2 b,      h_out = 0,

(a = C + xi - u, b = cos(Psi) w: radial and in-plane lateral coordinates / l). Nothing here is
shared with :mod:`armocp.model` but the mode tables, so agreement of the two is a real check.
It also serves as the scipy right-hand side in ``benchmarks/``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .model import ArmModel
from .modes import cumulative_matrix, gauss_legendre

__all__ = ["NumpyRHS"]


class NumpyRHS:
    """x' = rhs(t, x) of ``model`` (derived formulation) in plain numpy, for scipy's ``solve_ivp``.

    Parameters
    ----------
    model : ArmModel
        The model whose equations are written out (its parameters, modes and nodes are used).
    torque : callable, optional
        Hub torque T(t) [N m] of time [s] (default: none, T = 0).
    """

    def __init__(self, model: ArmModel, torque: object = None) -> None:
        p = model.params
        self.model = model
        self.torque = torque
        xi, w = gauss_legendre(model.nodes)
        self.xi, self.w = xi, w
        self.Q = cumulative_matrix(model.nodes)
        shapes = model.mode_shapes
        self.P = np.stack([s(xi) for s in shapes], axis=1)
        self.D1 = np.stack([s(xi, 1) for s in shapes], axis=1)
        self.D2 = np.stack([s(xi, 2) for s in shapes], axis=1)
        self.mb_l2 = p.arm_mass * p.length**2
        self.cP, self.sP = math.cos(p.setting_angle), math.sin(p.setting_angle)
        n = model.n_dof
        self.hub = np.zeros((n, n))
        if not model.rigid_base:
            self.hub[0, 0] = self.hub[1, 1] = p.hub_mass * p.length**2
            self.spring = np.array([p.K_X, p.K_Y]) * p.length**2
        self.hub[model.i_theta, model.i_theta] = 0.5 * p.hub_mass * p.hub_radius**2
        self.EI_l = p.flexural_rigidity / p.length
        self.C = p.C
        self.rigid = model.rigid_base
        self.iq = model.i_q
        self.ith = model.i_theta
        self.tip = np.array([s(1.0) for s in shapes])            # Phi_i(1)
        self.tip_slope = np.array([s(1.0, 1) for s in shapes])   # Phi_i'(1)
        self.m_t_l2, self.J_t = p.tip_mass * p.length**2, p.tip_inertia
        if p.damping_ratio:
            self.damping = model.damping_coefficients        # a definition (modal damping), not a derivation
        else:
            self.damping = None

    def mass_and_force(self, x: NDArray[np.float64], T: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """M(g) and the right-hand side f + B T, with M g'' = f + B T.

        Parameters
        ----------
        x : ndarray, shape (n_states,)
            State (g, g').
        T : float
            Hub torque [N m].

        Returns
        -------
        M : ndarray, shape (n_dof, n_dof)
            Mass matrix [kg m^2 per unit coordinate].
        f : ndarray, shape (n_dof,)
            Generalised forces with the torque [N m per unit coordinate].
        """
        n = self.model.n_dof
        g, gd = x[:n], x[n:]
        q, qd = g[self.iq], gd[self.iq]
        th, thd = g[self.ith], gd[self.ith]
        w1 = self.D1 @ q
        w1d = self.D1 @ qd
        u = self.Q @ (0.5 * w1**2 + 0.125 * w1**4)
        U = self.Q @ ((w1 + 0.5 * w1**3)[:, None] * self.D1)          # du_k/dq, (K, N)
        Uqq = self.Q @ ((1.0 + 1.5 * w1**2) * w1d**2)                 # qd^T d2u_k/dq2 qd, (K,)
        a = self.C + self.xi - u
        ad = -(U @ qd)
        b = self.cP * (self.P @ q)
        bd = self.cP * (self.P @ qd)
        ct, st = math.cos(th), math.sin(th)
        K = self.xi.size
        Jx = np.zeros((K, n))
        Jy = np.zeros((K, n))
        Jz = np.zeros((K, n))
        if not self.rigid:
            Jx[:, 0], Jx[:, 1] = ct, st
            Jy[:, 0], Jy[:, 1] = -st, ct
        Jx[:, self.ith], Jy[:, self.ith] = -b, a
        Jx[:, self.iq] = -U
        Jy[:, self.iq] = self.cP * self.P
        Jz[:, self.iq] = self.sP * self.P
        hx = -Uqq - 2.0 * thd * bd - thd**2 * a
        hy = 2.0 * thd * ad - thd**2 * b
        W = self.w[:, None] * self.mb_l2
        M = self.hub + (Jx * W).T @ Jx + (Jy * W).T @ Jy + (Jz * W).T @ Jz
        f = -((Jx * W).T @ hx + (Jy * W).T @ hy)
        if self.m_t_l2 or self.J_t:
            self._add_payload(M, f, q, qd, thd, w1, w1d, ct, st)
        w2 = self.D2 @ q
        f[self.iq] -= self.EI_l * (((w2 * (1.0 + w1**2)) * self.w) @ self.D2 + ((w1 * w2**2) * self.w) @ self.D1)
        if not self.rigid:
            f[:2] -= self.spring * g[:2]
        if self.damping is not None:
            f[self.iq] -= self.damping * qd
        f[self.ith] += T
        return M, f

    def _add_payload(self, M: NDArray[np.float64], f: NDArray[np.float64], q: NDArray[np.float64],
                     qd: NDArray[np.float64], thd: float, w1: NDArray[np.float64], w1d: NDArray[np.float64],
                     ct: float, st: float) -> None:
        """Add the payload's inertia to M and f (in place): a point mass at the tip, whose J and h are
        those of the span's points at xi = 1, and a rotary inertia whose two angular rates,
        theta' + cos(Psi) phi' and sin(Psi) phi' (phi = s + s^3/6, s = w'(1)), are time derivatives
        of functions of g, so that their inertia force is J_t J_k^T (J_k g'' + J_k' g')."""
        n = self.model.n_dof
        u = self.w @ (0.5 * w1**2 + 0.125 * w1**4)
        U = self.w @ ((w1 + 0.5 * w1**3)[:, None] * self.D1)
        Uqq = self.w @ ((1.0 + 1.5 * w1**2) * w1d**2)
        a, ad = self.C + 1.0 - u, -(U @ qd)
        b, bd = self.cP * (self.tip @ q), self.cP * (self.tip @ qd)
        jx, jy, jz = np.zeros(n), np.zeros(n), np.zeros(n)
        if not self.rigid:
            jx[0], jx[1], jy[0], jy[1] = ct, st, -st, ct
        jx[self.ith], jy[self.ith] = -b, a
        jx[self.iq], jy[self.iq], jz[self.iq] = -U, self.cP * self.tip, self.sP * self.tip
        hx = -Uqq - 2.0 * thd * bd - thd**2 * a
        hy = 2.0 * thd * ad - thd**2 * b
        M += self.m_t_l2 * (np.outer(jx, jx) + np.outer(jy, jy) + np.outer(jz, jz))
        f -= self.m_t_l2 * (jx * hx + jy * hy)
        slope, slope_rate = self.tip_slope @ q, self.tip_slope @ qd
        for k, c in ((0, self.cP), (1, self.sP)):
            jk = np.zeros(n)
            if k == 0:
                jk[self.ith] = 1.0
            jk[self.iq] = c * (1.0 + 0.5 * slope**2) * self.tip_slope
            M += self.J_t * np.outer(jk, jk)
            f -= self.J_t * jk * (c * slope * slope_rate**2)

    def __call__(self, t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """x' at (t, x), in the call convention of ``scipy.integrate.solve_ivp``.

        Parameters
        ----------
        t : float
            Time [s] (the torque's argument).
        x : ndarray, shape (n_states,)
            State (g, g').

        Returns
        -------
        ndarray, shape (n_states,)
            (g', g'') with g'' = M^-1 (f + B T).
        """
        T = 0.0 if self.torque is None else float(self.torque(t))
        M, f = self.mass_and_force(x, T)
        n = self.model.n_dof
        return np.concatenate([x[n:], np.linalg.solve(M, f)])
