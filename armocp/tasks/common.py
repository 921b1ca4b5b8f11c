"""What every task's summary and output share: the summary's header, the trajectory files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..model import ArmModel
from ..parameters import UNITS as PARAMETER_UNITS
from ..problems import PARAMETER_FIELDS, Problem
from ..trajectory import Trajectory

__all__: list[str] = []


def header(problem: Problem, model: ArmModel) -> dict[str, Any]:
    return {
        "problem": problem.name, "description": problem.description, "source": problem.source,
        "task": problem.task, "modes": list(problem.modes), "formulation": problem.formulation,
        "basis": model.basis,
        "parameters": {k: getattr(problem.params, k) for k in PARAMETER_FIELDS},
        "parameter_units": dict(PARAMETER_UNITS),
        "linear_clamped_frequencies_rad_s": [float(w) for w in model.natural_frequencies],
    }


def save_trajectory(problem: Problem, traj: Trajectory, out: Path, title: str) -> None:
    if problem.outputs["csv"]:
        traj.save(out / "trajectory.csv")
    if problem.outputs["npz"]:
        traj.save(out / "trajectory.npz")
    if problem.outputs["plots"]:
        from ..plotting import plot_trajectory
        plot_trajectory(traj, out / "trajectory.png", title=title)
