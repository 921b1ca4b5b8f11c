"""Campbell diagram speed: armocp (AD linearisation) against python-control's own ``linearize``.

200 hub speeds x 8 modes, flapwise arm (Psi = 90 deg), rigid base, prescribed hub speed (the
Wright 1982 case, hub radius 0). python-control linearises a numerical ``nlsys`` of the same
equations (the hand-written numpy right-hand side, ``armocp.numpy_rhs``, restricted to the arm
coordinates with the hub speed held) by finite differences; both sides then take eigenvalues.

What a user pays for a fresh model is the headline: ``campbell`` on a model just built (the
rotating frame's functions are built inside that first call) -- and, separately, the model build,
the rotating-frame build and a sweep on a model that has its frame. A second table splits a sweep
into its stages. Prints medians of repeated runs, the ratios and the largest frequency difference
between the two sides; asserts nothing.

    python benchmarks/bench_campbell.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import control
import numpy as np

import armocp
from armocp.linear import RotatingFrame, campbell
from armocp.numpy_rhs import NumpyRHS


def median_time(fn, reps):
    times, out = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def stages(model, speeds, reps):
    """Median time of each stage of a sweep on a model that has its rotating frame [s]."""
    from armocp.linear.campbell_diagram import _reduced
    from armocp.linear.frame import _frame, _solve_equilibria

    fr = _frame(model, "prescribed")
    t_eq, (_, blocks) = median_time(lambda: _solve_equilibria(fr, speeds), reps)
    t_ss, (A, _) = median_time(lambda: fr._linearisations(blocks), reps)
    t_eig, _ = median_time(lambda: np.linalg.eig(_reduced(A, fr)[0]), reps)
    t_all, _ = median_time(lambda: campbell(model, speeds), reps)
    return {"equilibria (batched Newton, mapped second-order blocks)": t_eq, "state spaces (batched solve)": t_ss,
            "eig (batched)": t_eig, "mode selection and MAC assignment (the rest)": t_all - t_eq - t_ss - t_eig}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    reps = 3 if args.quick else 7
    p = armocp.ArmParameters.paper(hub_radius=0.0, setting_angle=math.pi / 2, S1=math.inf, S2=math.inf)
    modes = tuple(range(1, 9))
    speeds = np.linspace(0.0, 12.0 * p.beta, 200)

    totals, firsts, builds = [], [], []
    for _ in range(reps):                              # a fresh model each time: what a user pays
        t0 = time.perf_counter()
        model = armocp.ArmModel(p, modes)
        t1 = time.perf_counter()
        campbell(model, speeds)
        t2 = time.perf_counter()
        totals.append(t2 - t0)
        firsts.append(t2 - t1)
        builds.append(t1 - t0)
    total, fresh, build_model = (statistics.median(v) for v in (totals, firsts, builds))
    build_frame, _ = median_time(lambda: RotatingFrame(model, "prescribed"), reps)
    campbell(model, speeds[:1])                        # the model keeps its frame from here on
    sweep, res = median_time(lambda: campbell(model, speeds), reps)

    rhs = NumpyRHS(model)
    nq = model.n_modes

    def update(t, x, u, params):
        full = np.r_[0.0, x[:nq], params["Omega"], x[nq:]]
        M, f = rhs.mass_and_force(full, 0.0)
        qdd = np.linalg.solve(M[1:, 1:], f[1:])        # hub speed held: theta'' = 0
        return np.r_[x[nq:], qdd]

    sys = control.nlsys(update, None, states=2 * nq, inputs=1, outputs=2 * nq, params={"Omega": 0.0})

    def theirs_sweep():
        w = []
        for Om in speeds:
            lin = control.linearize(sys, np.zeros(2 * nq), [0.0], params={"Omega": float(Om)})
            lam = np.linalg.eigvals(lin.A)
            w.append(np.sort(lam.imag[lam.imag > 0]))
        return np.array(w)

    theirs, w_pc = median_time(theirs_sweep, max(1, reps // 2))
    diff = np.abs(w_pc - np.sort(res.frequencies, axis=1)).max() / res.frequencies.max()

    print(f"Campbell diagram, {speeds.size} speeds x {nq} modes (flapwise, rigid base, prescribed hub), "
          f"medians of {reps} runs")
    print(f"  armocp, fresh model (ArmModel + campbell)   {total:7.3f} s   (the first in this process: {totals[0]:.3f} s)")
    print(f"    campbell on a fresh model (frame built)  {fresh:7.3f} s")
    print(f"    ArmModel build                           {build_model:7.3f} s")
    print(f"    RotatingFrame build                      {build_frame:7.3f} s")
    print(f"    sweep on a model with its frame          {sweep:7.3f} s")
    print(f"  python-control linearize (finite differences) + eig: {theirs:.3f} s (median of {max(1, reps // 2)})")
    print(f"  ratio python-control / armocp: fresh model {theirs / total:.1f}x, sweep {theirs / sweep:.1f}x; "
          f"largest frequency difference {diff:.1e} (relative to the largest frequency)")
    print("stages of a sweep (medians):")
    for name, t in stages(model, speeds, reps).items():
        print(f"    {name:56s} {t * 1e3:7.1f} ms")


if __name__ == "__main__":
    main()
