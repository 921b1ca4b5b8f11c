"""The collocation NLP handed to fatrop: its variables and rows reordered stage by stage.

fatrop (CasADi's ``nlpsol("...", "fatrop", ...)``) solves an NLP whose variables come stage after stage,
``(x_0, u_0, x_1, u_1, ..., x_N, u_N)``, whose rows come as ``x_{k+1} - F_k(x_k, u_k)`` (the gap) followed by
the stage's other rows ``c_k(x_k, u_k)``, and whose Lagrangian Hessian is block diagonal by stage; its
factorisation (a Riccati recursion) costs linearly in the number of stages. The collocation NLP is one: the
state at mesh point k (``Ys[:, k]``, with the torque and its rate) is stage k's state, the interval's
collocation points, accelerations, jerk and slacks are its controls, the continuity rows are the gaps, and
every other row (collocation, torque bound, the equations of motion at the points, a path constraint at a mesh
or collocation point, the robust epigraph at the end) reads one stage's variables. :func:`stagewise_solver`
builds fatrop's NLP from the built IPOPT NLP's functions by constant permutations (the same derivatives), and
:class:`StagewiseSolver` presents it with IPOPT's calling convention (the original order in and out).

A free final time couples every interval (through h = t_f / N): fatrop does not take it.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray


class StagewiseSolver:
    """fatrop on the stage-ordered NLP, called like the IPOPT solver on the original order.

    ``var_order[j]``: the original variable at fatrop's position j; ``row_order[j]`` likewise for the rows,
    ``sign[i]``: +1, or -1 for an original row that fatrop sees negated (the continuity rows, whose gap
    fatrop wants as ``x_{k+1} - F``).
    """

    def __init__(self, solver: ca.Function, var_order: NDArray, row_order: NDArray, sign: NDArray,
                 structure: dict[str, list[int]], max_iter: int) -> None:
        self.function, self.var_order, self.row_order, self.sign = solver, var_order, row_order, sign
        self.structure, self.max_iter = structure, max_iter

    def __call__(self, *, x0: NDArray, p: NDArray, lbx: NDArray, ubx: NDArray, lbg: NDArray, ubg: NDArray
                 ) -> dict[str, Any]:
        v, r, s = self.var_order, self.row_order, self.sign
        lo, hi = np.where(s > 0, lbg, -ubg), np.where(s > 0, ubg, -lbg)
        sol = self.function(x0=np.asarray(x0)[v], p=p, lbx=np.asarray(lbx)[v], ubx=np.asarray(ubx)[v], lbg=lo[r],
                            ubg=hi[r])
        x, g = np.empty(v.size), np.empty(r.size)
        x[v] = np.array(sol["x"]).ravel()
        g[r] = np.array(sol["g"]).ravel()
        return {"x": x, "f": sol["f"], "g": g * s}

    def stats(self) -> dict[str, Any]:
        """fatrop's statistics with ``return_status`` in IPOPT's words where they mean the same: "Solve_Succeeded"
        when fatrop reports success, "Maximum_Iterations_Exceeded" at its iteration limit, else fatrop's flag."""
        st = dict(self.function.stats())
        flag = int(st.get("fatrop", {}).get("return_flag", -1))
        st["fatrop_return_flag"] = flag
        if st.get("success"):
            st["return_status"] = "Solve_Succeeded"
        elif int(st.get("iter_count", -1)) >= self.max_iter:
            st["return_status"] = "Maximum_Iterations_Exceeded"
        else:
            st["return_status"] = f"fatrop return flag {flag}"
        return st


def stage_orders(*, nz: int, N: int, ny: int, ys_offset: int, interval_cols: NDArray, tail: list[int],
                 jac_sparsity: ca.Sparsity, gap_rows: NDArray) -> tuple[NDArray, NDArray, dict[str, list[int]]]:
    """fatrop's variable and row order and its structure (``nx``, ``nu``, ``ng``, each of length N + 1).

    Stage k < N: the state ``Ys[:, k]`` (``ys_offset + k ny + i``), the controls ``interval_cols[k, ny:]``;
    stage N: ``Ys[:, N]`` and the ``tail`` variables (the robust epigraph). Rows: ``gap_rows[k]`` (interval k's
    continuity, in the state's order), then every other row whose left-most variable is in stage k (read from the
    Jacobian's sparsity ``jac_sparsity``).
    """
    stage_of = np.full(nz, -1, dtype=np.int64)
    var_order, nx, nu = [], [], []
    for k in range(N + 1):
        xs = ys_offset + k * ny + np.arange(ny)
        us = interval_cols[k, ny:] if k < N else np.asarray(tail, dtype=np.int64)
        var_order += [xs, us]
        nx.append(ny)
        nu.append(int(us.size))
        stage_of[xs] = k
        stage_of[us] = k
    if (stage_of < 0).any():
        raise ValueError(f"variables {np.flatnonzero(stage_of < 0)[:5].tolist()}... belong to no stage")
    ng_rows = jac_sparsity.size1()
    rows, cols = jac_sparsity.get_triplet()
    first = np.full(ng_rows, N, dtype=np.int64)        # each row's left-most stage (a row of no variable: the last)
    np.minimum.at(first, np.asarray(rows, dtype=np.int64), stage_of[np.asarray(cols, dtype=np.int64)])
    is_gap = np.zeros(ng_rows, dtype=bool)
    is_gap[gap_rows.ravel()] = True
    row_order, ng = [], []
    for k in range(N + 1):
        other = np.flatnonzero((first == k) & ~is_gap)
        row_order += ([gap_rows[k]] if k < N else []) + [other]
        ng.append(int(other.size))
    return (np.concatenate(var_order).astype(np.int64), np.concatenate(row_order).astype(np.int64),
            {"N": N, "nx": nx, "nu": nu, "ng": ng})


def stagewise_solver(name: str, nlp: dict[str, Any], functions: dict[str, ca.Function], *, nz: int, orders: tuple,
                     gap_rows: NDArray, options: dict[str, Any]) -> StagewiseSolver:
    """fatrop on the permuted NLP: ``nlp`` is nlpsol's dict and ``functions`` its structured derivatives
    (``jac_g``, ``grad_f`` and ``hess_full``, the whole symmetric Lagrangian Hessian), both in the original order;
    ``orders``: :func:`stage_orders`. The derivatives reach fatrop through nlpsol's function cache (its
    ``nlp_jac_g``, ``nlp_grad_f``, ``nlp_hess_l``), permuted: the same numbers IPOPT gets."""
    var_order, row_order, structure = orders
    P = nlp["p"]
    ng = int(nlp["g"].shape[0])
    sign = np.ones(ng)
    sign[gap_rows.ravel()] = -1.0
    pos = np.empty(nz, dtype=np.int64)
    pos[var_order] = np.arange(nz)
    inv_row = np.empty(ng, dtype=np.int64)
    inv_row[row_order] = np.arange(ng)
    vo, ro = var_order.tolist(), row_order.tolist()
    xf, lam_f, lam_gf = ca.MX.sym("x", nz), ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
    z = xf[pos.tolist()]
    s_row = ca.DM(sign[row_order])
    f, g = ca.Function("nlp_original", [nlp["x"], P], [nlp["f"], nlp["g"]])(z, P)
    g_f = s_row * g[ro]
    gj, J = functions["jac_g"](z, P)
    J_f = ca.mtimes(ca.diag(s_row), J[ro, vo])
    _, grad = functions["grad_f"](z, P)
    lam = ca.DM(sign) * lam_gf[inv_row.tolist()]
    H = functions["hess_full"](z, P, lam_f, lam)
    grad_lag = lam_f * grad + ca.mtimes(J.T, lam)
    cache = {"nlp_jac_g": ca.Function("nlp_jac_g", [xf, P], [s_row * gj[ro], J_f]),
             "nlp_grad_f": ca.Function("nlp_grad_f", [xf, P], [grad[vo]]),
             "nlp_hess_l": ca.Function("nlp_hess_l", [xf, P, lam_f, lam_gf], [grad_lag[vo], H[vo, vo]]),
             # the multipliers of the bounds after the solve (no derivative by the parameters: calc_lam_p off)
             "nlp_grad": ca.Function("nlp_grad", [xf, P, lam_f, lam_gf],
                                     [f, g_f, grad_lag[vo], ca.DM.zeros(int(P.shape[0]))])}
    opts = {"structure_detection": "manual", **structure, **options, "cache": cache, "calc_lam_p": False}
    max_iter = int(options.get("fatrop", {}).get("max_iter", 1000))
    solver = ca.nlpsol(name, "fatrop", {"x": xf, "p": P, "f": f, "g": g_f}, opts)
    return StagewiseSolver(solver, var_order, row_order, sign, structure, max_iter)
