"""A prototype of the condensed Radau collocation, for measurement (not a route of the package).

The discrete equations are those of ``armocp.ocp.collocation`` (Radau IIA of degree 5, the implicit form
M(g) a = f + B T with the accelerations as unknowns, T and T' states, the jerk T'' constant on each interval,
the same scaling), on the paper's rest-to-rest case with the jerk objective, no path constraints and a fixed
final time. What differs is what IPOPT sees: its variables are the mesh states and the jerk only,
z = (Y_0, U_0, Y_1, U_1, ..., Y_N), and its constraints the continuity F(Y_k, U_k) = Y_(k+1). Each interval's
collocation-point states and accelerations W_k are the root of its collocation block G(W_k; Y_k, U_k) = 0,
found by Newton's method on all intervals at once (a chord iteration with the last point's inverse Jacobian,
then one Jacobian at the root), with the point functions of armocp for the equations of motion
(``derivatives._motion_rows``: values on the model, derivatives on the twin on fewer span nodes). The
derivatives are the implicit function theorem's, exact: dW/dp = -G_W^-1 G_p, and the Hessian of lambda . F
is S^T (sum over the points of the motion rows' Hessian with the adjoint's multipliers) S with
S = dW/dp, the adjoint mu = -G_W^-T E^T lambda (the collocation rows are linear). IPOPT is called through
CasADi with Python callbacks for g, its Jacobian and the Lagrangian's Hessian.

``base="flexible"`` keeps the compliant base in the NLP with its end state free (as armocp's
``base="flexible"`` on a mesh that does not resolve it); ``"rigid"`` takes the rigid-base twin.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline

import armocp
from armocp import cycloidal_torque, simulate
from armocp.inputs import PiecewiseQuadraticTorque
from armocp.ocp import RestToRest, SolverOptions
from armocp.ocp.collocation import derivatives
from armocp.ocp.collocation.nlp_model import _rigid_twin
from armocp.ocp.collocation.transcription import _lagrange_tables
from armocp.ocp.collocation.warmstart import _scales, _torque_jerk, _torque_rate
from armocp.ocp.problem import _torque_scale


class _Fn(ca.Callback):
    """A CasADi function evaluated by a Python callable on dense numpy inputs."""

    def __init__(self, name, fn, ins, outs, names_in=None, names_out=None, jacobian=None):
        ca.Callback.__init__(self)
        self._fn, self._ins, self._outs, self._jac = fn, ins, outs, jacobian
        self._names = (names_in, names_out)
        self.construct(name, {})

    def get_n_in(self):
        return len(self._ins)

    def get_n_out(self):
        return len(self._outs)

    def get_name_in(self, i):
        return self._names[0][i] if self._names[0] else f"i{i}"

    def get_name_out(self, i):
        return self._names[1][i] if self._names[1] else f"o{i}"

    def get_sparsity_in(self, i):
        return self._ins[i]

    def get_sparsity_out(self, i):
        return self._outs[i]

    def eval(self, args):
        out = self._fn(*[np.array(a).ravel() for a in args])
        return [ca.DM(sp, np.asarray(v, dtype=float).ravel()) for sp, v in zip(self._outs, out)]

    def has_jacobian(self):
        return self._jac is not None

    def get_jacobian(self, name, inames, onames, opts):
        return self._jac(name, inames, onames, opts)


def solve_condensed(model: armocp.ArmModel, angle: float, duration: float, intervals: int, *, base: str = "rigid",
                    degree: int = 5):
    """The condensed transcription of the rest-to-rest problem on ``model``; returns (torque, stats)."""
    t0, c0 = time.perf_counter(), time.process_time()
    pr = RestToRest(model, angle, duration)
    m = _rigid_twin(model) if base == "rigid" else model
    nd, nx, d, N, tf = m.n_dof, m.n_states, degree, intervals, duration
    ny, iT, idT = nx + 2, nx, nx + 1
    tau, C, Dw, _ = _lagrange_tables(d, "radau")
    h = tf / N
    tm = np.linspace(0.0, tf, N + 1)
    guess = cycloidal_torque(model, angle, tf)
    warm = simulate(m, guess, tf, t_eval=np.linspace(0.0, tf, 20 * N + 1), rtol=1e-8, atol=1e-11)
    Tn = _torque_scale(model, pr.rotation, tf)
    ys, an, us, rs = _scales(pr, (m,), warms=[warm], torque_scale=Tn, tf=tf)
    ys, an, rs = (np.asarray(a, dtype=float) for a in (ys, an, rs))
    nW, nb, nc = (ny + nd) * d, ny + 1, ny * d
    # the collocation rows, linear: Gc = Lw W + Lp p, W = (vec Yc, vec Ac), p = (Y0, U), all scaled
    Ws, ps = ca.SX.sym("W", nW), ca.SX.sym("p", nb)
    Yc, Ac = ca.reshape(Ws[:nc], ny, d), ca.reshape(Ws[nc:], nd, d)
    yall = ca.horzcat(ps[:ny] * ys, Yc * ca.repmat(ca.DM(ys), 1, d))
    rows = []
    for r in range(1, d + 1):
        yc = Yc[:, r - 1] * ys
        rhs = ca.vertcat(yc[nd:nx], Ac[:, r - 1] * an, yc[idT], ps[ny] * us)
        rows.append((ca.mtimes(yall, C[:, r]) / h - rhs) / ys)
    Gc = ca.vertcat(*rows)
    Lw = np.array(ca.evalf(ca.jacobian(Gc, Ws)))
    Lp = np.array(ca.evalf(ca.jacobian(Gc, ps)))
    # the motion rows at the collocation points: v_r = (x_r, a_r, T_r), their indices in W
    idx = np.array([np.r_[r * ny + np.arange(nx), nc + r * nd + np.arange(nd), r * ny + iT] for r in range(d)])
    nv, NP = idx.shape[1], N * d
    value, jac, hess = derivatives._motion_rows(m, derivatives.DERIVATIVE_NODES)
    threads = derivatives.POINT_THREADS
    mapped = [f.map(NP, "thread", threads) if threads > 1 else f.map(NP) for f in (value, jac, hess)]
    Q = np.repeat(np.r_[ys[:nx], an, ys[iT], rs][:, None], NP, 1)

    def blocks(out, f):                            # a mapped (r, c * n) output as (n, r, c)
        sp = f.sparsity_out(0)
        return np.array(ca.densify(out)).reshape(sp.size1(), NP, sp.size2()).transpose(1, 0, 2)

    Ew = np.zeros((ny, nW))                        # the end state, scaled: D_0 Y0 + Ew W
    for j in range(1, d + 1):
        Ew[:, (j - 1) * ny:j * ny] = Dw[j] * np.eye(ny)
    JW0 = np.vstack([Lw, np.zeros((nd * d, nW))])
    un = Tn / tf * 2 * math.pi / tf * 2 * math.pi
    cw = h * (us / un) ** 2                        # the objective: cw sum U_k^2 (the jerk's quadrature)
    nz = N * nb + ny
    Pidx = np.arange(N)[:, None] * nb + np.arange(nb)
    counts = {"evaluations": 0, "jacobians": 0, "chord": 0}
    st: dict = {"z": None}

    def points(W):
        return W[:, idx].reshape(NP, nv).T

    def jacobian_W(V):
        counts["jacobians"] += 1
        Jb = blocks(mapped[1](V, Q), jac).reshape(N, d, nd, nv)
        J = np.repeat(JW0[None], N, 0)
        for r in range(d):
            J[:, (nc + r * nd + np.arange(nd))[:, None], idx[r][None, :]] += Jb[:, r]
        return J

    def at(z):
        if st["z"] is not None and np.array_equal(z, st["z"]):
            return
        counts["evaluations"] += 1
        P = z[Pidx]
        lin = P @ Lp.T
        W, Jinv = st["W"].copy(), st.get("Jinv")
        for fresh in (False, True):                # the chord iteration, then Newton if it did not converge
            prev = np.inf
            for _ in range(40):
                V = points(W)
                G = np.hstack([W @ Lw.T + lin, np.array(mapped[0](V, Q)).T.reshape(N, d * nd)])
                err = np.abs(G).max()
                if err < 1e-13 or (err < 1e-9 and err > 0.5 * prev):      # converged, or at the rounding floor
                    break
                if Jinv is None or fresh:
                    Jinv = np.linalg.inv(jacobian_W(V))
                else:
                    counts["chord"] += 1
                W = W - np.einsum("kij,kj->ki", Jinv, G)
                prev = err
            if err < 1e-9:
                break
        Jinv = np.linalg.inv(jacobian_W(V))        # at the root: the implicit function theorem's derivatives
        st.update(z=z.copy(), W=W, V=V, Jinv=Jinv, F=Dw[0] * P[:, :ny] + W @ Ew.T, S=-Jinv[:, :, :nc] @ Lp)

    def g(z, _p=None):
        at(z)
        return [(st["F"] - z[np.arange(1, N + 1)[:, None] * nb + np.arange(ny)]).ravel()]

    jr, jc = [], []
    for k in range(N):
        for i in range(ny):
            jr += [k * ny + i] * (nb + 1)
            jc += list(range(k * nb, (k + 1) * nb)) + [(k + 1) * nb + i]
    Jsp = ca.Sparsity.triplet(N * ny, nz, jr, jc)
    jr, jc = (np.array(v) for v in Jsp.get_triplet())
    jk, ji = jr // ny, jr % ny
    inside = (jc >= jk * nb) & (jc < (jk + 1) * nb)

    def jac_g(z, _p=None):
        at(z)
        dF = np.einsum("iw,kwc->kic", Ew, st["S"])
        dF[:, :, :ny] += Dw[0] * np.eye(ny)
        vals = np.full(jr.size, -1.0)
        vals[inside] = dF[jk[inside], ji[inside], jc[inside] - jk[inside] * nb]
        return [g(z)[0], vals]

    hr, hc = [], []
    for k in range(N):
        for i in range(nb):
            hr += [k * nb + i] * (nb - i)
            hc += list(range(k * nb + i, (k + 1) * nb))
    Hsp = ca.Sparsity.triplet(nz, nz, hr, hc)
    hr, hc = (np.array(v) for v in Hsp.get_triplet())
    hk = hr // nb

    def hess_l(z, _p, lam_f, lam_g):
        at(z)
        mu = -np.einsum("kji,kj->ki", st["Jinv"], lam_g.reshape(N, ny) @ Ew)
        Hb = blocks(mapped[2](st["V"], Q, mu[:, nc:].reshape(NP, nd).T), hess).reshape(N, d, nv, nv)
        H = np.zeros((N, nb, nb))
        for r in range(d):
            Sr = st["S"][:, idx[r], :]
            H += np.transpose(Sr, (0, 2, 1)) @ (Hb[:, r] @ Sr)
        H[:, ny, ny] += 2 * cw * lam_f[0]
        return [H[hk, hr - hk * nb, hc - hk * nb]]

    dz, d0, dg = ca.Sparsity.dense(nz, 1), ca.Sparsity.dense(0, 1), ca.Sparsity.dense(N * ny, 1)
    f_jac = _Fn("jac_g", jac_g, [dz, d0], [dg, Jsp], ["x", "p"], ["g", "jac_g_x"])

    def g_jacobian(name, inames, onames, opts):
        x, p_, og = ca.MX.sym("x", nz), ca.MX.sym("p", 0), ca.MX.sym("og", N * ny)
        return ca.Function(name, [x, p_, og], [f_jac(x, p_)[1], ca.MX(N * ny, 0)], inames, onames, opts)

    f_g = _Fn("g", g, [dz, d0], [dg], jacobian=g_jacobian)
    f_h = _Fn("hess_l", hess_l, [dz, d0, ca.Sparsity.dense(1, 1), dg], [Hsp], ["x", "p", "lam_f", "lam_g"],
              ["hess_gamma_x_x"])
    z, p = ca.MX.sym("z", nz), ca.MX.sym("p", 0)
    f = cw * ca.sumsqr(z[(np.arange(N) * nb + ny).tolist()])
    opts = {**SolverOptions().ipopt(), "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0,
            "jac_g": f_jac, "hess_lag": f_h, "calc_lam_p": False, "calc_lam_x": False,
            "grad_f": ca.Function("grad_f", [z, p], [f, ca.gradient(f, z)], ["x", "p"], ["f", "grad_f_x"])}
    solver = ca.nlpsol("condensed", "ipopt", {"x": z, "p": p, "f": f, "g": f_g(z, p)}, opts)
    # the warm start: the guess's simulation at the mesh and collocation points
    tc = (tm[:-1, None] + h * tau[None, 1:]).ravel()
    spline = CubicSpline(warm.t, warm.x, axis=1)
    Yc0 = np.vstack([spline(tc), guess(tc), _torque_rate(guess, tc, tf=tf)]) / ys[:, None]
    Ac0 = spline(tc, 1)[nd:] / an[:, None]
    st["W"] = np.hstack([Yc0.reshape(ny, N, d).transpose(1, 2, 0).reshape(N, d * ny),
                         Ac0.reshape(nd, N, d).transpose(1, 2, 0).reshape(N, d * nd)])
    Ym = np.vstack([spline(tm), guess(tm), _torque_rate(guess, tm, tf=tf)]) / ys[:, None]
    z0 = np.r_[np.vstack([Ym[:, :N], _torque_jerk(guess, tm)[None, :] / us]).ravel(order="F"), Ym[:, N]]
    lb, ub = np.full(nz, -np.inf), np.full(nz, np.inf)
    end = np.zeros(ny)
    end[m.i_theta] = pr.rotation
    for k, v in ((0, np.zeros(ny)), (N, end)):
        lb[k * nb:k * nb + ny] = ub[k * nb:k * nb + ny] = v / ys
    if base == "flexible" and not m.rigid_base:    # the base's end state free (what the mesh cannot carry)
        for i in (0, 1, nd, nd + 1):
            lb[N * nb + i], ub[N * nb + i] = -np.inf, np.inf
    t_build = time.perf_counter() - t0
    sol = solver(x0=np.clip(z0, lb, ub), lbx=lb, ubx=ub, lbg=0, ubg=0)
    zs = np.array(sol["x"]).ravel()
    Y = np.vstack([zs[k * nb:k * nb + ny] for k in range(N + 1)]).T * ys[:, None]
    torque = PiecewiseQuadraticTorque(tm, Y[iT, 0], Y[idT, 0], zs[np.arange(N) * nb + ny] * us)
    s = solver.stats()
    stats = {"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0, "build": t_build,
             "iterations": int(s.get("iter_count", -1)), "ipopt_status": str(s.get("return_status", "?")),
             "cost": float(sol["f"]), "n_variables": nz, **counts}
    return torque, stats
