"""The collocated loop (armocp.closed_loop.collocated_controller) against the LQR/Kalman loops: stability on the
undamped converged plant, and the residual on the plants of the bundled closed-loop problems.

Two tables:

(a) the largest closed-loop |z| (``loop_analysis``, linear, at rest, 5 ms) on undamped plants with modes 1-13
    (nominal Table 1, EI x 0.8, the payload design m_t = 0.1 m_b, payload + 50 % with EI x 0.8), with the open-loop
    mode the largest pole grew from, for the collocated loop and the LQR/Kalman loops of problems/closed_loop.toml
    (DAMPING_FIRST on modes 1-3) and problems/closed_loop_adaptive.toml (default weights on modes 1-5 with the
    payload); the nominal and EI rows use the designs on Table 1, the payload rows those with the payload; and the
    same with a modal damping ratio of 1e-5 and 1e-4 on every mode; and the collocated loop on the undamped corners
    payload 0 and 2 m_b by EI x 0.8 and 1.2; beside the collocated loop, the same gains without the moment path's
    shaping at the compliant base's mode (``base_frequencies=()``); and, per plant, what the shaping is designed on:
    the plant's base mode (``base_mode_frequencies`` of its parameters), its distance from the loop's, and the
    fraction of the unshaped moment damping left there (``moment_damping_band``, shaped over unshaped);
(b) the residual one second after the manoeuvre (``armocp.closed_loop.RESIDUAL_AFTER_DEFINITION``) on the plants of
    problems/closed_loop.toml and problems/closed_loop_adaptive.toml, their feedforward, |T| bound and sensors,
    noise seeds 0-4 (``compare_closed_loop``: FF alone, PD alone, FF + LQR/Kalman, FF + collocated), and FF alone
    over each loop. The bar: the collocated loop >= 10 x below FF alone.

Run: ``python benchmarks/closed_loop_collocated.py`` (``--stability``: table (a) only; ``--seeds 0 1``).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import armocp
from armocp.closed_loop import (
    DAMPING_FIRST,
    collocated_controller,
    compare_closed_loop,
    design_tracking_controller,
    loop_analysis,
)
from armocp.closed_loop.collocated import base_mode_frequencies
from armocp.ocp import RestToRest, solve_rest_to_rest
from armocp.problems import find_problem, load_problem

TS = 0.005
P = armocp.ArmParameters.paper()
PAYLOAD = 1.20375
MASS = P.mass_per_length * P.length          # m_b [kg]


def _cell(a) -> str:
    return f"{a.largest_pole_magnitude:.9f} ({a.largest_pole_open_loop_frequency:.0f}){'' if a.stable else ' !'}"


def _criterion(ctrl, p) -> str:
    """The plant's base mode (on its parameters, modes 1-10), its offset from the loop's and the moment damping left."""
    bases = base_mode_frequencies(armocp.ArmModel(p, (1,)), TS)
    if not bases or not ctrl.base_frequencies:
        return ""
    unshaped = collocated_controller(ctrl.model, base_frequencies=())
    w = np.array(bases)
    left = ctrl.moment_damping_band(w) / unshaped.moment_damping_band(w)
    return "  base " + ", ".join(f"{x:.2f} rad/s ({x - ctrl.base_frequencies[0]:+.2f}, {f:.1e} left)"
                                 for x, f in zip(bases, left))


def stability_table() -> None:
    designs = {"nominal": armocp.ArmModel(P, (1, 2, 3)), "payload": armocp.ArmModel(P.replace(tip_mass=PAYLOAD),
                                                                                      (1, 2, 3, 4, 5))}
    lqg = {"LQR/Kalman DAMPING_FIRST": design_tracking_controller(designs["nominal"], **DAMPING_FIRST),
           "LQR/Kalman default": design_tracking_controller(designs["payload"])}
    loops = {d: {"collocated": collocated_controller(m), "unshaped": collocated_controller(m, base_frequencies=()),
                 **lqg} for d, m in designs.items()}
    plants = {"nominal": ("nominal", P), "EI x 0.8": ("nominal", P.with_rigidity_error(0.8)),
              "payload design (m_t = 0.1 m_b)": ("payload", P.replace(tip_mass=PAYLOAD)),
              "payload + 50 %, EI x 0.8": ("payload", P.with_rigidity_error(0.8).replace(tip_mass=1.5 * PAYLOAD))}
    print("(a) largest closed-loop |z| at 5 ms on plants with modes 1-13 (open-loop mode it grew from [rad/s])")
    for d, m in designs.items():
        c = loops[d]["collocated"]
        print(f"    collocated on the {d} design (modes {m.modes[0]}-{m.modes[-1]}): {c!r}; first-mode damping "
              f"{c.first_mode_damping:.3f} (unshaped {loops[d]['unshaped'].first_mode_damping:.3f})")
    head = f"{'plant':32s}{'damping':>9s}" + "".join(f"{n:>30s}" for n in loops["nominal"])
    print(head)
    for zeta in (0.0, 1e-5, 1e-4):
        for pname, (dname, p) in plants.items():
            plant = armocp.ArmModel(p.replace(damping_ratio=zeta), tuple(range(1, 14)))
            cells = [_cell(loop_analysis(ctrl, plant)) for ctrl in loops[dname].values()]
            extra = _criterion(loops[dname]["collocated"], p) if zeta == 0.0 else ""
            print(f"{pname:32s}{zeta:9.0e}" + "".join(f"{s:>30s}" for s in cells) + extra, flush=True)
    print("    (! : unstable, |z| >= 1 - 1e-9; nominal/EI rows: designs on Table 1, payload rows: on the payload design;")
    print("     unshaped: the collocated loop's gains with base_frequencies=(); the LQR/Kalman columns are the designs")
    print("     of closed_loop.toml and closed_loop_adaptive.toml; base: the plant's base mode on its parameters, modes")
    print("     1-10, its offset from the loop's [rad/s] and the fraction of the unshaped moment damping left there)")
    print("    the corners, undamped, modes 1-13, collocated loop designed on Table 1 (modes 1-3), shaped / unshaped:")
    c, u = loops["nominal"]["collocated"], loops["nominal"]["unshaped"]
    for payload in (0.0, 2.0):
        for ei in (0.8, 1.2):
            p = P.with_rigidity_error(ei).replace(tip_mass=payload * MASS)
            plant = armocp.ArmModel(p, tuple(range(1, 14)))
            print(f"    payload {payload:g} m_b, EI x {ei:g}: {_cell(loop_analysis(c, plant))} / "
                  f"{_cell(loop_analysis(u, plant))}{_criterion(c, p)}", flush=True)


def residual_table(seeds: list[int]) -> None:
    print("(b) residual one second after the manoeuvre [m] (largest |tip| over [t_end + 1, t_end + 3] s), "
          f"seeds {seeds}")
    for name in ("closed_loop", "closed_loop_adaptive"):
        problem = load_problem(find_problem(name))
        o, c = problem.options, problem.options["closed_loop"]
        model = problem.model()
        weights = dict(DAMPING_FIRST) if c["weights"] == "damping_first" else {}
        ctrl = design_tracking_controller(model, sample_time=c["sample_time"], sensors=c["sensors"],
                                          noise_std=c["noise_std"] or None, **weights)
        pr = RestToRest(model, o["angle"], o["duration"], torque_bound=o["torque_bound"], rate_bound=o["rate_bound"],
                        zero_end_torque=o["zero_end_torque"], objective=o["objective"])
        res = solve_rest_to_rest(pr, o["method"], options=o["solver"], coast=o["coast"], base=o["base"],
                                 richer_modes=o["richer_modes"])
        plant = armocp.ArmModel(c["plant"]["params"], c["plant"]["modes"])
        pp = c["plant"]["params"]
        print(f"  {name}: design modes {list(model.modes)}, plant modes 1-{max(plant.modes)}, EI x "
              f"{c['plant']['rigidity_factor']:g}, payload {pp.tip_mass:g} kg, damping {pp.damping_ratio:g}, "
              f"|T| <= {c['torque_bound']:g} N m; feedforward {res.status}")
        print(f"    {'seed':>4s}{'FF alone':>11s}{'PD alone':>11s}{'LQR/Kalman':>11s}{'collocated':>11s}"
              f"{'FF/LQG':>9s}{'FF/coll.':>9s}{'coll. angle err':>17s}{'coll. peak T':>14s}{'cpu [s]':>9s}")
        ratios = []
        for seed in seeds:
            t0 = time.process_time()
            cmp = compare_closed_loop(ctrl, plant, res.torque, o["duration"], o["angle"],
                                      torque_bound=c["torque_bound"], seed=seed)
            r = [row.residual_tip for row in cmp.rows]
            ratios.append(cmp.collocated_improvement)
            print(f"    {seed:4d}" + "".join(f"{v:11.3e}" for v in r) + f"{cmp.improvement:9.2f}"
                  f"{cmp.collocated_improvement:9.2f}{cmp.rows[3].final_angle_error:17.3e}"
                  f"{cmp.rows[3].peak_torque:14.4f}{time.process_time() - t0:9.1f}", flush=True)
        print(f"    FF alone / collocated: {min(ratios):.2f} ... {max(ratios):.2f} over seeds {seeds} "
              f"(bar 10: {'met' if min(ratios) >= 10 else 'MISSED'})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stability", action="store_true", help="table (a) only")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.1f}")
    t0, c0 = time.perf_counter(), time.process_time()
    stability_table()
    if not args.stability:
        residual_table(args.seeds)
    print(f"wall {time.perf_counter() - t0:.1f} s, cpu {time.process_time() - c0:.1f} s, load average at end "
          f"{os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
