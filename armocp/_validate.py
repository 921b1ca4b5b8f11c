"""Argument checks used at every public boundary of armocp (one place for the rules and the wording).

Each check returns the value in its canonical type or raises :class:`~armocp.errors.InvalidArgument`
(or :class:`~armocp.errors.InvalidType`) with a message of the form
``name=value <what is wrong>; allowed: <what is allowed>``.
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Iterable
from typing import Any

from .errors import InvalidArgument, InvalidType

__all__ = ["number", "real", "positive", "integer", "choice", "flag", "instance", "interval_text", "suggestion"]


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def interval_text(low: float, high: float, *, low_open: bool = False, high_open: bool = False,
                  allow_inf: bool = False, unit: str = "") -> str:
    """The allowed range as text, e.g. ``(0, inf)``, ``[0, 90] deg``.

    Parameters
    ----------
    low, high : float
        Bounds of the range (``-inf``/``inf`` for none).
    low_open, high_open : bool
        The bound itself is excluded.
    allow_inf : bool
        ``+inf`` is allowed: the range is closed at ``inf``.
    unit : str
        Unit appended to the text, e.g. ``"deg"``.

    Returns
    -------
    str
    """
    left = "(" if low_open or math.isinf(low) else "["
    if math.isinf(high):
        right = "inf]" if allow_inf else "inf)"
    else:
        right = f"{high:.10g}" + (")" if high_open else "]")
    lo = "-inf" if math.isinf(low) else f"{low:.10g}"          # as the high bound: [-1000000, 1000000]
    return f"{left}{lo}, {right}" + (f" {unit}" if unit else "")


def number(name: str, value: Any) -> float:
    """``value`` as a float if it is a real number (not a bool); nan and +-inf pass (:func:`real` checks ranges).

    Parameters
    ----------
    name : str
        The argument's name as the user wrote it.
    value : object
        What was given.

    Returns
    -------
    float

    Raises
    ------
    InvalidArgument
        ``value`` is not a real number (a bool is not).
    """
    if not _is_real(value):
        raise InvalidArgument(f"{name}={value!r} is not a real number; allowed: a number")
    return float(value)


def real(name: str, value: Any, *, low: float = -math.inf, high: float = math.inf, low_open: bool = False,
         high_open: bool = False, allow_inf: bool = False, unit: str = "") -> float:
    """``value`` as a float, checked to be a real number in the given range.

    Parameters
    ----------
    name : str
        The argument's name as the user wrote it (a keyword, a file key, a CLI option).
    value : object
        What was given.
    low, high : float
        Bounds of the allowed range.
    low_open, high_open : bool
        Exclude the bound itself.
    allow_inf : bool
        Accept ``+inf`` (e.g. "no bound", "rigid base"); otherwise the value must be finite.
    unit : str
        Unit shown in the message, e.g. ``"s"``, ``"deg"``.

    Returns
    -------
    float

    Raises
    ------
    InvalidArgument
        ``value`` is not a real number, not finite (``+inf`` with ``allow_inf`` aside) or out of range.
    """
    allowed = interval_text(low, high, low_open=low_open, high_open=high_open, allow_inf=allow_inf, unit=unit)
    if not _is_real(value):
        raise InvalidArgument(f"{name}={value!r} is not a real number; allowed: {allowed}")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not (allow_inf and v > 0)):
        raise InvalidArgument(f"{name}={value!r} is not finite; allowed: {allowed}")
    if v < low or (low_open and v == low) or v > high or (high_open and v == high):
        raise InvalidArgument(f"{name}={value!r} is out of range; allowed: {allowed}")
    return v


def positive(name: str, value: Any, *, unit: str = "", allow_inf: bool = False) -> float:
    """``value`` as a float > 0 (finite unless ``allow_inf``); see :func:`real`.

    Parameters
    ----------
    name : str
        The argument's name.
    value : object
        What was given.
    unit : str
        Unit shown in the message.
    allow_inf : bool
        Accept ``+inf``.

    Returns
    -------
    float

    Raises
    ------
    InvalidArgument
        ``value`` is not a real number > 0.
    """
    return real(name, value, low=0.0, low_open=True, allow_inf=allow_inf, unit=unit)


def integer(name: str, value: Any, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int (bools are not integers here), checked against the bounds.

    Parameters
    ----------
    name : str
        The argument's name.
    value : object
        What was given.
    low, high : int, optional
        Inclusive bounds.

    Returns
    -------
    int

    Raises
    ------
    InvalidArgument
        ``value`` is not an integer (a bool is not) or out of range.
    """
    lo = "-inf" if low is None else str(low)
    hi = "inf" if high is None else str(high)
    # without bounds (a file's type check, the range coming later from the rule that reads it): no range to show
    allowed = f"an integer in [{lo}, {hi}]" if low is not None or high is not None else "an integer"
    if not isinstance(value, numbers.Integral) or isinstance(value, bool):
        whole = isinstance(value, float) and value.is_integer() and abs(value) < 2**53
        raise InvalidArgument(f"{name}={value!r} is not an integer; allowed: {allowed}"
                              + (f" (write {int(value)}, not {value!r})" if whole else ""))
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        raise InvalidArgument(f"{name}={value!r} is out of range; allowed: {allowed}")
    return v


def choice(name: str, value: Any, allowed: Iterable[str]) -> str:
    """``value`` if it is one of ``allowed``.

    Parameters
    ----------
    name : str
        The argument's name.
    value : object
        What was given.
    allowed : iterable of str
        The accepted values.

    Returns
    -------
    str

    Raises
    ------
    InvalidArgument
        ``value`` is not one of ``allowed``.
    """
    allowed = tuple(allowed)
    if not isinstance(value, str) or value not in allowed:
        raise InvalidArgument(f"{name}={value!r} is not a choice; allowed: {', '.join(map(repr, allowed))}")
    return value


def flag(name: str, value: Any, *, spelling: str = "True, False") -> bool:
    """``value`` if it is a bool.

    Parameters
    ----------
    name : str
        The argument's name.
    value : object
        What was given.
    spelling : str
        How the message writes the two allowed values: Python's by default, ``"true, false"`` for a
        problem file (TOML).

    Returns
    -------
    bool

    Raises
    ------
    InvalidArgument
        ``value`` is not a bool.
    """
    if not isinstance(value, bool):
        raise InvalidArgument(f"{name}={value!r} is not a bool; allowed: {spelling}")
    return value


def instance(name: str, value: Any, cls: type | tuple[type, ...]) -> Any:
    """``value`` if it is an instance of ``cls``, else :class:`~armocp.errors.InvalidType`.

    Parameters
    ----------
    name : str
        The argument's name.
    value : object
        What was given.
    cls : type or tuple of types
        What is expected.

    Returns
    -------
    object
        ``value``.

    Raises
    ------
    InvalidType
        ``value`` is not an instance of ``cls``.
    """
    if not isinstance(value, cls):
        names = " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
        raise InvalidType(f"{name} must be {names}, got {type(value).__name__}")
    return value


def suggestion(key: str, allowed: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the allowed name closest to ``key``, or "" when none is close.

    Parameters
    ----------
    key : str
        The unknown name.
    allowed : iterable of str
        The names that are allowed.

    Returns
    -------
    str
    """
    close = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""
