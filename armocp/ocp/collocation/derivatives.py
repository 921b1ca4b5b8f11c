"""IPOPT's derivatives assembled from one interval's and one point's derivatives.

The NLP's rows come in two kinds. The interval rows (collocation of the states' derivatives,
continuity, the torque bound between knots, the motor-energy slack) are small SX expressions of one
interval's variables, differentiated once and mapped over the mesh. The point rows (each model's
equations of motion at every collocation point, each path constraint at every mesh and collocation
point) are one function of one point's variables, kept as a function (never inlined into the
interval's expression: the node form's equations expand to tens of thousands of scalar
instructions), with its Jacobian and Lagrangian Hessian, mapped over the points. Their blocks are
placed in the NLP's matrices by constant sparse selections. The equations of motion are valued on the
model's span nodes and differentiated on fewer (:func:`derivative_nodes`): the same derivatives to
rounding, at half the cost of the point functions that dominate IPOPT's evaluations.
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ...model import ArmModel
from ...modes import cantilever_root

#: the span nodes of the motion rows' Jacobian and Hessian: "coarse" (:func:`derivative_nodes`) or "model" (the
#: model's own, as the rows' values)
DERIVATIVE_NODES = "coarse"

#: threads over which the point functions (the motion rows' values, Jacobian and Hessian, the path constraints')
#: are mapped: CasADi's ``map(n, "thread", POINT_THREADS)``, the points split into that many contiguous blocks
#: evaluated at once (the same numbers as a serial map, bit for bit); 1 evaluates them point after point
POINT_THREADS = min(2, os.cpu_count() or 1)


@dataclasses.dataclass
class PointRows:
    """Rows r(v_p, q_p) of one point, evaluated at ``cols.shape[0]`` points.

    ``cols[p]``: the indices in z of point p's variables v_p; ``pars``: MX, shape (n_pars, n_points)
    or (n_pars, 1) (the same for every point); ``row0``: the first row in g; the rows of point p are
    ``row0 + p * n_rows + i``. ``functions``: (value, Jacobian by v, Hessian of lambda . rows by v).
    """

    name: str
    functions: tuple[ca.Function, ca.Function, ca.Function]
    cols: NDArray[np.int64]
    pars: Any
    row0: int = 0

    @property
    def n_points(self) -> int:
        return int(self.cols.shape[0])

    @property
    def n_rows(self) -> int:
        return int(self.functions[0].size1_out(0))

    def variables(self, z: Any) -> Any:
        nv = self.cols.shape[1]
        return ca.reshape(z[self.cols.ravel().tolist()], nv, self.n_points)

    def _pars(self) -> Any:
        return self.pars if self.pars.shape[1] == self.n_points else ca.repmat(self.pars, 1, self.n_points)

    def _map(self, i: int) -> ca.Function:
        """Function ``i`` of :attr:`functions` mapped over the points (threaded: :data:`POINT_THREADS`)."""
        f = self.functions[i]
        if POINT_THREADS > 1 and self.n_points > 1:
            return f.map(self.n_points, "thread", POINT_THREADS)
        return f.map(self.n_points)

    def value(self, z: Any) -> Any:
        """The rows at every point, point after point (MX column)."""
        return ca.vec(self._map(0)(self.variables(z), self._pars()))

    def selection(self, nz: int) -> ca.DM:
        """S: the points' variables in z (row p * n_v + j is variable j of point p)."""
        nv, n = self.cols.shape[1], self.n_points
        return ca.DM(ca.Sparsity.triplet(n * nv, nz, list(range(n * nv)), self.cols.ravel().tolist()), 1.0)

    def placement(self, ng: int) -> ca.DM:
        """R: the points' rows in g."""
        n, nr = self.n_points, self.n_rows
        return ca.DM(ca.Sparsity.triplet(ng, n * nr, list(range(self.row0, self.row0 + n * nr)), list(range(n * nr))),
                     1.0)

    def jacobian(self, z: Any, nz: int, ng: int) -> Any:
        n = self.n_points
        J = self._map(1)(self.variables(z), self._pars())
        sp = ca.diagcat(*[ca.DM(self.functions[1].sparsity_out(0), 1.0)] * n).sparsity()
        return ca.mtimes(self.placement(ng), ca.mtimes(ca.sparsity_cast(J, sp), self.selection(nz)))

    def hessian(self, z: Any, lam_g: Any, nz: int) -> Any:
        n, nr = self.n_points, self.n_rows
        lam = ca.reshape(lam_g[self.row0:self.row0 + n * nr], nr, n)
        Hb = self._map(2)(self.variables(z), self._pars(), lam)
        sp = ca.diagcat(*[ca.DM(self.functions[2].sparsity_out(0), 1.0)] * n).sparsity()
        S = self.selection(nz)
        return ca.mtimes(S.T, ca.mtimes(ca.sparsity_cast(Hb, sp), S))


def _point_functions(name: str, v: Any, q: Any, rows: Any) -> tuple[ca.Function, ca.Function, ca.Function]:
    """(value, Jacobian, Hessian of lambda . rows) of ``rows`` by ``v``, as functions of (v, q[, lambda])."""
    lam = type(v).sym("lam", rows.shape[0])
    return (ca.Function(name, [v, q], [rows]),
            ca.Function(f"{name}_jac", [v, q], [ca.jacobian(rows, v)]),
            ca.Function(f"{name}_hess", [v, q, lam], [ca.hessian(ca.dot(lam, rows), v)[0]]))


def derivative_nodes(model: ArmModel) -> int:
    """Span nodes of the motion rows' Jacobian and Hessian: 10 + ceil(p_max) (p_max the highest mode's
    cantilever root), at most the model's own (12 + 2 p_max, :func:`armocp.modes.default_nodes`).

    The model's nodes resolve the span integrals of the highest mode to rounding, and the rows' values
    (the constraints IPOPT makes zero) stay on them. Their derivatives are only IPOPT's step and its
    convergence test, and on these nodes they are the model's to rounding in the scaled variables along
    the cycloidal manoeuvre (measured on 3, 5 and 8 modes: the Jacobian within 1e-10 of each row's largest
    entry, the level at which the five-mode model's own Jacobian changes between 40 and 41 nodes; the Hessian
    within 1e-9 of each entry), at about half the cost of a point's Jacobian and Hessian. The Jacobian and the
    Hessian come from the same nodes: a Hessian on fewer nodes than its Jacobian changed IPOPT's inertia
    corrections and took 6 to 12 iterations where the consistent pair took 4 (the paper's case on five modes).
    """
    return min(model.nodes, 10 + math.ceil(max(cantilever_root(n) for n in model.modes)))


def _derivative_twin(model: ArmModel) -> ArmModel:
    """The same arm on :func:`derivative_nodes` span nodes (cached on the model); the model itself where that is
    not fewer nodes or where its span integrals are not sums over the nodes (the scalar forms)."""
    nodes = derivative_nodes(model)
    if model.symbolic is not ca.MX or nodes >= model.nodes:
        return model

    def build() -> ArmModel:
        with warnings.catch_warnings():          # fewer nodes than the model's on purpose (see derivative_nodes)
            warnings.simplefilter("ignore", RuntimeWarning)
            return ArmModel(model.params, model.modes, model.formulation, nodes=nodes, basis=model.requested_basis,
                            span_integrals=model.span_integrals, equations=model.equations)

    return model.cached("ocp.derivative_twin", build)


def _motion_functions(model: ArmModel) -> tuple[ca.Function, ca.Function, ca.Function]:
    """One collocation point's equations of motion (M(g) a - f(g, g') - B T) / rs in scaled variables,
    v = (x / ys, a / an, T / yT), q = (ys, an, yT, rs), with their Jacobian and the Hessian of lambda . rows
    (cached on the model). In the model's own symbols: SX for the scalar forms, MX (dense products over
    the span's nodes) for the node form, whose scalar expansion is an order of magnitude larger and slower."""
    def build() -> tuple[ca.Function, ca.Function, ca.Function]:
        sym = model.symbolic
        n, nd = model.n_states, model.n_dof
        v, q = sym.sym("v", n + nd + 1), sym.sym("q", n + 2 * nd + 1)
        X, A, Tq = v[:n], v[n:n + nd], v[n + nd]
        ys, an, yT, rs = q[:n], q[n:n + nd], q[n + nd], q[n + nd + 1:]
        x, a = X * ys, A * an
        g, gd = x[:nd], x[nd:]
        res = (ca.mtimes(model.mass_matrix(g), a) - model.forces(g, gd) - model.input_matrix * (Tq * yT)) / rs
        return _point_functions("motion", v, q, res)

    return model.cached("ocp.motion_point_rows", build)


def _motion_rows(model: ArmModel, nodes: str = "coarse") -> tuple[ca.Function, ca.Function, ca.Function]:
    """The motion rows of one point (:func:`_motion_functions`): their value on the model, their Jacobian and
    Hessian on the model's twin on fewer span nodes (:func:`derivative_nodes`) for ``nodes="coarse"``, on the
    model itself for ``"model"``."""
    value, jac, hess = _motion_functions(model)
    if nodes == "coarse":
        _, jac, hess = _motion_functions(_derivative_twin(model))
    return value, jac, hess


def _constraint_rows(model: ArmModel, f: ca.Function) -> tuple[ca.Function, ca.Function, ca.Function]:
    """One point's value of a path constraint f(x, T, T') / scale in scaled variables v = (x / ys, T / yT,
    T' / ydT), q = (ys, yT, ydT, scale) (cached on the model, per constraint function)."""
    key = f"ocp.constraint_point_rows.{id(f)}"

    def build() -> tuple[tuple[ca.Function, ...], ca.Function]:
        n = model.n_states
        v, q = ca.MX.sym("v", n + 2), ca.MX.sym("q", n + 3)
        value = f(v[:n] * q[:n], v[n] * q[n], v[n + 1] * q[n + 1]) / q[n + 2]
        return _point_functions("path", v, q, value), f        # f kept: its id stays this one's

    functions, _ = model.cached(key, build)
    return functions


def _structured_derivatives(sx: dict, mx: dict, *, N: int, nz: int, interval_cols: NDArray, interval_rows: NDArray,
                            points: list[PointRows], free: bool) -> dict[str, ca.Function]:
    """IPOPT's derivative functions (jac_g, grad_f, hess_lag: its upper triangle) and hess_full (the whole
    symmetric Hessian, for fatrop: :mod:`.fatrop`).

    Per interval k the variables are v_k (``interval_cols[k]``: their indices in z) and, for a free
    final time, t_f (through h = t_f / N); the interval's rows c_k (``interval_rows[i]``: where row i
    of every interval goes, as ``base + k * stride``) and the quadrature of the objective. One SX
    Jacobian of c_k, one gradient of the quadrature and one Hessian of sigma quad_k + lambda_k . c_k
    are built for a single interval and mapped over the mesh: J = R blkdiag(J_k) S + the continuity
    -I, H = S^T blkdiag(H_k) S; the point rows add theirs (:class:`PointRows`). What couples the
    intervals otherwise (the robust epigraph rows, the time weight) is differentiated by CasADi on its
    small MX expression.
    """
    v, rows, quad = sx["v"], sx["rows"], sx["quad"]
    nv = int(v.shape[0])
    wrt = ca.vertcat(v, sx["h"]) if free else v
    dh = ca.SX.sym("dh")                             # dh / dtfs (free time), 1 otherwise
    scale = ca.vertcat(ca.DM.ones(nv), dh) if free else ca.DM.ones(nv)
    lam, sigma = ca.SX.sym("lam", rows.shape[0]), ca.SX.sym("sigma")
    nc = int(rows.shape[0])
    ins = [*sx["ins"], dh]
    jac = ca.jacobian(rows, wrt) * ca.repmat(scale.T, nc, 1)
    gq = ca.gradient(quad, wrt) * scale
    hess = ca.hessian(sigma * quad + ca.dot(lam, rows), wrt)[0] * ca.mtimes(scale, scale.T)
    f_jac = ca.Function("interval_jac", ins, [jac])
    f_grad = ca.Function("interval_grad", ins, [gq])
    f_hess = ca.Function("interval_hess", ins + [lam, sigma], [hess])

    z, g = mx["z"], mx["g"]
    ng = int(g.shape[0])
    cols = interval_cols
    if free:
        cols = np.hstack([cols, np.full((N, 1), mx["otf"])])
    nvh = cols.shape[1]
    S = ca.DM(ca.Sparsity.triplet(N * nvh, nz, list(range(N * nvh)), cols.ravel().tolist()), 1.0)
    base, stride = interval_rows
    grow = (base[None, :] + np.arange(N)[:, None] * stride[None, :]).ravel()
    R = ca.DM(ca.Sparsity.triplet(ng, N * nc, grow.tolist(), list(range(N * nc))), 1.0)
    blk = lambda f: ca.diagcat(*[ca.DM(f.sparsity_out(0), 1.0)] * N).sparsity()  # noqa: E731
    rep = lambda x: ca.repmat(x, 1, N)  # noqa: E731
    args = [*mx["interval_args"], rep(mx["h_per_tfs"] if free else ca.MX(1))]
    rest, cost_rest = mx["rest"], mx["cost_rest"]

    J = ca.mtimes(R, ca.mtimes(ca.sparsity_cast(f_jac.map(N)(*args), blk(f_jac)), S)) + mx["cont"]
    for pt in points:
        J = J + pt.jacobian(z, nz, ng)
    if rest.shape[0]:
        J = J + ca.mtimes(ca.DM(ca.Sparsity.triplet(ng, rest.shape[0], list(range(mx["rest_row0"], ng)),
                                                    list(range(rest.shape[0]))), 1.0), ca.jacobian(rest, z))
    grad = ca.mtimes(S.T, ca.vec(f_grad.map(N)(*args))) + ca.gradient(cost_rest, z)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
    lam_int = ca.reshape(lam_g[grow.tolist()], nc, N)
    Hb = ca.sparsity_cast(f_hess.map(N)(*args, lam_int, rep(lam_f)), blk(f_hess))
    H = ca.mtimes(S.T, ca.mtimes(Hb, S))
    for pt in points:
        H = H + pt.hessian(z, lam_g, nz)
    lag_rest = lam_f * cost_rest + (ca.dot(lam_g[mx["rest_row0"]:], rest) if rest.shape[0] else 0)
    H = H + ca.hessian(lag_rest, z)[0]
    return {"jac_g": ca.Function("nlp_jac_g", [z, mx["P"]], [g, J], ["x", "p"], ["g", "jac_g_x"]),
            "grad_f": ca.Function("nlp_grad_f", [z, mx["P"]], [mx["cost"], grad], ["x", "p"], ["f", "grad_f_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [z, mx["P"], lam_f, lam_g], [ca.triu(H)],
                                    ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]),
            "hess_full": ca.Function("nlp_hess_full", [z, mx["P"], lam_f, lam_g], [H])}
