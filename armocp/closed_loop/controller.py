"""The tracking controller's type and the linear model it is designed on.

:class:`TrackingController` holds a designed LQR + Kalman loop (:func:`armocp.closed_loop.design_tracking_controller`
makes one); :func:`design_linear_model` is the design model's free-hub linearisation at rest with the base
residualised; :data:`SENSORS` the measurements a real arm has. The design (:mod:`.design`), the loop analysis
(:mod:`.margins`), the sample-and-hold loop (:mod:`.loop`) and the identification all build on these.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, Literal

import control
import numpy as np
from numpy.typing import NDArray

from .. import _validate
from ..model import ArmModel
from ..parameters import ArmParameters

__all__ = ["SENSORS", "TrackingController", "design_linear_model"]

#: The measurements a real arm has: name -> (unit, default noise standard deviation in that unit).
#: hub_angle: the hub encoder, 1e-6 rad (a 2^21-count-per-revolution encoder: quantum 3.0e-6 rad,
#: standard deviation quantum / sqrt(12) = 8.7e-7 rad); root_moment: a strain-gauge bridge at the
#: clamped root read as the bending moment EI/l sum q_i Phi_i''(0) [N m], 1e-3 N m (0.01 % of a
#: 10 N m range). Tip noise they leave in the loop: docs/guide/closed_loop.md, "Feedback around the optimal torque".
SENSORS: Mapping[str, tuple[str, float]] = {"hub_angle": ("rad", 1e-6), "root_moment": ("N m", 1e-3)}

Method = Literal["discrete", "continuous"]

def _check_model(name: str, model: Any) -> ArmModel:
    return _validate.instance(name, model, ArmModel)


def _decoupled_states(A: NDArray, B: NDArray, C: NDArray) -> NDArray[np.bool_]:
    """States outside the part of the state graph (edges: A's nonzero entries) reached from the input or the
    outputs: modes the loop can neither move nor see (e.g. the radial base mode at rest)."""
    n = A.shape[0]
    adj = np.abs(A) > 1e-12 * max(1.0, float(np.abs(A).max()))
    adj = adj | adj.T
    seen = np.zeros(n, dtype=bool)
    stack = list(np.nonzero(np.abs(B).sum(axis=1) > 0)[0]) + list(np.nonzero(np.abs(C).sum(axis=0) > 0)[0])
    while stack:
        i = stack.pop()
        if seen[i]:
            continue
        seen[i] = True
        stack.extend(np.nonzero(adj[i] & ~seen)[0])
    return ~seen


def _model_like(design: ArmModel, params: ArmParameters) -> ArmModel:
    """The design model at other parameters: its modes, formulation, nodes, span integrals, equations and the basis
    it asked for (``"auto"`` stays auto: the payload basis once the parameters have a payload)."""
    return ArmModel(params, design.modes, design.formulation, nodes=design.nodes, span_integrals=design.span_integrals,
                    paper_fixes=design.paper_fixes, basis=design.requested_basis, equations=design.equations)


def design_linear_model(model: ArmModel, damping_ratio: float | None = None) -> control.StateSpace:
    """The linear model the tracking controller is designed on: the free-hub linearisation at rest, base residualised.

    Parameters
    ----------
    model : ArmModel
        The design model (any modes; a rigid or compliant base).
    damping_ratio : float or None
        Modal damping ratio of the flexible modes in the linearisation, in [0, 1) (the linearisation of
        the design model with ``ArmParameters.damping_ratio`` set to it); None: the model's own.

    Returns
    -------
    control.StateSpace
        Continuous time; input T [N m]; states ``phi`` [rad], ``q1``.. [-] and their rates [rad/s, 1/s]
        (the hub angle and modal coordinates of the design model; the base coordinates of a compliant
        base are eliminated by singular perturbation, matching the static gain); outputs
        tip_deflection [m], hub_angle [rad], root_moment [N m].

    Raises
    ------
    InvalidType
        ``model`` is not an :class:`~armocp.model.ArmModel`.
    InvalidArgument
        ``damping_ratio`` outside [0, 1).
    """
    model = _check_model("model", model)
    from ..linear import linearize

    source = model
    if damping_ratio is not None:
        zeta = _validate.real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
        if zeta != model.params.damping_ratio:
            source = model.cached(f"closed_loop.damped_copy.{zeta!r}",
                                  lambda: _model_like(model, model.params.replace(damping_ratio=zeta)))
    sys = source.cached("closed_loop.design_linear_model", lambda: linearize(source, 0.0, hub="free"))
    names = list(sys.state_labels)
    outputs = ["tip_deflection", "hub_angle", "root_moment"]
    rows = [list(sys.output_labels).index(o) for o in outputs]
    base = [i for i, n in enumerate(names) if n in ("r", "s", "r_dot", "s_dot")]
    keep = [n for i, n in enumerate(names) if i not in base]
    full = control.ss(sys.A, sys.B, sys.C[rows], sys.D[rows], states=names, inputs=["T"], outputs=outputs)
    if not base:
        return full
    red = control.modred(full, base, method="matchdc", warn_unstable=False)
    return control.ss(red.A, red.B, red.C, red.D, states=keep, inputs=["T"], outputs=outputs,
                      name=f"design_{len(model.modes)}_modes")


@dataclasses.dataclass(frozen=True)
class TrackingController:
    """An LQR state feedback on the tracking error with a steady-state Kalman filter, in discrete time.

    At each sample t_k, with dy_k = y_k - y_ref(t_k) the measured error and x_bar_k the predicted one::

        x_hat_k  = x_bar_k + M (dy_k - C x_bar_k)                  (Kalman update)
        dT_k     = f_k                 with the roll-off filter,   dT_k = -K x_hat_k without it
        f_{k+1}  = a f_k + (1 - a) (-K_x x_hat_k - K_f f_k),       a = exp(-rolloff * sample_time)
        x_bar_{k+1} = A_d x_hat_k + B_d dT_applied_k              (prediction with the torque applied)

    and the hub torque over [t_k, t_k+1) is T_ff(t_k) + dT_k, saturated. The roll-off filter is a
    first-order low-pass on the feedback torque that the LQR design includes as a state (weight 0):
    it keeps the loop gain down at the modes the design model lacks (spillover).

    Attributes
    ----------
    model : ArmModel
        The design model.
    sample_time : float
        Sample time [s].
    sensors : tuple of str
        The measured outputs, from :data:`SENSORS`.
    noise_std : tuple of float
        Standard deviation of each sensor's noise in its unit (rad, N m) (the Kalman design's; the
        simulation's noise when ``noise=True``).
    state_names : tuple of str
        The estimator's states (``phi``, ``q1``.., rates): the design model's, base residualised.
    A_d, B_d, C : ndarray
        The zero-order-hold discretisation of :func:`design_linear_model`: shapes (n, n), (n, 1), and
        the sensor rows (n_sensors, n).
    gain : ndarray, shape (n_gain,)
        State-feedback gain: [K_x, K_f] with the roll-off filter (n + 1 entries), K_x without [N m per
        unit state].
    estimator_gain : ndarray, shape (n, n_sensors)
        Kalman update gain M (current estimator).
    predictor_gain : ndarray, shape (n, n_sensors)
        L = A_d M, the predictor form's gain: ``control.dlqe``'s at ``decay_rate=0`` (with a prescribed
        degree of stability the filter is designed on A_d / rho, and ``dlqe`` returns L / rho).
    rolloff : float or None
        Corner frequency of the roll-off filter [rad/s]; None: none.
    Q, R : ndarray
        LQR weights: on the state (and filter), shape (n_gain, n_gain), per unit state squared; on the
        torque, shape (1, 1) [1/(N m)^2].
    method : str
        ``"discrete"`` (``control.dlqr`` on the discretised model) or ``"continuous"`` (``control.lqr``
        on the continuous one, applied at the sample time: emulation).
    analysis : LoopAnalysis
        The loop closed on the design model's own linearisation (base included): poles, margins.
    status : str
        ``"stable"`` or ``"unstable"`` (a closed-loop pole with |z| >= 1 on the design model).
    message : str
        What the analysis found, for a person.
    options : mapping
        The keyword arguments of :func:`design_tracking_controller` that made it (every one, defaults
        included): ``design_tracking_controller(other_model, **ctrl.options)`` designs the same
        controller on another model.
    """

    model: ArmModel
    sample_time: float
    sensors: tuple[str, ...]
    noise_std: tuple[float, ...]
    state_names: tuple[str, ...]
    A_d: NDArray[np.float64]
    B_d: NDArray[np.float64]
    C: NDArray[np.float64]
    gain: NDArray[np.float64]
    estimator_gain: NDArray[np.float64]
    predictor_gain: NDArray[np.float64]
    rolloff: float | None
    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    method: str
    analysis: Any
    status: str
    message: str
    options: Mapping[str, Any] = dataclasses.field(default_factory=lambda: MappingProxyType({}))

    @property
    def stable(self) -> bool:
        """``status == "stable"``."""
        return self.status == "stable"

    @property
    def filter_pole(self) -> float:
        """a = exp(-rolloff * sample_time), the roll-off filter's discrete pole (0 without the filter)."""
        return 0.0 if self.rolloff is None else math.exp(-self.rolloff * self.sample_time)

    def controller_system(self) -> control.StateSpace:
        """The controller as a discrete state-space system from the measured error dy to the torque dT.

        Returns
        -------
        control.StateSpace
            Discrete (dt = ``sample_time``); inputs the sensors (their units), output dT [N m];
            states the predicted error x_bar (and the roll-off filter's torque [N m]).
        """
        Ad, Bd, C, M = self.A_d, self.B_d, self.C, self.estimator_gain
        n, ny = Ad.shape[0], C.shape[0]
        E = np.eye(n) - M @ C
        if self.rolloff is None:
            K = self.gain[None, :]
            F = Ad - Bd @ K
            A, B, Cc, D = F @ E, F @ M, -K @ E, -K @ M
            states = [f"{s}_bar" for s in self.state_names]
        else:
            a = self.filter_pole
            Kx, Kf = self.gain[None, :n], float(self.gain[n])
            A = np.block([[Ad @ E, Bd], [-(1 - a) * Kx @ E, np.array([[a - (1 - a) * Kf]])]])
            B = np.vstack([Ad @ M, -(1 - a) * Kx @ M])
            Cc = np.hstack([np.zeros((1, n)), np.ones((1, 1))])
            D = np.zeros((1, ny))
            states = [f"{s}_bar" for s in self.state_names] + ["T_filter"]
        return control.ss(A, B, Cc, D, self.sample_time, states=states, inputs=list(self.sensors),
                          outputs=["dT"], name="tracking_controller")
