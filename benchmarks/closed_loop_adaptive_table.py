"""Identify and re-plan: the heavier, softer arm of the acceptance case with the adaptive loop.

Design (as benchmarks/closed_loop_table.py's payload case): Table 1 with a tip payload m_t = 0.1 m_b, modes 1-3, its
optimal torque (22.5 deg in 5 s) and the default LQR/Kalman controller. True plant: modes 1-5, payload 1.5 m_t,
EI x 0.8. |T| <= 10 N m, sensor noise on, seed 0. Rows: the optimal torque alone; the loop of
``simulate_closed_loop`` (default weights); ``simulate_adaptive_loop`` identifying at 1.0, 1.5 and 2.5 s; and, as the
ceiling, the loop around a torque and controller designed on the true payload and EI (what a perfect
identification at t = 0 would give), each with the default sensors and with the precision sensors of the tests
(2e-7 rad encoder, 2e-4 N m strain gauge). Residual: ``armocp.closed_loop.RESIDUAL_AFTER_DEFINITION``.

Run: ``python benchmarks/closed_loop_adaptive_table.py`` (about 35 s per adaptive row on a 2-core machine).
"""

from __future__ import annotations

import math
import time

import armocp
from armocp.closed_loop import closed_loop_metrics, design_tracking_controller, simulate_adaptive_loop, simulate_closed_loop
from armocp.ocp import RestToRest, solve_rest_to_rest

ANGLE, DURATION, BOUND = math.radians(22.5), 5.0, 10.0
PRECISION = {"hub_angle": 2e-7, "root_moment": 2e-4}


def main() -> None:
    p = armocp.ArmParameters.paper()
    payload = p.replace(tip_mass=0.1 * p.arm_mass)
    heavy = payload.replace(tip_mass=1.5 * payload.tip_mass).with_rigidity_error(0.8)
    design = armocp.ArmModel(payload, (1, 2, 3))
    truth = armocp.ArmModel(heavy, (1, 2, 3, 4, 5))
    sol = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION))
    oracle_design = armocp.ArmModel(heavy, (1, 2, 3))
    oracle = solve_rest_to_rest(RestToRest(oracle_design, ANGLE, DURATION))
    t_final = DURATION + 3.0
    ff = closed_loop_metrics(simulate_closed_loop(truth, sol.torque, t_final, sample_time=0.005, noise=False),
                             DURATION, ANGLE)
    print(f"true tip mass {heavy.tip_mass:.5g} kg, EI x 0.8; residual: {armocp.closed_loop.RESIDUAL_AFTER_DEFINITION}")
    print(f"{'sensors':10s} {'configuration':34s} {'residual [m]':>12s} {'FF/this':>8s} {'settling [s]':>12s} "
          f"{'peak T [N m]':>12s} {'angle err [rad]':>15s} {'wall [s]':>8s}")

    def row(sensors: str, name: str, m, wall: float) -> None:
        print(f"{sensors:10s} {name:34s} {m.residual_tip:12.3e} {ff.residual_tip / m.residual_tip:8.1f} "
              f"{m.settling_time:12.3f} {m.peak_torque:12.4f} {m.final_angle_error:15.2e} {wall:8.1f}", flush=True)

    row("-", "optimal torque alone", ff, 0.0)
    for label, noise in (("default", None), ("precision", PRECISION)):
        ctrl = design_tracking_controller(design, noise_std=noise)
        t0 = time.perf_counter()
        run = simulate_closed_loop(truth, sol.torque, t_final, controller=ctrl, torque_bound=BOUND, seed=0)
        row(label, "FF + LQR/Kalman", closed_loop_metrics(run, DURATION, ANGLE), time.perf_counter() - t0)
        for at in (1.0, 1.5, 2.5):
            t0 = time.perf_counter()
            a = simulate_adaptive_loop(truth, sol.torque, DURATION, ANGLE, t_final, controller=ctrl, replan_at=at,
                                       torque_bound=BOUND, seed=0)
            row(label, f"adaptive, re-plan at {at:g} s", closed_loop_metrics(a.run, DURATION, ANGLE),
                time.perf_counter() - t0)
            i = a.identification
            print(f"{'':10s}   identified m_t {i.tip_mass:.5g} kg ({i.tip_mass / heavy.tip_mass - 1:+.2%}), "
                  f"EI x {i.rigidity_factor:.5f} ({i.rigidity_factor / 0.8 - 1:+.2%}); re-plan "
                  f"{a.replan.status}, {a.replan.correction.size} sines, {a.replan.iterations} Newton iterations")
        ceiling = design_tracking_controller(oracle_design, noise_std=noise)
        t0 = time.perf_counter()
        run = simulate_closed_loop(truth, oracle.torque, t_final, controller=ceiling, torque_bound=BOUND, seed=0)
        row(label, "designed on the true arm (ceiling)", closed_loop_metrics(run, DURATION, ANGLE),
            time.perf_counter() - t0)


if __name__ == "__main__":
    main()
