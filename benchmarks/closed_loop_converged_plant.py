"""The adaptive loop on the converged damped plant: the two 100x cases on every mode a 5 ms loop can move.

Both cases: Table 1 with a tip payload of 0.1 m_b in the design, the true arm with the payload 50 % heavier and EI
-20 % (``spillover_plant`` at 5 ms: modes 1-11), 0.5 % modal damping, |T| <= 10 N m, precision sensors (2e-7 rad,
2e-4 N m), noise on, seed 0, identify and re-plan at 1.5 s (``simulate_adaptive_loop``).

1. the design on modes 1-3 with the plant's damping (the design model knows it);
2. the design on modes 1-5 without damping: the fit identifies it (``fit_damping=True``), and the re-plan and the
   redesign use it.

For each case the script prints the loop's stability on the plant before and after the re-plan, the residual
(``armocp.closed_loop.RESIDUAL_AFTER_DEFINITION``) of the feedforward alone and of the adaptive loop, their ratio
against the bar of 100, the peak torque against 10 N m and the hub's final angle error against 1e-4 rad; for the
second the fitted damping (bar: within 0.004-0.006, its standard deviation below 1e-4), tip mass and EI factor
(within 1 % of the plant's). It ends with one line per case, "bar met" or what missed it, and exits 1 if a case
missed. (These were tests of the suite; the suite keeps the mechanism: tests/test_closed_loop_adaptive.py, the
bundled problem closed_loop_adaptive in tests/test_closed_loop_task.py.)

Run: ``python benchmarks/closed_loop_converged_plant.py`` (``--case 1`` or ``--case 2`` for one of them).
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

import armocp
from armocp.closed_loop import (
    closed_loop_metrics,
    design_tracking_controller,
    loop_analysis,
    simulate_adaptive_loop,
    simulate_closed_loop,
    spillover_plant,
)
from armocp.ocp import RestToRest, solve_rest_to_rest

ANGLE, DURATION, T_FINAL, BOUND, BAR = math.radians(22.5), 5.0, 8.0, 10.0, 100.0
PRECISION = {"hub_angle": 2e-7, "root_moment": 2e-4}


def _check(missed: list[str], ok: bool, what: str) -> None:
    if not ok:
        missed.append(what)


def case(number: int) -> list[str]:
    """Run case 1 or 2, print its figures; return what missed its bar (empty: every bar met)."""
    p = armocp.ArmParameters.paper()
    if number == 1:
        p = p.replace(damping_ratio=0.005)
    payload = p.replace(tip_mass=0.1 * p.arm_mass)
    heavy = payload.replace(tip_mass=1.5 * payload.tip_mass).with_rigidity_error(0.8)
    if number == 2:
        heavy = heavy.replace(damping_ratio=0.005)
    design = armocp.ArmModel(payload, (1, 2, 3) if number == 1 else (1, 2, 3, 4, 5))
    t0 = time.perf_counter()
    ctrl = design_tracking_controller(design, noise_std=PRECISION)
    truth = spillover_plant(armocp.ArmModel(heavy, (1,)), ctrl.sample_time)
    missed: list[str] = []
    _check(missed, truth.modes == tuple(range(1, 12)), f"plant modes {truth.modes}, not 1-11")
    before = loop_analysis(ctrl, truth)
    _check(missed, before.stable, "the loop is unstable on the plant before the re-plan")
    torque = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION)).torque
    ff = closed_loop_metrics(simulate_closed_loop(truth, torque, T_FINAL, sample_time=ctrl.sample_time, noise=False),
                             DURATION, ANGLE)
    adaptive = simulate_adaptive_loop(truth, torque, DURATION, ANGLE, T_FINAL, controller=ctrl, replan_at=1.5,
                                      torque_bound=BOUND, seed=0, fit_damping=number == 2)
    m = closed_loop_metrics(adaptive.run, DURATION, ANGLE)
    after = loop_analysis(adaptive.controller, truth)
    ratio = ff.residual_tip / m.residual_tip
    print(f"\ncase {number}: design modes {design.modes}, design damping {payload.damping_ratio:g}, plant modes "
          f"1-{truth.modes[-1]}, plant damping {heavy.damping_ratio:g}")
    print(f"  {adaptive.message}")
    print(f"  loop max |z| on the plant: {before.largest_pole_magnitude:.6f} before the re-plan, "
          f"{after.largest_pole_magnitude:.6f} after")
    print(f"  residual: FF alone {ff.residual_tip:.3e} m, adaptive {m.residual_tip:.3e} m, ratio {ratio:.1f} "
          f"(bar {BAR:g}); peak torque {m.peak_torque:.4f} N m; final angle error {m.final_angle_error:.2e} rad")
    _check(missed, adaptive.success, f"the adaptive loop did not succeed ({adaptive.status})")
    _check(missed, after.stable, "the loop is unstable on the plant after the re-plan")
    _check(missed, m.peak_torque <= BOUND, f"peak torque {m.peak_torque:.4f} N m above {BOUND:g}")
    _check(missed, abs(m.final_angle_error) < 1e-4, f"final angle error {m.final_angle_error:.2e} rad")
    _check(missed, ratio >= BAR, f"ratio {ratio:.1f} below {BAR:g}")
    if number == 2:
        ident = adaptive.identification
        print(f"  fitted: damping {ident.damping_ratio:.5f} (std {ident.damping_ratio_std:.2e}), tip mass "
              f"{ident.tip_mass:.4f} kg (plant {heavy.tip_mass:.4f}), EI x {ident.rigidity_factor:.4f} (plant 0.8)")
        _check(missed, ident.success, "the fit did not succeed")
        _check(missed, 0.004 < ident.damping_ratio < 0.006 and ident.damping_ratio_std < 1e-4,
               f"fitted damping {ident.damping_ratio:.5f} (std {ident.damping_ratio_std:.2e})")
        _check(missed, abs(ident.tip_mass / heavy.tip_mass - 1.0) < 1e-2, f"fitted tip mass {ident.tip_mass:.4f} kg")
        _check(missed, abs(ident.rigidity_factor / 0.8 - 1.0) < 1e-2, f"fitted EI x {ident.rigidity_factor:.4f}")
        _check(missed, adaptive.controller.model.params.damping_ratio == ident.damping_ratio,
               "the redesign does not use the fitted damping")
        _check(missed, float(np.max(np.abs(adaptive.replan.terminal_error))) < 1e-6,
               "the re-plan's terminal error is above 1e-6")
    print(f"  {time.perf_counter() - t0:.0f} s")
    return missed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", type=int, choices=(1, 2), help="run one case only")
    args = ap.parse_args()
    results = {n: case(n) for n in ((args.case,) if args.case else (1, 2))}
    print()
    for n, missed in results.items():
        print(f"case {n}: " + ("bar met" if not missed else "MISSED: " + "; ".join(missed)))
    return 1 if any(results.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
