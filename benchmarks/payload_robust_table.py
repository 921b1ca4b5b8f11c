"""Torques for an arm whose payload is not known exactly: nominal, robust over the payload range, shapers.

Table 1 arm on the paper's base (S1 = S2 = 1e6), 22.5 deg in 5 s. The payload (a point mass at the
tip) is nominally the arm's own mass m_b and lies anywhere in [0, 2 m_b]. Designed on 5 modes
(each model in its payload basis, ``basis="auto"``; a 3-mode design leaves 17 um on 5 modes at the
nominal payload): the optimal torque for the nominal payload, the torque robust over the range
(single shooting on 120 torque pieces, ``robust_measure="sum"`` over the 21 payloads of ``DESIGN``
beside the nominal: dense at the light end, where the first frequency moves fastest), and the paper's cycloid
and the ZVD shaper designed at the nominal payload. Each is verified (``armocp.report.replay``,
rtol 1e-10) on the 7-mode model at the 31 payloads of ``CHECK`` (the design points and the points
between): the residual (largest |tip deflection| over the 5 s coast after the torque ends) and
the hub angle at the end (a heavier arm turns less under the same torque: what only feedback
corrects).

    python benchmarks/payload_robust_table.py [--figure benchmarks/payload_robust.png]    (about 25 min on 2 cores)
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import armocp
from armocp.ocp import RestToRest, SingleShooting, SolverOptions, solve_rest_to_rest
from armocp.report import replay
from armocp.shaping import shaped_torque
from armocp.signals import RESIDUAL_DEFINITION

P0 = armocp.ArmParameters.paper()
MB = P0.arm_mass
ANGLE, DURATION, COAST = math.radians(22.5), 5.0, 5.0
NOMINAL = 1.0                                    # payload / m_b
DESIGN = (0.0, 0.0078125, 0.015625, 0.0234375, 0.03125, 0.0390625, 0.046875, 0.0625, 0.078125, 0.09375, 0.109375,
          0.125, 0.1875, 0.25, 0.375, 0.5, 0.75, 1.25, 1.5, 1.75, 2.0)                  # 21, beside the nominal 1.0
#: the robust torque's grid: 60 pieces (the default) cannot quiet 22 models at once (1.8 um at no payload)
ROBUST_PIECES = 120
CHECK = tuple(np.round(np.concatenate([np.arange(0.0, 0.0625, 0.0078125), np.arange(0.0625, 0.125, 0.015625),
                                       np.arange(0.125, 0.5, 0.0625), np.arange(0.5, 2.0001, 0.125)]), 7))   # 31
DESIGN_MODES, CHECK_MODES = (1, 2, 3, 4, 5), (1, 2, 3, 4, 5, 6, 7)
BAR = 1e-6


def model(ratio: float, modes: tuple[int, ...]) -> armocp.ArmModel:
    """The arm with a tip mass ratio * m_b."""
    return armocp.ArmModel(P0.replace(tip_mass=ratio * MB), modes)


def residual(m: armocp.ArmModel, torque, t_end: float) -> tuple[float, float]:
    """(residual [m], hub angle at t_end [deg]) of the torque replayed on m."""
    tr = replay(m, torque, t_end, coast=COAST)
    after = tr.t >= t_end - 1e-12
    return float(np.abs(tr.tip_deflection[after]).max()), math.degrees(float(np.interp(t_end, tr.t, tr.hub_angle)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--figure", help="write the residual against payload to this PNG")
    args = ap.parse_args()
    nominal = model(NOMINAL, DESIGN_MODES)
    torques = {}
    t0 = time.perf_counter()
    opt = solve_rest_to_rest(RestToRest(nominal, ANGLE, DURATION))
    print(f"nominal optimal: {opt.status}, {time.perf_counter() - t0:.1f} s; {opt.message}")
    torques["optimal (nominal)"] = (opt.torque, DURATION)
    t0 = time.perf_counter()
    rob = solve_rest_to_rest(RestToRest(nominal, ANGLE, DURATION, robust_models=tuple(model(r, DESIGN_MODES) for r in DESIGN),
                                        robust_measure="sum"), SingleShooting(intervals=ROBUST_PIECES),
                             options=SolverOptions(max_time=1500.0))
    print(f"robust optimal over payloads {(NOMINAL,) + DESIGN} m_b: {rob.status}, {time.perf_counter() - t0:.1f} s; "
          f"{rob.message}")
    torques["robust optimal"] = (rob.torque, DURATION)
    paper = armocp.cycloidal_torque(nominal, ANGLE, DURATION)
    torques["paper (cycloid)"] = (paper, DURATION)
    for kind in ("zvd",):
        s = shaped_torque(nominal, paper, kind)
        torques[kind.upper()] = (s, s.duration)
    peak = {k: float(np.abs(T(np.linspace(0.0, te, 4001))).max()) for k, (T, te) in torques.items()}
    checks = {r: model(r, CHECK_MODES) for r in CHECK}
    rows = {k: [residual(checks[r], T, te) for r in CHECK] for k, (T, te) in torques.items()}
    print(f"\nresidual [m] on the {len(CHECK_MODES)}-mode model ({RESIDUAL_DEFINITION}); payload m_t / m_b "
          f"(m_b = {MB:.4g} kg); bar {BAR:g} m")
    print("| torque | duration [s] | peak [N m] | " + " | ".join(f"{r:g}" for r in CHECK) + " | worst over [0, 2] |")
    print("|---|---|---|" + "---|" * (len(CHECK) + 1))
    for k, vals in rows.items():
        res = [v[0] for v in vals]
        print(f"| {k} | {torques[k][1]:.3f} | {peak[k]:.3f} | " + " | ".join(f"{v:.2e}" for v in res)
              + f" | {max(res):.2e} ({max(res) / BAR:.3g} x bar) |")
    print("\nhub angle at the end of the torque [deg] (22.5 at the nominal payload)")
    print("| torque | " + " | ".join(f"{r:g}" for r in CHECK) + " |")
    print("|---|" + "---|" * len(CHECK))
    for k, vals in rows.items():
        print(f"| {k} | " + " | ".join(f"{v[1]:.3f}" for v in vals) + " |")
    if args.figure:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
        for k, vals in rows.items():
            ax.semilogy(CHECK, [max(v[0], 1e-12) for v in vals], "o-", lw=1.1, ms=4, label=k)
        ax.axhline(BAR, color="r", ls=":", lw=0.9, label="1 µm")
        for r in (NOMINAL,) + DESIGN:
            ax.axvline(r, color="0.8", lw=0.6, zorder=0)
        ax.set(xlabel="payload m_t / m_b", ylabel="residual tip vibration [m]",
               title=f"22.5° in 5 s, verified on {len(CHECK_MODES)} modes (grey: the robust design's payloads)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, ncol=2)
        fig.savefig(args.figure, dpi=110)
        print(f"\nwrote {args.figure}")


if __name__ == "__main__":
    main()
