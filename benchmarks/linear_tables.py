"""Print the tables of docs/guide/linear.md.

    python benchmarks/linear_tables.py [--plots DIR]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import armocp
from armocp.linear import campbell, southwell, stability_map

RIGID = dict(S1=math.inf, S2=math.inf)
WRIGHT = {0: (3.516, 22.035, 61.697), 1: (3.682, 22.181, 61.842), 2: (4.137, 22.615, 62.273),
          4: (5.585, 24.273, 63.967), 6: (7.360, 26.809, 66.684), 8: (9.257, 29.995, 70.293),
          10: (11.202, 33.640, 74.649), 12: (13.170, 37.603, 79.615)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--plots", default=None)
    args = ap.parse_args()
    flap = armocp.ArmParameters.paper(hub_radius=0.0, setting_angle=math.pi / 2, **RIGID)
    beta = flap.beta
    gam = np.array(sorted(WRIGHT))
    print("### Flapwise rotating cantilever (hub radius 0, rigid base, prescribed speed) vs Wright et al. (1982)\n")
    print("modes | largest relative error, mode 1 | mode 2 | mode 3")
    print("---|---|---|---")
    results = {}
    for n in (3, 5, 8, 10):
        m = armocp.ArmModel(flap, tuple(range(1, n + 1)))
        w = np.sort(campbell(m, gam * beta).frequencies, axis=1)[:, :3] / beta
        results[n] = w
        ref = np.array([WRIGHT[g] for g in gam])
        err = np.abs(w / ref - 1).max(axis=0)
        print(f"{n} | {err[0]:.1e} | {err[1]:.1e} | {err[2]:.1e}")
    print("\ngamma | Wright mode 1 | armocp (8 modes) | Wright mode 2 | armocp | Wright mode 3 | armocp")
    print("---|---|---|---|---|---|---")
    for i, g in enumerate(gam):
        r, w = WRIGHT[g], results[8][i]
        print(f"{g} | {r[0]} | {w[0]:.4f} | {r[1]} | {w[1]:.4f} | {r[2]} | {w[2]:.4f}")

    print("\n### Southwell coefficients K_i (omega_i^2 = omega_0i^2 + K_i Omega^2), 8 modes\n")
    ks = southwell(armocp.ArmModel(flap, tuple(range(1, 9))))
    print("setting angle | K_1 | K_2 | K_3")
    print("---|---|---|---")
    for psi in (90, 45, 0):
        k = southwell(armocp.ArmModel(flap.replace(setting_angle=math.radians(psi)), tuple(range(1, 9))))
        print(f"{psi} deg | {k[0]:.4f} | {k[1]:.4f} | {k[2]:.4f}")
    del ks

    print("\n### Hub radius: first in-plane frequency [rad/s] (Psi = 0, rigid base, prescribed speed, mode 1)\n")
    print("C = R_H/l | Omega = 0 | derived, Omega = 5 | printed, Omega = 5 | derived, Omega = 10 | printed, Omega = 10")
    print("---|---|---|---|---|---")
    for C in (0.0, 0.0667, 0.2, 0.5, 1.0):
        p = armocp.ArmParameters.paper(hub_radius=3.0 * C, **RIGID)
        d = campbell(armocp.ArmModel(p, (1,)), [0.0, 5.0, 10.0]).frequencies[:, 0]
        pr = campbell(armocp.ArmModel(p, (1,), "paper"), [0.0, 5.0, 10.0]).frequencies[:, 0]
        print(f"{C:g} | {d[0]:.4f} | {d[1]:.4f} | {pr[1]:.4f} | {d[2]:.4f} | {pr[2]:.4f}")

    print("\n### At rest, Table 1 (paper base S = 1e6, mode sets), frequencies [rad/s]\n")
    p0 = armocp.ArmParameters.paper()
    print("modes | clamped hub (prescribed, rest) | free hub | free hub, rigid base | pinned-free beam beta p^2")
    print("---|---|---|---|---")
    pinned = p0.beta * np.array([3.926602, 7.068583, 10.210176]) ** 2
    for modes in ((1,), (1, 2, 3), (1, 2, 3, 4, 5)):
        m = armocp.ArmModel(p0, modes)
        cl = np.sort(campbell(m, [0.0]).frequencies[0])
        fr = np.sort(campbell(m, [0.0], hub="free").frequencies[0])
        rb = np.sort(campbell(armocp.ArmModel(p0.replace(**RIGID), modes), [0.0], hub="free").frequencies[0])
        fmt = lambda a: ", ".join(f"{x:.3f}" for x in a[:3])  # noqa: E731
        print(f"{modes} | {fmt(cl)} | {fmt(fr)} | {fmt(rb)} | {fmt(pinned)}")

    speeds = np.linspace(0.0, 40.0, 161)
    print("\n### Stability over (Omega, S), isotropic base, Psi = 0, mode 1\n")
    smap = stability_map(lambda S: armocp.ArmModel(armocp.ArmParameters.paper(S1=S, S2=S), (1,)), speeds, "S",
                         [30, 100, 300, 1e3, 1e4, 1e6], hub="prescribed", tol=1e-6)
    fmap = stability_map(lambda S: armocp.ArmModel(armocp.ArmParameters.paper(S1=S, S2=S), (1,)), speeds, "S",
                         [30, 100, 300, 1e3, 1e4, 1e6], hub="free", tol=1e-6)
    print("S | base frequency sqrt(K/(m_b+m_H)) [rad/s] | first unstable speed, prescribed hub | free hub")
    print("---|---|---|---")
    for i, S in enumerate(smap.values):
        p = armocp.ArmParameters.paper(S1=S, S2=S)
        wb = math.sqrt(p.K_X / (p.arm_mass + p.hub_mass))
        print(f"{S:g} | {wb:.3f} | {smap.first_unstable_speed[i]:.2f} | {fmap.first_unstable_speed[i]:.2f}")
    psimap = stability_map(lambda psi: armocp.ArmModel(armocp.ArmParameters.paper(S1=100.0, S2=100.0,
                                                                                  setting_angle=psi), (1,)),
                           speeds, "Psi [rad]", np.linspace(0, math.pi / 2, 7), hub="prescribed", tol=1e-6)
    print("\nPsi [deg] | first unstable speed, S = 100, prescribed hub [rad/s]")
    print("---|---")
    for i, v in enumerate(psimap.values):
        print(f"{math.degrees(v):.0f} | {psimap.first_unstable_speed[i]:.2f}")
    if args.plots:
        out = Path(args.plots)
        out.mkdir(parents=True, exist_ok=True)
        smap.plot(out / "stability_S.png", title="Ψ = 0, isotropic base, prescribed hub")
        psimap.plot(out / "stability_psi.png", title="S = 100, prescribed hub")
        for psi in (0, 45, 90):
            m = armocp.ArmModel(armocp.ArmParameters.paper(setting_angle=math.radians(psi), **RIGID), (1, 2, 3))
            campbell(m, np.linspace(0, 60, 241)).plot(out / f"campbell_psi{psi}.png",
                                                       title=f"Campbell diagram, Ψ = {psi}°, rigid base")


if __name__ == "__main__":
    main()
