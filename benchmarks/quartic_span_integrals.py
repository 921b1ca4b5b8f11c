"""A prototype, not in the package: the arm's energies truncated consistently at fourth order in the
deflection, against the exact node form, for the cost of one evaluation.

The node form (armocp.energies.node_energies) squares u = Q (w'^2/2 + w'^4/8) and u' at the K span
nodes; that needs the spectral cumulative matrix Q (K x K) inside the mass matrix, K^2 N flops. The
inextensibility expansion behind u already drops terms of sixth order (w'^6/16), so the terms of
int u^2 and int u'^2 beyond fourth order are no more accurate than those dropped. Keeping fourth
order only, the squares need u_2 = 1/2 q' H(xi) q alone, with H_ij(xi) = int_0^xi Phi_i' Phi_j'
tabulated once (K N^2 flops); the terms linear in u keep u_4 through the weights Q' W.

Prints, for N = 1, 3, 5, 8 modes: one evaluation of the ODE and of its Jacobian [us] (Function.map
over 200 random states), both forms, and their largest relative difference; then, at 3 modes, the
difference against the deflection amplitude (it falls like the fourth power: the truncation, not a
slip).

    python benchmarks/quartic_span_integrals.py
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

import armocp
from armocp.energies import mode_tables, split
from armocp.modes import cumulative_matrix, gauss_legendre


def quartic_energies(model, g, gd):
    """Kinetic and potential energy [J] of the bare arm, hub and base, to fourth order in the deflection."""
    p = model.params
    if p.has_payload:
        raise NotImplementedError("the prototype has no tip payload")
    l, mb = p.length, p.arm_mass
    X, Y, th, q = split(model, g)
    Xd, Yd, thd, qd = split(model, gd)
    xi, wq = gauss_legendre(model.nodes)
    Pn, D1n, D2n = mode_tables(model, xi)
    Qn = cumulative_matrix(model.nodes)
    K, N = D1n.shape
    H = np.einsum("kl,li,lj->kij", Qn, D1n, D1n)          # H_ij(xi_k) = int_0^xi Phi_i' Phi_j'
    # Hq[k, j] = sum_i H[k, i, j] q_i as one product: A has row k + K j, column i
    A = np.zeros((K * N, N))
    for j in range(N):
        A[j * K:(j + 1) * K, :] = H[:, :, j]
    A = ca.DM(A)
    c = p.C + xi
    cP = math.cos(p.setting_angle)          # the out-of-plane part joins: cos^2 + sin^2 of w_t^2
    W = ca.DM(wq)
    P, D1, D2 = ca.DM(Pn), ca.DM(D1n), ca.DM(D2n)
    omega = ca.DM(Qn.T @ wq)
    omega_c = ca.DM(Qn.T @ (wq * c))
    H1 = ca.DM(np.einsum("k,kij->ij", wq, H))
    Hc = ca.DM(np.einsum("k,kij->ij", wq * c, H))
    Mpp = ca.DM((Pn.T * wq) @ Pn)
    p1 = ca.DM(wq @ Pn)
    pc = ca.DM((wq * c) @ Pn)
    w1, w1d, w2 = ca.mtimes(D1, q), ca.mtimes(D1, qd), ca.mtimes(D2, q)
    Hq = ca.reshape(ca.mtimes(A, q), K, N)               # du2/dq at the nodes
    u2 = 0.5 * ca.mtimes(Hq, q)
    ud2 = ca.mtimes(Hq, qd)
    int_u2 = 0.5 * ca.dot(q, ca.mtimes(H1, q))
    int_cu2 = 0.5 * ca.dot(q, ca.mtimes(Hc, q))
    int_u4 = 0.125 * ca.dot(omega, w1**4)
    int_cu4 = 0.125 * ca.dot(omega_c, w1**4)
    int_ud4 = 0.5 * ca.dot(omega, w1**3 * w1d)
    int_ud2 = ca.dot(ca.mtimes(H1, q), qd)
    Pq, Pqd = ca.mtimes(P, q), ca.mtimes(P, qd)
    ct, st = ca.cos(th), ca.sin(th)
    Vr, Vt = Xd * ct + Yd * st, Yd * ct - Xd * st
    int_b = cP * ca.dot(p1, q)
    int_bb = cP**2 * ca.dot(q, ca.mtimes(Mpp, q))
    int_cmu2 = float(wq @ c**2) - 2 * int_cu2 - 2 * int_cu4 + ca.dot(W, u2**2)
    quad = (Vr**2 + Vt**2 + thd**2 * (int_bb + int_cmu2) + ca.dot(W, ud2**2) + ca.dot(qd, ca.mtimes(Mpp, qd))
            - 2 * Vr * thd * int_b - 2 * Vr * (int_ud2 + int_ud4) + 2 * thd * cP * ca.dot(W, Pq * ud2)
            + 2 * Vt * thd * (float(wq @ c) - int_u2 - int_u4) + 2 * Vt * cP * ca.dot(p1, qd)
            + 2 * thd * cP * (ca.dot(pc, qd) - ca.dot(W, u2 * Pqd)))
    kinetic_arm = 0.5 * mb * l**2 * quad
    kinetic_hub = 0.5 * p.hub_mass * l**2 * (Xd**2 + Yd**2) + 0.25 * p.hub_mass * p.hub_radius**2 * thd**2
    bending = 0.5 * p.flexural_rigidity / l * ca.dot(W, w2**2 + (w1 * w2) ** 2)
    springs = 0.0 if model.rigid_base else 0.5 * l**2 * (p.K_X * X**2 + p.K_Y * Y**2)
    return kinetic_arm + kinetic_hub, bending + springs


class Quartic(armocp.ArmModel):
    """ArmModel with the fourth-order energies (the hook notebooks/04 also uses)."""

    def _energies(self, g, gd, *, quadratic=False):
        if quadratic:
            return super()._energies(g, gd, quadratic=True)
        return quartic_energies(self, g, gd)


def per_evaluation(model, xs):
    F = model.ode.map(xs.shape[1])
    F(xs, 1.0)
    t0 = time.perf_counter()
    for _ in range(5):
        F(xs, 1.0)
    ode = (time.perf_counter() - t0) / (5 * xs.shape[1])
    J = ca.Function("J", [model._x, model._T], [ca.jacobian(model._xdot, model._x)])
    t0 = time.perf_counter()
    for k in range(50):
        J(xs[:, k], 1.0)
    return ode, (time.perf_counter() - t0) / 50


def states(model, amplitude, n, seed=0):
    xs = np.random.default_rng(seed).normal(size=(model.n_states, n))
    xs[:model.i_theta] *= 1e-6
    xs[model.i_q] *= amplitude
    xs[model.n_dof + model.i_q.start:model.n_dof + model.i_q.stop] *= 10 * amplitude
    return xs


def main():
    p = armocp.ArmParameters.paper()
    print(f"{'N':>2s} {'K':>3s} {'ode exact [us]':>15s} {'ode quartic':>12s} {'jac exact [us]':>15s} {'jac quartic':>12s} "
          f"{'rel. diff (q ~ 1e-3)':>21s}")
    for n in (1, 3, 5, 8):
        modes = tuple(range(1, n + 1))
        exact, quartic = armocp.ArmModel(p, modes, span_integrals="nodes"), Quartic(p, modes, span_integrals="nodes")
        xs = states(exact, 1e-3, 200)
        (oe, je), (oq, jq) = per_evaluation(exact, xs), per_evaluation(quartic, xs)
        fe, fq = np.array(exact.ode.map(200)(xs, 1.0)), np.array(quartic.ode.map(200)(xs, 1.0))
        diff = float((np.abs(fe - fq).max(axis=1) / np.abs(fe).max(axis=1)).max())
        print(f"{n:2d} {exact.nodes:3d} {oe * 1e6:15.1f} {oq * 1e6:12.1f} {je * 1e6:15.0f} {jq * 1e6:12.0f} {diff:21.2e}")
    modes = (1, 2, 3)
    exact, quartic = armocp.ArmModel(p, modes, span_integrals="nodes"), Quartic(p, modes, span_integrals="nodes")
    print("\n3 modes, one random state scaled: amplitude of q, largest relative difference of x' and of M")
    for a in (1e-2, 1e-3, 1e-4):
        x = states(exact, a, 1, seed=1)[:, 0]
        fe, fq = np.array(exact.ode(x, 1.0)).ravel(), np.array(quartic.ode(x, 1.0)).ravel()
        Me, Mq = np.array(exact.mass_matrix(x[:exact.n_dof])), np.array(quartic.mass_matrix(x[:exact.n_dof]))
        print(f"  {a:7.0e} {np.abs(fe - fq).max() / np.abs(fe).max():10.2e} {np.abs(Me - Mq).max() / np.abs(Me).max():10.2e}")


if __name__ == "__main__":
    main()
