"""The bundled ``payload_robust`` problem's torque checked between its design payloads.

Designs the torque as ``armocp run payload_robust`` does (the same problem file, the same solve), then
re-simulates it (``armocp.report.replay``, rtol 1e-10) on seven modes at payloads between and just
beyond the design points and prints the residual (largest |tip deflection| over the 5 s coast).

    python benchmarks/payload_robust_problem.py       (about 1 min on 2 cores)
"""

from __future__ import annotations

from armocp import ArmModel
from armocp.ocp import RestToRest, solve_refined
from armocp.problems import find_problem, load_problem
from armocp.report import manoeuvre_summary, replay

CHECK = (0.7, 0.75, 0.78125, 0.8125, 0.84375, 0.875, 0.9375, 1.0, 1.0625, 1.125, 1.1875, 1.21875, 1.25, 1.3)
CHECK_MODES = (1, 2, 3, 4, 5, 6, 7)


def main() -> None:
    problem = load_problem(find_problem("payload_robust"))
    o = problem.options
    robust = tuple(ArmModel(p, problem.modes, problem.formulation, nodes=problem.nodes, basis=problem.basis)
                   for _, _, p in o["robust"]["variants"])
    nominal = RestToRest(problem.model(), o["angle"], o["duration"], robust_models=robust,
                         robust_measure=o["robust"]["measure"])
    res = solve_refined(nominal, o["method"], options=o["solver"], coast=o["coast"], richer_modes=o["richer_modes"])
    print(f"{res.status}: {res.message}")
    m_b = problem.params.arm_mass
    design = sorted([problem.params.tip_mass / m_b] + [p.tip_mass / m_b for _, _, p in o["robust"]["variants"]])
    print(f"design payloads [m_b]: {', '.join(f'{r:g}' for r in design)}; m_b = {m_b:g} kg")
    print(f"{'payload [m_b]':>14s}  residual tip on {len(CHECK_MODES)} modes [m]")
    for ratio in CHECK:
        arm = ArmModel(problem.params.replace(tip_mass=ratio * m_b), CHECK_MODES)
        tr = replay(arm, res.torque, o["duration"], coast=o["coast"])
        mark = "" if any(abs(ratio - d) < 1e-9 for d in design) else "  *"
        print(f"{ratio:14.5f}  {manoeuvre_summary(tr, o['duration'])['residual_tip_amplitude_m']:.3e}{mark}", flush=True)
    print("(* between or beyond the design payloads)")


if __name__ == "__main__":
    main()
