"""Task ``sweep``: every case into its own directory, kept as it finishes, resumable.

Each case runs through :func:`armocp.tasks.single.sweep_case` (a module-level function, so that a process pool
can pickle it) on :func:`armocp.sweep`'s executor.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..errors import InvalidArgument
from ..problems import Problem
from ..signals import RESIDUAL_DEFINITION
from .outcome import goal_missed
from .resultdir import write_json
from .single import sweep_case

__all__ = ["STATUS_FILE", "run_sweep", "read_sweep_status", "sweep_lock"]

#: a sweep's record of which cases are done and which are missing (see :func:`run_sweep`)
STATUS_FILE = "sweep_status.json"


def run_sweep(problem: Problem, out: Path, *, progress: bool = False, resume: bool = False) -> dict[str, Any]:
    """Task ``sweep``: run every case into ``out/cases/NNN/``, keeping each case as it finishes.

    Each case is written atomically when it finishes, so a sweep that stops early (Ctrl-C, a
    worker that died) keeps every finished case; ``out/sweep_status.json`` says which are missing
    (``state`` "running", "stopped" or "complete", ``missing`` case indices, ``failed`` errors).
    With ``resume`` only the cases without a result are run (those not started, interrupted, or
    failed), then the table is written from every case's ``summary.json``, so a resumed sweep's
    table equals an uninterrupted one's. The table is written when every case has run: ``sweep.csv``
    (:meth:`armocp.SweepResult.to_csv`), ``sweep.png``; a case that failed has its error in its row.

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
        The summary: one row per case (the parameter, the error, the outputs: an output the case did not
        produce is nan, and the error says why), the number of failed cases (``n_failed``), of cases whose
        goal was missed (``n_unsolved``: an optimal control that did not solve, read from each case's
        ``ocp.status``, or a closed loop that is unstable; :func:`armocp.tasks.outcome.goal_missed`; why, by case
        number, in ``unsolved_cases``) and of cases run now.

    Raises
    ------
    InvalidArgument
        ``out`` holds something other than this sweep.
    """
    from ..sweeps import SweepResult, sweep

    o = problem.options
    cases = o["cases"]
    n = len(cases)
    width = max(3, len(str(n - 1)))
    case_dirs = [out / "cases" / f"{i:0{width}d}" for i in range(n)]
    status_path = out / STATUS_FILE
    if resume and out.exists():
        _check_resumable(problem, out, status_path)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    for stale in (out / "cases").glob(".*"):      # the temporary directory of a case whose worker was killed
        shutil.rmtree(stale, ignore_errors=True)
    todo = [i for i in range(n) if not _finished(case_dirs[i])]
    for i in todo:                                # a case directory without its summary.json is no result: run it again
        if case_dirs[i].exists():
            shutil.rmtree(case_dirs[i])
    _write_status(problem, status_path, case_dirs, {}, "running", "")
    failures: dict[int, str] = {}
    t0 = time.perf_counter()
    try:
        if todo:
            res = sweep(sweep_case, [{"problem": cases[i], "out": str(case_dirs[i])} for i in todo],
                        executor="serial" if o["executor"] == "serial" else None, progress=progress)
            failures = {i: e for i, e in zip(todo, res.column("error").tolist()) if e}
    except BaseException as err:
        _write_status(problem, status_path, case_dirs, failures, "stopped", f"{type(err).__name__}: {err}".rstrip(": "))
        raise
    _write_status(problem, status_path, case_dirs, failures, "complete", "")
    elapsed = time.perf_counter() - t0

    summaries = {i: json.loads((d / "summary.json").read_text(encoding="utf-8"))
                 for i, d in enumerate(case_dirs) if _finished(d)}
    rows = [_sweep_row(i, o, summaries.get(i), failures.get(i, "")) for i in range(n)]
    unsolved = {i: why for i, summary in sorted(summaries.items()) if (why := goal_missed(summary))}
    table = SweepResult(parameters=("case", o["parameter"]), outputs=o["outputs"],
                        rows=tuple(tuple(_cell(r[k]) for k in ("case", o["parameter"], "error", *o["outputs"]))
                                   for r in rows), n_failed=sum(r["error"] != "" for r in rows))
    summary: dict[str, Any] = {
        "problem": problem.name, "description": problem.description, "source": problem.source, "task": "sweep",
        "base_task": o["base_task"], "parameter": o["parameter"], "n_cases": n, "n_failed": table.n_failed,
        "n_unsolved": len(unsolved), "unsolved_cases": {str(i): why for i, why in unsolved.items()},
        "cases_run": len(todo), "wall_time_s": elapsed, "rows": rows}
    if o["base_task"] == "closed_loop" and any(path.startswith("closed_loop.") and "residual" in path
                                                for path in o["outputs"]):
        from ..closed_loop import RESIDUAL_AFTER_DEFINITION
        summary["residual_definition"] = RESIDUAL_AFTER_DEFINITION
    elif any("residual" in path for path in o["outputs"]):
        summary["residual_definition"] = RESIDUAL_DEFINITION
    if problem.outputs["csv"]:
        table.to_csv(out / "sweep.csv")
    numeric = [p for p in o["outputs"] if all(isinstance(r[p], (int, float)) and not isinstance(r[p], bool) for r in rows)]
    if problem.outputs["plots"] and numeric and all(isinstance(v, (int, float)) for v in o["values"]):
        from ..plotting import plot_sweep
        plot_sweep(o["values"], {p: [r[p] for r in rows] for p in numeric}, out / "sweep.png", parameter=o["parameter"],
                   title=problem.name)
    return summary


@contextlib.contextmanager
def sweep_lock(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the sweep in ``out`` for the block (a ``.<name>.lock`` file beside it, which
    ``--force`` does not delete): a second run on the same directory is refused at once instead of deleting the
    first one's case in progress. Where the system has no ``fcntl`` locks, no lock is taken.

    Parameters
    ----------
    out : Path
        The sweep's output directory.

    Yields
    ------
    None

    Raises
    ------
    InvalidArgument
        Another process holds the lock.
    """
    try:
        import fcntl
    except ImportError:                             # pragma: no cover - not a POSIX system
        yield
        return
    out.absolute().parent.mkdir(parents=True, exist_ok=True)
    path = out.absolute().parent / f".{out.absolute().name}.lock"
    with open(path, "w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise InvalidArgument(f"another armocp run is writing the sweep in {out} (it holds {path}); wait for it "
                                  f"to end, or give another --out") from None
        try:
            yield
        finally:
            path.unlink(missing_ok=True)
            fcntl.flock(handle, fcntl.LOCK_UN)


def read_sweep_status(out: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The ``sweep_status.json`` of a sweep's directory, or None when there is none (or it cannot be read).

    Parameters
    ----------
    out : path
        The sweep's output directory.

    Returns
    -------
    dict or None
        ``state`` ("running", "stopped", "complete"), ``n_cases``, ``n_done``, ``missing`` (case
        indices), ``failed`` (case index -> error), ``stopped_by``, ``source``, ``fingerprint``.
    """
    try:
        return json.loads((Path(out) / STATUS_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _finished(case_dir: Path) -> bool:
    return (case_dir / "summary.json").is_file()


def _check_resumable(problem: Problem, out: Path, status_path: Path) -> None:
    if not status_path.is_file():
        if any(out.iterdir()):
            raise InvalidArgument(f"{out} is not a sweep's output directory (no {STATUS_FILE}); cannot resume it "
                                  "(give another --out, or --force to replace it)")
        return
    status = read_sweep_status(out)
    if status is None:
        raise InvalidArgument(f"{status_path}: cannot read it; cannot resume (use --force to start again)")
    if status.get("fingerprint") != problem.options["fingerprint"] or status.get("n_cases") != len(problem.options["cases"]):
        raise InvalidArgument(f"{out} holds another sweep (its cases differ from {problem.source}'s); cannot resume it "
                              "(give another --out, or --force to start again)")


def _write_status(problem: Problem, path: Path, case_dirs: list[Path], failures: dict[int, str], state: str,
                  stopped_by: str) -> None:
    missing = [i for i, d in enumerate(case_dirs) if not _finished(d)]
    write_json(path, {"source": problem.source, "fingerprint": problem.options["fingerprint"], "state": state,
                       "n_cases": len(case_dirs), "n_done": len(case_dirs) - len(missing), "missing": missing,
                       "failed": {str(i): e for i, e in sorted(failures.items())}, "stopped_by": stopped_by})


def _dig(summary: Any, path: str) -> Any:
    value = summary
    for part in path.split("."):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return value


def _sweep_row(i: int, o: dict[str, Any], summary: dict[str, Any] | None, error: str) -> dict[str, Any]:
    """Case i's row: its parameter value, error and outputs (from its summary.json, None when it has none; nan
    where missing)."""
    row: dict[str, Any] = {"case": i, o["parameter"]: o["values"][i], "error": error,
                           **dict.fromkeys(o["outputs"], math.nan)}
    if error or summary is None:
        return row if error else {**row, "error": "the case left no summary.json"}
    picked, problems = {}, []
    for path in o["outputs"]:
        try:
            value = _dig(summary, path)
        except (KeyError, IndexError, TypeError, ValueError):
            problems.append(_missing(summary, path, o["base_task"]))
            continue
        if isinstance(value, (list, dict)):
            problems.append(f"TypeError: {path!r} is a {type(value).__name__} in the summary of a {o['base_task']} "
                            f"case; name one element, e.g. '{path}.0' (and run again with --resume: the cases are kept)")
            continue
        picked[path] = math.nan if value is None else value          # JSON null: a non-finite number
    return {**row, **picked, "error": "; ".join(dict.fromkeys(problems))}


def _missing(summary: dict[str, Any], path: str, task: str) -> str:
    """A row's error for an output the case's summary.json does not have: the case's own reason when it has one
    (an unsolved OCP has no verification; a simulation that ends before the manoeuvre has no manoeuvre section),
    else a path to correct."""
    why = goal_missed(summary)
    if why:
        return f"{path!r} is missing: {why}"
    if path.split(".")[0] == "manoeuvre" and "manoeuvre" not in summary:
        return (f"{path!r} is missing: the run ends before the manoeuvre does (simulate.t_final is not after the "
                f"torque's end), so there is no manoeuvre section")
    return (f"KeyError: {path!r} is not in the summary of a {task} case (correct sweep.outputs and run again with "
            f"--resume: the cases are kept)")


def _cell(value: Any) -> float | int | str | bool:
    """A table cell: a scalar as it is, anything else (a list of modes) as its repr."""
    return value if isinstance(value, (float, int, str, bool)) else repr(value)
