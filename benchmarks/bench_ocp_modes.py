"""The rest-to-rest OCP against the number of modes: time and verified residuals, design and richer model.

The paper's case (22.5 deg in 5 s, Table 1, S1 = S2 = 1e6, min int T''^2 dt) designed on N = 1, 2,
3, 5, 8 modes by ``solve_rest_to_rest(RestToRest(model, angle, duration))`` with no method given
(the library's default), on a fresh model each run: the whole call (build, solve, verification on
the design model and on the richer model, design modes + 2), its parts, and both verified
residuals. Then the 5-mode design replayed on an 8-mode model, and minimum time under |T| <= 5 N m
designed on 5 modes, checked on 8 modes. Medians of repeated runs (the residuals are the same in
every run); prints, asserts nothing.

    python benchmarks/bench_ocp_modes.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import armocp
from armocp.ocp import RestToRest, minimum_time, solve_rest_to_rest, verify

ANGLE, DURATION = math.radians(22.5), 5.0
BARS = {3: 2.0, 5: 5.0, 8: 20.0}                 # the targets for the whole call [s]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="one run each, no minimum time")
    args = ap.parse_args()
    repeats = 1 if args.quick else 3
    p = armocp.ArmParameters.paper()
    armocp.linearize(armocp.ArmModel(p, (1,)), 0.0, hub="free")          # python-control imported before timing
    print(f"paper's case designed on N modes, default method, fresh model each run (median of {repeats})")
    print(f"{'N':>2s} {'method':44s} {'total [s]':>9s} {'bar':>5s} {'build':>6s} {'solve':>6s} {'verify':>6s} "
          f"{'richer':>6s} {'design resid [m]':>16s} {'richer resid [m]':>16s} {'peak T':>7s}")
    designs = {}
    for n in (1, 2, 3, 5, 8):
        runs = []
        for _ in range(repeats if n <= 5 else 1):
            t0 = time.perf_counter()
            model = armocp.ArmModel(p, tuple(range(1, n + 1)))
            r = solve_rest_to_rest(RestToRest(model, ANGLE, DURATION))
            runs.append((time.perf_counter() - t0, r))
        total = statistics.median(t for t, _ in runs)
        r = runs[-1][1]
        designs[n] = r
        st = r.stats
        bar = BARS.get(n)
        print(f"{n:2d} {st['method'][:44]:44s} {total:9.2f} {bar or '':>5} {st['construction_time']:6.2f} "
              f"{st['solve_time']:6.2f} {st['verification_time']:6.2f} {st.get('richer_verification_time', 0.0):6.2f} "
              f"{r.verification.residual_tip_amplitude:16.3e} {r.richer.residual_tip_amplitude:16.3e} "
              f"{st['peak_torque']:7.3f}" + (f"  {'met' if total <= bar else 'NOT met'}" if bar else ""))
    eight = armocp.ArmModel(p, tuple(range(1, 9)))
    v8 = verify(RestToRest(eight, ANGLE, DURATION), designs[5].torque)
    print(f"\n5-mode design on an 8-mode model: residual tip {v8.residual_tip_amplitude:.3e} m (bar 1e-7 m); on the "
          f"design model {designs[5].verification.residual_tip_amplitude:.3e} m (bar 1e-8 m)")
    if args.quick:
        return
    t0 = time.perf_counter()
    five = armocp.ArmModel(p, tuple(range(1, 6)))
    mt = minimum_time(five, ANGLE, 5.0, richer_modes=3)
    t = time.perf_counter() - t0
    print(f"\nminimum time, |T| <= 5 N m, designed on 5 modes: {mt.status}, t_f = {mt.final_time:.4f} s "
          f"(rigid bang-bang {2 * math.sqrt(ANGLE * p.rigid_inertia / 5.0):.4f} s), {t:.1f} s in all (bar 30 s); "
          f"residual tip {mt.verification.residual_tip_amplitude:.3e} m on 5 modes, "
          f"{mt.richer.residual_tip_amplitude:.3e} m on {len(mt.richer_modes)} modes (bar 1e-6 m), "
          f"peak torque {mt.stats['peak_torque']:.4f} N m")


if __name__ == "__main__":
    main()
