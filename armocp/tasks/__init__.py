"""The tasks of a problem file: each runs a validated :class:`~armocp.problems.Problem` into a directory.

A task takes the problem and the (empty) directory to write into, writes its files there (time series,
tables, plots) and returns its summary, a JSON-ready dict. :func:`run` is the front door: it checks the
output directory, runs the task and writes ``summary.json``. One module per task (:mod:`.simulate`,
:mod:`.ocp` for ``rest_to_rest`` and ``minimum_time``, :mod:`.linear` for ``campbell`` and ``floquet``,
:mod:`.closed_loop`, :mod:`.mpc`, :mod:`.identify`, :mod:`.sweep`) and what they share: :mod:`.common` (the summary's header, the
trajectory files), :mod:`.resultdir` (result directories written atomically), :mod:`.outcome` (whether a
summary reached its goal), :mod:`.single` (the registry; one task into one directory) and :mod:`.runner`
(the front door). Nothing here prints; :mod:`armocp.cli` prints the summaries.

The names below are imported on first use (PEP 562): the command line imports :mod:`.resultdir` and
:mod:`.outcome` (which import nothing heavy) before CasADi is loaded.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from .closed_loop import run_closed_loop as run_closed_loop
    from .identify import run_identify as run_identify
    from .linear import run_campbell as run_campbell
    from .linear import run_floquet as run_floquet
    from .mpc import run_mpc as run_mpc
    from .ocp import COST_UNIT as COST_UNIT
    from .ocp import STATE_MISMATCH_UNIT as STATE_MISMATCH_UNIT
    from .ocp import best_torque as best_torque
    from .ocp import run_minimum_time as run_minimum_time
    from .ocp import run_rest_to_rest as run_rest_to_rest
    from .outcome import goal_missed as goal_missed
    from .runner import run as run
    from .runner import run_problem as run_problem
    from .simulate import run_simulate as run_simulate
    from .single import TASKS as TASKS
    from .single import sweep_case as sweep_case
    from .sweep import STATUS_FILE as STATUS_FILE
    from .sweep import read_sweep_status as read_sweep_status
    from .sweep import run_sweep as run_sweep

#: public name -> the module of this package that defines it
_EXPORTS: dict[str, str] = {
    "run": "runner", "run_problem": "runner", "TASKS": "single", "sweep_case": "single",
    "run_simulate": "simulate", "run_rest_to_rest": "ocp", "run_minimum_time": "ocp", "best_torque": "ocp",
    "COST_UNIT": "ocp", "STATE_MISMATCH_UNIT": "ocp", "run_campbell": "linear", "run_floquet": "linear",
    "run_closed_loop": "closed_loop", "run_sweep": "sweep", "read_sweep_status": "sweep", "STATUS_FILE": "sweep",
    "goal_missed": "outcome", "run_mpc": "mpc", "run_identify": "identify",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'armocp.tasks' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
