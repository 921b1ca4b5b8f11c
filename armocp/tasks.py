"""The tasks of a problem file: each runs a validated :class:`~armocp.problems.Problem` into a directory.

A task takes the problem and the directory to write into, writes its files there (time series,
tables, plots) and returns its summary: a JSON-ready dict. :func:`run` is the front door: it
checks the output directory, runs the task and writes ``summary.json``; a single result is
written atomically (:func:`armocp.resultdir.write_result_dir`), a sweep case by case (see
:func:`run_sweep`). Nothing here prints; the command line prints the summaries.

    problem = load_problem("problems/rest_to_rest.toml")
    summary = run(problem, "results/rest_to_rest")
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .analysis import RESIDUAL_DEFINITION
from .errors import InvalidArgument, ProblemError
from .model import ArmModel
from .parameters import UNITS as PARAMETER_UNITS
from .problems import PARAMETER_FIELDS, Problem, load_problem
from .resultdir import check_output, write_result_dir
from .simulate import Trajectory, jsonable

__all__ = ["TASKS", "STATUS_FILE", "run", "run_problem", "read_sweep_status", "run_simulate", "run_rest_to_rest",
           "run_minimum_time", "run_campbell", "run_floquet", "run_sweep", "sweep_case"]

#: a sweep's record of which cases are done and which are missing (see :func:`run_sweep`)
STATUS_FILE = "sweep_status.json"
#: units of the dimensionless or composite figures of an OCP summary
COST_UNIT = {"rest_to_rest": "s (time integral of the weighted, dimensionless torque ratios (T^(k) / T^(k)_n)^2; "
                             "see armocp.ocp.OcpResult)",
             "minimum_time": "t_f / t_guess (dimensionless) + smoothing weight x time integral of (T'' / T''_n)^2 [s]"}
STATE_MISMATCH_UNIT = ("1 (dimensionless: largest |x_collocation - x_simulated| at the mesh points, each state scaled "
                       "by its largest magnitude)")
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
    if verbose and problem.task in OCP_TASKS:
        o = problem.options
        problem = dataclasses.replace(problem, options={**o, "solver": dataclasses.replace(o["solver"], verbose=True)})
    if problem.task != "sweep":
        if resume:
            raise InvalidArgument(f"resume=True (--resume) continues a sweep; {problem.source} is a {problem.task!r} "
                                  "problem (use --force to replace its result)")
        return _run_single(problem, out, force=force, progress=progress)
    if force and out.exists():
        shutil.rmtree(out)
    summary = run_sweep(problem, out, progress=progress, resume=resume)
    _write_json(out / "summary.json", summary)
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
        _write_json(tmp / "summary.json", summary)
        return summary
    return write_result_dir(out, fill, force=force)


def _write_json(path: Path, obj: Any) -> None:
    """``obj`` as JSON (non-finite floats as null), replacing ``path`` atomically."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(jsonable(obj), indent=2) + "\n")
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _header(problem: Problem, model: ArmModel) -> dict[str, Any]:
    return {
        "problem": problem.name, "description": problem.description, "source": problem.source,
        "task": problem.task, "modes": list(problem.modes), "formulation": problem.formulation,
        "basis": model.basis,
        "parameters": {k: getattr(problem.params, k) for k in PARAMETER_FIELDS},
        "parameter_units": dict(PARAMETER_UNITS),
        "linear_clamped_frequencies_rad_s": [float(w) for w in model.natural_frequencies],
    }


def _save_trajectory(problem: Problem, traj: Trajectory, out: Path, title: str) -> None:
    if problem.outputs["csv"]:
        traj.save(out / "trajectory.csv")
    if problem.outputs["npz"]:
        traj.save(out / "trajectory.npz")
    if problem.outputs["plots"]:
        from .plotting import plot_trajectory
        plot_trajectory(traj, out / "trajectory.png", title=title)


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
                    atol=problem.atol, method=problem.method)
    summary = _header(problem, model)
    summary["torque"] = repr(problem.torque)
    if problem.manoeuvre_end < problem.t_final:
        summary["manoeuvre"] = manoeuvre_summary(traj, problem.manoeuvre_end)
        summary["residual_definition"] = RESIDUAL_DEFINITION
    summary["simulation"] = {k: traj.stats[k] for k in ("method", "rtol", "atol", "nsteps", "nfevals",
                                                         "wall_time", "restarts_at") if k in traj.stats}
    _save_trajectory(problem, traj, out, problem.name)
    return summary


def run_rest_to_rest(problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Task ``rest_to_rest``: the optimal torque (mesh refined until verified), beside the baselines.

    Writes the verified trajectory, ``torque.csv`` (every torque on one time grid) and
    ``comparison.png``. An OCP that does not solve still writes everything; its status says why.

    Parameters
    ----------
    problem : Problem
        A validated rest_to_rest problem.
    out : Path
        The (empty) directory to write into.
    progress : bool
        A progress bar over the meshes on stderr.

    Returns
    -------
    dict
        The summary: the OCP's status, statistics and verification, the robust models' residuals
        and the comparison with the baselines (see :func:`_ocp_summary`).
    """
    from .ocp import RestToRest, solve_converged, solve_refined

    o = problem.options
    model = problem.model()
    robust = o.get("robust", {})
    robust_models = tuple(ArmModel(problem.params.with_rigidity_error(f), problem.modes, problem.formulation,
                                   nodes=problem.nodes, basis=problem.basis) for f in robust.get("rigidity_factors", ()))
    pr = RestToRest(model, o["angle"], o["duration"], torque_bound=o["torque_bound"], rate_bound=o["rate_bound"],
                    zero_end_torque=o["zero_end_torque"], objective=o["objective"], robust_models=robust_models,
                    robust_measure=robust.get("measure", "worst"), robust_weight=robust.get("weight", 1.0))
    if o["converged"]:
        res = solve_converged(pr, o["method"], residual_tol=o["residual_tol"], max_modes=o["max_modes"],
                              step=max(1, o["richer_modes"]), options=o["solver"], coast=o["coast"])
        model = ArmModel(problem.params, res.stats["mode_ladder"][-1][0]) if res.stats.get("mode_ladder") else model
    else:
        res = solve_refined(pr, o["method"], residual_tol=o["residual_tol"], max_intervals=o["max_intervals"],
                            progress=progress, options=o["solver"], coast=o["coast"], base=o["base"],
                            richer_modes=o["richer_modes"])
    summary = _ocp_summary(problem, model, res, o["duration"], out)
    if robust_models:
        summary["robust"] = [{"rigidity_factor": f, "residual_tip_amplitude_m": rv.residual_tip_amplitude}
                             for f, rv in zip(robust["rigidity_factors"], res.robust)]
    return summary


def run_minimum_time(problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Task ``minimum_time``: the shortest verified manoeuvre under the torque bound, beside the baselines.

    The paper's cycloid is compared at the duration where its peak equals the bound. Writes what
    :func:`run_rest_to_rest` writes.

    Parameters
    ----------
    problem : Problem
        A validated minimum_time problem.
    out : Path
        The (empty) directory to write into.
    progress : bool
        Unused: :func:`armocp.ocp.minimum_time` shows no progress bar (the argument of every :class:`Task`).

    Returns
    -------
    dict
        The summary (as :func:`run_rest_to_rest`'s, without robust models).
    """
    from .ocp import cycloid_duration, minimum_time

    o = problem.options
    model = problem.model()
    res = minimum_time(model, o["angle"], o["torque_bound"], rate_bound=o["rate_bound"], residual_tol=o["residual_tol"],
                       method=o["method"], smoothing=o.get("smoothing", (1e-6, 1e-5, 1e-4, 1e-3, 1e-2)), options=o["solver"],
                       coast=o["coast"], base=o.get("base", "auto"), richer_modes=o["richer_modes"])
    return _ocp_summary(problem, model, res, cycloid_duration(model, o["angle"], o["torque_bound"]), out)


def _ocp_summary(problem: Problem, model: ArmModel, res: Any, paper_duration: float, out: Path) -> dict[str, Any]:
    """The summary and files of an OCP task; the baselines are replayed as the verification replays the optimum."""
    from .inputs import cycloidal_torque
    from .report import manoeuvre_summary, replay
    from .shaping import shaped_torque

    o = problem.options
    v = res.verification
    summary = _header(problem, model)
    stats = {k: res.stats[k] for k in ("method", "ipopt_status", "iterations", "construction_time", "solve_time",
                                       "verification_time", "richer_verification_time", "nlp_cached",
                                       "n_variables", "n_constraints", "intervals", "degree", "scheme",
                                       "transcription_base", "base_in_nlp", "base_switch", "final_time", "peak_torque",
                                       "refinement", "smoothing", "shooting", "bisection", "mode_ladder")
             if k in res.stats}
    if v is None:            # no torque came out (e.g. bounds found infeasible before any simulation)
        summary["ocp"] = {"status": res.status, "message": res.message, "cost": res.cost,
                          "cost_unit": COST_UNIT[problem.task], "angle_rad": o["angle"], "torque_bound_Nm": o["torque_bound"],
                          "rate_bound_Nm_s": o["rate_bound"], "stats": stats, "verification": None, "richer": None,
                          "design_modes": list(model.modes), "residual_tol_m": o["residual_tol"]}
        summary["residual_definition"] = RESIDUAL_DEFINITION
        summary["comparison"] = {}
        return summary
    summary["ocp"] = {"status": res.status, "message": res.message, "cost": res.cost, "cost_unit": COST_UNIT[problem.task],
                      "angle_rad": o["angle"], "torque_bound_Nm": o["torque_bound"], "rate_bound_Nm_s": o["rate_bound"],
                      "stats": stats,
                      "verification": {"residual_tip_amplitude_m": v.residual_tip_amplitude,
                                       "residual_base_amplitude_m": v.residual_base_amplitude,
                                       "final_angle_error_rad": v.final_angle_error,
                                       "state_mismatch": v.state_mismatch, "state_mismatch_unit": STATE_MISMATCH_UNIT,
                                       "coast_s": v.coast}}
    rich = res.richer
    summary["ocp"]["design_modes"] = list(model.modes)
    summary["ocp"]["residual_tol_m"] = o["residual_tol"]
    summary["ocp"]["richer"] = None if rich is None else {
        "modes": list(res.richer_modes), "residual_tip_amplitude_m": rich.residual_tip_amplitude,
        "residual_base_amplitude_m": rich.residual_base_amplitude, "final_angle_error_rad": rich.final_angle_error,
        "mode_converged": res.mode_converged}
    summary["residual_definition"] = RESIDUAL_DEFINITION
    paper = cycloidal_torque(model, o["angle"], paper_duration)
    runs = {"optimal": (res.torque, res.final_time, v.trajectory, rich.trajectory if rich else None)}
    richer_model = None
    if rich is not None:
        from .ocp import richer_model as _richer
        richer_model = _richer(model, len(res.richer_modes) - model.n_modes)
    for name in o["compare"]:
        T = paper if name == "paper" else shaped_torque(model, paper, name)
        te = paper_duration if name == "paper" else T.duration
        runs[name] = (T, te, replay(model, T, te, coast=o["coast"]),
                      replay(richer_model, T, te, coast=o["coast"]) if richer_model is not None else None)
    comparison = {}
    for name in [*o["compare"], "optimal"]:
        _, te, traj, traj_rich = runs[name]
        m = manoeuvre_summary(traj, te)
        comparison[name] = {"manoeuvre_end_s": te, **{k: m[k] for k in (
            "residual_tip_amplitude_m", "peak_tip_deflection_m", "peak_torque_Nm", "torque_energy_N2m2s")}}
        if traj_rich is not None:
            comparison[name]["richer_residual_tip_amplitude_m"] = manoeuvre_summary(traj_rich, te)["residual_tip_amplitude_m"]
    summary["comparison"] = comparison
    summary["ocp"]["best"] = best_torque(comparison)
    _save_trajectory(problem, v.trajectory, out, f"{problem.name}: optimal torque, verified")
    names = list(comparison)
    if problem.outputs["csv"]:
        t = v.trajectory.t
        np.savetxt(out / "torque.csv", np.column_stack([t] + [runs[n][0](t) for n in names]), delimiter=",",
                   header=",".join(["t [s]"] + [f"{n} [N m]" for n in names]), comments="")
    if problem.outputs["plots"]:
        from .plotting import plot_trajectory
        plot_trajectory([runs[n][2] for n in names], out / "comparison.png",
                        title=f"{problem.name}: optimal and baseline torques", labels=names)
    return summary


def best_torque(comparison: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Which torque of an OCP task's comparison leaves the least residual, on each model, in words.

    Parameters
    ----------
    comparison : dict
        ``summary["comparison"]``: per torque name, its residuals on the design model
        (``residual_tip_amplitude_m``) and, when verified, on the richer model
        (``richer_residual_tip_amplitude_m``).

    Returns
    -------
    dict
        ``design`` and ``richer``: the name of the best torque on each model (``richer`` None
        without a richer verification); ``optimal_is_best``: on the richer model if there is one,
        else on the design model; ``verdict``: one sentence that says it plainly.
    """
    def best(key: str) -> str | None:
        rows = {n: c[key] for n, c in comparison.items() if key in c}
        return min(rows, key=rows.get) if rows else None

    design, richer = best("residual_tip_amplitude_m"), best("richer_residual_tip_amplitude_m")
    judged, key, where = (richer, "richer_residual_tip_amplitude_m", "the richer model") if richer else \
        (design, "residual_tip_amplitude_m", "the design model")
    opt = comparison["optimal"][key]
    if judged == "optimal":
        others = {n: c[key] for n, c in comparison.items() if n != "optimal"}
        if others and opt > 0:
            n, r = min(others.items(), key=lambda kv: kv[1])
            verdict = (f"on {where} the optimal torque leaves the least residual: {opt:.3g} m, {r / opt:.3g} times less "
                       f"than the next best ({n}, {r:.3g} m)")
        else:
            verdict = f"on {where} the optimal torque leaves {opt:.3g} m"
    else:
        verdict = (f"on {where} the {judged} torque leaves less residual ({comparison[judged][key]:.3g} m) than the "
                   f"optimal one ({opt:.3g} m): the optimal torque is not the best here (designed on fewer modes than "
                   "the arm needs, or its residual is at the verification's floor)")
    return {"design": design, "richer": richer, "optimal_is_best": judged == "optimal", "verdict": verdict}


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
        The summary: the frequencies at both ends of the speed range [rad/s] and the range of
        unstable speeds on the grid.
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
                           "unstable_speeds_rad_s": [float(unstable.min()), float(unstable.max())] if unstable.size else []}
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
        orbit was found), the unstable speeds and those without an orbit.
    """
    from tqdm.std import tqdm

    from .linear import floquet_sweep

    o = problem.options
    model = problem.model()
    speeds = np.asarray(o["speeds"], dtype=float)
    mult, growth = np.full(speeds.size, np.nan), np.full(speeds.size, np.nan)
    for i, w in enumerate(tqdm(speeds, desc="floquet", unit="speed", disable=not progress, leave=False)):
        fs = floquet_sweep(model, [float(w)], hub=o["hub"])      # nan where no periodic orbit is found
        mult[i], growth[i] = fs.max_multiplier[0], fs.growth[0]
    summary = _header(problem, model)
    summary["floquet"] = {"hub": o["hub"], "speeds_rad_s": speeds.tolist(), "max_multiplier": mult.tolist(),
                          "growth_rate_1_s": growth.tolist(),
                          "largest_growth_rate_1_s": float(np.nanmax(growth)) if np.isfinite(growth).any() else None,
                          "unstable_threshold_1_s": FLOQUET_UNSTABLE,
                          "unstable_speeds_rad_s": speeds[growth > FLOQUET_UNSTABLE].tolist(),
                          "no_orbit_speeds_rad_s": speeds[np.isnan(mult)].tolist()}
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
        The summary: one row per case (the parameter, the error, the outputs), the number of
        failed cases and of cases run now.

    Raises
    ------
    InvalidArgument
        ``out`` holds something other than this sweep.
    """
    from .sweep import SweepResult, sweep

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

    rows = [_sweep_row(i, o, case_dirs[i], failures.get(i, "")) for i in range(n)]
    table = SweepResult(parameters=("case", o["parameter"]), outputs=o["outputs"],
                        rows=tuple(tuple(_cell(r[k]) for k in ("case", o["parameter"], "error", *o["outputs"]))
                                   for r in rows), n_failed=sum(r["error"] != "" for r in rows))
    summary: dict[str, Any] = {
        "problem": problem.name, "description": problem.description, "source": problem.source, "task": "sweep",
        "base_task": o["base_task"], "parameter": o["parameter"], "n_cases": n, "n_failed": table.n_failed,
        "cases_run": len(todo), "wall_time_s": elapsed, "rows": rows}
    if any("residual" in path for path in o["outputs"]):
        summary["residual_definition"] = RESIDUAL_DEFINITION
    if problem.outputs["csv"]:
        table.to_csv(out / "sweep.csv")
    numeric = [p for p in o["outputs"] if all(isinstance(r[p], (int, float)) and not isinstance(r[p], bool) for r in rows)]
    if problem.outputs["plots"] and numeric and all(isinstance(v, (int, float)) for v in o["values"]):
        from .plotting import plot_sweep
        plot_sweep(o["values"], {p: [r[p] for r in rows] for p in numeric}, out / "sweep.png", parameter=o["parameter"],
                   title=problem.name)
    return summary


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
    _write_json(path, {"source": problem.source, "fingerprint": problem.options["fingerprint"], "state": state,
                       "n_cases": len(case_dirs), "n_done": len(case_dirs) - len(missing), "missing": missing,
                       "failed": {str(i): e for i, e in sorted(failures.items())}, "stopped_by": stopped_by})


def _dig(summary: Any, path: str) -> Any:
    value = summary
    for part in path.split("."):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return value


def _sweep_row(i: int, o: dict[str, Any], case_dir: Path, error: str) -> dict[str, Any]:
    """Case i's row: its parameter value, error and outputs (read from its summary.json; nan where missing)."""
    row: dict[str, Any] = {"case": i, o["parameter"]: o["values"][i], "error": error,
                           **dict.fromkeys(o["outputs"], math.nan)}
    if error:
        return row
    summary = json.loads((case_dir / "summary.json").read_text(encoding="utf-8"))
    picked = {}
    for path in o["outputs"]:
        try:
            value = _dig(summary, path)
        except (KeyError, IndexError, TypeError, ValueError):
            return {**row, "error": f"KeyError: {path!r} is not in the summary of a {o['base_task']} case"}
        if isinstance(value, (list, dict)):
            return {**row, "error": f"TypeError: {path!r} is a {type(value).__name__} in the summary of a "
                                    f"{o['base_task']} case; name one element, e.g. '{path}.0'"}
        picked[path] = math.nan if value is None else value          # JSON null: a non-finite number
    return {**row, **picked}


def _cell(value: Any) -> float | int | str | bool:
    """A table cell: a scalar as it is, anything else (a list of modes) as its repr."""
    return value if isinstance(value, (float, int, str, bool)) else repr(value)
