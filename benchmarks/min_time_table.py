"""Minimum time for 22.5 deg against the torque bound, at the 1 um verified-residual bar.

    python benchmarks/min_time_table.py

Mode 1, the paper's base, 80 x Radau-5. For each bound: the rigid-body bang-bang time
2 sqrt(angle I / T_max) (a lower bound), the cycloid whose peak equals the bound, and
armocp.ocp.minimum_time (the shortest verified manoeuvre with residual < 1 um).
"""

from __future__ import annotations

import math
import time

import armocp
from armocp.ocp import minimum_time

ANGLE = math.radians(22.5)
BOUNDS = (2.5, 5.0, 7.5, 10.0, 15.0)


def main() -> list[dict]:
    model = armocp.ArmModel(armocp.ArmParameters.paper(), (1,))
    inertia = model.params.rigid_inertia
    print("bound [N m] | bang-bang [s] | cycloid [s] | minimum time [s] | verified residual [m] | angle error [rad] "
          "| peak torque [N m] | smoothing w | tries | wall [s]")
    print("---|---|---|---|---|---|---|---|---|---")
    rows = []
    for b in BOUNDS:
        t0 = time.perf_counter()
        r = minimum_time(model, ANGLE, b)
        wall = time.perf_counter() - t0
        v = r.verification
        w, tf, resid, _ = r.stats["smoothing"][-1]
        row = dict(bound=b, bang_bang=2 * math.sqrt(ANGLE * inertia / b), cycloid=math.sqrt(2 * math.pi * inertia * ANGLE / b),
                   t_min=tf, residual=resid, angle_error=v.final_angle_error, peak=r.stats["peak_torque"], w=w,
                   tries=len(r.stats["smoothing"]), status=r.status, wall=wall)
        rows.append(row)
        print(f"{b:g} | {row['bang_bang']:.4f} | {row['cycloid']:.4f} | {tf:.4f} | {resid:.2e} | {row['angle_error']:.1e} | "
              f"{row['peak']:.4f} | {w:g} | {row['tries']} ({r.status}) | {wall:.1f}", flush=True)
    return rows


if __name__ == "__main__":
    main()
