"""The closed loop's acceptance cases on five plant modes, against their bars.

Both cases: the optimal torque (22.5 deg in 5 s) and the LQR/Kalman controllers (default weights and
``DAMPING_FIRST``) designed on modes 1-3; the true plant on modes 1-5; |T| <= 10 N m, sensor noise on (the defaults
of ``SENSORS``), seed 0; residual ``armocp.closed_loop.RESIDUAL_AFTER_DEFINITION`` (one second after the end).

- ``base``: the design on Table 1 (S1 = S2 = 1e6), the plant with EI -20 % and the base half as stiff;
- ``payload``: the design with a tip payload of 0.1 m_b (1.204 kg), the plant with the payload 50 % heavier and EI
  -20 %.

The script checks what the suite's headline tests (tests/test_closed_loop.py) checked of each case:

- both controllers stable on the design model and on the true plant (``loop_analysis``), every row of
  ``compare_closed_loop`` and the ``DAMPING_FIRST`` run within |T| <= 10 N m and run to the end;
- no fixed loop (the better of the two designs) reaches 100x less tip vibration than the torque alone with the
  default sensors (the suite's strict xfail);
- ``base``: the default loop at least 5x below the torque alone with the hub within 1e-4 rad; ``DAMPING_FIRST`` at
  least 50x with the hub within 1e-3 rad; ``DAMPING_FIRST`` with precision sensors (2e-7 rad, 2e-4 N m) stable on the
  plant, within the bound and at least 100x;
- ``payload``: the torque alone leaves the heavier arm more than 1e-2 rad short of its angle, the default loop ends
  within 1e-4 rad (without re-planning the heavier arm's hub is still being corrected after the end,
  benchmarks/closed_loop_payload_limits.py); with precision sensors the adaptive loop (``simulate_adaptive_loop``:
  identify at 1.5 s, re-plan, redesign) finds the tip mass and EI to 1 %, its re-plan succeeds, its controller is
  stable on the true plant, it holds |T| <= 10 N m, ends on the angle to 1e-4 rad and leaves at least 100x less tip
  vibration than the torque alone.

These were the suite's headline tests (about 60 s on two cores); the suite keeps the mechanism on one mode
(tests/test_closed_loop.py: the loop on the nonlinear model, a disturbance rejected with the right sign, the torque
bound, the metrics and the comparison table; tests/test_closed_loop_adaptive.py: the torque alone short of the angle
on a heavier, softer arm, the adaptive loop on it to 1e-4 rad and at 100x). It prints the figures and one line per
bar, and exits 1 if one is missed.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/closed_loop_acceptance.py [base] [payload]`` (about 1 min per case
on 2 cores).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

import armocp
from armocp.closed_loop import (
    DAMPING_FIRST,
    closed_loop_metrics,
    compare_closed_loop,
    design_tracking_controller,
    loop_analysis,
    simulate_adaptive_loop,
    simulate_closed_loop,
)
from armocp.ocp import RestToRest, solve_rest_to_rest

ANGLE, DURATION, BOUND = math.radians(22.5), 5.0, 10.0
#: the precision sensors of the tests: a 2^24-count encoder (quantum 3.7e-7 rad / sqrt(12) = 1.1e-7 rad, taken as
#: 2e-7 rad) and a strain gauge read to 2e-4 N m (0.002 % of a 10 N m range)
PRECISION = {"hub_angle": 2e-7, "root_moment": 2e-4}
#: design parameters, true-plant parameters (modes 1-5)
CASES: dict[str, Any] = {
    "base": (lambda p: p, lambda p: p.with_rigidity_error(0.8).replace(S1=p.S1 * 0.5 / 0.8, S2=p.S2 * 0.5 / 0.8)),
    "payload": (lambda p: p.replace(tip_mass=0.1 * p.arm_mass),
                lambda p: p.replace(tip_mass=0.15 * p.arm_mass).with_rigidity_error(0.8)),
}


def case(name: str) -> list[tuple[str, bool]]:
    """Run one case, print its figures; return its bars (what, met)."""
    t0 = time.perf_counter()
    make_design, make_true = CASES[name]
    p = armocp.ArmParameters.paper()
    design = armocp.ArmModel(make_design(p), (1, 2, 3))
    true = armocp.ArmModel(make_true(p), (1, 2, 3, 4, 5))
    sol = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION), richer_modes=0)
    ctrl = design_tracking_controller(design)
    damping = design_tracking_controller(design, **DAMPING_FIRST)
    cmp = compare_closed_loop(ctrl, true, sol.torque, DURATION, ANGLE, torque_bound=BOUND, seed=0)
    t_final = cmp.runs[0].t[-1]
    run = simulate_closed_loop(true, sol.torque, t_final, controller=damping, reference=cmp.reference,
                               torque_bound=BOUND, seed=0)
    first = closed_loop_metrics(run, DURATION, ANGLE)
    ratio = cmp.rows[0].residual_tip / first.residual_tip
    print(f"\n[{name}]\n" + cmp.table())
    print(f"FF + LQR/Kalman, DAMPING_FIRST: residual {first.residual_tip:.3e} m, peak torque {first.peak_torque:.4f} "
          f"N m, final angle error {first.final_angle_error:.3e} rad")
    print(f"FF alone / FF + LQR/Kalman = {cmp.improvement:.1f} (default), {ratio:.1f} (DAMPING_FIRST)")
    ff, _, fb = cmp.rows[:3]
    bars = [("both controllers stable on the design model and on the true plant",
             all(c.stable and loop_analysis(c, true).stable for c in (ctrl, damping))),
            ("every row and the DAMPING_FIRST run within |T| <= 10 N m",
             max(r.peak_torque for r in cmp.rows) <= BOUND and first.peak_torque <= BOUND),
            ("every run to the end", all(r.success for r in cmp.runs) and run.success),
            ("no fixed loop reaches 100x with the default sensors", max(cmp.improvement, ratio) < 100.0)]
    if name == "base":
        precise = design_tracking_controller(design, noise_std=PRECISION, **DAMPING_FIRST)
        prun = simulate_closed_loop(true, sol.torque, t_final, controller=precise, reference=cmp.reference,
                                    torque_bound=BOUND, seed=0)
        m = closed_loop_metrics(prun, DURATION, ANGLE)
        print(f"precision sensors, DAMPING_FIRST: residual {m.residual_tip:.3e} m, peak torque {m.peak_torque:.4f} "
              f"N m, final angle error {m.final_angle_error:.3e} rad; ratio {ff.residual_tip / m.residual_tip:.1f}")
        bars += [("the default loop at least 5x below the torque alone", cmp.improvement >= 5.0),
                 ("the default loop ends within 1e-4 rad", abs(fb.final_angle_error) < 1e-4),
                 ("DAMPING_FIRST at least 50x, within 1e-3 rad", ratio >= 50.0 and abs(first.final_angle_error) < 1e-3),
                 ("DAMPING_FIRST with precision sensors stable on the plant", loop_analysis(precise, true).stable),
                 ("DAMPING_FIRST with precision sensors within |T| <= 10 N m", m.peak_torque <= BOUND),
                 ("DAMPING_FIRST with precision sensors at least 100x", ff.residual_tip / m.residual_tip >= 100.0)]
    else:
        precise = design_tracking_controller(design, noise_std=PRECISION)
        adaptive = simulate_adaptive_loop(true, sol.torque, DURATION, ANGLE, t_final, controller=precise,
                                          replan_at=1.5, torque_bound=BOUND, seed=0)
        m = closed_loop_metrics(adaptive.run, DURATION, ANGLE)
        ident = adaptive.identification
        print(f"{adaptive.message}\nprecision sensors, adaptive: residual {m.residual_tip:.3e} m, settling "
              f"{m.settling_time:.3f} s, peak torque {m.peak_torque:.4f} N m, final angle error "
              f"{m.final_angle_error:.3e} rad; FF alone {ff.residual_tip:.3e} m: ratio {ff.residual_tip / m.residual_tip:.1f}")
        bars += [("the torque alone leaves the hub more than 1e-2 rad short", abs(ff.final_angle_error) > 1e-2),
                 ("the default loop ends within 1e-4 rad", abs(fb.final_angle_error) < 1e-4),
                 ("the fit's tip mass and EI within 1 %",
                  math.isclose(ident.tip_mass, true.params.tip_mass, rel_tol=1e-2)
                  and math.isclose(ident.rigidity_factor, 0.8, rel_tol=1e-2)),
                 ("the re-plan succeeds and the redesign is stable on its model and on the true plant",
                  adaptive.replan.success and adaptive.controller.stable
                  and loop_analysis(adaptive.controller, true).stable),
                 ("the adaptive loop within |T| <= 10 N m", m.peak_torque <= BOUND),
                 ("the adaptive loop ends within 1e-4 rad", abs(m.final_angle_error) < 1e-4),
                 ("the adaptive loop at least 100x", ff.residual_tip / m.residual_tip >= 100.0)]
    print(f"{time.perf_counter() - t0:.0f} s")
    for what, ok in bars:
        print(f"{'bar met' if ok else 'MISSED '}  {what}")
    return bars


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=list(CASES), metavar="CASE",
                    help=f"the cases to run, of {', '.join(CASES)} (default: both)")
    args = ap.parse_args()
    unknown = sorted(set(args.cases) - set(CASES))
    if unknown:
        ap.error(f"cases={unknown}: not a case of this script; allowed: {', '.join(CASES)}")
    met = [all(ok for _, ok in case(name)) for name in args.cases]
    return 0 if all(met) else 1


if __name__ == "__main__":
    sys.exit(main())
