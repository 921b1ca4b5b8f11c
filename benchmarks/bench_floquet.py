"""Floquet analysis speed on the paper's anisotropic base: time per hub speed, and the route it replaced.

The case of the bundled problem ``floquet_anisotropic_base`` (Table 1 with S1 = 100, S2 = 1e6,
mode 1, prescribed hub, its four speeds; ``--speeds`` takes others, e.g. the 18 of
benchmarks/floquet_map.py), at ``floquet``'s default tolerances (rtol 1e-10, atol 1e-12: what the task
runs). For each speed: the first call on a fresh model (the rotating-frame ODE and the shooting
integrators are built then, once per model), the median of repeated calls, the Newton iterations
and the largest multiplier. ``--old`` also runs the route this replaced (the state and its n x n
variational equations integrated together by CVODES BDF for every Newton shot, one integrator built
per call; kept below as ``old_floquet``) once per speed and prints the ratio and the difference of
the largest multipliers. Prints a table; asserts nothing.

``--modes N`` runs the model on modes 1..N, and ``--continue`` times each speed after the first
followed from the previous speed's orbit (``floquet(..., start=previous)``: natural continuation in the
hub speed, what ``floquet_sweep`` also does; on three modes shooting from rest finds no orbit at 7.5,
10 and 20 rad/s; docs/guide/linear.md).

    python benchmarks/bench_floquet.py [--reps 5] [--old] [--speeds 0.1 0.16 ...] [--modes 3 --continue]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import casadi as ca
import numpy as np

import armocp
from armocp.errors import AnalysisError
from armocp.linear import floquet
from armocp.problems import find_problem, load_problem

PROBLEM = "floquet_anisotropic_base"


def old_floquet(model: armocp.ArmModel, Om: float, hub: str, rtol: float = 1e-10, atol: float = 1e-12,
                max_newton: int = 20) -> float:
    """armocp 0.1.0's floquet (before bench_floquet.py existed): the largest |multiplier|, nan without an orbit."""
    from armocp.linear.frame import _frame, _solve_equilibrium

    fr = _frame(model, hub)
    period = math.pi / Om
    n, n2 = fr.n, 2 * fr.n
    z, Z, t = ca.SX.sym("z", n2), ca.SX.sym("Z", n2, n2), ca.SX.sym("t")
    zd = fr.ode(z, 0.0, Om, t)
    F = ca.integrator("floquet", "cvodes", {"x": ca.vertcat(z, ca.vec(Z)), "t": t,
                                            "ode": ca.vertcat(zd, ca.vec(ca.mtimes(ca.jacobian(zd, z), Z)))},
                      0.0, period, {"reltol": rtol, "abstol": atol, "max_num_steps": 10**7})
    x = np.zeros(n2)
    try:
        x[:n] = _solve_equilibrium(fr, Om, np.zeros(n))
    except AnalysisError:
        pass
    fixed = {fr.i_phi} | ({n + fr.i_phi} if hub == "prescribed" else set())
    free = [i for i in range(n2) if i not in fixed]
    eye = np.eye(n2).ravel(order="F")

    def shoot(x0):
        out = np.array(F(x0=np.r_[x0, eye])["xf"]).ravel()
        return out[:n2] - x0, out[n2:].reshape((n2, n2), order="F")

    r, Mo = shoot(x)
    for _ in range(max_newton):
        if np.abs(r).max() <= 1e-10 * max(1e-3, np.abs(x).max()):
            break
        step = np.zeros(n2)
        step[free] = np.linalg.lstsq((Mo - np.eye(n2))[:, free], -r, rcond=None)[0]
        for _ in range(20):
            r_new, Mo_new = shoot(x + step)
            if np.abs(r_new).max() < np.abs(r).max():
                break
            step *= 0.5
        x, r, Mo = x + step, r_new, Mo_new
    else:
        return math.nan
    return float(np.abs(np.linalg.eigvals(Mo)).max())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5, help="repeated calls per speed (median)")
    ap.add_argument("--old", action="store_true", help="also time the replaced route (slow: up to a minute a speed)")
    ap.add_argument("--speeds", type=float, nargs="+", help="hub speeds [rad/s] (default: the problem file's)")
    ap.add_argument("--modes", type=int, help="modes 1..N (default: the problem file's)")
    ap.add_argument("--continue", dest="follow", action="store_true",
                    help="each speed after the first followed from the previous speed's orbit")
    args = ap.parse_args()
    problem = load_problem(find_problem(PROBLEM))
    speeds = args.speeds or problem.options["speeds"]
    hub = problem.options["hub"]
    modes = tuple(range(1, args.modes + 1)) if args.modes else problem.modes

    def fresh() -> armocp.ArmModel:
        return armocp.ArmModel(problem.params, modes)

    print(f"{PROBLEM}: S1 = {problem.params.S1:g}, S2 = {problem.params.S2:g}, modes {modes}, {hub} hub, "
          f"rtol 1e-10, atol 1e-12, median of {args.reps}" + ("; each speed followed from the previous one's orbit"
                                                              if args.follow else ""))
    head = f"{'Omega':>7} | {'first call':>10} | {'median':>8} | {'newton':>6} | {'max |mu|':>14} | {'growth':>10}"
    if args.old:
        head += f" | {'old route':>9} | {'ratio':>6} | {'|d max mu|':>10}"
    print(head + "\n" + "-" * len(head))
    t0 = time.perf_counter()
    model = fresh()
    build = time.perf_counter() - t0
    medians, previous = [], None
    for i, Om in enumerate(speeds):
        first_model = model if i == 0 else fresh()
        start = previous if args.follow else None
        times, res = [], None
        for k in range(args.reps + 1):
            t0 = time.perf_counter()
            try:
                res = floquet(first_model if k == 0 else model, Om, hub, start=start)
            except AnalysisError:
                res = None
            times.append(time.perf_counter() - t0)
        previous = res if res is not None else previous
        med = statistics.median(times[1:])
        medians.append(med)
        mu = res.max_multiplier if res is not None else math.nan
        growth = math.log(mu) * Om / math.pi if res is not None else math.nan
        row = (f"{Om:7.3g} | {times[0]:9.3f}s | {med:7.3f}s | {res.newton_iterations if res else '-':>6} | "
               f"{mu:14.10f} | {growth:+10.3e}")
        if args.old:
            t0 = time.perf_counter()
            mu_old = old_floquet(fresh(), Om, hub)
            old = time.perf_counter() - t0
            row += f" | {old:8.2f}s | {old / med:5.1f}x | {abs(mu - mu_old):10.1e}"
        print(row, flush=True)
    print(f"model build {build:.3f} s; per speed: median {statistics.median(medians):.3f} s, largest {max(medians):.3f} s")


if __name__ == "__main__":
    main()
