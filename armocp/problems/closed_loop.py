"""The table of task ``closed_loop`` (the optimal torque as feedforward, an LQR/Kalman loop around it, run on
a true plant beside the feedforward alone and a PD hub loop; :mod:`armocp.tasks.closed_loop` runs it).

The ``[closed_loop]`` table (every key optional):

``sample_time`` [s] (default 0.005), ``sensors`` (list from :data:`~armocp.closed_loop.SENSORS`,
default ["hub_angle", "root_moment"]), ``noise_std`` (table sensor -> standard deviation in the
sensor's unit), ``weights`` ("default" | "damping_first"), ``torque_bound`` [N m] (default inf),
``noise`` (bool, default true), ``seed`` (int >= 0), ``delay`` and ``window`` [s] of the residual
(:data:`~armocp.closed_loop.RESIDUAL_AFTER_DEFINITION`, defaults 1 and 2);
``[closed_loop.plant]``: the true arm, ``modes`` (default the design modes plus two),
``rigidity_factor`` (EI x factor at the same base stiffness K, default 1), ``base_stiffness_factor``
(K x factor, default 1), ``tip_mass`` [kg], ``tip_inertia`` [kg m^2] and ``damping_ratio`` (the true arm's
modal damping, every mode; default the design's);
``[closed_loop.disturbance]``: a torque pulse ``amplitude`` [N m], ``start`` [s], ``duration`` [s];
``replan_at`` [s] (optional): also run the adaptive loop (:func:`~armocp.closed_loop.simulate_adaptive_loop`),
which identifies the tip mass and EI at that time and re-plans the feedforward, as a fourth row (none
when the loop stops at the fit: the summary's ``adaptive.status`` and message say why); ``fit_damping``
(bool, default false; only with ``replan_at``): the fit identifies the modal damping ratio too;
``second_weights`` (``"same"``, the first phase's, default; ``"light"``:
:data:`~armocp.closed_loop.SECOND_PHASE_LIGHT`, for a converged design model; only with ``replan_at``);
``[closed_loop.collocated]``: the collocated loop's gains (:func:`~armocp.closed_loop.collocated_controller`),
any of ``hub_gain`` [N m/rad] (>= 0), ``rate_gain`` [N m s/rad] (> 0), ``rate_delay`` (0, 1 or 2 samples),
``strain_gain`` (in [0, 1)), ``strain_filter`` (in [0, 1)), ``base_frequencies`` (list of rad/s > 0, [] for no
shaping) and ``base_band`` [rad/s] (in (0, pi / (2 sample_time)]); default
:data:`~armocp.closed_loop.COLLOCATED_DEFAULTS`. The collocated row runs beside the LQR/Kalman row.
The feedforward is the ``[ocp]`` table's optimal rest-to-rest torque on the design model, one solve on its
mesh, verified (``ocp.base`` is read; the refinement, mode-ladder and baseline keys of task rest_to_rest
are refused). Also refused: a ``sample_time`` over a tenth of ``ocp.duration`` (the feedforward is sampled
and held), a ``window`` shorter than the sample time, a sensor named twice, a ``base_stiffness_factor``
other than 1 on a rigid base, and ``replan_at`` when ``ocp.duration`` is not a multiple of the sample time.
The controller is designed before the OCP is solved, so a sensor set that cannot observe the arm fails
first. The PD row's encoder is the controller's (``noise_std.hub_angle``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from .. import _validate
from ..model import ArmModel
from ..modes import validate_modes

__all__ = ["CLOSED_LOOP_KEYS", "WEIGHTS", "SECOND_WEIGHTS", "parse_closed_loop"]

#: the keys of ``[closed_loop]`` and their types (the nested tables ``plant`` and ``disturbance`` are checked here)
CLOSED_LOOP_KEYS: dict[str, type] = {"sample_time": float, "sensors": list, "noise_std": dict, "weights": str,
                                     "torque_bound": float, "noise": bool, "seed": int, "delay": float,
                                     "window": float, "plant": dict, "disturbance": dict, "replan_at": float,
                                     "fit_damping": bool, "second_weights": str, "collocated": dict}
_PLANT_KEYS = ("modes", "rigidity_factor", "base_stiffness_factor", "tip_mass", "tip_inertia", "damping_ratio")
_DISTURBANCE_KEYS = ("amplitude", "start", "duration")
_COLLOCATED_KEYS = ("hub_gain", "rate_gain", "rate_delay", "strain_gain", "strain_filter", "base_frequencies",
                    "base_band")
WEIGHTS = ("default", "damping_first")
#: the values of ``second_weights``: the first phase's, or SECOND_PHASE_LIGHT
SECOND_WEIGHTS = ("same", "light")


def parse_closed_loop(table: dict[str, Any], model: ArmModel, check: Any, fail: Callable[[str, str], Exception],
                      duration: float = math.inf) -> dict[str, Any]:
    """The validated options of ``[closed_loop]`` (see the module docstring).

    Parameters
    ----------
    table : dict
        The ``[closed_loop]`` table of the problem file.
    model : ArmModel
        The design model (its modes and parameters are the plant's defaults).
    check : callable
        The problem's checker: ``check(validator, key, value, **limits)`` raises a ProblemError naming the key.
    fail : callable
        ``fail(key, message)``: the ProblemError to raise.
    duration : float
        The manoeuvre's duration [s] (``replan_at`` must come before its end).

    Returns
    -------
    dict
        ``sample_time``, ``sensors``, ``noise_std``, ``weights``, ``torque_bound``, ``noise``, ``seed``,
        ``delay``, ``window``, ``plant`` (modes and parameters), ``disturbance`` (or None), ``replan_at``
        (or None), ``collocated`` (the collocated loop's gains given, by keyword).
    """
    from ..closed_loop import SENSORS  # here: a problem without [closed_loop] needs no python-control

    c = table
    o: dict[str, Any] = {}
    o["sample_time"] = check(_validate.real, "closed_loop.sample_time", c.get("sample_time", 0.005), low=0.0,
                             low_open=True, high=1.0, unit="s")
    sensors = c.get("sensors", ["hub_angle", "root_moment"])
    if not sensors:
        raise fail("closed_loop.sensors", f"[] must name at least one sensor; allowed: {', '.join(SENSORS)}")
    o["sensors"] = tuple(check(_validate.choice, f"closed_loop.sensors[{i}]", s, SENSORS) for i, s in enumerate(sensors))
    twice = sorted({s for s in o["sensors"] if o["sensors"].count(s) > 1})
    if twice:
        raise fail("closed_loop.sensors", f"{sensors!r} names {', '.join(twice)} more than once; allowed: each sensor once")
    noise_std = {}
    for k, v in c.get("noise_std", {}).items():
        if k not in o["sensors"]:
            raise fail(f"closed_loop.noise_std.{k}", f"not a sensor of this loop; allowed: {', '.join(o['sensors'])}")
        noise_std[k] = check(_validate.real, f"closed_loop.noise_std.{k}", v, low=0.0, low_open=True, unit=SENSORS[k][0])
    o["noise_std"] = noise_std
    o["weights"] = check(_validate.choice, "closed_loop.weights", c.get("weights", "default"), WEIGHTS)
    o["torque_bound"] = check(_validate.positive, "closed_loop.torque_bound", c.get("torque_bound", math.inf),
                              unit="N m", allow_inf=True)
    o["noise"] = c.get("noise", True)
    o["seed"] = check(_validate.integer, "closed_loop.seed", c.get("seed", 0), low=0)
    o["delay"] = check(_validate.real, "closed_loop.delay", c.get("delay", 1.0), low=0.0, high=100.0, unit="s")
    o["window"] = check(_validate.real, "closed_loop.window", c.get("window", 2.0), low=o["sample_time"], high=100.0,
                        unit="s")
    Ts = o["sample_time"]
    if duration < 10 * Ts:
        raise fail("closed_loop.sample_time", f"{Ts!r} s samples the {duration:g} s manoeuvre fewer than 10 times (the "
                   f"feedforward is sampled and held); allowed: sample_time <= ocp.duration / 10 = {duration / 10:g} s")
    plant = c.get("plant", {})
    for k in plant:
        if k not in _PLANT_KEYS:
            raise fail(f"closed_loop.plant.{k}", f"unknown key{_validate.suggestion(k, _PLANT_KEYS)}; allowed: "
                                                 f"{', '.join(_PLANT_KEYS)}")
    default_modes = tuple(range(1, max(model.modes) + 3))
    modes = plant.get("modes", list(default_modes))
    try:
        modes = validate_modes(modes)
    except ValueError as err:
        raise fail("closed_loop.plant.modes", str(err)) from None
    p = model.params
    factor = check(_validate.real, "closed_loop.plant.rigidity_factor", plant.get("rigidity_factor", 1.0), low=0.0,
                   low_open=True, high=10.0)
    k_factor = check(_validate.real, "closed_loop.plant.base_stiffness_factor", plant.get("base_stiffness_factor", 1.0),
                     low=0.0, low_open=True, high=1e6)
    tip_mass = check(_validate.real, "closed_loop.plant.tip_mass", plant.get("tip_mass", p.tip_mass), low=0.0, unit="kg")
    tip_inertia = check(_validate.real, "closed_loop.plant.tip_inertia", plant.get("tip_inertia", p.tip_inertia),
                        low=0.0, unit="kg m^2")
    zeta = check(_validate.real, "closed_loop.plant.damping_ratio", plant.get("damping_ratio", p.damping_ratio), low=0.0,
                 high=1.0, high_open=True)
    true = p.with_rigidity_error(factor).replace(damping_ratio=zeta)
    if k_factor != 1.0 and true.rigid_base:
        raise fail("closed_loop.plant.base_stiffness_factor", f"{k_factor!r} has nothing to scale: the base is rigid "
                   "(S1 = S2 = inf); allowed: 1, or a compliant base in [parameters]")
    if not true.rigid_base:
        true = true.replace(S1=true.S1 * k_factor, S2=true.S2 * k_factor)
    o["plant"] = {"modes": modes, "params": true.replace(tip_mass=tip_mass, tip_inertia=tip_inertia),
                  "rigidity_factor": factor, "base_stiffness_factor": k_factor}
    d = c.get("disturbance")
    if d is not None:
        missing = [k for k in _DISTURBANCE_KEYS if k not in d]
        unknown = [k for k in d if k not in _DISTURBANCE_KEYS]
        if missing or unknown:
            raise fail("closed_loop.disturbance", f"a torque pulse needs exactly {', '.join(_DISTURBANCE_KEYS)}"
                       + (f"; missing {', '.join(missing)}" if missing else "")
                       + (f"; unknown {', '.join(unknown)}{_validate.suggestion(unknown[0], _DISTURBANCE_KEYS)}"
                          if unknown else ""))
        d = {"amplitude": check(_validate.real, "closed_loop.disturbance.amplitude", d["amplitude"], low=-1e6, high=1e6,
                                unit="N m"),
             "start": check(_validate.real, "closed_loop.disturbance.start", d["start"], low=0.0, high=1e4, unit="s"),
             "duration": check(_validate.positive, "closed_loop.disturbance.duration", d["duration"], unit="s",
                               allow_inf=True)}
    o["disturbance"] = d
    o["replan_at"] = None
    if "replan_at" in c:       # the fit needs 20 samples
        o["replan_at"] = check(_validate.real, "closed_loop.replan_at", c["replan_at"], low=19 * o["sample_time"],
                               high=duration, high_open=True, unit="s")
        if abs(duration / Ts - round(duration / Ts)) > 1e-6:
            raise fail("closed_loop.replan_at", f"re-plans to the end of the manoeuvre, which must be a sample time: "
                       f"ocp.duration = {duration:g} s is not a multiple of closed_loop.sample_time = {Ts:g} s")
    o["fit_damping"] = c.get("fit_damping", False)
    o["second_weights"] = check(_validate.choice, "closed_loop.second_weights", c.get("second_weights", "same"),
                                SECOND_WEIGHTS)
    col = c.get("collocated", {})
    for k in col:
        if k not in _COLLOCATED_KEYS:
            raise fail(f"closed_loop.collocated.{k}", f"unknown key{_validate.suggestion(k, _COLLOCATED_KEYS)}; "
                       f"allowed: {', '.join(_COLLOCATED_KEYS)}")
    gains: dict[str, Any] = {}
    if "hub_gain" in col:
        gains["hub_gain"] = check(_validate.real, "closed_loop.collocated.hub_gain", col["hub_gain"], low=0.0,
                                  unit="N m/rad")
    if "rate_gain" in col:
        gains["rate_gain"] = check(_validate.positive, "closed_loop.collocated.rate_gain", col["rate_gain"],
                                   unit="N m s/rad")
    if "rate_delay" in col:
        gains["rate_delay"] = check(_validate.integer, "closed_loop.collocated.rate_delay", col["rate_delay"], low=0,
                                    high=2)
    for k in ("strain_gain", "strain_filter"):
        if k in col:
            gains[k] = check(_validate.real, f"closed_loop.collocated.{k}", col[k], low=0.0, high=1.0, high_open=True)
    if "base_band" in col:
        gains["base_band"] = check(_validate.real, "closed_loop.collocated.base_band", col["base_band"], low=0.0,
                                   low_open=True, high=0.5 * math.pi / Ts, unit="rad/s")
    if "base_frequencies" in col:
        w = col["base_frequencies"]
        if not isinstance(w, list):
            raise fail("closed_loop.collocated.base_frequencies", f"= {w!r} is not a list; allowed: a list of "
                       f"frequencies > 0 [rad/s], [] for no shaping")
        gains["base_frequencies"] = tuple(check(_validate.positive, f"closed_loop.collocated.base_frequencies[{i}]", x,
                                                unit="rad/s") for i, x in enumerate(w))
    o["collocated"] = gains
    for key, unused in (("fit_damping", o["fit_damping"]), ("second_weights", o["second_weights"] != "same")):
        if unused and o["replan_at"] is None:
            raise fail(f"closed_loop.{key}", f"belongs to the adaptive loop, which closed_loop.replan_at turns on; "
                       f"allowed: {key} with replan_at")
    return o
