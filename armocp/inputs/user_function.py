"""A Python function of time as a torque (called back from CasADi), and the coercion of user input."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidArgument, InvalidType
from .analytic import ConstantTorque
from .base import TorqueInput

__all__ = ["CallableTorque", "as_torque"]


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
        """The function at each time, one call per time.

        Parameters
        ----------
        t : ndarray, shape (n,)
            Times [s].

        Returns
        -------
        ndarray, shape (n,)
            Torque [N m] (what the function returned, as floats).

        Raises
        ------
        InvalidArgument
            The function raised, or returned something that is not one number: the message says what
            and at which time.
        """
        out = np.empty(len(t))
        for i, ti in enumerate(t):
            try:
                out[i] = float(self.fn(float(ti)))
            except Exception as exc:         # the user's function: say which, where, and what it raised
                raise InvalidArgument(f"the torque function raised {type(exc).__name__}: {exc} at t = {float(ti):.6g} s; "
                                      "allowed: a function of t [s] that returns one number [N m]") from exc
        return out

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
    if isinstance(torque, numbers.Real) and not isinstance(torque, (bool, np.bool_)):
        value = float(torque)
        if not math.isfinite(value):
            raise InvalidArgument(f"torque={torque!r} must be finite")
        return ConstantTorque(value)
    if callable(torque):
        return CallableTorque(torque)
    raise InvalidType(f"torque must be a TorqueInput, a number or a callable of t; got {type(torque).__name__}")
