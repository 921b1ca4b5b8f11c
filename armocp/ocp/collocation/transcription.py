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
from . import derivatives as _deriv
from .derivatives import PointRows, _constraint_rows, _motion_rows, _structured_derivatives
from .fatrop import stage_orders, stagewise_solver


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


@functools.cache
def _point_weights(d: int, scheme: str) -> NDArray:
    """Quadrature weights of the collocation points alone (Radau's or Gauss's): int_0^1 of their Lagrange basis."""
    tau = np.array(ca.collocation_points(d, scheme))
    W = np.zeros(d)
    for j in range(d):
        p = np.poly1d([1.0])
        for r in range(d):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        W[j] = np.polyint(p)(1.0)
    W.flags.writeable = False
    return W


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


#: the NLP's parameter vector, in order (name, size as a function of (ny, na, n_models, n_path))
_PARAMETERS = ("duration", "ys", "an", "us", "rs", "w", "w_time", "w_robust", "e_ref", "w_vibration", "w_energy",
               "pn", "x_final", "path_scales")


def _parameter_sizes(ny: int, na: int, n_models: int, n_path: int) -> dict[str, int]:
    return {"duration": 1, "ys": ny, "an": na, "us": 1, "rs": na, "w": 3, "w_time": 1, "w_robust": 1,
            "e_ref": max(n_models - 1, 0), "w_vibration": 1, "w_energy": 1, "pn": 1, "x_final": ny - 2,
            "path_scales": n_path}


def _parameter_offsets(sizes: dict[str, int]) -> dict[str, tuple[int, int]]:
    out, k = {}, 0
    for name in _PARAMETERS:
        out[name] = (k, k + sizes[name])
        k += sizes[name]
    return out


def _path_functions(problem: RestToRest, models: tuple[ArmModel, ...]) -> list[tuple[int, int, ca.Function]]:
    """(model index, constraint index, its nlp function on that model) for every constraint on every model the NLP
    carries. A cached NLP serves problems whose constraints have the same functions and other bounds: the
    constraint itself (its bounds) is always the problem's, ``problem.constraints[i]``."""
    return [(k, i, c.nlp_function(m)[0]) for k, m in enumerate(models) for i, c in enumerate(problem.constraints)]


def _structure(problem: RestToRest, method: Collocation, models: tuple[ArmModel, ...] = ()) -> tuple:
    return (method.intervals, method.degree, method.scheme, problem.free_time, math.isfinite(problem.torque_bound),
            problem.robust_measure if problem.robust_models else None, problem.objective.get("motor_energy", 0) > 0,
            tuple((k, id(f)) for k, _, f in _path_functions(problem, models)), _deriv.DERIVATIVE_NODES)


def _build_nlp(problem: RestToRest, models: tuple[ArmModel, ...], *, method: Collocation, opts: dict,
               derivatives: str = "structured", solver_name: str = "ipopt") -> _Nlp:
    """Transcribe: the interval rows as one SX function mapped over the mesh, the point rows (equations of
    motion at the collocation points, path constraints at the mesh and collocation points) as one function
    of a point mapped over the points (:mod:`.derivatives`).

    Everything that changes between problems of the same structure (duration, scales, weights, the end
    state, the bounds) is an NLP parameter or a bound, so the solver is built once per model set, mesh,
    constraint set and option set.

    ``derivatives="structured"`` (default) hands IPOPT derivatives assembled from one interval's and one
    point's derivatives, mapped (see :func:`_structured_derivatives`); ``"casadi"`` lets nlpsol derive
    them from the mapped graph (the same numbers, slower to build and to evaluate; kept for the
    cross-check in the tests).

    ``solver_name``: "ipopt" (``opts`` are nlpsol's options for IPOPT) or "fatrop" (the same NLP and derivatives
    ordered stage by stage, :mod:`.fatrop`; ``opts`` are nlpsol's options for fatrop; a fixed final time only).
    """
    if derivatives not in ("structured", "casadi"):
        raise InvalidArgument(f"derivatives={derivatives!r}: allowed 'structured', 'casadi'")
    t0 = time.perf_counter()
    N, d = method.intervals, method.degree
    tau, C, D, Bq = _lagrange_tables(d, method.scheme)
    Bc = _point_weights(d, method.scheme)
    ns = [m.n_states for m in models]
    nds = [m.n_dof for m in models]
    xo = np.r_[0, np.cumsum(ns)]                     # state offsets of each model in y
    ao = np.r_[0, np.cumsum(nds)]                    # acceleration offsets
    nx, na = int(xo[-1]), int(ao[-1])
    iT, idT = nx, nx + 1
    ny = nx + 2                                      # y = (x_1, ..., x_m, T, T'), u = T''
    nominal = models[0]
    ith_dot = nominal.n_dof + nominal.i_theta        # theta' of the nominal model in y
    free, bounded = problem.free_time, math.isfinite(problem.torque_bound)
    measure = problem.robust_measure if len(models) > 1 else None
    energy = problem.objective.get("motor_energy", 0) > 0
    nb, ne = (4 if bounded else 0), (d if energy else 0)
    paths = _path_functions(problem, models)

    # one interval: v = (Y0, vec Yc, vec Ac, U, P) (P: the motor-energy slack at the collocation points)
    Y0, Yc, Ac, U, Pc = (ca.SX.sym("Y0", ny), ca.SX.sym("Yc", ny, d), ca.SX.sym("Ac", na, d), ca.SX.sym("U"),
                         ca.SX.sym("P", ne))
    h, ys, an, us, w, wv, we, pn = (ca.SX.sym("h"), ca.SX.sym("ys", ny), ca.SX.sym("an", na), ca.SX.sym("us"),
                                    ca.SX.sym("w", 3), ca.SX.sym("wv"), ca.SX.sym("we"), ca.SX.sym("pn"))
    y0, yc, ac, u = Y0 * ys, Yc * ca.repmat(ys, 1, d), Ac * ca.repmat(an, 1, d), U * us
    yall = ca.horzcat(y0, yc)
    coll = []
    for r in range(1, d + 1):
        ydot = ca.mtimes(yall, C[:, r]) / h
        rhs = []
        for k, m in enumerate(models):
            x_r = yc[xo[k]:xo[k + 1], r - 1]
            rhs.append(ca.vertcat(x_r[m.n_dof:], ac[ao[k]:ao[k + 1], r - 1]))
        rhs.append(ca.vertcat(yc[idT, r - 1], u))
        coll.append((ydot - ca.vertcat(*rhs)) / ys)                       # collocation rows, scaled
    y_end = ca.mtimes(yall, D)
    tip_row = nominal.params.length * np.asarray(nominal.tip_values)

    def lag(y_):
        tip = ca.dot(ca.DM(tip_row), y_[nominal.i_q])
        return (w[0] * (y_[iT] / ys[iT]) ** 2 + w[1] * (y_[idT] / ys[idT]) ** 2 + w[2] * (u / us) ** 2
                + wv * tip**2)

    quad = h * (Bq[0] * lag(y0) + sum(Bq[r] * lag(yc[:, r - 1]) for r in range(1, d + 1)))
    rows = [ca.vertcat(*coll), y_end / ys]
    if energy:                                       # p >= T theta' at each collocation point, int p dt
        quad = quad + h * we * pn * ca.dot(ca.DM(Bc), Pc)
        rows.append((Pc * pn - (yc[iT, :] * yc[ith_dot, :]).T) / pn)
    # |T| between the knots: T is quadratic with T'' = u, so |T(s)| <= max(|T_k|, |T_k+1|) + |u| h^2 / 8
    if bounded:
        dev = u * h**2 / 8
        rows.insert(2, ca.vertcat(y0[iT] + dev, y0[iT] - dev, y_end[iT] + dev, y_end[iT] - dev) / ys[iT])
    v = ca.vertcat(Y0, ca.vec(Yc), ca.vec(Ac), U, Pc)
    pars_int = [ys, an, us, w, wv, we, pn]
    interval = ca.Function("interval", [v, h, *pars_int], [ca.vertcat(*rows), quad])

    # the NLP's variables: z = (vec Ys, vec Ycs, vec Acs, vec Us, t_f / duration, s, vec Ps)
    sizes = dict(Ys=(ny, N + 1), Ycs=(ny, N * d), Acs=(na, N * d), Us=(1, N), tf=(1, int(free)),
                 s=(1, int(measure == "worst")), p=(1, N * ne))
    order = ("Ys", "Ycs", "Acs", "Us", "tf", "s", "p")
    offs = dict(zip(order, np.cumsum([0] + [sizes[k][0] * sizes[k][1] for k in order])))
    nz = int(offs["p"] + N * ne)
    z = ca.MX.sym("z", nz)
    Ys = ca.reshape(z[offs["Ys"]:offs["Ycs"]], ny, N + 1)
    tfs = z[offs["tf"]:offs["tf"] + int(free)]
    s = z[offs["s"]:offs["s"] + sizes["s"][1]]
    n_path = len(paths)
    psz = _parameter_sizes(ny, na, len(models), n_path)
    poff = _parameter_offsets(psz)
    P = ca.MX.sym("P", poff[_PARAMETERS[-1]][1])
    par = {k: P[a:b] for k, (a, b) in poff.items()}
    duration = par["duration"]
    tf = tfs * duration if free else duration

    # interval rows and where they go in g
    kk = np.arange(N)
    ic = np.hstack([kk[:, None] * ny + np.arange(ny), offs["Ycs"] + kk[:, None] * ny * d + np.arange(ny * d),
                    offs["Acs"] + kk[:, None] * na * d + np.arange(na * d), offs["Us"] + kk[:, None],
                    offs["p"] + kk[:, None] * ne + np.arange(ne)]).astype(np.int64)
    n_coll, n_cont = ny * d * N, ny * N
    groups = [("collocation", n_coll), ("continuity", n_cont)] + ([("torque_bound", nb * N)] if bounded else []) \
        + ([("motor_energy", ne * N)] if energy else [])
    local = [(0, ny * d, ny * d), (n_coll, ny, ny)] + ([(n_coll + n_cont, nb, nb)] if bounded else [])
    if energy:
        local.append((n_coll + n_cont + nb * N, ne, ne))
    base_rows = np.concatenate([b0 + np.arange(cnt) for b0, cnt, _ in local])
    stride_rows = np.concatenate([np.full(cnt, st) for _, cnt, st in local])
    V = ca.reshape(z[ic.ravel().tolist()], ic.shape[1], N)
    rep = lambda x: ca.repmat(x, 1, N)  # noqa: E731
    int_args = [V, rep(tf / N), *[rep(par[k]) for k in ("ys", "an", "us", "w", "w_vibration", "w_energy", "pn")]]
    irows, q = interval.map(N)(*int_args)
    n_int = sum(cnt for _, cnt in groups)
    grow = (base_rows[None, :] + kk[:, None] * stride_rows[None, :]).ravel()
    perm = np.empty(n_int, dtype=np.int64)
    perm[grow] = np.arange(n_int)
    g_int = ca.vec(irows)[perm.tolist()]              # the interval rows in g's order
    cont_rows = n_coll + kk[:, None] * ny + np.arange(ny)
    cont_cols = (kk[:, None] + 1) * ny + np.arange(ny)
    g_int = g_int - ca.vertcat(ca.DM.zeros(n_coll), ca.vec(Ys[:, 1:]), ca.DM.zeros(n_int - n_coll - n_cont))

    # point rows: each model's equations of motion at the collocation points, each path constraint at the
    # mesh and collocation points
    points, row0 = [], n_int
    pc = kk.repeat(d) * d + np.tile(np.arange(d), N)             # collocation point index
    for k, m in enumerate(models):
        cols = np.hstack([offs["Ycs"] + pc[:, None] * ny + np.arange(xo[k], xo[k + 1]),
                          offs["Acs"] + pc[:, None] * na + np.arange(ao[k], ao[k + 1]),
                          offs["Ycs"] + pc[:, None] * ny + iT]).astype(np.int64)
        parv = ca.vertcat(par["ys"][xo[k]:xo[k + 1]], par["an"][ao[k]:ao[k + 1]], par["ys"][iT],
                          par["rs"][ao[k]:ao[k + 1]])
        pt = PointRows(f"motion_{k}", _motion_rows(m, _deriv.DERIVATIVE_NODES), cols, parv, row0)
        points.append(pt)
        groups.append((f"motion:{k}", pt.n_points * pt.n_rows))
        row0 += pt.n_points * pt.n_rows
    mesh = np.arange(N + 1)
    for j, (k, _, f) in enumerate(paths):
        m = models[k]
        where = np.r_[offs["Ys"] + mesh * ny, offs["Ycs"] + np.arange(N * d) * ny]
        cols = np.hstack([where[:, None] + np.arange(xo[k], xo[k + 1]), where[:, None] + iT,
                          where[:, None] + idT]).astype(np.int64)
        parv = ca.vertcat(par["ys"][xo[k]:xo[k + 1]], par["ys"][iT], par["ys"][idT], par["path_scales"][j])
        pt = PointRows(f"path_{j}", _constraint_rows(m, f), cols, parv, row0)
        points.append(pt)
        groups.append((f"path:{j}", pt.n_points))
        row0 += pt.n_points

    # what couples the intervals otherwise: the robust models' energy at the end
    rest_row0 = row0
    cost_rest = par["w_time"] * tfs if free else ca.MX(0)
    rest = ca.MX(0, 1)
    if len(models) > 1:
        xend = Ys[:nx, N] * par["ys"][:nx] - par["x_final"]
        rel = ca.vertcat(*[m.energy(xend[xo[k]:xo[k + 1]]) / par["e_ref"][k - 1] for k, m in enumerate(models) if k > 0])
        if measure == "worst":
            rest = s - rel
            groups.append(("robust", int(rest.shape[0])))
            cost_rest = cost_rest + par["w_robust"] * s
        else:
            cost_rest = cost_rest + par["w_robust"] * ca.sum1(rel)
    cost = ca.sum2(q) + cost_rest
    g = ca.vertcat(g_int, *[pt.value(z) for pt in points], rest)
    nlp = {"x": z, "f": cost, "g": g, "p": P}
    if derivatives == "structured":
        cont = ca.DM(ca.Sparsity.triplet(int(g.shape[0]), nz, cont_rows.ravel().tolist(), cont_cols.ravel().tolist()),
                     -1.0)
        sx = dict(v=v, h=h, rows=ca.vertcat(*rows), quad=quad, ins=[v, h, *pars_int])
        mx = dict(z=z, P=P, g=g, cost=cost, interval_args=int_args, h_per_tfs=duration / N if free else None,
                  otf=int(offs["tf"]), rest=rest, rest_row0=rest_row0, cost_rest=cost_rest, cont=cont)
        derivs = _structured_derivatives(sx, mx, N=N, nz=nz, interval_cols=ic, interval_rows=(base_rows, stride_rows),
                                         points=points, free=free)
        hess_full = derivs.pop("hess_full")
    if solver_name == "fatrop":                      # the same functions, stage by stage (see .fatrop)
        if free or derivatives != "structured":
            raise InvalidArgument("solver='fatrop' takes a fixed final time and the structured derivatives; "
                                  "allowed for a free final time: solver='ipopt'")
        orders = stage_orders(nz=nz, N=N, ny=ny, ys_offset=int(offs["Ys"]), interval_cols=ic,
                              tail=list(range(int(offs["s"]), int(offs["s"]) + sizes["s"][1])),
                              jac_sparsity=derivs["jac_g"].sparsity_out(1), gap_rows=cont_rows)
        solver = stagewise_solver("rest_to_rest", nlp, {**derivs, "hess_full": hess_full}, nz=nz, orders=orders,
                                  gap_rows=cont_rows, options=opts)
    else:
        if derivatives == "structured":
            opts = {**opts, **derivs, "calc_lam_p": False}
        solver = ca.nlpsol("rest_to_rest", "ipopt", nlp, opts)
    layout = dict(tau=tau, xo=xo, ao=ao, iT=iT, idT=idT, ny=ny, na=na, groups=groups, offsets=offs, order=order,
                  parameters=poff, paths=paths, ith_dot=ith_dot)
    return _Nlp(solver=solver, models=models, sizes=sizes, layout=layout, build_time=time.perf_counter() - t0,
                n_variables=nz, n_constraints=int(g.shape[0]))


def _nlp_for(problem: RestToRest, models: tuple[ArmModel, ...], *, method: Collocation, opts: dict,
             solver_name: str = "ipopt") -> tuple[_Nlp, bool]:
    """The cached NLP for this structure and solver (built on the first request); True if it was cached."""
    cache = problem.model.cached("ocp.nlp_cache", list)
    key = (_structure(problem, method, models), solver_name, repr(sorted(opts.items())))
    for entry_models, entry_key, nlp in cache:
        if entry_key == key and len(entry_models) == len(models) and all(a is b for a, b in zip(entry_models, models)):
            return nlp, True
    nlp = _build_nlp(problem, models, method=method, opts=opts, solver_name=solver_name)
    cache.append((models, key, nlp))             # the NLP holds the constraint functions: their ids stay theirs
    del cache[:-8]                                   # keep the last few meshes
    return nlp, False


def _on_model(model: ArmModel, names: tuple[str, ...], x: NDArray) -> NDArray:
    """The state ``x`` (of the states ``names``) on ``model``, read by name (a state it lacks is dropped, one
    ``names`` lacks is zero)."""
    return np.array([x[names.index(nm)] if nm in names else 0.0 for nm in model.state_names])


def _bounds(problem: RestToRest, nlp: _Nlp, *, scale_y: NDArray, free_base_end: bool = False,
            starts: list[NDArray] | None = None) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Variable and constraint bounds (scaled); ``free_base_end``: no end condition on the base (see _nlp_model);
    ``starts``: each NLP model's state at t = 0 (default: the problem's start read by state name)."""
    sizes, lay = nlp.sizes, nlp.layout
    iT, idT, xo = lay["iT"], lay["idT"], lay["xo"]
    lo = {k: np.full(v, -np.inf) for k, v in sizes.items()}
    hi = {k: np.full(v, np.inf) for k, v in sizes.items()}
    for key in ("Ys", "Ycs"):
        lo[key][iT], hi[key][iT] = -problem.torque_bound / scale_y[iT], problem.torque_bound / scale_y[iT]
        lo[key][idT], hi[key][idT] = -problem.rate_bound / scale_y[idT], problem.rate_bound / scale_y[idT]
    names = problem.model.state_names
    if starts is None:
        starts = [_on_model(m, names, problem.x0) for m in nlp.models]
    for k, x0 in enumerate(starts):                  # every model starts at the problem's start
        lo["Ys"][xo[k]:xo[k + 1], 0] = hi["Ys"][xo[k]:xo[k + 1], 0] = x0 / scale_y[xo[k]:xo[k + 1]]
    nominal = nlp.models[0]                                      # the model the NLP carries
    end = _on_model(nominal, names, problem.x_final) / scale_y[: xo[1]]
    lo["Ys"][: xo[1], -1] = hi["Ys"][: xo[1], -1] = end          # the nominal model ends at the problem's end
    if free_base_end:
        for i in range(nominal.i_base.start, nominal.i_base.stop):
            lo["Ys"][[i, nominal.n_dof + i], -1], hi["Ys"][[i, nominal.n_dof + i], -1] = -np.inf, np.inf
    if problem.zero_end_torque:
        T0, dT0 = problem.initial_torque
        lo["Ys"][iT, 0] = hi["Ys"][iT, 0] = T0 / scale_y[iT]
        lo["Ys"][idT, 0] = hi["Ys"][idT, 0] = dT0 / scale_y[idT]
        lo["Ys"][[iT, idT], -1] = hi["Ys"][[iT, idT], -1] = 0.0
    lo["tf"][:], hi["tf"][:] = 0.05, 10.0          # t_f in [0.05, 10] x the guessed duration (method.TF_BRACKET)
    lo["s"][:] = 0.0
    lo["p"][:] = 0.0
    lbz = np.concatenate([lo[k].ravel(order="F") for k in lay["order"]])
    ubz = np.concatenate([hi[k].ravel(order="F") for k in lay["order"]])
    lbg, ubg = [], []
    paths = lay["paths"]
    for name, size in lay["groups"]:
        if name == "torque_bound":
            lbg.append(np.full(size, -problem.torque_bound / scale_y[iT]))
            ubg.append(np.full(size, problem.torque_bound / scale_y[iT]))
        elif name in ("robust", "motor_energy"):
            lbg.append(np.zeros(size))
            ubg.append(np.full(size, np.inf))
        elif name.startswith("path:"):
            k, i, _ = paths[int(name[5:])]
            c = problem.constraints[i]
            _, c_lo, c_hi = c.nlp_function(nlp.models[k])
            sc = _path_scale(c)
            lbg.append(np.full(size, c_lo / sc))
            ubg.append(np.full(size, c_hi / sc))
        else:
            lbg.append(np.zeros(size))
            ubg.append(np.zeros(size))
    return lbz, ubz, np.concatenate(lbg), np.concatenate(ubg)


def _path_scale(c: Any) -> float:
    """A path constraint's row scale: its bound's magnitude (squared where the NLP bounds it squared)."""
    return c.scale**2 if c.output == "base_displacement" else c.scale


def _group_rows(nlp: _Nlp, name: str) -> slice:
    k = 0
    for nm, size in nlp.layout["groups"]:
        if nm == name:
            return slice(k, k + size)
        k += size
    raise KeyError(name)


def _violated_paths(problem: RestToRest, nlp: _Nlp, gval: NDArray, h: float) -> list[str]:
    """The path constraints the last iterate violates (beyond the NLP's tolerance), with where and by how much."""
    out = []
    if not (np.all(np.isfinite(gval)) and gval.size):
        return out
    N = nlp.sizes["Us"][1]
    tau = nlp.layout["tau"]
    times = np.r_[np.arange(N + 1) * h, (np.arange(N)[:, None] * h + tau[None, 1:] * h).ravel()]
    for j, (k, i, _) in enumerate(nlp.layout["paths"]):
        if k:
            continue                                 # the nominal model's (a robust model's name the same)
        c = problem.constraints[i]
        vals = gval[_group_rows(nlp, f"path:{j}")]
        _, lo, hi = c.nlp_function(nlp.models[k])
        sc = _path_scale(c)
        excess = np.maximum(vals - hi / sc, lo / sc - vals) * sc
        i = int(np.argmax(excess))
        if excess[i] > 1e-6 * sc:
            out.append(f"{c.bounds_text} (exceeded by {excess[i]:.3g} at t = {times[i]:.3g} s)")
    return out


def _message(problem: RestToRest, nlp: _Nlp, *, status: str, ret: str, gval: NDArray, h: float) -> str:
    """The result's message: IPOPT's return status, what is infeasible, and where the largest violation is."""
    if status == "solved":  # a Status (a str)
        return "optimal solution found"
    lay = nlp.layout
    N = nlp.sizes["Us"][1]
    what = "the constraint values are not available"
    if np.all(np.isfinite(gval)) and gval.size:
        worst, where = -1.0, ""
        for name, size in lay["groups"]:
            if name == "collocation" or name.startswith("motion:"):
                vals = np.abs(gval[_group_rows(nlp, name)])
                per = size // N
                i = int(np.argmax(vals))
                if vals[i] > worst:
                    k = int(name[7:]) if name.startswith("motion:") else 0
                    kind = ("collocation (state continuity inside an interval)" if name == "collocation" else
                            "equations of motion" + (f" of model {k} (0 = nominal)" if len(nlp.models) > 1 else ""))
                    worst, where = float(vals[i]), (kind, i // per)
        if worst >= 0:
            what = (f"the largest remaining violation ({worst:.3g}, scaled) is in the {where[0]} on interval {where[1]} "
                    f"(t = {where[1] * h:.3g} s)")
    hint = ""
    paths = _violated_paths(problem, nlp, gval, h)
    if status == "infeasible":
        start = "rest at both ends" if problem.from_rest and problem.to_rest else "from its start to its end"
        bounds = ([f"|T| <= {problem.torque_bound:g} N m"] if math.isfinite(problem.torque_bound) else []) \
            + ([f"|T'| <= {problem.rate_bound:g} N m/s"] if math.isfinite(problem.rate_bound) else []) \
            + [c.bounds_text for c in problem.constraints]
        hint = (f": turning {math.degrees(problem.rotation):.4g} deg in {problem.duration:g} s {start} is not possible"
                + (f" within {', '.join(bounds)}" if bounds else "")
                + ("; raise the bounds or the duration" if bounds else "; raise the duration"))
    if paths:
        what += "; path constraints violated: " + "; ".join(paths)
    return f"IPOPT: {ret}{hint}; {what}"
