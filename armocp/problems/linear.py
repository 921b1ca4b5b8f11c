"""The tables of tasks ``campbell`` and ``floquet``: the speeds and the hub."""

from __future__ import annotations

import typing
from typing import Any

from .. import _validate
from ..linear.frame import Hub

__all__ = ["HUBS"]

HUBS: tuple[str, ...] = typing.get_args(Hub)


def _campbell(c: dict[str, Any], check: Any) -> dict[str, Any]:
    if "speed_max" not in c:
        raise check.fail("campbell.speed_max", "required: largest hub speed [rad/s]")
    return dict(speed_max=check(_validate.real, "campbell.speed_max", c["speed_max"], low=0.0, low_open=True, high=1e4,
                                unit="rad/s"),
                n_speeds=check(_validate.integer, "campbell.n_speeds", c.get("n_speeds", 101), low=2, high=10000),
                hub=check(_validate.choice, "campbell.hub", c.get("hub", "prescribed"), HUBS))


def _floquet(f: dict[str, Any], check: Any) -> dict[str, Any]:
    speeds = f.get("speeds")
    if not speeds or len(speeds) > 1000:
        raise check.fail("floquet.speeds", f"{speeds!r:.60} must be a list of 1 to 1000 hub speeds > 0 [rad/s] (required)")
    speeds = [check(_validate.real, f"floquet.speeds[{i}]", v, low=0.0, low_open=True, high=1e4, unit="rad/s")
              for i, v in enumerate(speeds)]
    return dict(speeds=speeds, hub=check(_validate.choice, "floquet.hub", f.get("hub", "prescribed"), HUBS),
                continuation=check(_validate.flag, "floquet.continuation", f.get("continuation", True), spelling="true, false"))
