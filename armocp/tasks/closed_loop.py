"""Task ``closed_loop``: the optimal torque as feedforward, an LQR/Kalman loop and the collocated loop around it, run
on a true plant beside the feedforward alone and a PD hub loop (and, with ``replan_at``, the adaptive loop); the table
it reads is :mod:`armocp.problems.closed_loop`'s."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..model import ArmModel
from ..problems import Problem
from .common import header as _header

__all__ = ["run_closed_loop"]


def run_closed_loop(problem: Problem, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Task ``closed_loop``: design the feedforward and the loops, run the four configurations on the plant.

    Writes ``closed_loop.csv`` and ``.npz`` (every configuration's torque, tip deflection and hub angle
    at the sample times) and ``closed_loop.png``.

    Parameters
    ----------
    problem : Problem
        A validated closed_loop problem.
    out : Path
        The (empty) directory to write into.
    progress : bool
        Unused (the loop has no progress bar; the argument of every task).

    Returns
    -------
    dict
        The summary: the OCP's status and residuals, the controller's and the loop's status, margins
        and poles, the same loop's stability on :func:`~armocp.closed_loop.spillover_plant` (the plant with
        every mode the sampled loop can move: ``loop_spillover_plant``), the plant, the four rows of
        :class:`~armocp.closed_loop.ClosedLoopComparison` and the improvement of feedforward + LQR/Kalman over
        feedforward alone (``improvement``), the collocated loop's gains, its first-mode damping, its stability on the
        plant and on the spillover plant and its improvement (under ``collocated``), and each row's residual and peak
        torque by configuration (``residual_tip_m``, ``peak_torque_Nm``).
    """
    from ..closed_loop import (
        DAMPING_FIRST,
        RESIDUAL_AFTER_DEFINITION,
        SECOND_PHASE_LIGHT,
        SENSORS,
        SETTLING_DEFINITION,
        closed_loop_metrics,
        collocated_controller,
        compare_closed_loop,
        design_tracking_controller,
        loop_analysis,
        simulate_adaptive_loop,
        spillover_plant,
        torque_pulse,
    )
    from ..ocp import RestToRest, solve_rest_to_rest

    o, c = problem.options, problem.options["closed_loop"]
    model = problem.model()
    pr = RestToRest(model, o["angle"], o["duration"], torque_bound=o["torque_bound"], rate_bound=o["rate_bound"],
                    zero_end_torque=o["zero_end_torque"], objective=o["objective"])
    # the controller first: a sensor set that cannot work fails here, before the OCP's solve
    weights = dict(DAMPING_FIRST) if c["weights"] == "damping_first" else {}
    ctrl = design_tracking_controller(model, sample_time=c["sample_time"], sensors=c["sensors"],
                                      noise_std=c["noise_std"] or None, **weights)
    res = solve_rest_to_rest(pr, o["method"], options=o["solver"], coast=o["coast"], base=o["base"],
                             richer_modes=o["richer_modes"])
    summary = _header(problem, model)
    summary["ocp"] = {"status": res.status, "message": res.message,
                      "residual_tip_amplitude_m": res.verification.residual_tip_amplitude if res.verification else None,
                      "richer_residual_tip_amplitude_m": res.richer.residual_tip_amplitude if res.richer else None}
    if res.verification is None:
        summary["closed_loop"] = {"status": "not_run", "message": f"no feedforward torque: {res.message}"}
        return summary
    plant = ArmModel(c["plant"]["params"], c["plant"]["modes"])
    analysis = loop_analysis(ctrl, plant)
    # the same loop on the plant with every mode it can move: a truncated plant can hide a growing one
    richer = spillover_plant(plant, c["sample_time"])
    spill = analysis if richer.modes == plant.modes else loop_analysis(ctrl, richer)
    d = c["disturbance"]
    dist = torque_pulse(d["amplitude"], d["start"], d["duration"]) if d else None
    # the collocated row: the design model's collocated loop at the controller's sample time and sensor noise
    sigma = {k: c["noise_std"].get(k, SENSORS[k][1]) for k in ("hub_angle", "root_moment")}
    col = collocated_controller(model, sample_time=c["sample_time"], noise_std=sigma, **c["collocated"])
    col_plant = col.analysis(plant)
    col_spill = col_plant if richer.modes == plant.modes else col.analysis(richer)
    # the PD row: the design model's PD loop at the controller's sample time and encoder noise
    cmp = compare_closed_loop(ctrl, plant, res.torque, o["duration"], o["angle"], torque_bound=c["torque_bound"],
                              disturbance=dist, noise=c["noise"], seed=c["seed"], delay=c["delay"], window=c["window"],
                              collocated=col)
    pp = c["plant"]["params"]
    summary["closed_loop"] = {
        "status": "done", "controller_status": ctrl.status, "controller_message": ctrl.message,
        "sample_time_s": c["sample_time"], "sensors": list(c["sensors"]),
        "noise_std": {k: c["noise_std"].get(k, SENSORS[k][1]) for k in c["sensors"]},        # what the loop used
        "noise_std_units": {k: SENSORS[k][0] for k in c["sensors"]},
        "weights": c["weights"], "torque_bound_Nm": c["torque_bound"], "noise": c["noise"], "seed": c["seed"],
        "disturbance": d,
        "plant": {"modes": list(plant.modes), "rigidity_factor": c["plant"]["rigidity_factor"],
                  "base_stiffness_factor": c["plant"]["base_stiffness_factor"], "tip_mass_kg": pp.tip_mass,
                  "tip_inertia_kg_m2": pp.tip_inertia, "S1": pp.S1, "S2": pp.S2, "damping_ratio": pp.damping_ratio},
        "loop": {"stable": analysis.stable, "message": analysis.message,
                 "largest_pole_magnitude": analysis.largest_pole_magnitude,
                 "gain_margin_dB": analysis.gain_margin_db, "phase_margin_deg": analysis.phase_margin_deg,
                 "gain_crossover_rad_s": analysis.gain_crossover, "phase_crossover_rad_s": analysis.phase_crossover},
        "loop_spillover_plant": {"modes": list(richer.modes), "stable": spill.stable, "message": spill.message,
                                 "largest_pole_magnitude": spill.largest_pole_magnitude,
                                 "largest_pole_open_loop_frequency_rad_s": spill.largest_pole_open_loop_frequency,
                                 "growth_rate_per_s": math.log(max(spill.largest_pole_magnitude, 1e-300)) / c["sample_time"]},
        "residual_definition": RESIDUAL_AFTER_DEFINITION, "settling_definition": SETTLING_DEFINITION,
        "units": {"residual_tip": "m", "settling_time": "s after t_end", "settling_band": "m", "peak_torque": "N m",
                  "final_angle_error": "rad", "peak_tip": "m", "t_end": "s", "delay": "s", "window": "s"},
        "pd": {"kp_Nm_per_rad": cmp.pd.kp, "kd_Nm_s_per_rad": cmp.pd.kd, "bandwidth_rad_s": cmp.pd.bandwidth,
               "damping_ratio": cmp.pd.damping_ratio, "encoder_noise_std_rad": cmp.pd.noise_std},
        "collocated": {**col.stats(), "noise_std": dict(zip(col.sensors, col.noise_std)),
                       "first_mode_damping": col.first_mode_damping,
                       "loop": {"stable": col_plant.stable, "message": col_plant.message,
                                "largest_pole_magnitude": col_plant.largest_pole_magnitude},
                       "loop_spillover_plant": {"modes": list(richer.modes), "stable": col_spill.stable,
                                                "message": col_spill.message,
                                                "largest_pole_magnitude": col_spill.largest_pole_magnitude,
                                                "largest_pole_open_loop_frequency_rad_s":
                                                    col_spill.largest_pole_open_loop_frequency},
                       "improvement": cmp.collocated_improvement},
        "rows": [dataclasses.asdict(r) for r in cmp.rows],
        "improvement": cmp.improvement,
        # the rows' headline figures by configuration (what a sweep over this task records)
        "residual_tip_m": {r.configuration: r.residual_tip for r in cmp.rows},
        "peak_torque_Nm": {r.configuration: r.peak_torque for r in cmp.rows},
    }
    runs = list(cmp.runs)
    if c["replan_at"] is not None:
        adaptive = simulate_adaptive_loop(plant, res.torque, o["duration"], o["angle"], cmp.runs[0].t[-1],
                                          controller=ctrl, replan_at=c["replan_at"], torque_bound=c["torque_bound"],
                                          disturbance=dist, noise=c["noise"], seed=c["seed"],
                                          fit_damping=c["fit_damping"],
                                          second_options=SECOND_PHASE_LIGHT if c["second_weights"] == "light" else None)
        ident, plan = adaptive.identification, adaptive.replan
        # the second phase's controller (redesigned on the identified model) closed on every mode it can move too
        second = spill if adaptive.controller is ctrl else loop_analysis(adaptive.controller, richer)
        summary["closed_loop"]["adaptive"] = {
            "status": adaptive.status, "replan_at_s": adaptive.replan_time, "message": adaptive.message,
            "identified_tip_mass_kg": ident.tip_mass if ident else None,
            "identified_rigidity_factor": ident.rigidity_factor if ident else None,
            "fit_damping": c["fit_damping"], "second_weights": c["second_weights"],
            "identified_damping_ratio": ident.damping_ratio if ident else None,
            "identification_std": {"tip_mass_kg": ident.std[0] if ident else None,
                                   "rigidity_factor": ident.std[1] if ident else None,
                                   "damping_ratio": ident.damping_ratio_std if ident else None},
            "identification_status": ident.status if ident else None, "replan_status": plan.status if plan else None,
            "second_controller_status": adaptive.controller.status, "improvement": None,
            "second_loop_spillover_plant": {"modes": list(richer.modes), "stable": second.stable,
                                            "message": second.message,
                                            "largest_pole_magnitude": second.largest_pole_magnitude}}
        # a loop that stopped at the fit, or whose integrator failed, has no row: its run ends before the window
        if adaptive.run.t[-1] >= o["duration"] + c["delay"] + c["window"] - 1e-9:
            row = closed_loop_metrics(adaptive.run, o["duration"], o["angle"], delay=c["delay"], window=c["window"])
            summary["closed_loop"]["rows"].append(dataclasses.asdict(row))
            summary["closed_loop"]["residual_tip_m"][row.configuration] = row.residual_tip
            summary["closed_loop"]["peak_torque_Nm"][row.configuration] = row.peak_torque
            summary["closed_loop"]["adaptive"]["improvement"] = (cmp.rows[0].residual_tip / row.residual_tip
                                                                 if row.residual_tip > 0 else math.inf)
            runs.append(adaptive.run)
    save_runs(problem, runs, out)
    return summary


def save_runs(problem: Problem, runs: list[Any], out: Path, *, stem: str = "closed_loop",
              title: str = "closed loop on the true plant") -> None:
    """Write the runs as the problem's outputs ask; the tasks ``closed_loop`` and ``mpc`` write theirs with it.

    Parameters
    ----------
    problem : Problem
        The task's problem (its ``outputs``: csv, npz, plots; its name titles the figure).
    runs : list of ClosedLoopRun
        The runs, on one time grid (the sample times; cut to the shortest).
    out : Path
        The directory to write ``STEM.csv`` / ``STEM.npz`` (each run's torque, tip deflection and hub angle) and
        ``STEM.png`` (|tip| and the torque of each run) into.
    stem : str
        The files' name.
    title : str
        The figure's title after the problem's name.
    """
    n = min(r.t.size for r in runs)
    cols = {"t_s": runs[0].t[:n]}
    for r in runs:
        cols[f"{r.configuration}_torque_Nm"] = r.torque[:n]
        cols[f"{r.configuration}_tip_m"] = r.tip_deflection[:n]
        cols[f"{r.configuration}_hub_angle_rad"] = r.hub_angle[:n]
    if problem.outputs["csv"]:
        data = np.column_stack(list(cols.values()))
        np.savetxt(out / f"{stem}.csv", data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
    if problem.outputs["npz"]:
        np.savez(out / f"{stem}.npz", **cols)
    if problem.outputs["plots"]:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(2, 1, figsize=(8.5, 6.0), sharex=True, constrained_layout=True)
        for r in runs:
            axes[0].semilogy(r.t[:n], np.maximum(np.abs(r.tip_deflection[:n]), 1e-12), lw=0.8, label=r.configuration)
            axes[1].plot(r.t[:n], r.torque[:n], lw=0.8, label=r.configuration)
        axes[0].set(ylabel="|tip deflection| [m]", title=f"{problem.name}: {title}")
        axes[1].set(xlabel="time t [s]", ylabel="motor torque [N m]")
        for ax in axes:
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=8)
        fig.savefig(out / f"{stem}.png", dpi=110)
        plt.close(fig)
