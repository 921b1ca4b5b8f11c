"""The bundled problem closed_loop_adaptive through the command line, against its bars.

problems/closed_loop_adaptive.toml: five design modes, the plant with eleven (every mode a 5 ms loop can move),
payload + 50 %, EI - 20 %, 0.5 % modal damping the design lacks (fit_damping), a light second phase
(SECOND_PHASE_LIGHT), the default sensors, noise on, |T| <= 10 N m. The script runs
``armocp run closed_loop_adaptive`` and checks what the file promises:

- exit code 0, the task's files and a summary with the problem's name and only the task's sections;
- the plant's modes 1-11 and damping 0.005, the default noise, the fit of the damping and the light second phase;
- the fitted damping ratio within 0.004-0.006;
- both phases' loops stable on every mode they can move (modes 1-13 of the plant with EI - 20 %), each phase with
  its own analysis;
- the adaptive row within |T| <= 10 N m and on the angle to 1e-4 rad;
- at least 100x less tip vibration than the torque alone (``armocp.closed_loop.RESIDUAL_AFTER_DEFINITION``), and the
  printed table saying so.

It prints the figures and one line per bar, and exits 1 if one is missed. (This was a test of the suite; the suite
keeps the mechanism on one mode: tests/test_closed_loop_task.py, test_with_replan_at_the_task_adds_the_adaptive_loop_
and_what_it_identified, and tests/test_closed_loop_adaptive.py.)

Run: ``python benchmarks/closed_loop_adaptive_problem.py`` (``--out DIR`` keeps the result directory).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

from armocp.cli import main as cli_main
from armocp.problems import SUMMARY_SECTIONS, find_problem, load_problem

FILES = ("closed_loop.csv", "closed_loop.npz", "closed_loop.png", "summary.json")


def check(out: Path) -> int:
    t0 = time.perf_counter()
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = cli_main(["run", "closed_loop_adaptive", "--out", str(out), "--force"])
    printed = printed.getvalue()
    print(printed)
    print(f"armocp run closed_loop_adaptive: exit {code}, {time.perf_counter() - t0:.0f} s\n")
    bars: list[tuple[str, bool]] = [("exit code 0", code == 0)]
    if not (out / "summary.json").is_file():
        bars.append(("summary.json written", False))
    else:
        problem = load_problem(find_problem("closed_loop_adaptive"))
        summary = json.loads((out / "summary.json").read_text())
        c = summary["closed_loop"]
        a = c["adaptive"]
        first, second = c["loop_spillover_plant"], a["second_loop_spillover_plant"]
        rows = {r["configuration"]: r for r in c["rows"]}
        replan = rows.get("lqg_replan", {})
        print(f"fitted damping ratio {a['identified_damping_ratio']:.5f}; loops on modes 1-{first['modes'][-1]}: "
              f"max |z| {first['largest_pole_magnitude']:.6f} (first phase), {second['largest_pole_magnitude']:.6f} "
              f"(second); adaptive row: peak torque {replan.get('peak_torque', float('nan')):.4f} N m, final angle "
              f"error {replan.get('final_angle_error', float('nan')):.2e} rad; improvement {a['improvement']:.1f}x\n")
        bars += [
            ("the task's files", all((out / f).is_file() for f in FILES)),
            ("the summary names the problem and has only the task's sections",
             summary["problem"] == problem.name and summary["task"] == problem.task
             and set(summary) <= SUMMARY_SECTIONS[problem.task]),
            ("plant modes 1-11, damping 0.005", c["plant"]["modes"] == list(range(1, 12))
             and c["plant"]["damping_ratio"] == 0.005),
            ("default noise on", c["noise_std"] == {"hub_angle": 1e-6, "root_moment": 1e-3} and c["noise"] is True),
            ("identified, damping fitted, light second phase", a["status"] == "success" and a["fit_damping"] is True
             and a["second_weights"] == "light"),
            ("fitted damping within 0.004-0.006", 0.004 < a["identified_damping_ratio"] < 0.006),
            ("first phase stable on modes 1-13", first["stable"] and first["modes"] == list(range(1, 14))),
            ("second phase stable on modes 1-13, its own analysis", a["second_controller_status"] == "stable"
             and second["stable"] and second["modes"] == first["modes"]
             and second["largest_pole_magnitude"] != first["largest_pole_magnitude"]),
            ("adaptive row: |T| <= 10 N m, angle to 1e-4 rad", replan.get("peak_torque", 99.0) <= 10.0
             and abs(replan.get("final_angle_error", 1.0)) < 1e-4),
            ("at least 100x less tip vibration than the torque alone", a["improvement"] >= 100.0),
            ("the printed table says so", f"identify + re-plan leaves {a['improvement']:.3g} times less tip vibration"
             in printed and "On modes 1-13 the second phase is stable." in printed),
        ]
    for what, ok in bars:
        print(f"{'bar met' if ok else 'MISSED '}  {what}")
    return 0 if all(ok for _, ok in bars) else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="the result directory (default: a temporary one)")
    args = ap.parse_args()
    if args.out is not None:
        return check(args.out)
    with tempfile.TemporaryDirectory() as tmp:
        return check(Path(tmp) / "closed_loop_adaptive")


if __name__ == "__main__":
    sys.exit(main())
