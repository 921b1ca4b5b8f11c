"""Feedback around the optimal torque: feedforward alone, PD alone and feedforward + LQR/Kalman, on model-error cases.

Design: the optimal torque (``solve_rest_to_rest``, 22.5 deg in 5 s) and the LQR/Kalman controller
(``design_tracking_controller``, defaults) on modes 1-3 of Table 1 (S1 = S2 = 1e6). True plants:
modes 1-5 with the model errors below. Same noise seed, |T| <= 10 N m, sensor noise on. Residual:
``armocp.closed_loop.RESIDUAL_AFTER_DEFINITION``; settling: ``SETTLING_DEFINITION``.

The payload case has its own design: Table 1 with a tip payload m_t = 0.1 m_b (1.204 kg, J_t = 0) for the
optimal torque and the controller, and a true plant (modes 1-5) carrying 1.5 m_t, alone and with EI -20 %.

Run: ``python benchmarks/closed_loop_table.py`` (prints the tables; about 40 s per case on a 2-core machine).
``--precision`` uses the acceptance test's sensors (2e-7 rad encoder, 2e-4 N m strain gauge).
"""

from __future__ import annotations

import math
import sys
import time

import armocp
from armocp.closed_loop import (
    DAMPING_FIRST,
    RESIDUAL_AFTER_DEFINITION,
    SETTLING_DEFINITION,
    closed_loop_metrics,
    compare_closed_loop,
    design_tracking_controller,
    loop_analysis,
    simulate_closed_loop,
)
from armocp.ocp import RestToRest, solve_rest_to_rest

ANGLE, DURATION, BOUND = math.radians(22.5), 5.0, 10.0
PRECISION = {"hub_angle": 2e-7, "root_moment": 2e-4}


def cases(p: armocp.ArmParameters) -> dict[str, armocp.ArmParameters]:
    """The true plants' parameters: nominal, EI -20 %, EI +20 %, base stiffness x 0.5 (same EI)."""
    return {"nominal": p, "EI -20 %": p.with_rigidity_error(0.8), "EI +20 %": p.with_rigidity_error(1.2),
            "base K x 0.5": p.replace(S1=0.5 * p.S1, S2=0.5 * p.S2),
            "EI -20 %, base K x 0.5": p.with_rigidity_error(0.8).replace(S1=0.5 * p.S1 / 0.8, S2=0.5 * p.S2 / 0.8)}


def payload_cases(p: armocp.ArmParameters) -> dict[str, armocp.ArmParameters]:
    """The payload design's true plants: payload +50 %, alone and with EI -20 %."""
    heavy = p.replace(tip_mass=1.5 * p.tip_mass, tip_inertia=1.5 * p.tip_inertia)
    return {"payload +50 %": heavy, "payload +50 %, EI -20 %": heavy.with_rigidity_error(0.8)}


def main(precision: bool = False) -> None:
    p = armocp.ArmParameters.paper()
    run(p, cases(p), precision)
    with_payload = p.replace(tip_mass=0.1 * p.arm_mass)
    print(f"=== design with a tip payload m_t = {with_payload.tip_mass:.4g} kg ===")
    run(with_payload, payload_cases(with_payload), precision)


def run(p: armocp.ArmParameters, plants: dict[str, armocp.ArmParameters], precision: bool) -> None:
    """Design on modes 1-3 of ``p`` and compare the three configurations on each plant (modes 1-5)."""
    design = armocp.ArmModel(p, (1, 2, 3))
    start = time.perf_counter()
    sol = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION))
    noise = PRECISION if precision else None
    ctrl = design_tracking_controller(design, noise_std=noise)
    damping = design_tracking_controller(design, noise_std=noise, **DAMPING_FIRST)
    print(f"optimal torque on modes 1-3: {sol.status}, {time.perf_counter() - start:.1f} s")
    for label, c in (("default", ctrl), ("DAMPING_FIRST", damping)):
        print(f"controller ({label}): sample time {c.sample_time} s, sensors {c.sensors}, noise std {c.noise_std}, "
              f"roll-off {c.rolloff} rad/s; {c.message}")
    print(f"residual: {RESIDUAL_AFTER_DEFINITION}\nsettling: {SETTLING_DEFINITION}\n")
    for name, params in plants.items():
        t0 = time.perf_counter()
        plant = armocp.ArmModel(params, (1, 2, 3, 4, 5))
        cmp = compare_closed_loop(ctrl, plant, sol.torque, DURATION, ANGLE, torque_bound=BOUND, seed=0)
        extra = simulate_closed_loop(plant, sol.torque, cmp.runs[0].t[-1], controller=damping,
                                     reference=cmp.reference, torque_bound=BOUND, seed=0)
        row = closed_loop_metrics(extra, DURATION, ANGLE)
        print(f"== {name} (modes 1-5)")
        print(f"   linear loop, default: {loop_analysis(ctrl, plant).message}")
        print(f"   linear loop, DAMPING_FIRST: {loop_analysis(damping, plant).message}")
        print(cmp.table())
        print(f"{'FF+LQR damp.1st':18s}{row.residual_tip:14.3e}{row.settling_time:12.3f}{row.peak_torque:13.4f}"
              f"{row.final_angle_error:17.3e}{row.saturated_samples:6d}")
        print(f"FF alone / FF + LQR/Kalman = {cmp.improvement:.2f} (default), "
              f"{cmp.rows[0].residual_tip / row.residual_tip:.2f} (DAMPING_FIRST)   ({time.perf_counter() - t0:.0f} s)\n",
              flush=True)


if __name__ == "__main__":
    main(precision="--precision" in sys.argv[1:])
