"""The front door of the tasks: :func:`run` checks the output directory, runs a validated problem's task and
writes ``summary.json``; :func:`run_problem` loads a file first.

A single result is written atomically (:func:`armocp.tasks.resultdir.write_result_dir`), a sweep case by case
(:func:`armocp.tasks.sweep.run_sweep`). Nothing here prints; the command line prints the summaries.

    problem = load_problem("problems/rest_to_rest.toml")
    summary = run(problem, "results/rest_to_rest")
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from pathlib import Path
from typing import Any

from ..errors import InvalidArgument
from ..problems import Problem, load_problem
from .resultdir import check_output, write_json
from .single import run_single
from .sweep import run_sweep, sweep_lock

__all__ = ["run", "run_problem", "OCP_TASKS"]

#: the tasks that solve an OCP (``verbose`` shows IPOPT's log)
OCP_TASKS = ("rest_to_rest", "minimum_time")


def run(problem: Problem, out: str | os.PathLike[str], *, force: bool = False, resume: bool = False,
        progress: bool = False, verbose: bool = False) -> dict[str, Any]:
    """Run a validated problem and write its result directory; returns the summary (also in ``summary.json``).

    Parameters
    ----------
    problem : Problem
        From :func:`armocp.problems.load_problem` or :func:`~armocp.problems.parse_problem`.
    out : path
        The output directory.
    force : bool
        Replace an existing ``out`` (a single result: once the new one is complete; a sweep: when it starts).
    resume : bool
        A sweep only: continue the sweep in ``out``, running the cases it does not have yet.
    progress : bool
        Progress bars on stderr for long work.
    verbose : bool
        The OCP tasks: IPOPT's iteration log, live (a sweep's cases stay quiet).

    Returns
    -------
    dict
        The summary.

    Raises
    ------
    ArmocpError
        ``out`` exists (without ``force``/``resume``), the problem cannot be run as given (a
        :class:`~armocp.errors.ProblemError` naming the file), the integrator stopped, ...
        A single result leaves ``out`` as it was; a sweep keeps the cases it finished.
    """
    if not isinstance(problem, Problem):
        raise InvalidArgument(f"problem must be a validated Problem (armocp.problems.load_problem), got "
                              f"{type(problem).__name__}")
    out = check_output(out, force=force, resume=resume)
    source = Path(problem.source)
    if force and out.exists() and source.is_file() and out.resolve() in source.resolve().parents:
        raise InvalidArgument(f"{problem.source} is inside --out {out}, which --force would delete; move the problem "
                              f"file or give another --out")
    if verbose and problem.task in OCP_TASKS:
        o = problem.options
        problem = dataclasses.replace(problem, options={**o, "solver": dataclasses.replace(o["solver"], verbose=True)})
    if problem.task != "sweep":
        if resume:
            raise InvalidArgument(f"resume=True (--resume) continues a sweep; {problem.source} is a {problem.task!r} "
                                  "problem (use --force to replace its result)")
        return run_single(problem, out, force=force, progress=progress)
    with sweep_lock(out):
        if force and out.exists():
            shutil.rmtree(out)
        summary = run_sweep(problem, out, progress=progress, resume=resume)
        write_json(out / "summary.json", summary)
    return summary


def run_problem(path: str | os.PathLike[str], out: str | os.PathLike[str], *, force: bool = False,
                resume: bool = False, progress: bool = False, verbose: bool = False) -> dict[str, Any]:
    """Load a problem file (or a bundled problem by name) and :func:`run` it.

    Parameters
    ----------
    path : path
        A problem file, or a bundled problem's name (see :func:`armocp.problems.find_problem`).
    out : path
        The output directory.
    force, resume, progress, verbose : bool
        As in :func:`run`.

    Returns
    -------
    dict
        The summary.

    Raises
    ------
    ProblemError
        The file cannot be found or read, or is not a valid problem (:func:`armocp.problems.load_problem`).
    ArmocpError
        What :func:`run` raises.
    """
    return run(load_problem(path), out, force=force, resume=resume, progress=progress, verbose=verbose)
