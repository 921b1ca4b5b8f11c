"""Reading a problem file: the document's tables checked against the schema, ``[problem]``, ``[parameters]``,
``[model]`` and ``[output]`` read here, each task's tables by their own module; the result is a
:class:`~armocp.problems.Problem` (the file format: :mod:`armocp.problems`)."""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path
from typing import Any

from .. import _validate
from ..errors import ProblemError
from ..model import ArmModel
from ..modes import validate_modes
from ..parameters import LIMITS, ArmParameters
from .check import _TYPE_CHECKS, _Checker, _suggest
from .closed_loop import parse_closed_loop
from .files import find_problem
from .identify import parse_identify
from .linear import _campbell, _floquet
from .mpc import parse_mpc
from .ocp import _ocp
from .problem import Problem
from .schema import BOUNDARY_OCP_KEYS, CLOSED_LOOP_UNUSED_OCP_KEYS, PARAMETER_FIELDS, SCHEMA, TASK_TABLES, TASKS
from .simulate import _simulate, _torque
from .sweep import _parse_sweep

__all__ = ["load_problem", "parse_problem"]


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
        if table in ("torque", "simulate", "ocp", "robust", "constraints", "campbell", "floquet", "closed_loop",
                     "identify", "mpc", "sweep") and \
                table not in allowed_tables:
            raise check.fail(table, f"table [{table}] is not used by task {task!r} (it reads "
                                    f"{', '.join(f'[{t}]' for t in allowed_tables)})")
    if task == "sweep":
        return _parse_sweep(data, source, check, models, _parse)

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
    elif task == "identify":                # the [ocp] table is the identified file's, checked when that is run
        options = parse_identify(data.get("identify", {}), source, check, data.get("ocp", {}))
    elif task in ("closed_loop", "mpc"):    # the feedforward: the [ocp] table's rest-to-rest torque
        for key in CLOSED_LOOP_UNUSED_OCP_KEYS:
            if key in data.get("ocp", {}):
                raise check.fail(f"ocp.{key}", f"not used by task {task!r}: its feedforward is one solve on the "
                                               "[ocp] mesh, verified (refinement, the mode ladder and the baselines are "
                                               "task 'rest_to_rest''s)")
        for key in BOUNDARY_OCP_KEYS:
            if key in data.get("ocp", {}):
                raise check.fail(f"ocp.{key}", f"not used by task {task!r}: its manoeuvre starts and ends at rest "
                                               "(a start or end state is task 'rest_to_rest''s)")
        options = _ocp(data, "rest_to_rest", model, check)
        if task == "mpc":
            options["mpc"] = parse_mpc(data.get("mpc", {}), model, check, check.fail, duration=options["duration"])
        else:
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
