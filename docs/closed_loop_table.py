"""Feedback around the optimal torque: feedforward alone, PD alone and feedforward + LQR/Kalman, on model-error cases.

Design: the optimal torque (``solve_rest_to_rest``, 22.5 deg in 5 s) and the LQR/Kalman controller
(``design_tracking_controller``, defaults) on modes 1-3 of Table 1 (S1 = S2 = 1e6). True plants:
modes 1-5 with the model errors below. Same noise seed, |T| <= 10 N m, sensor noise on. Residual:
``armocp.closed_loop.RESIDUAL_AFTER_DEFINITION``; settling: ``SETTLING_DEFINITION``.

Run: ``python docs/closed_loop_table.py`` (prints the tables; about 30 s per case on a 2-core machine).
``--precision`` uses the acceptance test's sensors (2e-7 rad encoder, 2e-4 N m strain gauge).
"""

from __future__ import annotations

import math
import sys
import time

import armocp
from armocp.closed_loop import (
    RESIDUAL_AFTER_DEFINITION,
    SETTLING_DEFINITION,
    compare_closed_loop,
    design_tracking_controller,
    loop_analysis,
)
from armocp.ocp import RestToRest, solve_rest_to_rest

ANGLE, DURATION, BOUND = math.radians(22.5), 5.0, 10.0
PRECISION = {"hub_angle": 2e-7, "root_moment": 2e-4}


def cases(p: armocp.ArmParameters) -> dict[str, armocp.ArmParameters]:
    """The true plants' parameters: nominal, EI -20 %, EI +20 %, base stiffness x 0.5 (same EI)."""
    return {"nominal": p, "EI -20 %": p.with_rigidity_error(0.8), "EI +20 %": p.with_rigidity_error(1.2),
            "base K x 0.5": p.replace(S1=0.5 * p.S1, S2=0.5 * p.S2),
            "EI -20 %, base K x 0.5": p.with_rigidity_error(0.8).replace(S1=0.5 * p.S1 / 0.8, S2=0.5 * p.S2 / 0.8)}


def main(precision: bool = False) -> None:
    p = armocp.ArmParameters.paper()
    design = armocp.ArmModel(p, (1, 2, 3))
    start = time.perf_counter()
    sol = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION))
    ctrl = design_tracking_controller(design, noise_std=PRECISION if precision else None)
    print(f"optimal torque on modes 1-3: {sol.status}, {time.perf_counter() - start:.1f} s")
    print(f"controller: sample time {ctrl.sample_time} s, sensors {ctrl.sensors}, noise std {ctrl.noise_std}, "
          f"roll-off {ctrl.rolloff} rad/s; {ctrl.message}")
    print(f"residual: {RESIDUAL_AFTER_DEFINITION}\nsettling: {SETTLING_DEFINITION}\n")
    for name, params in cases(p).items():
        t0 = time.perf_counter()
        plant = armocp.ArmModel(params, (1, 2, 3, 4, 5))
        an = loop_analysis(ctrl, plant)
        cmp = compare_closed_loop(ctrl, plant, sol.torque, DURATION, ANGLE, torque_bound=BOUND, seed=0)
        print(f"== {name} (modes 1-5): linear loop {an.message}")
        print(cmp.table())
        print(f"FF alone / FF + LQR/Kalman = {cmp.improvement:.2f}   ({time.perf_counter() - t0:.0f} s)\n",
              flush=True)


if __name__ == "__main__":
    main(precision="--precision" in sys.argv[1:])
