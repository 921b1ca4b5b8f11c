"""The hub-arm-base model as CasADi functions: M(g) g'' = f(g, g') + B T.

``formulation="derived"`` builds the Lagrangian from the energies of the seed paper and lets
CasADi do the Euler-Lagrange step:

* kinematics of eq. (1) (with the (3,3) entry of A(theta) equal to 1, as eq. (6) shows),
* axial shortening from the inextensibility condition, u/l = 1/2 int_0^xi (w'^2 + w'^4/4),
  the fourth-order expansion of eq. (10) (eq. (11) prints 1/2 for the inner 1/4; eq. (20) has 1/4),
* hub kinetic energy eq. (8), curvature energy eq. (17), base springs eq. (18), work T dtheta (27).

The kinetic energy is kept whole (no truncation in q beyond that of u), so energy is an exact
invariant of the equations. Integrals over the span use Gauss-Legendre quadrature with
precomputed mode values at the nodes and a spectral cumulative-integration matrix for u; the
number of nodes resolves the highest mode to machine precision.

``formulation="paper"`` encodes the printed eqs. (29)-(32) for one mode, with the unambiguous
typos corrected (see :data:`PAPER_CORRECTIONS` and docs/model.md).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Collection, Sequence
from typing import Any, Literal, TypeVar

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _validate
from .errors import InvalidArgument, InvalidType
from .modes import (
    ModeShape,
    cumulative_matrix,
    default_nodes,
    gauss_legendre,
    mode_shape,
    payload_mode_shape,
    validate_modes,
)
from .paper_equations import PAPER_CORRECTIONS as PAPER_CORRECTIONS
from .paper_equations import PAPER_FIXES as PAPER_FIXES
from .paper_equations import paper_equations
from .parameters import ArmParameters

__all__ = ["ArmModel", "PAPER_CORRECTIONS", "PAPER_FIXES"]

Formulation = Literal["derived", "paper"]
Basis = Literal["auto", "clamped_free", "payload"]
T = TypeVar("T")



class ArmModel:
    """Equations of motion of the flexible arm on a rotating hub with a compliant base.

    Parameters
    ----------
    params : ArmParameters
        Physical parameters (SI).
    modes : tuple of int
        Cantilever mode numbers used as assumed modes, e.g. ``(1,)`` or ``(1, 2, 3)``.
    formulation : {"derived", "paper"}
        ``"derived"``: Euler-Lagrange equations of the energies by automatic differentiation.
        ``"paper"``: eqs. (29)-(32) as printed (one mode only), unambiguous typos corrected.
    paper_fixes : collection of str
        With ``formulation="paper"``: repair some of the errors of :data:`PAPER_FIXES` too.
    nodes : int, optional
        Quadrature nodes along the span (derived formulation); the default resolves the highest mode.
    span_integrals : {"auto", "monomial", "nodes"}
        How the span integrals enter the expressions. "monomial": precomputed over a monomial basis of
        the axial shortening, as scalar (SX) expressions (compact for one or two modes; the basis grows
        like N^4). "nodes": quadrature sums over the span's nodes written as dense matrix operations
        (MX), whose graph does not grow with the modes or nodes, with a numerical (not symbolic)
        solve of M g'' = f + B T. Same equations; "auto" takes the one that simulates faster
        (monomial up to 2 modes, measured in benchmarks/bench_simulate.py).
    basis : {"auto", "clamped_free", "payload"}
        The assumed modes Phi_n: "clamped_free", the cantilever's (zero moment and shear at the tip);
        "payload", the exact modes of the clamped arm carrying its own tip payload
        (:func:`armocp.modes.payload_mode_shape`; the same as "clamped_free" without a payload).
        A tip payload, its rotary inertia above all, makes the cantilever's modes converge slowly
        (docs/model.md, "A payload at the tip"); "auto" takes "payload" when there is one.

    Raises
    ------
    InvalidType
        ``params`` is not :class:`ArmParameters`.
    InvalidArgument
        Bad ``modes``, an unknown ``formulation``, ``span_integrals`` or paper fix, paper fixes without
        ``formulation="paper"``, the printed equations with more than one mode or a payload, an unknown
        ``basis``, or ``nodes`` < 8.

    Notes
    -----
    Generalised coordinates g = (Xb, Yb, theta, q_1..q_N) with Xb = X/l, Yb = Y/l (dropped for a
    rigid base), w = v/l = sum q_i Phi_i(xi). The state is x = (g, g'); time is in seconds,
    M(g) is in kg m^2, the torque T in N m acts on theta alone.

    Examples
    --------
    >>> model = ArmModel(ArmParameters.paper(), modes=(1,))
    >>> model.state_names
    ('X', 'Y', 'theta', 'q1', 'X_dot', 'Y_dot', 'theta_dot', 'q1_dot')
    """

    def __init__(self, params: ArmParameters, modes: Sequence[int] = (1,),
                 formulation: Formulation = "derived", *, nodes: int | None = None,
                 span_integrals: Literal["auto", "monomial", "nodes"] = "auto",
                 paper_fixes: Collection[str] = (), basis: Basis = "auto") -> None:
        if not isinstance(params, ArmParameters):
            raise InvalidType(f"params must be ArmParameters, got {type(params).__name__}")
        self.params = params
        self.modes = validate_modes(modes)
        if formulation not in ("derived", "paper"):
            raise InvalidArgument(f"formulation={formulation!r}: allowed 'derived' or 'paper'")
        if formulation == "paper" and len(self.modes) != 1:
            raise InvalidArgument(f"formulation='paper' has one mode (eqs. 29-32); modes={self.modes!r}: use one mode")
        if formulation == "paper" and params.has_payload:
            raise InvalidArgument(f"formulation='paper' has no payload (eqs. 29-32); tip_mass={params.tip_mass!r}, "
                                  f"tip_inertia={params.tip_inertia!r}: use formulation='derived'")
        self.formulation: Formulation = formulation
        fixes = frozenset(paper_fixes)
        unknown = sorted(fixes - set(PAPER_FIXES))
        if unknown:
            raise InvalidArgument(f"paper_fixes={sorted(fixes)!r}: unknown {unknown}; allowed: {', '.join(PAPER_FIXES)}")
        if fixes and formulation != "paper":
            raise InvalidArgument("paper_fixes apply to formulation='paper' only")
        self.paper_fixes = fixes
        if nodes is None:
            nodes = default_nodes(self.modes)
        self.nodes = _validate.integer("nodes", nodes, low=8)
        if span_integrals not in ("auto", "monomial", "nodes"):
            raise InvalidArgument(f"span_integrals={span_integrals!r}: allowed 'auto', 'monomial', 'nodes'")
        if span_integrals == "auto":
            span_integrals = "monomial" if len(self.modes) <= 2 else "nodes"     # measured crossover
        self.span_integrals = span_integrals

        self.rigid_base = params.rigid_base
        n_modes = len(self.modes)
        names = ([] if self.rigid_base else ["X", "Y"]) + ["theta"] + [f"q{m}" for m in self.modes]
        self.coordinate_names: tuple[str, ...] = tuple(names)
        self.state_names: tuple[str, ...] = tuple(names + [f"{n}_dot" for n in names])
        self.n_dof = len(names)
        self.n_states = 2 * self.n_dof
        self.n_modes = n_modes
        self.i_theta = self.coordinate_names.index("theta")
        self.i_q = slice(self.i_theta + 1, self.n_dof)
        self.i_base = slice(0, 0 if self.rigid_base else 2)
        self.output_names: tuple[str, ...] = (
            "tip_deflection", "hub_angle", "hub_speed", "base_X", "base_Y", "root_moment")
        if basis not in ("auto", "clamped_free", "payload"):
            raise InvalidArgument(f"basis={basis!r}: allowed 'auto', 'clamped_free' or 'payload'")
        if basis == "auto":
            basis = "payload" if params.has_payload else "clamped_free"
        if basis == "payload" and formulation == "paper":
            raise InvalidArgument("basis='payload' needs formulation='derived' (eqs. 29-32 use the cantilever's mode)")
        self.basis: Basis = basis
        mu, j = params.tip_mass / params.arm_mass, params.tip_inertia / (params.arm_mass * params.length**2)
        #: the assumed modes Phi_n(xi), normalised to Phi_n(1) = 1 (see ``basis``)
        self.mode_shapes: tuple[ModeShape, ...] = tuple(
            payload_mode_shape(m, mu, j) if basis == "payload" else mode_shape(m) for m in self.modes)
        #: clamped-hub frequencies beta p_n^2 [rad/s] of the arm and its payload at rest (exact, whatever the basis)
        self.natural_frequencies = np.array([params.beta * payload_mode_shape(m, mu, j).p ** 2 for m in self.modes])
        #: the assumed modes' values and slopes at the tip, Phi_i(1) and Phi_i'(1), shape (2, N)
        self._tip_values = np.array([[float(s(1.0, k)) for s in self.mode_shapes] for k in (0, 1)])
        #: Phi_i(1): the tip deflection is l sum_i Phi_i(1) q_i [m] (1 for the cantilever's modes)
        self.tip_values: NDArray[np.float64] = self._tip_values[0].copy()

        # the node form is built from dense matrix operations (MX): the graph does not grow with the
        # number of nodes or modes; the monomial form and the printed equations are scalar (SX)
        sym = ca.MX if self.span_integrals == "nodes" and formulation == "derived" else ca.SX
        #: the symbol type of the model's functions: SX (scalar expressions) or MX (matrix operations)
        self.symbolic = sym
        g = sym.sym("g", self.n_dof)
        gd = sym.sym("g_dot", self.n_dof)
        T = sym.sym("T")
        self._g, self._gd, self._T = g, gd, T

        kinetic, potential = self._energies(g, gd)
        if formulation == "derived":
            lagrangian = kinetic - potential
            M = ca.hessian(lagrangian, gd)[0]
            momentum = ca.gradient(lagrangian, gd)
            f = ca.gradient(lagrangian, g) - ca.jtimes(momentum, g, gd)
        else:
            M, f = paper_equations(self, g, gd)
        damping = self._damping_force(gd)
        f = f - damping
        B = np.zeros(self.n_dof)
        B[self.i_theta] = 1.0
        self.input_matrix: NDArray[np.float64] = B

        #: objects derived from this model and kept with it (NLPs, rotating frames, Jacobians): see :meth:`cached`
        self._cache: dict[str, Any] = {}

        x = ca.vertcat(g, gd)
        self._x = x
        M = ca.simplify(M) if self.n_dof <= 4 and sym is ca.SX else M
        # a few dofs: a symbolic solve is cheap and fastest to evaluate; the MX form solves numerically
        gdd = ca.solve(M, f + B * T) if sym is ca.SX else ca.solve(M, f + B * T, "qr")
        self._xdot = ca.vertcat(gd, gdd)
        self._mass_expr, self._force_expr = M, f

        #: M(g) [kg m^2 per unit coordinate], shape (n_dof, n_dof)
        self.mass_matrix = ca.Function("mass_matrix", [g], [M], ["g"], ["M"])
        #: f(g, g') without the torque: M g'' = f + B T
        self.forces = ca.Function("forces", [g, gd], [f], ["g", "g_dot"], ["f"])
        #: x' = ode(x, T)
        self.ode = ca.Function("ode", [x, T], [self._xdot], ["x", "T"], ["x_dot"])
        energy = kinetic + potential
        #: total mechanical energy [J]
        self.energy = ca.Function("energy", [x], [energy], ["x"], ["E"])
        #: kinetic and potential energy [J]
        self.energy_parts = ca.Function("energy_parts", [x], [kinetic, potential], ["x"], ["KE", "PE"])
        #: power of the torque minus the damping dissipation [W]: dE/dt for the derived model
        self.power = ca.Function("power", [x, T], [T * gd[self.i_theta] - ca.dot(damping, gd)],
                                 ["x", "T"], ["P"])
        self.outputs = ca.Function("outputs", [x], [self._output_expr(x)], ["x"], ["y"])

    def cached(self, key: str, build: Callable[[], T]) -> T:
        """The object kept under ``key``, built by ``build()`` on the first request.

        The model's own store of what is derived from it and costly to rebuild: the NLPs of
        :mod:`armocp.ocp` (per mesh), the rotating frames of :mod:`armocp.linear`, Jacobians. The
        model is immutable, so what is derived from it stays valid.

        Parameters
        ----------
        key : str
            Name of the derived object, e.g. ``"ocp.motion_rows"``.
        build : callable
            Called without arguments to build it when it is not stored yet.

        Returns
        -------
        object
            The stored object.
        """
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    @staticmethod
    def state_names_for(params: ArmParameters, modes: Sequence[int]) -> tuple[str, ...]:
        """The state names a model of these parameters and modes has (without building it).

        Parameters
        ----------
        params : ArmParameters
            The parameters (a rigid base has no X, Y).
        modes : sequence of int
            The assumed modes.

        Returns
        -------
        tuple of str
            As :attr:`state_names` of ``ArmModel(params, modes)``.

        Raises
        ------
        InvalidArgument
            Bad ``modes``.
        """
        names = ([] if params.rigid_base else ["X", "Y"]) + ["theta"] + [f"q{m}" for m in validate_modes(modes)]
        return tuple(names + [f"{n}_dot" for n in names])

    # ------------------------------------------------------------------ energies
    def _mode_tables(self, xi: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        return tuple(np.stack([s(xi, k) for s in self.mode_shapes], axis=1) for k in (0, 1, 2))

    def _split(self, g: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        if self.rigid_base:
            zero = type(g)(0)
            return zero, zero, g[self.i_theta], g[self.i_q]
        return g[0], g[1], g[self.i_theta], g[self.i_q]

    def _energies(self, g: ca.SX, gd: ca.SX, *, quadratic: bool = False) -> tuple[ca.SX, ca.SX]:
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
        """
        if self.span_integrals == "nodes" and not quadratic:
            return self._node_energies(g, gd)
        p = self.params
        l, mb = p.length, p.arm_mass
        X, Y, th, q = self._split(g)
        Xd, Yd, thd, qd = self._split(gd)
        xi, wq = gauss_legendre(self.nodes)
        Q = cumulative_matrix(self.nodes)
        P, D1, D2 = self._mode_tables(xi)
        cP = math.cos(p.setting_angle)

        w1 = ca.mtimes(D1, q)
        w2 = ca.mtimes(D2, q)
        c = p.C + xi                                                             # a = c - u
        Mpp = (P.T * wq) @ P                                                     # int Phi_i Phi_j
        # the monomial form: precomputed integrals over a monomial basis of u (the span quadrature is
        # done once in numpy; the expressions carry no per-node terms)
        alphas, Cu = self._shortening_basis(D1, Q, degrees=(2,) if quadratic else (2, 4))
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
            u_tip = ca.dot(ca.DM(self._shortening_basis(D1, wq[None, :], degrees=(2,) if quadratic else (2, 4))[1].ravel()), m)
            kinetic_tip = self._tip_kinetic(Vr, Vt, thd, q, qd, u_tip, ca.dot(ca.gradient(u_tip, q), qd), quadratic)
        bending = 0.5 * p.flexural_rigidity / l * ca.dot(wq, w2**2 + (w1 * w2) ** 2)
        springs = 0.0 if self.rigid_base else 0.5 * l**2 * (p.K_X * X**2 + p.K_Y * Y**2)
        return kinetic_arm + kinetic_hub + kinetic_tip, bending + springs

    def _node_energies(self, g: ca.SX | ca.MX, gd: ca.SX | ca.MX) -> tuple[ca.SX | ca.MX, ca.SX | ca.MX]:
        """Kinetic and potential energy [J] as quadrature sums over the span's nodes (any number of modes).

        The same energy as the monomial form of :meth:`_energies`, written with the velocity of each
        node: in the hub frame, with V the base velocity rotated into it,

            v_radial     = V_r - theta' b - u',     v_tangential = V_t + theta' (c - u) + cos(Psi) w',
            v_out        = sin(Psi) w',             KE_arm = 1/2 m_b l^2 sum_k W_k |v_k|^2,

        u = Q (w'^2/2 + w'^4/8) and u' = Q ((w' + w'^3/2) w'_t) at the nodes (Q: the cumulative
        integration matrix). Every span quantity is a dense matrix product with a constant table, so
        with MX symbols the expression is a few dozen matrix operations whatever the number of nodes
        and modes, and its derivatives (by automatic differentiation) are too.
        """
        p = self.params
        l, mb = p.length, p.arm_mass
        X, Y, th, q = self._split(g)
        Xd, Yd, thd, qd = self._split(gd)
        xi, wq = gauss_legendre(self.nodes)
        P, D1, D2 = (ca.DM(a) for a in self._mode_tables(xi))
        Q, W = ca.DM(cumulative_matrix(self.nodes)), ca.DM(wq)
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
            kinetic_tip = self._tip_kinetic(Vr, Vt, thd, q, qd, u_tip, ud_tip, False)
        bending = 0.5 * p.flexural_rigidity / l * ca.dot(W, w2**2 + (w1 * w2) ** 2)
        springs = 0.0 if self.rigid_base else 0.5 * l**2 * (p.K_X * X**2 + p.K_Y * Y**2)
        return kinetic_arm + kinetic_hub + kinetic_tip, bending + springs

    def _tip_kinetic(self, Vr: Any, Vt: Any, thd: Any, q: Any, qd: Any, u: Any, ud: Any, quadratic: bool) -> Any:
        """Kinetic energy [J] of the payload at the tip.

        The tip's velocity is that of the span's material points at xi = 1 (:meth:`_node_energies`),
        with u = u(1), u' = u'(1) the tip's axial shortening and its rate. The payload's angular
        velocity is theta' e_z + phi' n, with phi = asin(w'(1)) ~ s + s^3/6 the slope angle of the
        tip (s = w'(1)) and n = cos(Psi) e_z - sin(Psi) e_t the normal of the bending plane, so
        |omega|^2 = (theta' + cos(Psi) phi')^2 + (sin(Psi) phi')^2 with phi' = s' (1 + s^2/2).
        ``quadratic``: keep the terms of degree <= 2 in (q, q') (as :meth:`_energies` does).
        """
        p = self.params
        l, cP, sP, a0 = p.length, math.cos(p.setting_angle), math.sin(p.setting_angle), p.C + 1.0
        tip, slope = ca.DM(self._tip_values[0]), ca.DM(self._tip_values[1])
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

    def _shortening_basis(self, D1: NDArray[np.float64], Q: NDArray[np.float64], degrees: tuple[int, ...] = (2, 4)
                          ) -> tuple[list[tuple[int, ...]], NDArray[np.float64]]:
        """u/l = int_0^xi (w'^2/2 + w'^4/8) at the nodes as Cu m(q).

        m(q) are the monomials of degree 2 and 4 of the modal coordinates (``alphas``: index tuples),
        Cu (K, n_m) their coefficients: cumulative integrals of the products of mode slopes.
        """
        n = self.n_modes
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

    @property
    def damping_coefficients(self) -> NDArray[np.float64]:
        """Modal damping c_i = 2 zeta omega_i m_i [kg m^2/s] of each mode, shape (N,).

        m_i = m_b l^2 int Phi_i^2 + m_t l^2 Phi_i(1)^2 + J_t Phi_i'(1)^2 is the modal mass with the
        payload, omega_i the clamped frequency of :attr:`natural_frequencies`.
        """
        p = self.params
        xi, wq = gauss_legendre(self.nodes)
        P = self._mode_tables(xi)[0]
        modal_mass = (p.arm_mass * p.length**2 * (wq @ P**2) + p.tip_mass * p.length**2 * self._tip_values[0] ** 2
                      + p.tip_inertia * self._tip_values[1] ** 2)
        return 2.0 * p.damping_ratio * self.natural_frequencies * modal_mass

    def _damping_force(self, gd: ca.SX | ca.MX) -> ca.SX | ca.MX:
        c = np.zeros(self.n_dof)
        if self.params.damping_ratio != 0.0:
            c[self.i_q] = self.damping_coefficients
        return ca.DM(c) * gd

    # ------------------------------------------------------------------ paper's eqs (29)-(32)
    # ------------------------------------------------------------------ outputs
    def _output_expr(self, x: ca.SX) -> ca.SX:
        p = self.params
        g = x[: self.n_dof]
        X, Y, th, q = self._split(g)
        d2_root = np.array([s(0.0, 2) for s in self.mode_shapes])
        tip = p.length * ca.dot(ca.DM(self.tip_values), q)
        root_moment = p.flexural_rigidity / p.length * ca.dot(ca.DM(d2_root), q)
        return ca.vertcat(tip, th, x[self.n_dof + self.i_theta], p.length * X, p.length * Y, root_moment)

    # ------------------------------------------------------------------ numeric helpers
    def state(self, **values: float) -> NDArray[np.float64]:
        """A state vector with the named entries set (others zero), e.g. ``model.state(q1=0.01)``.

        ``X``/``Y`` are the dimensionless base coordinates X/l, Y/l like the state itself.

        Parameters
        ----------
        **values : float
            Entries by state name (see :attr:`state_names`): X, Y [-], theta [rad], q_i [-], and
            their rates [1/s, rad/s].

        Returns
        -------
        ndarray, shape (n_states,)

        Raises
        ------
        InvalidArgument
            A name that is not a state.
        """
        x = np.zeros(self.n_states)
        for name, value in values.items():
            if name not in self.state_names:
                raise InvalidArgument(f"unknown state {name!r}; allowed: {', '.join(self.state_names)}")
            x[self.state_names.index(name)] = float(value)
        return x

    def slope(self, q: ArrayLike, xi: ArrayLike | None = None) -> NDArray[np.float64]:
        """Largest |w'| over the span for each column of modal coordinates q (shape (N, n)).

        Parameters
        ----------
        q : array, shape (N,) or (N, n)
            Modal coordinates q_i [-] (one column per sample).
        xi : array, optional
            Span positions xi = s/l where the slope is evaluated (default: 201 points on [0, 1]).

        Returns
        -------
        ndarray, shape (n,)
            Largest |w'| (dimensionless slope) of each column.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float).T).T if np.ndim(q) == 1 else np.asarray(q, dtype=float)
        if xi is None:
            xi = np.linspace(0.0, 1.0, 201)
        D1 = np.stack([s(xi, 1) for s in self.mode_shapes], axis=1)
        return np.abs(D1 @ q).max(axis=0)

    def lagrangian(self, g: ca.SX, gd: ca.SX, *, quadratic: bool = False) -> ca.SX:
        """The Lagrangian KE - PE [J] as a CasADi expression of (g, g') (derived formulation).

        ``quadratic=True`` keeps only the quadratic part of the axial shortening u: the terms it drops
        are of fourth order in the modal coordinates, so the Lagrangian's second derivatives at q = 0
        (all that a linearisation about an undeflected arm needs) are unchanged, and the expression is
        much smaller for many modes.

        Parameters
        ----------
        g : SX or MX, shape (n_dof,)
            Generalised coordinates.
        gd : SX or MX, shape (n_dof,)
            Their rates [1/s].
        quadratic : bool
            Keep only the quadratic part of the axial shortening.

        Returns
        -------
        SX or MX
            KE - PE [J].

        Raises
        ------
        InvalidArgument
            The model is ``formulation="paper"``.
        """
        if self.formulation != "derived":
            raise InvalidArgument("the printed equations (formulation='paper') have no Lagrangian here; "
                             "use formulation='derived'")
        kinetic, potential = self._energies(g, gd, quadratic=quadratic)
        return kinetic - potential

    def linear_matrices(self, x0: ArrayLike | None = None) -> tuple[NDArray[np.float64], ...]:
        """Mass, damping and stiffness matrices (M, D, K) of the linearisation at state x0 (default rest).

        M g'' + D g' + K g = B T to first order about x0, with D = -df/dg', K = -df/dg, all by
        automatic differentiation; shape (n_dof, n_dof) each. x0 should be an equilibrium.

        Parameters
        ----------
        x0 : array, shape (n_states,), optional
            The state to linearise about (default: at rest, all zero).

        Returns
        -------
        M, D, K : ndarray, shape (n_dof, n_dof)
            Mass [kg m^2], damping [kg m^2/s] and stiffness [N m] matrices, per unit of the
            (dimensionless) generalised coordinates.

        Raises
        ------
        InvalidArgument
            ``x0`` of the wrong shape.
        """
        x0 = np.zeros(self.n_states) if x0 is None else np.asarray(x0, dtype=float).ravel()
        if x0.shape != (self.n_states,):
            raise InvalidArgument(f"x0 must have shape ({self.n_states},)")
        def build() -> ca.Function:
            f = self.forces(self._g, self._gd)
            return ca.Function("linear", [self._x], [self._mass_expr, -ca.jacobian(f, self._gd), -ca.jacobian(f, self._g)])

        M, D, K = (np.array(v) for v in self.cached("model.linear_matrices", build)(x0))
        return M, D, K

    def dae(self) -> dict[str, ca.SX]:
        """Semi-explicit ODE for ``casadi.integrator``: {'x', 'p' (torque), 'ode'}.

        Returns
        -------
        dict of str to SX or MX
            ``x``: the state; ``p``: the torque T [N m]; ``ode``: x'.
        """
        return {"x": self._x, "p": self._T, "ode": self._xdot}

    def implicit_dae(self) -> dict[str, ca.SX]:
        """Index-1 DAE with the accelerations as algebraic states: x' = (g', a), 0 = M a - f - B T.

        For IDAS pass ``z0 = ode(x0, T)[n_dof:]`` as the guess and the options
        ``calc_ic=True, suppress_algebraic=True`` (with ``calc_ic=False`` IDASolve fails here).

        Returns
        -------
        dict of str to SX or MX
            ``x``: the state; ``z``: the accelerations g''; ``p``: the torque T [N m]; ``ode``: x';
            ``alg``: M g'' - f - B T.
        """
        a = self.symbolic.sym("g_ddot", self.n_dof)
        alg = ca.mtimes(self._mass_expr, a) - self._force_expr - self.input_matrix * self._T
        return {"x": self._x, "z": a, "p": self._T, "ode": ca.vertcat(self._gd, a), "alg": alg}

    def symbols(self) -> dict[str, ca.SX]:
        """The SX symbols and expressions behind the functions (g, g_dot, T, M, f, x, x_dot).

        Returns
        -------
        dict of str to SX or MX
            Keys ``g``, ``g_dot``, ``T``, ``M``, ``f``, ``x``, ``x_dot`` (MX for the node form, see
            :attr:`symbolic`).
        """
        return {"g": self._g, "g_dot": self._gd, "T": self._T, "M": self._mass_expr,
                "f": self._force_expr, "x": self._x, "x_dot": self._xdot}

    def __repr__(self) -> str:
        return (f"ArmModel(modes={self.modes}, formulation={self.formulation!r}, basis={self.basis!r}, "
                f"rigid_base={self.rigid_base}, n_states={self.n_states})")
