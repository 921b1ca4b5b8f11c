"""Piecewise-polynomial torques: any scipy PPoly, the OCP's C1 quadratic, a table interpolated.

The pieces are evaluated here, in numpy, with the arithmetic of scipy's ``PPoly`` (the same values, bit
for bit: tests/test_inputs.py), so that a job that only replays an optimal torque does not import
``scipy.interpolate`` (and ``scipy.optimize`` with it); a cubic table's spline is still scipy's.
"""

from __future__ import annotations

import functools
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from ..errors import InvalidArgument
from .base import TorqueInput

__all__ = ["PiecewisePolynomialTorque", "PiecewiseQuadraticTorque", "TabulatedTorque"]


class _Pieces:
    """Coefficients ``c`` (shape (k, m), highest power first) on the knots ``x`` (shape (m + 1,)), as a PPoly holds them."""

    def __init__(self, c: NDArray[np.float64], x: NDArray[np.float64]) -> None:
        self.c, self.x = c, x


def _ppoly_values(c: NDArray[np.float64], x: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """The piecewise polynomial at times t in [x_0, x_m], as scipy's ``PPoly.__call__`` computes it.

    The piece k with x_k <= t < x_(k+1) (the last one at t = x_m), then sum_j c[k-1-j] s^j with s = t - x_k,
    the powers built by repeated products, added from the lowest: scipy's ``evaluate_poly1``, operation for operation.
    """
    k = np.clip(np.searchsorted(x, t, side="right") - 1, 0, x.size - 2)
    s = t - x[k]
    out = np.zeros(t.shape)
    z = np.ones(t.shape)
    order = c.shape[0]
    for j in range(order):
        out = out + c[order - 1 - j, k] * z
        if j < order - 1:
            z = z * s
    return out


def _derivative(c: NDArray[np.float64]) -> NDArray[np.float64]:
    """The coefficients of the derivative, as scipy's ``PPoly.derivative`` computes them."""
    if c.shape[0] == 1:
        return np.zeros((1, c.shape[1]))
    return c[:-1] * np.arange(c.shape[0] - 1, 0, -1, dtype=float)[:, None]


class PiecewisePolynomialTorque(TorqueInput):
    """A scipy ``PPoly`` on [x_0, x_n), ``fill`` outside; breakpoints at every knot by default.

    The CasADi expression is a nested ``if_else`` over the pieces (Horner form on each).

    Parameters
    ----------
    ppoly : scipy.interpolate.PPoly
        The torque [N m] as a piecewise polynomial of time [s] (its knots ``x``, increasing, and
        coefficients ``c``, shape (k, m), highest power first).
    fill : float
        Torque [N m] outside [x_0, x_n).
    breakpoints : array, optional
        Times [s] where the torque or its slope jumps (default: every knot).

    Raises
    ------
    InvalidArgument
        Knots not increasing or coefficients of another shape (a torque is one polynomial per piece).
    """

    def __init__(self, ppoly: Any, *, fill: float = 0.0, breakpoints: ArrayLike | None = None) -> None:
        c, x = np.array(ppoly.c, dtype=float), np.array(ppoly.x, dtype=float)
        if x.ndim != 1 or x.size < 2:
            raise InvalidArgument(f"ppoly.x of shape {x.shape}; allowed: at least 2 knots [s] in one dimension")
        if np.any(np.diff(x) < 0) or not np.all(np.isfinite(x)):
            raise InvalidArgument("ppoly.x is not increasing; allowed: finite knots [s] in increasing order")
        if c.ndim != 2 or c.shape[0] < 1 or c.shape[1] != x.size - 1:
            raise InvalidArgument(f"ppoly.c of shape {c.shape}; allowed: (k, {x.size - 1}), one polynomial per piece")
        self._x, self._c = x, c
        self.fill = float(fill)
        self.breakpoints = np.asarray(x if breakpoints is None else breakpoints, dtype=float).copy()

    @functools.cached_property
    def _pp(self) -> Any:
        """The pieces as a scipy ``PPoly`` (``extrapolate=False``), for scipy's operations on them (a derivative)."""
        from scipy.interpolate import PPoly

        return PPoly(self._c, self._x, extrapolate=False)

    def _values(self, c: NDArray[np.float64], t: NDArray[np.float64], fill: float) -> NDArray[np.float64]:
        x = self._x
        inside = (t >= x[0]) & (t < x[-1])          # [x_0, x_n): the torque ends at x_n
        return np.where(inside, _ppoly_values(c, x, np.where(inside, t, x[0])), fill)

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._values(self._c, t, self.fill)

    @property
    def piece_times(self) -> NDArray[np.float64]:
        """Every knot of the table (the parameters change at each; ``breakpoints`` may list fewer)."""
        return np.union1d(self._x, self.breakpoints)

    @property
    def n_piece_parameters(self) -> int:   # type: ignore[override]
        return 1 + self._c.shape[0]        # the piece's start, then its coefficients (highest power first)

    def piece_expression(self, t: ca.SX | ca.MX, c: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """Horner form of the piece that starts at c[0] with coefficients c[1:] (highest power first).

        Parameters
        ----------
        t : SX or MX
            Time [s].
        c : SX or MX, shape (n_piece_parameters,)
            The piece's start [s], then its coefficients (highest power first).

        Returns
        -------
        SX or MX
            Torque [N m].
        """
        s = t - c[0]
        piece = c[1] + 0 * t
        for j in range(2, self.n_piece_parameters):
            piece = piece * s + c[j]
        return piece

    def piece_parameters(self, t0: float, t1: float) -> NDArray[np.float64]:
        x, c = self._x, self._c
        mid = 0.5 * (t0 + t1)
        out = np.zeros(self.n_piece_parameters)
        if not x[0] <= mid < x[-1]:                       # outside the table: the fill value
            out[-1] = self.fill
            return out
        k = int(np.searchsorted(x, mid, side="right")) - 1
        out[0], out[1:] = x[k], c[:, k]
        return out

    def expression(self, t: ca.SX | ca.MX) -> ca.SX | ca.MX:
        x, c = self._x, self._c
        out = self.fill
        for k in range(c.shape[1] - 1, -1, -1):         # nested if_else, last piece innermost
            s = t - x[k]
            piece = c[0, k]
            for j in range(1, c.shape[0]):
                piece = piece * s + c[j, k]
            out = ca.if_else(ca.logic_and(t >= x[k], t < x[k + 1]), piece, out)
        return out


class PiecewiseQuadraticTorque(PiecewisePolynomialTorque):
    """C1 piecewise-quadratic torque on [t_0, t_n], zero outside: the exact torque an OCP optimised.

    Built from knot times, the torque and its rate at the first knot, and the constant second
    derivative (jerk) on each interval; ``simulate`` restarts at every knot.

    Parameters
    ----------
    knots : array, shape (n + 1,)
        Knot times [s], strictly increasing.
    T0 : float
        Torque at the first knot [N m].
    dT0 : float
        Torque rate at the first knot [N m/s].
    jerk : array, shape (n,)
        Second derivative of the torque on each interval [N m/s^2].

    Raises
    ------
    InvalidArgument
        ``knots`` not increasing, or not one entry longer than ``jerk``.
    """

    def __init__(self, knots: ArrayLike, T0: float, dT0: float, jerk: ArrayLike) -> None:
        knots = np.asarray(knots, dtype=float)
        jerk = np.asarray(jerk, dtype=float)
        if knots.ndim != 1 or knots.size != jerk.size + 1 or np.any(np.diff(knots) <= 0):
            raise InvalidArgument("knots must be increasing with one more entry than jerk")
        h = np.diff(knots)
        c = np.zeros((3, jerk.size))
        T, dT = float(T0), float(dT0)
        for k in range(jerk.size):
            c[:, k] = (0.5 * jerk[k], dT, T)
            T, dT = T + dT * h[k] + 0.5 * jerk[k] * h[k] ** 2, dT + jerk[k] * h[k]
        super().__init__(_Pieces(c, knots))
        self.knots, self.jerk = knots, jerk
        self.end_torque, self.end_rate = T, dT

    def rate(self, t: ArrayLike) -> NDArray[np.float64]:
        """T' [N m/s] at t.

        Parameters
        ----------
        t : array_like
            Time(s) [s].

        Returns
        -------
        ndarray
            Torque rate [N m/s], of t's shape; 0 outside the knots.
        """
        return self._values(_derivative(self._c), np.asarray(t, dtype=float), 0.0)

    def __repr__(self) -> str:
        return f"PiecewiseQuadraticTorque({self.jerk.size} pieces on [{self.knots[0]:g}, {self.knots[-1]:g}] s)"


class TabulatedTorque(PiecewisePolynomialTorque):
    """Torque interpolated from a table, ``fill`` outside the table's time range.

    Parameters
    ----------
    t : array, shape (n,)
        Strictly increasing times [s], n >= 2.
    torque : array, shape (n,)
        Torque [N m] at those times.
    kind : {"linear", "cubic"}
        Piecewise-linear or not-a-knot cubic spline interpolation.
    fill : float
        Torque outside [t[0], t[-1]) (default 0).

    Raises
    ------
    InvalidArgument
        Shapes that do not match, fewer than 2 points (4 for ``"cubic"``), values not finite, times
        not strictly increasing, or an unknown ``kind``.
    """

    def __init__(self, t: ArrayLike, torque: ArrayLike, *, kind: Literal["linear", "cubic"] = "linear",
                 fill: float = 0.0) -> None:
        t = np.asarray(t, dtype=float)
        y = np.asarray(torque, dtype=float)
        if t.ndim != 1 or t.shape != y.shape or t.size < 2:
            raise InvalidArgument(f"t and torque of shapes {t.shape}, {y.shape}; allowed: 1-D of equal length >= 2")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
            raise InvalidArgument("t and torque are not all finite; allowed: finite times [s] and torques [N m]")
        if np.any(np.diff(t) <= 0):
            raise InvalidArgument("t is not strictly increasing; allowed: strictly increasing times [s]")
        kind = _validate.choice("kind", kind, ("linear", "cubic"))
        if kind == "linear":
            pp = _Pieces(np.vstack([np.diff(y) / np.diff(t), y[:-1]]), t)
        elif kind == "cubic":
            if t.size < 4:
                raise InvalidArgument(f"kind='cubic' with {t.size} points; allowed: at least 4 points (or kind='linear')")
            from scipy.interpolate import CubicSpline

            pp = CubicSpline(t, y)
        # the linear interpolant has a slope jump at every knot; the cubic spline is C2 inside
        super().__init__(pp, fill=fill, breakpoints=t if kind == "linear" else t[[0, -1]])
        self.kind = kind
        self.t_table, self.torque_table = t.copy(), y.copy()

    def __repr__(self) -> str:
        t = self.t_table
        return f"TabulatedTorque({t.size} points, kind={self.kind!r}, t in [{t[0]:g}, {t[-1]:g}) s)"
