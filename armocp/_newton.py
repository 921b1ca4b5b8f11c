"""The Jacobian that CVODES's Newton iterations use: the equations' own, or the arm's at rest.

An implicit integrator (CVODES's Adams-Moulton or BDF) solves for each step by Newton iterations
with a Jacobian of the right-hand side that need not be exact: it changes how fast the iterations
converge, never what the error test accepts. On the node form (MX) the exact Jacobian by automatic
differentiation costs as much as fifteen right-hand sides and takes about half of a simulation's
time. The Jacobian of the arm linearised at rest, turned to the current hub angle, costs nothing and
holds what the iterations need: the stiff terms of the base springs, the bending stiffness of the
high modes and the mass matrix that couples them (measured in benchmarks/bench_simulate.py and
docs/guide/simulation.md, "The Newton Jacobian").

Only for integrators without sensitivities: the derivative of :func:`rest_jacobian_ode` is not the
derivative of the equations.
"""

from __future__ import annotations

from typing import Literal

import casadi as ca
import numpy as np

from . import _validate
from ._compiled import library
from .errors import InvalidArgument
from .model import ArmModel

__all__ = ["JACOBIANS", "Jacobian", "checked", "resolve", "rest_jacobian_ode", "value_ode"]

Jacobian = Literal["auto", "exact", "rest"]
#: "exact": the equations' Jacobian by automatic differentiation; "rest": that of the arm linearised at
#: rest, turned to the current hub angle (:func:`rest_jacobian_ode`); "auto": "rest" on the node form
#: (MX), "exact" on the scalar forms (SX), whose exact Jacobian is cheap and which an MX wrapper
#: would slow down
JACOBIANS: tuple[str, ...] = ("auto", "exact", "rest")


def checked(name: str, jacobian: object, method: str) -> str:
    """``jacobian`` if it is one of :data:`JACOBIANS` and fits the integrator ``method``.

    Parameters
    ----------
    name : str
        The argument's name (e.g. ``"jacobian"`` or ``"simulate.jacobian"``), for the message.
    jacobian : object
        What was given.
    method : str
        The integrator (:data:`armocp.simulation.METHODS`).

    Returns
    -------
    str

    Raises
    ------
    InvalidArgument
        Not one of :data:`JACOBIANS`, or "rest" with ``method="idas_implicit"`` (no explicit ODE).
    """
    jacobian = _validate.choice(name, jacobian, JACOBIANS)
    if jacobian == "rest" and method == "idas_implicit":
        raise InvalidArgument(f"{name}='rest' needs an explicit ODE; method='idas_implicit' takes 'exact' or 'auto'")
    return jacobian


def resolve(jacobian: str, model: ArmModel, method: str = "cvodes_adams") -> str:
    """``jacobian`` checked (:func:`checked`), with "auto" replaced by the choice for ``model`` and ``method``.

    Parameters
    ----------
    jacobian : {"auto", "exact", "rest"}
        The requested Jacobian.
    model : ArmModel
        The model to integrate.
    method : str
        The integrator; "auto" is "exact" for ``idas_implicit``.

    Returns
    -------
    str
        "exact" or "rest".

    Raises
    ------
    InvalidArgument
        See :func:`checked`.
    """
    jacobian = checked("jacobian", jacobian, method)
    if jacobian == "auto":
        return "rest" if model.symbolic is ca.MX and method != "idas_implicit" else "exact"
    return jacobian


def value_ode(model: ArmModel) -> tuple[ca.Function, bool]:
    """The function that evaluates ``model.ode`` for :func:`rest_jacobian_ode`, and whether it is compiled.

    A compiled library of ``model.ode`` once one is kept (:func:`armocp._compiled.library`: the same
    values, no derivatives, which :func:`rest_jacobian_ode` never asks for), else ``model.ode``.

    Parameters
    ----------
    model : ArmModel
        The model.

    Returns
    -------
    (casadi.Function, bool)
        The function ode(x, T) -> x', and True if it is the compiled one.
    """
    compiled = library(model.ode, jacobian=False)
    return (model.ode, False) if compiled is None else (compiled, True)


def rest_jacobian_ode(model: ArmModel, x: ca.MX, T: ca.MX, ode: ca.Function | None = None) -> ca.MX:
    """x' = ode(x, T) in value, with d x'/d x of the arm linearised at rest and turned to the hub angle.

    At rest (all zero) M0 g'' = -K0 g - D0 g' (:meth:`ArmModel.linear_matrices`). Turned by the hub
    angle theta, the mass matrix is P^T M0 P with P = diag(R(theta)^T, I) (the kinetic energy sees the
    base's velocity only in the hub's frame), while the base springs stay where they are, so
    d g''/d(g, g') = -P^T M0^-1 P (K0, D0). What this leaves out (the centripetal and Coriolis
    terms, d M/d q g'', the stiffening with the deflection) is small beside the stiff terms.
    The value is exactly ode(x, T): the added term is a product with x - no_grad(x), which is zero.

    Parameters
    ----------
    model : ArmModel
        The model.
    x : MX, shape (n_states,)
        The state symbol.
    T : MX
        The hub torque [N m] (an expression; its derivative is left out too).
    ode : casadi.Function, optional
        What evaluates the value (default ``model.ode``; :func:`value_ode` gives its compiled form).

    Returns
    -------
    MX, shape (n_states,)
        x', with the derivative above.
    """
    n = model.n_dof
    M0, D0, K0 = model.linear_matrices()
    mass_inv = np.linalg.inv(M0)
    zero = x - ca.no_grad(x)                           # value 0, derivative the identity
    load = -(ca.mtimes(ca.DM(K0), zero[:n]) + ca.mtimes(ca.DM(D0), zero[n:]))
    if model.rigid_base:
        acc = ca.mtimes(ca.DM(mass_inv), load)
    else:
        th = ca.no_grad(x[model.i_theta])
        c, s = ca.cos(th), ca.sin(th)
        body = ca.vertcat(c * load[0] + s * load[1], -s * load[0] + c * load[1], load[2:])   # P load
        a = ca.mtimes(ca.DM(mass_inv), body)
        acc = ca.vertcat(c * a[0] - s * a[1], s * a[0] + c * a[1], a[2:])                  # P^T a
    ode = model.ode if ode is None else ode                     # its value only: never differentiated here
    return ca.vertcat(x[n:], ca.no_grad(ode(x, T)[n:]) + acc)
