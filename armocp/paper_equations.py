"""The seed paper's printed equations of motion (29)-(32) for one mode, as ``formulation="paper"`` uses them.

Their typos (:data:`PAPER_CORRECTIONS`) are corrected, each from the paper itself; the errors beyond
typos (:data:`PAPER_FIXES`) are kept unless the model asks for some of them to be repaired
(docs/guide/model.md, "The printed equations (29)-(32), term by term").
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

from .modes import paper_betas

__all__ = ["PAPER_CORRECTIONS", "PAPER_FIXES", "paper_equations"]

#: Errors in the printed equations beyond typos, which ``paper_fixes`` can repair one by one to
#: measure what each costs (docs/guide/model.md). With all four the printed equations agree with the
#: derivation up to the quartic Lagrangian terms that eq. (25) drops.
PAPER_FIXES: dict[str, str] = {
    "eq31_theta_ddot": ("(31) has no theta'' term; restore cos(Psi) (beta7 - C beta3 + beta5 q^2/2) theta'', "
                        "the symmetric partner of the q'' term of (32)."),
    "beta5_inner_limit": "beta5 of (26) integrates Phi'^2 from 0 to 1; the derivation gives 0 to xi.",
    "beta7_definition": "beta7 of (26) is int xi int_0^xi Phi; the derivation gives int xi Phi.",
    "hub_radius_sign": ("(20) has theta'^2 (C - xi) for -theta'^2 (C + xi), flipping the sign of C beta4; and "
                        "(25) has (beta7 - C beta3) for (beta7 + C beta3)."),
}

#: Typos in eqs. (29)-(32) that ``formulation="paper"`` corrects, each fixed by the paper itself
#: (the symmetric entry of the mass matrix printed in another equation, or dimensions).
PAPER_CORRECTIONS: dict[str, str] = {
    "eq29_theta_ddot_beta3_sign": (
        "(29): the theta'' bracket prints '- beta3 cos(Psi) cos(theta) q'; the symmetric entry, the "
        "X'' bracket of (32), has '+ beta3 cos(Psi) cos(theta) q'. Sign taken from (32)."),
    "eq29_stray_parenthesis": "(29): '+ 2 beta4 sin(theta)) q q' theta'' read as '+ 2 beta4 sin(theta) q q' theta''.",
    "eq31_beta2_beta2": "(31): 'beta2 beta2 q' is dimensionally beta^2 beta2 q (the elastic term of (25)).",
    "eq31_theta_ddot_is_Y_ddot": (
        "(31): '[beta3 cos(Psi) cos(theta) - beta4 sin(theta) q] theta''' is the Y'' coupling (the "
        "symmetric entry, the q'' bracket of (30), is that expression); read theta'' as Y''."),
    "eq32_theta_ddot": "(32): the leading '[C0 + ...] theta' is theta'' (the inertia term).",
    "eq32_Y_ddot_sin": (
        "(32): the Y'' bracket prints 'beta3 cos(Psi) cos(theta) q'; the symmetric entry, the theta'' "
        "bracket of (30), has sin(theta). sin(theta) taken from (30)."),
}


def paper_equations(model: Any, g: ca.SX, gd: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Eqs. (29)-(32) as printed, corrected per :data:`PAPER_CORRECTIONS` (and the model's ``paper_fixes``).

    Parameters
    ----------
    model : ArmModel
        The model (``formulation="paper"``, one mode): its parameters, fixes, coordinate layout.
    g, gd : SX
        Generalised coordinates and their rates.

    Returns
    -------
    M, f : SX
        Mass matrix and forces in SI, M g'' = f + B T.
    """
    p = model.params
    b = paper_betas(model.modes[0])
    b1, b2, b3, b4, b5, b6, b7, b8, b9 = (b[f"beta{i}"] for i in range(1, 10))
    fixes = model.paper_fixes
    if "beta5_inner_limit" in fixes:
        b5 = b["beta5_derived"]
    if "beta7_definition" in fixes:
        b7 = b["beta7_derived"]
    sC = -1.0 if "hub_radius_sign" in fixes else 1.0
    C, mu, beta = p.C, p.mu, p.beta
    C0 = C + 1.0 / 3.0 + C**2 * (1.0 + mu / 2.0)
    cP = math.cos(p.setting_angle)
    X, Y, th, q = model._split(g)
    Xd, Yd, thd, qd = model._split(gd)
    q, qd = q[0], qd[0]
    ct, st = ca.cos(th), ca.sin(th)
    h = 0.5 * (1.0 + 2.0 * C)
    S1 = 0.0 if model.rigid_base else p.S1
    S2 = 0.0 if model.rigid_base else p.S2
    K = sC * C * b4 - b6 + b1 * cP**2     # printed (C b4 - b6 + b1 cos^2 Psi)
    couple = cP * (b7 - sC * C * b3 + 0.5 * b5 * q**2)   # printed cos(Psi) (beta7 - C beta3 + beta5 q^2 / 2)

    # each row: coefficients of (X'', Y'', theta'', q'') and the remaining terms
    # (29)
    mX = [1 + mu, 0, -(h * st + b3 * cP * ct * q - 0.5 * b4 * st * q**2), -(b3 * cP * st + b4 * ct * q)]
    rX = (beta**2 * S1 * X + (-h * ct + b3 * cP * st * q + 0.5 * b4 * q**2 * ct) * thd**2
          - 2 * b3 * cP * ct * qd * thd + 2 * b4 * st * q * qd * thd - b4 * ct * qd**2)
    # (30)
    mY = [0, 1 + mu, (h * ct - b3 * cP * st * q - 0.5 * b4 * ct * q**2), (b3 * cP * ct - b4 * st * q)]
    rY = (beta**2 * S2 * Y - (h * st + b3 * cP * ct * q - 0.5 * b4 * st * q**2) * thd**2
          - 2 * b4 * ct * q * qd * thd - 2 * b3 * cP * st * qd * thd - b4 * st * qd**2)
    # (31)
    mq = [-(b3 * cP * st + b4 * ct * q), (b3 * cP * ct - b4 * st * q),
          couple if "eq31_theta_ddot" in fixes else 0, b1 + b8 * q**2]
    rq = (beta**2 * b2 - K * thd**2) * q + b8 * q * qd**2 + 2 * beta**2 * b9 * q**3
    # (32)
    mth = [-(h * st + b3 * cP * ct * q - 0.5 * b4 * st * q**2), (h * ct - b3 * cP * st * q - 0.5 * b4 * ct * q**2),
           C0 + K * q**2, couple]
    rth = b5 * cP * q * qd**2 + 2 * K * q * qd * thd

    rows = [mX, mY, mth, mq]
    rest = [rX, rY, rth, rq]
    keep = [2, 3] if model.rigid_base else [0, 1, 2, 3]
    scale = p.arm_mass * p.length**2      # the printed equations are divided by m_b l^2
    M = ca.SX.zeros(model.n_dof, model.n_dof)
    f = ca.SX.zeros(model.n_dof)
    for i, r in enumerate(keep):
        for j, c in enumerate(keep):
            M[i, j] = scale * rows[r][c]
        f[i] = -scale * rest[r]
    return M, f
