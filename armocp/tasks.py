"""The tasks of a problem file: each runs a validated :class:`~armocp.problems.Problem` into a directory.

A task takes the problem and the directory to write into, writes its files there (time series,
tables, plots) and returns its summary: a JSON-ready dict. :func:`run` is the front door: it
checks the output directory, runs the task and writes ``summary.json``; a single result is
written atomically (:func:`armocp.resultdir.write_result_dir`), a sweep case by case (see
:func:`run_sweep`). Nothing here prints; the command line prints the summaries. The OCP tasks live
in :mod:`armocp.ocp_tasks`, the sweep's bookkeeping in :mod:`armocp.sweep_tasks`, the closed loop's
in :mod:`armocp.closed_loop.task`; all are run from here.

    problem = load_problem("problems/rest_to_rest.toml")
    summary = run(problem, "results/rest_to_rest")
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from . import sweep_tasks
from ._task_common import header as _header
from ._task_common import save_trajectory as _save_trajectory
from .analysis import RESIDUAL_DEFINITION
from .errors import InvalidArgument, ProblemError
from .ocp_tasks import COST_UNIT as COST_UNIT
from .ocp_tasks import STATE_MISMATCH_UNIT as STATE_MISMATCH_UNIT
from .ocp_tasks import best_torque as best_torque
from .ocp_tasks import run_minimum_time, run_rest_to_rest
from .problems import Problem, load_problem
from .resultdir import check_output, write_json, write_result_dir
from .sweep_tasks import STATUS_FILE, read_sweep_status, sweep_lock

__all__ = ["TASKS", "STATUS_FILE", "run", "run_problem", "read_sweep_status", "run_simulate", "run_rest_to_rest",
           "run_minimum_time", "run_campbell", "run_floquet", "run_closed_loop", "run_sweep", "sweep_case", "best_torque"]

#: the tasks that solve an OCP (``verbose`` shows IPOPT's log)
OCP_TASKS = ("rest_to_rest", "minimum_time")


class Task(Protocol):
    """What a task is: ``task(problem, out, *, progress=False) -> summary``.

    ``out`` is an existing, empty directory to write the task's files into; ``progress`` shows a
    progress bar on stderr for work that takes long (mesh refinement, Floquet speeds); tasks that
    are quick show none.
    """

    def __call__(self, problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]: ...


# --------------------------------------------------------------------------- front door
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
        return _run_single(problem, out, force=force, progress=progress)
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


def _run_single(problem: Problem, out: Path, *, force: bool, progress: bool) -> dict[str, Any]:
    """One task into ``out``, atomically; a request the solvers cannot take is reported against the file."""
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


# --------------------------------------------------------------------------- the tasks
def run_simulate(problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Task ``simulate``: integrate the model under the problem's torque.

    Writes ``trajectory.csv``/``.npz``/``.png`` (as ``[output]`` asks).

    Parameters
    ----------
    problem : Problem
        A validated simulate problem.
    out : Path
        The (empty) directory to write into.
    progress : bool
        Unused: one integration shows no progress bar (the argument of every :class:`Task`).

    Returns
    -------
    dict
        The summary: the problem, the manoeuvre's figures (when the run goes past the manoeuvre)
        with the residual's definition, and the integrator's statistics.
    """
    from .report import manoeuvre_summary
    from .simulate import simulate

    model = problem.model()
    x0 = model.state(**problem.initial) if problem.initial else None
    traj = simulate(model, problem.torque, problem.t_final, t_eval=problem.t_eval(), x0=x0, rtol=problem.rtol,
                    atol=problem.atol, method=problem.method, jacobian=problem.jacobian)
    summary = _header(problem, model)
    summary["torque"] = repr(problem.torque)
    if problem.manoeuvre_end < problem.t_final:
        summary["manoeuvre"] = manoeuvre_summary(traj, problem.manoeuvre_end)
        summary["residual_definition"] = RESIDUAL_DEFINITION
    summary["simulation"] = {k: traj.stats[k] for k in ("method", "jacobian", "rtol", "atol", "nsteps", "nfevals",
                                                         "wall_time", "restarts_at") if k in traj.stats}
    end = problem.manoeuvre_end
    summary["simulation"].update(t_final_s=problem.t_final, manoeuvre_end_s=end if math.isfinite(end) else None)
    if "manoeuvre" not in summary:
        summary["simulation"]["no_manoeuvre_section"] = (
            "the torque never ends (no coast after it to measure a residual on)" if not math.isfinite(end) else
            f"the run ends at t_final = {problem.t_final:g} s, not after the torque's end at {end:g} s: no coast to "
            "measure a residual on (give a longer t_final)")
    _save_trajectory(problem, traj, out, problem.name)
    return summary


def _runs(speeds: np.ndarray, flags: np.ndarray) -> list[list[float]]:
    """[first, last] grid speed of each run of consecutive flagged speeds (the grid in increasing order)."""
    runs: list[list[float]] = []
    for k in range(speeds.size):
        if flags[k] and (k == 0 or not flags[k - 1]):
            runs.append([float(speeds[k]), float(speeds[k])])
        elif flags[k]:
            runs[-1][1] = float(speeds[k])
    return runs


def run_campbell(problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Task ``campbell``: natural frequencies against hub speed.

    Writes ``campbell.csv``/``.npz``/``.png``.

    Parameters
    ----------
    problem : Problem
        A validated campbell problem.
    out : Path
        The (empty) directory to write into.
    progress : bool
        Unused: the eigen-analysis is quick (the argument of every :class:`Task`).

    Returns
    -------
    dict
        The summary: the frequencies at both ends of the speed range [rad/s], the lowest and highest
        unstable speeds on the grid (``unstable_speeds_rad_s``) and each run of unstable grid speeds
        (``unstable_ranges_rad_s``: stable speeds between two runs are not hidden).
    """
    from .linear import campbell

    o = problem.options
    model = problem.model()
    speeds = np.linspace(0.0, o["speed_max"], o["n_speeds"])
    res = campbell(model, speeds, hub=o["hub"])
    summary = _header(problem, model)
    unstable = speeds[np.any(res.growth > 1e-8, axis=1)]
    summary["campbell"] = {"hub": o["hub"], "speed_max_rad_s": o["speed_max"], "n_speeds": o["n_speeds"],
                           "frequencies_at_rest_rad_s": res.frequencies[0].tolist(),
                           "frequencies_at_speed_max_rad_s": res.frequencies[-1].tolist(),
                           "unstable_speeds_rad_s": [float(unstable.min()), float(unstable.max())] if unstable.size else [],
                           "unstable_ranges_rad_s": _runs(speeds, np.any(res.growth > 1e-8, axis=1))}
    if problem.outputs["csv"]:
        k = res.frequencies.shape[1]
        np.savetxt(out / "campbell.csv", np.column_stack([speeds, res.frequencies, res.growth]), delimiter=",",
                   header=",".join(["hub_speed [rad/s]"] + [f"omega_{i + 1} [rad/s]" for i in range(k)]
                                   + [f"growth_{i + 1} [1/s]" for i in range(k)]), comments="")
    if problem.outputs["npz"]:
        np.savez(out / "campbell.npz", hub_speeds=speeds, frequencies=res.frequencies, growth=res.growth)
    if problem.outputs["plots"]:
        res.plot(out / "campbell.png", title=problem.name)
    return summary


#: growth rate [1/s] above which a speed of the floquet task counts as unstable
FLOQUET_UNSTABLE = 1e-5


def run_floquet(problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Task ``floquet``: stability of steady rotation at each speed (any base, anisotropic included).

    Writes ``floquet.csv`` and ``floquet.png`` (:func:`armocp.plotting.plot_growth_rates`).

    Parameters
    ----------
    problem : Problem
        A validated floquet problem.
    out : Path
        The (empty) directory to write into.
    progress : bool
        A progress bar over the speeds on stderr.

    Returns
    -------
    dict
        The summary: the largest multiplier and growth rate [1/s] per speed (null where no periodic
        orbit was found), the unstable speeds and those without an orbit, how each orbit was found ("rest",
        "previous", "next": :class:`armocp.linear.FloquetSweep`) and its tip deflection over the arm's length
        at t = 0 (which orbit it is).
    """
    from .linear import floquet_sweep

    o = problem.options
    model = problem.model()
    speeds = np.asarray(o["speeds"], dtype=float)
    fs = floquet_sweep(model, speeds, hub=o["hub"], continuation=o["continuation"], progress=progress)
    mult, growth = fs.max_multiplier, fs.growth           # nan where no periodic orbit is found
    summary = _header(problem, model)
    summary["floquet"] = {"hub": o["hub"], "speeds_rad_s": speeds.tolist(), "max_multiplier": mult.tolist(),
                          "growth_rate_1_s": growth.tolist(),
                          "largest_growth_rate_1_s": float(np.nanmax(growth)) if np.isfinite(growth).any() else None,
                          "unstable_threshold_1_s": FLOQUET_UNSTABLE,
                          "unstable_speeds_rad_s": speeds[growth > FLOQUET_UNSTABLE].tolist(),
                          "no_orbit_speeds_rad_s": speeds[np.isnan(mult)].tolist(),
                          "continuation": o["continuation"], "found_by": fs.found_by.tolist(),
                          "tip_amplitude_over_length": [None if np.isnan(v) else float(v) for v in fs.tip_amplitude]}
    if problem.outputs["csv"]:
        np.savetxt(out / "floquet.csv", np.column_stack([speeds, mult, growth]), delimiter=",",
                   header="hub_speed [rad/s],max |multiplier| [-],growth rate [1/s]", comments="")
    if problem.outputs["plots"]:
        from .plotting import plot_growth_rates
        plot_growth_rates(speeds, growth, out / "floquet.png", title=f"{problem.name}: Floquet")
    return summary


#: the tasks that write one result (what a sweep case runs)
def run_closed_loop(problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Task ``closed_loop``: the optimal torque as feedforward with an LQR/Kalman loop on a true plant.

    See :func:`armocp.closed_loop.task.run_closed_loop` (it writes ``closed_loop.csv``, ``.npz``, ``.png``).

    Parameters
    ----------
    problem : Problem
        A validated closed_loop problem.
    out : Path
        The (empty) directory to write into.
    progress : bool
        Unused (the loop has no progress bar).

    Returns
    -------
    dict
        The summary.
    """
    from .closed_loop.task import run_closed_loop as run_task

    return run_task(problem, out, _header(problem, problem.model()))


TASKS: Mapping[str, Task] = {"simulate": run_simulate, "rest_to_rest": run_rest_to_rest,
                             "minimum_time": run_minimum_time, "campbell": run_campbell, "floquet": run_floquet,
                             "closed_loop": run_closed_loop}


# --------------------------------------------------------------------------- sweeps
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
    _run_single(problem, Path(out), force=False, progress=False)
    return {}


def run_sweep(problem: Problem, out: Path, *, progress: bool = False, resume: bool = False) -> dict[str, Any]:
    """Task ``sweep``: every case into ``out/cases/NNN/``, kept as it finishes (:func:`armocp.sweep_tasks.run_sweep`).

    Parameters
    ----------
    problem : Problem
        A validated sweep problem.
    out : Path
        The sweep's directory: created if missing; with ``resume``, the one to continue.
    progress : bool
        A progress bar over the cases on stderr.
    resume : bool
        Continue the sweep in ``out`` (which must be this sweep's: same cases).

    Returns
    -------
    dict
        The summary (see :func:`armocp.sweep_tasks.run_sweep`).
    """
    return sweep_tasks.run_sweep(problem, out, sweep_case, progress=progress, resume=resume)
