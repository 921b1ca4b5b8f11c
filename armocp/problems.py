"""Problem files (TOML): schema, validation and loading.

A problem file has these tables (every key optional unless marked):

``[problem]``    ``name`` (str), ``description`` (str), ``task`` = "simulate" (default) |
                 "rest_to_rest" | "minimum_time" | "campbell" | "floquet" | "sweep"
``[parameters]`` ``preset`` = "paper" (Table 1, Psi = 0, S1 = S2 = 1e6) or "none" (then give
                 all of length, flexural_rigidity, mass_per_length, hub_radius, hub_mass);
                 any ArmParameters field in SI, ``setting_angle_deg`` in degrees, ``K_X``/``K_Y`` [N/m]
                 instead of S1/S2, ``inf`` for a rigid base
``[model]``      ``modes`` (list of int, default [1]), ``formulation`` ("derived" | "paper"),
                 ``nodes`` (int)
``[torque]``     ``kind`` = "cycloidal" (``angle_deg`` or ``angle`` [rad], ``duration`` [s]),
                 "tabulated" (``t`` [s], ``torque`` [N m], ``interpolation`` "linear" | "cubic"),
                 or "constant" (``value`` [N m])
``[simulate]``   ``t_final`` [s] (required), ``rtol``, ``atol``, ``method``, ``samples_per_second``,
                 ``initial`` (table of state name -> value, e.g. {q1 = 0.01})
``[ocp]``        (tasks rest_to_rest, minimum_time) ``angle_deg`` or ``angle`` [rad] (default 22.5 deg),
                 ``duration`` [s] (rest_to_rest; default 5), ``torque_bound`` [N m] (required by
                 minimum_time), ``rate_bound`` [N m/s], ``zero_end_torque`` (bool), ``objective``
                 (table of weights: effort, rate, jerk), ``intervals``, ``degree`` (1..7), ``scheme``
                 ("radau" | "legendre"), ``residual_tol`` [m] (default 1e-6: the mesh is refined until
                 the verified residual is below it), ``max_intervals``, ``coast`` [s] (>= 5),
                 ``max_time`` [s] (CPU limit per NLP), ``smoothing`` (minimum_time: list of jerk
                 weights tried in turn), ``compare`` (list of "paper", "zv", "zvd", "ei": baselines
                 simulated beside the optimal torque; default ["paper"])
``[robust]``     (rest_to_rest) ``rigidity_factors`` (list of EI factors for the extra models, the base
                 stiffness kept), ``measure`` ("worst" | "sum"), ``weight``
``[campbell]``   ``speed_max`` [rad/s] (required), ``n_speeds`` (default 101), ``hub``
                 ("prescribed" | "free")
``[floquet]``    ``speeds`` (list of hub speeds [rad/s], required), ``hub`` ("prescribed" | "free"):
                 Floquet stability of steady rotation (any base, anisotropic included)
``[sweep]``      (task sweep) ``task`` (the task run per case, default "simulate"), ``parameter``
                 (a dotted key of the other tables, e.g. "parameters.setting_angle_deg"), ``values``
                 (list), ``outputs`` (dotted summary.json keys recorded per case), ``executor``
                 ("process" | "serial"); the other tables are the base problem
``[output]``     ``plots``, ``csv``, ``npz`` (bool)

Tables that the task does not use are errors (``[ocp]`` in a simulate problem, ...).

Errors are :class:`ProblemError` (a ValueError) naming the file, the key, the value and what is
allowed, with the closest valid key suggested for a misspelt one.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ProblemError
from .inputs import ConstantTorque, TabulatedTorque, TorqueInput, cycloidal_torque
from .model import ArmModel
from .parameters import ArmParameters
from .simulate import METHODS

__all__ = ["Problem", "ProblemError", "bundled_problems_dir", "load_problem", "parse_problem"]

PARAMETER_FIELDS = ("length", "flexural_rigidity", "mass_per_length", "hub_radius", "hub_mass", "setting_angle",
                    "S1", "S2", "damping_ratio")

SCHEMA: dict[str, dict[str, type | tuple[type, ...]]] = {
    "problem": {"name": str, "description": str, "task": str},
    "parameters": {"preset": str, **{k: float for k in PARAMETER_FIELDS}, "setting_angle_deg": float,
                   "K_X": float, "K_Y": float},
    "model": {"modes": list, "formulation": str, "nodes": int},
    "torque": {"kind": str, "angle": float, "angle_deg": float, "duration": float, "t": list, "torque": list,
               "interpolation": str, "value": float},
    "simulate": {"t_final": float, "rtol": float, "atol": float, "method": str, "samples_per_second": float,
                 "initial": dict},
    "ocp": {"angle": float, "angle_deg": float, "duration": float, "torque_bound": float, "rate_bound": float,
            "zero_end_torque": bool, "objective": dict, "intervals": int, "degree": int, "scheme": str,
            "residual_tol": float, "max_intervals": int, "coast": float, "max_time": float, "smoothing": list,
            "compare": list, "base": str},
    "robust": {"rigidity_factors": list, "measure": str, "weight": float},
    "campbell": {"speed_max": float, "n_speeds": int, "hub": str},
    "floquet": {"speeds": list, "hub": str},
    "sweep": {"task": str, "parameter": str, "values": list, "outputs": list, "executor": str},
    "output": {"plots": bool, "csv": bool, "npz": bool},
}
TASKS = ("simulate", "rest_to_rest", "minimum_time", "campbell", "floquet", "sweep")
#: the tables each task reads besides problem, parameters, model, output
TASK_TABLES = {"simulate": ("torque", "simulate"), "rest_to_rest": ("ocp", "robust"), "minimum_time": ("ocp",),
               "campbell": ("campbell",), "floquet": ("floquet",), "sweep": ("sweep",)}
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
}
COMPARE = ("paper", "zv", "zvd", "ei")


@dataclasses.dataclass(frozen=True)
class Problem:
    """A validated problem: everything needed to run it."""

    name: str
    description: str
    task: str
    params: ArmParameters
    modes: tuple[int, ...]
    formulation: str
    nodes: int | None
    torque: TorqueInput | None
    manoeuvre_end: float
    t_final: float
    rtol: float
    atol: float
    method: str
    samples_per_second: float
    initial: dict[str, float]
    outputs: dict[str, bool]
    source: str
    options: dict[str, Any] = dataclasses.field(default_factory=dict)   # the task's own validated options

    def model(self) -> ArmModel:
        return ArmModel(self.params, self.modes, self.formulation, nodes=self.nodes)

    def t_eval(self) -> np.ndarray:
        n = max(201, int(round(self.samples_per_second * self.t_final)) + 1)
        return np.linspace(0.0, self.t_final, n)


def bundled_problems_dir() -> Path:
    """The bundled problems/ folder: ``$ARMOCP_PROBLEMS`` if set, else ./problems or a parent's
    problems/ (a checkout, e.g. from notebooks/), else the one beside the package source (editable
    install). Raises ProblemError naming the places looked in when none has the bundled files.
    """
    import os
    tried = []
    env = os.environ.get("ARMOCP_PROBLEMS")
    candidates = [Path(env)] if env else []
    here = Path.cwd().resolve()
    candidates += [d / "problems" for d in (here, *list(here.parents)[:2])]
    candidates.append(Path(__file__).resolve().parent.parent / "problems")
    for c in candidates:
        tried.append(str(c))
        if (c / "paper_case.toml").is_file():
            return c
    raise ProblemError("the bundled problem files were not found (looked in " + ", ".join(tried) +
                       "); run from a checkout of armocp or set ARMOCP_PROBLEMS to its problems/ folder")


def _suggest(key: str, allowed: list[str]) -> str:
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _type_ok(value: Any, typ: type) -> bool:
    if typ is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if typ is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, typ)


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file."""
    path = Path(path)
    if not path.is_file():
        raise ProblemError(f"{path}: no such problem file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ProblemError(f"{path}: cannot read: {err}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ProblemError(f"{path}: not valid TOML: {err}") from None
    return parse_problem(data, source=str(path))


def parse_problem(data: dict[str, Any], *, source: str = "<problem>") -> Problem:
    """Validate a problem given as a dict (the parsed TOML)."""
    def fail(key: str, msg: str) -> ProblemError:
        return ProblemError(f"{source}: {key}: {msg}")

    if not isinstance(data, dict):
        raise fail("<top>", "a problem must be a table")
    for table, content in data.items():
        if table not in SCHEMA:
            raise fail(table, f"unknown table{_suggest(table, list(SCHEMA))}; allowed: {', '.join(SCHEMA)}")
        if not isinstance(content, dict):
            raise fail(table, f"must be a table [{table}], got {type(content).__name__}")
        for key, value in content.items():
            if key not in SCHEMA[table]:
                raise fail(f"{table}.{key}", f"unknown key{_suggest(key, list(SCHEMA[table]))}; "
                                             f"allowed: {', '.join(SCHEMA[table])}")
            typ = SCHEMA[table][key]
            if not _type_ok(value, typ):
                raise fail(f"{table}.{key}", f"{value!r} has type {type(value).__name__}; expected {typ.__name__}")
    get = lambda t, k, d=None: data.get(t, {}).get(k, d)  # noqa: E731

    task = get("problem", "task", "simulate")
    if task not in TASKS:
        raise fail("problem.task", f"{task!r} is not a task{_suggest(task, list(TASKS))}; allowed: {', '.join(TASKS)}")
    allowed_tables = TASK_TABLES[task]
    if task == "sweep":
        base = data.get("sweep", {}).get("task", "simulate")
        if base not in TASKS or base == "sweep":
            raise fail("sweep.task", f"{base!r}; allowed: {', '.join(t for t in TASKS if t != 'sweep')}")
        allowed_tables = ("sweep",) + TASK_TABLES[base]
    for table in data:
        if table in ("torque", "simulate", "ocp", "robust", "campbell", "floquet", "sweep") and table not in allowed_tables:
            raise fail(table, f"table [{table}] is not used by task {task!r} (it reads "
                              f"{', '.join(f'[{t}]' for t in allowed_tables)})")
    if task == "sweep":
        return _parse_sweep(data, source, fail)

    # parameters
    prm = dict(data.get("parameters", {}))
    preset = prm.pop("preset", "paper")
    if preset not in ("paper", "none"):
        raise fail("parameters.preset", f"{preset!r}; allowed: 'paper', 'none'")
    if "setting_angle_deg" in prm:
        if "setting_angle" in prm:
            raise fail("parameters.setting_angle_deg", "give setting_angle [rad] or setting_angle_deg, not both")
        prm["setting_angle"] = math.radians(prm.pop("setting_angle_deg"))
    for k, s in (("K_X", "S1"), ("K_Y", "S2")):
        if k in prm and s in prm:
            raise fail(f"parameters.{k}", f"give {s} or {k}, not both")
    try:
        if preset == "paper":
            base = ArmParameters.paper()
        else:
            missing = [k for k in PARAMETER_FIELDS[:5] if k not in prm]
            if missing:
                raise fail("parameters", f"preset 'none' needs {', '.join(missing)}")
            base = ArmParameters(**{k: prm[k] for k in PARAMETER_FIELDS[:5]})
        fields = {k: float(v) for k, v in prm.items() if k in PARAMETER_FIELDS}
        l_, ei = fields.get("length", base.length), fields.get("flexural_rigidity", base.flexural_rigidity)
        for k, s in (("K_X", "S1"), ("K_Y", "S2")):
            if k in prm:
                if not (prm[k] > 0):
                    raise fail(f"parameters.{k}", f"{prm[k]!r} must be > 0 [N/m] (inf for a rigid base)")
                fields[s] = prm[k] * l_**3 / ei
        params = base.replace(**fields)
    except ProblemError:
        raise
    except ValueError as err:
        field = str(err).split("=")[0]
        raise fail(f"parameters.{field}", str(err)) from None

    # model
    modes = get("model", "modes", [1])
    from .modes import validate_modes
    try:
        modes = validate_modes(tuple(modes))
    except ValueError as err:
        raise fail("model.modes", str(err)) from None
    formulation = get("model", "formulation", "derived")
    if formulation not in ("derived", "paper"):
        raise fail("model.formulation", f"{formulation!r}; allowed: 'derived', 'paper'")
    if formulation == "paper" and len(modes) != 1:
        raise fail("model.modes", f"{list(modes)}: formulation 'paper' takes exactly one mode")
    nodes = get("model", "nodes")
    if nodes is not None and nodes < 8:
        raise fail("model.nodes", f"{nodes!r} must be >= 8")

    if task == "simulate":
        torque, manoeuvre_end, sim = _parse_simulate(data, params, modes, fail)
        options: dict[str, Any] = {}
    else:
        torque, manoeuvre_end = None, 0.0
        sim = dict(t_final=0.0, rtol=1e-10, atol=1e-13, method="cvodes", samples_per_second=200.0, initial={})
        options = {"campbell": _parse_campbell, "floquet": _parse_floquet}.get(task, lambda d, f: _parse_ocp(d, task, f))(
            data, fail)
    out = {k: bool(get("output", k, True)) for k in ("plots", "csv", "npz")}
    name = get("problem", "name", Path(source).stem)
    return Problem(name=name, description=get("problem", "description", ""), task=task, params=params, modes=modes,
                   formulation=formulation, nodes=nodes, torque=torque, manoeuvre_end=manoeuvre_end, outputs=out,
                   source=source, options=options, **sim)


def _parse_simulate(data: dict[str, Any], params: ArmParameters, modes: tuple[int, ...], fail) -> tuple:
    """[torque] and [simulate] of a simulate task."""
    get = lambda t, k, d=None: data.get(t, {}).get(k, d)  # noqa: E731
    tq = data.get("torque", {"kind": "cycloidal"})
    kind = tq.get("kind", "cycloidal")
    allowed_by_kind = {"cycloidal": {"kind", "angle", "angle_deg", "duration"},
                       "tabulated": {"kind", "t", "torque", "interpolation"},
                       "constant": {"kind", "value"}}
    if kind not in allowed_by_kind:
        raise fail("torque.kind", f"{kind!r}; allowed: {', '.join(allowed_by_kind)}")
    extra = set(tq) - allowed_by_kind[kind]
    if extra:
        raise fail(f"torque.{sorted(extra)[0]}", f"not used by torque kind {kind!r}; "
                                                f"allowed: {', '.join(sorted(allowed_by_kind[kind]))}")
    try:
        if kind == "cycloidal":
            if "angle" in tq and "angle_deg" in tq:
                raise fail("torque.angle_deg", "give angle [rad] or angle_deg, not both")
            angle = tq["angle"] if "angle" in tq else math.radians(tq.get("angle_deg", 22.5))
            duration = tq.get("duration", 5.0)
            for key, value in (("angle", angle), ("duration", duration)):
                if not math.isfinite(value) or (key == "duration" and value <= 0):
                    raise fail(f"torque.{key}", f"{value!r} must be finite" + (" and > 0 [s]" if key == "duration" else ""))
            torque: TorqueInput = cycloidal_torque(params, angle, duration)
            manoeuvre_end = float(duration)
        elif kind == "tabulated":
            if "t" not in tq or "torque" not in tq:
                raise fail("torque", "kind 'tabulated' needs both t [s] and torque [N m] lists")
            interp = tq.get("interpolation", "linear")
            if interp not in ("linear", "cubic"):
                raise fail("torque.interpolation", f"{interp!r}; allowed: 'linear', 'cubic'")
            for key in ("t", "torque"):
                if not all(_type_ok(v, float) for v in tq[key]):
                    raise fail(f"torque.{key}", "must be a list of numbers")
            torque = TabulatedTorque(tq["t"], tq["torque"], kind=interp)
            manoeuvre_end = float(tq["t"][-1])
        else:
            if "value" not in tq:
                raise fail("torque.value", "kind 'constant' needs value [N m]")
            torque = ConstantTorque(tq["value"])
            manoeuvre_end = 0.0
    except ProblemError:
        raise
    except ValueError as err:
        raise fail("torque", str(err)) from None

    # simulate
    if "t_final" not in data.get("simulate", {}):
        raise fail("simulate.t_final", "required: end time of the simulation [s]")
    t_final = float(get("simulate", "t_final"))
    if not (math.isfinite(t_final) and 0 < t_final <= 1e4):
        raise fail("simulate.t_final", f"{t_final!r} must be in (0, 1e4] [s]")
    rtol, atol = float(get("simulate", "rtol", 1e-10)), float(get("simulate", "atol", 1e-12))
    for key, value in (("rtol", rtol), ("atol", atol)):
        if not (math.isfinite(value) and 0 < value < 1):
            raise fail(f"simulate.{key}", f"{value!r} must be in (0, 1)")
    method = get("simulate", "method", "cvodes")
    if method not in METHODS:
        raise fail("simulate.method", f"{method!r}; allowed: {', '.join(METHODS)}")
    sps = float(get("simulate", "samples_per_second", 100.0))
    if not (math.isfinite(sps) and 1 <= sps <= 1e5):
        raise fail("simulate.samples_per_second", f"{sps!r} must be in [1, 1e5]")
    if sps * t_final > 2e6:
        raise fail("simulate.samples_per_second", f"{sps!r} x t_final {t_final!r} s gives more than 2e6 output samples; "
                                                  "lower one of them")
    initial = dict(get("simulate", "initial", {}))
    coords = ArmModel.state_names_for(params, modes)
    for key, value in initial.items():
        if key not in coords:
            raise fail(f"simulate.initial.{key}", f"unknown state{_suggest(key, list(coords))}; allowed: {', '.join(coords)}")
        if not _type_ok(value, float) or not math.isfinite(value):
            raise fail(f"simulate.initial.{key}", f"{value!r} must be a finite number")
    sim = dict(t_final=t_final, rtol=rtol, atol=atol, method=method, samples_per_second=sps,
               initial={k: float(v) for k, v in initial.items()})
    return torque, manoeuvre_end, sim


def _number(value: Any, key: str, fail, *, low: float | None = None, high: float | None = None, low_open: bool = False,
            allow_inf: bool = False) -> float:
    value = float(value)
    ok = (math.isfinite(value) or (allow_inf and value == math.inf))
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value <= high
    if not ok:
        lo = "" if low is None else (f"> {low:g}" if low_open else f">= {low:g}")
        hi = "" if high is None else f"<= {high:g}"
        rng = " and ".join(x for x in (lo, hi) if x) or "finite"
        raise fail(key, f"{value!r} must be {rng}" + (" (inf for none)" if allow_inf else ""))
    return value


def _parse_ocp(data: dict[str, Any], task: str, fail) -> dict[str, Any]:
    """[ocp] (and [robust]) of a rest_to_rest or minimum_time task."""
    o = data.get("ocp", {})
    opts: dict[str, Any] = {}
    if "angle" in o and "angle_deg" in o:
        raise fail("ocp.angle_deg", "give angle [rad] or angle_deg, not both")
    opts["angle"] = _number(o["angle"], "ocp.angle", fail) if "angle" in o else \
        math.radians(_number(o.get("angle_deg", 22.5), "ocp.angle_deg", fail))
    if opts["angle"] == 0.0:
        raise fail("ocp.angle_deg", "0 is not a manoeuvre: give a nonzero rotation")
    if task == "minimum_time":
        if "duration" in o:
            raise fail("ocp.duration", "task 'minimum_time' finds the duration; remove the key")
        if "torque_bound" not in o:
            raise fail("ocp.torque_bound", "required by task 'minimum_time' [N m]")
        for key in ("objective", "zero_end_torque", "max_intervals"):
            if key in o:
                raise fail(f"ocp.{key}", "not used by task 'minimum_time' (objective: time + smoothing, one mesh)")
    else:
        if "smoothing" in o:
            raise fail("ocp.smoothing", "used by task 'minimum_time' only")
        opts["duration"] = _number(o.get("duration", 5.0), "ocp.duration", fail, low=0.0, low_open=True, high=1e3)
    opts["torque_bound"] = _number(o.get("torque_bound", math.inf), "ocp.torque_bound", fail, low=0.0, low_open=True,
                                   allow_inf=task != "minimum_time")
    opts["rate_bound"] = _number(o.get("rate_bound", math.inf), "ocp.rate_bound", fail, low=0.0, low_open=True,
                                 allow_inf=True)
    opts["zero_end_torque"] = bool(o.get("zero_end_torque", True))
    objective = o.get("objective", {"jerk": 1.0})
    for k, v in objective.items():
        if k not in ("effort", "rate", "jerk"):
            raise fail(f"ocp.objective.{k}", f"unknown weight{_suggest(k, ['effort', 'rate', 'jerk'])}; "
                                             "allowed: effort, rate, jerk")
        if not _type_ok(v, float):
            raise fail(f"ocp.objective.{k}", f"{v!r} has type {type(v).__name__}; expected float")
        _number(v, f"ocp.objective.{k}", fail, low=0.0)
    if task == "rest_to_rest" and not any(v > 0 for v in objective.values()):
        raise fail("ocp.objective", f"{objective!r}: at least one weight must be > 0")
    opts["objective"] = {k: float(v) for k, v in objective.items()}
    opts["intervals"] = int(_number(o.get("intervals", 40 if task == "rest_to_rest" else 80), "ocp.intervals", fail,
                                    low=2, high=2000))
    opts["degree"] = int(_number(o.get("degree", 5), "ocp.degree", fail, low=1, high=7))
    scheme = o.get("scheme", "radau")
    if scheme not in ("radau", "legendre"):
        raise fail("ocp.scheme", f"{scheme!r}; allowed: 'radau', 'legendre'")
    opts["scheme"] = scheme
    base = o.get("base", "auto")
    if base not in ("auto", "flexible", "rigid"):
        raise fail("ocp.base", f"{base!r}; allowed: 'auto' (a base the mesh does not resolve is rigid in the NLP), "
                               f"'flexible', 'rigid'")
    opts["base"] = base
    opts["residual_tol"] = _number(o.get("residual_tol", 1e-6), "ocp.residual_tol", fail, low=0.0, low_open=True, high=1.0)
    opts["max_intervals"] = int(_number(o.get("max_intervals", 320), "ocp.max_intervals", fail, low=2, high=5000))
    opts["coast"] = _number(o.get("coast", 5.0), "ocp.coast", fail, low=5.0, high=1e3)
    opts["max_time"] = _number(o.get("max_time", 120.0), "ocp.max_time", fail, low=0.0, low_open=True, high=1e5)
    if task == "minimum_time":
        sm = o.get("smoothing", [1e-6, 1e-5, 1e-4, 1e-3, 1e-2])
        if not sm or not all(_type_ok(v, float) for v in sm):
            raise fail("ocp.smoothing", f"{sm!r} must be a non-empty list of numbers")
        opts["smoothing"] = tuple(_number(v, "ocp.smoothing", fail, low=0.0, low_open=True) for v in sm)
    compare = o.get("compare", ["paper"])
    for c in compare:
        if c not in COMPARE:
            raise fail("ocp.compare", f"{c!r}; allowed: {', '.join(map(repr, COMPARE))}")
    opts["compare"] = tuple(dict.fromkeys(compare))
    r = data.get("robust")
    if r is not None:
        factors = r.get("rigidity_factors")
        if not factors or not all(_type_ok(v, float) for v in factors):
            raise fail("robust.rigidity_factors", f"{factors!r} must be a non-empty list of EI factors (e.g. [0.9, 1.1])")
        factors = tuple(_number(v, "robust.rigidity_factors", fail, low=0.0, low_open=True, high=10.0) for v in factors)
        measure = r.get("measure", "worst")
        if measure not in ("worst", "sum"):
            raise fail("robust.measure", f"{measure!r}; allowed: 'worst', 'sum'")
        weight = _number(r.get("weight", 1.0), "robust.weight", fail, low=0.0, low_open=True)
        opts["robust"] = dict(rigidity_factors=factors, measure=measure, weight=weight)
    return opts


def _parse_campbell(data: dict[str, Any], fail) -> dict[str, Any]:
    c = data.get("campbell", {})
    if "speed_max" not in c:
        raise fail("campbell.speed_max", "required: largest hub speed [rad/s]")
    hub = c.get("hub", "prescribed")
    if hub not in ("prescribed", "free"):
        raise fail("campbell.hub", f"{hub!r}; allowed: 'prescribed', 'free'")
    return dict(speed_max=_number(c["speed_max"], "campbell.speed_max", fail, low=0.0, low_open=True, high=1e4),
                n_speeds=int(_number(c.get("n_speeds", 101), "campbell.n_speeds", fail, low=2, high=10000)), hub=hub)


def _parse_sweep(data: dict[str, Any], source: str, fail) -> Problem:
    """A sweep: one base problem (the other tables) and a parameter that takes each of ``values``.

    Every case is validated here, before anything runs; an error names the case.
    """
    sw = data.get("sweep", {})
    base_task = sw.get("task", "simulate")
    if "parameter" not in sw or "values" not in sw:
        raise fail("sweep", "needs parameter (a dotted key such as 'parameters.setting_angle_deg') and values (a list)")
    parameter = sw["parameter"]
    parts = parameter.split(".")
    if len(parts) != 2 or parts[0] not in SCHEMA or parts[0] in ("problem", "sweep", "output") \
            or parts[1] not in SCHEMA[parts[0]]:
        keys = [f"{t}.{k}" for t in SCHEMA if t not in ("problem", "sweep", "output") for k in SCHEMA[t]]
        raise fail("sweep.parameter", f"{parameter!r} is not a key{_suggest(parameter, keys)}; give table.key, e.g. "
                                      "'parameters.setting_angle_deg', 'ocp.duration', 'model.modes'")
    values = sw["values"]
    if not values or len(values) > 10000:
        raise fail("sweep.values", f"{len(values)} values: give 1 to 10000")
    outputs = sw.get("outputs", list(SWEEP_OUTPUTS[base_task]))
    if not outputs or not all(isinstance(o, str) and re.fullmatch(r"[A-Za-z_][\w]*(\.[\w]+)*", o) for o in outputs):
        raise fail("sweep.outputs", f"{outputs!r} must be a non-empty list of dotted summary.json keys, "
                                    f"e.g. {list(SWEEP_OUTPUTS[base_task])}")
    executor = sw.get("executor", "process")
    if executor not in ("process", "serial"):
        raise fail("sweep.executor", f"{executor!r}; allowed: 'process', 'serial'")
    documents = []
    for i, value in enumerate(values):
        doc = {t: dict(v) for t, v in data.items() if t != "sweep"}
        doc.setdefault("problem", {})["task"] = base_task
        doc.setdefault(parts[0], {})[parts[1]] = value
        try:
            parse_problem(doc, source=f"{source} (sweep case {i}: {parameter} = {value!r})")
        except ProblemError:
            raise
        documents.append(doc)
    first = parse_problem(documents[0], source=source)
    name = data.get("problem", {}).get("name", Path(source).stem)
    return dataclasses.replace(first, name=name, task="sweep", options=dict(
        base_task=base_task, parameter=parameter, values=list(values), outputs=tuple(outputs), executor=executor,
        documents=documents))


def _parse_floquet(data: dict[str, Any], fail) -> dict[str, Any]:
    f = data.get("floquet", {})
    speeds = f.get("speeds")
    if not speeds or not all(_type_ok(v, float) for v in speeds) or len(speeds) > 1000:
        raise fail("floquet.speeds", f"{speeds!r} must be a list of 1 to 1000 hub speeds > 0 [rad/s] (required)")
    speeds = [_number(v, "floquet.speeds", fail, low=0.0, low_open=True, high=1e4) for v in speeds]
    hub = f.get("hub", "prescribed")
    if hub not in ("prescribed", "free"):
        raise fail("floquet.hub", f"{hub!r}; allowed: 'prescribed', 'free'")
    return dict(speeds=speeds, hub=hub)
