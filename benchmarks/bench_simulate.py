"""Simulation speed against the number of modes, and against scipy's LSODA at equal accuracy.

The paper's case (Table 1, Psi = 0, S1 = S2 = 1e6, cycloidal torque 22.5 deg in 5 s) to 10 s at
rtol 1e-8 (atol 1e-10, the defaults), for N = 1, 2, 3, 5, 8, 12 modes: the time of the whole
``simulate`` call including the integrator's build, and apart from it the model's build (a fresh
model each run); the default both interpreted (``ARMOCP_JIT=0``: its first uses, or a machine
without a C compiler) and on its compiled library (kept in the user's cache directory after the
first runs ever: armocp._compiled.library; the bars are read on this row; no compile runs beside
the timed runs),
CVODES's steps (None when the run restarted: its counters restart with it), right-hand-side and
Jacobian evaluations, with simulate's defaults (CVODES Adams; the Newton iterations on the node form
use the arm's Jacobian at rest, ``jacobian="rest"``, the exact one on the one-mode scalar form),
and the node form's runs with ``jacobian="exact"`` (interpreted) beside them. Then, at 5 modes, armocp
(Adams, and BDF with ``method="cvodes"``) against scipy ``solve_ivp`` (LSODA) on the
hand-written numpy right-hand side of the same equations (``armocp.numpy_rhs``), each run's tip
error measured against a reference at rtol 1e-12: the ratio at equal measured accuracy. And what
CasADi's own timers cost the one-mode run (two C ``clock()`` system calls around every call to the
right-hand side or its Jacobian, measured on this machine).
Medians of repeated runs; prints, asserts nothing.

    python benchmarks/bench_simulate.py [--quick]
"""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

import armocp
from armocp import _compiled
from armocp.numpy_rhs import NumpyRHS

ANGLE, DURATION, T_FINAL = math.radians(22.5), 5.0, 10.0
BARS = {1: 0.05, 5: 0.25, 8: 0.6}          # the issue's targets [s]


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _interpreted(on: bool) -> None:
    """Compiled libraries off (ARMOCP_JIT=0) or back to the default."""
    if on:
        os.environ[_compiled.ENV] = "0"
    else:
        os.environ.pop(_compiled.ENV, None)


def modes_table(repeats: int, sizes: tuple[int, ...]) -> None:
    p = armocp.ArmParameters.paper()
    print(f"simulate (default: CVODES Adams): paper's torque, {T_FINAL:g} s, rtol 1e-8; a fresh model each run, "
          f"its build timed apart; the simulate call includes the integrator's build (median of {repeats})")
    print(f"{'modes':>5s} {'eqs':>4s} {'Newton J':>8s} {'compiled':>8s} {'model [s]':>9s} {'simulate [s]':>12s} "
          f"{'bar [s]':>8s} {'steps':>7s} {'RHS evals':>10s} {'Jac evals':>10s} {'RHS [s]':>8s} {'Jac [s]':>8s} "
          f"{'residual tip [m]':>17s}")
    for n in sizes:
        modes = tuple(range(1, n + 1))
        scalar = armocp.ArmModel(p, modes).symbolic.__name__ == "SX"     # there "auto" is "exact"
        # the default interpreted (a first use, or no compiler), then on its kept library; the node
        # form with the exact Jacobian too (never compiled)
        variants = [("auto", True), ("auto", False)] + ([] if scalar else [("exact", True)])
        for jacobian, interpreted in variants:
            def run(modes=modes, jacobian=jacobian):
                t0 = time.perf_counter()
                model = armocp.ArmModel(p, modes)
                t1 = time.perf_counter()
                tr = armocp.simulate(model, armocp.cycloidal_torque(model, ANGLE, DURATION), T_FINAL, rtol=1e-8,
                                     jacobian=jacobian)
                return t1 - t0, time.perf_counter() - t1, model, tr
            _interpreted(interpreted)
            if not interpreted:                                 # fill the library cache first, if it is empty:
                for _ in range(_compiled.REUSE):                # the right-hand side's library, then the
                    run()                                       # energy's (one compile at a time), so that
                _compiled.wait()                                # none runs beside the timed runs
                run()
                _compiled.wait()
            k = repeats if n <= 8 else 1
            results = [run() for _ in range(k)]
            _interpreted(False)
            t_model = statistics.median(r[0] for r in results)
            t = statistics.median(r[1] for r in results)
            model, tr = results[-1][2], results[-1][3]
            st = tr.stats
            bar = BARS.get(n) if jacobian == "auto" and not interpreted else None
            resid = np.abs(tr.tip_deflection[tr.t >= DURATION]).max()
            print(f"{n:5d} {model.symbolic.__name__:>4s} {st['jacobian']:>8s} {'yes' if st['compiled'] else 'no':>8s} "
                  f"{t_model:9.3f} {t:12.3f} {bar if bar else '':>8} "
                  f"{st.get('nsteps', 'n/a'):>7} {st['rhs_evaluations']:10d} {st['jacobian_evaluations']:10d} "
                  f"{st.get('t_wall_daeF', math.nan):8.3f} {st.get('t_wall_jacF', math.nan):8.3f} {resid:17.4e}"
                  + (f"  {'met' if t <= bar else 'NOT met'}" if bar else ""))


def clock_cost(repeats: int = 5, n: int = 200_000) -> float:
    """The cost of one C ``clock()`` [s] on this machine (a ``clock_gettime`` system call for the process's
    CPU time, which no vDSO serves): CasADi times every call its integrators make to the right-hand side
    or its Jacobian with two of them (``ScopedTiming`` in ``OracleFunction::calc_function``, always on).
    Measured through ctypes, less the cost of calling an equally trivial C function (``labs``)."""
    libc = ctypes.CDLL(None)
    clock, labs = libc.clock, libc.labs
    labs.argtypes, labs.restype = [ctypes.c_long], ctypes.c_long

    def per_call(fn):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - t0) / n
    return statistics.median(per_call(clock) - per_call(lambda: labs(1)) for _ in range(repeats))


def timer_share(repeats: int) -> None:
    """What CasADi's per-call timers cost the one-mode run: calls x 2 clock() against the call's time."""
    p = armocp.ArmParameters.paper()
    c = clock_cost()
    runs = []
    for _ in range(repeats):
        model = armocp.ArmModel(p, (1,))
        t0 = time.perf_counter()
        tr = armocp.simulate(model, armocp.cycloidal_torque(model, ANGLE, DURATION), T_FINAL, rtol=1e-8)
        runs.append((time.perf_counter() - t0, tr.stats))
    t, st = statistics.median(r[0] for r in runs), runs[-1][1]
    calls = st["rhs_evaluations"] + st["jacobian_evaluations"]
    timers = 2 * c * calls
    print(f"\nCasADi's timers at 1 mode: clock() {c * 1e9:.0f} ns on this machine; {calls} calls to the right-hand side "
          f"and its Jacobian, two clock() each: {timers:.3f} s of the {t:.3f} s call ({100 * timers / t:.0f} %); "
          f"without them {t - timers:.3f} s (bar {BARS[1]:g} s)")


def scipy_run(rhs, rtol, atol, t_eval):
    pieces, x0 = [], np.zeros(rhs.model.n_states)
    for a, b in ((0.0, DURATION), (DURATION, T_FINAL)):
        te = t_eval[(t_eval >= a) & (t_eval <= b)]
        sol = solve_ivp(rhs, (a, b), x0, method="LSODA", rtol=rtol, atol=atol, t_eval=te)
        if not sol.success:
            raise RuntimeError(sol.message)
        x0 = sol.y[:, -1]
        pieces.append(sol.y if a == 0.0 else sol.y[:, 1:])
    return np.hstack(pieces)


def lsoda_comparison(repeats: int, n: int = 5) -> None:
    p = armocp.ArmParameters.paper()
    model = armocp.ArmModel(p, tuple(range(1, n + 1)))
    torque = armocp.cycloidal_torque(model, ANGLE, DURATION)
    t_eval = np.linspace(0.0, T_FINAL, 1001)
    ref = armocp.simulate(model, torque, T_FINAL, t_eval=t_eval, rtol=1e-12, atol=1e-14).tip_deflection
    err = lambda tip: float(np.abs(tip - ref).max() / np.abs(ref).max())  # noqa: E731
    ours = []
    for name, method, interpreted in (("armocp Adams", "cvodes_adams", False), ("armocp BDF", "cvodes", False),
                                      ("Adams interp.", "cvodes_adams", True)):
        _interpreted(interpreted)
        for r in (1e-8, 1e-9, 1e-10):
            t, tr = timed(lambda r=r, method=method: armocp.simulate(
                armocp.ArmModel(p, model.modes), torque, T_FINAL, t_eval=t_eval, rtol=r, atol=r * 1e-2, method=method),
                repeats)
            ours.append((name + ("" if interpreted or tr.stats["compiled"] else " (VM)"), r, t, err(tr.tip_deflection)))
        _interpreted(False)
    rhs = NumpyRHS(model, torque)
    theirs = []
    for r in (1e-8, 1e-9):
        t, x = timed(lambda r=r: scipy_run(rhs, r, r * 1e-2, t_eval), 1)
        theirs.append(("scipy LSODA", r, t, err(model.params.length * x[model.i_q].sum(axis=0))))
    print(f"\n{n} modes against scipy solve_ivp (LSODA, numpy right-hand side), tip error against rtol 1e-12")
    print(f"{'run':16s} {'rtol':>7s} {'time [s]':>9s} {'tip error':>10s}")
    for name, r, t, e in ours + theirs:
        print(f"{name:16s} {r:7.0e} {t:9.3f} {e:10.2e}")
    for name, r, t, e in theirs:
        match = [row for row in ours if row[3] <= e and "interp" not in row[0]]
        if match:
            b = min(match, key=lambda row: row[2])
            print(f"  {name} rtol {r:g} ({t:.2f} s, error {e:.1e}) / {b[0]} rtol {b[1]:g} ({b[2]:.3f} s, error {b[3]:.1e}): "
                  f"{t / b[2]:.1f}x (bar: >= 20x)")
        else:
            print(f"  {name} rtol {r:g}: no armocp run in the table is as accurate")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="one repeat, up to 8 modes, no LSODA")
    args = ap.parse_args()
    repeats = 1 if args.quick else 5
    modes_table(repeats, (1, 2, 3, 5, 8) if args.quick else (1, 2, 3, 5, 8, 12))
    timer_share(repeats)
    if not args.quick:
        lsoda_comparison(repeats)


if __name__ == "__main__":
    main()
