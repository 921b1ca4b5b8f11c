"""Floquet stability over hub speed for Table 1 with S1 = 100, S2 = 1e6 (the paper's Figs. 18-21 base).

    python docs/floquet_map.py [--hub prescribed] [--out docs/floquet_map.csv]

Prints, for each steady hub speed, the largest Floquet multiplier modulus over the period pi/Omega
and the growth rate log|mu|/T [1/s] (mode 1), the unstable ranges, and writes a CSV.
"""

from __future__ import annotations

import argparse

import numpy as np

import armocp
from armocp.linear import floquet_sweep

SPEEDS = [0.1, 0.16, 0.3, 0.6, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 6.5, 7.0, 7.5, 8.0, 10.0, 15.0, 20.0, 30.0]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/floquet_map.csv")
    ap.add_argument("--hub", default="prescribed", choices=["prescribed", "free"])
    args = ap.parse_args()
    model = armocp.ArmModel(armocp.ArmParameters.paper(S1=100.0, S2=1e6), (1,))
    res = floquet_sweep(model, SPEEDS, args.hub, rtol=1e-9, atol=1e-11)
    for s, mu, g in zip(res.hub_speeds, res.max_multiplier, res.growth):
        print(f"Omega {s:7.3f} rad/s  max |mu| {mu:.9f}  growth {g:+.3e} 1/s")
    print("unstable ranges (grid speeds):", res.unstable_ranges, "; no periodic orbit at:", list(res.no_orbit))
    np.savetxt(args.out, np.c_[res.hub_speeds, res.max_multiplier, res.growth], delimiter=",", fmt="%.10g",
               header="hub_speed_rad_s,max_multiplier,growth_1_s",
               comments=f"# docs/floquet_map.py: Table 1, S1 = 100, S2 = 1e6, mode 1, {args.hub} hub, period pi/Omega\n")


if __name__ == "__main__":
    main()
