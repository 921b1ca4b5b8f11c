"""The table of task ``sweep``: one base problem (the other tables) and a key that takes each of ``values``."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .. import _validate
from ..model import ArmModel
from .check import _Checker, _suggest
from .problem import Problem
from .schema import SCHEMA, SUMMARY_SECTIONS, SWEEP_OUTPUTS

__all__: list[str] = []


def _floats(value: Any) -> Any:
    """``value`` with every int (not bool) inside it as a float: the sweep's fingerprint does not tell 5 from 5.0."""
    if isinstance(value, dict):
        return {k: _floats(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_floats(v) for v in value]
    return float(value) if isinstance(value, int) and not isinstance(value, bool) else value


def _parse_sweep(data: dict[str, Any], source: str, check: _Checker, models: dict[tuple, ArmModel],
                 parse: Callable[[Any, str, dict[tuple, ArmModel]], Problem]) -> Problem:
    """A sweep: one base problem (the other tables) and a parameter that takes each of ``values``.

    Every case is validated here, once, with ``parse`` (:func:`armocp.problems.parse._parse`) before anything
    runs (an error names the case); the validated case problems are what the sweep runs.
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
        cases.append(parse(doc, f"{source} (sweep case {i}: {parameter} = {value!r})", models))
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
