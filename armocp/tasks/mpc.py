"""Task ``mpc``: the optimal torque as feedforward, a predictive controller around it, run on a true plant beside
the feedforward alone; the table it reads is :mod:`armocp.problems.mpc`'s."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..model import ArmModel
from ..problems import Problem
from .common import header as _header

__all__ = ["run_mpc"]


def run_mpc(problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Task ``mpc``: design the feedforward and the predictive controller, run both on the plant.

    Writes ``mpc.csv`` and ``mpc.npz`` (each configuration's torque, tip deflection and hub angle at the sample
    times) and ``mpc.png``.

    Parameters
    ----------
    problem : Problem
        A validated mpc problem.
    out : Path
        The (empty) directory to write into.
    progress : bool
        Unused (the argument of every task).

    Returns
    -------
    dict
        The summary: the OCP's status and residual, the plant, the rows (feedforward alone, feedforward + MPC) of
        :class:`~armocp.closed_loop.ClosedLoopMetrics`, the improvement, each bound's largest value on the plant
        (``plant_peaks``) and the controller's statistics (per-step solve time, QP iterations, failures).
    """
    from ..closed_loop import RESIDUAL_AFTER_DEFINITION, closed_loop_metrics, simulate_closed_loop
    from ..closed_loop.mpc import design_mpc
    from ..ocp import RestToRest, solve_rest_to_rest

    o, c = problem.options, problem.options["mpc"]
    model = problem.model()
    ctrl = design_mpc(model, **c["controller"])      # first: a sensor set that cannot work fails before the OCP
    pr = RestToRest(model, o["angle"], o["duration"], torque_bound=o["torque_bound"], rate_bound=o["rate_bound"],
                    zero_end_torque=o["zero_end_torque"], objective=o["objective"])
    res = solve_rest_to_rest(pr, o["method"], options=o["solver"], coast=o["coast"], base=o["base"],
                             richer_modes=o["richer_modes"])
    summary = _header(problem, model)
    summary["ocp"] = {"status": res.status, "message": res.message,
                      "residual_tip_amplitude_m": res.verification.residual_tip_amplitude if res.verification else None}
    summary["residual_definition"] = RESIDUAL_AFTER_DEFINITION
    if res.verification is None:
        summary["mpc"] = {"status": "not_run", "message": f"no feedforward torque: {res.message}"}
        return summary
    plant = ArmModel(c["plant"]["params"], c["plant"]["modes"])
    t_final = o["duration"] + c["delay"] + c["window"]
    Ts = c["sample_time"]
    ff_run = simulate_closed_loop(plant, res.torque, t_final, sample_time=Ts, torque_bound=c["torque_bound"],
                                  noise=False)
    run = simulate_closed_loop(plant, res.torque, t_final, controller=ctrl, torque_bound=c["torque_bound"],
                               noise=c["noise"], seed=c["seed"])
    rows = [closed_loop_metrics(r, o["duration"], o["angle"], delay=c["delay"], window=c["window"])
            for r in (ff_run, run) if r.success]
    speed = plant.state_names.index("theta_dot")
    stats = run.stats["controller"]
    pp = c["plant"]["params"]
    summary["mpc"] = {
        "status": "done" if run.success else run.status, "message": run.message,
        "sample_time_s": Ts, "sensors": list(ctrl.sensors), "noise_std": dict(zip(ctrl.sensors, ctrl.noise_std)),
        "noise": c["noise"], "seed": c["seed"], "solver": ctrl.solver, "blocks": list(ctrl.blocks),
        "horizon_s": sum(ctrl.blocks) * Ts, "bounds": {k: v if math.isfinite(v) else None for k, v in ctrl.bounds.items()},
        "plant": {"modes": list(plant.modes), "rigidity_factor": c["plant"]["rigidity_factor"],
                  "base_stiffness_factor": c["plant"]["base_stiffness_factor"], "tip_mass_kg": pp.tip_mass,
                  "tip_inertia_kg_m2": pp.tip_inertia, "damping_ratio": pp.damping_ratio},
        "rows": [dataclasses.asdict(r) for r in rows],
        "improvement": (rows[0].residual_tip / rows[1].residual_tip if len(rows) == 2 and rows[1].residual_tip > 0
                        else None),
        "residual_tip_m": {r.configuration: r.residual_tip for r in rows},
        "plant_peaks": {"torque_Nm": float(np.abs(run.torque).max()),
                        "torque_rate_Nm_s": float(np.abs(np.diff(run.torque)).max() / Ts) if run.t.size > 1 else 0.0,
                        "tip_m": float(np.abs(run.tip_deflection).max()),
                        "hub_speed_rad_s": float(np.abs(run.x[speed]).max())},
        "controller": stats,
    }
    _save(problem, [ff_run, run], out)
    return summary


def _save(problem: Problem, runs: list[Any], out: Path) -> None:
    """mpc.csv / .npz (one time grid: the sample times) and mpc.png."""
    n = min(r.t.size for r in runs)
    cols = {"t_s": runs[0].t[:n]}
    for r in runs:
        cols[f"{r.configuration}_torque_Nm"] = r.torque[:n]
        cols[f"{r.configuration}_tip_m"] = r.tip_deflection[:n]
        cols[f"{r.configuration}_hub_angle_rad"] = r.hub_angle[:n]
    if problem.outputs["csv"]:
        np.savetxt(out / "mpc.csv", np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols),
                   comments="", fmt="%.10g")
    if problem.outputs["npz"]:
        np.savez(out / "mpc.npz", **cols)
    if problem.outputs["plots"]:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(2, 1, figsize=(8.5, 6.0), sharex=True, constrained_layout=True)
        for r in runs:
            axes[0].semilogy(r.t[:n], np.maximum(np.abs(r.tip_deflection[:n]), 1e-12), lw=0.8, label=r.configuration)
            axes[1].plot(r.t[:n], r.torque[:n], lw=0.8, label=r.configuration)
        axes[0].set(ylabel="|tip deflection| [m]", title=f"{problem.name}: model predictive control on the true plant")
        axes[1].set(xlabel="time t [s]", ylabel="motor torque [N m]")
        for ax in axes:
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=8)
        fig.savefig(out / "mpc.png", dpi=110)
        plt.close(fig)
