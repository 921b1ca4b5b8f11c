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
from .closed_loop import save_runs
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
    save_runs(problem, [ff_run, run], out, stem="mpc", title="model predictive control on the true plant")
    return summary
