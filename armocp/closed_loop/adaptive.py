"""Identify the payload and the arm's rigidity in flight, re-plan the feedforward, and go on with the loop.

A feedback loop around a torque designed for the wrong arm is still correcting after the manoeuvre:
with a heavier payload the hub falls behind while it accelerates and runs past while it brakes, and
moving it back after the end deflects the tip quasi-statically (docs/guide/closed_loop.md, "Why 100x is out of reach
of this loop"). The loop's own measurements tell what the arm is: in the first second or two of the
manoeuvre the encoder and the strain gauge fix the tip mass and EI to a fraction of a percent.
:func:`simulate_adaptive_loop` runs the loop to ``replan_at``, fits the two by least squares
(:func:`~armocp.closed_loop.identify_arm`), re-plans the rest of the manoeuvre on the identified model from the state it
has reached (:func:`~armocp.closed_loop.replan_feedforward`), redesigns the controller on that model, and runs the loop on
to the end with the new feedforward and reference.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import time
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _validate
from ..errors import InvalidArgument, InvalidType
from ..inputs import TabulatedTorque, as_torque
from ..model import ArmModel
from .controller import TrackingController, _model_like
from .design import design_tracking_controller
from .identify import Identification, identify_arm
from .loop import ClosedLoopRun, _on_sample_grid, simulate_closed_loop
from .replan import Replan, replan_feedforward

__all__ = ["AdaptiveRun", "SECOND_PHASE_LIGHT", "simulate_adaptive_loop"]


@dataclasses.dataclass(frozen=True)
class AdaptiveRun:
    """A closed loop that identified the arm part-way and re-planned its feedforward.

    Attributes
    ----------
    run : ClosedLoopRun
        The whole run (configuration ``"lqg_replan"``): the loop with the old feedforward and controller
        up to ``replan_time``, with the new ones from there on; only the first phase (configuration
        ``"lqg"``) when the loop stopped there.
    identification : Identification or None
        What the fit found at ``replan_time`` (None: the loop failed before).
    replan : Replan or None
        The new feedforward and its reference (None: not re-planned).
    controller : TrackingController
        The controller of the second phase (redesigned on the identified model, or the original).
    replan_time : float
        [s].
    status : str
        ``"success"``; ``"integrator_failure"`` (CVODES stopped, on the plant or on the identified model:
        ``run`` up to there, or the first phase);
        ``"identification_failed"`` (the fit did not converge: ``run`` is the first phase, nothing
        re-planned); ``"replan_not_converged"`` (the re-plan missed its tolerance; the loop ran on with
        it); ``"unstable_redesign"`` (the controller redesigned on the identified model is unstable on it;
        the loop ran on with the original controller).
    message : str
        For a person.
    """

    run: ClosedLoopRun
    identification: Identification | None
    replan: Replan | None
    controller: TrackingController
    replan_time: float
    status: str
    message: str

    @property
    def success(self) -> bool:
        """``status == "success"``."""
        return self.status == "success"


#: ``second_options`` for a design model that has converged (five modes of Table 1), after a fit that explains the
#: measurements to a few noise standard deviations: the re-planned feedforward is then nearly right, and the first
#: phase's tip weights and decay bound mostly pass the sensors' noise to the tip. A light tip weight, no prescribed
#: decay and a heavier torque weight (what they buy with the default sensors: docs/guide/closed_loop.md, "Spillover on the
#: converged plant"). Not for a three-mode design, whose model misses what modes 4-5 do.
SECOND_PHASE_LIGHT: Mapping[str, Any] = MappingProxyType(dict(tip_error=3e-3, tip_rate_error=0.1, torque_weight=0.5,
                                                                decay_rate=0.0))

#: what ``second_options`` may set: the second phase keeps the first one's sample time and sensors (the loop's
#: samples and measurements go on), and designs on the identified model
_SECOND_OPTIONS = tuple(k for k in inspect.signature(design_tracking_controller).parameters
                        if k not in ("model", "sample_time", "sensors"))


_FIT_FAILURES = {"not_converged": "did not converge",
                 "not_identifiable": "does not determine the tip mass and EI to within their own scale"}


def _check_second_options(second_options: Mapping[str, Any] | None) -> None:
    if second_options is None:
        return
    if not isinstance(second_options, Mapping):
        raise InvalidType(f"second_options must be a mapping of design_tracking_controller's keyword arguments, got "
                          f"{type(second_options).__name__}")
    for key in second_options:
        if key not in _SECOND_OPTIONS:
            raise InvalidArgument(f"second_options[{key!r}]: not an option of the second phase's design; allowed: "
                                  f"{', '.join(_SECOND_OPTIONS)} (the sample time and sensors stay the first phase's)")


def simulate_adaptive_loop(plant: ArmModel, feedforward: object, t_end: float, angle: float, t_final: float, *,
                           controller: TrackingController, replan_at: float = 1.5, redesign: bool = True,
                           second_options: Mapping[str, Any] | None = None, fit_damping: bool = False,
                           torque_bound: float = math.inf, disturbance: object | None = None, noise: bool = True,
                           seed: int = 0) -> AdaptiveRun:
    """The LQR/Kalman loop that identifies the tip mass and EI (optionally the damping) at ``replan_at`` and re-plans.

    Up to ``replan_at`` it is :func:`~armocp.closed_loop.simulate_closed_loop` with ``controller`` and
    ``feedforward``. There :func:`identify_arm` fits the tip mass and EI of the controller's design model to
    the measurements so far; the identified model is run from rest under the torque the loop applied, which
    gives its state at ``replan_at``; :func:`replan_feedforward` corrects the feedforward from that state to
    rest at ``angle`` at ``t_end``; with ``redesign`` the controller is designed again on the identified model
    (``design_tracking_controller(identified, **controller.options)``). The loop goes on from the plant's
    state with the new feedforward, reference and controller, its estimated error reset to zero (the identified
    model's state is the better estimate: the first phase's Kalman filter works in the coordinates of the wrong
    model). The feedback torque the loop applied at ``replan_at`` is handed
    over to the new feedforward (``handover`` of :func:`replan_feedforward`, faded out along the plan), so the
    motor torque stays continuous and the plan knows it. The noise of the second phase is drawn with
    ``seed + 1``.

    Parameters
    ----------
    plant : ArmModel
        The true plant.
    feedforward : TorqueInput or callable
        The feedforward designed on the controller's design model [N m].
    t_end : float
        End of the manoeuvre [s] (a sample time).
    angle : float
        Target hub angle [rad].
    t_final : float
        End of the run [s], >= t_end.
    controller : TrackingController
        The loop's controller (its design model is the model the fit adjusts).
    replan_at : float
        When to identify and re-plan [s], in (0, t_end), rounded to the nearest sample time, at least 20
        samples in. Later gives the fit more data and the plan less time.
    redesign : bool
        Design the controller of the second phase on the identified model.
    fit_damping : bool
        Fit the modal damping ratio too (``identify_arm(..., fit_damping=True)``): for an arm whose damping the
        design model lacks or has wrong, the re-plan and the redesign then use the fitted one (docs/guide/closed_loop.md,
        "Spillover on the converged plant").
    second_options : mapping, optional
        Keyword arguments of :func:`~armocp.closed_loop.design_tracking_controller` that replace the
        controller's own in the second phase's design (other weights once the model fits; docs/guide/closed_loop.md,
        "Identify and re-plan", measures what lighter ones change); only with ``redesign``.
    torque_bound : float
        Saturation of the motor torque [N m] (inf: none).
    disturbance : TorqueInput, callable, number or None
        External hub torque [N m], in both phases.
    noise : bool
        Sensor noise on.
    seed : int
        Noise seed of the first phase (the second draws with ``seed + 1``).

    Returns
    -------
    AdaptiveRun
        With a ``status`` other than ``"success"`` (and what was run) when the integrator, the fit, the
        re-plan or the redesign fails.

    Raises
    ------
    InvalidArgument
        Times out of order or too early for the fit, ``t_end`` or ``t_final`` not a sample time of the
        controller, ``second_options`` without ``redesign`` or with a key the second phase cannot take
        (its sample time and sensors are the first phase's), and what
        :func:`~armocp.closed_loop.simulate_closed_loop` raises.
    InvalidType
        ``second_options`` is not a mapping.
    """
    plant = _validate.instance("plant", plant, ArmModel)
    controller = _validate.instance("controller", controller, TrackingController)
    t_end = _validate.positive("t_end", t_end, unit="s")
    t_final = _validate.real("t_final", t_final, low=t_end, unit="s")
    replan_at = _validate.real("replan_at", replan_at, low=0.0, high=t_end, low_open=True, high_open=True, unit="s")
    redesign = _validate.flag("redesign", redesign)
    fit_damping = _validate.flag("fit_damping", fit_damping)
    seed = _validate.integer("seed", seed, low=0)
    if second_options is not None and not redesign:
        raise InvalidArgument("second_options without redesign; allowed: second_options with redesign=True")
    _check_second_options(second_options)
    Ts = controller.sample_time
    for name, value in (("t_end", t_end), ("t_final", t_final)):
        _on_sample_grid(name, value, Ts, " of the controller")
    if round(replan_at / Ts) < 19:
        raise InvalidArgument(f"replan_at={replan_at!r} s leaves {round(replan_at / Ts) + 1} samples for the fit; "
                              f"allowed: at least 20 (replan_at >= {19 * Ts:g} s)")
    if round(replan_at / Ts) >= round(t_end / Ts):
        raise InvalidArgument(f"replan_at={replan_at!r} s is on or after the last sample before t_end={t_end!r} s "
                              f"(sample time {Ts:g} s); allowed: replan_at <= {t_end - Ts:g} s")
    replan_at = round(replan_at / Ts) * Ts
    start = time.perf_counter()
    common: dict[str, Any] = dict(torque_bound=torque_bound, disturbance=disturbance, noise=noise)
    first = simulate_closed_loop(plant, feedforward, replan_at, controller=controller, seed=seed, **common)
    if not first.success:
        return AdaptiveRun(run=first, identification=None, replan=None, controller=controller, replan_time=replan_at,
                           status="integrator_failure", message=f"the loop stopped before the re-plan: {first.message}")
    ident = identify_arm(first, controller, fit_damping=fit_damping)
    if not ident.success:
        extra = " (or the damping)" if fit_damping and ident.status == "not_identifiable" else ""
        return AdaptiveRun(run=first, identification=ident, replan=None, controller=controller, replan_time=replan_at,
                           status="identification_failed", message=f"not re-planned at t = {replan_at:g} s: the fit "
                           f"{_FIT_FAILURES.get(ident.status, ident.status)}{extra} ({ident.message})")
    identified = _model_like(controller.model, ident.parameters)
    # the identified model's state at replan_at: its run from rest under the torque the loop applied
    applied = TabulatedTorque(np.r_[first.t, first.t[-1] + Ts], np.r_[first.torque, first.torque[-1]])
    own = simulate_closed_loop(identified, applied, replan_at, sample_time=Ts, noise=False)
    if not own.success:
        return AdaptiveRun(run=first, identification=ident, replan=None, controller=controller, replan_time=replan_at,
                           status="integrator_failure", message=f"identified at t = {replan_at:g} s: {ident.message}; "
                           f"the identified model's run to there stopped: {own.message}")
    x_start = own.x[:, -1]
    # the feedback torque the first phase's loop holds from replan_at (its last command, saturated, less the
    # feedforward there): with the roll-off filter that is the filter's torque, without it -K x_hat
    handover = float(first.torque[-1] - np.asarray(as_torque(feedforward)(np.array([replan_at])), dtype=float).ravel()[0])
    plan = replan_feedforward(identified, x_start, replan_at, feedforward, t_end, angle, sample_time=Ts,
                              t_final=t_final, handover=handover)
    if plan.status == "integrator_failure":
        return AdaptiveRun(run=first, identification=ident, replan=plan, controller=controller, replan_time=replan_at,
                           status="integrator_failure", message=f"identified at t = {replan_at:g} s: {ident.message}. "
                           f"{plan.message}")
    status = "success" if plan.success else "replan_not_converged"
    second_ctrl = controller
    if redesign:
        options = {**controller.options, **dict(second_options or {})}
        second_ctrl = design_tracking_controller(identified, **options)
        if not second_ctrl.stable:
            status, second_ctrl = "unstable_redesign", controller
    # the identified model's state is the estimate from here on: the first phase's Kalman filter estimated the
    # error in the coordinates of a model that was wrong (with a payload +50 %, q1 off by 3e-3 where the fit's
    # state is within 1e-6): the second phase starts with a zero estimated error against the new reference
    xbar_new = np.zeros(len(second_ctrl.state_names))
    second = simulate_closed_loop(plant, plan.torque, t_final, controller=second_ctrl, reference=plan.reference,
                                  seed=seed + 1, t0=replan_at, x0=first.x[:, -1], controller_state=(xbar_new, 0.0),
                                  **common)
    keep = slice(0, first.t.size - 1)                   # the second phase starts at the first's last sample

    def join(a: NDArray, b: NDArray) -> NDArray:
        return np.concatenate([a[..., keep], b], axis=-1)

    run = dataclasses.replace(
        second, configuration="lqg_replan", t=join(first.t, second.t), x=join(first.x, second.x),
        torque=join(first.torque, second.torque), disturbance=join(first.disturbance, second.disturbance),
        tip_deflection=join(first.tip_deflection, second.tip_deflection), hub_angle=join(first.hub_angle,
                                                                                         second.hub_angle),
        measurements={s: join(first.measurements[s], second.measurements[s]) for s in first.measurements},
        estimate=join(first.estimate, second.estimate),
        reference_hub_angle=join(first.reference_hub_angle, second.reference_hub_angle),
        saturated_samples=first.saturated_samples + second.saturated_samples,
        stats={**second.stats, "wall_time": time.perf_counter() - start,
               "integrator_calls": first.stats["integrator_calls"] + second.stats["integrator_calls"]})
    if not second.success:
        status = "integrator_failure"
    which = ("the original (the redesign on the identified model is unstable)" if status == "unstable_redesign"
             else second_ctrl.message if redesign else "the original")
    message = (f"identified at t = {replan_at:g} s: {ident.message}. {plan.message}. Second-phase controller: {which}"
               + ("" if second.success else f". {second.message}"))
    return AdaptiveRun(run=run, identification=ident, replan=plan, controller=second_ctrl, replan_time=replan_at,
                       status=status, message=message)
