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
number of nodes resolves the highest mode to machine precision. The energies are built in
:mod:`armocp.energies`; this module turns them into the equations of motion and their functions.

``formulation="paper"`` encodes the printed eqs. (29)-(32) for one mode, with the unambiguous
typos corrected (see :data:`PAPER_CORRECTIONS` and docs/guide/model.md).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Collection, Sequence
from typing import Any, Literal, TypeVar

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _validate
from .energies import damping_force, energies, mode_tables, shortening_basis, split
from .errors import InvalidArgument
from .modes import ModeShape, default_nodes, gauss_legendre, mode_shape, validate_modes
from .paper_equations import PAPER_CORRECTIONS as PAPER_CORRECTIONS
from .paper_equations import PAPER_FIXES as PAPER_FIXES
from .paper_equations import paper_equations
from .parameters import ArmParameters
from .payload_modes import payload_mode_shape
from .projection import projection_equations

__all__ = ["ArmModel", "PAPER_CORRECTIONS", "PAPER_FIXES"]

Formulation = Literal["derived", "paper"]
Basis = Literal["auto", "clamped_free", "payload"]
Equations = Literal["auto", "euler_lagrange", "projection"]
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
        Quadrature nodes along the span (derived formulation), 8 to 5000; the default resolves the highest
        mode.
    span_integrals : {"auto", "monomial", "nodes"}
        How the span integrals enter the expressions. "monomial": precomputed over a monomial basis of
        the axial shortening, as scalar (SX) expressions (compact for one or two modes; the basis grows
        like N^4). "nodes": quadrature sums over the span's nodes written as dense matrix operations
        (MX), whose graph does not grow with the modes or nodes, with a numerical (not symbolic)
        solve of M g'' = f + B T. Same equations; "auto" takes the one that simulates faster
        (monomial for one mode, measured in benchmarks/bench_simulate.py and bench_ocp_modes.py).
    basis : {"auto", "clamped_free", "payload"}
        The assumed modes Phi_n: "clamped_free", the cantilever's (zero moment and shear at the tip);
        "payload", the exact modes of the clamped arm carrying its own tip payload
        (:func:`armocp.payload_modes.payload_mode_shape`; the same as "clamped_free" without a payload).
        A tip payload, its rotary inertia above all, makes the cantilever's modes converge slowly
        (docs/guide/model.md, "A payload at the tip"); "auto" takes "payload" when there is one. The
        attribute ``basis`` is the one taken, ``requested_basis`` the one asked for.
    equations : {"auto", "euler_lagrange", "projection"}
        How the derived formulation turns the energies into M and f. "euler_lagrange": automatic
        differentiation of the Lagrangian (M its Hessian in g', f its gradient in g minus the
        rate of the momentum), the reference. "projection" (node form only): the same equations
        written as M = J^T W J, f = -J^T W h - dV/dg over the span's nodes
        (:mod:`armocp.projection`), two to three times cheaper to evaluate, Jacobian included;
        the tests hold it to the Euler-Lagrange equations to rounding. "auto": "projection" for the
        node form, "euler_lagrange" otherwise. The OCP's rigid-base twin keeps the choice; the
        richer models of a verification, with other modes, take "auto".

    Raises
    ------
    InvalidType
        ``params`` is not :class:`ArmParameters`.
    InvalidArgument
        Bad ``modes``, an unknown ``formulation``, ``span_integrals`` or paper fix, paper fixes without
        ``formulation="paper"``, the printed equations with more than one mode or a payload, an unknown
        ``basis``, ``nodes`` < 8, an unknown ``equations`` or "projection" without the node form.

    Warns
    -----
    RuntimeWarning
        ``nodes`` fewer than the default for these modes (:func:`armocp.modes.default_nodes`): the
        highest modes' span integrals are under-resolved.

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
                 paper_fixes: Collection[str] = (), basis: Basis = "auto",
                 equations: Equations = "auto") -> None:
        self.params = _validate.instance("params", params, ArmParameters)
        self.modes = validate_modes(modes)
        _validate.choice("formulation", formulation, ("derived", "paper"))
        if formulation == "paper" and len(self.modes) != 1:
            raise InvalidArgument(f"formulation='paper' with modes={self.modes!r} has more than one mode; allowed: one "
                                  "mode (eqs. 29-32), or formulation='derived'")
        if formulation == "paper" and params.has_payload:
            raise InvalidArgument(f"formulation='paper' with tip_mass={params.tip_mass!r}, tip_inertia="
                                  f"{params.tip_inertia!r} has a payload, which eqs. 29-32 do not; allowed: "
                                  "formulation='derived'")
        self.formulation: Formulation = formulation
        fixes = frozenset(paper_fixes)
        unknown = sorted(fixes - set(PAPER_FIXES))
        if unknown:
            raise InvalidArgument(f"paper_fixes={sorted(fixes)!r} has unknown fixes {unknown}; allowed: "
                                  f"{', '.join(PAPER_FIXES)}")
        if fixes and formulation != "paper":
            raise InvalidArgument(f"paper_fixes={sorted(fixes)!r} with formulation={formulation!r} is not used; allowed: "
                                  "paper_fixes with formulation='paper' only")
        self.paper_fixes = fixes
        if nodes is None:
            nodes = default_nodes(self.modes)
        self.nodes = _validate.integer("nodes", nodes, low=8, high=5000)     # 5000: ~0.2 GiB of span matrices
        if self.nodes < default_nodes(self.modes):
            warnings.warn(f"nodes={self.nodes} is fewer than the {default_nodes(self.modes)} that resolve mode "
                          f"{max(self.modes)} to machine precision: the span integrals of the highest modes (their "
                          "frequencies, to 1 % or more) are then the quadrature's, not the arm's", RuntimeWarning,
                          stacklevel=2)
        _validate.choice("span_integrals", span_integrals, ("auto", "monomial", "nodes"))
        if span_integrals == "auto":
            span_integrals = "monomial" if len(self.modes) == 1 else "nodes"     # measured crossover
        self.span_integrals = span_integrals
        _validate.choice("equations", equations, ("auto", "euler_lagrange", "projection"))
        node_form = span_integrals == "nodes" and formulation == "derived"
        if equations == "projection" and not node_form:
            raise InvalidArgument(f"equations='projection' with formulation={formulation!r}, span_integrals="
                                  f"{span_integrals!r} needs the node form; allowed: formulation='derived' with "
                                  "span_integrals='nodes'")
        if equations == "auto":
            equations = "projection" if node_form else "euler_lagrange"
        #: how M and f were obtained from the energies: "euler_lagrange" or "projection"
        self.equations: Equations = equations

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
        _validate.choice("basis", basis, ("auto", "clamped_free", "payload"))
        self.requested_basis: Basis = basis             # "auto" is resolved by the payload: copies at other ones keep it
        if basis == "auto":
            basis = "payload" if params.has_payload else "clamped_free"
        if basis == "payload" and formulation == "paper":
            raise InvalidArgument("basis='payload' needs formulation='derived' (eqs. 29-32 use the cantilever's mode); "
                                  "allowed with formulation='paper': basis='auto', 'clamped_free'")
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
        if equations == "projection":
            M, f = projection_equations(self, g, gd, potential)
        elif formulation == "derived":
            lagrangian = kinetic - potential
            M = ca.hessian(lagrangian, gd)[0]
            momentum = ca.gradient(lagrangian, gd)
            f = ca.gradient(lagrangian, g) - ca.jtimes(momentum, g, gd)
        else:
            M, f = paper_equations(self, g, gd)
        damping = damping_force(self, gd)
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

    # ------------------------------------------------------------------ energies (armocp.energies)
    # built in armocp.energies; these stay for their callers: _split for paper_equations and the outputs,
    # _mode_tables for notebooks/04, _energies and _shortening_basis as the hooks a subclass overrides
    # (notebooks/04_model_fidelity.ipynb does; armocp.energies.energies takes the basis from the model)
    def _mode_tables(self, xi: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        return mode_tables(self, xi)

    def _split(self, g: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        return split(self, g)

    def _energies(self, g: ca.SX, gd: ca.SX, *, quadratic: bool = False) -> tuple[ca.SX, ca.SX]:
        """Kinetic and potential energy [J] of the state (g, g'): :func:`armocp.energies.energies`."""
        return energies(self, g, gd, quadratic=quadratic)

    def _shortening_basis(self, D1: NDArray[np.float64], Q: NDArray[np.float64], degrees: tuple[int, ...] = (2, 4)
                          ) -> tuple[list[tuple[int, ...]], NDArray[np.float64]]:
        """u/l at the nodes as Cu m(q) over monomials m of q: :func:`armocp.energies.shortening_basis`."""
        return shortening_basis(self, D1, Q, degrees)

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
        w1 = D1 @ q
        # max |w'| as max(max w', -min w'): the same value, without the temporary |w'| (ten times slower)
        return np.maximum(w1.max(axis=0), -w1.min(axis=0)) + 0.0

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
