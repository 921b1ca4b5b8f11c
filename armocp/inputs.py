"""Hub torque inputs: callables of time in N m that an integrator can also evaluate in CasADi.

Every input evaluates in numpy (``torque(t)``) and as a CasADi expression of time
(``torque.expression(t)``), and lists its ``breakpoints``: the times where it or its slope jumps.

For the integrator an input is also *piecewise parametric*: on each stretch between two of its
``piece_times`` it is ``piece_expression(t, c)`` with a parameter vector ``c =
piece_parameters(t0, t1)`` that is constant on the stretch (a polynomial piece's coefficients, a
sinusoid's on/off switch). :func:`armocp.simulate` builds one integrator for the whole run whose
piecewise-constant input is that vector: it stops exactly at every change (and, where the torque
itself jumps, restarts there), so jumps are integrated across exactly instead of being smeared by
the adaptive step, and the expression stays O(1) in the number of pieces.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline, PPoly

from .errors import InvalidArgument, InvalidType

__all__ = ["TorqueInput", "SinusoidalTorque", "PiecewisePolynomialTorque", "PiecewiseQuadraticTorque", "TabulatedTorque",
           "CallableTorque", "ConstantTorque", "cycloidal_torque", "as_torque"]


class TorqueInput:
    """Base class. Subclasses define ``evaluate`` (numpy) and ``expression`` (CasADi)."""

    #: times [s] where the torque or one of its first derivatives jumps (sorted); the integrator restarts there
    breakpoints: NDArray[np.float64] = np.empty(0)

    def __call__(self, t: ArrayLike) -> NDArray[np.float64] | float:
        """Torque [N m] at time(s) t [s]; numpy-vectorised, a float for a scalar t.

        Parameters
        ----------
        t : float or array_like
            Time(s) [s], any shape.

        Returns
        -------
        float or ndarray
            Torque [N m]: a float for a scalar t, else an array of t's shape.
        """
        arr = np.asarray(t, dtype=float)
        out = self.evaluate(np.atleast_1d(arr))
        return float(out[0]) if arr.ndim == 0 else out.reshape(arr.shape)

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """The torque at an array of times (what :meth:`__call__` calls; subclasses define it).

        Parameters
        ----------
        t : ndarray, shape (n,)
            Times [s].

        Returns
        -------
        ndarray, shape (n,)
            Torque [N m].
        """
        raise NotImplementedError

    def expression(self, t: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """The torque as a CasADi expression of time (for integrators and transcriptions).

        Parameters
        ----------
        t : SX or MX
            Time [s], a scalar symbol.

        Returns
        -------
        SX or MX
            Torque [N m].
        """
        raise NotImplementedError

    #: length of the parameter vector of :meth:`piece_expression` (0: the whole expression of time)
    n_piece_parameters: int = 0

    @property
    def piece_times(self) -> NDArray[np.float64]:
        """Times [s] where the piece parameters change (sorted; the breakpoints by default)."""
        return self.breakpoints

    def piece_expression(self, t: ca.SX | ca.MX, c: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """The torque [N m] on one stretch as an expression of time and the stretch's parameters.

        Parameters
        ----------
        t : SX or MX
            Time [s].
        c : SX or MX, shape (n_piece_parameters,)
            The stretch's parameters (see :meth:`piece_parameters`).

        Returns
        -------
        SX or MX
        """
        return self.expression(t)

    def piece_parameters(self, t0: float, t1: float) -> NDArray[np.float64]:
        """The parameters of :meth:`piece_expression` on [t0, t1], a stretch with no piece time inside.

        Parameters
        ----------
        t0, t1 : float
            Ends of the stretch [s].

        Returns
        -------
        ndarray, shape (n_piece_parameters,)
        """
        return np.empty(0)


class SinusoidalTorque(TorqueInput):
    """T(t) = amplitude sin(2 pi t / duration) for 0 <= t < duration, 0 otherwise.

    Parameters
    ----------
    amplitude : float
        Peak torque [N m].
    duration : float
        Length of the manoeuvre [s], > 0.

    Raises
    ------
    InvalidArgument
        ``amplitude`` not finite, or ``duration`` not finite and > 0.
    """

    def __init__(self, amplitude: float, duration: float) -> None:
        if not (math.isfinite(amplitude)):
            raise InvalidArgument(f"amplitude={amplitude!r} must be finite")
        if not (math.isfinite(duration) and duration > 0):
            raise InvalidArgument(f"duration={duration!r} must be finite and > 0 [s]")
        self.amplitude = float(amplitude)
        self.duration = float(duration)
        self.breakpoints = np.array([0.0, self.duration])

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        on = (t >= 0.0) & (t < self.duration)
        return np.where(on, self.amplitude * np.sin(2.0 * np.pi * t / self.duration), 0.0)

    def expression(self, t: ca.SX | ca.MX) -> ca.SX | ca.MX:
        on = ca.logic_and(t >= 0.0, t < self.duration)
        return ca.if_else(on, self.amplitude * ca.sin(2.0 * math.pi / self.duration * t), 0.0)

    n_piece_parameters = 1   # on (1) or off (0)

    def piece_expression(self, t: ca.SX | ca.MX, c: ca.SX | ca.MX) -> ca.SX | ca.MX:
        return c[0] * self.amplitude * ca.sin(2.0 * math.pi / self.duration * t)

    def piece_parameters(self, t0: float, t1: float) -> NDArray[np.float64]:
        mid = 0.5 * (t0 + t1)
        return np.array([1.0 if 0.0 <= mid < self.duration else 0.0])

    def __repr__(self) -> str:
        return f"SinusoidalTorque(amplitude={self.amplitude:.6g} N m, duration={self.duration:g} s)"


def cycloidal_torque(model: object, angle: float, duration: float) -> SinusoidalTorque:
    """The paper's inverse-dynamics positioning torque for the rigid-body inertia.

    theta follows the cycloidal profile theta(t) = angle (t/tau - sin(2 pi t/tau)/(2 pi)), which
    starts and ends at rest; T = J theta'' with J the polar inertia of hub and straight arm
    (``params.rigid_inertia``), so T = J angle (2 pi / tau^2) sin(2 pi t / tau), zero after tau.

    Parameters
    ----------
    model : ArmModel or ArmParameters
        Its ``rigid_inertia`` J [kg m^2] scales the torque.
    angle : float
        Rotation [rad].
    duration : float
        Manoeuvre time tau [s].

    Returns
    -------
    SinusoidalTorque
        Amplitude J angle 2 pi / tau^2 [N m], on [0, tau).

    Raises
    ------
    InvalidType
        ``model`` is neither an ArmModel nor ArmParameters.
    InvalidArgument
        ``angle`` not finite, or ``duration`` not finite and > 0.
    """
    params = getattr(model, "params", model)
    inertia = getattr(params, "rigid_inertia", None)
    if inertia is None:
        raise InvalidType(f"model must be an ArmModel or ArmParameters, got {type(model).__name__}")
    if not math.isfinite(angle):
        raise InvalidArgument(f"angle={angle!r} must be finite [rad]")
    if not (math.isfinite(duration) and duration > 0):
        raise InvalidArgument(f"duration={duration!r} must be finite and > 0 [s]")
    return SinusoidalTorque(inertia * angle * 2.0 * math.pi / duration**2, duration)


class PiecewisePolynomialTorque(TorqueInput):
    """A scipy ``PPoly`` on [x_0, x_n), ``fill`` outside; breakpoints at every knot by default.

    The CasADi expression is a nested ``if_else`` over the pieces (Horner form on each).

    Parameters
    ----------
    ppoly : scipy.interpolate.PPoly
        The torque [N m] as a piecewise polynomial of time [s] (its knots ``x``, coefficients ``c``).
    fill : float
        Torque [N m] outside [x_0, x_n).
    breakpoints : array, optional
        Times [s] where the torque or its slope jumps (default: every knot).
    """

    def __init__(self, ppoly: PPoly, *, fill: float = 0.0, breakpoints: ArrayLike | None = None) -> None:
        self._pp = PPoly(ppoly.c, ppoly.x, extrapolate=False)
        self.fill = float(fill)
        self.breakpoints = np.asarray(ppoly.x if breakpoints is None else breakpoints, dtype=float).copy()

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        x = self._pp.x
        inside = (t >= x[0]) & (t < x[-1])          # [x_0, x_n): the torque ends at x_n
        return np.where(inside, self._pp(np.where(inside, t, x[0])), self.fill)

    @property
    def piece_times(self) -> NDArray[np.float64]:
        """Every knot of the table (the parameters change at each; ``breakpoints`` may list fewer)."""
        return np.union1d(self._pp.x, self.breakpoints)

    @property
    def n_piece_parameters(self) -> int:   # type: ignore[override]
        return 1 + self._pp.c.shape[0]     # the piece's start, then its coefficients (highest power first)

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
        x, c = self._pp.x, self._pp.c
        mid = 0.5 * (t0 + t1)
        out = np.zeros(self.n_piece_parameters)
        if not x[0] <= mid < x[-1]:                       # outside the table: the fill value
            out[-1] = self.fill
            return out
        k = int(np.searchsorted(x, mid, side="right")) - 1
        out[0], out[1:] = x[k], c[:, k]
        return out

    def expression(self, t: ca.SX | ca.MX) -> ca.SX | ca.MX:
        x, c = self._pp.x, self._pp.c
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
        super().__init__(PPoly(c, knots))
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
        t = np.asarray(t, dtype=float)
        inside = (t >= self.knots[0]) & (t < self.knots[-1])
        return np.where(inside, self._pp.derivative()(np.where(inside, t, self.knots[0])), 0.0)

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
            raise InvalidArgument(f"t and torque must be 1-D of equal length >= 2; got shapes {t.shape}, {y.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
            raise InvalidArgument("t and torque must be finite")
        if np.any(np.diff(t) <= 0):
            raise InvalidArgument("t must be strictly increasing")
        if kind == "linear":
            pp = PPoly(np.vstack([np.diff(y) / np.diff(t), y[:-1]]), t)
        elif kind == "cubic":
            if t.size < 4:
                raise InvalidArgument("kind='cubic' needs at least 4 points")
            spline = CubicSpline(t, y)
            pp = PPoly(spline.c, spline.x)
        else:
            raise InvalidArgument(f"kind={kind!r}: allowed 'linear' or 'cubic'")
        # the linear interpolant has a slope jump at every knot; the cubic spline is C2 inside
        super().__init__(pp, fill=fill, breakpoints=t if kind == "linear" else t[[0, -1]])
        self.kind = kind
        self.t_table, self.torque_table = t.copy(), y.copy()

    def __repr__(self) -> str:
        t = self.t_table
        return f"TabulatedTorque({t.size} points, kind={self.kind!r}, t in [{t[0]:g}, {t[-1]:g}) s)"


class _PyCallback(ca.Callback):
    def __init__(self, fn: Callable[[float], float]) -> None:
        ca.Callback.__init__(self)
        self._fn = fn
        #: why the last evaluation failed, in words ("" when it did not): read by simulate for its error
        self.failure = ""
        self.construct("user_torque", {"enable_fd": False})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def eval(self, arg: list) -> list:
        t = float(arg[0])
        try:
            value = float(self._fn(t))
        except Exception as exc:
            self.failure = f"the torque function raised {type(exc).__name__}: {exc} at t = {t:.6g} s"
            raise
        if not math.isfinite(value):
            self.failure = f"the torque function returned {value!r} at t = {t:.6g} s"
            raise InvalidArgument(self.failure)
        return [value]


class CallableTorque(TorqueInput):
    """Any Python function T(t) -> N m. Slower than the built-in inputs (called back from CasADi).

    Parameters
    ----------
    fn : callable
        Scalar function of time [s] returning torque [N m].
    breakpoints : array, optional
        Times [s] where fn or its derivatives jump, so the integrator restarts there.

    Raises
    ------
    InvalidType
        ``fn`` is not callable.
    """

    def __init__(self, fn: Callable[[float], float], *, breakpoints: ArrayLike = ()) -> None:
        if not callable(fn):
            raise InvalidType(f"fn must be callable, got {type(fn).__name__}")
        self.fn = fn
        self.breakpoints = np.sort(np.asarray(breakpoints, dtype=float).ravel())
        self._callback = _PyCallback(fn)

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.array([float(self.fn(float(ti))) for ti in t])

    def expression(self, t: ca.SX | ca.MX) -> ca.MX:
        """The torque as a CasADi callback of time (MX only).

        Parameters
        ----------
        t : MX
            Time [s].

        Returns
        -------
        MX
            Torque [N m], evaluated by calling ``fn`` back from CasADi.

        Raises
        ------
        InvalidType
            ``t`` is not an MX symbol (a Python callback has no SX expression).
        """
        if not isinstance(t, ca.MX):
            raise InvalidType("CallableTorque is a CasADi callback: call expression() with an MX time symbol")
        return self._callback(t)

    def __repr__(self) -> str:
        return f"CallableTorque({getattr(self.fn, '__name__', self.fn)!r})"


class ConstantTorque(TorqueInput):
    """T(t) = value for all t [N m].

    Parameters
    ----------
    value : float
        The torque [N m], finite.

    Raises
    ------
    InvalidArgument
        ``value`` is not finite.
    """

    def __init__(self, value: float) -> None:
        if not math.isfinite(value):
            raise InvalidArgument(f"value={value!r} must be finite")
        self.value = float(value)

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.full(t.shape, self.value)

    def expression(self, t: ca.SX | ca.MX) -> ca.SX | ca.MX:
        return self.value + 0 * t

    def __repr__(self) -> str:
        return f"ConstantTorque({self.value:g} N m)"


def as_torque(torque: object) -> TorqueInput:
    """Accept a TorqueInput, a number (constant torque), or a Python callable of t.

    Parameters
    ----------
    torque : TorqueInput, float or callable
        A torque input; a number [N m] (a :class:`ConstantTorque`); or a function of time [s]
        returning N m (a :class:`CallableTorque`).

    Returns
    -------
    TorqueInput

    Raises
    ------
    InvalidArgument
        A number that is not finite.
    InvalidType
        Anything else (a bool, a string, ...).
    """
    if isinstance(torque, TorqueInput):
        return torque
    if isinstance(torque, (int, float)) and not isinstance(torque, bool):
        value = float(torque)
        if not math.isfinite(value):
            raise InvalidArgument(f"torque={torque!r} must be finite")
        return ConstantTorque(value)
    if callable(torque):
        return CallableTorque(torque)
    raise InvalidType(f"torque must be a TorqueInput, a number or a callable of t; got {type(torque).__name__}")
