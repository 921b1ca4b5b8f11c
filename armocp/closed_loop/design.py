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

import contextlib
import dataclasses
import math
from collections.abc import Iterator, Mapping, Sequence
from types import MappingProxyType
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from ..errors import AnalysisError, InvalidArgument, InvalidType
from ..model import ArmModel
from .controller import SENSORS, Method, TrackingController, _check_model, design_linear_model
from .margins import loop_analysis

__all__ = ["DAMPING_FIRST", "design_tracking_controller"]

#: Weights for ``design_tracking_controller(model, **DAMPING_FIRST)``: found by the same search as the defaults
#: without the 1/s decay bound on the slow poles. The hub-angle loop is then very slow (gain crossover near
#: 0.14 rad/s): the feedback nearly only damps the arm, leaves the hub angle to the feedforward, and lets a torque
#: disturbance push the hub away for seconds.
DAMPING_FIRST: Mapping[str, Any] = MappingProxyType(dict(
    tip_error=2.5e-4, angle_error=0.15, tip_rate_error=0.17, torque_weight=0.17, rolloff=460.0, torque_noise=0.075,
    state_noise=1e-2, decay_rate=0.0))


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


@contextlib.contextmanager
def _riccati(what: str, options: Mapping[str, Any]) -> Iterator[None]:
    """A Riccati equation without a finite solution (weights or noise levels many decades apart) as an
    :class:`~armocp.errors.AnalysisError` that names the options, not as numpy's, scipy's or python-control's
    own exception."""
    try:
        yield
    except (np.linalg.LinAlgError, ValueError, OverflowError, control.ControlArgument) as exc:
        # ValueError: scipy's Schur reordering failed; OverflowError, ControlArgument: weights so extreme that the
        # matrices overflow or lose their symmetry
        chosen = ", ".join(f"{k}={options[k]!r}" for k in ("tip_error", "angle_error", "tip_rate_error",
                                                               "torque_weight", "torque_noise", "state_noise",
                                                               "decay_rate", "sample_time") if k in options)
        raise AnalysisError(f"no controller: {what}'s Riccati equation has no finite solution ({exc}) with "
                            f"{chosen}; allowed: weights and noise levels closer to the defaults "
                            f"(docs/guide/closed_loop.md, 'Feedback around the optimal torque')") from exc


def _matrix(name: str, value: ArrayLike, shape: tuple[int, int], unit: str) -> NDArray[np.float64]:
    a = np.asarray(value, dtype=float)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise InvalidArgument(f"{name} of shape {a.shape} is not a finite {shape[0]}x{shape[1]} matrix; allowed: "
                              f"finite, shape {shape} [{unit}]")
    if not np.allclose(a, a.T, rtol=1e-10, atol=0.0) or np.linalg.eigvalsh(0.5 * (a + a.T)).min() < -1e-12 * max(
            1.0, float(np.abs(a).max())):
        raise InvalidArgument(f"{name} is not symmetric positive semi-definite; allowed: a symmetric PSD matrix [{unit}]")
    return 0.5 * (a + a.T)


def _check_observable(A: NDArray, Ts: float, C: NDArray, state_names: tuple[str, ...],
                      sensors: tuple[str, ...]) -> None:
    """The PBH test on each eigenvalue of the continuous plant (A and the rows of C scaled to unit norm), then
    the sampling: two modes whose eigenvalues exp(lambda T_s) coincide cannot be told apart by the sampled
    loop. (A numerical rank of the sampled system's observability matrix refused the rigid-body angle of a
    3-mode arm at 10 kHz: the powers of A_d = exp(A T_s) are then too nearly alike.)"""
    n = A.shape[0]
    lam, V = np.linalg.eig(A)
    a = max(float(np.linalg.norm(A, 2)), 1e-300)
    Cs = C / np.maximum(np.linalg.norm(C, axis=1, keepdims=True), 1e-300)
    blind = []
    for k, z in enumerate(lam):
        sv = np.linalg.svd(np.vstack([(z * np.eye(n) - A) / a, Cs]), compute_uv=False)
        if sv[-1] < 1e-9 * sv[0]:
            dominant = state_names[int(np.argmax(np.abs(V[:, k])))]
            blind.append(f"{abs(z):.3g} rad/s (mostly {dominant})")
    if not blind:
        zd = np.exp(lam * Ts)
        for i in range(n):
            for j in range(i + 1, n):
                if abs(lam[i] - lam[j]) > 1e-6 * a and abs(zd[i] - zd[j]) < 1e-9:
                    raise InvalidArgument(
                        f"sample_time={Ts!r} s aliases the modes at {abs(lam[i]):.4g} and {abs(lam[j]):.4g} rad/s "
                        f"onto one discrete pole: the sampled loop cannot tell them apart; allowed: a sample time "
                        f"that is not a multiple of 2 pi / {abs(lam[i].imag - lam[j].imag):.4g} s")
        return
    rank = n - len(blind)
    raise InvalidArgument(f"sensors={sensors!r}: the observability matrix has rank {rank} of {n}; unobservable "
                          f"mode(s): {'; '.join(sorted(set(blind)))}; allowed: a measurement set "
                          "that observes every mode, e.g. ('hub_angle',) or ('hub_angle', 'root_moment')")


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
    (benchmarks/closed_loop_tuning.py): the largest worst-case ratio of residual vibration without and with feedback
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
        (docs/guide/closed_loop.md, "The sample time and the compliant base").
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
        The LQR torque weight instead of ``1 / torque_weight**2``, shape (1, 1) [1/(N m)^2], > 0.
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
        (docs/guide/closed_loop.md, "Spillover on the converged plant").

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
                    f"sample time or a rigid base (docs/guide/closed_loop.md, 'The sample time and the compliant base')")
    return dataclasses.replace(draft, analysis=analysis, status=status, message=message)
