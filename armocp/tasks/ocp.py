"""Tasks ``rest_to_rest`` and ``minimum_time``: the optimal torque, verified, beside the baselines."""

from __future__ import annotations

import contextlib
import functools
import multiprocessing
import os
import signal
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import numpy as np

from ..model import ArmModel
from ..problems import Problem
from ..signals import RESIDUAL_DEFINITION
from .common import Drawing
from .common import drawing as _drawing
from .common import header as _header
from .common import save_trajectory as _save_trajectory

__all__ = ["COST_UNIT", "STATE_MISMATCH_UNIT", "run_rest_to_rest", "run_minimum_time", "best_torque", "replay_route"]

#: units of the dimensionless or composite figures of an OCP summary
COST_UNIT = {"rest_to_rest": "s (time integral of the weighted, dimensionless torque ratios (T^(k) / T^(k)_n)^2; "
                             "see armocp.ocp.OcpResult)",
             "minimum_time": "t_f / t_guess (dimensionless) + smoothing weight x time integral of (T'' / T''_n)^2 [s]"}
STATE_MISMATCH_UNIT = ("1 (dimensionless: largest |x_collocation - x_simulated| at the mesh points, each state scaled "
                       "by its largest magnitude)")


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
    from ..ocp import Collocation, RestToRest, solve_converged, solve_refined, solve_rest_to_rest
    from ..ocp.drivers import first_mesh

    o = problem.options
    model = problem.model()
    robust = o.get("robust", {})
    variants = robust.get("variants", ())
    robust_models = tuple(ArmModel(params, problem.modes, problem.formulation, nodes=problem.nodes, basis=problem.basis)
                          for _, _, params in variants)
    pr = RestToRest(model, o["angle"], o["duration"], torque_bound=o["torque_bound"], rate_bound=o["rate_bound"],
                    zero_end_torque=o["zero_end_torque"], objective=o["objective"], robust_models=robust_models,
                    robust_measure=robust.get("measure", "worst"), robust_weight=robust.get("weight", 1.0),
                    constraints=o.get("constraints", {}), robust_ranges=robust.get("ranges", {}),
                    range_tolerance=robust.get("range_tolerance", 1e-6),
                    **({"robust_target": robust["target"]} if "target" in robust else {}), **o.get("boundary", {}))
    if o["converged"]:        # the design model is the ladder's last: the baselines are replayed after the solve
        res = solve_converged(pr, o["method"], residual_tol=o["residual_tol"], max_modes=o["max_modes"],
                              step=max(1, o["richer_modes"]), options=o["solver"], coast=o["coast"])
        model = ArmModel(problem.params, res.stats["mode_ladder"][-1][0]) if res.stats.get("mode_ladder") else model
        baselines = _Baselines(problem, model, o["duration"], len(res.richer_modes) - model.n_modes if res.richer else 0)
        with baselines.replaying(), _drawing(problem.outputs["plots"]) as draw:
            _write_files(problem, res, baselines, out, draw)
            summary = _ocp_summary(problem, model, res, baselines)
    else:
        if isinstance(o["method"], Collocation):     # a mesh it refuses is refused before the baselines start
            first_mesh(pr, o["max_intervals"])
        baselines = _Baselines(problem, model, o["duration"], o["richer_modes"])
        with baselines.replaying(), _drawing(problem.outputs["plots"]) as draw:       # beside the solve
            if pr.robust_ranges:            # a range design: its exchange loop, then checked over the range
                res = solve_rest_to_rest(pr, o["method"], options=o["solver"], coast=o["coast"],
                                         richer_modes=o["richer_modes"], range_points=robust.get("range_points"))
            else:
                res = solve_refined(pr, o["method"], residual_tol=o["residual_tol"], max_intervals=o["max_intervals"],
                                    progress=progress, options=o["solver"], coast=o["coast"], base=o["base"],
                                    richer_modes=o["richer_modes"])
            _write_files(problem, res, baselines, out, draw)
            summary = _ocp_summary(problem, model, res, baselines)
    if robust_models:
        summary["robust"] = [{key: value, "residual_tip_amplitude_m": rv.residual_tip_amplitude}
                             for (key, value, _), rv in zip(variants, res.robust)]
    if pr.robust_ranges:
        summary["range_check"] = _range_check_summary(pr, res.range_check)
        if res.range_check is not None and problem.outputs["plots"]:
            from ..plotting import plot_range_check
            design = f"design model, modes {list(model.modes)}"
            plot_range_check(res.range_check, out / "robust_range.png",
                             labels=(design, f"richer model, modes {list(res.richer_modes)}"))
    return summary


def _range_check_summary(problem: Any, check: Any) -> dict[str, Any]:
    """summary.json's ``range_check`` of a range design: the ranges, the grid, the residuals on it and the worst.

    Parameters
    ----------
    problem : RestToRest
        The problem, with ``robust_ranges``.
    check : RangeCheck or None
        ``OcpResult.range_check`` (None: no torque came out to check).

    Returns
    -------
    dict
        ``ranges`` (parameter -> [lo, hi]), ``tolerance_m`` and, when checked, ``parameters``, ``points``
        (n_points rows of one value per parameter), ``residual_m`` and ``residual_richer_m`` (per point, on the
        design and on the richer model; None where not checked), ``design_points``, ``worst_m``, ``worst_point``,
        ``worst_design_m``, ``worst_richer_m``, ``met`` (worst_m <= tolerance_m) and ``met_design``.
    """
    out: dict[str, Any] = {"ranges": {k: list(v) for k, v in problem.robust_ranges.items()},
                           "tolerance_m": problem.range_tolerance}
    if check is None:
        return {**out, "checked": False}
    return {**out, "checked": True, "parameters": list(check.parameters), "points": check.points,
            "residual_m": check.residual, "residual_richer_m": check.residual_richer,
            "design_points": check.design_points, "worst_m": check.worst, "worst_point": check.worst_point,
            "worst_design_m": check.worst_design, "worst_richer_m": check.worst_richer, "met": check.met,
            "met_design": check.met_design, "tolerance_m": check.tolerance}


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
    from ..ocp import cycloid_duration, minimum_time

    o = problem.options
    model = problem.model()
    baselines = _Baselines(problem, model, cycloid_duration(model, o["angle"], o["torque_bound"]), o["richer_modes"])
    with baselines.replaying(), _drawing(problem.outputs["plots"]) as draw:       # beside the solve
        res = minimum_time(model, o["angle"], o["torque_bound"], rate_bound=o["rate_bound"],
                           residual_tol=o["residual_tol"], method=o["method"],
                           smoothing=o.get("smoothing", (1e-6, 1e-5, 1e-4, 1e-3, 1e-2)), options=o["solver"],
                           coast=o["coast"], base=o.get("base", "auto"), richer_modes=o["richer_modes"])
        _write_files(problem, res, baselines, out, draw)
        return _ocp_summary(problem, model, res, baselines)


class _Baselines:
    """The baseline torques of an OCP task (``[ocp] compare``: the paper's cycloid, input shapers), replayed as the
    verification replays the optimum (:func:`armocp.ocp.verification.replay_coasting`: the coast by the linearised
    arm), on the design model and on ``richer`` more modes (0: none).

    Inside :meth:`replaying` the replays run in the background, beside whatever the task does meanwhile (the solve):
    in a child process where :func:`replay_route` says so, else in this process's threads; either way a thread per
    core (at most one per replay; CasADi lets go of Python's lock while it integrates), and a thread that waits for
    replays (:meth:`runs`) runs those not started itself instead of waiting idle. The same trajectories, bit for
    bit, on either route and as replays one after another, the design model's first. A simulation captures only
    its own thread's stderr, so what the solve prints meanwhile (``--verbose``, a progress bar) stays on the
    terminal. A task whose OCP left no torque uses none of them: the replays not started are dropped and a shaping
    error is not raised.
    """

    def __init__(self, problem: Problem, model: ArmModel, paper_duration: float, richer: int) -> None:
        self._problem, self._model, self._paper_duration, self.richer = problem, model, paper_duration, richer
        self._torques: dict[str, tuple[Any, float]] = {}
        self._replays: _Replays | _ProcessReplays | None = None
        self._error: Exception | None = None

    @contextlib.contextmanager
    def replaying(self) -> Iterator[None]:
        """Shape the baselines and replay them in the background while the block runs; at its end, the replays not
        started are dropped and the running ones waited for (nothing of the task runs on after it)."""
        try:
            self._start()
            yield
        finally:
            if self._replays is not None:
                self._replays.close()

    def _start(self) -> None:
        from .._compiled import library
        from ..inputs import cycloidal_torque
        from ..ocp import richer_model
        from ..ocp.verification import replay_coasting
        from ..shaping import shaped_torque

        o, model = self._problem.options, self._model
        try:
            paper = cycloidal_torque(model, o["angle"], self._paper_duration)
            for name in o["compare"]:
                T = paper if name == "paper" else shaped_torque(model, paper, name)
                self._torques[name] = (T, self._paper_duration if name == "paper" else T.duration)
            models = [model] + ([richer_model(model, self.richer)] if self.richer else [])
        except Exception as err:          # raised where a baseline is asked for (not if the OCP left no torque)
            self._error = err
            return
        cases = [(m, T, te) for m in models for T, te in self._torques.values()]
        if cases:
            calls = [functools.partial(replay_coasting, m, T, te, coast=o["coast"]) for m, T, te in cases]
            if replay_route() == "process":
                for m in models:          # the libraries the replays share with this process's runs, loaded here
                    library(m.energy, jacobian=False)   # first (one that does not load is reported once, not twice)
                self._replays: _Replays | _ProcessReplays = _ProcessReplays(calls, _workers(len(cases)))
            else:
                self._replays = _Replays(calls, _workers(len(cases)))

    @property
    def torques(self) -> dict[str, tuple[Any, float]]:
        """name -> (torque, end of the manoeuvre [s]), in the order of ``[ocp] compare``."""
        if self._error is not None:
            raise self._error
        return self._torques

    def runs(self, *, with_richer: bool) -> dict[str, tuple[Any, float, Any, Any]]:
        """name -> (torque, end of the manoeuvre [s], trajectory on the design model, on the richer model or None);
        waits for the replays it returns, running those not started itself (a failed one raises its error, the
        first in order)."""
        torques = self.torques
        n = len(torques)
        trajs = self._replays.results(2 * n if with_richer and self.richer else n) if self._replays is not None else []
        return {name: (T, te, trajs[k], trajs[n + k] if with_richer and self.richer else None)
                for k, (name, (T, te)) in enumerate(torques.items())}


def replay_route() -> str:
    """Where the baselines' replays run: ``"process"`` (a child forked from this process, which sends back each
    trajectory's arrays) or ``"threads"`` (background threads of this process).

    A process where forking is safe and is the platform's default way to start one (``multiprocessing``'s start
    method is ``"fork"``) and the process has one thread only (forking a threaded process may copy a lock another
    thread holds); threads otherwise, e.g. where processes are spawned (macOS, Windows), inside a sweep's threads
    or with a progress bar running. Both give the same trajectories, bit for bit. The process route takes the
    replays' Python work (building integrators, outputs, the coast) off this process's interpreter lock, so that
    the solve and the plots beside them are not kept waiting for it.

    Returns
    -------
    str
        ``"process"`` or ``"threads"``.
    """
    method = multiprocessing.get_start_method(allow_none=True) or multiprocessing.get_all_start_methods()[0]
    return "process" if method == "fork" and _threads() == 1 else "threads"


def _threads() -> int:
    """The threads of this process: the operating system's count where it says (Linux: C libraries' threads,
    such as a BLAS pool, included), else Python's."""
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return threading.active_count()


def _workers(cases: int) -> int:
    """Background threads for ``cases`` replays: one per core, at most one per replay.

    Not one core fewer for the solve: on a machine that other work loads too, the process's share of the cores
    goes with its threads, and the main job took as long either way (measured on 2 cores with one of them busy
    elsewhere).
    """
    return max(1, min(os.cpu_count() or 1, cases))


class _Replays:
    """Calls run in order, in ``workers`` background threads and in the threads that wait for them (:meth:`results`).

    Each call is claimed once, in the order given, by whichever thread is free first: a background thread, or one
    that asks for results not yet there and runs the calls among them not started instead of waiting idle.
    """

    def __init__(self, calls: list[Callable[[], Any]], workers: int) -> None:
        self._calls = calls
        self._futures: list[Future[Any]] = [Future() for _ in calls]
        self._next = 0
        self._lock = threading.Lock()
        self._threads = [threading.Thread(target=self._work, name=f"armocp-baselines_{k}")
                         for k in range(workers)]
        for thread in self._threads:
            thread.start()

    def _claim(self, last: int) -> int | None:
        """The next call not started, if it is at most ``last``; claimed by the caller."""
        with self._lock:
            if self._next > last:
                return None
            self._next += 1
            return self._next - 1

    def _run(self, k: int) -> None:
        future = self._futures[k]
        future.set_running_or_notify_cancel()
        try:
            future.set_result(self._calls[k]())
        except BaseException as err:          # raised by results() in the thread that asks for it
            future.set_exception(err)

    def _work(self) -> None:
        while (k := self._claim(len(self._calls) - 1)) is not None:
            self._run(k)

    def results(self, n: int) -> list[Any]:
        """The first ``n`` calls' return values; runs those not started meanwhile, one at a time, as the background
        threads do (the first failed call, in order, raises its error)."""
        while (k := self._claim(n - 1)) is not None:
            self._run(k)
        return [future.result() for future in self._futures[:n]]

    def close(self) -> None:
        """Drop the calls not started; wait for the running ones."""
        with self._lock:
            dropped, self._next = range(self._next, len(self._calls)), len(self._calls)
        for k in dropped:
            self._futures[k].cancel()
        for thread in self._threads:
            thread.join()


class _ProcessReplays:
    """:class:`_Replays` in a child process forked now: the child runs the calls in order (in ``workers`` threads of
    its own, as :class:`_Replays` does) and sends back each return value as it is there, in order; :meth:`results`
    receives them. A call that fails in the child is run again here, where it raises its own error (the same
    inputs, the same failure). :meth:`close` stops the child if replays are left that were not asked for.

    The child's libraries (:mod:`armocp._compiled`) are loaded from the cache as this process would load them; what it
    leaves to compile at its exit it compiles then (:func:`armocp._compiled.forked`).
    """

    def __init__(self, calls: list[Callable[[], Any]], workers: int) -> None:
        self._calls = calls
        self._values: list[Any] = []
        self._failed: int | None = None
        receive, send = multiprocessing.Pipe(duplex=False)
        self._child = multiprocessing.get_context("fork").Process(target=_serve, args=(calls, workers, send),
                                                                  name="armocp-baselines", daemon=True)
        self._child.start()
        send.close()
        self._receive = receive

    def results(self, n: int) -> list[Any]:
        """The first ``n`` calls' return values, received from the child (the first failed call raises its error)."""
        while len(self._values) < n and self._failed is None:
            try:
                ok, value = self._receive.recv()
            except EOFError:            # the child died (killed): what it did not send is run here
                ok, value = False, None
            if ok:
                self._values.append(value)
            else:
                self._failed = len(self._values)
        while len(self._values) < n:    # from the failed call on, here: it raises its error (or, if not, goes on)
            self._values.append(self._calls[len(self._values)]())
        return self._values[:n]

    def close(self) -> None:
        """Stop the child if replays are left that nobody asked for; wait for it (once it has sent everything it
        leaves by itself: its exit may start compiles)."""
        if len(self._values) < len(self._calls) and self._failed is None and self._child.is_alive():
            self._child.terminate()
        self._child.join()
        self._receive.close()


def _serve(calls: list[Callable[[], Any]], workers: int, send: Any) -> None:
    """The child of :class:`_ProcessReplays`: each call's value sent as it is there, in order; (False, None) for the
    first that fails, and nothing after it. Ctrl-C is the parent's to handle (it stops the child)."""
    from .._compiled import forked

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    forked()
    replays = _Replays(calls, workers)
    try:
        for k in range(len(calls)):
            try:
                value = replays.results(k + 1)[k]
            except Exception:
                send.send((False, None))
                break
            send.send((True, value))
    finally:
        send.close()
        replays.close()


def _write_files(problem: Problem, res: Any, baselines: _Baselines, out: Path, draw: Drawing | None) -> None:
    """The files of an OCP task (none when no torque came out): the optimum's verified trajectory, ``torque.csv``
    (every torque on one grid) and ``comparison.png`` (every torque on the design model); the plots by ``draw``
    (beside what the task does next; ``comparison.png`` once the baselines' replays on the design model are done)."""
    v = res.verification
    if v is None:
        return
    _save_trajectory(problem, v.trajectory, out, f"{problem.name}: optimal torque, verified", draw=draw)
    torques = {**baselines.torques, "optimal": (res.torque, res.final_time)}
    names = list(torques)
    if problem.outputs["csv"]:
        t = v.trajectory.t
        np.savetxt(out / "torque.csv", np.column_stack([t] + [torques[n][0](t) for n in names]), delimiter=",",
                   header=",".join(["t [s]"] + [f"{n} [N m]" for n in names]), comments="")
    if problem.outputs["plots"]:
        def comparison() -> None:
            from ..plotting import write_trajectory_plot

            runs = {**baselines.runs(with_richer=False), "optimal": (res.torque, res.final_time, v.trajectory, None)}
            write_trajectory_plot([runs[n][2] for n in names], out / "comparison.png",
                            title=f"{problem.name}: optimal and baseline torques", labels=names)
        if draw is not None:
            draw.submit(comparison)
        else:
            comparison()


def _ocp_summary(problem: Problem, model: ArmModel, res: Any, baselines: _Baselines) -> dict[str, Any]:
    """The summary of an OCP task: the optimum, its verifications, and the baselines beside it."""
    from ..report import manoeuvre_summary

    o = problem.options
    v = res.verification
    summary = _header(problem, model)
    stats = {k: res.stats[k] for k in ("method", "ipopt_status", "iterations", "construction_time", "solve_time",
                                       "verification_time", "richer_verification_time", "nlp_cached",
                                       "n_variables", "n_constraints", "intervals", "degree", "scheme",
                                       "transcription_base", "base_in_nlp", "base_switch", "final_time", "peak_torque",
                                       "refinement", "smoothing", "shooting", "bisection", "mode_ladder", "tightened",
                                       "range_rounds", "range_time")
             if k in res.stats}
    if v is None:            # no torque came out (e.g. bounds found infeasible before any simulation)
        summary["ocp"] = {"status": res.status, "message": res.message, "cost": res.cost,
                          "cost_unit": COST_UNIT[problem.task], "angle_rad": o["angle"], "torque_bound_Nm": o["torque_bound"],
                          "rate_bound_Nm_s": o["rate_bound"], "stats": stats, "verification": None, "richer": None,
                          "design_modes": list(model.modes), "residual_tol_m": o["residual_tol"]}
        summary["ocp"].update(_constraints_and_ends(problem, model, res))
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
    summary["ocp"].update(_constraints_and_ends(problem, model, res))
    summary["ocp"]["richer"] = None if rich is None else {
        "modes": list(res.richer_modes), "residual_tip_amplitude_m": rich.residual_tip_amplitude,
        "residual_base_amplitude_m": rich.residual_base_amplitude, "final_angle_error_rad": rich.final_angle_error,
        "mode_converged": res.mode_converged}
    summary["residual_definition"] = RESIDUAL_DEFINITION
    if rich is not None and len(res.richer_modes) - model.n_modes != baselines.richer:
        raise AssertionError(f"the baselines were replayed on {baselines.richer} more modes, the optimum verified on "
                             f"{len(res.richer_modes) - model.n_modes}")        # a bug, not bad input
    runs = {"optimal": (res.torque, res.final_time, v.trajectory, rich.trajectory if rich else None),
            **baselines.runs(with_richer=rich is not None)}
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


def _constraints_and_ends(problem: Problem, model: ArmModel, res: Any) -> dict[str, Any]:
    """The summary's ``constraints`` (each path constraint's bounds [its unit] and its verified extremes on the design
    and the richer model, from ``Verification.constraints``) and, for a manoeuvre that does not go from rest to
    rest, ``start`` and ``end`` (the states by name, the torque's start)."""
    o = problem.options
    v, rich = res.verification, res.richer

    def checked(c: Any) -> dict[str, Any]:
        return {"largest": c.largest, "t_largest_s": c.t_largest, "smallest": c.smallest, "t_smallest_s": c.t_smallest,
                "extreme": c.extreme, "t_extreme_s": c.t_extreme, "violation": c.violation,
                "t_violation_s": c.t_violation, "satisfied": c.satisfied}

    from ..ocp.constraints import OUTPUTS
    rows = []
    for k, (name, (lo, hi)) in enumerate(o.get("constraints", {}).items()):
        design = v.constraints[k] if v is not None and k < len(v.constraints) else None
        richer = rich.constraints[k] if rich is not None and k < len(rich.constraints) else None
        rows.append({"name": name, "unit": OUTPUTS[name], "lower": lo, "upper": hi,
                     "design": None if design is None else checked(design),
                     "richer": None if richer is None else checked(richer)})
    out: dict[str, Any] = {"constraints": rows}
    b = o.get("boundary", {})
    if b:
        names = model.state_names
        x0 = b.get("initial_state")
        T0, dT0 = b.get("initial_torque", (0.0, 0.0))
        out["start"] = {"state": None if x0 is None else dict(zip(names, x0)), "torque_Nm": T0, "torque_rate_Nm_s": dT0,
                        "simulated": o.get("start")}
        xf = b.get("final_state")
        out["end"] = {"state": None if xf is None else dict(zip(names, xf))}
    return out
