"""Problem files (TOML): schema, validation and loading.

A problem file has these tables (every key optional unless marked):

``[problem]``    ``name`` (str), ``description`` (str), ``task`` = "simulate" (default) |
                 "rest_to_rest" | "minimum_time" | "campbell" | "floquet" | "closed_loop" | "sweep"
``[parameters]`` ``preset`` = "paper" (Table 1, Psi = 0, S1 = S2 = 1e6) or "none" (then give
                 all of length, flexural_rigidity, mass_per_length, hub_radius, hub_mass);
                 any ArmParameters field in SI, ``setting_angle_deg`` in degrees, ``K_X``/``K_Y`` [N/m]
                 instead of S1/S2, ``inf`` for a rigid base; a payload: ``tip_mass`` [kg], ``tip_inertia`` [kg m^2]
``[model]``      ``modes`` (list of int, default [1]), ``formulation`` ("derived" | "paper"),
                 ``nodes`` (int), ``basis`` ("auto" | "clamped_free" | "payload")
``[torque]``     ``kind`` = "cycloidal" (``angle_deg`` or ``angle`` [rad], ``duration`` [s]),
                 "tabulated" (``t`` [s], ``torque`` [N m], ``interpolation`` "linear" | "cubic"),
                 or "constant" (``value`` [N m])
``[simulate]``   ``t_final`` [s] (required), ``rtol``, ``atol``, ``method``, ``jacobian`` (the Newton
                 Jacobian: "auto" | "exact" | "rest"), ``samples_per_second``,
                 ``initial`` (table of state name -> value, e.g. {q1 = 0.01})
``[ocp]``        (tasks rest_to_rest, minimum_time) ``angle_deg`` or ``angle`` [rad] (default 22.5 deg),
                 ``duration`` [s] (rest_to_rest; default 5), ``torque_bound`` [N m] (required by
                 minimum_time), ``rate_bound`` [N m/s], ``zero_end_torque`` (bool), ``objective``
                 (table of weights: effort, rate, jerk), ``method`` ("auto" | "collocation" |
                 "shooting"; auto: the library's default, see docs/ocp.md), ``intervals`` (collocation
                 mesh or shooting torque pieces), ``degree`` (1..7), ``scheme`` ("radau" | "legendre"),
                 ``residual_tol`` [m] (default 1e-6: collocation's mesh is refined until the verified
                 residual is below it), ``max_intervals``, ``coast`` [s] (>= 5), ``richer_modes``
                 (default 2: the torque is also verified on the design modes plus these), ``converged``
                 (bool: add modes until the richer model's residual settles), ``max_modes`` (default 8),
                 ``max_time`` [s] (wall-clock limit per NLP), ``smoothing`` (minimum_time: list of jerk
                 weights tried in turn), ``compare`` (list of "paper", "zv", "zvd", "ei": baselines
                 simulated beside the optimal torque; default ["paper"])
``[robust]``     (rest_to_rest) the extra models, one per value, each changing one thing of the nominal
                 arm: ``rigidity_factors`` (EI factors, the base stiffness kept), ``base_stiffness_factors``
                 (K_X and K_Y factors), ``tip_masses`` [kg] (the payload's mass, its inertia kept); at least
                 one of the three; ``measure`` ("worst" | "sum"), ``weight``
``[campbell]``   ``speed_max`` [rad/s] (required), ``n_speeds`` (default 101), ``hub``
                 ("prescribed" | "free")
``[floquet]``    ``speeds`` (list of hub speeds [rad/s], required), ``hub`` ("prescribed" | "free"),
                 ``continuation`` (default true: each orbit followed from the previous speed's):
                 Floquet stability of steady rotation (any base, anisotropic included)
``[closed_loop]`` (task closed_loop, with ``[ocp]`` for the feedforward) the loop, the true plant
                 (``[closed_loop.plant]``) and a disturbance pulse: see :mod:`armocp.closed_loop.task`
``[sweep]``      (task sweep) ``task`` (the task run per case, default "simulate"), ``parameter``
                 (a dotted key of the other tables, e.g. "parameters.setting_angle_deg"), ``values``
                 (list), ``outputs`` (dotted summary.json keys recorded per case), ``executor``
                 ("process" | "serial"); the other tables are the base problem
``[output]``     ``plots``, ``csv``, ``npz`` (bool)

Tables that the task does not use are errors (``[ocp]`` in a simulate problem, ...).

Validation happens here, once: the values go through :mod:`armocp._validate` and through the
objects that own the rules (:class:`~armocp.ArmParameters`, :class:`~armocp.ArmModel`,
:class:`~armocp.ocp.RestToRest`, :class:`~armocp.ocp.Collocation`,
:class:`~armocp.ocp.SolverOptions`, the torques), whose errors come back as :class:`ProblemError`
naming the file, the key, the value and what is allowed, with the closest valid key suggested for a
misspelt one. A key ending in ``_deg`` is checked and reported in degrees.

Which file a name means (a path, or a bundled problem's name) is :mod:`armocp.problem_files`' job;
:func:`find_problem` and :func:`bundled_problems_dir` are re-exported here.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from . import _validate
from .closed_loop.task import CLOSED_LOOP_KEYS, parse_closed_loop
from .errors import InvalidArgument, InvalidType, ProblemError
from .inputs import TorqueInput
from .model import ArmModel
from .modes import validate_modes
from .parameters import LIMITS, ArmParameters
from .problem_files import _MARKER as _MARKER
from .problem_files import _bundled_or_none as _bundled_or_none
from .problem_files import bundled_problems_dir as bundled_problems_dir
from .problem_files import find_problem as find_problem
from .problem_tables import COMPARE as COMPARE
from .problem_tables import FILE_OBJECTIVES as FILE_OBJECTIVES
from .problem_tables import HUBS as HUBS
from .problem_tables import OCP_METHODS as OCP_METHODS
from .problem_tables import SUMMARY_SECTIONS as SUMMARY_SECTIONS
from .problem_tables import SWEEP_OUTPUTS as SWEEP_OUTPUTS
from .problem_tables import _campbell, _floquet, _ocp, _simulate, _suggest, _torque

__all__ = ["Problem", "ProblemError", "bundled_problems_dir", "find_problem", "load_problem", "parse_problem"]

T = TypeVar("T")

PARAMETER_FIELDS = ("length", "flexural_rigidity", "mass_per_length", "hub_radius", "hub_mass", "setting_angle",
                    "S1", "S2", "damping_ratio", "tip_mass", "tip_inertia")

SCHEMA: dict[str, dict[str, type]] = {
    "problem": {"name": str, "description": str, "task": str},
    "parameters": {"preset": str, **{k: float for k in PARAMETER_FIELDS}, "setting_angle_deg": float,
                   "K_X": float, "K_Y": float},
    "model": {"modes": list, "formulation": str, "nodes": int, "basis": str},
    "torque": {"kind": str, "angle": float, "angle_deg": float, "duration": float, "t": list, "torque": list,
               "interpolation": str, "value": float},
    "simulate": {"t_final": float, "rtol": float, "atol": float, "method": str, "jacobian": str,
                 "samples_per_second": float, "initial": dict},
    "ocp": {"angle": float, "angle_deg": float, "duration": float, "torque_bound": float, "rate_bound": float,
            "zero_end_torque": bool, "objective": dict, "intervals": int, "degree": int, "scheme": str,
            "residual_tol": float, "max_intervals": int, "coast": float, "max_time": float, "smoothing": list,
            "compare": list, "base": str, "method": str, "richer_modes": int, "converged": bool, "max_modes": int},
    "robust": {"rigidity_factors": list, "base_stiffness_factors": list, "tip_masses": list, "measure": str,
               "weight": float},
    "campbell": {"speed_max": float, "n_speeds": int, "hub": str},
    "floquet": {"speeds": list, "hub": str, "continuation": bool},
    "closed_loop": CLOSED_LOOP_KEYS,
    "sweep": {"task": str, "parameter": str, "values": list, "outputs": list, "executor": str},
    "output": {"plots": bool, "csv": bool, "npz": bool},
}
#: [ocp] keys of task rest_to_rest that task closed_loop does not read
CLOSED_LOOP_UNUSED_OCP_KEYS = ("residual_tol", "max_intervals", "converged", "max_modes", "compare")
TASKS = ("simulate", "rest_to_rest", "minimum_time", "campbell", "floquet", "closed_loop", "sweep")
#: the tables each task reads besides problem, parameters, model, output
TASK_TABLES = {"simulate": ("torque", "simulate"), "rest_to_rest": ("ocp", "robust"), "minimum_time": ("ocp",),
               "campbell": ("campbell",), "floquet": ("floquet",), "closed_loop": ("ocp", "closed_loop"),
               "sweep": ("sweep",)}


@dataclasses.dataclass(frozen=True)
class Problem:
    """A validated problem: everything needed to run it.

    ``options`` holds the task's own validated options (for the OCP tasks a
    :class:`~armocp.ocp.Collocation` under ``"method"`` and :class:`~armocp.ocp.SolverOptions`
    under ``"solver"``; for a sweep the validated case problems under ``"cases"``).

    Built by :func:`parse_problem` and :func:`load_problem`, which validate every value; the
    constructor itself checks nothing.

    Attributes
    ----------
    name : str
        ``[problem] name`` (default: the file's stem).
    description : str
        ``[problem] description``.
    task : str
        ``"simulate"``, ``"rest_to_rest"``, ``"minimum_time"``, ``"campbell"``, ``"floquet"`` or ``"sweep"``.
    params : ArmParameters
        From ``[parameters]``.
    modes : tuple of int
        ``[model] modes``.
    formulation : str
        ``[model] formulation``: ``"derived"`` or ``"paper"``.
    nodes : int or None
        ``[model] nodes`` (None: the model's default).
    basis : str
        ``[model] basis`` (``"auto"``, ``"clamped_free"`` or ``"payload"``; see :class:`ArmModel`).
    torque : TorqueInput or None
        The ``[torque]`` of a simulate task [N m] (None for the other tasks).
    manoeuvre_end : float
        End of the simulate task's manoeuvre [s] (0 for the other tasks and a zero constant torque; inf for a
        constant torque that is not zero, which has no "after the manoeuvre").
    t_final : float
        ``[simulate] t_final`` [s] (0 for the other tasks).
    rtol, atol : float
        ``[simulate]`` integrator tolerances.
    method : str
        ``[simulate]`` integrator (see :data:`armocp.simulate.METHODS`).
    samples_per_second : float
        ``[simulate]`` output rate [1/s].
    initial : dict of str to float
        ``[simulate] initial``: state name -> initial value (in the state's unit).
    outputs : dict of str to bool
        ``[output]``: which of ``plots``, ``csv``, ``npz`` to write.
    source : str
        Where the problem came from (the file, or e.g. ``"s.toml (sweep case 0: ocp.duration = 4.0)"``),
        as error messages name it.
    options : dict
        The task's own validated options (see above).
    jacobian : str
        ``[simulate]`` Newton Jacobian of the integrator (see :data:`armocp.simulate.JACOBIANS`).
    """

    name: str
    description: str
    task: str
    params: ArmParameters
    modes: tuple[int, ...]
    formulation: str
    nodes: int | None
    basis: str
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
    options: dict[str, Any] = dataclasses.field(default_factory=dict)
    jacobian: str = "auto"
    #: the model built while validating, kept for the run (not pickled: a process-pool worker builds its own)
    _built: dict[str, ArmModel] = dataclasses.field(default_factory=dict, init=False, repr=False, compare=False)

    def model(self) -> ArmModel:
        """The problem's model (built once, when the problem was validated).

        Returns
        -------
        ArmModel
        """
        if "model" not in self._built:
            self._built["model"] = ArmModel(self.params, self.modes, self.formulation, nodes=self.nodes, basis=self.basis)
        return self._built["model"]

    def t_eval(self) -> np.ndarray:
        """The output times of a simulate task [s], ``samples_per_second`` apart (at least 201).

        Returns
        -------
        ndarray, shape (n,)
        """
        n = max(201, int(round(self.samples_per_second * self.t_final)) + 1)
        return np.linspace(0.0, self.t_final, n)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_built"] = {}                  # CasADi expressions do not pickle; the model is rebuilt on demand
        return state


def load_problem(path: str | os.PathLike[str]) -> Problem:
    """Read and validate a problem file.

    Parameters
    ----------
    path : str or path
        A problem file, or the name of a bundled problem (see :func:`find_problem`).

    Returns
    -------
    Problem

    Raises
    ------
    ProblemError
        The file cannot be found or read, is not TOML, or is not a valid problem.
    """
    path = find_problem(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ProblemError(f"{path}: cannot read: {err}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ProblemError(f"{path}: not valid TOML: {err}") from None
    return parse_problem(data, source=str(path))


# --------------------------------------------------------------------------- checks

_TYPE_CHECKS: dict[type, Callable[[str, Any], Any]] = {
    float: _validate.number,
    int: _validate.integer,
    bool: lambda name, v: _validate.flag(name, v, spelling="true, false"),          # TOML's spelling
    str: lambda name, v: _validate.instance(f"{name}={v!r}", v, str),
    list: lambda name, v: _validate.instance(f"{name}={v!r:.60}", v, list),
    dict: lambda name, v: _validate.instance(f"{name}={v!r:.60}", v, dict),
}


class _Checker:
    """Runs checks for one problem document and turns their errors into ProblemErrors naming the file and key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, msg: str) -> ProblemError:
        return ProblemError(f"{self.source}: {key}: {msg}")

    def __call__(self, check: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """``check(*args, **kwargs)`` (an :mod:`armocp._validate` function whose first argument is the key)."""
        try:
            return check(*args, **kwargs)
        except (InvalidArgument, InvalidType) as err:
            raise ProblemError(f"{self.source}: {err}") from None

    def build(self, make: Callable[[], T], keys: Mapping[str, str], default: str) -> T:
        """``make()``, an object that validates its own arguments; its error names an argument, mapped to a key."""
        try:
            return make()
        except ProblemError:
            raise
        except (InvalidArgument, InvalidType) as err:
            match = re.match(r"\w+", str(err))
            key = keys.get(match.group(0), default) if match else default
            raise self.fail(key, str(err)) from None


def parse_problem(data: dict[str, Any], *, source: str = "<problem>") -> Problem:
    """Validate a problem given as a dict (the parsed TOML).

    Parameters
    ----------
    data : dict
        The tables of the problem.
    source : str
        Where it came from (a file name), the start of every error message.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemError
        Naming the source, the key, the value and what is allowed.
    """
    return _parse(data, source, {})


def _parse(data: Any, source: str, models: dict[tuple, ArmModel]) -> Problem:
    check = _Checker(source)
    if not isinstance(data, dict):
        raise check.fail("<top>", "a problem must be a table")
    for table, content in data.items():
        if table not in SCHEMA:
            raise check.fail(table, f"unknown table{_suggest(table, list(SCHEMA))}; allowed: {', '.join(SCHEMA)}")
        if not isinstance(content, dict):
            raise check.fail(table, f"must be a table [{table}], got {type(content).__name__}")
        for key, value in content.items():
            if key not in SCHEMA[table]:
                raise check.fail(f"{table}.{key}", f"unknown key{_suggest(key, list(SCHEMA[table]))}; "
                                                   f"allowed: {', '.join(SCHEMA[table])}")
            check(_TYPE_CHECKS[SCHEMA[table][key]], f"{table}.{key}", value)
    get = data.get("problem", {}).get

    task = get("task", "simulate")
    if task not in TASKS:
        raise check.fail("problem.task", f"{task!r} is not a task{_suggest(task, list(TASKS))}; allowed: {', '.join(TASKS)}")
    allowed_tables = TASK_TABLES[task]
    if task == "sweep":
        base = data.get("sweep", {}).get("task", "simulate")
        check(_validate.choice, "sweep.task", base, [t for t in TASKS if t != "sweep"])
        allowed_tables = ("sweep",) + TASK_TABLES[base]
    for table in data:
        if table in ("torque", "simulate", "ocp", "robust", "campbell", "floquet", "closed_loop", "sweep") and \
                table not in allowed_tables:
            raise check.fail(table, f"table [{table}] is not used by task {task!r} (it reads "
                                    f"{', '.join(f'[{t}]' for t in allowed_tables)})")
    if task == "sweep":
        return _parse_sweep(data, source, check, models)

    params = _parameters(data.get("parameters", {}), check)
    model = _model(data.get("model", {}), params, check, models)
    nodes = data.get("model", {}).get("nodes")             # None: the model's default
    sim: dict[str, Any] = dict(t_final=0.0, rtol=1e-10, atol=1e-13, method="cvodes_adams", jacobian="auto",
                               samples_per_second=200.0, initial={})
    torque, manoeuvre_end, options = None, 0.0, {}
    if task == "simulate":
        torque, manoeuvre_end = _torque(data.get("torque", {"kind": "cycloidal"}), params, check)
        sim = _simulate(data.get("simulate", {}), model, check)
    elif task == "campbell":
        options = _campbell(data.get("campbell", {}), check)
    elif task == "floquet":
        options = _floquet(data.get("floquet", {}), check)
    elif task == "closed_loop":             # the feedforward: the [ocp] table's rest-to-rest torque
        for key in CLOSED_LOOP_UNUSED_OCP_KEYS:
            if key in data.get("ocp", {}):
                raise check.fail(f"ocp.{key}", "not used by task 'closed_loop': its feedforward is one solve on the "
                                               "[ocp] mesh, verified (refinement, the mode ladder and the baselines are "
                                               "task 'rest_to_rest''s)")
        options = _ocp(data, "rest_to_rest", model, check)
        options["closed_loop"] = parse_closed_loop(data.get("closed_loop", {}), model, check, check.fail,
                                                   duration=options["duration"])
    else:
        options = _ocp(data, task, model, check)
    problem = Problem(name=get("name", Path(source).stem), description=get("description", ""), task=task, params=params,
                      modes=model.modes, formulation=model.formulation, nodes=nodes, basis=model.requested_basis,
                      torque=torque, manoeuvre_end=manoeuvre_end,
                      outputs={k: data.get("output", {}).get(k, True) for k in ("plots", "csv", "npz")},
                      source=source, options=options, **sim)
    problem._built["model"] = model
    return problem


def _parameters(prm: dict[str, Any], check: _Checker) -> ArmParameters:
    """[parameters]: ArmParameters states the rules; _deg and K keys are checked in their own units."""
    prm = dict(prm)
    preset = check(_validate.choice, "parameters.preset", prm.pop("preset", "paper"), ("paper", "none"))
    if "setting_angle_deg" in prm:
        if "setting_angle" in prm:
            raise check.fail("parameters.setting_angle_deg", "give setting_angle [rad] or setting_angle_deg, not both")
        rule = LIMITS["setting_angle"]                 # the one rule, in radians, shown in degrees
        deg = check(_validate.real, "parameters.setting_angle_deg", prm.pop("setting_angle_deg"),
                    low=math.degrees(rule["low"]), high=math.degrees(rule["high"]), unit="deg")
        prm["setting_angle"] = math.radians(deg)
    stiffness = {}
    for k, s in (("K_X", "S1"), ("K_Y", "S2")):
        if k in prm:
            if s in prm:
                raise check.fail(f"parameters.{k}", f"give {s} or {k}, not both")
            # S = K l^3 / EI with l^3 / EI > 0: K has the range of S
            stiffness[s] = check(_validate.real, f"parameters.{k}", prm.pop(k), **LIMITS[s], unit="N/m")
    keys = {k: f"parameters.{k}" for k in PARAMETER_FIELDS}
    if preset == "none":
        missing = [k for k in PARAMETER_FIELDS[:5] if k not in prm]
        if missing:
            raise check.fail("parameters", f"preset 'none' needs {', '.join(missing)}")
        params = check.build(lambda: ArmParameters(**prm), keys, "parameters")
    else:
        params = check.build(lambda: ArmParameters.paper(**prm), keys, "parameters")
    if stiffness:
        scale = params.length**3 / params.flexural_rigidity
        params = check.build(lambda: params.replace(**{s: k * scale for s, k in stiffness.items()}),
                             {"S1": "parameters.K_X", "S2": "parameters.K_Y"}, "parameters")
    return params


def _model(m: dict[str, Any], params: ArmParameters, check: _Checker, models: dict[tuple, ArmModel]) -> ArmModel:
    """[model]: ArmModel states the rules (the model is built here, once, and kept for the run)."""
    keys = {"modes": "model.modes", "formulation": "model.formulation", "nodes": "model.nodes", "basis": "model.basis"}
    modes = check.build(lambda: validate_modes(m.get("modes", [1])), keys, "model.modes")
    formulation, nodes, basis = m.get("formulation", "derived"), m.get("nodes"), m.get("basis", "auto")
    key = (params, modes, formulation, nodes, basis)
    if key not in models:
        models[key] = check.build(lambda: ArmModel(params, modes, formulation, nodes=nodes, basis=basis), keys, "model")
    return models[key]


def _floats(value: Any) -> Any:
    """``value`` with every int (not bool) inside it as a float: the sweep's fingerprint does not tell 5 from 5.0."""
    if isinstance(value, dict):
        return {k: _floats(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_floats(v) for v in value]
    return float(value) if isinstance(value, int) and not isinstance(value, bool) else value


def _parse_sweep(data: dict[str, Any], source: str, check: _Checker, models: dict[tuple, ArmModel]) -> Problem:
    """A sweep: one base problem (the other tables) and a parameter that takes each of ``values``.

    Every case is validated here, once, before anything runs (an error names the case); the
    validated case problems are what the sweep runs.
    """
    sw = data.get("sweep", {})
    base_task = sw.get("task", "simulate")
    if "parameter" not in sw or "values" not in sw:
        raise check.fail("sweep", "needs parameter (a dotted key such as 'parameters.setting_angle_deg') and values (a list)")
    parameter = sw["parameter"]
    parts = parameter.split(".")
    if len(parts) != 2 or parts[0] not in SCHEMA or parts[0] in ("problem", "sweep", "output") \
            or parts[1] not in SCHEMA[parts[0]]:
        keys = [f"{t}.{k}" for t in SCHEMA if t not in ("problem", "sweep", "output") for k in SCHEMA[t]]
        raise check.fail("sweep.parameter", f"{parameter!r} is not a key{_suggest(parameter, keys)}; give table.key, e.g. "
                                            "'parameters.setting_angle_deg', 'ocp.duration', 'model.modes'")
    values = sw["values"]
    if not values or len(values) > 10000:
        raise check.fail("sweep.values", f"{len(values)} values: give 1 to 10000")
    outputs = sw.get("outputs", list(SWEEP_OUTPUTS[base_task]))
    if not outputs or not all(isinstance(o, str) and re.fullmatch(r"[A-Za-z_][\w]*(\.[\w]+)*", o) for o in outputs):
        raise check.fail("sweep.outputs", f"{outputs!r} must be a non-empty list of dotted summary.json keys, "
                                          f"e.g. {list(SWEEP_OUTPUTS[base_task])}")
    for path in outputs:
        section = path.split(".")[0]
        if section not in SUMMARY_SECTIONS[base_task]:
            raise check.fail("sweep.outputs", f"{path!r}: a {base_task} case's summary.json has no {section!r}"
                                              f"{_suggest(section, sorted(SUMMARY_SECTIONS[base_task]))}; its keys: "
                                              f"{', '.join(sorted(SUMMARY_SECTIONS[base_task]))}")
    executor = check(_validate.choice, "sweep.executor", sw.get("executor", "process"), ("process", "serial"))
    cases = []
    name = data.get("problem", {}).get("name", Path(source).stem)
    for i, value in enumerate(values):
        doc = {t: dict(v) for t, v in data.items() if t != "sweep"}
        doc.setdefault("problem", {})["task"] = base_task
        doc["problem"]["name"] = f"{name} case {i}"
        doc.setdefault(parts[0], {})[parts[1]] = value
        cases.append(_parse(doc, f"{source} (sweep case {i}: {parameter} = {value!r})", models))
    # what identifies the sweep's cases (a resumed sweep must be the same sweep): not the outputs (they only
    # pick what the table shows from the cases' summaries, so a corrected list resumes the same sweep and runs
    # no case again), not the executor (it runs the same cases), and a number as a float (5 and 5.0 are one)
    ident = json.dumps({t: ({k: x for k, x in v.items() if k not in ("outputs", "executor")} if t == "sweep" else v)
                        for t, v in _floats(data).items() if t not in ("problem", "output")}, sort_keys=True,
                       default=repr)
    first = cases[0]
    return dataclasses.replace(first, name=name, description=data.get("problem", {}).get("description", ""),
                               task="sweep", source=source, options=dict(
                                   base_task=base_task, parameter=parameter, values=list(values), outputs=tuple(outputs),
                                   executor=executor, cases=tuple(cases),
                                   fingerprint=hashlib.sha256(ident.encode()).hexdigest()[:16]))
