"""The condensed transcription: IPOPT sees the mesh states and the jerk only.

The discrete equations are the full transcription's (:mod:`.transcription`: the scheme's collocation of the
states' derivatives, the implicit form M(g) a = f + B T with the accelerations as unknowns, T and T' states, the
jerk T'' constant on each interval, the same scaling). What differs is what IPOPT sees: its variables are
z = (Y_0, U_0, Y_1, U_1, ..., Y_N) and its constraints the continuity F(Y_k, U_k) = Y_(k+1). Each interval's
collocation-point states and accelerations are eliminated: the collocation rows are linear, so the points'
states are Yc = Ka A + Kp p (p = (Y_k, U_k)) and the interval's unknowns are its points' accelerations A alone
(n_dof x degree), the root of the motion rows R(A; p) = 0, found for all intervals at once by a chord iteration
(the last root's inverse Jacobian; Newton with a fresh one where the chord stalls) with the point functions of
:mod:`.derivatives` (values on the model, derivatives on its twin on fewer span nodes). The derivatives are the
implicit function theorem's, exact: dA/dp = -R_A^-1 R_p, and the Hessian of lambda . F is
sum over the points of S_r^T (the motion rows' Hessian with the adjoint's multipliers) S_r, S_r = dv_r/dp, the
adjoint mu = -R_A^-T F_A^T lambda. The point functions come from a compiled library once one is kept
(:func:`armocp._compiled.library`: the same values, bit for bit), CasADi's virtual machine until then.

It takes a fixed final time, the nominal model alone, the jerk objective, no path constraints and no torque or
rate bound (those bound eliminated points), IPOPT; any start and end state (the mesh states' bounds).
:func:`refusal` says what a problem has that it cannot take.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ... import _compiled
from ...model import ArmModel
from ..problem import Collocation, RestToRest
from . import derivatives as _deriv
from .transcription import _lagrange_tables

__all__ = ["refusal", "solve_condensed"]

#: the block solve's convergence: the motion rows (scaled) at most this, or at their rounding floor below
#: :data:`BLOCK_FLOOR` (the chord no longer halving them)
BLOCK_TOLERANCE = 1e-13
BLOCK_FLOOR = 1e-9
#: the chord iteration takes a fresh Jacobian where a step shrinks the rows by less than this factor
CHORD_RATE = 0.25
#: steps of the block solve at most
BLOCK_STEPS = 40


def refusal(problem: RestToRest, method: Collocation, solver: str) -> str | None:
    """What the condensed transcription cannot take in ``problem``.

    Parameters
    ----------
    problem : RestToRest
        The problem to solve.
    method : Collocation
        The mesh and scheme.
    solver : str
        The NLP solver (``SolverOptions.solver``).

    Returns
    -------
    str or None
        A sentence naming each thing it cannot take, or None when it takes the problem.
    """
    why = []
    if solver != "ipopt":
        why.append(f"solver={solver!r} (IPOPT only)")
    if problem.free_time:
        why.append("a free final time")
    if problem.robust_models:
        why.append(f"{len(problem.robust_models)} robust models")
    if problem.constraints:
        why.append("path constraints (" + ", ".join(c.output for c in problem.constraints) + ")")
    if math.isfinite(problem.torque_bound):
        why.append(f"torque_bound={problem.torque_bound:g}")
    if math.isfinite(problem.rate_bound):
        why.append(f"rate_bound={problem.rate_bound:g}")
    other = sorted(k for k, v in problem.objective.items() if k != "jerk" and v)
    if other:
        why.append("objective " + ", ".join(other) + " (the jerk alone)")
    return "; ".join(why) or None


class _Callback(ca.Callback):
    """A CasADi function evaluated by a Python callable on dense numpy inputs."""

    def __init__(self, name: str, fn: Any, ins: list, outs: list, names: tuple[list[str], list[str]],
                 jacobian: Any = None) -> None:
        ca.Callback.__init__(self)
        self._fn, self._ins, self._outs, self._names, self._jac = fn, ins, outs, names, jacobian
        self.construct(name, {})

    def get_n_in(self) -> int:
        return len(self._ins)

    def get_n_out(self) -> int:
        return len(self._outs)

    def get_name_in(self, i: int) -> str:
        return self._names[0][i]

    def get_name_out(self, i: int) -> str:
        return self._names[1][i]

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self._ins[i]

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self._outs[i]

    def eval(self, args: list) -> list:
        out = self._fn(*[np.array(a).ravel() for a in args])
        return [ca.DM(sp, np.asarray(v, dtype=float).ravel()) for sp, v in zip(self._outs, out)]

    def has_jacobian(self) -> bool:
        return self._jac is not None

    def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> ca.Function:
        return self._jac(name, inames, onames, opts)


@dataclasses.dataclass
class _Condensed:
    """A built condensed NLP (reused for every problem on the same model, mesh and options); ``ctx`` holds the
    solve's data (its matrices, the block solve's state), replaced by each solve."""

    solver: Any
    keep: tuple                          # the callbacks, alive as long as the solver
    ctx: dict
    build_time: float
    n_variables: int
    n_constraints: int


def _linear_rows(model: ArmModel, d: int, scheme: str) -> ca.Function:
    """(h, ys, an, us) -> (Lw, Lp): the collocation rows of one interval, linear in W = (vec Yc, vec Ac) and
    p = (Y0, U), scaled, as the full transcription writes them (Gc = Lw W + Lp p)."""
    def build() -> ca.Function:
        nd, nx = model.n_dof, model.n_states
        ny = nx + 2
        _, C, _, _ = _lagrange_tables(d, scheme)
        W, p = ca.SX.sym("W", (ny + nd) * d), ca.SX.sym("p", ny + 1)
        h, ys, an, us = ca.SX.sym("h"), ca.SX.sym("ys", ny), ca.SX.sym("an", nd), ca.SX.sym("us")
        Yc, Ac = ca.reshape(W[:ny * d], ny, d), ca.reshape(W[ny * d:], nd, d)
        yall = ca.horzcat(p[:ny] * ys, Yc * ca.repmat(ys, 1, d))
        rows = []
        for r in range(1, d + 1):
            yc = Yc[:, r - 1] * ys
            rhs = ca.vertcat(yc[nd:nx], Ac[:, r - 1] * an, yc[nx + 1], p[ny] * us)
            rows.append((ca.mtimes(yall, C[:, r]) / h - rhs) / ys)
        G = ca.vertcat(*rows)
        return ca.Function("condensed_linear", [h, ys, an, us], [ca.jacobian(G, W), ca.jacobian(G, p)])

    return model.cached(f"ocp.condensed_linear.{d}.{scheme}", build)


def _point_functions(model: ArmModel) -> tuple[ca.Function, ...]:
    """The motion rows' value, Jacobian and Hessian at one point (:func:`.derivatives._motion_rows`), each from a
    compiled library once one is kept (the same function otherwise)."""
    out = []
    for f in _deriv._motion_rows(model, _deriv.DERIVATIVE_NODES):
        lib = _compiled.library(f, jacobian=False)
        out.append(lib if lib is not None else f)
    return tuple(out)


class _Mapped:
    """A point function mapped over ``n`` points (threaded: :data:`.derivatives.POINT_THREADS`), evaluated through
    CasADi's buffer interface on numpy arrays (no conversion to and from DM): each argument is given as an array
    (n, size) of the points' values, the result is (n, n_cols, n_rows) (each point's matrix, transposed)."""

    def __init__(self, f: ca.Function, n: int) -> None:
        threads = _deriv.POINT_THREADS
        self.f, self.n = f, n
        self.mapped = f.map(n, "thread", threads) if threads > 1 and n > 1 else f.map(n)
        self.args = [np.zeros(self.mapped.nnz_in(i)) for i in range(f.n_in())]
        self.res = np.zeros(self.mapped.nnz_out(0))
        self.buffer, self.trigger = self.mapped.buffer()
        for i, a in enumerate(self.args):
            self.buffer.set_arg(i, memoryview(a))
        self.buffer.set_res(0, memoryview(self.res))
        sp = f.sparsity_out(0)
        self.shape = (sp.size2(), sp.size1())
        rows, cols = sp.get_triplet()
        self.where = (np.asarray(cols), np.asarray(rows)) if sp.nnz() < sp.numel() else None

    def __call__(self, *args: NDArray) -> NDArray:
        for buf, a in zip(self.args, args):
            buf[:] = a.ravel()
        self.trigger()
        values = self.res.reshape(self.n, -1)
        if self.where is None:
            return values.reshape(self.n, *self.shape).copy()
        out = np.zeros((self.n, *self.shape))
        out[:, self.where[0], self.where[1]] = values
        return out


def _mapped(model: ArmModel, f: ca.Function, n: int) -> _Mapped:
    """``f`` mapped over ``n`` points (:class:`_Mapped`), cached on the model."""
    key = f"ocp.condensed_map.{id(f)}.{n}.{_deriv.POINT_THREADS}"
    return model.cached(key, lambda: _Mapped(f, n))


def _build(model: ArmModel, method: Collocation, opts: dict) -> _Condensed:
    """The condensed NLP's solver: IPOPT with Python callbacks for the continuity, its Jacobian and the
    Lagrangian's Hessian; the objective cw sum U_k^2 (cw the parameter p)."""
    t0 = time.perf_counter()
    N, ny = method.intervals, model.n_states + 2
    nb = ny + 1
    nz = N * nb + ny
    ctx: dict = {}

    def g(z: NDArray, _p: NDArray) -> list:
        _at(ctx, z)
        return [ctx["gap"]]

    jr, jc = [], []
    for k in range(N):
        for i in range(ny):
            jr += [k * ny + i] * (nb + 1)
            jc += list(range(k * nb, (k + 1) * nb)) + [(k + 1) * nb + i]
    Jsp = ca.Sparsity.triplet(N * ny, nz, jr, jc)
    jr_, jc_ = (np.array(v) for v in Jsp.get_triplet())
    jk, ji = jr_ // ny, jr_ % ny
    inside = (jc_ >= jk * nb) & (jc_ < (jk + 1) * nb)
    jpos = (jk[inside], ji[inside], jc_[inside] - jk[inside] * nb)

    def jac_g(z: NDArray, _p: NDArray) -> list:
        _at(ctx, z)
        if ctx["V"] is None:                                     # the blocks did not converge: IPOPT backs off
            return [ctx["gap"], np.full(jr_.size, np.nan)]
        _sensitivities(ctx)
        vals = np.full(jr_.size, -1.0)
        vals[inside] = ctx["dF"][jpos]
        return [ctx["gap"], vals]

    hr, hc = [], []
    for k in range(N):
        for i in range(nb):
            hr += [k * nb + i] * (nb - i)
            hc += list(range(k * nb + i, (k + 1) * nb))
    Hsp = ca.Sparsity.triplet(nz, nz, hr, hc)
    hr_, hc_ = (np.array(v) for v in Hsp.get_triplet())
    hk = hr_ // nb
    hpos = (hk, hr_ - hk * nb, hc_ - hk * nb)
    iu = np.arange(N) * nb + ny

    def hess_l(z: NDArray, p: NDArray, lam_f: NDArray, lam_g: NDArray) -> list:
        _at(ctx, z)
        if ctx["V"] is None:
            return [np.full(hr_.size, np.nan)]
        _sensitivities(ctx)
        H = _hessian(ctx, lam_g.reshape(N, ny))
        H[:, ny, ny] += 2 * p[0] * lam_f[0]
        return [H[hpos]]

    dz, d1, dg = ca.Sparsity.dense(nz, 1), ca.Sparsity.dense(1, 1), ca.Sparsity.dense(N * ny, 1)
    f_jac = _Callback("nlp_jac_g", jac_g, [dz, d1], [dg, Jsp], (["x", "p"], ["g", "jac_g_x"]))

    def g_jacobian(name: str, inames: list, onames: list, o: dict) -> ca.Function:
        x, p_, og = ca.MX.sym("x", nz), ca.MX.sym("p", 1), ca.MX.sym("og", N * ny)
        return ca.Function(name, [x, p_, og], [f_jac(x, p_)[1], ca.MX(N * ny, 1)], inames, onames, o)

    f_g = _Callback("nlp_g", g, [dz, d1], [dg], (["x", "p"], ["g"]), jacobian=g_jacobian)
    f_h = _Callback("nlp_hess_l", hess_l, [dz, d1, d1, dg], [Hsp], (["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]))
    z, p = ca.MX.sym("z", nz), ca.MX.sym("p", 1)
    f = p * ca.sumsqr(z[iu.tolist()])
    grad_f = ca.Function("nlp_grad_f", [z, p], [f, ca.gradient(f, z)], ["x", "p"], ["f", "grad_f_x"])
    solver = ca.nlpsol("condensed", "ipopt", {"x": z, "p": p, "f": f, "g": f_g(z, p)},
                       {**opts, "jac_g": f_jac, "hess_lag": f_h, "grad_f": grad_f, "calc_lam_p": False,
                        "calc_lam_x": False, "show_eval_warnings": False})
    return _Condensed(solver=solver, keep=(f_g, f_jac, f_h, grad_f), ctx=ctx, build_time=time.perf_counter() - t0,
                      n_variables=nz, n_constraints=N * ny)


def _at(ctx: dict, z: NDArray) -> None:
    """Solve every interval's block at ``z`` (the points' accelerations A, then the gaps F(Y_k, U_k) - Y_(k+1)).

    From the last root's first-order prediction (A + dA/dp dp), by the chord iteration with the last inverse
    Jacobian, made afresh where the iteration contracts by less than :data:`CHORD_RATE` a step; a block that does
    not converge in :data:`BLOCK_STEPS` steps makes the gaps NaN (IPOPT then shortens its step)."""
    if ctx.get("z") is not None and np.array_equal(z, ctx["z"]):
        return
    N, ny = ctx["N"], ctx["ny"]
    P = z[ctx["Pidx"]]                                          # (N, nb)
    vp = P @ ctx["BvP_flat"].T                                  # the points' variables' part from p, (N, d nv)
    if ctx.get("dA") is not None:                               # the last sensitivities' first-order prediction
        A = ctx["A_root"] + np.matmul(ctx["dA"], (P - ctx["P_root"])[:, :, None])[:, :, 0]
    else:
        A = ctx["A"].copy()
    Jinv = ctx.get("Jinv")
    err, prev, converged = np.inf, np.inf, False
    for _ in range(BLOCK_STEPS):
        V = vp + A @ ctx["BvA_flat"].T
        R = _values(ctx, V)
        err = float(np.abs(R).max()) if np.all(np.isfinite(R)) else np.inf
        if err < BLOCK_TOLERANCE or (err < BLOCK_FLOOR and err > 0.5 * prev):
            converged = True                                    # converged, or at the rounding floor
            break
        if not math.isfinite(err):
            break
        if Jinv is None or err > CHORD_RATE * prev:
            Jinv, _ = _jacobians(ctx, V)
            ctx["counts"]["jacobians"] += 1
        else:
            ctx["counts"]["chord"] += 1
        A = A - np.matmul(Jinv, R[:, :, None])[:, :, 0]
        prev = err
    converged = converged or err < BLOCK_FLOOR
    ctx["counts"]["block_solves"] += 1
    ctx["z"] = z.copy()
    ctx["fresh"] = False                                         # the root's derivatives not yet formed
    if not converged:
        ctx.update(V=None, gap=np.full(N * ny, np.nan))
        return
    ctx.update(A=A, V=V, P=P, Jinv=Jinv)
    F = P @ ctx["Fp"].T + A @ ctx["Fa"].T                       # (N, ny): each interval's end state
    ctx["gap"] = (F - z[ctx["Nidx"]]).ravel()


def _values(ctx: dict, V: NDArray) -> NDArray:
    """The motion rows at every point, (N, n_dof * degree) (point r's rows at r * n_dof + i)."""
    N, d, nd = ctx["N"], ctx["d"], ctx["nd"]
    return ctx["maps"][0](V, ctx["Q"]).reshape(N, d * nd)


def _jacobians(ctx: dict, V: NDArray) -> tuple[NDArray, NDArray]:
    """(R_A^-1, R_p) of every interval at the points' variables V: shapes (N, nA, nA), (N, nA, nb)."""
    N, d, nd, nv = ctx["N"], ctx["d"], ctx["nd"], ctx["nv"]
    jb = ctx["maps"][1](V, ctx["Q"]).reshape(N, d, nv, nd).transpose(0, 1, 3, 2)
    RA = np.matmul(jb, ctx["BvA"]).reshape(N, d * nd, d * nd)
    Rp = np.matmul(jb, ctx["BvP"]).reshape(N, d * nd, -1)
    return np.linalg.inv(RA), Rp


def _sensitivities(ctx: dict) -> None:
    """At the root: R_A^-1 fresh, dA/dp, S_r = dv_r/dp, dF/dp and the adjoint's map F_A^T -> mu."""
    if ctx["fresh"]:
        return
    if ctx["V"] is None:
        raise RuntimeError("the collocation blocks did not converge at this point")
    Jinv, Rp = _jacobians(ctx, ctx["V"])
    ctx["counts"]["jacobians"] += 1
    dA = -Jinv @ Rp                                             # (N, nA, nb)
    ctx.update(Jinv=Jinv, dA=dA, A_root=ctx["A"], P_root=ctx["P"])
    ctx["S"] = np.matmul(ctx["BvA"], dA[:, None]) + ctx["BvP"][None]        # (N, d, nv, nb)
    ctx["dF"] = ctx["Fp"][None] + ctx["Fa"][None] @ dA           # (N, ny, nb)
    ctx["adj"] = -np.transpose(Jinv, (0, 2, 1)) @ ctx["Fa"].T[None]   # (N, nA, ny): mu = adj lambda
    ctx["fresh"] = True


def _hessian(ctx: dict, lam: NDArray) -> NDArray:
    """sum_r S_r^T H_r(mu) S_r of every interval, (N, nb, nb)."""
    N, d, nv = ctx["N"], ctx["d"], ctx["nv"]
    ctx["counts"]["hessians"] += 1
    mu = np.matmul(ctx["adj"], lam[:, :, None])[:, :, 0]
    Hb = ctx["maps"][2](ctx["V"], ctx["Q"], mu).reshape(N, d, nv, nv)     # symmetric: its transpose
    S = ctx["S"]
    HS = np.matmul(Hb, S)
    return np.matmul(S.transpose(0, 1, 3, 2), HS).sum(axis=1)


def solve_condensed(problem: RestToRest, method: Collocation, *, model: ArmModel, opts: dict, warm: Any,
                    guess: Any, scales: tuple, start: NDArray, end: NDArray, free_base_end: bool,
                    torque_rate: Any, torque_jerk: Any) -> dict[str, Any]:
    """Solve ``problem`` on the condensed NLP of ``model`` (the NLP's model: the nominal one or its rigid twin).

    Called by :func:`armocp.ocp.collocation.method.solve_collocation`, which verifies and reports the result.

    Parameters
    ----------
    problem : RestToRest
        A problem :func:`refusal` takes.
    method : Collocation
        The mesh and scheme.
    model : ArmModel
        The NLP's model.
    opts : dict
        IPOPT's options (CasADi's nlpsol form).
    warm : object
        The guess ``guess`` simulated on ``model``.
    guess : object
        The warm start's torque.
    scales : tuple
        (ys, an, us, rs) of the full transcription.
    start, end : ndarray
        The model's state at t = 0 and at the end (unscaled).
    free_base_end : bool
        No end condition on the base.
    torque_rate, torque_jerk : callable
        The guess's torque rate and jerk at given times.

    Returns
    -------
    dict
        The mesh states ``"Y"`` (unscaled, (ny, N + 1)), ``"jerk"``, ``"cost"``, ``"error"``, IPOPT's
        ``"stats"``, the continuity's values ``"gap"`` (NaN where the blocks could not be solved), the NLP's
        sizes, ``"cached"``, ``"build_time"`` and the block solves' ``"counts"``.
    """
    N, d, scheme = method.intervals, method.degree, method.scheme
    nd, nx = model.n_dof, model.n_states
    ny, nb = nx + 2, nx + 3
    nA, nc, nv = nd * d, ny * d, nx + nd + 1
    tf = problem.duration
    h = tf / N
    ys, an, us, rs = scales
    cache = problem.model.cached("ocp.condensed_cache", list)
    key = (N, d, scheme, _deriv.DERIVATIVE_NODES, _deriv.POINT_THREADS, repr(sorted(opts.items())))
    for entry_model, entry_key, entry in cache:
        if entry_key == key and entry_model is model:
            nlp, cached = entry, True
            break
    else:
        nlp, cached = _build(model, method, opts), False
        cache.append((model, key, nlp))
        del cache[:-4]
    # this problem's matrices: the points' states from their accelerations and p, their variables, the end state
    Lw, Lp = (np.array(v) for v in _linear_rows(model, d, scheme)(h, ys, an, us))
    Ka = -np.linalg.solve(Lw[:, :nc], Lw[:, nc:])               # Yc = Ka A + Kp p
    Kp = -np.linalg.solve(Lw[:, :nc], Lp)
    sel = np.array([np.r_[r * ny + np.arange(nx), r * ny + nx] for r in range(d)])   # x_r, T_r in vec Yc
    BvA = np.zeros((d, nv, nA))
    BvP = np.zeros((d, nv, nb))
    for r in range(d):
        BvA[r, :nx], BvA[r, nv - 1] = Ka[sel[r, :nx]], Ka[sel[r, nx]]
        BvP[r, :nx], BvP[r, nv - 1] = Kp[sel[r, :nx]], Kp[sel[r, nx]]
        BvA[r, nx:nx + nd, r * nd:(r + 1) * nd] = np.eye(nd)
    _, _, Dw, _ = _lagrange_tables(d, scheme)
    Ew = np.zeros((ny, nc))
    for j in range(1, d + 1):
        Ew[:, (j - 1) * ny:j * ny] = Dw[j] * np.eye(ny)
    Fp = Ew @ Kp
    Fp[:, :ny] += Dw[0] * np.eye(ny)
    funcs = _point_functions(model)
    Q = np.tile(np.r_[ys[:nx], an, ys[nx], rs], (N * d, 1))     # (points, parameters)
    tau = _lagrange_tables(d, scheme)[0]
    tm = np.linspace(0.0, tf, N + 1)
    tc = (tm[:-1, None] + h * tau[None, 1:]).ravel()
    nbase = model.i_base.stop          # the warm start's base ringing is not carried by the mesh: the base at rest

    def states(t: NDArray) -> NDArray:
        x = np.array([np.interp(t, warm.t, warm.x[i]) for i in range(nx)])
        x[:nbase], x[nd:nd + nbase] = 0.0, 0.0
        return x

    acc = np.array([np.interp(tc, warm.t, np.gradient(warm.x[nd + i], warm.t)) for i in range(nd)])
    acc[:nbase] = 0.0
    A0 = (acc / an[:, None]).reshape(nd, N, d).transpose(1, 2, 0).reshape(N, nA)
    ctx = nlp.ctx
    ctx.clear()
    ctx.update(N=N, d=d, nd=nd, ny=ny, nb=nb, nv=nv, BvA=BvA, BvP=BvP, BvA_flat=BvA.reshape(d * nv, nA),
               BvP_flat=BvP.reshape(d * nv, nb), Fp=Fp, Fa=Ew @ Ka, Q=Q, A=A0,
               maps=[_mapped(model, f, N * d) for f in funcs],
               Pidx=np.arange(N)[:, None] * nb + np.arange(nb), Nidx=np.arange(1, N + 1)[:, None] * nb + np.arange(ny),
               counts={"block_solves": 0, "jacobians": 0, "chord": 0, "hessians": 0})
    Ym = np.vstack([states(tm), guess(tm), torque_rate(guess, tm, tf=tf)]) / ys[:, None]
    z0 = np.r_[np.vstack([Ym[:, :N], torque_jerk(guess, tm)[None, :] / us]).ravel(order="F"), Ym[:, N]]
    lb, ub = np.full(z0.size, -np.inf), np.full(z0.size, np.inf)
    iT = nx
    lb[:nx] = ub[:nx] = start / ys[:nx]
    e0 = N * nb
    lb[e0:e0 + nx] = ub[e0:e0 + nx] = end / ys[:nx]
    if free_base_end:
        for i in range(model.i_base.start, model.i_base.stop):
            lb[[e0 + i, e0 + nd + i]], ub[[e0 + i, e0 + nd + i]] = -np.inf, np.inf
    if problem.zero_end_torque:
        T0, dT0 = problem.initial_torque
        lb[iT], ub[iT], lb[iT + 1], ub[iT + 1] = T0 / ys[iT], T0 / ys[iT], dT0 / ys[iT + 1], dT0 / ys[iT + 1]
        lb[e0 + iT:e0 + iT + 2] = ub[e0 + iT:e0 + iT + 2] = 0.0
    T_n = _torque_n(problem)
    u_n = T_n / tf * 2 * math.pi / tf * 2 * math.pi
    cw = problem.objective.get("jerk", 0.0) * h * (us / u_n) ** 2
    try:
        sol = nlp.solver(x0=np.clip(z0, lb, ub), p=cw, lbx=lb, ubx=ub, lbg=0, ubg=0)
        error = ""
    except RuntimeError as err:      # an evaluation error IPOPT could not recover from: report, keep the guess
        sol = {"x": np.clip(z0, lb, ub), "f": np.nan, "g": np.full(nlp.n_constraints, np.nan)}
        error = str(err).strip().splitlines()[-1]
    zs = np.array(sol["x"]).ravel()
    gap = np.array(sol["g"]).ravel()
    _at(ctx, zs)
    if ctx["V"] is None:                 # the blocks cannot be solved at the returned point: no continuity there
        gap = np.full(nlp.n_constraints, np.nan)
    Y = np.vstack([zs[k * nb:k * nb + ny] for k in range(N + 1)]).T * ys[:, None]
    return {"Y": Y, "jerk": zs[np.arange(N) * nb + ny] * us, "cost": float(sol["f"]), "error": error,
            "stats": nlp.solver.stats(), "gap": gap, "n_variables": nlp.n_variables,
            "n_constraints": nlp.n_constraints, "cached": cached, "build_time": nlp.build_time,
            "counts": dict(ctx["counts"])}


def _torque_n(problem: RestToRest) -> float:
    from ..problem import _torque_scale

    return _torque_scale(problem.model, problem.rotation, problem.duration)
