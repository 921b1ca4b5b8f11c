"""Campbell diagram speed: armocp (AD linearisation) against python-control's own ``linearize``.

200 hub speeds x 8 modes, flapwise arm (Psi = 90 deg), rigid base, prescribed hub speed (the
Wright 1982 case, hub radius 0). python-control linearises a numerical ``nlsys`` of the same
equations (the hand-written numpy right-hand side, ``armocp.numpy_rhs``, restricted to the arm
coordinates with the hub speed held) by finite differences; both sides then take eigenvalues.
Prints medians and the ratio, and the largest frequency difference between the two; asserts nothing.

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
from armocp.linear import campbell
from armocp.numpy_rhs import NumpyRHS


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    reps = 3 if args.quick else 5
    p = armocp.ArmParameters.paper(hub_radius=0.0, setting_angle=math.pi / 2, S1=math.inf, S2=math.inf)
    t0 = time.perf_counter()
    model = armocp.ArmModel(p, tuple(range(1, 9)))
    build_model = time.perf_counter() - t0
    speeds = np.linspace(0.0, 12.0 * p.beta, 200)
    t0 = time.perf_counter()
    campbell(model, speeds[:1])                        # first call builds the rotating-frame functions
    build_frame = time.perf_counter() - t0
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        res = campbell(model, speeds)
        times.append(time.perf_counter() - t0)
    ours = statistics.median(times)

    rhs = NumpyRHS(model)
    nq = model.n_modes

    def update(t, x, u, params):
        full = np.r_[0.0, x[:nq], params["Omega"], x[nq:]]
        M, f = rhs.mass_and_force(full, 0.0)
        qdd = np.linalg.solve(M[1:, 1:], f[1:])        # hub speed held: theta'' = 0
        return np.r_[x[nq:], qdd]

    sys = control.nlsys(update, None, states=2 * nq, inputs=1, outputs=2 * nq, params={"Omega": 0.0})
    theirs_t = []
    for _ in range(max(1, reps // 2)):
        t0 = time.perf_counter()
        w_pc = []
        for Om in speeds:
            lin = control.linearize(sys, np.zeros(2 * nq), [0.0], params={"Omega": float(Om)})
            lam = np.linalg.eigvals(lin.A)
            w_pc.append(np.sort(lam.imag[lam.imag > 0]))
        theirs_t.append(time.perf_counter() - t0)
    theirs = statistics.median(theirs_t)
    w_ours = np.sort(res.frequencies, axis=1)
    diff = np.abs(np.array(w_pc) - w_ours).max() / w_ours.max()
    print(f"model build {build_model:.3f} s, rotating-frame functions {build_frame:.3f} s (once per model)")
    print(f"armocp campbell: 200 speeds x 8 modes {ours:.3f} s (median of {reps})")
    print(f"python-control linearize (finite differences) + eig: {theirs:.3f} s")
    print(f"ratio python-control / armocp = {theirs / ours:.1f}x; largest frequency difference {diff:.1e} "
          "(relative to the largest frequency)")


if __name__ == "__main__":
    main()
