"""The tip deflection and hub speed along the paper's manoeuvre, the unconstrained optimum against |tip| <= 10 mm.

The paper's arm designed on five modes, 22.5 deg in 5 s, the default method (single shooting), verified on five and
on seven modes. Prints each torque's status, verified peaks and residuals on both models, and writes the figure
(the design model's verification, the manoeuvre and 1 s of the coast) that README.md and docs/guide/ocp.md link.

    python benchmarks/constrained_tip_figure.py [--figure benchmarks/constrained_tip.png]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

import armocp
from armocp.ocp import RestToRest, solve_rest_to_rest

ANGLE, DURATION, BOUND = math.radians(22.5), 5.0, 0.010      # [rad], [s], [m]
HERE = Path(__file__).resolve().parent


def peaks(verification: object, t_end: float) -> tuple[float, float]:
    """The largest |tip deflection| [m] and |hub speed| [rad/s] of a verification's trajectory over [0, t_end]."""
    traj = verification.trajectory
    on = traj.t <= t_end
    return float(np.max(np.abs(traj.tip_deflection[on]))), float(np.max(np.abs(traj.hub_speed[on])))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figure", type=Path, default=HERE / "constrained_tip.png")
    args = ap.parse_args()
    model = armocp.ArmModel(armocp.ArmParameters.paper(), (1, 2, 3, 4, 5))
    runs = {}
    print("torque | status | call [s] | peak |tip| 5 / 7 modes [mm] | peak |hub speed| 5 / 7 modes [rad/s] "
          "| residual 5 / 7 modes [m]")
    for label, cons in (("unconstrained", {}), ("|tip| <= 10 mm", {"tip_deflection": BOUND})):
        t0 = time.perf_counter()
        r = runs[label] = solve_rest_to_rest(RestToRest(model, ANGLE, DURATION, constraints=cons))
        wall = time.perf_counter() - t0
        (tip5, hub5), (tip7, hub7) = peaks(r.verification, r.final_time), peaks(r.richer, r.final_time)
        print(f"{label} | {r.status} | {wall:.2f} | {1e3 * tip5:.3f} / {1e3 * tip7:.3f} | {hub5:.4f} / {hub7:.4f} | "
              f"{r.verification.residual_tip_amplitude:.2g} / {r.richer.residual_tip_amplitude:.2g}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(7.5, 5.6), sharex=True, constrained_layout=True)
    for label, r in runs.items():                       # the design model's verification
        traj = r.verification.trajectory
        keep = traj.t <= DURATION + 1.0
        axes[0].plot(traj.t[keep], 1e3 * traj.tip_deflection[keep], lw=1.2, label=label.replace("<=", "≤"))
        axes[1].plot(traj.t[keep], traj.hub_speed[keep], lw=1.2, label=label)
    for sign in (1, -1):
        axes[0].axhline(sign * 1e3 * BOUND, color="k", ls="--", lw=0.8)
    axes[0].set(ylabel="tip deflection [mm]",
                title="22.5° in 5 s, the paper's arm on five modes (verified, CVODES 1e-10)")
    axes[1].set(ylabel="hub speed θ′ [rad/s]", xlabel="time t [s]")
    for ax in axes:
        ax.axvline(DURATION, color="0.6", ls=":", lw=0.8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    fig.savefig(args.figure, dpi=110)
    print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
