"""The direct-collocation transcription: one interval's constraints, mapped over the mesh, and the NLP cache."""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ...errors import InvalidArgument
from ...model import ArmModel
from ..problem import Collocation, RestToRest
from .derivatives import _motion_rows, _structured_derivatives


@functools.cache
def _lagrange_tables(d: int, scheme: str) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Collocation points tau (with 0), derivative matrix C[j, r] = l_j'(tau_r), D[j] = l_j(1), B[j] = int l_j (read-only)."""
    tau = np.array([0.0] + ca.collocation_points(d, scheme))
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    B = np.zeros(d + 1)
    for j in range(d + 1):
        p = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = p(1.0)
        C[j] = np.polyder(p)(tau)
        B[j] = np.polyint(p)(1.0)
    for a in (tau, C, D, B):
        a.flags.writeable = False
    return tau, C, D, B


@dataclasses.dataclass
class _Nlp:
    """A built collocation NLP (reused for every problem with the same structure and mesh)."""

    solver: Any
    models: tuple[ArmModel, ...]
    sizes: dict[str, tuple[int, int]]
    layout: dict[str, Any]
    build_time: float
    n_variables: int
    n_constraints: int


def _structure(problem: RestToRest, method: Collocation) -> tuple:
    return (method.intervals, method.degree, method.scheme, problem.free_time, math.isfinite(problem.torque_bound),
            problem.robust_measure if problem.robust_models else None)


def _build_nlp(problem: RestToRest, models: tuple[ArmModel, ...], *, method: Collocation, opts: dict,
               derivatives: str = "structured") -> _Nlp:
    """Transcribe: the per-interval constraints as one SX function, mapped over the mesh.

    Everything that changes between problems of the same structure (duration, scales, weights)
    is an NLP parameter, so the solver is built once per model set, mesh and option set.

    ``derivatives="structured"`` (default) hands IPOPT derivatives assembled from one interval's
    SX Jacobian and Lagrangian Hessian, mapped over the mesh (see :func:`_structured_derivatives`);
    ``"casadi"`` lets nlpsol derive them from the mapped graph (the same numbers, several times
    slower to build and to evaluate; kept for the cross-check in the tests).
    """
    if derivatives not in ("structured", "casadi"):
        raise InvalidArgument(f"derivatives={derivatives!r}: allowed 'structured', 'casadi'")
    t0 = time.perf_counter()
    N, d = method.intervals, method.degree
    tau, C, D, Bq = _lagrange_tables(d, method.scheme)
    ns = [m.n_states for m in models]
    nds = [m.n_dof for m in models]
    xo = np.r_[0, np.cumsum(ns)]                     # state offsets of each model in y
    ao = np.r_[0, np.cumsum(nds)]                    # acceleration offsets
    nx, na = int(xo[-1]), int(ao[-1])
    iT, idT = nx, nx + 1
    ny = nx + 2                                      # y = (x_1, ..., x_m, T, T'), u = T''

    # parameters (SX inside the interval function, MX outside)
    Y0, Yc, Ac, U = ca.SX.sym("Y0", ny), ca.SX.sym("Yc", ny, d), ca.SX.sym("Ac", na, d), ca.SX.sym("U")
    h, ys, an, us, rs, w = (ca.SX.sym("h"), ca.SX.sym("ys", ny), ca.SX.sym("an", na), ca.SX.sym("us"),
                            ca.SX.sym("rs", na), ca.SX.sym("w", 3))
    y0, yc, ac, u = Y0 * ys, Yc * ca.repmat(ys, 1, d), Ac * ca.repmat(an, 1, d), U * us
    yall = ca.horzcat(y0, yc)
    points = [_motion_rows(m) for m in models]       # each model's equations of motion at one point, scaled
    eqs, pieces = [], []                             # pieces: how each block of rows depends on the variables
    for r in range(1, d + 1):
        ydot = ca.mtimes(yall, C[:, r]) / h
        rhs = []
        for k, m in enumerate(models):
            x_r = yc[xo[k]:xo[k + 1], r - 1]
            rhs.append(ca.vertcat(x_r[m.n_dof:], ac[ao[k]:ao[k + 1], r - 1]))
        rhs.append(ca.vertcat(yc[idT, r - 1], u))
        eqs.append((ydot - ca.vertcat(*rhs)) / ys)                        # collocation rows, scaled
        pieces.append(("linear", eqs[-1]))
        for k in range(len(models)):
            args = (Yc[xo[k]:xo[k + 1], r - 1], Ac[ao[k]:ao[k + 1], r - 1], Yc[iT, r - 1], ys[xo[k]:xo[k + 1]],
                    an[ao[k]:ao[k + 1]], ys[iT], rs[ao[k]:ao[k + 1]])
            eqs.append(points[k][0](*args))                                # equations of motion, scaled
            cols = np.r_[ny + (r - 1) * ny + np.arange(xo[k], xo[k + 1]),
                         ny + ny * d + (r - 1) * na + np.arange(ao[k], ao[k + 1]), ny + (r - 1) * ny + iT]
            pieces.append(("motion", points[k], args, cols))
    y_end = ca.mtimes(yall, D)

    def lag(T_, dT_):
        return w[0] * (T_ / ys[iT]) ** 2 + w[1] * (dT_ / ys[idT]) ** 2 + w[2] * (u / us) ** 2

    quad = h * (Bq[0] * lag(y0[iT], y0[idT]) + sum(Bq[r] * lag(yc[iT, r - 1], yc[idT, r - 1]) for r in range(1, d + 1)))
    # |T| between the knots: T is quadratic with T'' = u, so |T(s)| <= max(|T_k|, |T_k+1|) + |u| h^2 / 8
    dev = u * h**2 / 8
    bound_rows = ca.vertcat(y0[iT] + dev, y0[iT] - dev, y_end[iT] + dev, y_end[iT] - dev) / ys[iT]
    interval = ca.Function("interval", [Y0, Yc, Ac, U, h, ys, an, us, rs, w],
                           [ca.vertcat(*eqs), y_end / ys, quad, bound_rows])

    # the NLP
    n_w = 3 + 2 + max(len(models) - 1, 0)            # weights(3), time weight, robust weight, E_1um per robust model
    P = ca.MX.sym("P", 1 + ny + na + 1 + na + n_w)
    off = np.cumsum([0, 1, ny, na, 1, na])
    duration, ysP, anP, usP, rsP = (P[off[0]], P[off[1]:off[2]], P[off[2]:off[3]], P[off[3]], P[off[4]:off[5]])
    wP = P[off[5]:off[5] + 3]
    w_time, w_rob, e_ref = P[off[5] + 3], P[off[5] + 4], P[off[5] + 5:]
    free, bounded, measure = problem.free_time, math.isfinite(problem.torque_bound), \
        (problem.robust_measure if len(models) > 1 else None)
    Ys, Ycs, Acs, Us = (ca.MX.sym("Ys", ny, N + 1), ca.MX.sym("Ycs", ny, N * d), ca.MX.sym("Acs", na, N * d),
                        ca.MX.sym("Us", 1, N))
    tfs = ca.MX.sym("tf", 1 if free else 0)
    tf = tfs * duration if free else duration
    s = ca.MX.sym("s", 1 if measure == "worst" else 0)
    rep = lambda v: ca.repmat(v, 1, N)  # noqa: E731
    ceq, yend, q, brows = interval.map(N)(Ys[:, :N], Ycs, Acs, Us, rep(tf / N), rep(ysP), rep(anP), rep(usP), rep(rsP),
                                          rep(wP))
    groups = [("equations", ca.vec(ceq)), ("continuity", ca.vec(yend - Ys[:, 1:]))]
    if bounded:
        groups.append(("torque_bound", ca.vec(brows)))
    n_interval_rows = sum(int(gr.shape[0]) for _, gr in groups)
    cost_rest = w_time * tfs if free else ca.MX(0)  # the objective beyond the interval quadratures
    if len(models) > 1:
        xend = Ys[:, N] * ysP
        rel = ca.vertcat(*[m.energy(xend[xo[k]:xo[k + 1]]) / e_ref[k - 1] for k, m in enumerate(models) if k > 0])
        if measure == "worst":
            groups.append(("robust", s - rel))
            cost_rest = cost_rest + w_rob * s
        else:
            cost_rest = cost_rest + w_rob * ca.sum1(rel)
    cost = ca.sum2(q) + cost_rest
    z = ca.vertcat(ca.vec(Ys), ca.vec(Ycs), ca.vec(Acs), ca.vec(Us), tfs, s)
    g = ca.vertcat(*[gr for _, gr in groups])
    nlp = {"x": z, "f": cost, "g": g, "p": P}
    if derivatives == "structured":
        pieces += [("linear", y_end / ys)] + ([("linear", bound_rows)] if bounded else [])
        sx = dict(Y0=Y0, Yc=Yc, Ac=Ac, U=U, h=h, pars=[ys, an, us, rs, w], pieces=pieces, quad=quad)
        mx = dict(z=z, P=P, g=g, cost=cost, Ys=Ys, Ycs=Ycs, Acs=Acs, Us=Us, tf_over_N=tf / N,
                  h_per_tfs=duration / N if free else None, pars=[ysP, anP, usP, rsP, wP],
                  rest=g[n_interval_rows:], cost_rest=cost_rest,
                  n_interval_rows=n_interval_rows, n_eq=int(ceq.shape[0]))
        opts = {**opts, **_structured_derivatives(sx, mx, N=N, ny=ny, na=na, d=d, bounded=bounded), "calc_lam_p": False}
    solver = ca.nlpsol("rest_to_rest", "ipopt", nlp, opts)
    sizes = dict(Ys=(ny, N + 1), Ycs=(ny, N * d), Acs=(na, N * d), Us=(1, N), tf=(1, int(free)),
                 s=(1, int(measure == "worst")))
    layout = dict(tau=tau, xo=xo, ao=ao, iT=iT, idT=idT, ny=ny, na=na, groups=[(nm, gr.shape[0]) for nm, gr in groups],
                  n_eq_interval=int(ceq.shape[0]))
    return _Nlp(solver=solver, models=models, sizes=sizes, layout=layout, build_time=time.perf_counter() - t0,
                n_variables=int(z.shape[0]), n_constraints=int(g.shape[0]))


def _nlp_for(problem: RestToRest, models: tuple[ArmModel, ...], *, method: Collocation, opts: dict
             ) -> tuple[_Nlp, bool]:
    """The cached NLP for this structure (built on the first request); True if it was cached."""
    cache = problem.model.cached("ocp.nlp_cache", list)
    key = (_structure(problem, method), tuple(sorted(opts.items())))
    for entry_models, entry_key, nlp in cache:
        if entry_key == key and len(entry_models) == len(models) and all(a is b for a, b in zip(entry_models, models)):
            return nlp, True
    nlp = _build_nlp(problem, models, method=method, opts=opts)
    cache.append((models, key, nlp))
    del cache[:-8]                                   # keep the last few meshes
    return nlp, False


def _bounds(problem: RestToRest, nlp: _Nlp, *, scale_y: NDArray, free_base_end: bool = False
            ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Variable and constraint bounds (scaled); ``free_base_end``: no end condition on the base (see _nlp_model)."""
    sizes, lay = nlp.sizes, nlp.layout
    iT, idT, xo = lay["iT"], lay["idT"], lay["xo"]
    lo = {k: np.full(v, -np.inf) for k, v in sizes.items()}
    hi = {k: np.full(v, np.inf) for k, v in sizes.items()}
    for key in ("Ys", "Ycs"):
        lo[key][iT], hi[key][iT] = -problem.torque_bound / scale_y[iT], problem.torque_bound / scale_y[iT]
        lo[key][idT], hi[key][idT] = -problem.rate_bound / scale_y[idT], problem.rate_bound / scale_y[idT]
    lo["Ys"][: xo[-1], 0] = hi["Ys"][: xo[-1], 0] = 0.0          # every model starts at rest
    nominal = nlp.models[0]                                      # the model the NLP carries
    end = np.zeros(nominal.n_states)
    end[nominal.i_theta] = problem.angle / scale_y[nominal.i_theta]
    lo["Ys"][: xo[1], -1] = hi["Ys"][: xo[1], -1] = end          # the nominal model ends at rest at the angle
    if free_base_end:
        for i in range(nominal.i_base.start, nominal.i_base.stop):
            lo["Ys"][[i, nominal.n_dof + i], -1], hi["Ys"][[i, nominal.n_dof + i], -1] = -np.inf, np.inf
    if problem.zero_end_torque:
        for i in (iT, idT):
            lo["Ys"][i, [0, -1]] = hi["Ys"][i, [0, -1]] = 0.0
    lo["tf"][:], hi["tf"][:] = 0.05, 10.0          # t_f in [0.05, 10] x the guessed duration (method.TF_BRACKET)
    lo["s"][:] = 0.0
    order = ("Ys", "Ycs", "Acs", "Us", "tf", "s")
    lbz = np.concatenate([lo[k].ravel(order="F") for k in order])
    ubz = np.concatenate([hi[k].ravel(order="F") for k in order])
    lbg, ubg = [], []
    for name, size in lay["groups"]:
        if name == "torque_bound":
            lbg.append(np.full(size, -problem.torque_bound / scale_y[iT]))
            ubg.append(np.full(size, problem.torque_bound / scale_y[iT]))
        elif name == "robust":
            lbg.append(np.zeros(size))
            ubg.append(np.full(size, np.inf))
        else:
            lbg.append(np.zeros(size))
            ubg.append(np.zeros(size))
    return lbz, ubz, np.concatenate(lbg), np.concatenate(ubg)


def _message(problem: RestToRest, nlp: _Nlp, *, status: str, ret: str, gval: NDArray, h: float) -> str:
    """The result's message: IPOPT's return status, what is infeasible, and where the largest violation is."""
    if status == "solved":  # a Status (a str)
        return "optimal solution found"
    lay = nlp.layout
    N = nlp.sizes["Us"][1]
    per = lay["n_eq_interval"]
    what = "the constraint values are not available"
    if np.all(np.isfinite(gval)) and gval.size:
        ceq = np.abs(gval[: per * N].reshape((per, N), order="F"))
        worst = np.unravel_index(np.argmax(ceq), ceq.shape)
        block = lay["ny"] + lay["na"]
        row = worst[0] % block
        if row < lay["ny"]:
            kind = "collocation (state continuity inside an interval)"
        else:
            k = int(np.searchsorted(lay["ao"], row - lay["ny"], side="right")) - 1
            kind = "equations of motion" + (f" of model {k} (0 = nominal)" if len(nlp.models) > 1 else "")
        what = (f"the largest remaining violation ({ceq[worst]:.3g}, scaled) is in the {kind} on interval {worst[1]} "
                f"(t = {worst[1] * h:.3g} s)")
    hint = ""
    if status == "infeasible":
        hint = (f": turning {math.degrees(problem.angle):.4g} deg in {problem.duration:g} s at rest at both ends is not "
                f"possible within |T| <= {problem.torque_bound:g} N m, |T'| <= {problem.rate_bound:g} N m/s; "
                "raise the bounds or the duration")
    return f"IPOPT: {ret}{hint}; {what}"
