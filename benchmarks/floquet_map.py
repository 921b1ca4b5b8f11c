"""Floquet stability over hub speed for Table 1 with S1 = 100, S2 = 1e6 (the paper's Figs. 18-21 base).

    python benchmarks/floquet_map.py [--hub prescribed] [--out benchmarks/floquet_map_steady.csv] [--modes 1] [--from-rest]

Prints, for each steady hub speed, the largest Floquet multiplier modulus over the period pi/Omega,
the growth rate log|mu|/T [1/s], how the orbit was found (from rest, or followed from the previous or
the next speed: floquet_sweep's continuation) and how far the arm bends on it (the largest |tip deflection|
over the period, over the arm's length), the unstable ranges and the time, and writes a CSV.
``--from-rest``: every speed found from rest alone (continuation=False).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import armocp
from armocp.linear import floquet_sweep

SPEEDS = [0.1, 0.16, 0.3, 0.6, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 6.5, 7.0, 7.5, 8.0, 10.0, 15.0, 20.0, 30.0]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="benchmarks/floquet_map_steady.csv")
    ap.add_argument("--hub", default="prescribed", choices=["prescribed", "free"])
    ap.add_argument("--modes", type=int, default=1, help="the model's modes 1..N (default 1)")
    ap.add_argument("--from-rest", action="store_true", help="each speed from rest alone (no continuation)")
    ap.add_argument("--speeds", type=float, nargs="+", default=SPEEDS)
    args = ap.parse_args()
    model = armocp.ArmModel(armocp.ArmParameters.paper(S1=100.0, S2=1e6), tuple(range(1, args.modes + 1)))
    t0 = time.perf_counter()
    res = floquet_sweep(model, args.speeds, args.hub, rtol=1e-9, atol=1e-11, continuation=not args.from_rest)
    elapsed = time.perf_counter() - t0
    for s, mu, g, how, tip in zip(res.hub_speeds, res.max_multiplier, res.growth, res.found_by, res.tip_amplitude):
        print(f"Omega {s:7.3f} rad/s  max |mu| {mu:.9f}  growth {g:+.3e} 1/s  found by {how or '-':8s}  "
              f"max |tip|/l {tip:.4f}")
    print("unstable ranges (grid speeds):", res.unstable_ranges, "; no periodic orbit at:",
          [float(s) for s in res.no_orbit], f"; {elapsed:.0f} s")
    np.savetxt(args.out, np.c_[res.hub_speeds, res.max_multiplier, res.growth, res.tip_amplitude], delimiter=",",
               fmt="%.10g", header="hub_speed_rad_s,max_multiplier,growth_1_s,tip_amplitude_over_length",
               comments=f"# benchmarks/floquet_map.py: Table 1, S1 = 100, S2 = 1e6, modes 1-{args.modes}, {args.hub} hub, "
                        f"period pi/Omega, {'from rest' if args.from_rest else 'continuation'}\n")


if __name__ == "__main__":
    main()
