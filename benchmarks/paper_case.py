"""Print the tables of docs/guide/paper.md and docs/guide/model.md: the paper's case, its variants and the
printed-equation ladder.

    python benchmarks/paper_case.py > /tmp/tables.md
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import eigh

import armocp
from armocp.model import PAPER_FIXES
from armocp.report import manoeuvre_summary

T_EVAL = np.linspace(0.0, 10.0, 10001)


def run(params, modes, formulation="derived", fixes=()):
    model = armocp.ArmModel(params, modes, formulation, paper_fixes=fixes)
    torque = armocp.cycloidal_torque(model, math.radians(22.5), 5.0)
    tr = armocp.simulate(model, torque, 10.0, t_eval=T_EVAL, rtol=1e-10, atol=1e-13)
    return model, tr, manoeuvre_summary(tr, 5.0)


def free_hub_frequencies(model):
    """Natural frequencies [rad/s] at rest with the hub free (rigid-body mode dropped)."""
    M, _, K = model.linear_matrices()
    w2 = eigh(K, M, eigvals_only=True)
    return np.sqrt(w2[w2 > 1e-9 * w2.max()])


def fmt(s):
    f = s["residual_tip_frequency_rad_s"]
    return (f"{s['final_hub_angle_deg']:.4f} | {1e3 * s['peak_tip_deflection_m']:.4g} | "
            f"{1e3 * s['residual_tip_amplitude_m']:.4g} | {f:.3f} | {s['max_slope']:.2e}")


def main() -> None:
    p0 = armocp.ArmParameters.paper()
    print("### The paper's case and its variants (derived model)\n")
    print("case | final hub angle [deg] | peak tip [mm] | residual tip (t > 5 s) [mm] | residual freq. [rad/s] | max slope")
    print("---|---|---|---|---|---")
    for modes, psi in (((1,), 0), ((1,), 45), ((1,), 90), ((3,), 0), ((3,), 45), ((3,), 90)):
        _, _, s = run(p0.replace(setting_angle=math.radians(psi)), modes)
        print(f"mode {modes[0]}, Psi = {psi} deg | {fmt(s)}")
    print("\n### Convergence with the number of modes (Psi = 0, S1 = S2 = 1e6)\n")
    print("modes | final hub angle [deg] | peak tip [mm] | residual tip [mm] | residual freq. [rad/s] | max slope "
          "| free-hub linear freq. [rad/s]")
    print("---|---|---|---|---|---|---")
    for modes in ((1,), (1, 2), (1, 2, 3), (1, 2, 3, 4, 5)):
        m, _, s = run(p0, modes)
        w = free_hub_frequencies(m)
        arm = [x for x in w if x < 300]
        print(f"{modes} | {fmt(s)} | {', '.join(f'{x:.3f}' for x in arm[:3])}")
    print("\n### Printed equations, repaired one error at a time (mode 1, Psi = 0)\n")
    print("formulation | final hub angle [deg] | peak tip [mm] | residual tip [mm] | residual freq. [rad/s] | max slope")
    print("---|---|---|---|---|---")
    fixes: list[str] = []
    _, _, s = run(p0, (1,), "paper")
    print(f"paper, as printed (typos corrected) | {fmt(s)}")
    for fix in PAPER_FIXES:
        fixes.append(fix)
        _, _, s = run(p0, (1,), "paper", tuple(fixes))
        print(f"+ {fix} | {fmt(s)}")
    _, _, s = run(p0, (1,))
    print(f"derived | {fmt(s)}")
    print("\n### Linear frequencies at rest (mode sets of one mode)\n")
    print("mode | beta p_n^2 (clamped hub) [rad/s] | free hub, S = 1e6 [rad/s] | paper's text [rad/s]")
    print("---|---|---|---")
    for n, paper in ((1, 9.133), (3, 160.3)):
        m = armocp.ArmModel(p0, (n,))
        w = [x for x in free_hub_frequencies(m) if x < 300]
        print(f"{n} | {m.natural_frequencies[0]:.4f} | {w[0]:.4f} | {paper}")
    beta_rhoA = math.sqrt(p0.flexural_rigidity / (p0.mass_per_length * p0.length**3))
    print(f"\nwith m_b replaced by rho*A in beta: {beta_rhoA * armocp.cantilever_root(1) ** 2:.4f} and "
          f"{beta_rhoA * armocp.cantilever_root(3) ** 2:.4f} rad/s")


if __name__ == "__main__":
    main()
