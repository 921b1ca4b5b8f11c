"""A model of the arm whose physical parameters are inputs of its functions: one function for every value.

:class:`ParametricArm` takes an :class:`~armocp.model.ArmModel` and names some of its parameters
(:data:`PARAMETRIC_NAMES`); its functions ``ode(x, T, p)``, ``outputs(x, p)``, ``energy(x, p)`` and ``linear(p)``
take their values as the input ``p``, so that one CasADi function (compiled once, :mod:`armocp._compiled`) and one
integrator (:meth:`ParametricArm.simulate`) serve every value: a range's grid, an identification's iterations,
where a new :class:`ArmModel` per value would build and interpret new expressions each time.

The assumed modes (the model's ``basis``) are kept fixed (``basis="model"``), or follow the payload at each
value (``basis="payload"``, as an ArmModel of basis "auto" takes them: the mode tables at the span's nodes, the tip
values and the clamped frequencies are then one more input b, :meth:`ParametricArm.basis_at`, and the same
equations are written for tables that are symbols). At fixed mode shapes the Lagrangian is affine in the
arm's mass per length, the payload's mass and inertia, the flexural rigidity and the base's springs, and so are the
equations of motion M(g) g'' = f(g, g') + B T: the arm's inertia is the node form's projection equations
(:func:`armocp.projection.projection_equations`) scaled by the mass factor, the hub's is constant, the payload's is
the Euler-Lagrange step of :func:`armocp.energies.tip_kinetic` with its mass and inertia symbolic, and the potential
of :func:`armocp.energies.node_energies` is differentiated with EI and the springs symbolic. The modal damping
c_i = 2 zeta omega_i m_i (:attr:`ArmModel.damping_coefficients`) is not affine: it is built exactly, omega_i =
beta p_n^2 with beta = sqrt(EI / (m_b l^3)) symbolic in EI and the mass per length and m_i affine in the masses;
the clamped frequencies' roots p_n of the payload's frequency equation
(:func:`armocp.payload_modes.payload_frequency_determinant`) are the model's own with ``basis="model"``, so a damped
model does not take the payload's mass or inertia (or, with a payload, the mass per length) as a parameter there
(with ``basis="payload"`` they are in b, exact at every value): with a rotary inertia
the high roots move by nearly pi over ratios of 1e-4, which no fixed number of Newton or continuation steps
inside an expression follows.

The setting angle is not one of the parameters: it enters through cos and sin of Psi in every term and is kept as
the model's.
"""

from __future__ import annotations

import math
import types
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _validate
from ._compiled import library
from ._quiet import captured_stderr
from .energies import mode_tables, node_energies, tip_kinetic
from .errors import IntegrationError, InvalidArgument
from .inputs import CallableTorque, PiecewisePolynomialTorque, as_torque
from .model import ArmModel
from .modes import cumulative_matrix, gauss_legendre
from .projection import projection_equations

__all__ = ["ParametricArm", "PARAMETRIC_NAMES"]

#: The parameters a :class:`ParametricArm` can take as inputs, with their units and allowed values: "rigidity" a
#: factor on EI at the same physical base stiffness (:meth:`ArmParameters.with_rigidity_error`),
#: "mass_per_length" a factor on the arm's mass per length, "tip_mass" [kg], "tip_inertia" [kg m^2],
#: "damping_ratio" the modal damping ratio of every mode, "base_stiffness" a factor on S1 and S2 (K_X, K_Y),
#: "base_stiffness_x", "base_stiffness_y" K_X, K_Y [N/m] (a compliant base only, for the last three).
PARAMETRIC_NAMES: Mapping[str, str] = types.MappingProxyType({
    "rigidity": "EI factor, > 0",
    "mass_per_length": "factor on the mass per length, > 0",
    "tip_mass": "payload mass [kg], >= 0",
    "tip_inertia": "payload inertia [kg m^2], >= 0",
    "damping_ratio": "modal damping ratio, in [0, 1)",
    "base_stiffness": "factor on S1, S2, > 0 (a compliant base)",
    "base_stiffness_x": "K_X [N/m], > 0 (a compliant base)",
    "base_stiffness_y": "K_Y [N/m], > 0 (a compliant base)",
})
_UNITS = {"rigidity": "-", "mass_per_length": "-", "tip_mass": "kg", "tip_inertia": "kg m^2", "damping_ratio": "-",
          "base_stiffness": "-", "base_stiffness_x": "N/m", "base_stiffness_y": "N/m"}
_LIMITS: Mapping[str, Mapping[str, Any]] = {
    "rigidity": dict(low=0.0, low_open=True), "mass_per_length": dict(low=0.0, low_open=True),
    "tip_mass": dict(low=0.0, unit="kg"), "tip_inertia": dict(low=0.0, unit="kg m^2"),
    "damping_ratio": dict(low=0.0, high=0.999999), "base_stiffness": dict(low=0.0, low_open=True),
    "base_stiffness_x": dict(low=0.0, low_open=True, unit="N/m"),
    "base_stiffness_y": dict(low=0.0, low_open=True, unit="N/m"),
}
#: the integrator of :meth:`ParametricArm.simulate` (:func:`armocp.simulate`'s)
METHODS = ("cvodes_adams", "cvodes")


class ParametricArm:
    """The equations of an :class:`~armocp.model.ArmModel` with some of its parameters as inputs.

    Parameters
    ----------
    model : ArmModel
        The model (``formulation="derived"``): its modes, nodes, basis (kept fixed for every value), setting
        angle and the parameters not named.
    names : sequence of str
        The parameters taken as inputs, in the order of ``p``: keys of :data:`PARAMETRIC_NAMES`, each once;
        "base_stiffness" not with "base_stiffness_x" or "base_stiffness_y".
    basis : {"model", "payload"}
        "model": the model's assumed modes at every value (the functions take x, T, p). "payload": at each value
        the payload's own modes, as an ArmModel of basis "auto" takes them (the model must be in its payload's
        own modes: built with basis "auto"); the mode tables and clamped frequencies are then the input b of
        every function (:meth:`basis_at`: ``ode(x, T, p, b)``, ``outputs(x, p, b)``, ``energy(x, p, b)``,
        ``linear(p, b)``), and the damping follows the payload's frequencies exactly.

    Attributes
    ----------
    names : tuple of str
        As given.
    units : tuple of str
        Their units ("-" for the factors and the damping ratio).
    nominal : ndarray, shape (n_p,)
        The model's own values (1 for the factors).
    ode : casadi.Function
        ``ode(x, T, p) -> x_dot``: x shape (n_states,), T [N m], p shape (n_p,) (with ``basis="payload"`` each
        function takes b, shape (n_b,), after p).
    outputs : casadi.Function
        ``outputs(x, p) -> y``, y as :attr:`output_names` (tip deflection [m], hub angle [rad], hub speed
        [rad/s], base X, Y [m], root moment [N m]).
    energy : casadi.Function
        ``energy(x, p) -> E``: the total mechanical energy [J].
    linear : casadi.Function
        ``linear(p) -> (M, D, K)``: the mass, damping and stiffness matrices of the linearisation at rest
        (:meth:`ArmModel.linear_matrices`), each (n_dof, n_dof).
    n_states, n_dof, state_names, output_names
        As the model's.
    n_b : int
        The length of b (0 with ``basis="model"``).

    Raises
    ------
    InvalidType
        ``model`` is not an ArmModel.
    InvalidArgument
        The printed equations, an unknown or repeated name, no names, a base stiffness on a rigid base, an unknown
        ``basis`` or "payload" on a model not in its payload's own modes, a damped model with "model" and the
        payload's mass or inertia (or, with a payload, the mass per length) among the names.

    Examples
    --------
    >>> import numpy as np
    >>> from armocp import ArmModel, ArmParameters
    >>> model = ArmModel(ArmParameters.paper(), modes=(1, 2))
    >>> fam = ParametricArm(model, ("rigidity", "tip_mass"))
    >>> x = model.state(q1=1e-3)
    >>> a = np.array(fam.ode(x, 0.0, [1.1, 2.0])).ravel()
    >>> b = np.array(fam.model_at([1.1, 2.0]).ode(x, 0.0)).ravel()
    >>> bool(np.allclose(a, b, rtol=1e-12, atol=0.0))
    True
    """

    def __init__(self, model: ArmModel, names: Sequence[str], *, basis: str = "model") -> None:
        self.model = model = _validate.instance("model", model, ArmModel)
        #: "model": the model's assumed modes at every value; "payload": the payload's own at each value
        self.basis = _validate.choice("basis", basis, ("model", "payload"))
        if basis == "payload" and model.basis != ("payload" if model.params.has_payload else "clamped_free"):
            raise InvalidArgument(f"basis='payload' on a model with basis={model.basis!r} and tip_mass="
                                  f"{model.params.tip_mass!r}: the model is not in its payload's own modes; allowed: "
                                  "basis='payload' on a model built with basis='auto', or basis='model'")
        if model.formulation != "derived":
            raise InvalidArgument(f"model.formulation={model.formulation!r}: a parametric model needs the derived "
                                  "equations; allowed: an ArmModel with formulation='derived'")
        if isinstance(names, str) or not isinstance(names, Sequence):
            raise InvalidArgument(f"names={names!r} is not a sequence of parameter names; allowed: a tuple of "
                                  f"{', '.join(PARAMETRIC_NAMES)}")
        names = tuple(names)
        if not names:
            raise InvalidArgument("names=() names no parameter; allowed: one or more of "
                                  f"{', '.join(PARAMETRIC_NAMES)}")
        for n in names:
            if n not in PARAMETRIC_NAMES:
                raise InvalidArgument(f"names has {n!r}, not a parameter of a parametric model; allowed: "
                                      f"{', '.join(PARAMETRIC_NAMES)}")
        if len(set(names)) != len(names):
            raise InvalidArgument(f"names={names!r} repeats a parameter; allowed: each once")
        base = {"base_stiffness", "base_stiffness_x", "base_stiffness_y"} & set(names)
        if base and model.rigid_base:
            raise InvalidArgument(f"names has {sorted(base)[0]!r} but the model's base is rigid (S1 = S2 = inf); "
                                  "allowed: a base stiffness on a compliant base only")
        if "base_stiffness" in base and len(base) > 1:
            raise InvalidArgument(f"names={names!r} has 'base_stiffness' with {sorted(base - {'base_stiffness'})}; "
                                  "allowed: the factor or K_X, K_Y, not both")
        varies = {"tip_mass", "tip_inertia"} & set(names) or ("mass_per_length" in names and model.params.has_payload)
        if varies and basis == "model" and ("damping_ratio" in names or model.params.damping_ratio > 0.0):
            raise InvalidArgument(
                f"names={names!r} on a model with damping_ratio={model.params.damping_ratio!r}: the modal damping "
                "2 zeta omega_i m_i needs the clamped frequencies omega_i of the payload, roots of a transcendental "
                "equation in the payload's ratios, which a parametric model does not follow; allowed: the payload's "
                "mass, inertia (or the mass per length with a payload) on an undamped model without 'damping_ratio', "
                "or the damping with a fixed payload")
        self.names: tuple[str, ...] = names
        self.units: tuple[str, ...] = tuple(_UNITS[n] for n in names)
        p0 = model.params
        own = {"rigidity": 1.0, "mass_per_length": 1.0, "tip_mass": p0.tip_mass, "tip_inertia": p0.tip_inertia,
               "damping_ratio": p0.damping_ratio, "base_stiffness": 1.0,
               "base_stiffness_x": p0.K_X, "base_stiffness_y": p0.K_Y}
        self.nominal: NDArray[np.float64] = np.array([own[n] for n in names])
        self.n_p = len(names)
        self.n_dof, self.n_states = model.n_dof, model.n_states
        self.state_names, self.output_names = model.state_names, model.output_names
        self.coordinate_names = model.coordinate_names
        self._xi, self._wq = gauss_legendre(model.nodes)
        K, N = self._xi.size, model.n_modes
        #: the length of the basis vector b (:meth:`basis_at`; 0 with ``basis="model"``)
        self.n_b = 0 if basis == "model" else 3 * K * N + 4 * N
        if basis == "model":
            self._build(own)
        else:
            self._build_payload(own)

    # ------------------------------------------------------------------ the expressions
    def _build(self, own: dict[str, float]) -> None:
        model, p0 = self.model, self.model.params
        n, l = model.n_dof, p0.length
        g, gd = ca.MX.sym("g", n), ca.MX.sym("g_dot", n)
        T, p = ca.MX.sym("T"), ca.MX.sym("p", self.n_p)

        def get(name: str) -> Any:
            return p[self.names.index(name)] if name in self.names else own[name]

        r, s_m, m_t, J_t, zeta = (get(k) for k in ("rigidity", "mass_per_length", "tip_mass", "tip_inertia",
                                                   "damping_ratio"))
        if "base_stiffness" in self.names:
            K_X, K_Y = p0.K_X * get("base_stiffness"), p0.K_Y * get("base_stiffness")
        else:
            K_X, K_Y = get("base_stiffness_x"), get("base_stiffness_y")
        payload = p0.has_payload or "tip_mass" in self.names or "tip_inertia" in self.names
        mb0 = p0.arm_mass

        def shell(**params: Any) -> types.SimpleNamespace:
            """The model's layout and basis with other parameter values (numbers or symbols)."""
            fields = dict(length=l, C=p0.C, setting_angle=p0.setting_angle, hub_radius=p0.hub_radius,
                          arm_mass=mb0, hub_mass=p0.hub_mass, tip_mass=0.0, tip_inertia=0.0, has_payload=False,
                          flexural_rigidity=p0.flexural_rigidity, K_X=0.0, K_Y=0.0)
            fields.update(params)
            return types.SimpleNamespace(params=types.SimpleNamespace(**fields), n_dof=n, n_modes=model.n_modes,
                                         i_theta=model.i_theta, i_q=model.i_q, nodes=model.nodes,
                                         mode_shapes=model.mode_shapes, rigid_base=model.rigid_base,
                                         _tip_values=model._tip_values)

        # the arm's inertia: the projection equations without hub and payload, linear in the arm's mass
        M_arm, f_arm = projection_equations(shell(hub_mass=0.0), g, gd, 0 * g[0])
        M_hub = np.zeros((n, n))
        if not model.rigid_base:
            M_hub[0, 0] = M_hub[1, 1] = p0.hub_mass * l**2
        M_hub[model.i_theta, model.i_theta] = 0.5 * p0.hub_mass * p0.hub_radius**2
        M = s_m * M_arm + ca.DM(M_hub)
        f = s_m * f_arm
        full = shell(arm_mass=s_m * mb0, tip_mass=m_t, tip_inertia=J_t, has_payload=payload,
                     flexural_rigidity=r * p0.flexural_rigidity, K_X=K_X, K_Y=K_Y)
        kinetic, potential = node_energies(full, g, gd)
        if payload:       # the payload's inertia: the Euler-Lagrange step of its kinetic energy (one point)
            xi, wq = gauss_legendre(model.nodes)
            D1 = ca.DM(mode_tables(model, xi)[1])
            W = ca.DM(wq)
            q, qd = g[model.i_q], gd[model.i_q]
            w1, w1d = ca.mtimes(D1, q), ca.mtimes(D1, qd)
            th, thd = g[model.i_theta], gd[model.i_theta]
            Xd, Yd = (gd[0], gd[1]) if not model.rigid_base else (0, 0)
            Vr, Vt = Xd * ca.cos(th) + Yd * ca.sin(th), Yd * ca.cos(th) - Xd * ca.sin(th)
            u_tip = ca.dot(W, 0.5 * w1**2 + 0.125 * w1**4)
            ud_tip = ca.dot(W, (w1 + 0.5 * w1**3) * w1d)
            ke_tip = tip_kinetic(full, Vr, Vt, thd, q, qd, u_tip, ud_tip, False)
            M = M + ca.hessian(ke_tip, gd)[0]
            f = f + ca.gradient(ke_tip, g) - ca.jtimes(ca.gradient(ke_tip, gd), g, gd)
        f = f - ca.gradient(potential, g)
        damping = self._damping(r, s_m, m_t, J_t, zeta)
        if damping is not None:
            c = ca.vertcat(ca.DM.zeros(model.i_theta + 1, 1), damping)
            f = f - c * gd
        B = ca.DM(model.input_matrix)
        gdd = ca.solve(M, f + B * T, "qr")
        x = ca.vertcat(g, gd)
        xdot = ca.vertcat(gd, gdd)
        self._x, self._T, self._p, self._xdot = x, T, p, xdot
        self.ode = ca.Function("parametric_ode", [x, T, p], [xdot], ["x", "T", "p"], ["x_dot"])
        self._ode_pb = self.ode
        # outputs: as ArmModel._output_expr, the root moment with the rigidity
        q = g[model.i_q]
        X, Y = (g[0], g[1]) if not model.rigid_base else (0, 0)
        d2_root = np.array([s(0.0, 2) for s in model.mode_shapes])
        y = ca.vertcat(l * ca.dot(ca.DM(model.tip_values), q), g[model.i_theta], gd[model.i_theta], l * X, l * Y,
                       r * p0.flexural_rigidity / l * ca.dot(ca.DM(d2_root), q))
        self.outputs = ca.Function("parametric_outputs", [x, p], [y], ["x", "p"], ["y"])
        self.energy = ca.Function("parametric_energy", [x, p], [kinetic + potential], ["x", "p"], ["E"])
        # the linearisation at rest: M(0), D = -df/dg', K = -df/dg at rest (ArmModel.linear_matrices)
        rest = {g: ca.DM.zeros(n), gd: ca.DM.zeros(n)}
        jac = [ca.substitute(e, ca.vertcat(*rest), ca.DM.zeros(2 * n)) for e in
               (M, -ca.jacobian(f, gd), -ca.jacobian(f, g))]
        self.linear = ca.Function("parametric_linear", [p], jac, ["p"], ["M", "D", "K"])

    def _build_payload(self, own: dict[str, float]) -> None:
        """The equations with the mode tables as the input b (:meth:`basis_at`): the node form's projection
        equations (:func:`armocp.projection.projection_equations`) written for tables that are symbols, the
        payload's Euler-Lagrange step and the potential as in :meth:`_build`, the damping from the tables' clamped
        frequencies (exact at every value)."""
        model, p0 = self.model, self.model.params
        n, l, N = model.n_dof, p0.length, model.n_modes
        xi, wq = self._xi, self._wq
        K = xi.size
        g, gd = ca.MX.sym("g", n), ca.MX.sym("g_dot", n)
        T, p, b = ca.MX.sym("T"), ca.MX.sym("p", self.n_p), ca.MX.sym("b", self.n_b)

        def get(name: str) -> Any:
            return p[self.names.index(name)] if name in self.names else own[name]

        r, s_m, m_t, J_t, zeta = (get(k) for k in ("rigidity", "mass_per_length", "tip_mass", "tip_inertia",
                                                   "damping_ratio"))
        if "base_stiffness" in self.names:
            K_X, K_Y = p0.K_X * get("base_stiffness"), p0.K_Y * get("base_stiffness")
        else:
            K_X, K_Y = get("base_stiffness_x"), get("base_stiffness_y")
        P, D1, D2 = (ca.reshape(b[k * K * N:(k + 1) * K * N], K, N) for k in range(3))
        tip, slope, d2_root, omega = (b[3 * K * N + k * N: 3 * K * N + (k + 1) * N] for k in range(4))
        cP, sP, C = math.cos(p0.setting_angle), math.sin(p0.setting_angle), p0.C
        th, thd = g[model.i_theta], gd[model.i_theta]
        q, qd = g[model.i_q], gd[model.i_q]
        ct, st = ca.cos(th), ca.sin(th)
        Q, W = ca.DM(cumulative_matrix(model.nodes)), ca.DM(wq)
        mass = ca.DM(p0.arm_mass * l**2 * wq)                    # the nodes' masses times l^2, at the mass factor 1
        # the arm (projection_equations, the tables symbolic)
        w1, w1d, w2 = ca.mtimes(D1, q), ca.mtimes(D1, qd), ca.mtimes(D2, q)
        w1sq = w1 * w1
        shortening = w1sq * (0.5 + 0.125 * w1sq)
        slope_factor = w1 * (1.0 + 0.5 * w1sq)
        curvature = (1.0 + 1.5 * w1sq) * (w1d * w1d)
        dshort = ca.repmat(slope_factor, 1, N) * D1
        U = ca.mtimes(Q, dshort)
        a = ca.DM(C + xi) - ca.mtimes(Q, shortening)
        bb, bd = cP * ca.mtimes(P, q), cP * ca.mtimes(P, qd)
        h_r = -ca.mtimes(Q, curvature) - 2.0 * thd * bd - thd**2 * a
        h_t = -2.0 * thd * ca.mtimes(U, qd) - thd**2 * bb
        mU, ma, mbb, mh_r, mh_t = ca.repmat(mass, 1, N) * U, mass * a, mass * bb, mass * h_r, mass * h_t
        M_tq = ca.mtimes(mbb.T, U) + cP * ca.mtimes(ma.T, P)
        PmP = ca.mtimes(P.T, ca.repmat(mass, 1, N) * P)
        M_flex = ca.blockcat([[ca.dot(bb, mbb) + ca.dot(a, ma), M_tq], [M_tq.T, ca.mtimes(U.T, mU) + PmP]])
        f_flex = ca.vertcat(ca.dot(bb, mh_r) - ca.dot(a, mh_t), ca.mtimes(U.T, mh_r) - cP * ca.mtimes(P.T, mh_t))
        if model.rigid_base:
            M_arm, f_arm = M_flex, f_flex
        else:
            r_r = ca.horzcat(-ca.sum1(mbb), -ca.sum1(mU))
            r_t = ca.horzcat(ca.sum1(ma), cP * ca.mtimes(mass.T, P))
            M_base = ca.vertcat(ct * r_r - st * r_t, st * r_r + ct * r_t)
            total = float(np.sum(p0.arm_mass * l**2 * wq))
            M_arm = ca.blockcat([[ca.DM.eye(2) * total, M_base], [M_base.T, M_flex]])
            f_r, f_t = ca.sum1(mh_r), ca.sum1(mh_t)
            f_arm = ca.vertcat(-(ct * f_r - st * f_t), -(st * f_r + ct * f_t), f_flex)
        M_hub = np.zeros((n, n))
        if not model.rigid_base:
            M_hub[0, 0] = M_hub[1, 1] = p0.hub_mass * l**2
        M_hub[model.i_theta, model.i_theta] = 0.5 * p0.hub_mass * p0.hub_radius**2
        M = s_m * M_arm + ca.DM(M_hub)
        f = s_m * f_arm
        # the payload (tip_kinetic, the tip's values and slopes symbolic) and the potential (node_energies)
        Xd, Yd = (gd[0], gd[1]) if not model.rigid_base else (0, 0)
        Vr, Vt = Xd * ct + Yd * st, Yd * ct - Xd * st
        u_tip = ca.dot(W, 0.5 * w1**2 + 0.125 * w1**4)
        ud_tip = ca.dot(W, (w1 + 0.5 * w1**3) * w1d)
        w, wd, s, sd = ca.dot(tip, q), ca.dot(tip, qd), ca.dot(slope, q), ca.dot(slope, qd)
        bt, a0 = cP * w, C + 1.0
        v2 = (Vr - thd * bt - ud_tip) ** 2 + (Vt + thd * (a0 - u_tip) + cP * wd) ** 2 + (sP * wd) ** 2
        phid = sd * (1 + 0.5 * s**2)
        ke_tip = 0.5 * m_t * l**2 * v2 + 0.5 * J_t * ((thd + cP * phid) ** 2 + (sP * phid) ** 2)
        M = M + ca.hessian(ke_tip, gd)[0]
        f = f + ca.gradient(ke_tip, g) - ca.jtimes(ca.gradient(ke_tip, gd), g, gd)
        X, Y = (g[0], g[1]) if not model.rigid_base else (0, 0)
        potential = 0.5 * r * p0.flexural_rigidity / l * ca.dot(W, w2**2 + (w1 * w2) ** 2)
        if not model.rigid_base:
            potential = potential + 0.5 * l**2 * (K_X * X**2 + K_Y * Y**2)
        f = f - ca.gradient(potential, g)
        if "damping_ratio" in self.names or p0.damping_ratio > 0.0:
            modal_mass = (s_m * p0.arm_mass * l**2 * ca.mtimes((P * P).T, W) + m_t * l**2 * tip * tip
                          + J_t * slope * slope)
            c = 2.0 * zeta * omega * modal_mass          # omega: the clamped frequencies at the values (b)
            f = f - ca.vertcat(ca.DM.zeros(model.i_theta + 1, 1), c) * gd
        gdd = ca.solve(M, f + ca.DM(model.input_matrix) * T, "qr")
        x = ca.vertcat(g, gd)
        xdot = ca.vertcat(gd, gdd)
        # the kinetic energy (node_energies) for the energy function
        ud = ca.mtimes(Q, (w1 + 0.5 * w1**3) * w1d)
        wdn = ca.mtimes(P, qd)
        v_r = Vr - thd * bb - ud
        v_t = Vt + thd * a + cP * wdn
        kinetic = (0.5 * s_m * p0.arm_mass * l**2 * ca.dot(W, v_r**2 + v_t**2 + (sP * wdn) ** 2)
                   + 0.5 * p0.hub_mass * l**2 * (Xd**2 + Yd**2) + 0.25 * p0.hub_mass * p0.hub_radius**2 * thd**2
                   + ke_tip)
        pb = ca.vertcat(p, b)
        self.ode = ca.Function("parametric_ode", [x, T, p, b], [xdot], ["x", "T", "p", "b"], ["x_dot"])
        self._ode_pb = ca.Function("parametric_ode_pb", [x, T, pb], [xdot], ["x", "T", "pb"], ["x_dot"])
        y = ca.vertcat(l * ca.dot(tip, q), th, thd, l * X, l * Y, r * p0.flexural_rigidity / l * ca.dot(d2_root, q))
        self.outputs = ca.Function("parametric_outputs", [x, p, b], [y], ["x", "p", "b"], ["y"])
        self.energy = ca.Function("parametric_energy", [x, p, b], [kinetic + potential], ["x", "p", "b"], ["E"])
        jac = [ca.substitute(e, ca.vertcat(g, gd), ca.DM.zeros(2 * n)) for e in
               (M, -ca.jacobian(f, gd), -ca.jacobian(f, g))]
        self.linear = ca.Function("parametric_linear", [p, b], jac, ["p", "b"], ["M", "D", "K"])

    def basis_at(self, values: ArrayLike | Mapping[str, float]) -> NDArray[np.float64]:
        """The basis vector b at ``values`` (empty with ``basis="model"``): with ``basis="payload"`` the payload's
        own modes there (:func:`armocp.payload_modes.payload_mode_shape`) at the span's nodes, Phi, Phi', Phi''
        (column-major, shape (K, N) each), then Phi(1), Phi'(1), Phi''(0) and the clamped frequencies [rad/s].

        Parameters
        ----------
        values : array, shape (n_p,), or mapping of str to float
            See :meth:`values`.

        Returns
        -------
        ndarray, shape (n_b,)

        Raises
        ------
        InvalidArgument
            Bad values (:meth:`values`).
        """
        from .payload_modes import payload_mode_shape

        prm = self.params_at(values)
        if self.basis == "model":
            return np.zeros(0)
        mu, j = prm.tip_mass / prm.arm_mass, prm.tip_inertia / (prm.arm_mass * prm.length**2)
        shapes = [payload_mode_shape(m, mu, j) for m in self.model.modes]
        tables = [np.stack([sh(self._xi, k) for sh in shapes], axis=1).ravel(order="F") for k in (0, 1, 2)]
        ends = [np.array([float(sh(1.0, 0)) for sh in shapes]), np.array([float(sh(1.0, 1)) for sh in shapes]),
                np.array([float(sh(0.0, 2)) for sh in shapes]), np.array([prm.beta * sh.p**2 for sh in shapes])]
        return np.concatenate(tables + ends)

    def tip_values(self, values: ArrayLike | Mapping[str, float]) -> NDArray[np.float64]:
        """Phi_i(1) of the assumed modes at ``values``: the tip deflection is l sum_i Phi_i(1) q_i [m].

        Parameters
        ----------
        values : array, shape (n_p,), or mapping of str to float
            See :meth:`values`.

        Returns
        -------
        ndarray, shape (N,)
            The model's :attr:`~armocp.model.ArmModel.tip_values` with ``basis="model"``, the payload's own modes'
            at ``values`` with ``basis="payload"``.

        Raises
        ------
        InvalidArgument
            Bad values (:meth:`values`).
        """
        if self.basis == "model":
            self.values(values)
            return self.model.tip_values.copy()
        K, N = self._xi.size, self.model.n_modes
        return self.basis_at(values)[3 * K * N: 3 * K * N + N]

    def _damping(self, r: Any, s_m: Any, m_t: Any, J_t: Any, zeta: Any) -> Any:
        """c_i = 2 zeta omega_i m_i [kg m^2/s] as an expression of the parameters (None: no damping)."""
        model, p0 = self.model, self.model.params
        if "damping_ratio" not in self.names and p0.damping_ratio == 0.0:
            return None
        l, mb0 = p0.length, p0.arm_mass
        xi, wq = gauss_legendre(model.nodes)
        P = mode_tables(model, xi)[0]
        tip, slope = model._tip_values
        modal_mass = s_m * mb0 * l**2 * ca.DM(wq @ P**2) + m_t * l**2 * ca.DM(tip**2) + J_t * ca.DM(slope**2)
        # omega_i = beta p_n^2: the model's own p_n^2 (its payload ratios), beta with the rigidity and mass factors
        return 2.0 * zeta * ca.sqrt(r / s_m) * ca.DM(model.natural_frequencies) * modal_mass

    # ------------------------------------------------------------------ values and models
    def values(self, values: ArrayLike | Mapping[str, float]) -> NDArray[np.float64]:
        """The parameter vector ``p`` of ``values``, checked.

        Parameters
        ----------
        values : array, shape (n_p,), or mapping of str to float
            In the order of :attr:`names`, or by name (the names not given keep :attr:`nominal`).

        Returns
        -------
        ndarray, shape (n_p,)

        Raises
        ------
        InvalidArgument
            A wrong length, an unknown name, or a value outside what the parameter allows
            (:data:`PARAMETRIC_NAMES`).
        """
        if isinstance(values, Mapping):
            out = self.nominal.copy()
            for k, v in values.items():
                if k not in self.names:
                    raise InvalidArgument(f"values has {k!r}, not a parameter of this model; allowed: "
                                          f"{', '.join(self.names)}")
                out[self.names.index(k)] = _validate.real(f"values[{k!r}]", v, **_LIMITS[k])
            return out
        try:
            arr = np.asarray(values, dtype=float).ravel()
        except (TypeError, ValueError):
            raise InvalidArgument(f"values={values!r} is not an array of numbers; allowed: {self.n_p} numbers "
                                  f"for {', '.join(self.names)}") from None
        if arr.shape != (self.n_p,):
            raise InvalidArgument(f"values={values!r} has {arr.size} entries; allowed: {self.n_p}, for "
                                  f"{', '.join(self.names)}")
        return np.array([_validate.real(f"values[{k!r}]", v, **_LIMITS[k]) for k, v in zip(self.names, arr)])

    def params_at(self, values: ArrayLike | Mapping[str, float]) -> Any:
        """The :class:`~armocp.parameters.ArmParameters` of the arm at ``values``.

        Parameters
        ----------
        values : array, shape (n_p,), or mapping of str to float
            See :meth:`values`.

        Returns
        -------
        ArmParameters
            The model's, with EI x rigidity (the physical base stiffness kept), the mass per length x its factor,
            S1, S2 x the base stiffness factor (or K_X, K_Y as given), the payload and the damping ratio as given.

        Raises
        ------
        InvalidArgument
            Bad values (:meth:`values`).
        """
        v = dict(zip(self.names, self.values(values)))
        p = self.model.params
        if "rigidity" in v:
            p = p.with_rigidity_error(v["rigidity"])
        if "mass_per_length" in v:
            p = p.replace(mass_per_length=p.mass_per_length * v["mass_per_length"])
        if "base_stiffness" in v:
            p = p.replace(S1=p.S1 * v["base_stiffness"], S2=p.S2 * v["base_stiffness"])
        if "base_stiffness_x" in v:
            p = p.replace(S1=v["base_stiffness_x"] * p.length**3 / p.flexural_rigidity)
        if "base_stiffness_y" in v:
            p = p.replace(S2=v["base_stiffness_y"] * p.length**3 / p.flexural_rigidity)
        for k in ("tip_mass", "tip_inertia", "damping_ratio"):
            if k in v:
                p = p.replace(**{k: v[k]})
        return p

    def model_at(self, values: ArrayLike | Mapping[str, float]) -> ArmModel:
        """An :class:`ArmModel` at ``values`` in the same assumed modes (for checks), cached on the model.

        Parameters
        ----------
        values : array, shape (n_p,), or mapping of str to float
            See :meth:`values`.

        Returns
        -------
        ArmModel
            The model's modes, nodes, span integrals, equations and basis, the parameters at ``values``.

        Raises
        ------
        InvalidArgument
            Bad values, or a payload basis whose payload ratios differ from the model's (no ArmModel has the
            family's mode shapes there).
        """
        m = self.model
        p = self.params_at(values)
        if self.basis == "payload":
            key = "parametric.model_at.auto." + repr(sorted(vars(p).items()))
            return m if p == m.params else m.cached(key, lambda: ArmModel(
                p, m.modes, m.formulation, nodes=m.nodes, span_integrals=m.span_integrals, equations=m.equations))
        if m.basis == "payload" and (p.tip_mass / p.arm_mass != m.params.tip_mass / m.params.arm_mass
                                     or p.tip_inertia / p.arm_mass != m.params.tip_inertia / m.params.arm_mass):
            raise InvalidArgument(f"values={values!r} change the payload of a model in its payload's own modes "
                                  "(basis='payload'): no ArmModel has these mode shapes there; allowed: the "
                                  "model's payload ratios, or a model with basis='clamped_free'")
        if p == m.params:
            return m
        key = "parametric.model_at." + repr(sorted(vars(p).items()))
        return m.cached(key, lambda: ArmModel(p, m.modes, m.formulation, nodes=m.nodes,
                                              span_integrals=m.span_integrals, basis=m.basis, equations=m.equations))

    # ------------------------------------------------------------------ simulation
    def linear_matrices(self, values: ArrayLike | Mapping[str, float]) -> tuple[NDArray[np.float64], ...]:
        """Mass, damping and stiffness matrices (M, D, K) of the linearisation at rest at ``values``.

        As :meth:`ArmModel.linear_matrices` of :meth:`model_at` (to rounding), from :attr:`linear`.

        Parameters
        ----------
        values : array, shape (n_p,), or mapping of str to float
            See :meth:`values`.

        Returns
        -------
        M, D, K : ndarray, shape (n_dof, n_dof)

        Raises
        ------
        InvalidArgument
            Bad values (:meth:`values`).
        """
        p = self.values(values)
        return self._linear_at(p, self.basis_at(p))

    def _linear_at(self, p: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        return tuple(np.array(a) for a in (self.linear(p) if self.basis == "model" else self.linear(p, b)))

    def _rest(self, p: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """(M0^-1, K0, D0) at rest, flattened: the Newton Jacobian of :func:`armocp._newton.rest_jacobian_ode`."""
        M0, D0, K0 = self._linear_at(p, b)
        return np.concatenate([np.linalg.inv(M0).ravel(order="F"), K0.ravel(order="F"), D0.ravel(order="F")])

    def _value(self) -> tuple[ca.Function, bool]:
        """What evaluates :attr:`ode` in the integrator: its compiled library once one is kept (the same values; no
        derivatives, which the rest Jacobian never asks for), else :attr:`ode`; and whether it is compiled."""
        found = self.__dict__.get("_compiled_ode")
        if found is None:
            found = library(self._ode_pb, jacobian=False)
            if found is not None:
                self._compiled_ode = found               # kept: its key costs a serialisation of the function
        return (self._ode_pb, False) if found is None else (found, True)

    def _rhs(self, torque: Any, ode: ca.Function) -> Any:
        """The integrator's right-hand side x'(t, x, u, pp) under ``torque``'s pieces: the value of ``ode`` at the
        parameters p = pp[:n_p], the derivative of the arm at rest (M0^-1, K0, D0 in the rest of pp) turned to the
        hub angle, as :func:`armocp._newton.rest_jacobian_ode` builds it for a model."""
        n, nd = self.n_states, self.n_dof
        t, x, u = ca.MX.sym("t"), ca.MX.sym("x", n), ca.MX.sym("u", 1 + torque.n_piece_parameters)
        m = self.n_p + self.n_b
        pp = ca.MX.sym("pp", m + 3 * nd * nd)
        T = torque.piece_expression(t, u[1:]) + 0 * t
        p = pp[:m]
        Minv, K0, D0 = (ca.reshape(pp[m + k * nd * nd: m + (k + 1) * nd * nd], nd, nd) for k in range(3))
        zero = x - ca.no_grad(x)                          # value 0, derivative the identity
        load = -(ca.mtimes(K0, zero[:nd]) + ca.mtimes(D0, zero[nd:]))
        if self.model.rigid_base:
            acc = ca.mtimes(Minv, load)
        else:
            th = ca.no_grad(x[self.model.i_theta])
            c, s = ca.cos(th), ca.sin(th)
            body = ca.vertcat(c * load[0] + s * load[1], -s * load[0] + c * load[1], load[2:])
            a = ca.mtimes(Minv, body)
            acc = ca.vertcat(c * a[0] - s * a[1], s * a[0] + c * a[1], a[2:])
        return t, x, u, pp, ca.vertcat(x[nd:], ca.no_grad(ode(x, T, p)[nd:]) + acc)

    def _dae(self, torque: Any) -> dict[str, Any]:
        """The integrator's DAE under ``torque``: the expression around :attr:`ode`'s compiled library (shared by
        every torque; compiled first, as the smaller) and, once that is kept, the whole right-hand side from its
        own library (torque and rest Jacobian included, as :func:`armocp.simulate` takes it; not under a Python
        torque); interpreted until then."""
        # a piecewise polynomial's pieces are expressions of their parameters alone: one DAE for every such torque
        key = (type(torque), torque.n_piece_parameters) if (
            isinstance(torque, PiecewisePolynomialTorque)
            and type(torque).piece_expression is PiecewisePolynomialTorque.piece_expression) else None
        cache = self.__dict__.setdefault("_dae_cache", {})
        if key is not None and key in cache:
            return cache[key]
        callback = isinstance(torque, CallableTorque) or isinstance(getattr(torque, "base", None), CallableTorque)
        value, compiled = self._value()
        t, x, u, pp, rhs = self._rhs(torque, value)
        if compiled and not callback:
            *inputs, expression = self._rhs(torque, self._ode_pb)
            whole = library(ca.Function("armocp_parametric_rhs", inputs, [expression], ["t", "x", "u", "p"], ["ode"]))
            if whole is not None:
                dae = {"x": x, "t": t, "u": u, "p": pp, "ode": whole(t, x, u, pp)}
                if key is not None:
                    cache[key] = dae
                return dae
        return {"x": x, "t": t, "u": u, "p": pp, "ode": rhs}

    def simulate(self, values: ArrayLike | Mapping[str, float], torque: object, t_final: float, *,
                 t_eval: ArrayLike | None = None, x0: ArrayLike | None = None, rtol: float = 1e-8,
                 atol: float = 1e-10, method: str = "cvodes_adams", max_steps: int = 200_000) -> NDArray[np.float64]:
        """The states at ``t_eval`` of the arm at ``values`` under ``torque``, from t = 0.

        As :func:`armocp.simulate` integrates it (one CVODES integrator over the torque's pieces, restarted where
        the torque jumps, the Newton Jacobian of the arm at rest turned to the hub angle), with one right-hand
        side for every value and every torque (:attr:`ode` compiled once it is kept, :func:`armocp._compiled.library`:
        interpreted on its first uses in a process and while it compiles in the background, the same values).

        Parameters
        ----------
        values : array, shape (n_p,), or mapping of str to float
            See :meth:`values`.
        torque : TorqueInput, callable T(t) [N m], or a number
        t_final : float
            End time [s], > 0.
        t_eval : array, optional
            Output times [s] in [0, t_final] (default: 0 and ``t_final``).
        x0 : array, shape (n_states,), optional
            Initial state (default: at rest).
        rtol, atol : float
            Integrator tolerances.
        method : {"cvodes_adams", "cvodes"}
            Adams-Moulton or BDF.
        max_steps : int
            Integrator step limit per output interval.

        Returns
        -------
        ndarray, shape (n_states, n_times)

        Raises
        ------
        InvalidArgument
            Bad values, times, tolerances or method.
        IntegrationError
            The integrator failed.
        """
        from .simulation import _jumps

        pv = self.values(values)
        torque = as_torque(torque)
        t_final = _validate.real("t_final", t_final, low=0.0, low_open=True, unit="s")
        rtol, atol = _validate.positive("rtol", rtol), _validate.positive("atol", atol)
        _validate.choice("method", method, METHODS)
        max_steps = _validate.integer("max_steps", max_steps, low=1)
        t_eval = np.array([0.0, t_final]) if t_eval is None else np.asarray(t_eval, dtype=float).ravel()
        if t_eval.size == 0 or not np.all(np.isfinite(t_eval)) or np.any(np.diff(t_eval) <= 0) or (
                t_eval[0] < -1e-12 or t_eval[-1] > t_final + 1e-12):
            raise InvalidArgument(f"t_eval must be a non-empty, finite, strictly increasing array in [0, {t_final:g}]")
        x0 = np.zeros(self.n_states) if x0 is None else np.asarray(x0, dtype=float).ravel()
        if x0.shape != (self.n_states,) or not np.all(np.isfinite(x0)):
            raise InvalidArgument(f"x0 must be finite with shape ({self.n_states},) ordered as {self.state_names}")
        times = np.union1d(torque.breakpoints, torque.piece_times)
        bps = times[(times > 0.0) & (times < t_final)]
        grid = np.union1d(t_eval, [0.0, t_final])
        gap = np.min(np.abs(grid[None, :] - bps[:, None]), axis=1) if bps.size else bps
        grid = np.union1d(grid, bps[gap > 1e-10])
        pt = torque.piece_times
        piece_times = pt[(pt > 0.0) & (pt < t_final)]
        mid = 0.5 * (grid[1:] + grid[:-1])
        piece = np.searchsorted(piece_times, mid, side="right")
        U = np.zeros((1 + torque.n_piece_parameters, mid.size))
        U[0] = piece
        if torque.n_piece_parameters:
            edges = np.r_[0.0, piece_times, t_final]
            for k in np.unique(piece):
                U[1:, piece == k] = torque.piece_parameters(float(edges[k]), float(edges[k + 1]))[:, None]
        dae = dict(self._dae(torque))              # a copy: the zero-crossing entry is this run's
        if _jumps(torque, piece_times).size:
            dae["zero"] = 1 + 0 * dae["t"]
        opts: dict[str, Any] = {"reltol": rtol, "abstol": atol, "max_num_steps": max_steps}
        if method == "cvodes_adams":
            opts["linear_multistep_method"] = "adams"
        with captured_stderr() as noise:
            try:
                F = ca.integrator("parametric_simulate", "cvodes", dae, 0.0, [float(v) for v in grid[1:]], opts)
                bv = self.basis_at(pv)
                xf = np.array(F(x0=x0, u=U, p=np.r_[pv, bv, self._rest(pv, bv)])["xf"]).reshape(self.n_states, -1)
            except RuntimeError as err:
                lines = [ln for ln in noise.lines() if ln.startswith("At t")]
                raise IntegrationError(f"{method} integrator failed at values {dict(zip(self.names, pv))}: "
                                       f"{str(err).strip().splitlines()[-1] if str(err).strip() else 'failure'}"
                                       + (f" ({lines[-1]})" if lines else ""), math.nan, None) from None
        xs = np.hstack([x0[:, None], xf])
        return xs[:, np.isin(grid, t_eval)]

    def __repr__(self) -> str:
        return f"ParametricArm(names={self.names}, modes={self.model.modes}, basis={self.model.basis!r})"
