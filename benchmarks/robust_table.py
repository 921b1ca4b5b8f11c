"""Robustness to a stiffness error: residual vibration against EI error for five torques.

    python benchmarks/robust_table.py [out.png]

The paper's cycloidal torque, ZV and ZVD shapers and the nominal optimal torque are designed on
the nominal model; the robust optimal torque on EI x (0.80, 0.85, ..., 1.20) (nine models, the
worst terminal energy). Each is then re-simulated (CVODES, rtol 1e-10, 5 s coast) on arms whose EI
is off by -20 % ... +20 % in steps of 2.5 % -- half of them between the robust design points --
with the base stiffness K unchanged. Prints a markdown table and saves the plot.
"""

from __future__ import annotations

import math
import sys
import time

import armocp
from armocp.ocp import Collocation, RestToRest, solve_rest_to_rest
from armocp.report import residual_table
from armocp.shaping import shaped_torque

ANGLE = math.radians(22.5)
ERRORS = tuple(round(-0.2 + 0.025 * k, 4) for k in range(17))
DESIGN = (0.80, 0.85, 0.90, 0.95, 1.05, 1.10, 1.15, 1.20)


def torques(nominal: armocp.ArmModel, robust_factors=DESIGN) -> tuple[dict, dict]:
    """The five torques on the nominal model, and the two OCP results."""
    paper = armocp.cycloidal_torque(nominal, ANGLE, 5.0)
    zv, zvd = shaped_torque(nominal, paper, "zv"), shaped_torque(nominal, paper, "zvd")
    method = Collocation(40, 5)
    nom = solve_rest_to_rest(RestToRest(nominal, ANGLE, 5.0), method)
    others = tuple(armocp.ArmModel(nominal.params.with_rigidity_error(f), nominal.modes) for f in robust_factors)
    rob = solve_rest_to_rest(RestToRest(nominal, ANGLE, 5.0, robust_models=others, robust_measure="worst"), method)
    return ({"paper": (paper, 5.0), "ZV": (zv, zv.duration), "ZVD": (zvd, zvd.duration),
             "optimal": (nom.torque, 5.0), "robust optimal": (rob.torque, 5.0)}, {"optimal": nom, "robust": rob})


def main(out: str | None = "benchmarks/robust_ei.png") -> list[dict]:
    t0 = time.perf_counter()
    nominal = armocp.ArmModel(armocp.ArmParameters.paper(), (1,))
    tq, results = torques(nominal)
    for name, r in results.items():
        print(f"{name}: {r.status}, {r.stats['iterations']} iterations, {r.stats['solve_time']:.1f} s, "
              f"peak torque {r.stats['peak_torque']:.4f} N m")
    models = {e: armocp.ArmModel(nominal.params.with_rigidity_error(1 + e), (1,)) for e in ERRORS}
    rows = residual_table(tq, models)
    names = list(tq)
    print("EI error | " + " | ".join(f"{n} [m]" for n in names))
    print("---|" + "---|" * len(names))
    for e in ERRORS:
        vals = {r["torque"]: r["residual_tip_amplitude_m"] for r in rows if r["model"] == e}
        print(f"{e:+.1%} | " + " | ".join(f"{vals[n]:.3e}" for n in names))
    print(f"({time.perf_counter() - t0:.1f} s)")
    if out:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for n in names:
            ax.semilogy([100 * e for e in ERRORS],
                        [next(r["residual_tip_amplitude_m"] for r in rows if r["model"] == e and r["torque"] == n)
                         for e in ERRORS], marker="o", label=n)
        ax.axvspan(-20, 20, color="0.94", zorder=0, label="robust design range")
        ax.set_xlabel("EI error [%] (base stiffness unchanged)")
        ax.set_ylabel("residual tip amplitude [m]")
        ax.set_title("22.5° in 5 s, mode 1, paper base: sensitivity to EI")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        fig.savefig(out, dpi=120)
        plt.close(fig)
        print(f"saved {out}")
    return rows


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "benchmarks/robust_ei.png")
