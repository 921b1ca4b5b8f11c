"""A matrix of rest-to-rest problems, each solved with the library's defaults and verified on a richer model.

Angles 5-180 deg, durations 1-10 s, setting angles 0-90 deg, base stiffness from S = 100 to a rigid
base, anisotropic bases, 1-5 modes (the first design model), with and without torque bounds, some
infeasible by construction. Every case is ``solve_converged(RestToRest(model, angle, duration,
torque_bound=...), residual_tol=1e-6, options=SolverOptions(max_time=...))`` with no method
given: a design on the case's modes, verified on two more, and modes added while the richer
model's residual is above 1 um. A case passes when it is solved and verified <= 1 um on its
richer model, or when it returns an honest status (infeasible, not converged, ...) whose message
names the cause (an infeasible case must say infeasible); its wall time is reported against its
max_time (each NLP's iterations stop at max_time; the verifications run after).

    python benchmarks/ocp_matrix.py [--quick]          (prints the table that docs/guide/ocp.md keeps)

``CASES`` is imported by tests/test_ocp_matrix.py, which runs a fast subset.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import armocp
from armocp.ocp import RestToRest, SolverOptions, solve_converged

BAR = 1e-6          # [m] on the richer model


@dataclasses.dataclass(frozen=True)
class Case:
    """One problem of the matrix."""

    name: str
    angle_deg: float = 22.5
    duration: float = 5.0
    modes: tuple[int, ...] = (1, 2, 3)
    setting_angle_deg: float = 0.0
    S1: float = 1e6
    S2: float = 1e6
    torque_bound: float = math.inf
    expect: str = "solved"          # "solved" or the status an infeasible case must report
    max_time: float = 120.0

    def problem(self) -> RestToRest:
        p = armocp.ArmParameters.paper(setting_angle=math.radians(self.setting_angle_deg), S1=self.S1, S2=self.S2)
        return RestToRest(armocp.ArmModel(p, self.modes), math.radians(self.angle_deg), self.duration,
                          torque_bound=self.torque_bound)


INF = math.inf
CASES: tuple[Case, ...] = (
    # the paper's manoeuvre on 1..5 modes
    Case("paper, 1 mode", modes=(1,)), Case("paper, 2 modes", modes=(1, 2)), Case("paper, 3 modes"),
    Case("paper, 4 modes", modes=(1, 2, 3, 4)), Case("paper, 5 modes", modes=(1, 2, 3, 4, 5)),
    # angles
    Case("5 deg", angle_deg=5.0), Case("45 deg", angle_deg=45.0), Case("90 deg", angle_deg=90.0),
    Case("180 deg", angle_deg=180.0), Case("180 deg in 10 s", angle_deg=180.0, duration=10.0),
    Case("-30 deg", angle_deg=-30.0),
    # durations
    Case("1 s", duration=1.0), Case("2 s", duration=2.0), Case("3 s", duration=3.0), Case("10 s", duration=10.0),
    Case("30 deg in 3 s", angle_deg=30.0, duration=3.0), Case("5 deg in 1 s", angle_deg=5.0, duration=1.0),
    # setting angles
    Case("Psi 15", setting_angle_deg=15.0), Case("Psi 45", setting_angle_deg=45.0),
    Case("Psi 75", setting_angle_deg=75.0), Case("Psi 90 (flapwise)", setting_angle_deg=90.0),
    Case("Psi 45, 1 mode", setting_angle_deg=45.0, modes=(1,)),
    # bases
    Case("rigid base", S1=INF, S2=INF), Case("rigid base, 5 modes", S1=INF, S2=INF, modes=(1, 2, 3, 4, 5)),
    Case("S 1e4", S1=1e4, S2=1e4), Case("S 1e3", S1=1e3, S2=1e3), Case("S 100", S1=100.0, S2=100.0),
    Case("S1 100, S2 1e6 (anisotropic)", S1=100.0), Case("S1 1e6, S2 1e3 (anisotropic)", S2=1e3),
    Case("S1 1e4, S2 1e5, 2 modes", S1=1e4, S2=1e5, modes=(1, 2)),
    Case("S 100, 2 s", S1=100.0, S2=100.0, duration=2.0),
    # torque bounds
    Case("|T| <= 6 N m", torque_bound=6.0), Case("|T| <= 5 N m, 4.5 s", torque_bound=5.0, duration=4.5),
    Case("|T| <= 25 N m, 30 deg in 3 s", angle_deg=30.0, duration=3.0, torque_bound=25.0),
    Case("|T| <= 100 N m, 90 deg in 2 s", angle_deg=90.0, duration=2.0, torque_bound=100.0),
    Case("|T| <= 5.4 N m, 5 modes", torque_bound=5.4, modes=(1, 2, 3, 4, 5)),
    Case("|T| <= 8 N m, rigid base", torque_bound=8.0, S1=INF, S2=INF),
    # infeasible by construction: the rigid arm's bang-bang torque is too slow, or barely fast enough
    Case("infeasible: |T| <= 1 N m", torque_bound=1.0, expect="infeasible"),
    Case("infeasible: 90 deg in 1 s, |T| <= 50 N m", angle_deg=90.0, duration=1.0, torque_bound=50.0,
         expect="infeasible"),
    Case("infeasible: 3.76 s at |T| <= 5 N m (bang-bang 3.75 s)", duration=3.76, torque_bound=5.0, expect="infeasible"),
    Case("infeasible: 180 deg in 2 s, |T| <= 100 N m", angle_deg=180.0, duration=2.0, torque_bound=100.0,
         expect="infeasible"),
    # a mix
    Case("Psi 45, S 1e4, 60 deg in 4 s, 4 modes", setting_angle_deg=45.0, S1=1e4, S2=1e4, angle_deg=60.0,
         duration=4.0, modes=(1, 2, 3, 4)),
)


def run(case: Case) -> dict[str, object]:
    """Solve one case; the row of the table."""
    t0 = time.perf_counter()
    r = solve_converged(case.problem(), residual_tol=BAR, options=SolverOptions(max_time=case.max_time))
    wall = time.perf_counter() - t0
    design = r.verification.residual_tip_amplitude if r.verification else math.nan
    richer = r.richer.residual_tip_amplitude if r.richer else math.nan
    if r.success:
        ok = case.expect == "solved" and richer <= BAR
    else:         # an honest status: the one an infeasible case must give, or any other with a message naming the cause
        ok = (r.status == case.expect if case.expect != "solved" else True) and len(r.message) > 40
    modes = r.stats.get("mode_ladder", [((),)])[-1][0]
    return {"case": case.name, "status": str(r.status), "design": design, "richer": richer, "wall": wall, "modes": modes,
            "max_time": case.max_time, "ok": ok, "message": r.message, "method": r.stats.get("method", "")}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="every fourth case")
    args = ap.parse_args()
    cases = CASES[::4] if args.quick else CASES
    print(f"{len(cases)} rest-to-rest problems, default method, verified on the design modes + 2 (bar {BAR:g} m)")
    print("| case | status | design modes | residual, design [m] | residual, richer [m] | wall [s] | pass |\n"
          "|---|---|---|---|---|---|---|")
    rows = []
    for c in cases:
        row = run(c)
        rows.append(row)
        print(f"| {row['case']} | {row['status']} | {len(row['modes'])} | {row['design']:.3g} | {row['richer']:.3g} | "
              f"{row['wall']:.1f} | "
              f"{'yes' if row['ok'] else 'NO'} |", flush=True)
    print(f"\n{sum(r['ok'] for r in rows)} of {len(rows)} pass; longest wall time {max(r['wall'] for r in rows):.1f} s")
    for row in rows:
        if row["status"] != "solved" or not row["ok"]:
            print(f"  {row['case']}: {row['status']}: {row['message']}")


if __name__ == "__main__":
    main()
