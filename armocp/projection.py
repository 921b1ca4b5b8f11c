"""The node form's equations of motion in projection form: M = J^T W J and f = -J^T W h - dV/dg.

The kinetic energy of :func:`armocp.energies.node_energies` is a weighted sum of squared velocity
components, KE = 1/2 sum_k m_k |v_k|^2, each linear in the rates: v_k = J_k(g) g'. Lagrange's
equations of such an energy are the projection (Kane, Newton-Euler) form

    M(g) = sum_k m_k J_k^T J_k,        f(g, g') = -sum_k m_k J_k^T h_k - dV/dg,

with A_k = J_k g'' + h_k the acceleration of point k in the same components (here the hub frame,
so h_k holds the centripetal and Coriolis terms of the rotating frame and the curvature of the
axial shortening u(q)). These are the equations that the Euler-Lagrange step of
:class:`armocp.model.ArmModel` derives from the same energies by automatic differentiation (the
test suite compares the two to rounding); written this way each term is one dense product with a
constant table of the span's nodes, and the expression evaluates two to three times faster, its
Jacobian too (measured in benchmarks/bench_simulate.py), which is what simulation, shooting and
collocation spend their time on. The potential's gradient is still taken by automatic
differentiation of V.

Per point, in the hub frame (coordinates / l; a = C + xi - u, b = cos(Psi) w):

    J_radial     = ( cos th,  sin th, -b, -du/dq)        h_radial     = -q'^T (d2u/dq2) q' - 2 th' b' - th'^2 a
    J_tangential = (-sin th,  cos th,  a,  cos(Psi) Phi) h_tangential =  2 th' a' - th'^2 b
    J_out        = (      0,       0,  0,  sin(Psi) Phi) h_out        =  0

(the base columns drop out for a rigid base). The sums over the span are taken block by block: the
hub angle's cosine and sine are the same at every point, so the base's rows of sum m J^T J and of
sum m J^T h are sums over the nodes turned by theta, the out-of-plane and tangential P^T m P is a
constant, and only the (q, q) block needs the product U^T diag(m) U. The payload adds the tip as a point of mass m_t and
two angular rates, theta' + cos(Psi) phi' and sin(Psi) phi' with phi = s + s^3/6, s = w'(1), which are
time derivatives of functions of g like the points' coordinates (see :func:`~armocp.energies.tip_kinetic`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .energies import mode_tables
from .modes import cumulative_matrix, gauss_legendre

if TYPE_CHECKING:
    from .model import ArmModel

__all__ = ["projection_equations"]


def projection_equations(model: ArmModel, g: Any, gd: Any, potential: Any) -> tuple[Any, Any]:
    """M(g) and f(g, g') of M g'' = f + B T (without damping and torque), in projection form.

    Parameters
    ----------
    model : ArmModel
        The model (derived formulation; its parameters, modes, basis and nodes).
    g : MX or SX, shape (n_dof,)
        Generalised coordinates (a symbol).
    gd : MX or SX, shape (n_dof,)
        Their rates [1/s] (a symbol).
    potential : MX or SX
        The potential energy V(g) [J] (:func:`~armocp.energies.node_energies`), differentiated here.

    Returns
    -------
    M : MX or SX, shape (n_dof, n_dof)
        Mass matrix [kg m^2 per unit coordinate].
    f : MX or SX, shape (n_dof,)
        Generalised inertia and potential forces [N m per unit coordinate].
    """
    p = model.params
    l = p.length
    n, n_q = model.n_dof, model.n_modes
    n_pre = n - n_q                                  # base (if compliant) and theta come first
    th, thd = g[model.i_theta], gd[model.i_theta]
    q, qd = g[model.i_q], gd[model.i_q]
    xi, wq = gauss_legendre(model.nodes)
    P, D1, _ = mode_tables(model, xi)
    Q = cumulative_matrix(model.nodes)
    cP, sP = math.cos(p.setting_angle), math.sin(p.setting_angle)
    ct, st = ca.cos(th), ca.sin(th)

    w1, w1d = ca.mtimes(ca.DM(D1), q), ca.mtimes(ca.DM(D1), qd)
    w1sq = w1 * w1                                               # products, not powers: pow() is slow
    shortening = w1sq * (0.5 + 0.125 * w1sq)                     # u' (d/dxi) of the shortening
    slope_factor = w1 * (1.0 + 0.5 * w1sq)                       # d(u')/d(w1)
    curvature = (1.0 + 1.5 * w1sq) * (w1d * w1d)                 # q'^T d2(u')/dq2 q'
    dshort = ca.repmat(slope_factor, 1, n_q) * ca.DM(D1)          # d(u')/dq at the nodes, (K, N)

    def rows(a: Any, b: Any, U: Any, Uqq: Any, phi: Any, count: int) -> tuple[Any, Any, Any, Any]:
        """The radial and tangential Jacobian rows and accelerations of ``count`` points."""
        one = ca.DM.ones(count, 1)
        base_r = [ct * one, st * one] if not model.rigid_base else []
        base_t = [-st * one, ct * one] if not model.rigid_base else []
        ad, bd = -ca.mtimes(U, qd), cP * ca.mtimes(phi, qd)
        J_r = ca.horzcat(*base_r, -b, -U)
        J_t = ca.horzcat(*base_t, a, cP * phi)
        h_r = -Uqq - 2.0 * thd * bd - thd**2 * a
        h_t = 2.0 * thd * ad - thd**2 * b
        return J_r, J_t, h_r, h_t

    # the span's nodes, block by block: J_r = (c, s, -b, -U), J_t = (-s, c, a, cos(Psi) P) with c, s
    # the hub angle's cosine and sine, constant along the span, so the base's rows of sum m J^T J are
    # sums over the nodes, and only the (q, q) block needs U^T diag(m) U
    U = ca.mtimes(ca.DM(Q), dshort)
    a = ca.DM(p.C + xi) - ca.mtimes(ca.DM(Q), shortening)
    b, bd = cP * ca.mtimes(ca.DM(P), q), cP * ca.mtimes(ca.DM(P), qd)
    h_r = -ca.mtimes(ca.DM(Q), curvature) - 2.0 * thd * bd - thd**2 * a
    h_t = -2.0 * thd * ca.mtimes(U, qd) - thd**2 * b
    mass = p.arm_mass * l**2 * wq                                # the nodes' masses [kg] times l^2
    m = ca.DM(mass)
    mU, ma, mb, mh_r, mh_t = ca.repmat(m, 1, n_q) * U, m * a, m * b, m * h_r, m * h_t
    M_tq = ca.mtimes(mb.T, U) + cP * ca.mtimes(ma.T, ca.DM(P))  # (theta, q)
    M_flex = ca.blockcat([[ca.dot(b, mb) + ca.dot(a, ma), M_tq],
                          [M_tq.T, ca.mtimes(U.T, mU)]])
    f_flex = ca.vertcat(ca.dot(b, mh_r) - ca.dot(a, mh_t), ca.mtimes(U.T, mh_r) - cP * ca.mtimes(ca.DM(P).T, mh_t))
    M_const = np.zeros((n, n))
    M_const[n_pre:, n_pre:] = P.T @ (mass[:, None] * P)          # (cos^2 + sin^2)(Psi) P^T m P: out of plane too
    if model.rigid_base:
        M, f = M_flex, f_flex
    else:
        r_r = ca.horzcat(-ca.sum1(mb), -ca.sum1(mU))             # sum m (-b, -U)
        r_t = ca.horzcat(ca.sum1(ma), cP * ca.DM(mass @ P).T)    # sum m (a, cos(Psi) P)
        M_base = ca.vertcat(ct * r_r - st * r_t, st * r_r + ct * r_t)
        M = ca.blockcat([[ca.DM.zeros(2, 2), M_base], [M_base.T, M_flex]])
        f_r, f_t = ca.sum1(mh_r), ca.sum1(mh_t)
        f = ca.vertcat(-(ct * f_r - st * f_t), -(st * f_r + ct * f_t), f_flex)
        M_const[0, 0] = M_const[1, 1] = mass.sum()                # sum m (c^2 + s^2)

    # the hub: constant inertia, no h
    if not model.rigid_base:
        M_const[0, 0] += p.hub_mass * l**2
        M_const[1, 1] += p.hub_mass * l**2
    M_const[model.i_theta, model.i_theta] += 0.5 * p.hub_mass * p.hub_radius**2

    if p.has_payload:
        W = ca.DM(wq).T
        tip, tip_slope = model._tip_values
        u_tip = ca.mtimes(W, shortening)
        a_t = p.C + 1.0 - u_tip
        b_t = cP * ca.dot(ca.DM(tip), q)
        jr, jt, hr, ht = rows(a_t, b_t, ca.mtimes(W, dshort), ca.mtimes(W, curvature), ca.DM(tip).T, 1)
        mt = p.tip_mass * l**2
        M = M + mt * (ca.mtimes(jr.T, jr) + ca.mtimes(jt.T, jt))
        f = f - mt * (jr.T * hr + jt.T * ht)
        j_out = np.r_[np.zeros(n_pre), sP * tip]
        M_const += mt * np.outer(j_out, j_out)
        s, sd = ca.dot(ca.DM(tip_slope), q), ca.dot(ca.DM(tip_slope), qd)
        e_theta = np.zeros((n, 1))
        e_theta[model.i_theta] = 1.0
        for c, hub in ((cP, True), (sP, False)):          # the payload's two angular rates
            jk = ca.vertcat(ca.DM.zeros(n_pre, 1), c * (1.0 + 0.5 * s**2) * ca.DM(tip_slope))
            if hub:
                jk = jk + ca.DM(e_theta)
            M = M + p.tip_inertia * ca.mtimes(jk, jk.T)
            f = f - p.tip_inertia * jk * (c * s * sd**2)

    M = M + ca.DM(M_const)
    f = f - ca.gradient(potential, g)
    return M, f
