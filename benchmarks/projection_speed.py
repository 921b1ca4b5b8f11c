"""One evaluation of the node form's ODE and of its Jacobian: projection form against the Euler-Lagrange step.

The paper's arm (Table 1, compliant base) on 3, 5 and 8 modes, at one random state: x' = ode(x, T)
and the Jacobian d x'/d x (what CVODES's Newton iterations evaluate) of ``ArmModel(...,
equations="projection")`` (the default of the node form) and ``equations="euler_lagrange"`` (the
automatic Euler-Lagrange step on the same energies), each timed as ``Function.map`` over 2000
states (Jacobian: 300) so that Python's call overhead is not counted; best of 3. Prints, asserts
nothing (docs/guide/model.md, "Projection form").

    python benchmarks/projection_speed.py
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

import armocp


def per_call(F: ca.Function, x: np.ndarray, n: int) -> float:
    """Seconds per evaluation of F(x, 0.3), best of 3 mapped runs over n copies."""
    Fm = F.map(n)
    X, T = np.tile(x[:, None], (1, n)), np.full((1, n), 0.3)
    Fm(X, T)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        Fm(X, T)
        best = min(best, time.perf_counter() - t0)
    return best / n


def main() -> None:
    p = armocp.ArmParameters.paper()
    print("node form, one evaluation [us] (Function.map, best of 3)")
    print(f"{'modes':>5s} {'equations':>15s} {'MX instr':>8s} {'ode':>8s} {'Jacobian':>9s} {'max rel diff':>13s}")
    for n in (3, 5, 8):
        x = np.random.default_rng(0).normal(size=2 * (n + 3)) * 0.01
        ref = None
        for equations in ("euler_lagrange", "projection"):
            m = armocp.ArmModel(p, tuple(range(1, n + 1)), equations=equations)
            xs, Ts = ca.MX.sym("x", m.n_states), ca.MX.sym("T")
            J = ca.Function("J", [xs, Ts], [ca.jacobian(m.ode(xs, Ts), xs)])
            y = np.array(m.ode(x, 0.3)).ravel()
            ref = y if ref is None else ref
            diff = np.abs(y - ref).max() / np.abs(ref).max()
            print(f"{n:5d} {equations:>15s} {m.ode.n_instructions():8d} {1e6 * per_call(m.ode, x, 2000):8.1f} "
                  f"{1e6 * per_call(J, x, 300):9.1f} {diff:13.1e}")


if __name__ == "__main__":
    main()
