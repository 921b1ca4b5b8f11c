"""Simulation speed: armocp (CasADi CVODES) against scipy solve_ivp with a hand-written numpy RHS.

The paper's case (Table 1, Psi = 0, S1 = S2 = 1e6, mode 1, cycloidal torque 22.5 deg in 5 s)
to 10 s. Both sides integrate the same equations (armocp.numpy_rhs is the hand-written
projection form, checked against the CasADi model in tests/test_model.py) in two pieces split
at the end of the manoeuvre, at the same tolerances; the error of each run is measured against
a reference at rtol 1e-12. Prints medians of repeated runs and the ratios; asserts nothing.

    python benchmarks/bench_simulate.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

import armocp
from armocp.numpy_rhs import NumpyRHS


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def scipy_run(rhs, method, rtol, atol, t_eval):
    pieces = []
    x0 = np.zeros(rhs.model.n_states)
    for a, b in ((0.0, 5.0), (5.0, 10.0)):
        te = t_eval[(t_eval >= a) & (t_eval <= b)]
        sol = solve_ivp(rhs, (a, b), x0, method=method, rtol=rtol, atol=atol, t_eval=te)
        if not sol.success:
            raise RuntimeError(sol.message)
        x0 = sol.y[:, -1]
        pieces.append(sol.y if a == 0.0 else sol.y[:, 1:])
    return np.hstack(pieces)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no Radau")
    args = ap.parse_args()
    rep_fast, rep_slow = (3, 1) if args.quick else (7, 3)

    p = armocp.ArmParameters.paper()
    build1, model = timed(lambda: armocp.ArmModel(p, (1,)), rep_fast)
    build5, _ = timed(lambda: armocp.ArmModel(p, (1, 2, 3, 4, 5)), rep_fast)
    torque = armocp.cycloidal_torque(model, math.radians(22.5), 5.0)
    t_eval = np.linspace(0.0, 10.0, 1001)
    ref = armocp.simulate(model, torque, 10.0, t_eval=t_eval, rtol=1e-12, atol=1e-14, method="cvodes_adams")
    tip_ref = ref.tip_deflection

    def error(x):
        tip = 3.0 * x[model.i_q.start]
        return float(np.abs(tip - tip_ref).max() / np.abs(tip_ref).max())

    rows = []
    for method in ("cvodes", "cvodes_adams"):
        for r in (1e-8, 3e-9, 1e-9, 1e-10):
            t, tr = timed(lambda m=method, r=r: armocp.simulate(model, torque, 10.0, t_eval=t_eval, rtol=r,
                                                                atol=r * 1e-2, method=m), rep_fast)
            rows.append((f"armocp {method}", r, t, error(tr.x)))
    rhs = NumpyRHS(model, torque)
    scipy_methods = ["LSODA"] if args.quick else ["LSODA", "Radau"]
    for method in scipy_methods:
        for r in (1e-8, 1e-9):
            if method == "Radau" and r < 1e-8:
                continue
            t, x = timed(lambda m=method, r=r: scipy_run(rhs, m, r, r * 1e-2, t_eval), rep_slow)
            rows.append((f"scipy {method}", r, t, error(x)))

    print(f"model build: 1 mode {1e3 * build1:.1f} ms, 5 modes {1e3 * build5:.1f} ms (median of {rep_fast})")
    print(f"{'run':22s} {'rtol':>7s} {'time [s]':>9s} {'tip error':>10s}")
    for name, r, t, e in rows:
        print(f"{name:22s} {r:7.0e} {t:9.4f} {e:10.2e}")
    ours = [row for row in rows if row[0].startswith("armocp")]
    theirs = [row for row in rows if row[0].startswith("scipy")]
    same = {row[0]: row for row in theirs if row[1] == 1e-8}
    print(f"ratio at rtol 1e-8 (same tolerance): LSODA / armocp cvodes = {same['scipy LSODA'][2] / ours[0][2]:.1f}x")
    print("ratio at equal accuracy (each scipy run against the fastest armocp run with no larger error):")
    for name, r, t, e in theirs:
        match = [row for row in ours if row[3] <= e]
        if match:
            b = min(match, key=lambda row: row[2])
            print(f"  {name} rtol {r:g} ({t:.3f} s, error {e:.2e}) / {b[0]} rtol {b[1]:g} ({b[2]:.3f} s): {t / b[2]:.1f}x")
        else:
            print(f"  {name} rtol {r:g}: no armocp run in this table is as accurate")

if __name__ == "__main__":
    main()
