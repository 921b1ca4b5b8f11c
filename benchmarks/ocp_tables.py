"""Print the tables of docs/guide/ocp.md: the paper's torque, input shapers and the optimal torque.

    python benchmarks/ocp_tables.py
"""

from __future__ import annotations

import math
import time

import armocp
from armocp.ocp import Collocation, RestToRest, solve_refined, verify
from armocp.report import manoeuvre_summary
from armocp.shaping import shaped_torque

ANGLE = math.radians(22.5)


def sim_summary(model, torque, t_end):
    """Every torque measured the same way: verify() (max |tip| and |base| over a 5 s coast, the angle
    error at the end of the manoeuvre), plus peak torque and torque energy from the same run."""
    v = verify(RestToRest(model, ANGLE, t_end), torque, coast=5.0)
    s = manoeuvre_summary(v.trajectory, t_end)
    return s, v


def main() -> None:
    import sys
    only = sys.argv[1:]
    cases = [("mode 1, Ψ = 0, S = 1e6 (paper)", {}, (1,)),
             ("mode 3", {}, (3,)),
             ("modes (1, 2, 3)", {}, (1, 2, 3)),
             ("mode 1, Ψ = 45°", {"setting_angle": math.radians(45)}, (1,)),
             ("mode 1, S1 = 100, S2 = 1e6", {"S1": 100.0}, (1,))]
    print("case | torque | duration [s] | residual tip [m] | residual base [m] | final angle error [rad] "
          "| peak torque [N m] | torque energy [N² m² s] | notes")
    print("---|---|---|---|---|---|---|---|---")
    for label, kw, modes in cases:
        if only and not any(o in label for o in only):
            continue
        model = armocp.ArmModel(armocp.ArmParameters.paper(**kw), modes)
        base = armocp.cycloidal_torque(model, ANGLE, 5.0)
        rows = [("paper (cycloidal)", base, 5.0, "")]
        for kind in ("zv", "zvd", "ei"):
            S = shaped_torque(model, base, kind)
            rows.append((kind.upper(), S, S.duration, ""))
        for name, torque, tend, note in rows:
            s, v = sim_summary(model, torque, tend)
            print(f"{label} | {name} | {tend:.4f} | {v.residual_tip_amplitude:.3e} | {v.residual_base_amplitude:.3e} | "
                  f"{v.final_angle_error:.2e} | {s['peak_torque_Nm']:.4f} | {s['torque_energy_N2m2s']:.4f} | {note}")
        for tol in (1e-6, 1e-8):      # below ~1e-7 m the refinement moves a stiff base into the NLP
            t0 = time.perf_counter()
            r = solve_refined(RestToRest(model, ANGLE, 5.0), Collocation(20, 5), residual_tol=tol, max_intervals=320)
            wall = time.perf_counter() - t0
            v = r.verification
            s = manoeuvre_summary(v.trajectory, 5.0)
            note = (f"{r.status}; meshes {[n for n, _ in r.stats['refinement']]}; {wall:.1f} s; base "
                    f"{'rigid' if 'rigid' in r.stats['transcription_base'] else 'flexible'} in the NLP")
            print(f"{label} | optimal (Radau 5, tol {tol:g} m) | 5.0000 | {v.residual_tip_amplitude:.3e} | "
                  f"{v.residual_base_amplitude:.3e} | {v.final_angle_error:.2e} | {s['peak_torque_Nm']:.4f} | "
                  f"{s['torque_energy_N2m2s']:.4f} | {note}")


if __name__ == "__main__":
    main()
