"""The schema of a problem file: its tables, their keys and types, the tasks and the tables each reads.

Also what each task's ``summary.json`` holds at its top level (``SUMMARY_SECTIONS``) and what a ``[sweep]``
records of each task by default (``SWEEP_OUTPUTS``): a sweep's ``outputs`` are checked against them. The
rules on the values are the table readers' (:mod:`.simulate`, :mod:`.ocp`, :mod:`.linear`,
:mod:`.closed_loop`, :mod:`.sweep`) and the objects' they build; the file format is described in
:mod:`armocp.problems`.
"""

from __future__ import annotations

from .check import Bound, State
from .closed_loop import CLOSED_LOOP_KEYS
from .identify import IDENTIFY_KEYS
from .mpc import MPC_KEYS

__all__ = ["PARAMETER_FIELDS", "CONSTRAINT_KEYS", "SCHEMA", "TASKS", "TASK_TABLES", "SUMMARY_SECTIONS", "SWEEP_OUTPUTS"]

PARAMETER_FIELDS = ("length", "flexural_rigidity", "mass_per_length", "hub_radius", "hub_mass", "setting_angle",
                    "S1", "S2", "damping_ratio", "tip_mass", "tip_inertia")

#: the keys of [constraints]: armocp.ocp.constraints.OUTPUTS, then its TORQUE_OUTPUTS (tests/test_problems.py checks
#: that they are the library's; written here so that the schema imports nothing heavy)
CONSTRAINT_KEYS = ("tip_deflection", "hub_speed", "hub_acceleration", "root_moment", "base_X", "base_Y",
                   "base_displacement", "torque", "torque_rate")

SCHEMA: dict[str, dict[str, type]] = {
    "problem": {"name": str, "description": str, "task": str},
    "parameters": {"preset": str, **{k: float for k in PARAMETER_FIELDS}, "setting_angle_deg": float,
                   "K_X": float, "K_Y": float},
    "model": {"modes": list, "formulation": str, "nodes": int, "basis": str},
    "torque": {"kind": str, "angle": float, "angle_deg": float, "duration": float, "t": list, "torque": list,
               "interpolation": str, "value": float},
    "simulate": {"t_final": float, "rtol": float, "atol": float, "method": str, "jacobian": str,
                 "samples_per_second": float, "initial": dict},
    "ocp": {"angle": float, "angle_deg": float, "duration": float, "torque_bound": float, "rate_bound": float,
            "zero_end_torque": bool, "objective": dict, "intervals": int, "degree": int, "scheme": str,
            "residual_tol": float, "max_intervals": int, "coast": float, "max_time": float, "smoothing": list,
            "compare": list, "base": str, "method": str, "richer_modes": int, "converged": bool, "max_modes": int,
            "initial_state": State, "initial_torque": list, "final_state": State, "start": dict},
    "constraints": {k: Bound for k in CONSTRAINT_KEYS},
    "robust": {"rigidity_factors": list, "base_stiffness_factors": list, "tip_masses": list, "damping_ratios": list,
               "measure": str, "weight": float, "target": float, "rigidity_range": list, "tip_mass_range": list,
               "base_stiffness_range": list, "setting_angle_range": list, "damping_range": list, "range_tolerance": float,
               "range_points": int},
    "campbell": {"speed_max": float, "n_speeds": int, "hub": str},
    "floquet": {"speeds": list, "hub": str, "continuation": bool},
    "closed_loop": CLOSED_LOOP_KEYS,
    "identify": IDENTIFY_KEYS,
    "mpc": MPC_KEYS,
    "sweep": {"task": str, "parameter": str, "values": list, "outputs": list, "executor": str},
    "output": {"plots": bool, "csv": bool, "npz": bool},
}
#: [ocp] keys of task rest_to_rest that task closed_loop does not read
CLOSED_LOOP_UNUSED_OCP_KEYS = ("residual_tol", "max_intervals", "converged", "max_modes", "compare")
#: [ocp] keys of a start or an end other than rest (task rest_to_rest only)
BOUNDARY_OCP_KEYS = ("initial_state", "initial_torque", "start", "final_state")
TASKS = ("simulate", "rest_to_rest", "minimum_time", "campbell", "floquet", "closed_loop", "identify", "mpc", "sweep")
#: the tables each task reads besides problem, parameters, model, output
TASK_TABLES = {"simulate": ("torque", "simulate"), "rest_to_rest": ("ocp", "robust", "constraints"), "minimum_time": ("ocp",),
               "campbell": ("campbell",), "floquet": ("floquet",), "closed_loop": ("ocp", "closed_loop"),
               "identify": ("identify", "ocp"), "mpc": ("ocp", "mpc"), "sweep": ("sweep",)}

#: what a sweep records per case by default (dotted paths into each case's summary.json)
SWEEP_OUTPUTS = {
    "simulate": ("manoeuvre.residual_tip_amplitude_m", "manoeuvre.residual_tip_frequency_rad_s",
                 "manoeuvre.peak_tip_deflection_m", "manoeuvre.peak_torque_Nm"),
    "rest_to_rest": ("ocp.status", "ocp.verification.residual_tip_amplitude_m", "ocp.verification.final_angle_error_rad",
                     "ocp.stats.peak_torque", "ocp.stats.iterations"),
    "minimum_time": ("ocp.status", "ocp.stats.final_time", "ocp.verification.residual_tip_amplitude_m",
                     "ocp.stats.peak_torque"),
    "campbell": ("campbell.frequencies_at_rest_rad_s.0", "campbell.frequencies_at_speed_max_rad_s.0"),
    "floquet": ("floquet.largest_growth_rate_1_s",),
    "closed_loop": ("ocp.status", "closed_loop.status", "closed_loop.residual_tip_m.feedforward",
                    "closed_loop.residual_tip_m.lqg", "closed_loop.improvement", "closed_loop.peak_torque_Nm.lqg",
                    "closed_loop.residual_tip_m.collocated", "closed_loop.collocated.improvement"),
    "identify": ("identification.status", "identification.iterations", "identification.wall_time_s"),
    "mpc": ("ocp.status", "mpc.status", "mpc.residual_tip_m.feedforward", "mpc.residual_tip_m.mpc", "mpc.improvement",
            "mpc.controller.solve_time_max"),
}
#: the top-level keys of each task's summary.json (a sweep's outputs must start with one of them)
_HEADER = ("problem", "description", "source", "task", "modes", "formulation", "basis", "parameters",
           "parameter_units", "linear_clamped_frequencies_rad_s")
SUMMARY_SECTIONS = {
    "simulate": frozenset((*_HEADER, "torque", "manoeuvre", "residual_definition", "simulation")),
    "rest_to_rest": frozenset((*_HEADER, "ocp", "robust", "range_check", "residual_definition", "comparison")),
    "minimum_time": frozenset((*_HEADER, "ocp", "residual_definition", "comparison")),
    "campbell": frozenset((*_HEADER, "campbell")),
    "floquet": frozenset((*_HEADER, "floquet")),
    "closed_loop": frozenset((*_HEADER, "ocp", "closed_loop", "residual_definition")),
    "identify": frozenset((*_HEADER, "identification")),
    "mpc": frozenset((*_HEADER, "ocp", "mpc", "residual_definition")),
    "sweep": frozenset(("problem", "description", "source", "task", "base_task", "parameter", "n_cases", "n_failed",
                        "n_unsolved", "unsolved_cases", "cases_run", "wall_time_s", "rows", "residual_definition")),
}
