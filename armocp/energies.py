"""The energies of the hub-arm-base model, from which ``formulation="derived"`` builds its Lagrangian.

Kinetic and potential energy [J] of a state (g, g') as CasADi expressions, in the two forms of
``span_integrals`` (:func:`energies`: precomputed integrals over a monomial basis of the axial
shortening; :func:`node_energies`: quadrature sums over the span's nodes), the kinetic energy of a
tip payload (:func:`tip_kinetic`), and the modal damping force that the equations subtract
(:func:`damping_force`). Each function takes the :class:`~armocp.model.ArmModel` first, for its
parameters, assumed modes, quadrature nodes and coordinate layout; the model calls them while it is
built (docs/guide/model.md derives the energies).

The model keeps ``_energies`` and ``_shortening_basis`` as methods that a subclass may override
(notebooks/04_model_fidelity.ipynb does, to carry the slope expansion further): :func:`energies`
takes the monomial basis from ``model._shortening_basis``, so such an override is used.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .modes import cumulative_matrix, gauss_legendre

if TYPE_CHECKING:  # pragma: no cover
    from .model import ArmModel

__all__ = ["damping_force", "energies", "mode_tables", "node_energies", "shortening_basis", "split", "tip_kinetic"]


def mode_tables(model: ArmModel, xi: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """The assumed modes and their first two derivatives at the span positions ``xi``.

    Parameters
    ----------
    model : ArmModel
        The model (its :attr:`~armocp.model.ArmModel.mode_shapes`).
    xi : ndarray, shape (K,)
        Span positions xi = s/l [-].

    Returns
    -------
    P, D1, D2 : ndarray, shape (K, N)
        Phi_i(xi), Phi_i'(xi) and Phi_i''(xi), one column per mode.
    """
    return tuple(np.stack([s(xi, k) for s in model.mode_shapes], axis=1) for k in (0, 1, 2))


def split(model: ArmModel, g: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """The parts (X, Y, theta, q) of the generalised coordinates, or of their rates.

    Parameters
    ----------
    model : ArmModel
        The model (its coordinate layout; a rigid base has no X, Y).
    g : SX or MX, shape (n_dof,)
        Generalised coordinates g (or their rates g').

    Returns
    -------
    X, Y, theta, q : SX or MX
        The base coordinates X/l, Y/l (zero for a rigid base), the hub angle and the modal
        coordinates, shape (N,).
    """
    if model.rigid_base:
        zero = type(g)(0)
        return zero, zero, g[model.i_theta], g[model.i_q]
    return g[0], g[1], g[model.i_theta], g[model.i_q]


def energies(model: ArmModel, g: ca.SX, gd: ca.SX, *, quadratic: bool = False) -> tuple[ca.SX, ca.SX]:
    """Kinetic and potential energy [J] of the state (g, g').

    A material point at xi has, in the hub frame, radial coordinate a = C + xi - u and in-plane
    lateral coordinate b = cos(Psi) w (both / l), out-of-plane sin(Psi) w. Its velocity is linear in
    nu = (V_radial, V_tangential, theta', q') with V the base velocity rotated into the hub frame:

        v_radial     = V_r - theta' b - (du/dq) q'
        v_tangential = V_t + theta' a + cos(Psi) Phi q'
        v_out        = sin(Psi) Phi q'

    so the arm's kinetic energy is 1/2 m_b l^2 nu^T M_r(q) nu with M_r the span integral of the
    products of these coefficients. Writing it in this quadratic form before the automatic
    differentiation keeps the expressions small; it is the same energy as 1/2 int rho A |R_P'|^2.

    Parameters
    ----------
    model : ArmModel
        The model; with ``span_integrals="nodes"`` (and not ``quadratic``) the energies are
        :func:`node_energies`.
    g : SX or MX, shape (n_dof,)
        Generalised coordinates.
    gd : SX or MX, shape (n_dof,)
        Their rates [1/s].
    quadratic : bool
        Keep only the quadratic part of the axial shortening u (see
        :meth:`~armocp.model.ArmModel.lagrangian`).

    Returns
    -------
    kinetic, potential : SX or MX
        Kinetic and potential energy [J].
    """
    if model.span_integrals == "nodes" and not quadratic:
        return node_energies(model, g, gd)
    p = model.params
    l, mb = p.length, p.arm_mass
    X, Y, th, q = split(model, g)
    Xd, Yd, thd, qd = split(model, gd)
    xi, wq = gauss_legendre(model.nodes)
    Q = cumulative_matrix(model.nodes)
    P, D1, D2 = mode_tables(model, xi)
    cP = math.cos(p.setting_angle)

    w1 = ca.mtimes(D1, q)
    w2 = ca.mtimes(D2, q)
    c = p.C + xi                                                             # a = c - u
    Mpp = (P.T * wq) @ P                                                     # int Phi_i Phi_j
    # the monomial form: precomputed integrals over a monomial basis of u (the span quadrature is
    # done once in numpy; the expressions carry no per-node terms)
    alphas, Cu = model._shortening_basis(D1, Q, degrees=(2,) if quadratic else (2, 4))
    m = ca.vertcat(*[math.prod(q[i] for i in alpha) for alpha in alphas])   # monomials of q
    dm = ca.jacobian(m, q)                                                   # (n_m, N)
    WCu = wq @ Cu
    G = (Cu.T * wq) @ Cu                                  # int u_a u_b over the monomials
    int_a = float(wq @ c) - ca.dot(WCu, m)
    int_b = cP * ca.dot(wq @ P, q)
    int_aa = float(wq @ c**2) - 2 * ca.dot((wq * c) @ Cu, m) + ca.bilin(G, m, m)
    m_r_q = -ca.mtimes(WCu[None, :], dm)
    m_theta_q = cP * (ca.mtimes(ca.mtimes(q.T, (P.T * wq) @ Cu), dm)
                      + ((wq * c) @ P)[None, :] - ca.mtimes(m.T, (Cu.T * wq) @ P))
    m_q_q = ca.mtimes(dm.T, ca.mtimes(G, dm)) + Mpp
    int_bb = cP**2 * ca.bilin(Mpp, q, q)
    if quadratic:
        # drop the parts of degree >= 3 in (q, q') alone: zero second derivatives at q = 0
        int_aa = float(wq @ c**2) - 2 * ca.dot((wq * c) @ Cu, m)
        m_theta_q = cP * ca.DM(((wq * c) @ P)[None, :])
        m_q_q = ca.DM(Mpp)
    m_r_theta = -int_b                                       # V_r-theta'
    m_t_theta = int_a                                        # V_t-theta'
    m_t_q = cP * (wq @ P)[None, :]                           # V_t-q' (constant)
    m_theta_theta = int_aa + int_bb

    ct, st = ca.cos(th), ca.sin(th)
    Vr = Xd * ct + Yd * st
    Vt = Yd * ct - Xd * st
    quad = (Vr**2 + Vt**2
            + 2 * Vr * (m_r_theta * thd + ca.mtimes(m_r_q, qd))
            + 2 * Vt * (m_t_theta * thd + ca.mtimes(ca.DM(m_t_q), qd))
            + m_theta_theta * thd**2 + 2 * thd * ca.mtimes(m_theta_q, qd)
            + ca.mtimes(qd.T, ca.mtimes(m_q_q, qd)))
    kinetic_arm = 0.5 * mb * l**2 * quad
    kinetic_hub = 0.5 * p.hub_mass * l**2 * (Xd**2 + Yd**2) + 0.25 * p.hub_mass * p.hub_radius**2 * thd**2
    kinetic_tip = 0.0
    if p.has_payload:           # u(1) over the same monomials: the full span integral instead of Q's rows
        u_tip = ca.dot(ca.DM(model._shortening_basis(D1, wq[None, :], degrees=(2,) if quadratic else (2, 4))[1].ravel()), m)
        kinetic_tip = tip_kinetic(model, Vr, Vt, thd, q, qd, u_tip, ca.dot(ca.gradient(u_tip, q), qd), quadratic)
    bending = 0.5 * p.flexural_rigidity / l * ca.dot(wq, w2**2 + (w1 * w2) ** 2)
    springs = 0.0 if model.rigid_base else 0.5 * l**2 * (p.K_X * X**2 + p.K_Y * Y**2)
    return kinetic_arm + kinetic_hub + kinetic_tip, bending + springs


def node_energies(model: ArmModel, g: ca.SX | ca.MX, gd: ca.SX | ca.MX) -> tuple[ca.SX | ca.MX, ca.SX | ca.MX]:
    """Kinetic and potential energy [J] as quadrature sums over the span's nodes (any number of modes).

    The same energy as the monomial form of :func:`energies`, written with the velocity of each
    node: in the hub frame, with V the base velocity rotated into it,

        v_radial     = V_r - theta' b - u',     v_tangential = V_t + theta' (c - u) + cos(Psi) w',
        v_out        = sin(Psi) w',             KE_arm = 1/2 m_b l^2 sum_k W_k |v_k|^2,

    u = Q (w'^2/2 + w'^4/8) and u' = Q ((w' + w'^3/2) w'_t) at the nodes (Q: the cumulative
    integration matrix). Every span quantity is a dense matrix product with a constant table, so
    with MX symbols the expression is a few dozen matrix operations whatever the number of nodes
    and modes, and its derivatives (by automatic differentiation) are too.

    Parameters
    ----------
    model : ArmModel
        The model.
    g : SX or MX, shape (n_dof,)
        Generalised coordinates.
    gd : SX or MX, shape (n_dof,)
        Their rates [1/s].

    Returns
    -------
    kinetic, potential : SX or MX
        Kinetic and potential energy [J].
    """
    p = model.params
    l, mb = p.length, p.arm_mass
    X, Y, th, q = split(model, g)
    Xd, Yd, thd, qd = split(model, gd)
    xi, wq = gauss_legendre(model.nodes)
    P, D1, D2 = (ca.DM(a) for a in mode_tables(model, xi))
    Q, W = ca.DM(cumulative_matrix(model.nodes)), ca.DM(wq)
    cP, sP = math.cos(p.setting_angle), math.sin(p.setting_angle)
    w1, w1d, w2 = ca.mtimes(D1, q), ca.mtimes(D1, qd), ca.mtimes(D2, q)
    u = ca.mtimes(Q, 0.5 * w1**2 + 0.125 * w1**4)
    ud = ca.mtimes(Q, (w1 + 0.5 * w1**3) * w1d)
    b, wd = cP * ca.mtimes(P, q), ca.mtimes(P, qd)
    ct, st = ca.cos(th), ca.sin(th)
    Vr, Vt = Xd * ct + Yd * st, Yd * ct - Xd * st
    v_r = Vr - thd * b - ud
    v_t = Vt + thd * (ca.DM(p.C + xi) - u) + cP * wd
    kinetic_arm = 0.5 * mb * l**2 * ca.dot(W, v_r**2 + v_t**2 + (sP * wd) ** 2)
    kinetic_hub = 0.5 * p.hub_mass * l**2 * (Xd**2 + Yd**2) + 0.25 * p.hub_mass * p.hub_radius**2 * thd**2
    kinetic_tip = 0.0
    if p.has_payload:
        u_tip = ca.dot(W, 0.5 * w1**2 + 0.125 * w1**4)
        ud_tip = ca.dot(W, (w1 + 0.5 * w1**3) * w1d)
        kinetic_tip = tip_kinetic(model, Vr, Vt, thd, q, qd, u_tip, ud_tip, False)
    bending = 0.5 * p.flexural_rigidity / l * ca.dot(W, w2**2 + (w1 * w2) ** 2)
    springs = 0.0 if model.rigid_base else 0.5 * l**2 * (p.K_X * X**2 + p.K_Y * Y**2)
    return kinetic_arm + kinetic_hub + kinetic_tip, bending + springs


def tip_kinetic(model: ArmModel, Vr: Any, Vt: Any, thd: Any, q: Any, qd: Any, u: Any, ud: Any, quadratic: bool) -> Any:
    """Kinetic energy [J] of the payload at the tip.

    The tip's velocity is that of the span's material points at xi = 1 (:func:`node_energies`),
    with u = u(1), u' = u'(1) the tip's axial shortening and its rate. The payload's angular
    velocity is theta' e_z + phi' n, with phi = asin(w'(1)) ~ s + s^3/6 the slope angle of the
    tip (s = w'(1)) and n = cos(Psi) e_z - sin(Psi) e_t the normal of the bending plane, so
    |omega|^2 = (theta' + cos(Psi) phi')^2 + (sin(Psi) phi')^2 with phi' = s' (1 + s^2/2).
    ``quadratic``: keep the terms of degree <= 2 in (q, q') (as :func:`energies` does).

    Parameters
    ----------
    model : ArmModel
        The model (its payload and the assumed modes' tip values and slopes).
    Vr, Vt : SX or MX
        The base velocity rotated into the hub frame, radial and tangential (/ l) [1/s].
    thd : SX or MX
        The hub speed theta' [rad/s].
    q, qd : SX or MX, shape (N,)
        Modal coordinates and their rates [1/s].
    u, ud : SX or MX
        The tip's axial shortening u(1) [-] and its rate [1/s].
    quadratic : bool
        Keep the terms of degree <= 2 in (q, q') only.

    Returns
    -------
    SX or MX
        The payload's kinetic energy [J].
    """
    p = model.params
    l, cP, sP, a0 = p.length, math.cos(p.setting_angle), math.sin(p.setting_angle), p.C + 1.0
    tip, slope = ca.DM(model._tip_values[0]), ca.DM(model._tip_values[1])
    w, wd = ca.dot(tip, q), ca.dot(tip, qd)
    s, sd = ca.dot(slope, q), ca.dot(slope, qd)
    b = cP * w
    if quadratic:
        v2 = (Vr**2 + Vt**2 + 2 * Vr * (-thd * b - ud) + 2 * Vt * (thd * (a0 - u) + cP * wd)
              + thd**2 * (a0**2 - 2 * a0 * u + b**2) + 2 * thd * cP * a0 * wd + wd**2)
        omega2 = thd**2 + 2 * cP * thd * sd + sd**2
    else:
        v2 = (Vr - thd * b - ud) ** 2 + (Vt + thd * (a0 - u) + cP * wd) ** 2 + (sP * wd) ** 2
        phid = sd * (1 + 0.5 * s**2)
        omega2 = (thd + cP * phid) ** 2 + (sP * phid) ** 2
    return 0.5 * p.tip_mass * l**2 * v2 + 0.5 * p.tip_inertia * omega2


def shortening_basis(model: ArmModel, D1: NDArray[np.float64], Q: NDArray[np.float64], degrees: tuple[int, ...] = (2, 4)
                     ) -> tuple[list[tuple[int, ...]], NDArray[np.float64]]:
    """u/l = int_0^xi (w'^2/2 + w'^4/8) at the nodes as Cu m(q).

    m(q) are the monomials of degree 2 and 4 of the modal coordinates (``alphas``: index tuples),
    Cu (K, n_m) their coefficients: cumulative integrals of the products of mode slopes.

    Parameters
    ----------
    model : ArmModel
        The model (its number of modes N).
    D1 : ndarray, shape (K, N)
        The mode slopes Phi_i' at the K quadrature nodes.
    Q : ndarray, shape (K, K) or (1, K)
        The integration matrix: the cumulative one for u at the nodes, or the quadrature weights
        as one row for u(1).
    degrees : tuple of int
        The degrees kept, of (2, 4).

    Returns
    -------
    alphas : list of tuple of int
        The monomials, as tuples of mode indices.
    Cu : ndarray, shape (K, n_m) or (1, n_m)
        Their coefficients (one row per row of ``Q``).
    """
    n = model.n_modes
    alphas, columns = [], []
    for factor, degree in ((0.5, 2), (0.125, 4)):
        if degree not in degrees:
            continue
        for alpha in itertools.combinations_with_replacement(range(n), degree):
            counts = np.bincount(alpha, minlength=n)
            multinomial = math.factorial(degree) / math.prod(math.factorial(c) for c in counts)
            alphas.append(alpha)
            columns.append(factor * multinomial * (Q @ np.prod(D1[:, list(alpha)], axis=1)))
    return alphas, np.stack(columns, axis=1)


def damping_force(model: ArmModel, gd: ca.SX | ca.MX) -> ca.SX | ca.MX:
    """The modal damping force c_i q_i' that the equations of motion subtract from f.

    Parameters
    ----------
    model : ArmModel
        The model (its :attr:`~armocp.model.ArmModel.damping_coefficients`).
    gd : SX or MX, shape (n_dof,)
        The rates of the generalised coordinates [1/s].

    Returns
    -------
    SX or MX, shape (n_dof,)
        The damping force [N m per unit coordinate], zero but for the modal coordinates.
    """
    c = np.zeros(model.n_dof)
    if model.params.damping_ratio != 0.0:
        c[model.i_q] = model.damping_coefficients
    return ca.DM(c) * gd
