"""Spillover on the converged plant: the LQR/Kalman loops of docs/guide/closed_loop.md on plants with every mode they can move.

The loops of the closed-loop tables were designed on modes 1-3 and run on 5-mode plants, whose highest arm mode
(256-290 rad/s) lies well below the 5 ms loop's Nyquist frequency (628 rad/s). The next arm modes (383-603 rad/s)
lie below it too, and the model gives them no damping. Three tables:

1. max |z| of the loop (``loop_analysis``, linear, at rest) against the number of plant modes, for the default
   weights and ``DAMPING_FIRST``, designed on modes 1-3 of Table 1 with m_t = 0.1 m_b, on the nominal plant and on
   the payload + 50 %, EI x 0.8 plant (|z| > 1: a pole outside the unit circle, named by the open-loop mode it
   grew from);
2. the same on the 10-mode plants (``spillover_plant`` at 5 ms) against the plants' modal damping ratio;
3. the acceptance case of issue 12 (``simulate_adaptive_loop``, re-plan at 1.5 s, |T| <= 10 N m, noise on,
   precision sensors 2e-7 rad and 2e-4 N m, and the default ones) on the 10-mode payload + 50 %, EI x 0.8 plant:
   undamped; 0.5 % damping that the design model lacks; 0.5 % damping in the design model too; 0.5 % damping that
   the design lacks and the fit identifies (``fit_damping=True``), designs on modes 1-3 and on modes 1-5;
4. the five-mode design that fits the damping with the default sensors and lighter weights in the second phase
   (``SECOND_PHASE_LIGHT`` last).
   Residual: ``armocp.closed_loop.RESIDUAL_AFTER_DEFINITION``; "FF alone": the design's optimal torque on
   the same plant, no feedback.

Run: ``python benchmarks/closed_loop_spillover.py`` (about 25 min on a 2-core machine; ``--quick``: tables 1 and 2;
``--acceptance``: table 3 only; ``--second-phase``: table 4 only, 6 min).
"""

from __future__ import annotations

import argparse
import math
import time

import armocp
from armocp.closed_loop import (
    DAMPING_FIRST,
    SECOND_PHASE_LIGHT,
    closed_loop_metrics,
    design_tracking_controller,
    loop_analysis,
    simulate_adaptive_loop,
    simulate_closed_loop,
    spillover_plant,
)
from armocp.ocp import RestToRest, solve_rest_to_rest

ANGLE, DURATION, BOUND, T_FINAL = math.radians(22.5), 5.0, 10.0, 8.0
PRECISION = {"hub_angle": 2e-7, "root_moment": 2e-4}


def arms() -> tuple[armocp.ArmParameters, armocp.ArmParameters]:
    p = armocp.ArmParameters.paper()
    payload = p.replace(tip_mass=0.1 * p.arm_mass)
    return payload, payload.replace(tip_mass=1.5 * payload.tip_mass).with_rigidity_error(0.8)


def pole(ctrl, params: armocp.ArmParameters, n: int) -> str:
    la = loop_analysis(ctrl, armocp.ArmModel(params, tuple(range(1, n + 1))))
    return f"{la.largest_pole_magnitude:.6f} @ {la.largest_pole_open_loop_frequency:5.0f}"


def stability_tables() -> None:
    payload, heavy = arms()
    design = armocp.ArmModel(payload, (1, 2, 3))
    ctrls = {"default": design_tracking_controller(design), "DAMPING_FIRST": design_tracking_controller(design,
                                                                                                        **DAMPING_FIRST)}
    sizes = (3, 5, 6, 7, 8, 10, 12)
    print(f"spillover plant at 5 ms: modes 1-{spillover_plant(armocp.ArmModel(payload, (1, 2, 3)), 0.005).modes[-1]}")
    print("1. max |z| @ the open-loop mode it grew from [rad/s], undamped plants, against the plant's modes")
    print(f"{'weights':14s} {'plant':10s}" + "".join(f"{f'{n} modes':>20s}" for n in sizes))
    for name, ctrl in ctrls.items():
        for label, params in (("nominal", payload), ("heavy+soft", heavy)):
            print(f"{name:14s} {label:10s}" + "".join(f"{pole(ctrl, params, n):>20s}" for n in sizes), flush=True)
    zetas = (0.0, 0.0005, 0.001, 0.002, 0.005)
    print("\n2. max |z| on the 10-mode plants against the plants' modal damping ratio (every mode, base included)")
    print(f"{'weights':14s} {'plant':10s}" + "".join(f"{f'zeta {z:g}':>20s}" for z in zetas))
    for name, ctrl in ctrls.items():
        for label, params in (("nominal", payload), ("heavy+soft", heavy)):
            print(f"{name:14s} {label:10s}" + "".join(f"{pole(ctrl, params.replace(damping_ratio=z), 10):>20s}"
                                                      for z in zetas), flush=True)


def acceptance_table() -> None:
    payload, heavy = arms()
    print("\n3. the adaptive loop on the 10-mode payload + 50 %, EI x 0.8 plant (re-plan at 1.5 s, |T| <= 10 N m, noise on)")
    print(f"{'plant damping':14s} {'design damping':15s} {'design modes':12s} {'fit damping':11s} {'sensors':10s} "
          f"{'seed':>4s} {'loop max |z|':>13s} {'FF alone [m]':>12s} {'FF+FB [m]':>10s} {'FF/FF+FB':>9s} {'peak T':>7s} "
          f"{'angle err':>9s} {'fitted zeta':>11s} {'status':>22s} {'wall [s]':>8s}")
    seeds = (0, 1, 2, 3, 4)
    # plant damping, design damping, design modes, fit the damping, seeds
    cases = [(0.0, 0.0, 3, False, (0,)), (0.005, 0.0, 3, False, (0,)), (0.005, 0.005, 3, False, seeds),
             (0.005, 0.0, 3, True, seeds), (0.005, 0.005, 5, False, (0,)), (0.005, 0.0, 5, True, seeds)]
    for plant_zeta, design_zeta, n_design, fit, case_seeds in cases:
        design = armocp.ArmModel(payload.replace(damping_ratio=design_zeta), tuple(range(1, n_design + 1)))
        truth = armocp.ArmModel(heavy.replace(damping_ratio=plant_zeta), tuple(range(1, 11)))
        sol = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION))
        ff = closed_loop_metrics(simulate_closed_loop(truth, sol.torque, T_FINAL, sample_time=0.005, noise=False),
                                 DURATION, ANGLE)
        for label, noise in (("precision", PRECISION), ("default", None)):
            ctrl = design_tracking_controller(design, noise_std=noise)
            rho = loop_analysis(ctrl, truth).largest_pole_magnitude
            for seed in case_seeds:
                t0 = time.perf_counter()
                a = simulate_adaptive_loop(truth, sol.torque, DURATION, ANGLE, T_FINAL, controller=ctrl, replan_at=1.5,
                                           torque_bound=BOUND, seed=seed, fit_damping=fit)
                m = closed_loop_metrics(a.run, DURATION, ANGLE)
                fitted = f"{a.identification.damping_ratio:.5f}" if fit and a.identification else "-"
                print(f"{plant_zeta:<14g} {design_zeta:<15g} {n_design:<12d} {str(fit):11s} {label:10s} {seed:4d} "
                      f"{rho:13.6f} {ff.residual_tip:12.3e} {m.residual_tip:10.3e} {ff.residual_tip / m.residual_tip:9.1f} "
                      f"{m.peak_torque:7.3f} {m.final_angle_error:9.1e} {fitted:>11s} {a.status:>22s} "
                      f"{time.perf_counter() - t0:8.1f}", flush=True)


def second_phase_table() -> None:
    """Table 4: the five-mode design that fits the damping, default sensors, with lighter tip weights in the second
    phase (``second_options``): after the re-plan on the identified model the feedforward is nearly right, and what
    the loop feeds back passes the sensors' noise to the tip."""
    payload, heavy = arms()
    print("\n4. five-mode design, damping fitted, default sensors: the second phase's tip weights (seeds 0-4)")
    design = armocp.ArmModel(payload, (1, 2, 3, 4, 5))
    truth = armocp.ArmModel(heavy.replace(damping_ratio=0.005), tuple(range(1, 11)))
    sol = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION))
    ff = closed_loop_metrics(simulate_closed_loop(truth, sol.torque, T_FINAL, sample_time=0.005, noise=False),
                             DURATION, ANGLE)
    ctrl = design_tracking_controller(design)
    for second in (None, {"tip_error": 1e-3}, {"tip_error": 3e-3, "tip_rate_error": 0.1}, dict(SECOND_PHASE_LIGHT)):
        for seed in range(5):
            a = simulate_adaptive_loop(truth, sol.torque, DURATION, ANGLE, T_FINAL, controller=ctrl, replan_at=1.5,
                                       torque_bound=BOUND, seed=seed, fit_damping=True, second_options=second)
            m = closed_loop_metrics(a.run, DURATION, ANGLE)
            rho = loop_analysis(a.controller, truth).largest_pole_magnitude
            print(f"{str(second or 'the first phase weights'):45s} {seed:4d} {rho:9.6f} {m.residual_tip:10.3e} "
                  f"{ff.residual_tip / m.residual_tip:7.1f} {m.final_angle_error:9.1e} {m.peak_torque:7.3f} {a.status}",
                  flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tables 1 and 2 only")
    ap.add_argument("--acceptance", action="store_true", help="table 3 only")
    ap.add_argument("--second-phase", action="store_true", help="table 4 only")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if args.second_phase:
        second_phase_table()
    else:
        if not args.acceptance:
            stability_tables()
        if not args.quick:
            acceptance_table()
            second_phase_table()
    print(f"\n{time.perf_counter() - t0:.0f} s in all")


if __name__ == "__main__":
    main()
