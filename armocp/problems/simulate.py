"""The tables of task ``simulate``: ``[torque]`` (the torque applied) and ``[simulate]`` (the run)."""

from __future__ import annotations

import math
from typing import Any

from .. import _validate
from .._newton import checked as newton_jacobian
from ..inputs import ConstantTorque, TabulatedTorque, TorqueInput, cycloidal_torque
from ..model import ArmModel
from ..parameters import ArmParameters
from ..simulation import METHODS
from .check import _angle, _suggest

__all__: list[str] = []


def _torque(tq: dict[str, Any], params: ArmParameters, check: Any, table: str = "torque") -> tuple[TorqueInput, float]:
    """[torque] of a simulate task (or a table like it, e.g. ocp.start.torque: ``table`` names it in the messages): the
    torque and the end of the manoeuvre [s]; the torque classes state the rules."""
    allowed_by_kind = {"cycloidal": {"kind", "angle", "angle_deg", "duration"},
                       "tabulated": {"kind", "t", "torque", "interpolation"},
                       "constant": {"kind", "value"}}
    kind = check(_validate.choice, f"{table}.kind", tq.get("kind", "cycloidal"), allowed_by_kind)
    extra = set(tq) - allowed_by_kind[kind]
    if extra:
        raise check.fail(f"{table}.{sorted(extra)[0]}", f"not used by torque kind {kind!r}; "
                                                      f"allowed: {', '.join(sorted(allowed_by_kind[kind]))}")
    if kind == "cycloidal":
        angle, angle_key = _angle(tq, table, check)
        duration = tq.get("duration", 5.0)
        torque = check.build(lambda: cycloidal_torque(params, angle, duration),
                             {"angle": angle_key, "duration": f"{table}.duration"}, table)
        return torque, float(duration)
    if kind == "tabulated":
        if "t" not in tq or "torque" not in tq:
            raise check.fail(table, "kind 'tabulated' needs both t [s] and torque [N m] lists")
        t = [check(_validate.real, f"{table}.t[{i}]", v, unit="s") for i, v in enumerate(tq["t"])]
        y = [check(_validate.real, f"{table}.torque[{i}]", v, unit="N m") for i, v in enumerate(tq["torque"])]
        interpolation = check(_validate.choice, f"{table}.interpolation", tq.get("interpolation", "linear"),
                              ("linear", "cubic"))
        torque = check.build(lambda: TabulatedTorque(t, y, kind=interpolation),
                             {"kind": f"{table}.interpolation", "t": f"{table}.t"}, table)
        return torque, float(t[-1])
    if "value" not in tq:
        raise check.fail(f"{table}.value", "kind 'constant' needs value [N m]")
    torque = check.build(lambda: ConstantTorque(tq["value"]), {"value": f"{table}.value"}, f"{table}.value")
    # a torque that never stops has no "after the manoeuvre" (zero: the free response from the initial state)
    return torque, 0.0 if float(tq["value"]) == 0.0 else math.inf


def _simulate(s: dict[str, Any], model: ArmModel, check: Any) -> dict[str, Any]:
    """[simulate]: the file's limits on a run (simulate() itself takes any t_final > 0 and tolerances > 0)."""
    if "t_final" not in s:
        raise check.fail("simulate.t_final", "required: end time of the simulation [s]")
    t_final = check(_validate.real, "simulate.t_final", s["t_final"], low=0.0, low_open=True, high=1e4, unit="s")
    rtol, atol = (check(_validate.real, f"simulate.{k}", s.get(k, d), low=0.0, high=1.0, low_open=True, high_open=True)
                  for k, d in (("rtol", 1e-10), ("atol", 1e-12)))
    method = check(_validate.choice, "simulate.method", s.get("method", "cvodes_adams"), METHODS)
    jacobian = check(newton_jacobian, "simulate.jacobian", s.get("jacobian", "auto"), method)
    sps = check(_validate.real, "simulate.samples_per_second", s.get("samples_per_second", 100.0), low=1.0, high=1e5,
                unit="1/s")
    if sps * t_final > 2e6:
        raise check.fail("simulate.samples_per_second", f"{sps!r} x t_final {t_final!r} s gives more than 2e6 output "
                                                        "samples; lower one of them")
    initial = {}
    for key, value in s.get("initial", {}).items():
        if key not in model.state_names:
            raise check.fail(f"simulate.initial.{key}", f"unknown state{_suggest(key, list(model.state_names))}; "
                                                        f"allowed: {', '.join(model.state_names)}")
        initial[key] = check(_validate.real, f"simulate.initial.{key}", value)
    return dict(t_final=t_final, rtol=rtol, atol=atol, method=method, jacobian=jacobian, samples_per_second=sps,
                initial=initial)
