"""The tables of tasks ``rest_to_rest`` and ``minimum_time``: ``[ocp]`` (the manoeuvre, its bounds, objective,
method and verification) and ``[robust]`` (the extra models a robust design holds on)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _validate
from ..errors import ProblemError
from ..model import ArmModel
from ..ocp import BASES, OBJECTIVES, Collocation, RestToRest, SingleShooting, SolverOptions, default_method_for
from ..parameters import LIMITS, ArmParameters
from .boundary import _boundary
from .check import _angle, _suggest
from .constraints import _constraints
from .schema import BOUNDARY_OCP_KEYS

__all__ = ["OCP_METHODS", "COMPARE", "FILE_OBJECTIVES", "ROBUST_VARIATIONS", "ROBUST_RANGES"]

#: [ocp] method: "auto" (the library's default), "collocation", "shooting" (single shooting)
OCP_METHODS = ("auto", "collocation", "shooting")
COMPARE = ("paper", "zv", "zvd", "ei")
#: the weights a problem file may give in [ocp] objective ("time" is minimum_time's own)
FILE_OBJECTIVES = tuple(k for k in OBJECTIVES if k != "time")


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
        for key in BOUNDARY_OCP_KEYS:
            if key in o:
                raise check.fail(f"ocp.{key}", "not used by task 'minimum_time' (from rest to rest); a start or end "
                                               "state is task 'rest_to_rest''s")
    elif "smoothing" in o:
        raise check.fail("ocp.smoothing", "used by task 'minimum_time' only")
    # [constraints] (task rest_to_rest): the outputs' bounds; torque and torque_rate are torque_bound, rate_bound
    bounds, torque_bounds = _constraints(data.get("constraints", {}), o, model, check)
    opts["constraints"] = bounds
    opts["torque_bound"] = torque_bounds.get("torque_bound", o.get("torque_bound", math.inf))
    opts["rate_bound"] = torque_bounds.get("rate_bound", o.get("rate_bound", math.inf))
    opts["zero_end_torque"] = o.get("zero_end_torque", True)
    objective = o.get("objective", {"jerk": 1.0})
    for k, v in objective.items():
        if k not in FILE_OBJECTIVES:
            raise check.fail(f"ocp.objective.{k}", f"unknown weight{_suggest(k, list(FILE_OBJECTIVES))}; "
                                                   f"allowed: {', '.join(FILE_OBJECTIVES)}")
        check(_validate.number, f"ocp.objective.{k}", v)
    opts["objective"] = {k: float(v) for k, v in objective.items()}
    motor_energy = bool(opts["objective"].get("motor_energy", 0.0))
    kind = check(_validate.choice, "ocp.method", o.get("method", "auto"), OCP_METHODS)
    collocation_keys = [k for k in ("degree", "scheme", "max_intervals", "base", "smoothing") if k in o]
    if kind == "auto" and collocation_keys:             # the file speaks of a collocation mesh
        kind = "collocation"
    elif kind == "auto" and task == "minimum_time":     # the library's defaults (docs/guide/ocp.md)
        kind = "shooting" if model.formulation == "derived" else "collocation"
    elif kind == "auto":
        worst = "robust" in data and data["robust"].get("measure", "worst") == "worst"
        kind = "collocation" if isinstance(default_method_for(model, robust_worst=worst,
                                                              zero_end_torque=o.get("zero_end_torque", True),
                                                              motor_energy=motor_energy),
                                           Collocation) else "shooting"
    ranged = [k for k in ROBUST_RANGES if k in data.get("robust", {})]
    if ranged:                      # a range design: single shooting's torque grid and step, nothing to refine
        kind = _range_method(data, o, kind, collocation_keys, motor_energy, f"robust.{ranged[0]}", check)
    if kind == "shooting":
        if o.get("zero_end_torque", True) is False:
            raise check.fail("ocp.zero_end_torque", "false needs method 'collocation': single shooting's torque is zero "
                                                    "with zero rate at both ends")
        if motor_energy:
            raise check.fail("ocp.objective.motor_energy", "needs method 'collocation' (a non-smooth integrand, bounded "
                                                           "by a slack); single shooting cannot weigh it")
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
    # a start or an end other than rest (task rest_to_rest): the baselines start and end at rest, so none by default
    boundary = _boundary(o, model, model.params, opts["angle"], check) if task == "rest_to_rest" else {}
    opts["start"] = boundary.pop("start_summary", None)
    opts["boundary"] = boundary
    at_rest = not boundary or (not np.any(boundary.get("initial_state", 0.0))
                               and not np.any(boundary.get("initial_torque", 0.0)) and "final_state" not in boundary)
    if not at_rest and o.get("compare"):
        raise check.fail("ocp.compare", f"{o['compare']!r}: the baselines turn the arm from rest to rest, this manoeuvre "
                                        "starts or ends elsewhere; allowed: [] (the default here)")
    if not at_rest and opts["converged"]:
        raise check.fail("ocp.converged", "true with a start or end state: the mode ladder changes the model's states; "
                                          "allowed: false (give the modes in [model])")
    compare = o.get("compare", ["paper"] if at_rest else [])
    for i, c in enumerate(compare):
        check(_validate.choice, f"ocp.compare[{i}]", c, COMPARE)
    opts["compare"] = tuple(dict.fromkeys(compare))
    keys = {"angle": angle_key, "duration": "ocp.duration", "torque_bound": "ocp.torque_bound",
            "rate_bound": "ocp.rate_bound", "objective": "ocp.objective", "robust_measure": "robust.measure",
            "robust_weight": "robust.weight", "robust_target": "robust.target", "constraints": "constraints",
            "robust_ranges": f"robust.{ranged[0]}" if ranged else "robust", "range_tolerance": "robust.range_tolerance",
            "initial_state": "ocp.start" if opts["start"] else "ocp.initial_state",
            "initial_torque": "ocp.start" if opts["start"] else "ocp.initial_torque", "final_state": "ocp.final_state"}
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
        ranges = _robust_ranges(r, model.params, check)
        opts["robust"] = dict(variants=_robust_variants(r, model.params, check, ranges=bool(ranges)), ranges=ranges,
                              range_tolerance=check(_validate.real, "robust.range_tolerance",
                                                    r.get("range_tolerance", opts["residual_tol"]), low=0.0,
                                                    low_open=True, high=1.0, unit="m"),
                              range_points=(None if "range_points" not in r else
                                            check(_validate.integer, "robust.range_points", r["range_points"], low=2,
                                                  high=1001)),
                              measure=r.get("measure", "worst"), weight=r.get("weight", 1.0))
        if "target" in r:
            opts["robust"]["target"] = check(_validate.positive, "robust.target", r["target"], unit="m")
            if opts["robust"]["measure"] != "worst" or not isinstance(opts["method"], SingleShooting):
                raise check.fail("robust.target", "is single shooting's by the worst case (measure = 'worst', method "
                                                  "'auto' or 'shooting'); collocation and the sum weigh by weight alone: "
                                                  "leave it out")
    rb = opts.get("robust", {})
    check.build(lambda: RestToRest(model, opts["angle"], opts["duration"], torque_bound=opts["torque_bound"],
                                   rate_bound=opts["rate_bound"], zero_end_torque=opts["zero_end_torque"],
                                   objective=opts["objective"], robust_measure=rb.get("measure", "worst"),
                                   robust_weight=rb.get("weight", 1.0), constraints=bounds,
                                   **({"robust_target": rb["target"]} if "target" in rb else {}),
                                   robust_ranges=rb.get("ranges", {}), range_tolerance=rb.get("range_tolerance", 1e-6),
                                   **boundary), keys, "ocp")
    return opts


#: the [robust] lists: key -> (what one value changes, the summary's key for it)
ROBUST_VARIATIONS = {"rigidity_factors": "rigidity_factor", "base_stiffness_factors": "base_stiffness_factor",
                     "tip_masses": "tip_mass_kg", "damping_ratios": "damping_ratio"}


def _robust_variants(r: dict[str, Any], params: ArmParameters, check: Any, *,
                     ranges: bool = False) -> tuple[tuple[str, float, ArmParameters], ...]:
    """[robust]: one extra model per listed value, each changing one thing of the nominal parameters.

    ``rigidity_factors``: EI x f at the same physical base stiffness; ``base_stiffness_factors``: the base's
    K_X and K_Y x f; ``tip_masses`` [kg]: the payload's mass (its rotary inertia kept); ``damping_ratios``: the modal
    damping ratio (an identified arm's file holds the fitted one's uncertainty so). Returns
    (summary key, value, parameters) per extra model, in that order (none: ``ranges`` says a range was given).
    """
    given = [k for k in ROBUST_VARIATIONS if k in r]
    if not given and not ranges:
        raise check.fail("robust", f"needs at least one of {', '.join(ROBUST_VARIATIONS)} (lists of the extra models' "
                                   "EI factors, base stiffness factors, tip masses [kg] or damping ratios) or of "
                                   f"{', '.join(ROBUST_RANGES)} (ranges [lo, hi] the design must hold over)")
    variants = []
    for key in given:
        values = r[key]
        if not values:
            example = {"tip_masses": "[0.5, 2.0]", "damping_ratios": "[0.0049, 0.0051]"}.get(key, "[0.9, 1.1]")
            raise check.fail(f"robust.{key}", f"{values!r} must be a non-empty list (e.g. {example})")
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
            elif key == "damping_ratios":
                f = check(_validate.real, name, v, **LIMITS["damping_ratio"])
                variant = check.build(lambda f=f: params.replace(damping_ratio=f), {}, name)
            else:
                f = check(_validate.real, name, v, **LIMITS["tip_mass"], unit="kg")
                variant = check.build(lambda f=f: params.replace(tip_mass=f), {}, name)
            variants.append((ROBUST_VARIATIONS[key], f, variant))
    return tuple(variants)


#: the [robust] ranges: key -> (RestToRest.robust_ranges' key, the value's unit, the rule on each end, what the
#: nominal model has). Each is ``[lo, hi]`` with lo < hi, the nominal inside.
ROBUST_RANGES = {
    "rigidity_range": ("rigidity", "", dict(low=0.0, low_open=True, high=10.0), "EI factor 1"),
    "tip_mass_range": ("tip_mass", "kg", dict(LIMITS["tip_mass"]), "tip_mass"),
    "base_stiffness_range": ("base_stiffness", "", dict(low=0.0, low_open=True, high=1e6), "base stiffness factor 1"),
    "setting_angle_range": ("setting_angle", "rad", dict(LIMITS["setting_angle"]), "setting_angle"),
    "damping_range": ("damping", "", dict(LIMITS["damping_ratio"]), "damping_ratio"),
}


def _range_method(data: dict[str, Any], o: dict[str, Any], kind: str, collocation_keys: list[str], motor_energy: bool,
                  key: str, check: Any) -> str:
    """The method of a range design ("shooting": armocp.ocp.solve_rest_to_rest takes single shooting only, and
    designs on the range's points together), or the error of a key that does not go with it (the problem's own
    rules, e.g. constraints or a start, are RestToRest's)."""
    if o.get("method") == "collocation":
        raise check.fail("ocp.method", f"'collocation' beside {key}: a range design takes single shooting's torque grid "
                                       "and step; allowed: 'auto', 'shooting'")
    if collocation_keys:
        raise check.fail(f"ocp.{collocation_keys[0]}", f"is a collocation setting; a range design ({key}) takes single "
                                                      "shooting: leave it out")
    for k in ("measure", "weight", "target"):
        if k in data["robust"]:
            raise check.fail(f"robust.{k}", f"not used by a range design ({key}): it designs on the range's points "
                                            "together, and verifies the listed models beside it; leave it out")
    if o.get("converged"):
        raise check.fail("ocp.converged", f"true beside {key}: a range design is solved on the modes of [model]; "
                                          "allowed: false")
    if o.get("zero_end_torque", True) is False:
        raise check.fail("ocp.zero_end_torque", f"false beside {key}: a range design's torque is zero with zero rate at "
                                                "both ends; allowed: true")
    if motor_energy:
        raise check.fail("ocp.objective.motor_energy", f"is not taken by a range design ({key}); allowed: effort, "
                                                       "rate, jerk")
    return "shooting"


def _robust_ranges(r: dict[str, Any], params: ArmParameters, check: Any) -> dict[str, tuple[float, float]]:
    """[robust] ``*_range`` keys as RestToRest's ``robust_ranges`` ({parameter: (lo, hi)}, in the order of
    :data:`ROBUST_RANGES`): each two numbers lo < hi within the parameter's limits, the nominal model's value inside
    (EI and base stiffness factors: 1), a base stiffness range on a compliant base only."""
    out: dict[str, tuple[float, float]] = {}
    for key, (name, unit, rule, nominal) in ROBUST_RANGES.items():
        if key not in r:
            continue
        v, k = r[key], f"robust.{key}"

        def bad(msg: str, k: str = k, v: Any = v) -> ProblemError:
            return ProblemError(f"{check.source}: {k}={v!r} {msg}")
        if len(v) != 2:
            raise bad(f"has {len(v)} entr{'y' if len(v) == 1 else 'ies'}; allowed: two numbers [lo, hi] with lo < hi"
                      + (f" [{unit}]" if unit else ""))
        lo, hi = (check(_validate.real, f"{k}[{i}]", x, **rule, unit=unit) for i, x in enumerate(v))
        if not lo < hi:
            raise bad(f"is {'empty' if lo == hi else 'reversed'}; allowed: [lo, hi] with lo < hi (one value: "
                      f"{_ONE_VALUE[name]})")
        if name == "base_stiffness" and params.rigid_base:
            raise bad("has nothing to scale: the base is rigid (S1 = S2 = inf); allowed: a compliant base in "
                      "[parameters]")
        at = 1.0 if name in ("rigidity", "base_stiffness") else float(getattr(params, nominal))
        if not lo <= at <= hi:
            what = nominal if name in ("rigidity", "base_stiffness") else f"[parameters] {nominal} = {at:g}"
            raise bad(f"leaves out the nominal model ({what}{' ' + unit if unit else ''}); allowed: a range that "
                      "holds it (the design model is the nominal one)")
        out[name] = (lo, hi)
    for key in ("range_tolerance", "range_points"):
        if key in r and not out:
            raise ProblemError(f"{check.source}: robust.{key}={r[key]!r} is given without a range; allowed: beside one "
                               f"of {', '.join(ROBUST_RANGES)}")
    return out


#: what a single value of a range's parameter is, in a problem file
_ONE_VALUE = {"rigidity": "rigidity_factors = [f]", "tip_mass": "tip_masses = [m]",
              "base_stiffness": "base_stiffness_factors = [f]", "setting_angle": "[parameters] setting_angle",
              "damping": "[parameters] damping_ratio"}
