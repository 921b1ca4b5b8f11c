"""Term-by-term view of the equations of motion, for comparing formulations.

Every equation of motion, divided by m_b l^2 as the paper prints eqs. (29)-(32), is a polynomial
in (q, q', q'', X, Y, X', Y', X'', Y'', theta', theta'') with coefficients that depend on theta.
:func:`equation_terms` returns the coefficients of all monomials up to the paper's order (cubic in
the arm's modal coordinate), computed exactly by automatic differentiation at zero.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidArgument
from .model import ArmModel

__all__ = ["equation_terms", "compare_formulations", "TermComparison"]


def _candidate_monomials(model: ArmModel) -> list[tuple[str, ...]]:
    """Monomials (as tuples of variable names) that an equation of order three can contain."""
    names = model.coordinate_names
    q = [n for n in names if n.startswith("q")]
    vel = [f"{n}_dot" for n in names]
    acc = [f"{n}_ddot" for n in names]
    base = [n for n in names if n in ("X", "Y")]
    factors: list[tuple[str, ...]] = [(), *[(a,) for a in acc], *[(b,) for b in base]]
    factors += list(itertools.combinations_with_replacement(vel, 2))
    out = []
    for f in factors:
        for k in range(0, 4):
            for qs in itertools.combinations_with_replacement(q, k):
                mono = tuple(sorted(f + qs))
                order = sum(1 for v in mono if v.startswith("q"))   # q, q_dot, q_ddot all count
                if order <= 3 and mono and mono not in out:
                    out.append(mono)
    return out


def monomial_name(mono: tuple[str, ...]) -> str:
    counts: dict[str, int] = {}
    for v in mono:
        counts[v] = counts.get(v, 0) + 1
    return "*".join(v if c == 1 else f"{v}^{c}" for v, c in counts.items())


def equation_terms(model: ArmModel, theta: ArrayLike) -> dict[str, dict[str, NDArray[np.float64]]]:
    """Coefficients of every monomial (order <= 3 in the arm coordinates) of every equation.

    Returns ``{equation: {monomial: coefficients at each theta}}``. Equations are named by their
    coordinate (``"X"``, ``"Y"``, ``"theta"``, ``"q1"``) and written as
    (M g'' - f - B T) / (m_b l^2) = 0, so the torque enters as ``-1/(m_b l^2)`` times T.

    Parameters
    ----------
    model : ArmModel
        The equations to expand (either formulation).
    theta : array_like, shape (k,)
        Hub angles [rad] at which the coefficients (functions of theta) are evaluated.

    Returns
    -------
    dict of str to dict of str to ndarray, shape (k,)
        ``{equation: {monomial: coefficient at each theta}}``; monomials are named like
        ``"q1^2*theta_ddot"``.
    """
    n = model.n_dof
    g = ca.SX.sym("g", n)
    gd = ca.SX.sym("gd", n)
    gdd = ca.SX.sym("gdd", n)
    T = ca.SX.sym("T")
    scale = model.params.arm_mass * model.params.length**2
    residual = (ca.mtimes(model.mass_matrix(g), gdd) - model.forces(g, gd) - model.input_matrix * T) / scale
    var = {}
    for i, name in enumerate(model.coordinate_names):
        var[name], var[f"{name}_dot"], var[f"{name}_ddot"] = g[i], gd[i], gdd[i]
    var["T"] = T
    polynomial_vars = ca.vertcat(*[v for k, v in var.items() if k != "theta"])
    theta_sym = var["theta"]
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    monos = [*_candidate_monomials(model), ("T",)]
    out: dict[str, dict[str, NDArray[np.float64]]] = {}
    for i, eq in enumerate(model.coordinate_names):
        terms = {}
        for mono in monos:
            expr = residual[i]
            for v in mono:
                expr = ca.jacobian(expr, var[v])
            expr = expr / math.prod(math.factorial(mono.count(v)) for v in set(mono))
            expr = ca.substitute(expr, polynomial_vars, ca.DM.zeros(polynomial_vars.shape))
            f = ca.Function("c", [theta_sym], [expr])
            values = np.array(f.map(theta.size)(theta)).ravel()
            terms[monomial_name(mono)] = values
        out[eq] = terms
    return out


@dataclasses.dataclass(frozen=True)
class TermComparison:
    """Result of :func:`compare_formulations`: which monomials agree, which do not, and by how much.

    Attributes
    ----------
    agree : dict of str to list of str
        Equation -> the monomials whose coefficients agree.
    differ : dict of str to dict of str to (float, float)
        Equation -> monomial -> (derived, other) coefficient at the hub angle where they differ most.
    theta : ndarray, shape (k,)
        The hub angles compared [rad].
    """

    agree: dict[str, list[str]]
    differ: dict[str, dict[str, tuple[float, float]]]     # eq -> monomial -> (derived, other) at theta_ref
    theta: NDArray[np.float64]

    def table(self) -> str:
        """The differing terms as a text table (equation, term, derived and other coefficient).

        Returns
        -------
        str
        """
        lines = [f"{'equation':8s} {'term':28s} {'derived':>14s} {'paper':>14s}"]
        for eq, terms in self.differ.items():
            for mono, (a, b) in terms.items():
                lines.append(f"{eq:8s} {mono:28s} {a:14.6g} {b:14.6g}")
        return "\n".join(lines)


def compare_formulations(derived: ArmModel, other: ArmModel, *, theta: ArrayLike = (0.3, 1.1, 2.5),
                         rtol: float = 1e-9) -> TermComparison:
    """Compare two models' equations monomial by monomial, at a few hub angles.

    Parameters
    ----------
    derived : ArmModel
        The reference equations (normally ``formulation="derived"``).
    other : ArmModel
        The equations to compare with it (e.g. ``formulation="paper"``), same coordinates.
    theta : array_like, shape (k,)
        Hub angles [rad] at which the coefficients are compared.
    rtol : float
        Relative tolerance for a coefficient to agree (relative to the larger of the two).

    Returns
    -------
    TermComparison

    Raises
    ------
    InvalidArgument
        The models have different coordinates.
    """
    if derived.coordinate_names != other.coordinate_names:
        raise InvalidArgument("the models have different coordinates; compare models with the same base and modes")
    theta = np.asarray(theta, dtype=float)
    a = equation_terms(derived, theta)
    b = equation_terms(other, theta)
    agree: dict[str, list[str]] = {}
    differ: dict[str, dict[str, tuple[float, float]]] = {}
    for eq in a:
        agree[eq], differ[eq] = [], {}
        for mono, ca_ in a[eq].items():
            cb = b[eq][mono]
            size = max(np.abs(ca_).max(), np.abs(cb).max())
            if size < 1e-14:
                continue
            if np.abs(ca_ - cb).max() <= rtol * size:
                agree[eq].append(mono)
            else:
                i = int(np.argmax(np.abs(ca_ - cb)))
                differ[eq][mono] = (float(ca_[i]), float(cb[i]))
    return TermComparison(agree=agree, differ=differ, theta=theta)
