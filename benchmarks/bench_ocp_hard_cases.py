"""Minimum time and the worst-case robust design on five modes, and the one-mode worst-case design over EI x 0.8 ... 1.2.

The three timing bars of issue 33 beside the collocation table (``bench_collocation.py``): each the whole call
(the solve, the verifications on the design and the richer model), the paper's arm.

* ``minimum_time`` on five modes under |T| <= 10 N m (the default method: single shooting's bisection);
* the worst-case robust design on five modes over EI x 0.9, 1.1 (collocation, the default for the worst case);
* the one-mode worst-case design over EI x 0.8 ... 1.2 on eight models (the nominal and seven more).

Printed: the wall time, the status, the verified residual on the design model, on the richer model and the
largest over the robust models. Bars: 30 s, 30 s and 10 s; exit 1 when one is missed.

    python benchmarks/bench_ocp_hard_cases.py [--only SUBSTRING]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from armocp import ArmModel, ArmParameters  # noqa: E402
from armocp.ocp import RestToRest, SolverOptions, minimum_time, solve_rest_to_rest  # noqa: E402

ANGLE = math.radians(22.5)


def robust(modes: tuple[int, ...], factors: tuple[float, ...]) -> RestToRest:
    p = ArmParameters.paper()
    models = tuple(ArmModel(p.with_rigidity_error(f), modes) for f in factors)
    return RestToRest(ArmModel(p, modes), ANGLE, 5.0, robust_models=models, robust_measure="worst")


def cases() -> list[tuple[str, float, object]]:
    five = ArmModel(ArmParameters.paper(), (1, 2, 3, 4, 5))
    opts = SolverOptions(max_time=120.0)
    return [
        ("minimum time, five modes, |T| <= 10 N m", 30.0,
         lambda: minimum_time(five, ANGLE, 10.0, options=opts)),
        ("worst-case robust, five modes, EI x 0.9, 1.1", 30.0,
         lambda: solve_rest_to_rest(robust((1, 2, 3, 4, 5), (0.9, 1.1)), options=opts)),
        ("worst-case robust, one mode, EI x 0.8 ... 1.2 (8 models)", 10.0,
         lambda: solve_rest_to_rest(robust((1,), (0.8, 0.85, 0.9, 0.95, 1.05, 1.1, 1.2)), options=opts)),
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="the cases whose name contains this")
    args = ap.parse_args()
    ok = True
    for name, bar, call in cases():
        if args.only not in name:
            continue
        t0 = time.perf_counter()
        res = call()
        wall = time.perf_counter() - t0
        ver, rich = res.verification, res.richer
        worst = max((v.residual_tip_amplitude for v in res.robust), default=math.nan)
        met = res.status == "solved" and wall <= bar
        ok &= met
        print(f"{name}: {wall:.2f} s (bar {bar:g} s), {res.status}, final time {res.final_time:.4g} s; residual "
              f"design {ver.residual_tip_amplitude if ver else math.nan:.3g} m, richer "
              f"{rich.residual_tip_amplitude if rich else math.nan:.3g} m, worst robust model {worst:.3g} m; "
              f"{res.stats.get('method', '')}; {'meets the bar' if met else 'MISSES the bar'}", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
