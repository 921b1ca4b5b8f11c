"""IPOPT's derivatives assembled from one collocation point's and one interval's SX derivatives."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...model import ArmModel


def _motion_rows(model: ArmModel) -> tuple[ca.Function, ca.Function, ca.Function]:
    """One collocation point's equations of motion (M(g) a - f(g, g') - B T) / rs in scaled variables
    (x / ys, a / an, T / yT), with their Jacobian and the Hessian of lambda . rows (cached on the model)."""
    def build() -> tuple[ca.Function, ca.Function, ca.Function]:
        n, nd = model.n_states, model.n_dof
        X, A, Tq = ca.SX.sym("X", n), ca.SX.sym("A", nd), ca.SX.sym("T")
        ys, an, yT, rs = ca.SX.sym("ys", n), ca.SX.sym("an", nd), ca.SX.sym("yT"), ca.SX.sym("rs", nd)
        x, a = X * ys, A * an
        g, gd = x[:nd], x[nd:]
        res = (ca.mtimes(model.mass_matrix(g), a) - model.forces(g, gd) - model.input_matrix * (Tq * yT)) / rs
        wrt, lam = ca.vertcat(X, A, Tq), ca.SX.sym("lam", nd)
        pars = [X, A, Tq, ys, an, yT, rs]
        return (ca.Function("motion", pars, [res]),
                ca.Function("motion_jac", pars, [ca.jacobian(res, wrt)]),
                ca.Function("motion_hess", pars + [lam], [ca.hessian(ca.dot(lam, res), wrt)[0]]))

    return model.cached("ocp.motion_rows", build)


def _structured_derivatives(sx: dict, mx: dict, *, N: int, ny: int, na: int, d: int, bounded: bool
                            ) -> dict[str, ca.Function]:
    """IPOPT's derivative functions assembled from one interval's SX derivatives.

    Per interval k the decision variables are v_k = (Y_k, vec Yc_k, vec Ac_k, U_k) and, for a free
    final time, t_f (through h = t_f / N); the rows are c_k = (collocation and motion equations,
    y_end / ys, torque-bound rows) and the quadrature of the objective. One SX Jacobian of c_k, one
    gradient of the quadrature and one Hessian of sigma quad_k + lambda_k . c_k are built for a
    single interval and mapped over the mesh; their blocks are placed in the NLP's matrices by
    constant sparse selections (rows R, variables S): J = R blkdiag(J_k) S + the continuity -I,
    H = S^T blkdiag(H_k) S. What couples the intervals otherwise (the robust epigraph rows, the
    time weight) is differentiated by CasADi on its small MX expression. This is what nlpsol
    would compute from the mapped graph, but its forward derivatives of the whole interval
    function in dozens of directions are large SX functions, slow to generate and to evaluate.
    """
    free = mx["h_per_tfs"] is not None
    v = ca.vertcat(sx["Y0"], ca.vec(sx["Yc"]), ca.vec(sx["Ac"]), sx["U"])
    nv = int(v.shape[0])
    wrt = ca.vertcat(v, sx["h"]) if free else v
    nvh = nv + int(free)
    dh = ca.SX.sym("dh")                             # dh / dtfs (free time), 1 otherwise
    scale = ca.vertcat(ca.DM.ones(nv), dh) if free else ca.DM.ones(nv)
    quad = sx["quad"]
    # the rows block by block: linear ones (collocation, end value, bounds) differentiated here, the
    # equations of motion through each model's one-point derivatives, placed at their columns
    blocks, lams, lin_lag = [], [], 0
    hess_motion = ca.SX(nvh, nvh)
    for piece in sx["pieces"]:
        if piece[0] == "linear":
            rows_ = piece[1]
            lam_ = ca.SX.sym("lam", rows_.shape[0])
            blocks.append(ca.jacobian(rows_, wrt))
            lin_lag = lin_lag + ca.dot(lam_, rows_)
        else:
            _, (_, jac_k, hess_k), args, cols = piece
            lam_ = ca.SX.sym("lam", jac_k.size1_out(0))
            J_ = ca.SX(jac_k.size1_out(0), nvh)
            J_[:, cols.tolist()] = jac_k(*args)
            blocks.append(J_)
            hess_motion[cols.tolist(), cols.tolist()] += hess_k(*args, lam_)
        lams.append(lam_)
    lam, sigma = ca.vertcat(*lams), ca.SX.sym("sigma")
    nc = int(lam.shape[0])
    ins = [sx["Y0"], sx["Yc"], sx["Ac"], sx["U"], sx["h"], *sx["pars"], dh]
    jac = ca.vertcat(*blocks) * ca.repmat(scale.T, nc, 1)
    gq = ca.gradient(quad, wrt) * scale
    hess = (ca.hessian(sigma * quad + lin_lag, wrt)[0] + hess_motion) * ca.mtimes(scale, scale.T)
    f_jac = ca.Function("interval_jac", ins, [jac])
    f_grad = ca.Function("interval_grad", ins, [gq])
    f_hess = ca.Function("interval_hess", ins + [lam, sigma], [hess])

    # selection of each interval's variables in z (rows k * nvh + j) and of its rows in g
    n_eq = mx["n_eq"]
    nb = 4 if bounded else 0
    oYc = ny * (N + 1)
    oAc = oYc + ny * N * d
    oU = oAc + na * N * d
    otf = oU + N
    nz = int(mx["z"].shape[0])
    local = np.r_[np.arange(ny), oYc + np.arange(ny * d), oAc + np.arange(na * d), oU]
    step = np.r_[np.full(ny, ny), np.full(ny * d, ny * d), np.full(na * d, na * d), 1]
    cols = (local[None, :] + np.arange(N)[:, None] * step[None, :])
    if free:
        cols = np.hstack([cols, np.full((N, 1), otf)])
    S = ca.DM(ca.Sparsity.triplet(N * nvh, nz, list(range(N * nvh)), cols.ravel().tolist()), 1.0)
    k, i = np.divmod(np.arange(N * nc), nc)
    grow = np.where(i < n_eq, k * n_eq + i,
                    np.where(i < n_eq + ny, n_eq * N + k * ny + (i - n_eq), (n_eq + ny) * N + k * nb + (i - n_eq - ny)))
    n_rows = mx["n_interval_rows"]
    R = ca.DM(ca.Sparsity.triplet(n_rows, N * nc, grow.tolist(), list(range(N * nc))), 1.0)
    kk, ii = np.divmod(np.arange(N * ny), ny)        # continuity: - Y_{k+1}
    cont = ca.DM(ca.Sparsity.triplet(n_rows, nz, (n_eq * N + kk * ny + ii).tolist(), ((kk + 1) * ny + ii).tolist()), -1.0)
    blk = lambda f: ca.diagcat(*[ca.DM(f.sparsity_out(0), 1.0)] * N).sparsity()  # noqa: E731
    sp_jac, sp_hess = blk(f_jac), blk(f_hess)

    z, P, g = mx["z"], mx["P"], mx["g"]
    rep = lambda x: ca.repmat(x, 1, N)  # noqa: E731
    args = [mx["Ys"][:, :N], mx["Ycs"], mx["Acs"], mx["Us"], rep(mx["tf_over_N"]), *[rep(p) for p in mx["pars"]],
            rep(mx["h_per_tfs"] if free else ca.MX(1))]
    rest, cost_rest = mx["rest"], mx["cost_rest"]

    J = ca.mtimes(R, ca.mtimes(ca.sparsity_cast(f_jac.map(N)(*args), sp_jac), S)) + cont
    if rest.shape[0]:
        J = ca.vertcat(J, ca.jacobian(rest, z))
    grad = ca.mtimes(S.T, ca.vec(f_grad.map(N)(*args))) + ca.gradient(cost_rest, z)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    parts = [ca.reshape(lam_g[:n_eq * N], n_eq, N), ca.reshape(lam_g[n_eq * N:(n_eq + ny) * N], ny, N)]
    if bounded:
        parts.append(ca.reshape(lam_g[(n_eq + ny) * N:n_rows], nb, N))
    Hb = ca.sparsity_cast(f_hess.map(N)(*args, ca.vertcat(*parts), rep(lam_f)), sp_hess)
    H = ca.mtimes(S.T, ca.mtimes(Hb, S))
    lag_rest = lam_f * cost_rest + (ca.dot(lam_g[n_rows:], rest) if rest.shape[0] else 0)
    H = H + ca.hessian(lag_rest, z)[0]
    return {"jac_g": ca.Function("nlp_jac_g", [z, P], [g, J], ["x", "p"], ["g", "jac_g_x"]),
            "grad_f": ca.Function("nlp_grad_f", [z, P], [mx["cost"], grad], ["x", "p"], ["f", "grad_f_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [z, P, lam_f, lam_g], [ca.triu(H)],
                                    ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])}
