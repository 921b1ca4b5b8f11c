"""The task tables of a problem file: ``[torque]``, ``[simulate]``, ``[ocp]`` with ``[robust]``, ``[campbell]``, ``[floquet]``.

Each reader takes its table and the problem's checker (``check(validator, key, value, ...)`` raising a
ProblemError that names the file and the key; ``check.fail(key, message)``; ``check.build(make, keys, default)``)
and returns the validated options; :mod:`armocp.problems` calls them. The objects the options become
(RestToRest, Collocation, SolverOptions, the torques) state their own rules. Here too: what a ``[sweep]``
records of each task by default (``SWEEP_OUTPUTS``) and the top-level keys of each task's summary.json, which a
sweep's outputs must start with (``SUMMARY_SECTIONS``).
"""

from __future__ import annotations

import math
import typing
from typing import Any

from . import _validate
from ._newton import checked as newton_jacobian
from .inputs import ConstantTorque, TabulatedTorque, TorqueInput, cycloidal_torque
from .linear.frame import Hub
from .model import ArmModel
from .ocp import BASES, OBJECTIVES, Collocation, RestToRest, SingleShooting, SolverOptions, default_method_for
from .parameters import LIMITS, ArmParameters
from .simulate import METHODS

__all__ = ["OCP_METHODS", "COMPARE", "HUBS", "FILE_OBJECTIVES", "SWEEP_OUTPUTS", "SUMMARY_SECTIONS"]

#: [ocp] method: "auto" (the library's default), "collocation", "shooting" (single shooting)
OCP_METHODS = ("auto", "collocation", "shooting")
COMPARE = ("paper", "zv", "zvd", "ei")
HUBS: tuple[str, ...] = typing.get_args(Hub)
#: what a sweep records per case by default (dotted paths into each case's summary.json)
SWEEP_OUTPUTS = {
    "simulate": ("manoeuvre.residual_tip_amplitude_m", "manoeuvre.residual_tip_frequency_rad_s",
                 "manoeuvre.peak_tip_deflection_m", "manoeuvre.peak_torque_Nm"),
    "rest_to_rest": ("ocp.status", "ocp.verification.residual_tip_amplitude_m", "ocp.verification.final_angle_error_rad",
                     "ocp.stats.peak_torque", "ocp.stats.iterations"),
    "minimum_time": ("ocp.status", "ocp.stats.final_time", "ocp.verification.residual_tip_amplitude_m",
                     "ocp.stats.peak_torque"),
    "campbell": ("campbell.frequencies_at_rest_rad_s.0", "campbell.frequencies_at_speed_max_rad_s.0"),
    "floquet": ("floquet.largest_growth_rate_1_s",),
    "closed_loop": ("ocp.status", "closed_loop.status", "closed_loop.residual_tip_m.feedforward",
                    "closed_loop.residual_tip_m.lqg", "closed_loop.improvement", "closed_loop.peak_torque_Nm.lqg"),
}
#: the top-level keys of each task's summary.json (a sweep's outputs must start with one of them)
_HEADER = ("problem", "description", "source", "task", "modes", "formulation", "basis", "parameters",
           "parameter_units", "linear_clamped_frequencies_rad_s")
SUMMARY_SECTIONS = {
    "simulate": frozenset((*_HEADER, "torque", "manoeuvre", "residual_definition", "simulation")),
    "rest_to_rest": frozenset((*_HEADER, "ocp", "robust", "residual_definition", "comparison")),
    "minimum_time": frozenset((*_HEADER, "ocp", "residual_definition", "comparison")),
    "campbell": frozenset((*_HEADER, "campbell")),
    "floquet": frozenset((*_HEADER, "floquet")),
    "closed_loop": frozenset((*_HEADER, "ocp", "closed_loop", "residual_definition")),
    "sweep": frozenset(("problem", "description", "source", "task", "base_task", "parameter", "n_cases", "n_failed",
                        "n_unsolved", "unsolved_cases", "cases_run", "wall_time_s", "rows", "residual_definition")),
}
#: the weights a problem file may give in [ocp] objective ("time" is minimum_time's own)
FILE_OBJECTIVES = tuple(k for k in OBJECTIVES if k != "time")


_suggest = _validate.suggestion



def _angle(table: dict[str, Any], name: str, check: Any) -> tuple[float, str]:
    """(angle [rad], the key it came from) of ``angle`` [rad] or ``angle_deg`` (default 22.5, checked in degrees)."""
    if "angle" in table and "angle_deg" in table:
        raise check.fail(f"{name}.angle_deg", "give angle [rad] or angle_deg, not both")
    if "angle" in table:
        return check(_validate.real, f"{name}.angle", table["angle"], unit="rad"), f"{name}.angle"
    return math.radians(check(_validate.real, f"{name}.angle_deg", table.get("angle_deg", 22.5), unit="deg")), \
        f"{name}.angle_deg"


def _torque(tq: dict[str, Any], params: ArmParameters, check: Any) -> tuple[TorqueInput, float]:
    """[torque] of a simulate task: the torque and the end of the manoeuvre [s]; the torque classes state the rules."""
    allowed_by_kind = {"cycloidal": {"kind", "angle", "angle_deg", "duration"},
                       "tabulated": {"kind", "t", "torque", "interpolation"},
                       "constant": {"kind", "value"}}
    kind = check(_validate.choice, "torque.kind", tq.get("kind", "cycloidal"), allowed_by_kind)
    extra = set(tq) - allowed_by_kind[kind]
    if extra:
        raise check.fail(f"torque.{sorted(extra)[0]}", f"not used by torque kind {kind!r}; "
                                                      f"allowed: {', '.join(sorted(allowed_by_kind[kind]))}")
    if kind == "cycloidal":
        angle, angle_key = _angle(tq, "torque", check)
        duration = tq.get("duration", 5.0)
        torque = check.build(lambda: cycloidal_torque(params, angle, duration),
                             {"angle": angle_key, "duration": "torque.duration"}, "torque")
        return torque, float(duration)
    if kind == "tabulated":
        if "t" not in tq or "torque" not in tq:
            raise check.fail("torque", "kind 'tabulated' needs both t [s] and torque [N m] lists")
        t = [check(_validate.real, f"torque.t[{i}]", v, unit="s") for i, v in enumerate(tq["t"])]
        y = [check(_validate.real, f"torque.torque[{i}]", v, unit="N m") for i, v in enumerate(tq["torque"])]
        interpolation = check(_validate.choice, "torque.interpolation", tq.get("interpolation", "linear"),
                              ("linear", "cubic"))
        torque = check.build(lambda: TabulatedTorque(t, y, kind=interpolation),
                             {"kind": "torque.interpolation", "t": "torque.t"}, "torque")
        return torque, float(t[-1])
    if "value" not in tq:
        raise check.fail("torque.value", "kind 'constant' needs value [N m]")
    torque = check.build(lambda: ConstantTorque(tq["value"]), {"value": "torque.value"}, "torque.value")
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


def _ocp(data: dict[str, Any], task: str, model: ArmModel, check: Any) -> dict[str, Any]:
    """[ocp] (and [robust]) of a rest_to_rest or minimum_time task.

    RestToRest, Collocation and SolverOptions state the rules of what they hold; the limits here are the
    file's own (mesh sizes, coast, tolerance) and those of the drivers (solve_refined, minimum_time).
    """
    o = data.get("ocp", {})
    opts: dict[str, Any] = {}
    opts["angle"], angle_key = _angle(o, "ocp", check)
    if task == "minimum_time":
        if "duration" in o:
            raise check.fail("ocp.duration", "task 'minimum_time' finds the duration; remove the key")
        if "torque_bound" not in o:
            raise check.fail("ocp.torque_bound", "required by task 'minimum_time' [N m]")
        for key in ("objective", "zero_end_torque", "max_intervals"):
            if key in o:
                raise check.fail(f"ocp.{key}", "not used by task 'minimum_time' (objective: time + smoothing, one mesh)")
    elif "smoothing" in o:
        raise check.fail("ocp.smoothing", "used by task 'minimum_time' only")
    opts["torque_bound"] = o.get("torque_bound", math.inf)
    opts["rate_bound"] = o.get("rate_bound", math.inf)
    opts["zero_end_torque"] = o.get("zero_end_torque", True)
    objective = o.get("objective", {"jerk": 1.0})
    for k, v in objective.items():
        if k not in FILE_OBJECTIVES:
            raise check.fail(f"ocp.objective.{k}", f"unknown weight{_suggest(k, list(FILE_OBJECTIVES))}; "
                                                   f"allowed: {', '.join(FILE_OBJECTIVES)}")
        check(_validate.number, f"ocp.objective.{k}", v)
    opts["objective"] = {k: float(v) for k, v in objective.items()}
    kind = check(_validate.choice, "ocp.method", o.get("method", "auto"), OCP_METHODS)
    collocation_keys = [k for k in ("degree", "scheme", "max_intervals", "base", "smoothing") if k in o]
    if kind == "auto" and collocation_keys:             # the file speaks of a collocation mesh
        kind = "collocation"
    elif kind == "auto" and task == "minimum_time":     # the library's defaults (docs/ocp.md)
        kind = "shooting" if model.formulation == "derived" else "collocation"
    elif kind == "auto":
        worst = "robust" in data and data["robust"].get("measure", "worst") == "worst"
        kind = "collocation" if isinstance(default_method_for(model, robust_worst=worst,
                                                              zero_end_torque=o.get("zero_end_torque", True)),
                                           Collocation) else "shooting"
    if kind == "shooting":
        if o.get("zero_end_torque", True) is False:
            raise check.fail("ocp.zero_end_torque", "false needs method 'collocation': single shooting's torque is zero "
                                                    "with zero rate at both ends")
        if "robust" in data and data["robust"].get("measure", "worst") == "worst":
            raise check.fail("robust.measure", "'worst' needs method 'collocation': single shooting minimises the "
                                               "summed residuals (measure = 'sum')")
        if collocation_keys:
            raise check.fail(f"ocp.{collocation_keys[0]}", "is a collocation setting; method is 'shooting' (set method = "
                                                          "'collocation' to use it)")
        pieces = o.get("intervals")
        if pieces is not None:
            check(_validate.integer, "ocp.intervals", pieces, low=4, high=5000)
        opts["method"] = check.build(lambda: SingleShooting(pieces), {"intervals": "ocp.intervals"}, "ocp")
    else:
        intervals = check(_validate.integer, "ocp.intervals", o.get("intervals", 40 if task == "rest_to_rest" else 80),
                          high=2000)
        opts["method"] = check.build(lambda: Collocation(intervals, o.get("degree", 5), o.get("scheme", "radau")),
                                     {"intervals": "ocp.intervals", "degree": "ocp.degree", "scheme": "ocp.scheme"}, "ocp")
    opts["richer_modes"] = check(_validate.integer, "ocp.richer_modes", o.get("richer_modes", 2), low=0, high=20)
    opts["converged"] = o.get("converged", False)
    opts["max_modes"] = check(_validate.integer, "ocp.max_modes", o.get("max_modes", 8), low=1, high=30)
    if opts["converged"] and task != "rest_to_rest":
        raise check.fail("ocp.converged", "used by task 'rest_to_rest' only")
    opts["base"] = check(_validate.choice, "ocp.base", o.get("base", "auto"), BASES)
    opts["residual_tol"] = check(_validate.real, "ocp.residual_tol", o.get("residual_tol", 1e-6), low=0.0, low_open=True,
                                 high=1.0, unit="m")
    opts["max_intervals"] = check(_validate.integer, "ocp.max_intervals", o.get("max_intervals", 320), low=2, high=5000)
    opts["coast"] = check(_validate.real, "ocp.coast", o.get("coast", 5.0), low=5.0, high=1e3, unit="s")
    opts["solver"] = check.build(lambda: SolverOptions(max_time=o.get("max_time", 120.0)), {"max_time": "ocp.max_time"},
                                 "ocp.max_time")
    compare = o.get("compare", ["paper"])
    for i, c in enumerate(compare):
        check(_validate.choice, f"ocp.compare[{i}]", c, COMPARE)
    opts["compare"] = tuple(dict.fromkeys(compare))
    keys = {"angle": angle_key, "duration": "ocp.duration", "torque_bound": "ocp.torque_bound",
            "rate_bound": "ocp.rate_bound", "objective": "ocp.objective", "robust_measure": "robust.measure",
            "robust_weight": "robust.weight"}
    if task == "minimum_time":
        sm = o.get("smoothing", [1e-6, 1e-5, 1e-4, 1e-3, 1e-2])
        if not sm:
            raise check.fail("ocp.smoothing", "[] must be a non-empty list of jerk weights > 0")
        opts["smoothing"] = tuple(check(_validate.positive, f"ocp.smoothing[{i}]", v) for i, v in enumerate(sm))
        # the problems minimum_time solves: the duration is its first guess, replaced by the solve
        for w in opts["smoothing"]:
            check.build(lambda w=w: RestToRest(model, opts["angle"], 1.0, torque_bound=opts["torque_bound"],
                                               rate_bound=opts["rate_bound"], free_time=True,
                                               objective={"time": 1.0, "jerk": w}),
                        keys | {"objective": "ocp.smoothing"}, "ocp.torque_bound")
        return opts
    opts["duration"] = check(_validate.real, "ocp.duration", o.get("duration", 5.0), low=0.0, low_open=True, high=1e4,
                             unit="s")                # the file's limit, as simulate.t_final's
    r = data.get("robust")
    if r is not None:
        opts["robust"] = dict(variants=_robust_variants(r, model.params, check), measure=r.get("measure", "worst"),
                              weight=r.get("weight", 1.0))
    rb = opts.get("robust", {})
    check.build(lambda: RestToRest(model, opts["angle"], opts["duration"], torque_bound=opts["torque_bound"],
                                   rate_bound=opts["rate_bound"], zero_end_torque=opts["zero_end_torque"],
                                   objective=opts["objective"], robust_measure=rb.get("measure", "worst"),
                                   robust_weight=rb.get("weight", 1.0)), keys, "ocp")
    return opts


#: the [robust] lists: key -> (what one value changes, the summary's key for it)
ROBUST_VARIATIONS = {"rigidity_factors": "rigidity_factor", "base_stiffness_factors": "base_stiffness_factor",
                     "tip_masses": "tip_mass_kg"}


def _robust_variants(r: dict[str, Any], params: ArmParameters, check: Any) -> tuple[tuple[str, float, ArmParameters], ...]:
    """[robust]: one extra model per listed value, each changing one thing of the nominal parameters.

    ``rigidity_factors``: EI x f at the same physical base stiffness; ``base_stiffness_factors``: the base's
    K_X and K_Y x f; ``tip_masses`` [kg]: the payload's mass (its rotary inertia kept). Returns
    (summary key, value, parameters) per extra model, in that order.
    """
    given = [k for k in ROBUST_VARIATIONS if k in r]
    if not given:
        raise check.fail("robust", f"needs at least one of {', '.join(ROBUST_VARIATIONS)} (lists of the extra models' "
                                   "EI factors, base stiffness factors or tip masses [kg])")
    variants = []
    for key in given:
        values = r[key]
        if not values:
            raise check.fail(f"robust.{key}", f"{values!r} must be a non-empty list (e.g. "
                                              f"{'[0.5, 2.0]' if key == 'tip_masses' else '[0.9, 1.1]'})")
        for i, v in enumerate(values):
            name = f"robust.{key}[{i}]"
            if key == "rigidity_factors":
                f = check(_validate.real, name, v, high=10.0)
                variant = check.build(lambda f=f: params.with_rigidity_error(f), {}, name)
            elif key == "base_stiffness_factors":
                f = check(_validate.real, name, v, low=0.0, low_open=True, high=1e6)
                if params.rigid_base:
                    raise check.fail(name, f"{f!r} has nothing to scale: the base is rigid (S1 = S2 = inf); give a "
                                           "compliant base in [parameters]")
                variant = check.build(lambda f=f: params.replace(S1=params.S1 * f, S2=params.S2 * f), {}, name)
            else:
                f = check(_validate.real, name, v, **LIMITS["tip_mass"], unit="kg")
                variant = check.build(lambda f=f: params.replace(tip_mass=f), {}, name)
            variants.append((ROBUST_VARIATIONS[key], f, variant))
    return tuple(variants)


def _campbell(c: dict[str, Any], check: Any) -> dict[str, Any]:
    if "speed_max" not in c:
        raise check.fail("campbell.speed_max", "required: largest hub speed [rad/s]")
    return dict(speed_max=check(_validate.real, "campbell.speed_max", c["speed_max"], low=0.0, low_open=True, high=1e4,
                                unit="rad/s"),
                n_speeds=check(_validate.integer, "campbell.n_speeds", c.get("n_speeds", 101), low=2, high=10000),
                hub=check(_validate.choice, "campbell.hub", c.get("hub", "prescribed"), HUBS))


def _floquet(f: dict[str, Any], check: Any) -> dict[str, Any]:
    speeds = f.get("speeds")
    if not speeds or len(speeds) > 1000:
        raise check.fail("floquet.speeds", f"{speeds!r:.60} must be a list of 1 to 1000 hub speeds > 0 [rad/s] (required)")
    speeds = [check(_validate.real, f"floquet.speeds[{i}]", v, low=0.0, low_open=True, high=1e4, unit="rad/s")
              for i, v in enumerate(speeds)]
    return dict(speeds=speeds, hub=check(_validate.choice, "floquet.hub", f.get("hub", "prescribed"), HUBS),
                continuation=check(_validate.flag, "floquet.continuation", f.get("continuation", True), spelling="true, false"))
