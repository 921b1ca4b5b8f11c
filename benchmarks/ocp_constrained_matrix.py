"""A matrix of constrained rest-to-rest problems, each solved through the front door and verified on a richer model.

Every kind of output a constraint can name (tip deflection, hub speed, hub acceleration, root moment, the base's
X, Y and displacement) and an expression of the state and torque written with ``model.symbols()``; tight and
loose bounds; a tip payload; an anisotropic base (S1 != S2); 1-8 modes; some infeasible by construction; a start
mid-manoeuvre (the state and torque the paper's cycloidal torque reaches at t = 2.5 s); single shooting and
collocation where each applies (single shooting refuses "motor_energy"). Every case is
``solve_rest_to_rest(RestToRest(..., constraints=...), method, options=SolverOptions(max_time=...))``, verified
on the design model and on the design modes + 2.

A row breaks the bar when it is ``solved`` but a constraint verified on the richer model exceeds its bound by more
than ``CONSTRAINT_TOLERANCE`` of the bound (``ConstraintCheck.satisfied``), when a case infeasible by construction
is called ``solved``, when a case whose bounds the unconstrained optimum meets is called ``infeasible``, when an
unsolved case has no message, or when the whole call (the solve, the front door's re-solves and both
verifications) lasts longer than its ``max_time``. Any other status is an honest one: the row keeps the bar and its
message is listed. Bounds given as a fraction of a peak ("80 % of the unconstrained peak") are measured first, on
the unconstrained optimum of the same arm (its verified trajectory), outside the timed call.

    python benchmarks/ocp_constrained_matrix.py [--quick] [--only SUBSTRING] [--method default|shooting|collocation]

Exit status 1 when a row breaks the bar.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import sys
import time
from collections.abc import Callable

import casadi as ca
import numpy as np

import armocp
from armocp.ocp import (
    CONSTRAINT_TOLERANCE,
    OUTPUTS,
    Collocation,
    PathConstraint,
    RestToRest,
    SingleShooting,
    SolverOptions,
    solve_rest_to_rest,
)
from armocp.ocp.constraints import evaluate

ANGLE, DURATION = math.radians(22.5), 5.0        # the paper's manoeuvre [rad], [s]
RESTART = 2.5                                    # the mid-manoeuvre start: the paper's torque's state at t = 2.5 s
FIVE = (1, 2, 3, 4, 5)
INF = math.inf


@dataclasses.dataclass(frozen=True)
class Case:
    """One problem of the matrix.

    ``constraints`` is a dict as RestToRest takes it, or a callable of (model, peaks) returning one (``peaks``:
    the unconstrained optimum's largest |value| of each named output on the same arm, for bounds given as a
    fraction of it), or of the model alone returning PathConstraints (an expression of its symbols).
    """

    name: str
    constraints: object
    modes: tuple[int, ...] = FIVE
    method: str = "default"                 # "default", "shooting" or "collocation"
    intervals: int = 40                     # collocation's mesh
    S1: float = 1e6
    S2: float = 1e6
    tip_mass: float = 0.0                   # [kg]
    tip_inertia: float = 0.0                # [kg m^2]
    setting_angle_deg: float = 0.0
    angle_deg: float = 22.5
    duration: float = DURATION
    restart: bool = False                   # start from the paper's torque's state at t = RESTART
    objective: tuple[tuple[str, float], ...] = (("jerk", 1.0),)
    #: "solved" (feasible or not, unknown), "feasible" (met by the unconstrained optimum: infeasible is a wrong
    #: answer) or "infeasible" (by construction: solved is a wrong answer)
    expect: str = "solved"
    max_time: float = 60.0                  # [s] SolverOptions(max_time=...) and the bar on the whole call

    def params(self) -> armocp.ArmParameters:
        return armocp.ArmParameters.paper(S1=self.S1, S2=self.S2, tip_mass=self.tip_mass, tip_inertia=self.tip_inertia,
                                          setting_angle=math.radians(self.setting_angle_deg))

    def model(self) -> armocp.ArmModel:
        return _model(self.params(), self.modes)

    def method_object(self, problem: RestToRest) -> Collocation | SingleShooting | None:
        if self.method == "shooting":
            return SingleShooting()
        if self.method == "collocation":
            return Collocation(self.intervals, 5)
        return None

    def problem(self) -> RestToRest:
        model = self.model()
        cons = self.constraints
        if callable(cons):
            cons = cons(model, functools.partial(peaks, self)) if _arity(cons) == 2 else cons(model)
        # a restart: where the paper's torque has brought the arm at RESTART (simulated on each model it is carried to)
        start = (armocp.cycloidal_torque(model, ANGLE, DURATION), RESTART) if self.restart else None
        duration = self.duration - RESTART if self.restart else self.duration
        return RestToRest(model, math.radians(self.angle_deg), duration, constraints=cons,
                          objective=dict(self.objective), start=start)


@functools.cache
def _model(params: armocp.ArmParameters, modes: tuple[int, ...]) -> armocp.ArmModel:
    return armocp.ArmModel(params, modes)


def _arity(f: Callable) -> int:
    return f.__code__.co_argcount


@functools.cache
def _unconstrained_peaks(params: armocp.ArmParameters, modes: tuple[int, ...], angle: float, duration: float
                         ) -> dict[str, float]:
    """The unconstrained optimum's (default method) largest |value| of each named output over the manoeuvre."""
    model = _model(params, modes)
    r = solve_rest_to_rest(RestToRest(model, angle, duration), richer_modes=0)
    traj, tf = r.verification.trajectory, r.final_time
    inside = traj.t <= tf
    t, x = traj.t[inside], traj.x[:, inside]
    names = [k for k in OUTPUTS if not (model.rigid_base and k.startswith("base"))]
    cons = [PathConstraint(k, upper=1.0) if k == "base_displacement" else PathConstraint(k, -1.0, 1.0) for k in names]
    values = evaluate(cons, model, x, r.torque(t), r.torque.rate(t))
    return {k: float(np.max(np.abs(v))) for k, v in zip(names, values)}


def peaks(case: Case, name: str) -> float:
    """The unconstrained optimum's peak |name| on the case's arm (from rest, the case's angle and duration)."""
    return _unconstrained_peaks(case.params(), case.modes, math.radians(case.angle_deg), case.duration)[name]


def motor_power(model: armocp.ArmModel) -> list[PathConstraint]:
    """T theta' <= 0.4 W: the power the motor delivers, an expression of the state and the torque."""
    s = model.symbols()
    theta_dot = s["x"][model.n_dof + model.i_theta]
    return [PathConstraint(s["T"] * theta_dot, upper=0.4, name="motor_power", unit="W")]


def first_mode_tip(model: armocp.ArmModel) -> list[PathConstraint]:
    """|l q1| <= 9.5 mm: the first mode's share of the tip deflection."""
    s = model.symbols()
    q1 = s["x"][model.state_names.index("q1")]
    return [PathConstraint(model.params.length * q1, -0.0095, 0.0095, name="mode1_tip", unit="m")]


def tip_speed(model: armocp.ArmModel) -> list[PathConstraint]:
    """|(R + l) theta' + l sum q_i'| <= 0.5 m/s: the tip's speed across the arm (a sum over the modal rates)."""
    s = model.symbols()
    x, n, p = s["x"], model.n_dof, model.params
    q_dot = ca.vertcat(*[x[model.state_names.index(f"{nm}_dot")] for nm in model.state_names[:n] if nm.startswith("q")])
    v = (p.hub_radius + p.length) * x[n + model.i_theta] + p.length * ca.sum1(q_dot)
    return [PathConstraint(v, -0.5, 0.5, name="tip_speed", unit="m/s")]


M_B = armocp.ArmParameters.paper().arm_mass     # the arm's own mass [kg]
THREE = (1, 2, 3)

CASES: tuple[Case, ...] = (
    # the tip deflection: the unconstrained optimum peaks at about 15.5 mm on five modes
    Case("|tip| <= 10 mm", {"tip_deflection": 0.010}),
    Case("|tip| <= 10 mm, collocation", {"tip_deflection": 0.010}, method="collocation", intervals=60),
    Case("|tip| <= 10 mm, 1 mode", {"tip_deflection": 0.010}, modes=(1,)),
    Case("|tip| <= 10 mm, 1 mode, collocation", {"tip_deflection": 0.010}, modes=(1,), method="collocation"),
    Case("|tip| <= 10 mm, 8 modes", {"tip_deflection": 0.010}, modes=tuple(range(1, 9)), max_time=120.0),
    Case("|tip| <= 9.2 mm (tight), 3 modes", {"tip_deflection": 0.0092}, modes=THREE),
    Case("|tip| <= 20 mm (loose, inactive), 2 modes", {"tip_deflection": 0.020}, modes=(1, 2), expect="feasible"),
    Case("infeasible: |tip| <= 1 mm", {"tip_deflection": 0.001}, expect="infeasible"),
    Case("infeasible: |tip| <= 1 mm, 1 mode, collocation", {"tip_deflection": 0.001}, modes=(1,),
         method="collocation", expect="infeasible"),
    # the hub speed: 0.167 rad/s unconstrained; the mean speed 22.5 deg / 5 s = 0.0785 rad/s is a floor
    Case("|hub speed| <= 0.12 rad/s", {"hub_speed": 0.12}),
    Case("0 <= hub speed <= 0.1 rad/s (tight), 3 modes, collocation", {"hub_speed": (0.0, 0.10)}, modes=THREE,
         method="collocation", intervals=60),
    Case("infeasible: hub speed <= 0.07 rad/s (below the mean)", {"hub_speed": 0.07}, modes=THREE,
         expect="infeasible"),
    # the hub acceleration: a rigid body needs at least 4 angle / duration^2 = 0.0628 rad/s^2 (bang-bang)
    Case("|hub acceleration| <= 0.075 rad/s^2 (tight), 3 modes", {"hub_acceleration": 0.075}, modes=THREE),
    Case("|hub acceleration| <= 0.1 rad/s^2 (loose)", {"hub_acceleration": 0.1}),
    Case("infeasible: |hub acceleration| <= 0.05 rad/s^2", {"hub_acceleration": 0.05}, modes=(1,),
         expect="infeasible"),
    # the root bending moment, as a fraction of the unconstrained optimum's peak on the same arm
    Case("|root moment| <= 80 % of the unconstrained peak",
         lambda m, pk: {"root_moment": 0.8 * pk("root_moment")}),
    Case("|root moment| <= 65 % (tight), 1 mode, collocation",
         lambda m, pk: {"root_moment": 0.65 * pk("root_moment")}, modes=(1,), method="collocation"),
    # the base, on a soft anisotropic base (S1 = 100, S2 = 1e4)
    Case("base displacement <= 70 %, S1 100, S2 1e4",
         lambda m, pk: {"base_displacement": 0.7 * pk("base_displacement")}, modes=THREE, S1=100.0, S2=1e4),
    Case("|base X| <= 80 %, S1 1e3, S2 1e5, 2 modes", lambda m, pk: {"base_X": 0.8 * pk("base_X")}, modes=(1, 2),
         S1=1e3, S2=1e5),
    Case("|base Y| <= 80 %, S1 1e3, S2 1e5, 2 modes", lambda m, pk: {"base_Y": 0.8 * pk("base_Y")}, modes=(1, 2),
         S1=1e3, S2=1e5),
    Case("|base X| <= 120 %, |base Y| <= 120 % (loose), S1 1e3, S2 1e5, 2 modes",
         lambda m, pk: {"base_X": 1.2 * pk("base_X"), "base_Y": 1.2 * pk("base_Y")}, modes=(1, 2), S1=1e3, S2=1e5,
         expect="feasible"),
    # expressions of the state and torque
    Case("motor power T theta' <= 0.4 W (an expression)", motor_power),
    Case("|l q1| <= 9.5 mm (an expression, tight), 3 modes", first_mode_tip, modes=THREE),
    Case("|tip speed| <= 0.5 m/s (an expression), 4 modes", tip_speed, modes=(1, 2, 3, 4)),
    # a payload at the tip (half the arm's mass) and a setting angle
    Case("payload m_b / 2: |tip| <= 80 %", lambda m, pk: {"tip_deflection": 0.8 * pk("tip_deflection")},
         modes=THREE, tip_mass=0.5 * M_B, tip_inertia=0.01),
    Case("payload m_b / 2: |root moment| <= 80 %, 5 modes",
         lambda m, pk: {"root_moment": 0.8 * pk("root_moment")}, tip_mass=0.5 * M_B),
    Case("Psi 45 deg: |tip| <= 10 mm, 3 modes", {"tip_deflection": 0.010}, modes=THREE, setting_angle_deg=45.0),
    # several at once
    Case("|tip| <= 10 mm, |hub speed| <= 0.12 rad/s, |root moment| <= 80 %",
         lambda m, pk: {"tip_deflection": 0.010, "hub_speed": 0.12, "root_moment": 0.8 * pk("root_moment")}),
    # a start mid-manoeuvre: from the paper's torque's state at 2.5 s, to rest at 22.5 deg at 5 s
    Case("from the paper's state at 2.5 s: |tip| <= 10 mm", {"tip_deflection": 0.010}, restart=True),
    Case("from the paper's state at 2.5 s: |hub speed| <= 0.17 rad/s, 3 modes, collocation", {"hub_speed": 0.17},
         modes=THREE, restart=True, method="collocation", intervals=60),
    Case("infeasible: from the paper's state at 2.5 s (0.157 rad/s): |hub speed| <= 0.15 rad/s", {"hub_speed": 0.15},
         restart=True, expect="infeasible"),
    # output objectives with a bound
    Case("vibration objective, |hub speed| <= 0.12 rad/s", {"hub_speed": 0.12},
         objective=(("jerk", 1.0), ("vibration", 1.0))),
    Case("motor energy objective (collocation), |tip| <= 12 mm, 1 mode", {"tip_deflection": 0.012}, modes=(1,),
         objective=(("jerk", 1.0), ("motor_energy", 1.0)), method="default"),
)


def fmt(v: float, unit: str) -> str:
    """A value in its unit (metres in mm)."""
    if not math.isfinite(v):
        return f"{v}"
    if unit == "m":
        return f"{1e3 * v:.5g} mm"
    return f"{v:.5g} {unit}".strip()


def bound_text(c: PathConstraint) -> str:
    """``|tip_deflection| <= 10 mm``, ``0 <= hub_speed <= 0.1 rad/s`` (metres in mm)."""
    scale, unit = (1e3, "mm") if c.unit == "m" else (1.0, c.unit)
    lo, hi = c.lower * scale, c.upper * scale
    unit = f" {unit}" if unit else ""
    if math.isfinite(lo) and lo == -hi:
        return f"|{c.name}| <= {hi:.5g}{unit}"
    if math.isinf(lo):
        return f"{c.name} <= {hi:.5g}{unit}"
    if math.isinf(hi):
        return f"{c.name} >= {lo:.5g}{unit}"
    return f"{lo:.5g} <= {c.name} <= {hi:.5g}{unit}"


def constraint_cells(problem: RestToRest, res: object) -> list[str]:
    """One cell per constraint: its bound, the verified extreme on the design and on the richer model (when)."""
    cells = []
    des = res.verification.constraints if res.verification else ()
    ric = res.richer.constraints if res.richer else ()
    for k, c in enumerate(problem.constraints):
        parts = []
        for label, checks in (("design", des), ("richer", ric)):
            if k < len(checks):
                chk = checks[k]
                if math.isfinite(c.lower) and math.isfinite(c.upper) and c.lower != -c.upper:   # both ends
                    value = (f"{fmt(chk.smallest, c.unit)} at {chk.t_smallest:.3g} s ... "
                             f"{fmt(chk.largest, c.unit)} at {chk.t_largest:.3g} s")
                else:
                    value = f"{fmt(chk.extreme, c.unit)} at {chk.t_extreme:.3g} s"
                parts.append(f"{label} {value}" + ("" if chk.satisfied else " OVER"))
            else:
                parts.append(f"{label} -")
        cells.append(f"{bound_text(c)}: " + ", ".join(parts))
    return cells


def md(text: str) -> str:
    """``text`` in a Markdown table cell (its bars escaped)."""
    return text.replace("|", "\\|")


def run(case: Case) -> dict[str, object]:
    """Solve one case; the row of the table."""
    problem = case.problem()            # references (peaks) and the restart state are measured before the clock
    method = case.method_object(problem)
    t0 = time.perf_counter()
    try:
        res = solve_rest_to_rest(problem, method, options=SolverOptions(max_time=case.max_time))
    except armocp.ArmocpError as exc:       # a method that refuses the problem before solving
        wall = time.perf_counter() - t0
        return {"case": case, "status": f"refused ({type(exc).__name__})", "method": case.method, "wall": wall,
                "cells": [], "design": math.nan, "richer": math.nan, "ok": case.method != "default",
                "why": "" if case.method != "default" else "the default method refused it", "message": str(exc)}
    wall = time.perf_counter() - t0
    status = str(res.status)
    design = res.verification.residual_tip_amplitude if res.verification else math.nan
    richer = res.richer.residual_tip_amplitude if res.richer else math.nan
    why = []
    if wall > case.max_time:
        why.append(f"past max_time ({wall:.1f} > {case.max_time:g} s)")
    if status == "infeasible" and case.expect == "feasible":
        why.append("infeasible, but the unconstrained optimum meets the bounds")
    if status == "solved":
        if case.expect == "infeasible":
            why.append(f"infeasible by construction but {status}")
        if res.richer is None:
            why.append("no richer verification")
        else:
            for c, chk in zip(problem.constraints, res.richer.constraints):
                if not chk.satisfied:
                    why.append(f"{c.name} over its bound on the richer model by {chk.violation:.3g} {c.unit} "
                               f"({chk.violation / c.scale:.2%} of the bound; tolerance {CONSTRAINT_TOLERANCE:.1%})")
    elif len(res.message) < 20:
        why.append("unsolved without a message")
    return {"case": case, "status": status, "method": res.stats.get("method", case.method), "wall": wall,
            "cells": constraint_cells(problem, res), "design": design, "richer": richer, "ok": not why,
            "why": "; ".join(why), "message": res.message, "tightened": res.stats.get("tightened", [])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="every third case")
    ap.add_argument("--only", default="", help="the cases whose name contains this")
    ap.add_argument("--method", choices=("default", "shooting", "collocation"), help="the cases of this method")
    args = ap.parse_args()
    cases = [c for c in CASES if args.only in c.name and args.method in (None, c.method)]
    if args.quick:
        cases = cases[::3]
    print(f"{len(cases)} constrained rest-to-rest problems (22.5 deg in 5 s unless said, the paper's arm), "
          f"verified on the design modes and on 2 more; tolerance {CONSTRAINT_TOLERANCE:g} of each bound")
    print("| problem | method | status | call [s] / max_time | constraint: bound: verified extreme, design, richer "
          "| residual design / richer [m] | pass |\n|---|---|---|---|---|---|---|")
    rows = []
    for c in cases:
        row = run(c)
        rows.append(row)
        cells = "<br>".join(md(x) for x in row["cells"]) or "-"
        print(f"| {md(c.name)} | {row['method']} | {row['status']} | {row['wall']:.1f} / {c.max_time:g} | {cells} | "
              f"{row['design']:.2g} / {row['richer']:.2g} | {'yes' if row['ok'] else 'NO'} |", flush=True)
    n_ok = sum(r["ok"] for r in rows)
    by_status: dict[str, int] = {}
    for r in rows:
        by_status[r["status"]] = by_status.get(r["status"], 0) + 1
    print(f"\n{n_ok} of {len(rows)} keep the bar ({', '.join(f'{v} {k}' for k, v in by_status.items())}); "
          f"longest call {max(r['wall'] for r in rows):.1f} s")
    for r in rows:
        if r["status"] != "solved" or not r["ok"]:
            print(f"  {r['case'].name}: {r['status']}: {r['message']}" + (f"  <- BREAKS THE BAR: {r['why']}"
                                                                          if not r["ok"] else ""))
        elif r.get("tightened"):
            print(f"  {r['case'].name}: solved after tightening {r['tightened']}")
    return 0 if n_ok == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
