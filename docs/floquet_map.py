"""Floquet stability over hub speed for Table 1 with S1 = 100, S2 = 1e6 (the paper's Figs. 18-21 base).

    python docs/floquet_map.py [--out docs/floquet_map.csv]

Prints, for each steady hub speed, the largest Floquet multiplier modulus over the period pi/Omega
and the growth rate log|mu|/T [1/s], for a prescribed and a free hub (mode 1), and writes a CSV.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import armocp
from armocp.linear import floquet


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/floquet_map.csv")
    ap.add_argument("--speeds", type=int, default=40)
    args = ap.parse_args()
    model = armocp.ArmModel(armocp.ArmParameters.paper(S1=100.0, S2=1e6), (1,))
    speeds = np.linspace(0.5, 20.0, args.speeds)
    rows = []
    for Om in speeds:
        row = [Om]
        for hub in ("prescribed", "free"):
            r = floquet(model, float(Om), hub, rtol=1e-9, atol=1e-11)
            mu = r.max_multiplier
            row += [mu, math.log(mu) / r.period]
        rows.append(row)
        print(f"Omega {Om:7.3f} rad/s  prescribed |mu| {row[1]:.8f} ({row[2]:+.2e} 1/s)   "
              f"free |mu| {row[3]:.8f} ({row[4]:+.2e} 1/s)", flush=True)
    np.savetxt(args.out, np.array(rows), delimiter=",", fmt="%.10g",
               header="hub_speed_rad_s,prescribed_max_multiplier,prescribed_growth_1_s,free_max_multiplier,free_growth_1_s",
               comments="# docs/floquet_map.py: Table 1, S1 = 100, S2 = 1e6, mode 1, period pi/Omega\n")


if __name__ == "__main__":
    main()
