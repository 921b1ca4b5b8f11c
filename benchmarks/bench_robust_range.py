"""Robust designs over a range of an uncertain parameter (issue 35's acceptance table).

Each row: one ``solve_rest_to_rest`` call of a problem with ``robust_ranges`` (no design points given), 22.5 deg in
5 s on the paper's arm, timed whole (wall and CPU: the machine is shared, say the load), its status, the worst
verified residual over the check grid on the design modes and on the richer model (design modes + 2) and where,
the points the exchange loop used and its rounds, against the issue's bars. The EI +- 30 % and +- 50 % rows are
printed beside the EI (extra-insensitive) shaper and ZVDD designed for the same range (at the geometric middle of
the range's first-mode frequencies), each shaping a cycloid short enough that the shaped torque also ends at 5 s,
checked over the same grid by :func:`armocp.ocp.check_range`.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_robust_range.py [--rows ei20,tip,box,one,ei30,ei50]
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

import armocp
from armocp.ocp import RestToRest, check_range, solve_rest_to_rest
from armocp.shaping import ShapedTorque, ei, first_mode, zvdd

ANGLE, DURATION = math.radians(22.5), 5.0
PARAMS = armocp.ArmParameters.paper()
ARM_MASS = PARAMS.arm_mass

#: row -> (design modes, ranges, bar [m], time bar [s], which model the bar is on)
ROWS = {
    "ei20": (5, {"rigidity": (0.8, 1.2)}, 1e-6, 15.0, "richer"),
    "tip": (5, {"tip_mass": (0.0, 2 * ARM_MASS)}, 1e-6, 30.0, "richer"),
    "box": (5, {"rigidity": (0.8, 1.2), "tip_mass": (0.0, ARM_MASS)}, 1e-6, 60.0, "richer"),
    "one": (1, {"rigidity": (0.8, 1.2)}, 1e-6, 10.0, "design"),
    "ei30": (5, {"rigidity": (0.7, 1.3)}, 1e-6, math.inf, "richer"),
    "ei50": (5, {"rigidity": (0.5, 1.5)}, 1e-6, math.inf, "richer"),
}


def where(point: dict[str, float]) -> str:
    return ", ".join(f"{k}={v:.4g}" for k, v in point.items())


def row(name: str) -> list[str]:
    modes, ranges, bar, t_bar, on = ROWS[name]
    model = armocp.ArmModel(PARAMS, modes=tuple(range(1, modes + 1)))
    problem = RestToRest(model, ANGLE, DURATION, robust_ranges=ranges, range_tolerance=bar)
    t0, c0 = time.perf_counter(), time.process_time()
    res = solve_rest_to_rest(problem)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    chk = res.range_check
    worst = chk.worst_richer if on == "richer" else chk.worst_design
    met = worst <= bar
    rounds = res.stats["range_rounds"]
    span = ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in ranges.items())
    check_time = res.stats.get("verification_time", 0.0)
    lines = [f"{name:5s} {modes} modes {span:40s} {len(chk.points):4d} pts  wall {wall:6.1f} s (cpu {cpu:6.1f}, loop "
             f"{res.stats['range_time'] - check_time:5.1f}, check {check_time:5.1f})  {res.status:13s} "
             f"design {chk.worst_design:.3g} m  richer {chk.worst_richer:.3g} m at {where(chk.worst_point)}  "
             f"points {len(chk.design_points)}  rounds {len(rounds)}  "
             f"bar {bar:g} m on {on}: {'met' if met else 'MISSED'}; time bar {t_bar:g} s: "
             f"{'met' if wall <= t_bar else 'MISSED'}"]
    if name in ("ei30", "ei50"):
        lo, hi = ranges["rigidity"]
        w_lo = first_mode(problem.range_model({"rigidity": lo}))[0]
        w_hi = first_mode(problem.range_model({"rigidity": hi}))[0]
        w = math.sqrt(w_lo * w_hi)
        for label, shaper in (("EI shaper", ei), ("ZVDD", zvdd)):
            A, t = shaper(w)
            base = armocp.cycloidal_torque(model, angle=ANGLE, duration=DURATION - t.max())
            torque = ShapedTorque(base, A, t)
            c = check_range(problem, torque)
            lines.append(f"      {label:9s} at {w:.3f} rad/s (band {w_lo:.3f}..{w_hi:.3f}): design "
                         f"{c.worst_design:.3g} m  richer {c.worst_richer:.3g} m at {where(c.worst_point)}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default=",".join(ROWS), help="comma-separated rows of " + ", ".join(ROWS))
    args = parser.parse_args()
    print(f"load {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} on {os.cpu_count()} cores")
    for name in args.rows.split(","):
        for line in row(name.strip()):
            print(line, flush=True)
    print(f"load {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
