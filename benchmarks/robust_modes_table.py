"""Robust designs on one and on five modes, checked on richer models over the whole error range.

    python benchmarks/robust_modes_table.py [--runs 5]

For each design (1 or 5 modes; uncertain EI x 0.80 ... 1.20, or uncertain base stiffness
S x 0.5 ... 2 at the paper's S = 1e6): one torque for the nominal model and the others
(EI: sixteen, every 0.025; S: eight; ``robust_measure="sum"``, solved by the default method, single
shooting, within ``SolverOptions(max_time=600)``), solved ``--runs`` times (wall times and statuses of
every run), then re-simulated (CVODES, rtol 1e-10, 5 s coast) on the richer models (design modes + 2)
at the points of the range (EI: 33, every 0.0125; S: 17), half of them between the design points,
beside the nominal design and the ZVD shaper. Prints markdown tables; asserts nothing.

Eight EI points (every 0.05) left 1.1-5.6 um between them on 5 modes: the torque zeroed each design
point and rang in between; sixteen hold the whole range (docs/guide/ocp.md).
"""

from __future__ import annotations

import argparse
import math
import time

import armocp
from armocp.ocp import RestToRest, SolverOptions, richer_model, solve_rest_to_rest, verify
from armocp.shaping import shaped_torque

ANGLE, DURATION = math.radians(22.5), 5.0
EI_DESIGN = tuple(round(0.8 + 0.025 * k, 4) for k in range(17) if k != 8)      # 1.0 is the nominal model
EI_CHECK = tuple(round(0.8 + 0.0125 * k, 5) for k in range(33))
S_DESIGN = (0.5, 0.6, 0.7, 0.85, 1.2, 1.4, 1.7, 2.0)
S_CHECK = tuple(round(0.5 * 4 ** (k / 16), 4) for k in range(17))


def varied(params: armocp.ArmParameters, kind: str, f: float) -> armocp.ArmParameters:
    return params.with_rigidity_error(f) if kind == "EI" else params.replace(S1=params.S1 * f, S2=params.S2 * f)


def study(n_modes: int, kind: str, runs: int) -> None:
    p = armocp.ArmParameters.paper()
    modes = tuple(range(1, n_modes + 1))
    nominal = armocp.ArmModel(p, modes)
    design = EI_DESIGN if kind == "EI" else S_DESIGN
    check = EI_CHECK if kind == "EI" else S_CHECK
    others = tuple(armocp.ArmModel(varied(p, kind, f), modes) for f in design)
    problem = RestToRest(nominal, ANGLE, DURATION, robust_models=others, robust_measure="sum")
    results = []
    for _ in range(runs):
        t0 = time.perf_counter()
        r = solve_rest_to_rest(problem, options=SolverOptions(max_time=600.0), richer_modes=0)
        results.append((time.perf_counter() - t0, r))
    times = [t for t, _ in results]
    r = results[-1][1]
    print(f"\n### {n_modes} mode(s), uncertain {kind}: {sum(x.success for _, x in results)} of {runs} runs solved, "
          f"{min(times):.1f}-{max(times):.1f} s each (max_time 600 s); {r.stats['method']}, peak torque "
          f"{r.stats['peak_torque']:.3f} N m")
    nom = solve_rest_to_rest(RestToRest(nominal, ANGLE, DURATION), richer_modes=0)
    zvd = shaped_torque(nominal, armocp.cycloidal_torque(nominal, ANGLE, DURATION), "zvd")
    rich_modes = richer_model(nominal).modes
    print(f"residual tip amplitude [m] on {len(rich_modes)}-mode models (design points marked *)")
    print(f"| {kind} x | ZVD | nominal optimal | robust optimal |\n|---|---|---|---|")
    worst = 0.0
    for f in check:
        m = armocp.ArmModel(varied(p, kind, f), rich_modes)
        row = [verify(RestToRest(m, ANGLE, zvd.duration), zvd).residual_tip_amplitude,
               verify(RestToRest(m, ANGLE, DURATION), nom.torque).residual_tip_amplitude,
               verify(RestToRest(m, ANGLE, DURATION), r.torque).residual_tip_amplitude]
        worst = max(worst, row[2])
        mark = "*" if any(abs(f - d) < 1e-9 for d in (*design, 1.0)) else ""
        print(f"| {f:g}{mark} | {row[0]:.2e} | {row[1]:.2e} | {row[2]:.2e} |", flush=True)
    verdict = "meets" if worst <= 1e-6 else f"misses by {worst / 1e-6:.2g}x"
    print(f"worst robust residual over the range: {worst:.2e} m ({verdict} the 1 um bar)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--modes", type=int, nargs="+", default=[1, 5])
    args = ap.parse_args()
    for n in args.modes:
        for kind in ("EI", "S"):
            study(n, kind, args.runs)


if __name__ == "__main__":
    main()
