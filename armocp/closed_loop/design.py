"""The tracking controller: LQR + Kalman filter on armocp's linearisation of the design model.

The LQR/Kalman design works on the *tracking error*: dx = x - x_ref(t), dy = y - y_ref(t),
dT = T - T_ff(t), with x_ref, y_ref the design model's nominal response to the feedforward torque
T_ff (see :func:`armocp.closed_loop.simulate_closed_loop`). The error obeys, to first order, the
linearisation of the design model at rest with a free hub (:func:`armocp.linearize`, ``hub="free"``),
discretised by zero-order hold at the sample time. The base coordinates of a compliant base
(modes near 700 rad/s with S = 1e6, above the loop's bandwidth and, at 5 ms, above the Nyquist
frequency) are residualised (``control.modred(..., method="matchdc")``: the base follows the arm
quasi-statically), so the estimator's state is (phi, q_1..q_N, and their rates) of the design model.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, Literal

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from ..errors import InvalidArgument, InvalidType
from ..model import ArmModel
from ..parameters import ArmParameters
from ._checks import _check_observable, _matrix, _riccati

__all__ = ["SENSORS", "DAMPING_FIRST", "TrackingController", "design_tracking_controller", "design_linear_model"]

#: The measurements a real arm has: name -> (unit, default noise standard deviation in that unit).
#: hub_angle: the hub encoder, 1e-6 rad (a 2^21-count-per-revolution encoder: quantum 3.0e-6 rad,
#: standard deviation quantum / sqrt(12) = 8.7e-7 rad); root_moment: a strain-gauge bridge at the
#: clamped root read as the bending moment EI/l sum q_i Phi_i''(0) [N m], 1e-3 N m (0.01 % of a
#: 10 N m range). Tip noise they leave in the loop: docs/ocp.md, "Feedback around the optimal torque".
SENSORS: Mapping[str, tuple[str, float]] = {"hub_angle": ("rad", 1e-6), "root_moment": ("N m", 1e-3)}

Method = Literal["discrete", "continuous"]

#: Weights for ``design_tracking_controller(model, **DAMPING_FIRST)``: found by the same search as the defaults
#: without the 1/s decay bound on the slow poles. The hub-angle loop is then very slow (gain crossover near
#: 0.14 rad/s): the feedback nearly only damps the arm, leaves the hub angle to the feedforward, and lets a torque
#: disturbance push the hub away for seconds.
DAMPING_FIRST: Mapping[str, Any] = MappingProxyType(dict(
    tip_error=2.5e-4, angle_error=0.15, tip_rate_error=0.17, torque_weight=0.17, rolloff=460.0, torque_noise=0.075,
    state_noise=1e-2, decay_rate=0.0))


def _check_model(name: str, model: Any) -> ArmModel:
    return _validate.instance(name, model, ArmModel)


def _check_sensors(sensors: Any) -> tuple[str, ...]:
    if isinstance(sensors, str) or not isinstance(sensors, Sequence):
        raise InvalidArgument(f"sensors={sensors!r} is not a sequence of sensor names; allowed: a tuple of "
                              f"{', '.join(map(repr, SENSORS))}")
    names = tuple(sensors)
    if not names:
        raise InvalidArgument("sensors=() has no measurement: an observer needs at least one; allowed: a tuple of "
                              f"{', '.join(map(repr, SENSORS))} (the hub angle is needed to observe the rigid-body angle)")
    for n in names:
        _validate.choice("sensors", n, SENSORS)
    if len(set(names)) != len(names):
        raise InvalidArgument(f"sensors={sensors!r} names a sensor twice; allowed: each of "
                              f"{', '.join(map(repr, SENSORS))} at most once")
    return names


def _check_noise(noise_std: Mapping[str, float] | None, sensors: tuple[str, ...]) -> tuple[float, ...]:
    if noise_std is None:
        noise_std = {}
    if not isinstance(noise_std, Mapping):
        raise InvalidType(f"noise_std must be a mapping of sensor name to standard deviation, got "
                          f"{type(noise_std).__name__}")
    unknown = sorted(set(noise_std) - set(sensors))
    if unknown:
        raise InvalidArgument(f"noise_std={dict(noise_std)!r} names {unknown}, not among sensors={sensors!r}; "
                              f"allowed: keys from {sensors!r}")
    return tuple(_validate.positive(f"noise_std[{n!r}]", noise_std.get(n, SENSORS[n][1]), unit=SENSORS[n][0])
                 for n in sensors)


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


def _lqr_weights(sys: control.StateSpace, n_gain: int, tip_error: float, angle_error: float,
                 tip_rate_error: float | None, torque_weight: float) -> tuple[NDArray, NDArray]:
    """Bryson's rule on the outputs: Q = C_tip' C_tip / tip^2 + C_phi' C_phi / angle^2 (+ C_v' C_v / v^2 with
    C_v = C_tip A the tip's rate), R = 1 / T^2."""
    n = sys.nstates
    ct = np.zeros((1, n_gain))
    ch = np.zeros((1, n_gain))
    ct[0, :n] = sys.C[0]
    ch[0, :n] = sys.C[1]
    Q = ct.T @ ct / tip_error**2 + ch.T @ ch / angle_error**2
    if tip_rate_error is not None:
        cv = np.zeros((1, n_gain))
        cv[0, :n] = sys.C[0] @ np.asarray(sys.A)
        Q = Q + cv.T @ cv / tip_rate_error**2
    return Q, np.array([[1.0 / torque_weight**2]])


def design_tracking_controller(model: ArmModel, *, sample_time: float = 0.005,
                               sensors: Sequence[str] = ("hub_angle", "root_moment"),
                               noise_std: Mapping[str, float] | None = None, tip_error: float = 1e-4,
                               angle_error: float = 0.08, tip_rate_error: float | None = 7.5e-3,
                               torque_weight: float = 0.125, Q: ArrayLike | None = None, R: ArrayLike | None = None,
                               rolloff: float | None = 160.0, torque_noise: float = 0.75, state_noise: float = 0.04,
                               decay_rate: float = 1.35, method: Method = "discrete",
                               gain: ArrayLike | None = None) -> TrackingController:
    """Design the LQR + Kalman tracking controller on the design model's linearisation.

    The default weights are Bryson's rule with the values a random search on the linear loop chose
    (docs/closed_loop_tuning.py): the largest worst-case ratio of residual vibration without and with feedback
    over true plants with EI x 0.8, EI x 1.2 and (EI x 0.8, base K x 0.5), 5 modes, for the design on modes 1-3
    of Table 1, with the loop stable on those plants and the nominal one at 0.7 and 1.4 times the gain, and every
    closed-loop pole below 40 rad/s decaying at 1/s or faster. They damp the arm hard (0.1 mm of tip error or
    7.5 mm/s of tip rate are worth 0.125 N m) and hold the hub angle loosely (0.08 rad, with the prescribed
    decay rate 1.35/s): the feedforward brings the hub to its angle. :data:`DAMPING_FIRST` holds the hub more
    loosely still and damps more. A model far from Table 1 deserves its own weights.

    Parameters
    ----------
    model : ArmModel
        The design model (the estimator lives in its coordinates, base residualised).
    sample_time : float
        Sample time [s], > 0. On a compliant base the design model residualises the base, whose modes are
        undamped in the model, so nothing damps the loop's spillover into them: with the default weights on
        the paper's base the loop on modes 1-3 is stable at 3 ms and longer, and at 2 ms and 1 ms its
        tangential base mode (735-739 rad/s) grows at 0.002-0.011 /s, which ``status`` and ``message`` report
        (docs/ocp.md, "The sample time and the compliant base").
    sensors : sequence of str
        Measured outputs, from :data:`SENSORS`: ``"hub_angle"`` (encoder) and/or ``"root_moment"``
        (root strain gauge). The arm modes and the rigid-body angle must be observable from them.
    noise_std : mapping of str to float, optional
        Standard deviation of each sensor's noise, > 0 (rad, N m); default from :data:`SENSORS`.
    tip_error : float
        Bryson's rule: the tip deflection error [m] worth the torque ``torque_weight``.
    angle_error : float
        Bryson's rule: the hub angle error [rad] worth the torque ``torque_weight``.
    tip_rate_error : float or None
        Bryson's rule: the tip deflection rate error [m/s] worth the torque ``torque_weight`` (active
        damping); None: no weight on it.
    torque_weight : float
        Bryson's rule: the torque [N m] (e.g. the torque bound).
    Q : array, optional
        The LQR state weight instead of Bryson's rule, shape (n_gain, n_gain), symmetric PSD: the
        estimator's states (``state_names``), then the roll-off filter's torque when ``rolloff`` is set.
    R : array, optional
        The LQR torque weight instead of 1 / ``torque_weight``^2, shape (1, 1) [1/(N m)^2], > 0.
    rolloff : float or None
        Corner frequency [rad/s] of the first-order roll-off filter on the feedback torque (part of the
        LQR design); None: no filter.
    torque_noise : float
        Kalman process noise: the standard deviation [N m] of a torque disturbance held over each sample.
    state_noise : float
        Kalman process noise on every state: its standard deviation per sample, in the state's unit (rad,
        -, rad/s, 1/s); stands for the model error, and keeps the filter from trusting the model's
        frequencies too far. >= 0.
    decay_rate : float
        Prescribed degree of stability alpha [1/s], >= 0 (Anderson & Moore): the LQR and the Kalman filter are
        designed on A_d / rho, B_d / rho with rho = exp(-alpha T_s) (``control.lqr``: on A + alpha I), so that on
        the design model every closed-loop pole decays at least as fast as exp(-alpha t).
    method : {"discrete", "continuous"}
        ``control.dlqr`` on the zero-order-hold model, or ``control.lqr`` on the continuous one applied at
        ``sample_time`` (emulation: degrades as the sample time grows).
    gain : array, optional
        A state-feedback gain to use instead of the LQR's, shape (n_gain,) [N m per unit state] (e.g. to
        analyse a given design); ``Q``, ``R`` and ``method`` are then unused.

    Returns
    -------
    TrackingController
        With ``status`` ``"stable"`` or ``"unstable"`` (closed-loop poles on the design model's own
        linearisation, base included); an unstable design is reported, not raised. Stable on the design model
        is not stable on the arm: on the undamped model the default designs on 1-3 modes grow in the first arm
        modes they leave out (spillover); check ``loop_analysis(ctrl, spillover_plant(plant, sample_time))``
        (docs/ocp.md, "Spillover on the converged plant").

    Raises
    ------
    InvalidArgument
        A sample time, noise standard deviation, Bryson value or roll-off frequency that is not > 0 (a Bryson
        value also outside 1e-150 to 1e150, where its weight 1/value^2 is 0 or inf in floating point); no
        sensor, an unknown or repeated one; a measurement set from which a mode is unobservable (the
        message names the modes); a sample time that puts two modes on one discrete pole; ``Q``, ``R`` or
        ``gain`` of the wrong shape or not PSD; an unknown ``method``.
    InvalidType
        ``model`` is not an ArmModel; ``noise_std`` is not a mapping.
    AnalysisError
        The LQR or the Kalman filter's Riccati equation has no finite solution (weights or noise levels
        many decades apart); the message names the options.

    Examples
    --------
    >>> import armocp
    >>> from armocp.closed_loop import design_tracking_controller
    >>> ctrl = design_tracking_controller(armocp.ArmModel(armocp.ArmParameters.paper(), (1,)))
    >>> ctrl.status, ctrl.state_names
    ('stable', ('phi', 'q1', 'phi_dot', 'q1_dot'))
    """
    options = MappingProxyType(dict(
        sample_time=sample_time, sensors=tuple(sensors) if isinstance(sensors, (list, tuple)) else sensors,
        noise_std=None if noise_std is None else MappingProxyType(dict(noise_std)) if isinstance(noise_std, Mapping)
        else noise_std, tip_error=tip_error, angle_error=angle_error, tip_rate_error=tip_rate_error,
        torque_weight=torque_weight, Q=Q, R=R, rolloff=rolloff, torque_noise=torque_noise, state_noise=state_noise,
        decay_rate=decay_rate, method=method, gain=gain))
    model = _check_model("model", model)
    Ts = _validate.positive("sample_time", sample_time, unit="s")
    sensors = _check_sensors(sensors)
    sigma = _check_noise(noise_std, sensors)
    tip_error = _validate.positive("tip_error", tip_error, unit="m")
    angle_error = _validate.positive("angle_error", angle_error, unit="rad")
    if tip_rate_error is not None:
        tip_rate_error = _validate.positive("tip_rate_error", tip_rate_error, unit="m/s")
    torque_weight = _validate.positive("torque_weight", torque_weight, unit="N m")
    if rolloff is not None:
        rolloff = _validate.positive("rolloff", rolloff, unit="rad/s")
    torque_noise = _validate.real("torque_noise", torque_noise, low=0.0, unit="N m")
    state_noise = _validate.real("state_noise", state_noise, low=0.0)
    method = _validate.choice("method", method, ("discrete", "continuous"))
    alpha = _validate.real("decay_rate", decay_rate, low=0.0, unit="1/s")
    rho = math.exp(-alpha * Ts)

    sys = design_linear_model(model)
    n = sys.nstates
    state_names = tuple(sys.state_labels)
    dsys = control.c2d(sys, Ts, "zoh")
    Ad, Bd = np.asarray(dsys.A), np.asarray(dsys.B)
    rows = {"hub_angle": 1, "root_moment": 2}
    C = np.vstack([sys.C[rows[s]] for s in sensors])
    _check_observable(np.asarray(sys.A), Ts, C, state_names, sensors)

    n_gain = n + (0 if rolloff is None else 1)
    for name, value, unit in (("tip_error", tip_error, "m"), ("angle_error", angle_error, "rad"),
                              ("tip_rate_error", tip_rate_error, "m/s"), ("torque_weight", torque_weight, "N m")):
        if value is not None and not 1e-150 <= value <= 1e150:     # 1 / value^2 would be 0 or inf
            raise InvalidArgument(f"{name}={value!r} {unit}: its Bryson weight 1/{name}^2 is not a finite positive "
                                  f"number; allowed: 1e-150 to 1e150 {unit}")
    if Q is None:
        Qm, Rd = _lqr_weights(sys, n_gain, tip_error, angle_error, tip_rate_error, torque_weight)
    else:
        Qm, Rd = _matrix("Q", Q, (n_gain, n_gain), "per unit state^2"), None
    if R is not None:
        Rm = _matrix("R", R, (1, 1), "1/(N m)^2")
        if Rm[0, 0] <= 0:
            raise InvalidArgument(f"R={Rm.tolist()!r} is not > 0; allowed: a positive 1x1 matrix [1/(N m)^2]")
    else:
        Rm = Rd if Rd is not None else np.array([[1.0 / torque_weight**2]])

    if gain is not None:
        K = np.asarray(gain, dtype=float).ravel()
        if K.shape != (n_gain,) or not np.all(np.isfinite(K)):
            raise InvalidArgument(f"gain of shape {K.shape} is not a finite vector of {n_gain} entries; allowed: "
                                  f"shape ({n_gain},), ordered as {state_names + (('T_filter',) if rolloff else ())}")
    else:
        if rolloff is None:
            Aa, Ba = (Ad, Bd) if method == "discrete" else (np.asarray(sys.A), np.asarray(sys.B))
        elif method == "discrete":
            a = math.exp(-rolloff * Ts)
            Aa = np.block([[Ad, Bd], [np.zeros((1, n)), np.array([[a]])]])
            Ba = np.vstack([np.zeros((n, 1)), [[1.0 - a]]])
        else:
            Aa = np.block([[np.asarray(sys.A), np.asarray(sys.B)], [np.zeros((1, n)), np.array([[-rolloff]])]])
            Ba = np.vstack([np.zeros((n, 1)), [[rolloff]]])
        with _riccati("the LQR gain", options):
            if method == "discrete":
                K = np.asarray(control.dlqr(Aa / rho, Ba / rho, Qm, Rm)[0]).ravel()
            else:
                K = np.asarray(control.lqr(Aa + alpha * np.eye(Aa.shape[0]), Ba, Qm, Rm)[0]).ravel()

    G = np.hstack([Bd, np.eye(n)])
    QN = np.diag([torque_noise**2] + [state_noise**2] * n)
    RN = np.diag(np.square(sigma))
    if not QN.any():
        raise InvalidArgument("torque_noise=0 and state_noise=0: the Kalman filter would ignore the measurements; "
                              "allowed: either > 0")
    # the process noise as the state's covariance, made exactly symmetric: control.dlqe forms G QN G' itself and
    # refuses it ("QN must be a symmetric matrix") when its rounding differs by more than an absolute eps
    W = G @ QN @ G.T
    W = 0.5 * (W + W.T)
    with _riccati("the Kalman gain", options):
        _, P, _ = control.dlqe(Ad / rho, np.eye(n) / rho, C, W, RN)    # rho = 1: the steady-state Kalman filter
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + RN)
    L = Ad @ M

    from .analysis import loop_analysis

    draft = TrackingController(model=model, sample_time=Ts, sensors=sensors, noise_std=sigma, state_names=state_names,
                               A_d=Ad, B_d=Bd, C=C, gain=K, estimator_gain=M, predictor_gain=np.asarray(L),
                               rolloff=rolloff, Q=Qm, R=Rm, method=method, analysis=None, status="", message="",
                               options=options)
    analysis = loop_analysis(draft, model)
    status = "stable" if analysis.stable else "unstable"
    message = (f"closed loop on the design model ({len(model.modes)} modes): {analysis.message}")
    if not analysis.stable and not analysis.largest_pole_in_design_model:
        # on its own design model, the only modes the design lacks are the compliant base's (residualised)
        message += (f"; that is a mode of the compliant base, which the design model residualises and the model does "
                    f"not damp, so nothing damps the loop's spillover into it at sample_time={Ts:g} s: a longer "
                    f"sample time or a rigid base (docs/ocp.md, 'The sample time and the compliant base')")
    return dataclasses.replace(draft, analysis=analysis, status=status, message=message)
