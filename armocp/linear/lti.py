"""Linear time-invariant models about steady rotation (python-control StateSpace), and Jacobians along a trajectory."""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidArgument
from ..model import ArmModel
from .frame import Hub, RotatingFrame, _check_hub, _check_isotropic, _check_speed, _frame, _solve_equilibrium

if TYPE_CHECKING:  # pragma: no cover
    import control


def linearize(model: ArmModel, hub_speed: float = 0.0, hub: Hub = "prescribed", *,
              operating_point: ArrayLike | None = None) -> control.StateSpace:
    """Linear time-invariant model about steady rotation, as a python-control ``StateSpace``.

    Parameters
    ----------
    model : ArmModel
        A model with a rigid or isotropic base (any base at ``hub_speed=0``).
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

    Raises
    ------
    InvalidArgument
        ``hub_speed`` is not a finite number, ``hub`` is neither "prescribed" nor "free", the base is
        anisotropic (S1 != S2) at a nonzero speed, or ``operating_point`` has the wrong shape, is not
        finite or is not an equilibrium at ``hub_speed``.
    AnalysisError
        No relative equilibrium found at ``hub_speed`` (beyond a divergence speed), when
        ``operating_point`` is omitted.

    Examples
    --------
    >>> import armocp
    >>> sys = armocp.linearize(armocp.ArmModel(armocp.ArmParameters.paper(), (1,)), 0.0, hub="free")
    >>> sys.input_labels, sys.nstates
    (['T'], 8)
    """
    import control  # here, not above: state_matrices and the rest of armocp.linear do without it

    A, B, fr, Om = _linear_system(model, hub_speed, hub, operating_point, "linearize")
    D = np.zeros((fr.C.shape[0], 1))
    return control.ss(A, B, fr.C, D, states=list(fr.state_names), inputs=[fr.input_name],
                      outputs=list(fr.output_names), name=f"arm_{fr.hub}_{Om:g}")


def state_matrices(model: ArmModel, hub_speed: float = 0.0, hub: Hub = "prescribed") -> tuple[NDArray, NDArray]:
    """The matrices (A, B) of :func:`linearize`'s system, as arrays, without building a python-control object.

    For code that needs only the dynamics (eigenvalues, matrix exponentials): the same A and B as
    ``linearize(model, hub_speed, hub)``, at the relative equilibrium.

    Parameters
    ----------
    model : ArmModel
        A model with a rigid or isotropic base (any base at ``hub_speed=0``).
    hub_speed : float
        Steady hub speed Omega [rad/s].
    hub : {"prescribed", "free"}
        Ideal drive or free hub, as in :func:`linearize`.

    Returns
    -------
    A : ndarray, shape (n_states, n_states)
        States ordered as :func:`linearize`'s ``state_labels``.
    B : ndarray, shape (n_states, 1)
        Per unit input (hub acceleration [rad/s^2] or torque [N m]).

    Raises
    ------
    InvalidArgument
        As :func:`linearize`.
    AnalysisError
        As :func:`linearize`.
    """
    A, B, _, _ = _linear_system(model, hub_speed, hub, None, "state_matrices")
    return A, B


def _linear_system(model: ArmModel, hub_speed: float, hub: Hub, operating_point: ArrayLike | None,
                   caller: str) -> tuple[NDArray, NDArray, RotatingFrame, float]:
    """(A, B, the rotating frame, Omega) about the relative equilibrium or ``operating_point``."""
    Om = _check_speed(hub_speed)
    hub = _check_hub(hub)
    _check_isotropic(model, caller, [Om])
    fr = _frame(model, hub)
    if operating_point is None:
        h = _solve_equilibrium(fr, Om, np.zeros(fr.n))
    else:
        h = np.asarray(operating_point, dtype=float).ravel()
        if h.shape != (fr.n,) or not np.all(np.isfinite(h)):
            raise InvalidArgument(f"operating_point must be finite with shape ({fr.n},) ordered as {fr.coordinate_names}")
        res, J = fr.static_residual(h, Om)
        res[fr.i_phi] = 0.0
        if np.abs(res).max() > 1e-8 * max(1.0, np.abs(J).max()):
            raise InvalidArgument(f"operating_point is not an equilibrium at hub_speed={Om:g} rad/s (static residual "
                             f"{np.abs(res).max():.3g}); omit it to use the relative equilibrium, or use "
                             "armocp.linear.linearize_trajectory for a point along a trajectory")
    A, B = fr.state_space(h, Om)
    return A, B, fr, Om


def linearize_trajectory(model: ArmModel, x: ArrayLike, torque: float = 0.0) -> tuple[NDArray, NDArray]:
    """Jacobians (A, B) of the inertial-frame ODE x' = f(x, T) at a state x (e.g. along an OCP solution).

    For time-varying linear analysis along a trajectory; shapes (n_states, n_states) and (n_states, 1).

    Parameters
    ----------
    model : ArmModel
        The model whose ODE is differentiated (any base and formulation).
    x : array, shape (n_states,)
        Inertial-frame state, ordered as ``model.state_names``: X, Y [-] (absent for a rigid base),
        theta [rad], q_i [-], then their rates [1/s, rad/s].
    torque : float
        Hub torque T [N m].

    Returns
    -------
    A : ndarray, shape (n_states, n_states)
        Jacobian of f in x at (x, T) (f in units of the state per second).
    B : ndarray, shape (n_states, 1)
        Jacobian of f in T at (x, T) (units of the state per second, per N m).

    Raises
    ------
    InvalidArgument
        ``x`` does not have shape (n_states,).
    """
    x = np.asarray(x, dtype=float).ravel()
    if x.shape != (model.n_states,):
        raise InvalidArgument(f"x must have shape ({model.n_states},)")
    def build() -> ca.Function:
        # the model's own symbol type: the node form's ODE (MX, a numerical solve) has no SX evaluation
        xs, T = model.symbolic.sym("x", model.n_states), model.symbolic.sym("T")
        e = model.ode(xs, T)
        return ca.Function("ode_jac", [xs, T], [ca.jacobian(e, xs), ca.jacobian(e, T)])

    A, B = model.cached("linear.ode_jacobian", build)(x, float(torque))
    return np.array(A), np.array(B)
