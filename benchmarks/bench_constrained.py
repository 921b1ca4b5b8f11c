"""The default method (single shooting) on issue 33's constrained cases: the paper's arm, 22.5 deg in 5 s, five modes.

Cases (each the whole call ``solve_rest_to_rest(problem)``: the solve, the front door's re-solves if any, the
verification on the design model and on seven modes):

* |tip| <= 10 mm;  |theta'| <= 0.12 rad/s;  |root moment| <= 80 % of the unconstrained optimum's verified peak;
  all three at once;
* from the state the paper's cycloidal torque reaches at t = 2.5 s (its torque and rate there as the start torque)
  to rest at 22.5 deg at t = 5 s (a 2.5 s problem): by ``start=(torque, 2.5)``, so that the seven-mode
  verification starts from the state the torque brings the seven-mode arm to (the physical check), and by the
  five-mode state as ``initial_state`` (what a design model's observer would know), where the seven-mode
  verification reads modes 6 and 7 as at rest.

Printed per case: the wall time (median of ``--repeat`` runs), the status, each constrained output's verified
extreme on five and on seven modes with when, and the residual tip amplitude on both. The bars: solved; on seven
modes each extreme within its bound + 1 % (|tip| <= 10.1 mm) and the residual <= 100 nm; the whole call <= 5 s.
The peak the root moment's bound is a fraction of is measured first, outside the timed calls.

    python benchmarks/bench_constrained.py [--repeat 3] [--only SUBSTRING]

BLAS runs on one thread, as the ``armocp`` command sets it (armocp's matrices are small). Exit status 1 when a bar
is missed.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate  # noqa: E402
from armocp.ocp import RestToRest, solve_rest_to_rest  # noqa: E402

ANGLE, DURATION = math.radians(22.5), 5.0
#: the bars
PEAK_MARGIN, RESIDUAL_BAR, TIME_BAR = 0.01, 100e-9, 5.0


def cases(model: ArmModel) -> list[tuple[str, RestToRest]]:
    free = solve_rest_to_rest(RestToRest(model, ANGLE, DURATION), richer_modes=0)
    tr = free.verification.trajectory
    inside = tr.t <= DURATION
    moment = 0.8 * float(np.abs(tr.outputs["root_moment"][inside]).max())
    print(f"unconstrained optimum (five modes): peak |tip| {np.abs(tr.tip_deflection[inside]).max() * 1e3:.3f} mm, "
          f"peak |theta'| {np.abs(tr.hub_speed[inside]).max():.4f} rad/s, peak |root moment| {moment / 0.8:.4f} N m "
          f"(80 %: {moment:.4f} N m)\n")
    paper = cycloidal_torque(model, ANGLE, DURATION)
    half = DURATION / 2
    x0 = simulate(model, paper, half, t_eval=[0.0, half], rtol=1e-11, atol=1e-14).x[:, -1]
    T0 = float(paper(np.array([half]))[0])
    dT0 = paper.amplitude * 2 * math.pi / DURATION * math.cos(2 * math.pi * half / DURATION)
    return [
        ("|tip| <= 10 mm", RestToRest(model, ANGLE, DURATION, constraints={"tip_deflection": 0.01})),
        ("|theta'| <= 0.12 rad/s", RestToRest(model, ANGLE, DURATION, constraints={"hub_speed": 0.12})),
        ("|root moment| <= 80 %", RestToRest(model, ANGLE, DURATION, constraints={"root_moment": moment})),
        ("all three", RestToRest(model, ANGLE, DURATION, constraints={"tip_deflection": 0.01, "hub_speed": 0.12,
                                                                       "root_moment": moment})),
        ("from the paper's state at 2.5 s (its own on 7 modes)", RestToRest(model, ANGLE, half, start=(paper, half))),
        ("from the 5-mode state at 2.5 s (7 modes: 6, 7 at rest)", RestToRest(model, ANGLE, half, initial_state=x0,
                                                                         initial_torque=(T0, dT0))),
    ]


def run(name: str, problem: RestToRest, repeat: int) -> bool:
    times, res = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = solve_rest_to_rest(problem)
        times.append(time.perf_counter() - t0)
    wall = statistics.median(times)
    ok = res.status == "solved" and wall <= TIME_BAR
    print(f"{name}: {wall:.2f} s (median of {repeat}: {', '.join(f'{t:.2f}' for t in times)}), {res.status}, "
          f"{res.stats.get('iterations')} iterations")
    if res.status != "solved":
        print(f"    {res.message}")
    for label, ver in (("5 modes", res.verification), ("7 modes", res.richer)):
        if ver is None:
            ok = False
            continue
        line = f"    {label}: residual {ver.residual_tip_amplitude:.3g} m"
        for chk in ver.constraints:
            bound = chk.upper if chk.extreme == chk.largest else chk.lower
            line += f"; {chk.name} {chk.extreme:.6g} {chk.unit} at t = {chk.t_extreme:.3f} s (bound {bound:.6g})"
            if label == "7 modes" and abs(chk.extreme) > abs(bound) * (1 + PEAK_MARGIN):
                ok = False
        print(line)
        if label == "7 modes" and ver.residual_tip_amplitude > RESIDUAL_BAR:
            ok = False
    print(f"    {'meets' if ok else 'MISSES'} the bars (solved; 7 modes: extremes within bound + 1 %, residual <= "
          f"100 nm; <= {TIME_BAR:g} s)\n")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", default="")
    args = ap.parse_args()
    model = ArmModel(ArmParameters.paper(), (1, 2, 3, 4, 5))
    missed = [name for name, pr in cases(model) if args.only in name and not run(name, pr, args.repeat)]
    if missed:
        print("bars missed: " + "; ".join(missed))
        return 1
    print("every bar met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
