"""Modes of a clamped beam carrying a tip payload (a point mass and a rotary inertia), and its frequency equation.

The exact eigenfunctions of the arm at rest with the payload, used as assumed modes when the model's
``basis`` is ``"payload"`` (or ``"auto"`` with a payload): they satisfy the tip's moment and shear
conditions that the cantilever's modes cannot (docs/guide/model.md, "A payload at the tip").
"""

from __future__ import annotations

import functools
import math

import numpy as np

from . import _validate
from .errors import InvalidArgument
from .modes import ModeShape, cantilever_root, default_nodes, gauss_legendre, mode_shape, validate_modes

__all__ = ["payload_frequency_determinant", "payload_root", "payload_mode_shape"]


def _check_ratio(name: str, value: object) -> float:
    return _validate.real(name, value, low=0.0)


def payload_frequency_determinant(p: float, mass_ratio: float, inertia_ratio: float) -> float:
    """The frequency equation of a clamped-free beam with a tip payload, divided by cosh p: zero at its roots.

    Y(xi) = A (cos - cosh) + B (sin - sinh) of p xi is clamped at xi = 0; the tip conditions
    Y''(1) = j p^4 Y'(1) (the payload's rotary inertia) and Y'''(1) = -mu p^4 Y(1) (its mass) have a
    solution when

        1 + cos p cosh p + mu p (cos p sinh p - sin p cosh p) - j p^3 (sin p cosh p + cos p sinh p)
          + mu j p^4 (1 - cos p cosh p) = 0,

    evaluated here divided by cosh p, so that every term is O(1) and no two of size e^p cancel
    (with mu = j = 0 it is the cantilever equation 1 + cos p cosh p = 0). The frequencies are
    beta p_n^2 [rad/s].

    Parameters
    ----------
    p : float
        Frequency parameter p = (rho A omega^2 l^4 / EI)^(1/4), > 0.
    mass_ratio : float
        mu = m_t / m_b, >= 0.
    inertia_ratio : float
        j = J_t / (m_b l^2), >= 0.

    Returns
    -------
    float
        The left-hand side divided by cosh p (dimensionless).
    """
    m, k = mass_ratio * p, inertia_ratio * p**3
    sech, th, c, s = 1.0 / math.cosh(p), math.tanh(p), math.cos(p), math.sin(p)
    return sech + c + m * (c * th - s) - k * (s + c * th) + m * k * (sech - c)


@functools.cache
def payload_root(n: int, mass_ratio: float, inertia_ratio: float) -> float:
    """n-th positive root p_n of the clamped beam with a tip payload (:func:`payload_frequency_determinant`).

    A payload lowers every frequency, so p_n lies below the cantilever's root; the roots are
    bracketed on a grid of step 0.01 from 0 and refined by Brent's method to machine precision.

    Parameters
    ----------
    n : int
        Mode number, >= 1.
    mass_ratio : float
        mu = m_t / m_b, >= 0.
    inertia_ratio : float
        j = J_t / (m_b l^2), >= 0.

    Returns
    -------
    float
        p_n (dimensionless); the clamped frequency of mode n is beta p_n^2 [rad/s].

    Raises
    ------
    InvalidArgument
        ``n`` not a positive integer or a ratio not a finite number >= 0.
    """
    n = validate_modes((n,))[0]
    mu, j = _check_ratio("mass_ratio", mass_ratio), _check_ratio("inertia_ratio", inertia_ratio)
    if mu == 0.0 and j == 0.0:
        return cantilever_root(n)
    # the first root falls like (3 / mass_ratio)^(1/4) under a heavy payload: a geometric start down to 1e-8
    # (mass ratios up to ~1e32), then steps of 0.01, finer than the roots' spacing (~pi)
    grid = np.r_[np.geomspace(1e-8, 1e-3, 60, endpoint=False), np.arange(1e-3, cantilever_root(n) + 0.05, 0.01)]
    values = np.array([payload_frequency_determinant(x, mu, j) for x in grid])
    crossings = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) <= 0)
    if crossings.size < n:                       # not expected: the payload lowers every root
        raise InvalidArgument(f"no root {n} of the payload frequency equation below p = {grid[-1]:.3f} "
                              f"(mass_ratio={mu!r}, inertia_ratio={j!r})")
    k = crossings[n - 1]
    from scipy.optimize import brentq

    return brentq(payload_frequency_determinant, grid[k], grid[k + 1], args=(mu, j),
                  xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)


@functools.cache
def payload_mode_shape(n: int, mass_ratio: float, inertia_ratio: float) -> ModeShape:
    """Mode n of a clamped beam with a tip payload, normalised to int Phi^2 = 1/4 (a :class:`ModeShape`).

    The exact eigenfunction of the clamped arm at rest carrying a tip mass mu m_b and a rotary
    inertia j m_b l^2: Phi''(1) = j p^4 Phi'(1) and Phi'''(1) = -mu p^4 Phi(1). As assumed modes they
    satisfy the tip conditions that the cantilever's modes (zero moment and shear at the tip)
    cannot, which a rotary inertia makes slow to converge (docs/guide/model.md, "A payload at the tip").
    1 - gamma is written so that no two terms of size e^p cancel, as for the cantilever.

    The cantilever's modes have Phi(1) = 1 and then int Phi^2 = 1/4; these keep int Phi^2 = 1/4
    (and Phi(1) >= 0), since a heavy payload nearly pins the tip of the higher modes and a unit tip
    value would make them huge. Their tip values are ``shape(1.0)``.

    Parameters
    ----------
    n : int
        Mode number, >= 1.
    mass_ratio : float
        mu = m_t / m_b, >= 0.
    inertia_ratio : float
        j = J_t / (m_b l^2), >= 0.

    Returns
    -------
    ModeShape
        With p the root of :func:`payload_root`.

    Raises
    ------
    InvalidArgument
        ``n`` not a positive integer or a ratio not a finite number >= 0.
    """
    p = payload_root(n, mass_ratio, inertia_ratio)
    if mass_ratio == 0.0 and inertia_ratio == 0.0:
        return mode_shape(n)
    k = float(inertia_ratio) * p**3
    # gamma = a11 / a12 of the moment condition; with E = e^-p, both multiplied through by 2 E
    E, c, s = math.exp(-p), math.cos(p), math.sin(p)
    den = 2 * E * s + 1.0 - E * E + k * (2 * E * c - 1.0 - E * E)
    gamma = (2 * E * c + 1.0 + E * E - k * (2 * E * s + 1.0 - E * E)) / den
    one_minus_gamma_ep = 2.0 * ((s - c - E) + k * (c + s - E)) / den          # (1 - gamma) e^p
    shape = ModeShape(n=n, p=p, gamma=gamma, _c=one_minus_gamma_ep, _scale=1.0)
    xi, w = gauss_legendre(default_nodes((n,)) + 8)
    norm = math.sqrt(4.0 * float(w @ shape._raw(xi, 0) ** 2))
    sign = 1.0 if float(shape._raw(np.array(1.0), 0)) >= 0.0 else -1.0
    return ModeShape(n=n, p=p, gamma=gamma, _c=one_minus_gamma_ep, _scale=sign / norm)
