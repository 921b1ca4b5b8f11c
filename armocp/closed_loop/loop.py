"""Sample-and-hold closed loop on the nonlinear CasADi model."""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from .._newton import resolve, rest_jacobian_ode, value_ode
from .._quiet import captured_stderr
from ..errors import InvalidArgument, InvalidType
from ..inputs import TorqueInput, as_torque
from ..model import ArmModel
from .controller import SENSORS, TrackingController
from .pd import PDController
from .sampled import SampledController

__all__ = ["ClosedLoopRun", "simulate_closed_loop", "torque_pulse", "NOISE_ORDER"]

#: The order in which each sample's noise is drawn from ``numpy.random.default_rng(seed)``, one draw per
#: sensor whether it is used or not: runs with the same seed see the same encoder noise.
NOISE_ORDER: tuple[str, ...] = tuple(SENSORS)

Configuration = Literal["feedforward", "pd", "lqg", "lqg_only"]


@dataclasses.dataclass(frozen=True)
class ClosedLoopRun:
    """One sample-and-hold run on the nonlinear model, at the sample times.

    Attributes
    ----------
    configuration : str
        ``"feedforward"`` (no feedback), ``"pd"`` (PD hub loop alone), ``"lqg"`` (feedforward + LQR/Kalman)
        or ``"lqg_only"`` (LQR/Kalman around a zero feedforward, tracking the reference), or a
        :class:`~armocp.closed_loop.SampledController`'s own ``configuration`` (e.g. ``"mpc"``).
    t : ndarray, shape (n,)
        Sample times t_k = k T_s [s].
    x : ndarray, shape (n_states, n)
        The plant's state at t_k (``state_names``).
    torque : ndarray, shape (n,)
        Motor torque held over [t_k, t_k+1) [N m], after saturation. The last entry is the command at the
        last sample, which the run does not integrate past (a run continued from there applies it); it
        counts in ``saturated_samples`` and in the metrics' peak torque.
    disturbance : ndarray, shape (n,)
        External disturbance torque held over [t_k, t_k+1) [N m].
    tip_deflection, hub_angle : ndarray, shape (n,)
        The plant's tip deflection [m] and hub angle [rad] at t_k (true values, no noise).
    measurements : dict of str to ndarray, shape (n,)
        What the sensors read (with noise) at t_k, in their units.
    estimate : ndarray, shape (n_est, n)
        The Kalman estimate x_hat of the tracking error (the controller's ``state_names``; a
        SampledController's ``estimate()``, rows ``estimate_names``); empty (0, n) without an estimator.
    reference_hub_angle : ndarray, shape (n,)
        The reference hub angle [rad] at t_k (nan without a reference).
    saturated_samples : int
        Samples at which the torque bound clipped the command.
    plant_modes : tuple of int
        The plant's modes.
    state_names : tuple of str
        Names of the rows of ``x``.
    sample_time : float
        [s].
    torque_bound : float
        [N m] (inf: none).
    stats : dict
        ``wall_time`` [s], ``integrator_calls``, ``rtol``, ``atol``, ``seed``, ``noise``; ``controller``: a
        SampledController's ``stats()``.
    controller_state : tuple
        The LQR/Kalman controller's memory as it was at the last sample, before that sample's
        measurement: ``(x_bar, filter torque [N m])``. Passed as ``controller_state`` to a run with
        ``t0`` at that sample and ``x0`` the plant's state there, it continues the loop as if it had not
        stopped (with other noise draws); () for other configurations.
    status : str
        ``"success"``, ``"integrator_failure"`` or ``"controller_failure"`` (a SampledController's command not
        finite; the arrays then stop at the last sample reached, where the torque reads 0).
    message : str
        Why it stopped ("" on success).
    """

    configuration: str
    t: NDArray[np.float64]
    x: NDArray[np.float64]
    torque: NDArray[np.float64]
    disturbance: NDArray[np.float64]
    tip_deflection: NDArray[np.float64]
    hub_angle: NDArray[np.float64]
    measurements: dict[str, NDArray[np.float64]]
    estimate: NDArray[np.float64]
    reference_hub_angle: NDArray[np.float64]
    saturated_samples: int
    plant_modes: tuple[int, ...]
    state_names: tuple[str, ...]
    sample_time: float
    torque_bound: float
    stats: dict[str, Any]
    controller_state: tuple = ()
    status: str = "success"
    message: str = ""

    @property
    def success(self) -> bool:
        """``status == "success"``."""
        return self.status == "success"


def torque_pulse(amplitude: float, start: float, duration: float) -> TorqueInput:
    """A rectangular torque pulse: ``amplitude`` for start <= t < start + duration, 0 elsewhere.

    A step is a pulse with ``duration=math.inf``.

    Parameters
    ----------
    amplitude : float
        Torque [N m], finite.
    start : float
        Onset [s], finite.
    duration : float
        Length [s], > 0 (inf: a step).

    Returns
    -------
    TorqueInput
        Vectorised callable of time [s] -> N m.

    Raises
    ------
    InvalidArgument
        A non-finite amplitude or start, a duration that is not > 0.
    """
    from ..inputs import TabulatedTorque

    amplitude = _validate.real("amplitude", amplitude, unit="N m")
    start = _validate.real("start", start, unit="s")
    duration = _validate.positive("duration", duration, unit="s", allow_inf=True)
    end = start + (duration if math.isfinite(duration) else 1e12)   # a step: on for 1e12 s
    return TabulatedTorque([start, end], [amplitude, amplitude])


def _integrator(plant: ArmModel, Ts: float, rtol: float, atol: float) -> ca.Function:
    """The plant over one sample, torque held; the Newton iterations use the arm's Jacobian at rest on
    the node form (:mod:`armocp._newton`), which leaves the solution to the error test."""
    def build() -> ca.Function:
        dae = plant.dae()
        if resolve("auto", plant) == "rest":
            x, T = ca.MX.sym("x", plant.n_states), ca.MX.sym("T")
            dae = {"x": x, "p": T, "ode": rest_jacobian_ode(plant, x, T, value_ode(plant)[0])}
        with captured_stderr():
            return ca.integrator("closed_loop_plant", "cvodes", dae, 0.0, Ts,
                                 {"reltol": rtol, "abstol": atol, "max_num_steps": 100_000})
    return plant.cached(f"closed_loop.integrator.{Ts!r}.{rtol!r}.{atol!r}", build)


def simulate_closed_loop(plant: ArmModel, feedforward: object | None, t_final: float, *,
                         controller: TrackingController | PDController | SampledController | None = None,
                         reference: ClosedLoopRun | None = None, sample_time: float | None = None,
                         torque_bound: float = math.inf, disturbance: object | None = None, noise: bool = True,
                         seed: int = 0, rtol: float = 1e-8, atol: float = 1e-10, t0: float = 0.0,
                         x0: ArrayLike | None = None,
                         controller_state: tuple[ArrayLike, float] | None = None) -> ClosedLoopRun:
    """Run the sample-and-hold loop on the nonlinear model, from rest or from a given state.

    At each sample t_k: the sensors read the plant (plus Gaussian noise, ``noise=True``); the controller
    computes the motor torque T_k = T_ff(t_k) - K (x_hat_k - x_ref(t_k)) (LQR/Kalman), or
    K_p (theta_ref(t_k) - theta_k) - K_d theta_dot_k (PD), or what a :class:`SampledController`'s ``command``
    returns, or T_ff(t_k) (none); T_k is saturated at
    +-``torque_bound`` and held, with the disturbance torque d(t_k) added as an external hub torque,
    over [t_k, t_k+1) while one CVODES integrator (built once, the torque a parameter) carries the
    plant's state on.

    Parameters
    ----------
    plant : ArmModel
        The true plant (any modes, parameters; need not be the design model).
    feedforward : TorqueInput, callable, number or None
        T_ff [N m], sampled at t_k and held; None: zero.
    t_final : float
        End of the run [s], > t0; the run has round((t_final - t0) / T_s) >= 1 samples after t0.
    controller : TrackingController, PDController, SampledController or None
        The feedback; None: feedforward alone. A SampledController adds the feedforward itself if it wants it
        (its ``reset`` receives it).
    reference : ClosedLoopRun, optional
        The design model's nominal run under the same feedforward, without feedback (what
        ``simulate_closed_loop(controller.model, feedforward, t_final, sample_time=..., noise=False)``
        returns); computed here when a controller needs it and none is given (on the controller's design
        model; on ``plant`` for a PD loop, which has no model of its own), unless the run starts from
        ``x0``, where it must be given. It gives y_ref(t_k) for the Kalman filter and theta_ref(t_k) for
        the PD loop (and is passed to a SampledController's ``reset``); its samples start at t0.
    sample_time : float, optional
        [s], > 0; default the controller's (required without one).
    torque_bound : float
        Saturation of the motor torque [N m], > 0 (inf: none).
    disturbance : TorqueInput, callable, number or None
        External hub torque d(t) [N m] (e.g. :func:`torque_pulse`), sampled at t_k and held.
    noise : bool
        Add the sensors' noise (the controller's ``noise_std``) to the measurements.
    seed : int
        Seed of ``numpy.random.default_rng`` for the noise (drawn in :data:`NOISE_ORDER`).
    rtol, atol : float
        CVODES tolerances, > 0.
    t0 : float
        Time of the first sample [s], finite (the samples are t0 + k T_s).
    x0 : array, shape (plant.n_states,), optional
        The plant's state at t0 (``plant.state_names``); default at rest.
    controller_state : (array, float), optional
        The LQR/Kalman controller's memory at t0, ``(x_bar, filter torque)``, e.g. a previous run's
        ``controller_state``; default zero. Not with another controller.

    Returns
    -------
    ClosedLoopRun
        ``status="integrator_failure"`` (arrays up to the last sample reached) if CVODES stops,
        ``"controller_failure"`` if a SampledController's command is not finite.

    Raises
    ------
    InvalidArgument
        ``t_final`` not > t0, ``sample_time``, ``torque_bound``, ``rtol`` or ``atol`` not > 0; no sample
        time; a sample time or start that differs from the controller's or the reference's; a negative
        seed; an ``x0`` or ``controller_state`` of the wrong shape or not finite; ``x0`` with a controller
        and no reference; ``t_final`` less than half a sample time after t0; a feedforward or disturbance
        that is not finite at a sample time.
    InvalidType
        ``plant`` not an ArmModel, a controller of another type, an unusable feedforward or disturbance, a
        ``reference`` that is not a ClosedLoopRun.
    """
    plant = _validate.instance("plant", plant, ArmModel)
    t0 = _validate.real("t0", t0, unit="s")
    t_final = _validate.real("t_final", t_final, low=t0, low_open=True, unit="s")
    torque_bound = _validate.positive("torque_bound", torque_bound, unit="N m", allow_inf=True)
    rtol = _validate.positive("rtol", rtol)
    atol = _validate.positive("atol", atol)
    seed = _validate.integer("seed", seed, low=0)
    noise = _validate.flag("noise", noise)
    if controller is not None and not isinstance(controller, (TrackingController, PDController, SampledController)):
        raise InvalidType(f"controller must be TrackingController, PDController, SampledController or None, got "
                          f"{type(controller).__name__}")
    sampled = controller if isinstance(controller, SampledController) else None
    if sampled is not None and controller_state is not None:
        raise InvalidArgument("controller_state is given with a SampledController, which keeps its own memory; "
                              "allowed: controller_state only with a TrackingController")
    if sample_time is None:
        if controller is None:
            raise InvalidArgument("sample_time=None without a controller; allowed: a sample time > 0 [s]")
        sample_time = controller.sample_time
    Ts = _validate.positive("sample_time", sample_time, unit="s")
    if controller is not None and not math.isclose(Ts, controller.sample_time, rel_tol=1e-12):
        raise InvalidArgument(f"sample_time={Ts!r} differs from the controller's {controller.sample_time!r} s; "
                              "allowed: the controller's sample time")
    ff = None if feedforward is None else as_torque(feedforward)
    dist = None if disturbance is None else as_torque(disturbance)
    n = int(round((t_final - t0) / Ts))
    if n < 1:
        raise InvalidArgument(f"t_final={t_final!r} s is less than half a sample time ({Ts!r} s) after t0={t0!r} s: the "
                              "run would have no sample after its start; allowed: t_final >= t0 + sample_time")
    t = t0 + np.arange(n + 1) * Ts
    start_state = np.zeros(plant.n_states) if x0 is None else np.asarray(x0, dtype=float).ravel()
    if start_state.shape != (plant.n_states,) or not np.all(np.isfinite(start_state)):
        raise InvalidArgument(f"x0 must be finite with shape ({plant.n_states},) ordered as {plant.state_names}")
    if reference is not None:
        reference = _validate.instance("reference", reference, ClosedLoopRun)
    wants_reference = controller is not None and (sampled is None or sampled.needs_reference)
    if wants_reference and reference is None and x0 is not None:
        raise InvalidArgument("x0 is given with a controller but no reference; allowed: the reference run from the "
                              "same state (the design model's, without feedback)")

    if wants_reference and reference is None:
        design = controller.model if isinstance(controller, TrackingController) else plant
        if sampled is not None and sampled.model is not None:
            design = _validate.instance("controller.model", sampled.model, ArmModel)
        reference = simulate_closed_loop(design, ff, t_final, sample_time=Ts, noise=False, rtol=rtol, atol=atol,
                                         t0=t0)
    if reference is not None:
        if not math.isclose(reference.sample_time, Ts, rel_tol=1e-12) or reference.t.size < n + 1 or \
                abs(reference.t[0] - t0) > 1e-9 * max(1.0, abs(t0)):
            raise InvalidArgument(f"reference has sample time {reference.sample_time!r} s, {reference.t.size} "
                                  f"samples from t = {reference.t[0]:g} s; allowed: sample time {Ts!r} s and at least "
                                  f"{n + 1} samples from t0 = {t0:g} s")
    u_ff = np.zeros(n + 1) if ff is None else np.asarray(ff(t), dtype=float).reshape(n + 1)
    d = np.zeros(n + 1) if dist is None else np.asarray(dist(t), dtype=float).reshape(n + 1)
    for name, values in (("feedforward", u_ff), ("disturbance", d)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise InvalidArgument(f"the {name} torque is {float(values[bad[0]])!r} at the sample t = {t[bad[0]]:.6g} s; "
                                  "allowed: finite torques [N m]")

    if isinstance(controller, TrackingController):
        configuration = "lqg" if ff is not None else "lqg_only"
        sensors = controller.sensors
        sigma = dict(zip(sensors, controller.noise_std))
    elif isinstance(controller, PDController):
        configuration, sensors, sigma = "pd", ("hub_angle",), {"hub_angle": controller.noise_std}
    elif sampled is not None:
        configuration, sensors = str(sampled.configuration), tuple(sampled.sensors)
        unknown = [s for s in sensors if s not in SENSORS]
        if unknown or len(sampled.noise_std) != len(sensors):
            raise InvalidArgument(f"the controller's sensors={sensors!r} with noise_std={tuple(sampled.noise_std)!r}: "
                                  f"allowed: names from {', '.join(SENSORS)} and one noise level each")
        sigma = dict(zip(sensors, (float(v) for v in sampled.noise_std)))
    else:
        configuration, sensors, sigma = "feedforward", ("hub_angle", "root_moment"), {}
    if not noise:
        sigma = {}
    ref_y = {}
    if reference is not None:
        ref_y = {s: reference.measurements[s][: n + 1] for s in SENSORS}

    F = _integrator(plant, Ts, rtol, atol)
    out_rows = {s: plant.output_names.index(s) for s in ("tip_deflection", "hub_angle", "root_moment")}
    rng = np.random.default_rng(seed)
    X = np.zeros((plant.n_states, n + 1))
    T = np.zeros(n + 1)
    Y = {s: np.zeros(n + 1) for s in SENSORS}
    tip, hub = np.zeros(n + 1), np.zeros(n + 1)
    n_est = len(controller.state_names) if isinstance(controller, TrackingController) else \
        len(sampled.estimate_names) if sampled is not None else 0
    est = np.zeros((n_est, n + 1))
    x = start_state
    # controller memory
    xbar = np.zeros(n_est)
    f = 0.0
    if controller_state is not None:
        try:
            xbar_given, f_given = controller_state
            xbar = np.asarray(xbar_given, dtype=float).ravel()
            f = float(f_given)
        except (TypeError, ValueError):
            raise InvalidArgument(f"controller_state must be a pair (x_bar of {n_est} finite entries, a finite filter "
                                  "torque), as a run's controller_state gives it") from None
        if xbar.shape != (n_est,) or not np.all(np.isfinite(xbar)) or not math.isfinite(f):
            raise InvalidArgument(f"controller_state must be (x_bar of {n_est} finite entries, a finite filter "
                                  f"torque) for this controller; got shapes {xbar.shape} and {f!r}")
    theta_prev = 0.0
    saturated = 0
    status, message, last = "success", "", n
    start = time.perf_counter()
    if sampled is not None:
        sampled.reset(t, u_ff, reference, torque_bound)
    memory = (xbar.copy(), f)
    for k in range(n + 1):
        memory = (xbar.copy(), f)
        X[:, k] = x
        y = np.array(plant.outputs(x)).ravel()
        tip[k], hub[k] = y[out_rows["tip_deflection"]], y[out_rows["hub_angle"]]
        draws = rng.standard_normal(len(NOISE_ORDER))
        for i, s in enumerate(NOISE_ORDER):
            Y[s][k] = y[out_rows[s]] + sigma.get(s, 0.0) * draws[i]
        if isinstance(controller, TrackingController):
            dy = np.array([Y[s][k] - ref_y[s][k] for s in sensors])
            C, M = controller.C, controller.estimator_gain
            xhat = xbar + M @ (dy - C @ xbar)
            est[:, k] = xhat
            K = controller.gain
            if controller.rolloff is None:
                dT = -float(K @ xhat)
            else:
                a = controller.filter_pole
                dT = f
                f = a * f + (1.0 - a) * (-float(K[:-1] @ xhat) - float(K[-1]) * f)
            command = u_ff[k] + dT
        elif isinstance(controller, PDController):
            theta = Y["hub_angle"][k]
            rate = 0.0 if k == 0 else (theta - theta_prev) / Ts
            theta_prev = theta
            command = controller.kp * (ref_y["hub_angle"][k] - theta) - controller.kd * rate
        elif sampled is not None:
            command = float(sampled.command(k, {s: float(Y[s][k]) for s in sensors}))
            if n_est:
                est[:, k] = sampled.estimate()
        else:
            command = u_ff[k]
        if not math.isfinite(command):
            status, message, last = "controller_failure", f"the controller's command at t = {t[k]:.6g} s is {command!r}", k
            T[k] = 0.0
            break
        applied = min(max(command, -torque_bound), torque_bound)
        saturated += applied != command
        T[k] = applied
        if isinstance(controller, TrackingController):
            xbar = controller.A_d @ xhat + controller.B_d[:, 0] * (applied - u_ff[k])
        elif sampled is not None:
            sampled.applied(k, applied)
        if k == n:
            break
        try:
            with captured_stderr():
                x = np.array(F(x0=x, p=applied + d[k])["xf"]).ravel()
        except RuntimeError as err:
            status, message, last = "integrator_failure", f"CVODES stopped in [{t[k]:.6g}, {t[k + 1]:.6g}] s: {err}", k
            break
    keep = slice(0, last + 1)
    ref_theta = reference.hub_angle[: n + 1][keep] if reference is not None else np.full(last + 1, np.nan)
    stats = {"wall_time": time.perf_counter() - start, "integrator_calls": last, "rtol": rtol, "atol": atol,
             "seed": seed, "noise": noise}
    if sampled is not None:
        stats["controller"] = sampled.stats()
    return ClosedLoopRun(configuration=configuration, t=t[keep], x=X[:, keep], torque=T[keep], disturbance=d[keep],
                         tip_deflection=tip[keep], hub_angle=hub[keep],
                         measurements={s: Y[s][keep] for s in SENSORS}, estimate=est[:, keep],
                         reference_hub_angle=ref_theta, saturated_samples=int(saturated), plant_modes=plant.modes,
                         state_names=plant.state_names, sample_time=Ts, torque_bound=torque_bound, stats=stats,
                         controller_state=memory if isinstance(controller, TrackingController) else (),
                         status=status, message=message)


def _on_sample_grid(name: str, value: float, sample_time: float, whose: str = "") -> None:
    """``value`` [s] must be a multiple of ``sample_time`` (to 1e-6 of a sample), else InvalidArgument naming it."""
    if abs(value / sample_time - round(value / sample_time)) > 1e-6:
        raise InvalidArgument(f"{name}={value!r} s is not a sample time{whose}; allowed: a multiple of "
                              f"sample_time={sample_time!r} s")
