"""Tasks ``campbell`` (natural frequencies against hub speed) and ``floquet`` (stability of steady rotation)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..problems import Problem
from .common import header as _header

__all__ = ["FLOQUET_UNSTABLE", "run_campbell", "run_floquet"]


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
    from ..linear import campbell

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
    from ..linear import floquet_sweep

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
        from ..plotting import plot_growth_rates
        plot_growth_rates(speeds, growth, out / "floquet.png", title=f"{problem.name}: Floquet")
    return summary
