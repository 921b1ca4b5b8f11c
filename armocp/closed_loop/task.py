"""The problem-file task ``closed_loop``: the optimal torque as feedforward, an LQR/Kalman loop around it,
run on a true plant beside the feedforward alone and a PD hub loop.

The ``[closed_loop]`` table (every key optional):

``sample_time`` [s] (default 0.005), ``sensors`` (list from :data:`~armocp.closed_loop.SENSORS`,
default ["hub_angle", "root_moment"]), ``noise_std`` (table sensor -> standard deviation in the
sensor's unit), ``weights`` ("default" | "damping_first"), ``torque_bound`` [N m] (default inf),
``noise`` (bool, default true), ``seed`` (int >= 0), ``delay`` and ``window`` [s] of the residual
(:data:`~armocp.closed_loop.RESIDUAL_AFTER_DEFINITION`, defaults 1 and 2);
``[closed_loop.plant]``: the true arm, ``modes`` (default the design modes plus two),
``rigidity_factor`` (EI x factor at the same base stiffness K, default 1), ``base_stiffness_factor``
(K x factor, default 1), ``tip_mass`` [kg], ``tip_inertia`` [kg m^2] and ``damping_ratio`` (the true arm's
modal damping, every mode; default the design's);
``[closed_loop.disturbance]``: a torque pulse ``amplitude`` [N m], ``start`` [s], ``duration`` [s];
``replan_at`` [s] (optional): also run the adaptive loop (:func:`~armocp.closed_loop.simulate_adaptive_loop`),
which identifies the tip mass and EI at that time and re-plans the feedforward, as a fourth row (none
when the loop stops at the fit: the summary's ``adaptive.status`` and message say why); ``fit_damping``
(bool, default false; only with ``replan_at``): the fit identifies the modal damping ratio too;
``second_weights`` (``"same"``, the first phase's, default; ``"light"``:
:data:`~armocp.closed_loop.SECOND_PHASE_LIGHT`, for a converged design model; only with ``replan_at``).
The feedforward is the ``[ocp]`` table's optimal rest-to-rest torque on the design model, one solve on its
mesh, verified (``ocp.base`` is read; the refinement, mode-ladder and baseline keys of task rest_to_rest
are refused). Also refused: a ``sample_time`` over a tenth of ``ocp.duration`` (the feedforward is sampled
and held), a ``window`` shorter than the sample time, a sensor named twice, a ``base_stiffness_factor``
other than 1 on a rigid base, and ``replan_at`` when ``ocp.duration`` is not a multiple of the sample time.
The controller is designed before the OCP is solved, so a sensor set that cannot observe the arm fails
first. The PD row's encoder is the controller's (``noise_std.hub_angle``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validate
from ..model import ArmModel
from .design import DAMPING_FIRST, SENSORS

__all__ = ["CLOSED_LOOP_KEYS", "parse_closed_loop", "run_closed_loop"]

#: the keys of ``[closed_loop]`` and their types (the nested tables ``plant`` and ``disturbance`` are checked here)
CLOSED_LOOP_KEYS: dict[str, type] = {"sample_time": float, "sensors": list, "noise_std": dict, "weights": str,
                                     "torque_bound": float, "noise": bool, "seed": int, "delay": float,
                                     "window": float, "plant": dict, "disturbance": dict, "replan_at": float,
                                     "fit_damping": bool, "second_weights": str}
_PLANT_KEYS = ("modes", "rigidity_factor", "base_stiffness_factor", "tip_mass", "tip_inertia", "damping_ratio")
_DISTURBANCE_KEYS = ("amplitude", "start", "duration")
WEIGHTS = ("default", "damping_first")
#: the values of ``second_weights``: the first phase's, or SECOND_PHASE_LIGHT
SECOND_WEIGHTS = ("same", "light")


def parse_closed_loop(table: dict[str, Any], model: ArmModel, check: Any, fail: Callable[[str, str], Exception],
                      duration: float = math.inf) -> dict[str, Any]:
    """The validated options of ``[closed_loop]`` (see the module docstring).

    Parameters
    ----------
    table : dict
        The ``[closed_loop]`` table of the problem file.
    model : ArmModel
        The design model (its modes and parameters are the plant's defaults).
    check : callable
        The problem's checker: ``check(validator, key, value, **limits)`` raises a ProblemError naming the key.
    fail : callable
        ``fail(key, message)``: the ProblemError to raise.
    duration : float
        The manoeuvre's duration [s] (``replan_at`` must come before its end).

    Returns
    -------
    dict
        ``sample_time``, ``sensors``, ``noise_std``, ``weights``, ``torque_bound``, ``noise``, ``seed``,
        ``delay``, ``window``, ``plant`` (modes and parameters), ``disturbance`` (or None), ``replan_at``
        (or None).
    """
    c = table
    o: dict[str, Any] = {}
    o["sample_time"] = check(_validate.real, "closed_loop.sample_time", c.get("sample_time", 0.005), low=0.0,
                             low_open=True, high=1.0, unit="s")
    sensors = c.get("sensors", ["hub_angle", "root_moment"])
    if not sensors:
        raise fail("closed_loop.sensors", f"[] must name at least one sensor; allowed: {', '.join(SENSORS)}")
    o["sensors"] = tuple(check(_validate.choice, f"closed_loop.sensors[{i}]", s, SENSORS) for i, s in enumerate(sensors))
    twice = sorted({s for s in o["sensors"] if o["sensors"].count(s) > 1})
    if twice:
        raise fail("closed_loop.sensors", f"{sensors!r} names {', '.join(twice)} more than once; allowed: each sensor once")
    noise_std = {}
    for k, v in c.get("noise_std", {}).items():
        if k not in o["sensors"]:
            raise fail(f"closed_loop.noise_std.{k}", f"not a sensor of this loop; allowed: {', '.join(o['sensors'])}")
        noise_std[k] = check(_validate.real, f"closed_loop.noise_std.{k}", v, low=0.0, low_open=True, unit=SENSORS[k][0])
    o["noise_std"] = noise_std
    o["weights"] = check(_validate.choice, "closed_loop.weights", c.get("weights", "default"), WEIGHTS)
    o["torque_bound"] = check(_validate.positive, "closed_loop.torque_bound", c.get("torque_bound", math.inf),
                              unit="N m", allow_inf=True)
    o["noise"] = c.get("noise", True)
    o["seed"] = check(_validate.integer, "closed_loop.seed", c.get("seed", 0), low=0)
    o["delay"] = check(_validate.real, "closed_loop.delay", c.get("delay", 1.0), low=0.0, high=100.0, unit="s")
    o["window"] = check(_validate.real, "closed_loop.window", c.get("window", 2.0), low=o["sample_time"], high=100.0,
                        unit="s")
    Ts = o["sample_time"]
    if duration < 10 * Ts:
        raise fail("closed_loop.sample_time", f"{Ts!r} s samples the {duration:g} s manoeuvre fewer than 10 times (the "
                   f"feedforward is sampled and held); allowed: sample_time <= ocp.duration / 10 = {duration / 10:g} s")
    plant = c.get("plant", {})
    for k in plant:
        if k not in _PLANT_KEYS:
            raise fail(f"closed_loop.plant.{k}", f"unknown key{_validate.suggestion(k, _PLANT_KEYS)}; allowed: "
                                                 f"{', '.join(_PLANT_KEYS)}")
    from ..modes import validate_modes
    default_modes = tuple(range(1, max(model.modes) + 3))
    modes = plant.get("modes", list(default_modes))
    try:
        modes = validate_modes(modes)
    except ValueError as err:
        raise fail("closed_loop.plant.modes", str(err)) from None
    p = model.params
    factor = check(_validate.real, "closed_loop.plant.rigidity_factor", plant.get("rigidity_factor", 1.0), low=0.0,
                   low_open=True, high=10.0)
    k_factor = check(_validate.real, "closed_loop.plant.base_stiffness_factor", plant.get("base_stiffness_factor", 1.0),
                     low=0.0, low_open=True, high=1e6)
    tip_mass = check(_validate.real, "closed_loop.plant.tip_mass", plant.get("tip_mass", p.tip_mass), low=0.0, unit="kg")
    tip_inertia = check(_validate.real, "closed_loop.plant.tip_inertia", plant.get("tip_inertia", p.tip_inertia),
                        low=0.0, unit="kg m^2")
    zeta = check(_validate.real, "closed_loop.plant.damping_ratio", plant.get("damping_ratio", p.damping_ratio), low=0.0,
                 high=1.0, high_open=True)
    true = p.with_rigidity_error(factor).replace(damping_ratio=zeta)
    if k_factor != 1.0 and true.rigid_base:
        raise fail("closed_loop.plant.base_stiffness_factor", f"{k_factor!r} has nothing to scale: the base is rigid "
                   "(S1 = S2 = inf); allowed: 1, or a compliant base in [parameters]")
    if not true.rigid_base:
        true = true.replace(S1=true.S1 * k_factor, S2=true.S2 * k_factor)
    o["plant"] = {"modes": modes, "params": true.replace(tip_mass=tip_mass, tip_inertia=tip_inertia),
                  "rigidity_factor": factor, "base_stiffness_factor": k_factor}
    d = c.get("disturbance")
    if d is not None:
        missing = [k for k in _DISTURBANCE_KEYS if k not in d]
        unknown = [k for k in d if k not in _DISTURBANCE_KEYS]
        if missing or unknown:
            raise fail("closed_loop.disturbance", f"a torque pulse needs exactly {', '.join(_DISTURBANCE_KEYS)}"
                       + (f"; missing {', '.join(missing)}" if missing else "")
                       + (f"; unknown {', '.join(unknown)}{_validate.suggestion(unknown[0], _DISTURBANCE_KEYS)}"
                          if unknown else ""))
        d = {"amplitude": check(_validate.real, "closed_loop.disturbance.amplitude", d["amplitude"], low=-1e6, high=1e6,
                                unit="N m"),
             "start": check(_validate.real, "closed_loop.disturbance.start", d["start"], low=0.0, high=1e4, unit="s"),
             "duration": check(_validate.positive, "closed_loop.disturbance.duration", d["duration"], unit="s",
                               allow_inf=True)}
    o["disturbance"] = d
    o["replan_at"] = None
    if "replan_at" in c:       # the fit needs 20 samples
        o["replan_at"] = check(_validate.real, "closed_loop.replan_at", c["replan_at"], low=19 * o["sample_time"],
                               high=duration, high_open=True, unit="s")
        if abs(duration / Ts - round(duration / Ts)) > 1e-6:
            raise fail("closed_loop.replan_at", f"re-plans to the end of the manoeuvre, which must be a sample time: "
                       f"ocp.duration = {duration:g} s is not a multiple of closed_loop.sample_time = {Ts:g} s")
    o["fit_damping"] = c.get("fit_damping", False)
    o["second_weights"] = check(_validate.choice, "closed_loop.second_weights", c.get("second_weights", "same"),
                                SECOND_WEIGHTS)
    for key, unused in (("fit_damping", o["fit_damping"]), ("second_weights", o["second_weights"] != "same")):
        if unused and o["replan_at"] is None:
            raise fail(f"closed_loop.{key}", f"belongs to the adaptive loop, which closed_loop.replan_at turns on; "
                       f"allowed: {key} with replan_at")
    return o


def run_closed_loop(problem: Any, out: Path, header: dict[str, Any]) -> dict[str, Any]:
    """Task ``closed_loop``: design the feedforward and the loop, run the three configurations on the plant.

    Writes ``closed_loop.csv`` and ``.npz`` (every configuration's torque, tip deflection and hub angle
    at the sample times) and ``closed_loop.png``.

    Parameters
    ----------
    problem : Problem
        A validated closed_loop problem.
    out : Path
        The (empty) directory to write into.
    header : dict
        The summary's header (problem, parameters, model), which the summary extends.

    Returns
    -------
    dict
        The summary: the OCP's status and residuals, the controller's and the loop's status, margins
        and poles, the same loop's stability on :func:`~armocp.closed_loop.spillover_plant` (the plant with
        every mode the sampled loop can move: ``loop_spillover_plant``), the plant, the three rows of
        :class:`~armocp.closed_loop.ClosedLoopComparison` and the improvement of feedforward + feedback over
        feedforward alone, and each row's residual and peak torque by configuration (``residual_tip_m``,
        ``peak_torque_Nm``).
    """
    from ..ocp import RestToRest, solve_rest_to_rest
    from .adaptive import SECOND_PHASE_LIGHT, simulate_adaptive_loop
    from .analysis import loop_analysis, spillover_plant
    from .design import design_tracking_controller
    from .loop import torque_pulse
    from .metrics import RESIDUAL_AFTER_DEFINITION, SETTLING_DEFINITION, closed_loop_metrics, compare_closed_loop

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
    summary = dict(header)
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
    # the PD row: the design model's PD loop at the controller's sample time and encoder noise
    cmp = compare_closed_loop(ctrl, plant, res.torque, o["duration"], o["angle"], torque_bound=c["torque_bound"],
                              disturbance=dist, noise=c["noise"], seed=c["seed"], delay=c["delay"], window=c["window"])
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
    _save_runs(problem, runs, out)
    return summary


def _save_runs(problem: Any, runs: list[Any], out: Path) -> None:
    """closed_loop.csv / .npz (one time grid: the sample times) and closed_loop.png."""
    n = min(r.t.size for r in runs)
    cols = {"t_s": runs[0].t[:n]}
    for r in runs:
        cols[f"{r.configuration}_torque_Nm"] = r.torque[:n]
        cols[f"{r.configuration}_tip_m"] = r.tip_deflection[:n]
        cols[f"{r.configuration}_hub_angle_rad"] = r.hub_angle[:n]
    if problem.outputs["csv"]:
        data = np.column_stack(list(cols.values()))
        np.savetxt(out / "closed_loop.csv", data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
    if problem.outputs["npz"]:
        np.savez(out / "closed_loop.npz", **cols)
    if problem.outputs["plots"]:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(2, 1, figsize=(8.5, 6.0), sharex=True, constrained_layout=True)
        for r in runs:
            axes[0].semilogy(r.t[:n], np.maximum(np.abs(r.tip_deflection[:n]), 1e-12), lw=0.8, label=r.configuration)
            axes[1].plot(r.t[:n], r.torque[:n], lw=0.8, label=r.configuration)
        axes[0].set(ylabel="|tip deflection| [m]", title=f"{problem.name}: closed loop on the true plant")
        axes[1].set(xlabel="time t [s]", ylabel="motor torque [N m]")
        for ax in axes:
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=8)
        fig.savefig(out / "closed_loop.png", dpi=110)
        plt.close(fig)
