"""How a problem document is checked: the type of each key, and a checker that turns the validators' errors
into :class:`~armocp.errors.ProblemError` naming the file, the key, the value and what is allowed."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from .. import _validate
from ..errors import InvalidArgument, InvalidType, ProblemError

__all__: list[str] = []

T = TypeVar("T")

_suggest = _validate.suggestion

class Bound:
    """The schema's type of a ``[constraints]`` value: a number, or a list [lower, upper] (the table's reader
    checks the rest)."""


class State:
    """The schema's type of a state in ``[ocp]`` (``initial_state``, ``final_state``): a table of state name ->
    value, or a list of every state's value (the table's reader checks the rest)."""


def _bound_type(name: str, v: Any) -> Any:
    return v if isinstance(v, list) else _validate.number(name, v)


def _state_type(name: str, v: Any) -> Any:
    if not isinstance(v, (dict, list)):
        raise InvalidType(f"{name}={v!r:.60} must be a table of state name -> value (e.g. {{theta = 0.1, q1 = 0.001}}) "
                          "or a list of every state's value")
    return v


_TYPE_CHECKS: dict[type, Callable[[str, Any], Any]] = {
    float: _validate.number,
    int: _validate.integer,
    bool: lambda name, v: _validate.flag(name, v, spelling="true, false"),          # TOML's spelling
    str: lambda name, v: _validate.instance(f"{name}={v!r}", v, str),
    list: lambda name, v: _validate.instance(f"{name}={v!r:.60}", v, list),
    dict: lambda name, v: _validate.instance(f"{name}={v!r:.60}", v, dict),
    Bound: _bound_type,
    State: _state_type,
}


class _Checker:
    """Runs checks for one problem document and turns their errors into ProblemErrors naming the file and key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, msg: str) -> ProblemError:
        return ProblemError(f"{self.source}: {key}: {msg}")

    def __call__(self, check: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """``check(*args, **kwargs)`` (an :mod:`armocp._validate` function whose first argument is the key)."""
        try:
            return check(*args, **kwargs)
        except (InvalidArgument, InvalidType) as err:
            raise ProblemError(f"{self.source}: {err}") from None

    def build(self, make: Callable[[], T], keys: Mapping[str, str], default: str) -> T:
        """``make()``, an object that validates its own arguments; its error names an argument, mapped to a key."""
        try:
            return make()
        except ProblemError:
            raise
        except (InvalidArgument, InvalidType) as err:
            match = re.match(r"\w+", str(err))
            key = keys.get(match.group(0), default) if match else default
            raise self.fail(key, str(err)) from None


def _angle(table: dict[str, Any], name: str, check: Any) -> tuple[float, str]:
    """(angle [rad], the key it came from) of ``angle`` [rad] or ``angle_deg`` (default 22.5, checked in degrees)."""
    if "angle" in table and "angle_deg" in table:
        raise check.fail(f"{name}.angle_deg", "give angle [rad] or angle_deg, not both")
    if "angle" in table:
        return check(_validate.real, f"{name}.angle", table["angle"], unit="rad"), f"{name}.angle"
    return math.radians(check(_validate.real, f"{name}.angle_deg", table.get("angle_deg", 22.5), unit="deg")), \
        f"{name}.angle_deg"
