"""Why the tracking loop cannot give 100x on a payload 50 % heavier than designed: the hub's late correction.

Design: Table 1 with a tip payload m_t = 0.1 m_b (1.204 kg), modes 1-3, its optimal torque (22.5 deg in 5 s)
and the tracking controllers (default weights and ``DAMPING_FIRST``, the precise sensors of the acceptance
test: 2e-7 rad encoder, 2e-4 N m strain gauge). True plant: modes 1-5, payload 1.5 m_t, EI x 0.8. Everything
here is on the zero-order-hold linearisations (free hub, at rest), which agree with the nonlinear loop to
4.5e-9 m on the tip (docs/guide/closed_loop.md); no noise in the runs.

It prints

* the quasi-static tip deflection per unit hub angular acceleration of the true arm (the flexible
  coordinates with q'' = 0 under a steady hub acceleration): what any hub motion after the end costs;
  beside it the static cantilever under the same inertial loads (beam theory, an independent check);
* for each controller, the hub-angle error at the end of the manoeuvre, the tip deflection, the hub
  acceleration and their ratio at t_end + 0.5 s and t_end + 1 s, and the slowest closed-loop poles;
* the hub acceleration the 100x bar allows one second after the end.

Run: ``python benchmarks/closed_loop_payload_limits.py`` (about 20 s).
"""

from __future__ import annotations

import math

import numpy as np

import armocp
from armocp.closed_loop import DAMPING_FIRST, design_tracking_controller
from armocp.linear import linearize
from armocp.ocp import RestToRest, solve_rest_to_rest

TS, T_END, T_FINAL = 0.005, 5.0, 8.0
PRECISION = {"hub_angle": 2e-7, "root_moment": 2e-4}


def discrete_plant(params: armocp.ArmParameters, modes: tuple[int, ...]):
    """(A, B, C) of the ZOH free-hub linearisation; C rows: hub_angle, root_moment, tip_deflection."""
    import control

    s = linearize(armocp.ArmModel(params, modes), 0.0, hub="free")
    labels = list(s.output_labels)
    C = np.vstack([s.C[labels.index(n)] for n in ("hub_angle", "root_moment", "tip_deflection")])
    d = control.c2d(control.ss(s.A, s.B, C, np.zeros((3, 1))), TS)
    return np.asarray(d.A), np.asarray(d.B)[:, 0], np.asarray(d.C), s


def quasi_static_tip(s) -> float:
    """Tip deflection [m] per unit hub acceleration [rad/s^2] with q'' = 0 and the base at rest (velocities 0)."""
    names = list(s.state_labels)
    n = len(names) // 2
    A, B = np.asarray(s.A), np.asarray(s.B)
    iphi = names.index("phi")
    iq = [i for i, name in enumerate(names[:n]) if name != "phi"]  # q and the base coordinates, at rest
    rows = [n + iphi] + [n + i for i in iq]
    unknowns = np.column_stack([A[rows][:, iq], B[rows]])          # q, the base and the torque that holds them
    rhs = np.zeros(len(rows))
    rhs[0] = 1.0
    sol = np.linalg.solve(unknowns, rhs)
    x = np.zeros(2 * n)
    x[iq] = sol[:-1]
    return float(np.asarray(s.C)[list(s.output_labels).index("tip_deflection")] @ x)


def cantilever_tip(q: armocp.ArmParameters) -> float:
    """The same [m per rad/s^2] from beam theory: a clamped Euler-Bernoulli cantilever under the inertial loads of a
    unit hub acceleration, m (r + x) along the span (a uniform part m r and a linear part m x), m_t (r + l) and
    J_t at the tip: m r l^4 / (8 EI) + 11 m l^5 / (120 EI) + m_t (r + l) l^3 / (3 EI) + J_t l^2 / (2 EI)."""
    m, r, length, EI = q.mass_per_length, q.hub_radius, q.length, q.flexural_rigidity
    return (m * r * length**4 / 8 + 11 * m * length**5 / 120 + q.tip_mass * (r + length) * length**3 / 3
            + q.tip_inertia * length**2 / 2) / EI


def main() -> None:
    p = armocp.ArmParameters.paper()
    p = p.replace(tip_mass=0.1 * p.arm_mass)
    true = p.replace(tip_mass=1.5 * p.tip_mass).with_rigidity_error(0.8)
    design = armocp.ArmModel(p, (1, 2, 3))
    sol = solve_rest_to_rest(RestToRest(design, math.radians(22.5), T_END))
    t = np.arange(int(round(T_FINAL / TS)) + 1) * TS
    uff = sol.torque(t)
    A, B, C, s = discrete_plant(true, (1, 2, 3, 4, 5))
    Ar, Br, Cr, _ = discrete_plant(p, (1, 2, 3))
    qs = quasi_static_tip(s)
    print(f"true arm (payload 1.5 m_t, EI x 0.8, modes 1-5): quasi-static tip {qs:+.4f} m per rad/s^2 of hub acceleration; "
          f"static cantilever under the same inertial loads: {cantilever_tip(true):.4f} m per rad/s^2")

    x, ref = np.zeros(Ar.shape[0]), np.zeros((t.size, 2))
    for k in range(t.size):
        ref[k] = (Cr @ x)[:2]
        x = Ar @ x + Br * uff[k]
    x, ff_tip = np.zeros(A.shape[0]), np.zeros(t.size)
    for k in range(t.size):
        ff_tip[k] = (C @ x)[2]
        x = A @ x + B * uff[k]
    window = t >= T_END + 1.0 - 1e-9
    ff = float(np.abs(ff_tip[window]).max())
    print(f"feedforward alone: residual {ff:.3e} m (largest |tip| over [t_end + 1, t_end + 3] s); the 100x bar: "
          f"{ff / 100:.2e} m, i.e. a hub acceleration below {ff / 100 / abs(qs):.1e} rad/s^2 one second after the end")

    for label, weights in (("default", {}), ("DAMPING_FIRST", dict(DAMPING_FIRST))):
        ctrl = design_tracking_controller(design, noise_std=PRECISION, **weights)
        cs = ctrl.controller_system()
        x, z = np.zeros(A.shape[0]), np.zeros(cs.A.shape[0])
        tip, hub = np.zeros(t.size), np.zeros(t.size)
        for k in range(t.size):
            out = C @ x
            tip[k], hub[k] = out[2], out[0] - ref[k, 0]
            dy = out[:2] - ref[k]
            u = float((cs.C @ z + cs.D @ dy)[0])
            z = cs.A @ z + cs.B @ dy
            x = A @ x + B * min(max(uff[k] + u, -10.0), 10.0)
        acc = np.gradient(np.gradient(hub, TS), TS)
        closed = np.block([[A + np.outer(B, cs.D @ C[:2]), np.outer(B, cs.C)], [cs.B @ C[:2], cs.A]])
        poles = np.log(np.linalg.eigvals(closed).astype(complex)) / TS
        slow = sorted({round(float(abs(v)), 2) for v in poles if abs(v) < 5.0})
        print(f"\n{label}: hub error at t_end {hub[int(T_END / TS)]:+.2e} rad; closed-loop poles below 5 rad/s: {slow} rad/s; "
              f"residual {np.abs(tip[window]).max():.3e} m ({ff / np.abs(tip[window]).max():.2f}x less than FF alone)")
        for dt in (0.5, 1.0):
            k = int(round((T_END + dt) / TS))
            print(f"  t_end + {dt:.1f} s: tip {tip[k]:+.3e} m, hub error {hub[k]:+.3e} rad, hub acceleration "
                  f"{acc[k]:+.3e} rad/s^2, quasi-static tip of that acceleration {qs * acc[k]:+.3e} m")


if __name__ == "__main__":
    main()
