"""Clamped-free (cantilever) beam modes, normalised to a unit tip value, and their integrals.

The textbook form ``cosh(p x) - cos(p x) - gamma (sinh(p x) - sin(p x))`` loses every digit
for large p: ``cosh`` and ``gamma sinh`` are both of size e^p / 2 and cancel. Here the growing
exponential is written as ``(1 - gamma) e^(p x)``, with ``1 - gamma`` and ``e^(p(x - 1))``
computed in closed form, so every term is O(1) and the modes stay accurate for every n a model takes (up to MAX_MODE = 100).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidArgument

__all__ = ["cantilever_root", "cantilever_gamma", "ModeShape", "ModalIntegrals",
           "mode_shape", "modal_integrals", "paper_betas", "gauss_legendre", "cumulative_matrix",
           "validate_modes"]


#: the highest mode number a model takes
MAX_MODE = 100


def validate_modes(modes: object) -> tuple[int, ...]:
    """Return ``modes`` as a tuple of positive unique ints, or raise a ValueError that says why.

    Parameters
    ----------
    modes : int or sequence of int
        Cantilever mode numbers, e.g. ``(1, 2, 3)``; a single int is one mode.

    Returns
    -------
    tuple of int

    Raises
    ------
    InvalidArgument
        Empty, not a tuple or list, a number that is not a positive integer or above :data:`MAX_MODE`, or
        repeated numbers.
    """
    if isinstance(modes, (int, np.integer)) and not isinstance(modes, bool):
        modes = (int(modes),)
    if not isinstance(modes, (tuple, list)) or len(modes) == 0:
        raise InvalidArgument(f"modes={modes!r} is not a non-empty tuple of mode numbers; allowed: positive integers, "
                              "e.g. (1,) or (1, 2, 3)")
    out = []
    for m in modes:
        if isinstance(m, bool) or not isinstance(m, numbers.Integral) or m < 1:
            raise InvalidArgument(f"modes={tuple(modes)!r}: mode number {m!r} is not a positive integer; allowed: 1 to "
                                  f"{MAX_MODE}")
        out.append(int(m))
    if len(set(out)) != len(out):
        raise InvalidArgument(f"modes={tuple(modes)!r} names a mode twice; allowed: each mode number once")
    if max(out) > MAX_MODE:
        ratio = ((MAX_MODE - 0.5) * math.pi / 1.8751) ** 2           # beta p_n^2 over beta p_1^2
        raise InvalidArgument(f"modes={tuple(modes)!r}: mode number {max(out)} is above {MAX_MODE}; allowed: 1 to "
                              f"{MAX_MODE} (a slender Euler-Bernoulli arm's modes that high are outside the theory, and "
                              f"their frequencies, beta p_n^2, up to {ratio:.0e} times the first: too stiff to integrate)")
    return tuple(out)


@functools.cache
def cantilever_root(n: int) -> float:
    """n-th positive root p_n of cos(p) cosh(p) + 1 = 0 (n = 1, 2, ...).

    Solved as cos(p) + 1/cosh(p) = 0, which is O(1) everywhere; the root lies within
    0.35 of (n - 1/2) pi for every n.

    Parameters
    ----------
    n : int
        Mode number, >= 1.

    Returns
    -------
    float
        p_n (dimensionless); the clamped frequency of mode n is beta p_n^2 [rad/s].

    Raises
    ------
    InvalidArgument
        ``n`` is not a positive integer.
    """
    n = validate_modes((n,))[0]
    centre = (n - 0.5) * math.pi
    f = lambda p: math.cos(p) + 2.0 * math.exp(-p) / (1.0 + math.exp(-2.0 * p))  # 1/cosh p, no overflow  # noqa: E731
    return _brentq(f, centre - 0.35 if n > 1 else 1.2, centre + 0.35 if n > 1 else 2.2,
                   1e-15, 4 * np.finfo(float).eps, 200)


def _brentq(f: Callable[[float], float], xa: float, xb: float, xtol: float, rtol: float, maxiter: int) -> float:
    """A root of f in [xa, xb] by Brent's method, as scipy.optimize.brentq finds it (its C code, operation for
    operation: the same root, bit for bit; tests/test_modes.py), without importing scipy.optimize for it (about
    0.3 s of every process that builds a model)."""
    xpre, xcur = xa, xb
    xblk = fblk = spre = scur = 0.0
    fpre, fcur = f(xpre), f(xcur)
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise ArithmeticError(f"no sign change of the function on [{xa!r}, {xb!r}]")     # a bug: the brackets are known
    for _ in range(maxiter):
        if fpre != 0 and fcur != 0 and math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = f(xcur)
    raise ArithmeticError(f"no root found in [{xa!r}, {xb!r}] in {maxiter} iterations")       # a bug, as above


def _exp_terms(p: float) -> tuple[float, float]:
    """Return (gamma, (1 - gamma) e^p), both computed without cancellation."""
    e = math.exp(-p)
    den = 1.0 + 2.0 * math.cos(p) * e + e * e          # 2 e^-p (cosh p + cos p)
    gamma = (1.0 - 2.0 * math.sin(p) * e - e * e) / den
    # 1 - gamma = 2 e^-p (e^-p + cos p + sin p) / den
    return gamma, 2.0 * (e + math.cos(p) + math.sin(p)) / den


def cantilever_gamma(n: int) -> float:
    """gamma_n = (sinh p - sin p)/(cosh p + cos p) of mode n, eq. (24).

    Parameters
    ----------
    n : int
        Mode number, >= 1.

    Returns
    -------
    float
        gamma_n (dimensionless), computed without cancellation.

    Raises
    ------
    InvalidArgument
        ``n`` is not a positive integer.
    """
    return _exp_terms(cantilever_root(n))[0]


@dataclasses.dataclass(frozen=True)
class ModeShape:
    """Cantilever mode n, Phi(0) = Phi'(0) = 0, Phi''(1) = Phi'''(1) = 0, normalised to Phi(1) = 1.

    Call ``shape(xi, derivative=k)`` for the k-th derivative with respect to xi = s/l (k = 0..4).
    Build one with :func:`mode_shape`, which computes the fields. The same form, (cosh - cos) -
    gamma (sinh - sin) of p xi, holds the modes of a clamped beam with a tip payload
    (:func:`payload_mode_shape`), with their own p and gamma.

    Parameters
    ----------
    n : int
        Mode number.
    p : float
        Root p_n of cos(p) cosh(p) + 1 = 0.
    gamma : float
        gamma_n of eq. (24).
    _c : float
        (1 - gamma) e^p, computed without cancellation (internal).
    _scale : float
        1 / the tip value of the unnormalised shape (internal).
    """

    n: int
    p: float
    gamma: float
    _c: float          # (1 - gamma) e^p, computed without cancellation
    _scale: float      # 1 / (tip value of the unnormalised shape)

    def _raw(self, xi: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        p, g = self.p, self.gamma
        x = p * xi
        # (1 - gamma) e^x / 2 = _c e^(x - p) / 2: both factors O(1)
        e_plus = 0.5 * self._c * np.exp(x - p)
        e_minus = 0.5 * (1.0 + g) * np.exp(-x)
        s, c = np.sin(x), np.cos(x)
        even = e_plus + e_minus           # cosh x - gamma sinh x
        odd = e_plus - e_minus            # sinh x - gamma cosh x
        if k % 4 == 0:
            base = even - c + g * s
        elif k % 4 == 1:
            base = odd + s + g * c
        elif k % 4 == 2:
            base = even + c - g * s
        else:
            base = odd - s - g * c
        return p**k * base

    def __call__(self, xi: ArrayLike, derivative: int = 0) -> NDArray[np.float64]:
        """The mode shape or one of its derivatives at span positions xi.

        Parameters
        ----------
        xi : array_like
            Span position xi = s/l in [0, 1], any shape.
        derivative : {0, 1, 2, 3, 4}
            Order of the derivative with respect to xi.

        Returns
        -------
        ndarray
            d^k Phi_n / dxi^k at xi (dimensionless), of xi's shape.

        Raises
        ------
        InvalidArgument
            ``derivative`` not in 0..4.
        """
        if derivative not in (0, 1, 2, 3, 4):
            raise InvalidArgument(f"derivative={derivative!r}: allowed 0, 1, 2, 3, 4")
        xi = np.asarray(xi, dtype=float)
        return self._scale * self._raw(xi, derivative)


@functools.cache
def mode_shape(n: int) -> ModeShape:
    """The normalised cantilever mode n (see :class:`ModeShape`).

    Parameters
    ----------
    n : int
        Mode number, >= 1.

    Returns
    -------
    ModeShape
        Normalised to Phi(1) = 1.

    Raises
    ------
    InvalidArgument
        ``n`` is not a positive integer.
    """
    p = cantilever_root(n)
    gamma, c = _exp_terms(p)
    shape = ModeShape(n=n, p=p, gamma=gamma, _c=c, _scale=1.0)
    tip = float(shape._raw(np.array(1.0), 0))
    return ModeShape(n=n, p=p, gamma=gamma, _c=c, _scale=1.0 / tip)


@functools.cache
def gauss_legendre(n_nodes: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gauss-Legendre nodes and weights on [0, 1].

    Parameters
    ----------
    n_nodes : int
        Number of nodes.

    Returns
    -------
    xi, w : ndarray, shape (n_nodes,)
        Nodes in (0, 1) and weights summing to 1.
    """
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    return 0.5 * (x + 1.0), 0.5 * w


@functools.cache
def cumulative_matrix(n_nodes: int) -> NDArray[np.float64]:
    """Matrix Q with (Q f)_k = integral from 0 to xi_k of the interpolant of f, at Gauss-Legendre nodes.

    Exact for polynomials of degree < n_nodes (spectral accuracy for smooth integrands).

    Parameters
    ----------
    n_nodes : int
        Number of Gauss-Legendre nodes on [0, 1].

    Returns
    -------
    ndarray, shape (n_nodes, n_nodes)
    """
    xi, _ = gauss_legendre(n_nodes)
    t = 2.0 * xi - 1.0
    leg = np.polynomial.legendre
    V = leg.legvander(t, n_nodes - 1)                       # V[k, j] = P_j(t_k)
    Pn = leg.legvander(t, n_nodes)                          # up to P_n for the antiderivative
    anti = np.empty((n_nodes, n_nodes))
    anti[:, 0] = (t + 1.0) / 2.0
    for j in range(1, n_nodes):
        anti[:, j] = (Pn[:, j + 1] - Pn[:, j - 1]) / (2.0 * (2 * j + 1))
    return anti @ np.linalg.inv(V)


def default_nodes(modes: Sequence[int]) -> int:
    """Quadrature nodes that resolve Phi'^4 products of the highest mode to ~1e-14."""
    p_max = max(cantilever_root(n) for n in modes)
    return int(12 + math.ceil(2.0 * p_max))


@dataclasses.dataclass(frozen=True)
class ModalIntegrals:
    """Integrals over xi in [0, 1] of products of the modes ``modes`` (index order as given).

    N is the number of modes; h_ij(xi) = integral_0^xi Phi_i' Phi_j'. Every integral is dimensionless.

    Attributes
    ----------
    modes : tuple of int
        The mode numbers, in the order of the rows and columns.
    mass : ndarray, shape (N, N)
        integral Phi_i Phi_j (diagonal: the paper's beta_1).
    stiffness : ndarray, shape (N, N)
        integral Phi_i'' Phi_j'' (diagonal: beta_2 = p^4 beta_1).
    first_moment : ndarray, shape (N,)
        integral Phi_i (beta_3).
    xi_moment : ndarray, shape (N,)
        integral xi Phi_i.
    shortening : ndarray, shape (N, N)
        integral h_ij (beta_4).
    shortening_moment : ndarray, shape (N, N)
        integral xi h_ij (beta_6).
    """

    modes: tuple[int, ...]
    mass: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    first_moment: NDArray[np.float64]
    xi_moment: NDArray[np.float64]
    shortening: NDArray[np.float64]
    shortening_moment: NDArray[np.float64]


def _nodes_for(modes: Sequence[int]) -> int:
    return max(200, 4 * default_nodes(modes))


@functools.cache
def modal_integrals(modes: tuple[int, ...]) -> ModalIntegrals:
    """Modal integrals of ``modes`` by Gauss-Legendre quadrature (>= 13 significant digits).

    Parameters
    ----------
    modes : tuple of int
        Mode numbers (a tuple: the results are cached).

    Returns
    -------
    ModalIntegrals

    Raises
    ------
    InvalidArgument
        Bad ``modes``.
    """
    modes = validate_modes(modes)
    K = _nodes_for(modes)
    xi, w = gauss_legendre(K)
    Q = cumulative_matrix(K)
    P = np.stack([mode_shape(n)(xi) for n in modes])          # (N, K)
    D1 = np.stack([mode_shape(n)(xi, 1) for n in modes])
    D2 = np.stack([mode_shape(n)(xi, 2) for n in modes])
    h = np.einsum("km,im,jm->ijk", Q, D1, D1)                  # h_ij(xi_k)
    return ModalIntegrals(
        modes=modes,
        mass=(P * w) @ P.T,
        stiffness=(D2 * w) @ D2.T,
        first_moment=P @ w,
        xi_moment=P @ (w * xi),
        shortening=h @ w,
        shortening_moment=h @ (w * xi),
    )


def paper_betas(n: int) -> dict[str, float]:
    """The paper's beta_1 ... beta_9 of eq. (26) for one mode n, plus the corrected readings.

    ``beta5`` and ``beta7`` are returned as printed in eq. (26); the integrals that the
    derivation actually produces are returned as ``beta5_derived`` = int Phi h(xi) (inner
    upper limit xi, not 1) and ``beta7_derived`` = int xi Phi (no inner integral).

    Parameters
    ----------
    n : int
        Mode number, >= 1.

    Returns
    -------
    dict of str to float
        ``beta1`` ... ``beta9``, ``beta5_derived``, ``beta7_derived`` (dimensionless).

    Raises
    ------
    InvalidArgument
        ``n`` is not a positive integer.
    """
    K = _nodes_for((n,))
    xi, w = gauss_legendre(K)
    Q = cumulative_matrix(K)
    m = mode_shape(n)
    P, D1, D2 = m(xi), m(xi, 1), m(xi, 2)
    h = Q @ (D1 * D1)
    return {
        "beta1": float(w @ P**2),
        "beta2": float(w @ D2**2),
        "beta3": float(w @ P),
        "beta4": float(w @ h),
        "beta5": float(w @ P) * float(w @ (D1 * D1)),        # int Phi * int_0^1 Phi'^2, as printed
        "beta6": float(w @ (xi * h)),
        "beta7": float(w @ (xi * (Q @ P))),
        "beta8": float(w @ h**2),
        "beta9": float(w @ (D1**2 * D2**2)),
        "beta5_derived": float(w @ (P * h)),
        "beta7_derived": float(w @ (xi * P)),
    }
