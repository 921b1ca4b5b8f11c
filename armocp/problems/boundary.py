"""Where a rest-to-rest manoeuvre of a problem file starts and ends: ``[ocp]`` ``initial_state``, ``initial_torque``,
``start`` (a state simulated under a torque) and ``final_state`` (task ``rest_to_rest``).

    [ocp]
    initial_state = { theta = 0.1, q1 = 0.001, theta_dot = 0.05 }   # by state name, the others zero
    initial_torque = [1.5, 0.2]                                      # T(0) [N m], T'(0) [N m/s]
    final_state = { q1 = 0.0005 }                                    # theta: the angle

    [ocp.start]                 # instead of initial_state / initial_torque: where a torque has brought the arm
    torque = "paper"            # or a table like [torque], e.g. { kind = "cycloidal", angle_deg = 22.5, duration = 5.0 }
    time = 2.5                  # [s]

A state is a table of state name -> value (the names of ``ArmModel.state_names``: X, Y are the base displacement
over the arm length, q_i a mode's tip deflection over the arm length, the rates [1/s]; a state not named is zero) or
a list of every state's value in that order. ``ocp.angle`` is the hub angle at the end. ``start.torque = "paper"``
is the paper's cycloid that turns the arm from rest at theta = 0 to the angle in ``time + duration`` (the
manoeuvre it re-plans the rest of), "zv", "zvd", "ei" that cycloid shaped; the start is simulated on the design
model (CVODES, rtol 1e-10), ``initial_torque`` is that torque's value and rate at ``time``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _validate
from ..model import ArmModel
from ..ocp import start_state
from ..parameters import ArmParameters
from .check import _TYPE_CHECKS, _suggest
from .schema import SCHEMA

__all__: list[str] = []

#: the torques ocp.start.torque may name (the paper's cycloid, and the same shaped)
START_TORQUES = ("paper", "zv", "zvd", "ei")
START_KEYS = ("torque", "time")


def _boundary(o: dict[str, Any], model: ArmModel, params: ArmParameters, angle: float, check: Any) -> dict[str, Any]:
    """[ocp]'s start and end as RestToRest's keyword arguments (initial_state, initial_torque, final_state), with
    "start" (the simulated start's torque name and time, for the summary) when ``[ocp.start]`` gave it; {} for rest
    to rest from theta = 0."""
    out: dict[str, Any] = {}
    if "start" in o:
        for key in ("initial_state", "initial_torque"):
            if key in o:
                raise check.fail(f"ocp.{key}", "give ocp.start (a state a torque reaches) or ocp.initial_state / "
                                               "initial_torque, not both")
        out.update(_simulated_start(o["start"], model, params, angle, o.get("duration", 5.0), check))
    if "initial_state" in o:
        out["initial_state"] = _state(o["initial_state"], model, "ocp.initial_state", check)
    if "initial_torque" in o:
        v = o["initial_torque"]
        if len(v) != 2:
            raise check.fail("ocp.initial_torque", f"{v!r} has {len(v)} entries; allowed: [T(0) [N m], T'(0) [N m/s]]")
        out["initial_torque"] = tuple(check(_validate.real, f"ocp.initial_torque[{i}]", x, unit=u)
                                      for i, (x, u) in enumerate(zip(v, ("N m", "N m/s"))))
    if "final_state" in o:
        fs = o["final_state"]
        if isinstance(fs, dict) and "theta" in fs:
            raise check.fail("ocp.final_state.theta", "the hub angle at the end is ocp.angle_deg or ocp.angle; leave "
                                                      "theta out of final_state")
        x = _state(fs, model, "ocp.final_state", check)
        if isinstance(fs, dict):
            x = x[:model.i_theta] + (angle,) + x[model.i_theta + 1:]
        out["final_state"] = x
    return out


def _state(value: Any, model: ArmModel, key: str, check: Any) -> tuple[float, ...]:
    """A state of the model from a table by name (the others zero) or a list of every state."""
    names = model.state_names
    if isinstance(value, list):
        if len(value) != len(names):
            raise check.fail(key, f"has {len(value)} entries; allowed: {len(names)}, one per state of the model "
                                  f"({', '.join(names)}), or a table by name such as {{theta = 0.1, q1 = 0.001}}")
        return tuple(check(_validate.real, f"{key}[{i}]", v) for i, v in enumerate(value))
    x = dict.fromkeys(names, 0.0)
    for name, v in value.items():
        if name not in x:
            raise check.fail(f"{key}.{name}", f"unknown state{_suggest(name, list(names))}; allowed: {', '.join(names)}"
                             + (" (the base is rigid: no X, Y)" if model.rigid_base and name in ("X", "Y", "X_dot",
                                                                                                   "Y_dot") else ""))
        x[name] = check(_validate.real, f"{key}.{name}", v)
    return tuple(x.values())


def _simulated_start(s: dict[str, Any], model: ArmModel, params: ArmParameters, angle: float, duration: Any,
                     check: Any) -> dict[str, Any]:
    """[ocp.start]: the state and torque that a torque reaches at a time, simulated on the design model."""
    from .simulate import _torque

    for key in s:
        if key not in START_KEYS:
            raise check.fail(f"ocp.start.{key}", f"unknown key{_suggest(key, list(START_KEYS))}; allowed: "
                                                 f"{', '.join(START_KEYS)}")
    if "time" not in s:
        raise check.fail("ocp.start.time", "required: when the torque has brought the arm to the start [s]")
    t = check(_validate.real, "ocp.start.time", s["time"], low=0.0, low_open=True, high=1e4, unit="s")
    tq = s.get("torque", "paper")
    if isinstance(tq, str):
        name = check(_validate.choice, "ocp.start.torque", tq, START_TORQUES)
        total = check(_validate.real, "ocp.duration", duration, low=0.0, low_open=True, high=1e4, unit="s") + t
        from ..inputs import cycloidal_torque
        torque = check.build(lambda: cycloidal_torque(model, angle, total), {"angle": "ocp.angle"}, "ocp.start.torque")
        if name != "paper":
            from ..shaping import shaped_torque
            torque = check.build(lambda: shaped_torque(model, torque, name), {}, "ocp.start.torque")
        label = name
    elif isinstance(tq, dict):
        for key, value in tq.items():
            if key not in SCHEMA["torque"]:
                raise check.fail(f"ocp.start.torque.{key}", f"unknown key{_suggest(key, list(SCHEMA['torque']))}; "
                                                            f"allowed: {', '.join(SCHEMA['torque'])}")
            check(_TYPE_CHECKS[SCHEMA["torque"][key]], f"ocp.start.torque.{key}", value)
        torque, _ = _torque(tq, params, check, table="ocp.start.torque")
        label = tq.get("kind", "cycloidal")
    else:
        raise check.fail("ocp.start.torque", f"{tq!r:.60} must be the name of a torque ({', '.join(START_TORQUES)}) or "
                                             "a table like [torque]")
    x0, T0, dT0 = start_state(model, torque, t)
    if not (np.all(np.isfinite(x0)) and math.isfinite(T0) and math.isfinite(dT0)):
        raise check.fail("ocp.start", f"the state at t = {t:g} s is not finite; allowed: a torque and time the arm "
                                      "can be simulated to")
    return {"initial_state": x0, "initial_torque": (T0, dT0), "start": (torque, t),
            "start_summary": {"torque": label, "time_s": t}}
