"""Task ``simulate``: integrate the model under the problem's torque."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ..problems import Problem
from ..signals import RESIDUAL_DEFINITION
from .common import header as _header
from .common import save_trajectory as _save_trajectory

__all__ = ["run_simulate"]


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
    from ..report import manoeuvre_summary
    from ..simulation import simulate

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
