"""The bundled problems whose run is a study's figure, each run as ``armocp run NAME`` runs it, against its bars.

The test suite runs every other bundled problem file (tests/test_tasks.py, test_run_every_bundled_problem) and
checks the same things of it; these four take 25-60 s each on two cores, and what they add to the mechanism the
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
  tests/test_mpc.py; the per-step times, benchmarks/closed_loop_mpc.py);
- ``closed_loop``: the three-mode design's torque and DAMPING_FIRST loop on the five-mode plant with EI - 20 % and
  0.2 % damping, noise on, |T| <= 10 N m: the controller and the loop stable, the LQR/Kalman loop and the collocated
  loop stable on every mode the 5 ms loop can move (modes 1-11: the plant's damping keeps them), the four rows
  within the torque bound, more than 10x less tip vibration than the torque alone, the written summary's units and
  noise (the suite: the task's path, its files and summary on a one-mode design and plant,
  tests/test_closed_loop_task.py test_a_loop_that_grows_only_in_modes_the_plant_leaves_out_is_reported_and_exits_1
  and test_a_sweep_over_the_closed_loop_task_records_each_rows_figures; the loops on the acceptance plants,
  tests/test_closed_loop.py; the residuals over seeds, benchmarks/closed_loop_collocated.py).

For each: the task's files and a summary with the problem's name and only the task's sections, then the task's bars
(the checks tests/test_tasks.py makes of every bundled run of the same task). It prints the figures and one line per
bar, and exits 1 if one is missed.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bundled_problems.py [robust_range payload_robust mpc closed_loop]``
(``--out DIR`` keeps the result directories; about 4 min on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from armocp.problems import SUMMARY_SECTIONS, find_problem, load_problem
from armocp.signals import RESIDUAL_DEFINITION
from armocp.tasks import run

NAMES = ("robust_range", "payload_robust", "mpc", "closed_loop")
#: the files each task leaves (as tests/conftest.py check_bundled_run)
OUTPUTS = {"rest_to_rest": ("trajectory.csv", "trajectory.npz", "trajectory.png", "torque.csv", "comparison.png"),
           "mpc": ("mpc.csv", "mpc.npz", "mpc.png"),
           "closed_loop": ("closed_loop.csv", "closed_loop.npz", "closed_loop.png")}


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


def closed_loop_bars(summary: dict[str, Any]) -> list[tuple[str, bool]]:
    c = summary["closed_loop"]
    rows = {r["configuration"]: r for r in c["rows"]}
    sp, col = c["loop_spillover_plant"], c["collocated"]
    print(f"status {c['status']}; controller {c['controller_status']}; on modes {sp['modes'][0]}-{sp['modes'][-1]} "
          f"growth rate {sp['growth_rate_per_s']:.3g} /s (LQR/Kalman), collocated stable "
          f"{col['loop_spillover_plant']['stable']}; improvement {c['improvement']:.2f}x (collocated "
          f"{col['improvement']:.2f}x); peak torques " + ", ".join(f"{k} {r['peak_torque']:.4f}" for k, r in rows.items()))
    return [("done, the controller and the loop stable",
             c["status"] == "done" and c["controller_status"] == "stable" and c["loop"]["stable"]),
            ("the plant's 0.2 % damping", c["plant"]["damping_ratio"] == 0.002),
            ("the LQR/Kalman loop stable on modes 1-11 (every mode the 5 ms loop can move)",
             sp["modes"] == list(range(1, 12)) and sp["stable"] and sp["growth_rate_per_s"] < 0),
            ("the collocated loop stable on modes 1-11",
             col["loop_spillover_plant"]["modes"] == list(range(1, 12)) and col["loop_spillover_plant"]["stable"]),
            ("the four rows", set(rows) == {"feedforward", "pd", "lqg", "collocated"}),
            ("|T| <= 10 N m in the LQR/Kalman row", rows["lqg"]["peak_torque"] <= 10.0 + 1e-9),
            ("the ratios are the rows'",
             math.isclose(c["improvement"], rows["feedforward"]["residual_tip"] / rows["lqg"]["residual_tip"],
                          rel_tol=1e-6)
             and math.isclose(col["improvement"],
                              rows["feedforward"]["residual_tip"] / rows["collocated"]["residual_tip"], rel_tol=1e-6)),
            ("more than 10x less tip vibration than the torque alone", c["improvement"] > 10.0),
            ("the summary's units and sensor noise", c["units"]["residual_tip"] == "m"
             and c["noise_std"] == {"hub_angle": 1e-6, "root_moment": 1e-3}
             and c["noise_std_units"] == {"hub_angle": "rad", "root_moment": "N m"}
             and c["pd"]["encoder_noise_std_rad"] == 1e-6),
            ("a finite phase margin", math.isfinite(c["loop"]["phase_margin_deg"]))]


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
    if problem.task == "rest_to_rest":
        bars += ocp_bars(summary, problem, out)
    elif problem.task == "closed_loop":
        bars += closed_loop_bars(summary)
    else:
        bars += mpc_bars(summary)
    for what, ok in bars:
        print(f"{'bar met' if ok else 'MISSED '}  {what}")
    return all(ok for _, ok in bars)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=list(NAMES), metavar="NAME",
                    help=f"the bundled problems to run, of {', '.join(NAMES)} (default: all four)")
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
