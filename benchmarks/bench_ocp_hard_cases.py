"""Minimum time and the worst-case robust design on five modes, and the one-mode worst-case design over EI x 0.8 ... 1.2.

The three timing bars of issue 33 beside the collocation table (``bench_collocation.py``): each the whole call
(the solve, the verifications on the design and the richer model), the paper's arm.

* ``minimum_time`` on five modes under |T| <= 10 N m (the default method: single shooting's bisection);
* the worst-case robust design on five modes over EI x 0.9, 1.1 (single shooting; ``--collocation`` adds
  Collocation(40, 5) beside it);
* the one-mode worst-case design over EI x 0.8 ... 1.2 on eight models (the nominal and seven more), the same;
* the same with ``robust_target=None`` (the worst traded against the objective at ``robust_weight`` 1 alone, not
  driven to the default target of 1e-7 m), and with ``SingleShooting(robust_between=0)`` (the listed models alone,
  without the richer models between them that the worst case takes by default);
* for reference, the one-mode design on 120 torque pieces over seventeen models (every 0.025).

Printed: the wall time (and the process's CPU time, and the load average when it ended), the status, the
verified residual on the design model, on the richer model and the largest over the robust models, the peak torque,
for a worst-case design by single shooting its worst case (the residual its largest energy stands for) against
``robust_target``; for the
robust designs, after the timed call, the largest residual on the richer models (two more modes) of the robust
models and over a grid of the design's EI range (41 points, the richer model at each). Bars: 30 s, 30 s and 10 s
for the call, solved; for the one-mode designs also 1 um over the grid on the richer models. Exit 1 when one is
missed.

    python benchmarks/bench_ocp_hard_cases.py [--only SUBSTRING] [--collocation]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from armocp import ArmModel, ArmParameters  # noqa: E402
from armocp.ocp import (  # noqa: E402
    Collocation,
    RestToRest,
    SingleShooting,
    SolverOptions,
    minimum_time,
    richer_model,
    solve_rest_to_rest,
    verify,
)

ANGLE = math.radians(22.5)
#: points of the grid over a design's EI range on which it is checked on the richer model, and the bar there [m]
RANGE_POINTS, RANGE_BAR = 41, 1e-6


def robust(modes: tuple[int, ...], factors: tuple[float, ...], *, weight: float = 1.0) -> RestToRest:
    p = ArmParameters.paper()
    models = tuple(ArmModel(p.with_rigidity_error(f), modes) for f in factors)
    return RestToRest(ArmModel(p, modes), ANGLE, 5.0, robust_models=models, robust_measure="worst",
                      robust_weight=weight)


def cases(collocation: bool) -> list[tuple[str, float, float, object, RestToRest | None]]:
    """(name, bar on the call [s], bar over the range [m] or nan, the call, the robust problem or None)."""
    five = ArmModel(ArmParameters.paper(), (1, 2, 3, 4, 5))
    opts = SolverOptions(max_time=120.0)
    rob5 = robust((1, 2, 3, 4, 5), (0.9, 1.1))
    rob1 = robust((1,), (0.8, 0.85, 0.9, 0.95, 1.05, 1.1, 1.2))
    out = [("minimum time, five modes, |T| <= 10 N m", 30.0, math.nan,
            lambda: minimum_time(five, ANGLE, 10.0, options=opts), None)]
    methods = [("single shooting", SingleShooting())] + ([("collocation", Collocation(40, 5))] if collocation else [])
    for label, method in methods:
        out.append((f"worst-case robust, five modes, EI x 0.9, 1.1 ({label})", 30.0, math.nan,
                    lambda m=method: solve_rest_to_rest(rob5, m, options=opts), rob5))
    for label, method in methods:
        out.append((f"worst-case robust, one mode, EI x 0.8 ... 1.2 (8 models; {label})", 10.0, RANGE_BAR,
                    lambda m=method: solve_rest_to_rest(rob1, m, options=opts), rob1))
    # the same eight models at robust_weight 1 alone (no target), and without the richer models between the listed
    # ones (SingleShooting(robust_between=0): the listed models only, on the default 60 pieces)
    rob1w = dataclasses.replace(rob1, robust_target=None)
    out.append(("worst-case robust, one mode, EI x 0.8 ... 1.2 (8 models, robust_target=None: the weight alone; "
                "single shooting)", 10.0, RANGE_BAR,
                lambda: solve_rest_to_rest(rob1w, SingleShooting(), options=opts), rob1w))
    out.append(("worst-case robust, one mode, EI x 0.8 ... 1.2 (8 models, the listed ones only, robust_between=0; "
                "single shooting)", 10.0, RANGE_BAR,
                lambda: solve_rest_to_rest(rob1, SingleShooting(robust_between=0), options=opts), rob1))
    dense = robust((1,), tuple(float(f) for f in np.linspace(0.8, 1.2, 17) if abs(f - 1.0) > 1e-9))
    out.append(("worst-case robust, one mode, EI x 0.8 ... 1.2 (17 models, 120 pieces; single shooting)", 10.0,
                RANGE_BAR,
                lambda: solve_rest_to_rest(dense, SingleShooting(intervals=120), options=opts), dense))
    return out


def richer_residuals(problem: RestToRest, torque: object) -> tuple[float, float, float]:
    """The largest verified residual [m] on the robust models' richer models, and over RANGE_POINTS of the design's
    EI range on the richer model (with the EI factor where it is)."""
    p, modes = problem.model.params, problem.model.modes
    at_points = max(verify(RestToRest(richer_model(m), ANGLE, 5.0), torque).residual_tip_amplitude
                    for m in problem.robust_models)
    factors = [m.params.flexural_rigidity / p.flexural_rigidity for m in problem.robust_models] + [1.0]
    where = np.linspace(min(factors), max(factors), RANGE_POINTS)
    grid = [verify(RestToRest(richer_model(ArmModel(p.with_rigidity_error(float(f)), modes)), ANGLE, 5.0),
                   torque).residual_tip_amplitude for f in where]
    k = int(np.argmax(grid))
    return at_points, grid[k], float(where[k])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="the cases whose name contains this")
    ap.add_argument("--collocation", action="store_true", help="also the robust designs by Collocation(40, 5)")
    args = ap.parse_args()
    ok = True
    for name, bar, range_bar, call, problem in cases(args.collocation):
        if args.only not in name:
            continue
        t0, c0 = time.perf_counter(), time.process_time()
        res = call()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        ver, rich = res.verification, res.richer
        worst = max((v.residual_tip_amplitude for v in res.robust), default=math.nan)
        met = res.status == "solved" and wall <= bar
        line = (f"{name}: {wall:.2f} s (CPU {cpu:.2f} s; bar {bar:g} s), {res.status}, final time {res.final_time:.4g} s; "
                f"residual design {ver.residual_tip_amplitude if ver else math.nan:.3g} m, richer "
                f"{rich.residual_tip_amplitude if rich else math.nan:.3g} m, worst robust model {worst:.3g} m; peak "
                f"torque {res.stats.get('peak_torque', math.nan):.3f} N m")
        if "robust_target" in res.stats:
            line += (f"; the worst case at {res.stats['worst_case_residual']:.3g} m (robust_target "
                     f"{res.stats['robust_target']}, met: {res.stats['robust_target_met']})")
        if problem is not None and ver is not None:
            at_points, over, where = richer_residuals(problem, res.torque)
            line += (f"; on the richer models: worst robust model {at_points:.3g} m, over the EI range "
                     f"{over:.3g} m (at EI x {where:.4g})")
            if math.isfinite(range_bar):
                line += f" (bar {range_bar:g} m)"
                met &= over <= range_bar
        ok &= met
        load = os.getloadavg()[0]
        print(f"{line}; {res.stats.get('method', '')}; load {load:.1f}; {'meets the bar' if met else 'MISSES the bar'}",
              flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
