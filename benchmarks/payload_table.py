"""Frequencies of the arm with a tip payload against the exact frequency equation, as the modes grow.

Hub clamped, rigid base, at rest: the clamped-free beam carrying a tip mass mu m_b and a rotary
inertia j m_b l^2, whose exact frequencies are beta p_n^2 with p_n the roots of
:func:`armocp.payload_modes.payload_frequency_determinant`. The model's are the eigenvalues of its
linearisation (:meth:`ArmModel.linear_matrices`, the hub row and column removed), for N assumed
modes of either basis. With the hub free (its inertia m_H R_H^2 / 2 + the arm's), the exact
frequencies are not in closed form here: the two bases at 14 modes are the reference.

    python benchmarks/payload_table.py            (prints the tables that docs/guide/model.md keeps)
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sl

import armocp
from armocp.payload_modes import payload_root

P0 = armocp.ArmParameters.paper(S1=math.inf, S2=math.inf)       # Table 1, rigid base


def loaded(mu: float, j: float) -> armocp.ArmParameters:
    """Table 1 on a rigid base with a payload of mass mu m_b and rotary inertia j m_b l^2."""
    return P0.replace(tip_mass=mu * P0.arm_mass, tip_inertia=j * P0.arm_mass * P0.length**2)


def frequencies(params: armocp.ArmParameters, n_modes: int, basis: str, hub: str = "clamped") -> np.ndarray:
    """The arm's lowest flexible frequencies over beta (that is, p_n^2) of the model at rest."""
    model = armocp.ArmModel(params, tuple(range(1, n_modes + 1)), basis=basis)
    M, _, K = model.linear_matrices()
    keep = np.arange(model.n_dof) if hub == "free" else np.arange(model.i_theta + 1, model.n_dof)
    w2 = sl.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    w = np.sqrt(np.clip(w2, 0.0, None)) / params.beta
    return w[1:] if hub == "free" else w          # the free hub's first is its rigid rotation (0)


def main() -> None:
    counts = (1, 2, 3, 4, 6, 8, 10, 12)
    print("Hub clamped, rigid base, at rest: |omega_n / omega_n,exact - 1| of the first three frequencies")
    print("mu = m_t/m_b | j = J_t/(m_b l^2) | basis        | exact p_n^2 (n = 1, 2, 3)  | "
          + " | ".join(f"N = {n:2d}" for n in counts) + "   (largest of the three; N < 3: of the first N)")
    for mu, j in ((0.5, 0.0), (1.0, 0.0), (2.0, 0.0), (1.0, 0.1)):
        exact = np.array([payload_root(n, mu, j) ** 2 for n in (1, 2, 3)])
        for basis in ("clamped_free", "payload"):
            errs = []
            for n in counts:
                f = frequencies(loaded(mu, j), n, basis)[: min(n, 3)]
                errs.append(float(np.max(np.abs(f / exact[: f.size] - 1.0))))
            print(f"{mu:12g} | {j:17g} | {basis:12s} | {', '.join(f'{e:.6f}' for e in exact):26s} | "
                  + " | ".join(f"{e:7.1e}" for e in errs))
    print("\nHub free (m_H = 50 kg, R_H = 0.2 m), rigid base, at rest: the first three flexible p_n^2 = omega_n / beta")
    for mu, j in ((1.0, 0.0), (1.0, 0.1)):
        for basis in ("clamped_free", "payload"):
            rows = [frequencies(loaded(mu, j), n, basis, hub="free")[:3] for n in (3, 6, 10, 14)]
            print(f"mu = {mu:g}, j = {j:g}, {basis:12s}: "
                  + "; ".join(f"N = {n}: " + ", ".join(f"{v:.6f}" for v in r) for n, r in zip((3, 6, 10, 14), rows)))


if __name__ == "__main__":
    main()
