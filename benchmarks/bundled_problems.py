"""The bundled problems whose run is a study's figure, each run as ``armocp run NAME`` runs it, against its bars.

The test suite runs every other bundled problem file (tests/test_tasks.py, test_run_every_bundled_problem) and
checks the same things of it; these three take 40-60 s each on two cores, and what they add to the mechanism the
suite tests on small inputs is the figure at their size:

- ``robust_range``: EI anywhere within +- 20 % on five design modes; the torque meets the 1e-6 m bar at all 41
  points of the range on the design modes and on seven (the suite: the same task path on one mode and five points,
  tests/test_tasks.py test_a_range_design_reports_its_check_over_the_range; the design over a range,
  tests/test_robust_range.py; the design's own figures, benchmarks/bench_robust_range.py row ei20);
- ``payload_robust``: one torque for five payloads on five modes, 120 torque pieces, solved and below its residual
  tolerance (the suite: [robust] tip_masses on one mode, tests/test_tasks.py; the design beats the nominal one off
  nominal, tests/test_payload.py; between the design payloads, benchmarks/payload_robust_problem.py);
- ``mpc``: the predictive controller on the eleven-mode plant with payload + 50 %, EI - 20 % and 0.5 % damping:
  |T| <= 10 N m held, no QP failed, less tip vibration than the torque alone (the suite: the task on a one-mode design
  and a two-mode plant, tests/test_mpc.py test_the_task_runs_and_writes_its_files; the controller,
  tests/test_mpc.py; the per-step times, benchmarks/closed_loop_mpc.py).

For each: the task's files and a summary with the problem's name and only the task's sections, then the task's bars
(the checks tests/test_tasks.py makes of every bundled run of the same task). It prints the figures and one line per
bar, and exits 1 if one is missed.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bundled_problems.py [robust_range payload_robust mpc]``
(``--out DIR`` keeps the result directories; about 3 min on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from armocp.problems import SUMMARY_SECTIONS, find_problem, load_problem
from armocp.signals import RESIDUAL_DEFINITION
from armocp.tasks import run

NAMES = ("robust_range", "payload_robust", "mpc")
#: the files each task leaves (as tests/conftest.py check_bundled_run)
OUTPUTS = {"rest_to_rest": ("trajectory.csv", "trajectory.npz", "trajectory.png", "torque.csv", "comparison.png"),
           "mpc": ("mpc.csv", "mpc.npz", "mpc.png")}


def ocp_bars(summary: dict[str, Any], problem: Any, out: Path) -> list[tuple[str, bool]]:
    o = summary["ocp"]
    v = o["verification"]
    print(f"status {o['status']}; residual tip amplitude {v['residual_tip_amplitude_m']:.3e} m "
          f"(tolerance {problem.options['residual_tol']:g} m)")
    bars = [("solved", o["status"] == "solved"),
            ("the residual below the problem's residual_tol",
             v["residual_tip_amplitude_m"] < problem.options["residual_tol"]),
            ("the residual's definition", summary["residual_definition"] == RESIDUAL_DEFINITION)]
    ranged = bool(problem.options.get("robust", {}).get("ranges"))
    rc = summary.get("range_check")
    bars.append(("a range check exactly when the problem has a range", (rc is not None) == ranged))
    if rc is not None:
        print(f"range check: {len(rc['points'])} points, worst {rc['worst_m']:.3e} m (design modes "
              f"{rc['worst_design_m']:.3e}, richer {rc['worst_richer_m']:.3e}) at {rc['worst_point']}, "
              f"bar {rc['tolerance_m']:g} m")
        bars += [("the bar met over the range on the design modes and the richer model",
                  rc["met"] and rc["worst_m"] <= rc["tolerance_m"]),
                 ("41 points of the range checked", len(rc["points"]) == 41),
                 ("robust_range.png", (out / "robust_range.png").is_file())]
    return bars


def mpc_bars(summary: dict[str, Any]) -> list[tuple[str, bool]]:
    m = summary["mpc"]
    print(f"status {m['status']}; plant's peak torque {m['plant_peaks']['torque_Nm']:.4f} N m; QP failures "
          f"{m['controller']['failures']}; improvement {m['improvement']:.2f}x")
    return [("done", m["status"] == "done"), ("|T| <= 10 N m on the plant", m["plant_peaks"]["torque_Nm"] <= 10.0),
            ("no QP failed", m["controller"]["failures"] == 0),
            ("less tip vibration than the torque alone", m["improvement"] > 1.0)]


def check(name: str, out: Path) -> bool:
    path = find_problem(name)
    problem = load_problem(path)
    t0 = time.perf_counter()
    returned = run(problem, out, force=True)
    print(f"\n{name} ({problem.task}): {time.perf_counter() - t0:.0f} s")
    summary = json.loads((out / "summary.json").read_text())
    bars = [("the task's files", all((out / f).is_file() for f in OUTPUTS[problem.task])),
            ("the summary names the problem and has only the task's sections",
             summary["problem"] == problem.name and summary["task"] == problem.task == returned["task"]
             and set(summary) <= SUMMARY_SECTIONS[problem.task])]
    bars += ocp_bars(summary, problem, out) if problem.task == "rest_to_rest" else mpc_bars(summary)
    for what, ok in bars:
        print(f"{'bar met' if ok else 'MISSED '}  {what}")
    return all(ok for _, ok in bars)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=list(NAMES), metavar="NAME",
                    help=f"the bundled problems to run, of {', '.join(NAMES)} (default: all three)")
    ap.add_argument("--out", type=Path, help="a directory for the result directories (default: a temporary one)")
    args = ap.parse_args()
    unknown = sorted(set(args.names) - set(NAMES))
    if unknown:
        ap.error(f"names={unknown}: not one of this script's problems; allowed: {', '.join(NAMES)}")
    with tempfile.TemporaryDirectory() as tmp:
        root = args.out if args.out is not None else Path(tmp)
        met = [check(name, root / name) for name in args.names]
    return 0 if all(met) else 1


if __name__ == "__main__":
    sys.exit(main())
