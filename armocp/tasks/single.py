"""One task's result into one directory, atomically: the registry of tasks and what runs one of them.

:func:`run_single` is what :func:`armocp.tasks.run` calls for a single problem and :func:`sweep_case` what a
sweep's workers call for each case (a module-level function, so that a process pool can pickle it).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

from ..errors import InvalidArgument, ProblemError
from ..problems import Problem
from .closed_loop import run_closed_loop
from .identify import run_identify
from .linear import run_campbell, run_floquet
from .mpc import run_mpc
from .ocp import run_minimum_time, run_rest_to_rest
from .resultdir import write_json, write_result_dir
from .simulate import run_simulate

__all__ = ["TASKS", "Task", "run_single", "sweep_case"]


class Task(Protocol):
    """What a task is: ``task(problem, out, *, progress=False) -> summary``.

    ``out`` is an existing, empty directory to write the task's files into; ``progress`` shows a
    progress bar on stderr for work that takes long (mesh refinement, Floquet speeds); tasks that
    are quick show none.
    """

    def __call__(self, problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
        """Run ``problem`` into ``out``.

        Parameters
        ----------
        problem : Problem
            A validated problem of this task.
        out : Path
            The (empty) directory to write into.
        progress : bool
            A progress bar on stderr for long work.

        Returns
        -------
        dict
            The summary (JSON-ready).
        """


#: the tasks that write one result (what a sweep case runs), by name
TASKS: Mapping[str, Task] = {"simulate": run_simulate, "rest_to_rest": run_rest_to_rest,
                             "minimum_time": run_minimum_time, "campbell": run_campbell, "floquet": run_floquet,
                             "closed_loop": run_closed_loop, "identify": run_identify,
                             "mpc": run_mpc}


def run_single(problem: Problem, out: Path, *, force: bool = False, progress: bool = False) -> dict[str, Any]:
    """One task into ``out``, atomically (with its ``summary.json``); a request the solvers cannot take is reported
    against the file.

    Parameters
    ----------
    problem : Problem
        A validated problem whose task is not ``sweep``.
    out : Path
        Its result directory.
    force : bool
        Replace an existing ``out`` once the new result is complete.
    progress : bool
        Progress bars on stderr for long work.

    Returns
    -------
    dict
        The summary.

    Raises
    ------
    ProblemError
        The problem cannot be run as given (e.g. a mesh that ``max_intervals`` does not allow, found when solving).
    """
    def fill(tmp: Path) -> dict[str, Any]:
        try:
            summary = TASKS[problem.task](problem, tmp, progress=progress)
        except ProblemError:
            raise
        except InvalidArgument as err:      # e.g. a mesh that max_intervals does not allow, found when solving
            raise ProblemError(f"{problem.source}: {err}") from err
        write_json(tmp / "summary.json", summary)
        return summary
    return write_result_dir(out, fill, force=force)


def sweep_case(problem: Problem, out: str) -> dict[str, Any]:
    """One case of a sweep: run its (validated) problem into ``out``, atomically; runs in a sweep's worker.

    Parameters
    ----------
    problem : Problem
        The case, validated with the sweep.
    out : str
        Its result directory (must not exist).

    Returns
    -------
    dict
        Empty: the sweep's table is read from the cases' ``summary.json`` files.
    """
    run_single(problem, Path(out))
    return {}
