"""Post-processing of time histories: residual amplitude and oscillation frequency."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .errors import InvalidArgument

__all__ = ["residual_amplitude", "oscillation_frequency", "RESIDUAL_DEFINITION"]

#: The one definition of the residual that every table, summary and verification of armocp reports.
RESIDUAL_DEFINITION = ("largest |y(t)| over the coast, t_end <= t <= t_end + coast: the deviation from the rest state "
                       "(undeflected arm, base at its spring's rest) that the manoeuvre leaves")


def residual_amplitude(t: ArrayLike, y: ArrayLike, t_start: float) -> float:
    """The residual of y after ``t_start``: the largest |y(t)| for t >= t_start (see :data:`RESIDUAL_DEFINITION`).

    Parameters
    ----------
    t : array, shape (n,)
        Time [s], increasing.
    y : array, shape (n,)
        A signal whose rest value is 0 (tip deflection, base displacement, hub speed).
    t_start : float
        End of the manoeuvre [s].

    Returns
    -------
    float
        Same unit as y.

    Raises
    ------
    InvalidArgument
        Fewer than 2 samples at or after ``t_start``.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    sel = t >= t_start
    if np.count_nonzero(sel) < 2:
        raise InvalidArgument(f"fewer than 2 samples after t_start={t_start!r}")
    return float(np.max(np.abs(y[sel])))


def oscillation_frequency(t: ArrayLike, y: ArrayLike, t_start: float = -np.inf) -> float:
    """Dominant angular frequency [rad/s] of y for t > t_start.

    Found as the peak of the zero-padded, Hann-windowed spectrum of the mean-removed signal,
    refined by parabolic interpolation of the log-magnitude around the peak. Needs a uniform
    time grid and at least two periods. Returns nan for a signal that is constant.

    Parameters
    ----------
    t : array, shape (n,)
        Time [s], uniform and increasing (after ``t_start``).
    y : array, shape (n,)
        The signal (any unit).
    t_start : float
        Only samples with t > ``t_start`` [s] are used (default: all).

    Returns
    -------
    float
        Angular frequency [rad/s]; nan if y is constant after ``t_start``.

    Raises
    ------
    InvalidArgument
        Fewer than 8 samples after ``t_start``, or a time grid that is not uniform.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    sel = t > t_start
    t, y = t[sel], y[sel] - y[sel].mean()
    if t.size < 8:
        raise InvalidArgument("need at least 8 samples")
    dt = np.diff(t)
    if np.ptp(dt) > 1e-6 * dt.mean():
        raise InvalidArgument("oscillation_frequency needs a uniform time grid")
    if not np.any(y):
        return float("nan")
    n = 16 * 2 ** int(np.ceil(np.log2(t.size)))
    spec = np.abs(np.fft.rfft(y * np.hanning(t.size), n))
    k = int(np.argmax(spec[1:])) + 1
    if 1 <= k < spec.size - 1:
        a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
        k = k + 0.5 * (a - c) / (a - 2 * b + c)
    return float(2 * np.pi * k / (n * dt.mean()))
