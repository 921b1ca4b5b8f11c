"""The table ``[constraints]`` of task ``rest_to_rest``: bounds on what the arm does along the manoeuvre.

    [constraints]
    tip_deflection = 0.01            # |tip| <= 10 mm
    hub_speed = [-0.05, 0.12]        # -0.05 <= theta' <= 0.12 rad/s
    root_moment = 150.0              # |M_root| <= 150 N m

A key is an output of :data:`armocp.ocp.constraints.OUTPUTS` (SI: m, rad/s, rad/s^2, N m) or ``torque`` [N m],
``torque_rate`` [N m/s]; a value is a bound b > 0 (|y| <= b) or a pair [lower, upper] (``-inf`` / ``inf``: no
bound on that side). ``base_displacement`` takes an upper bound only; ``torque`` and ``torque_rate`` take a
symmetric bound and are the same as ``[ocp] torque_bound`` and ``rate_bound`` (give one or the other, not both).
The rules are :class:`~armocp.ocp.constraints.PathConstraint`'s; their errors come back naming the key.
"""

from __future__ import annotations

import math
from typing import Any

from .. import _validate
from ..model import ArmModel
from .schema import CONSTRAINT_KEYS

__all__: list[str] = []

#: the [ocp] key each torque constraint is the same as
TORQUE_KEYS = {"torque": "torque_bound", "torque_rate": "rate_bound"}


def _constraints(table: dict[str, Any], ocp: dict[str, Any], model: ArmModel, check: Any
                 ) -> tuple[dict[str, tuple[float, float]], dict[str, float]]:
    """[constraints]: (output name -> (lower, upper), {"torque_bound": b, "rate_bound": b} for the torque's own).

    The unknown keys and the value types were checked against the schema; here each bound is checked
    (a number > 0, or a pair of numbers, none nan) and built into a PathConstraint, whose error names the key.
    """
    from ..ocp.constraints import BASE_OUTPUTS, OUTPUTS, PathConstraint

    bounds: dict[str, tuple[float, float]] = {}
    torque: dict[str, float] = {}
    for key, value in table.items():
        name = f"constraints.{key}"
        unit = OUTPUTS.get(key) or {"torque": "N m", "torque_rate": "N m/s"}[key]
        pair = ("a bound b > 0 (|y| <= b)" if key != "base_displacement" else "an upper bound b > 0") + \
            f" [{unit}], or a pair [lower, upper] (-inf / inf: none)"
        if isinstance(value, list):
            if len(value) != 2:
                raise check.fail(name, f"{value!r} has {len(value)} entries; allowed: {pair}")
            lo, hi = (check(_validate.number, f"{name}[{i}]", v) for i, v in enumerate(value))
            for i, v in enumerate((lo, hi)):
                if math.isnan(v):
                    raise check.fail(name, f"{name}[{i}]=nan is not a number; allowed: {pair}")
        else:
            b = check(_validate.real, name, value, low=0.0, low_open=True, unit=unit)
            lo, hi = (-math.inf if key == "base_displacement" else -b), b
        if key in TORQUE_KEYS:
            attr = TORQUE_KEYS[key]
            if attr in ocp:
                raise check.fail(name, f"give ocp.{attr} or constraints.{key}, not both (they are the same bound)")
            if lo != -hi or not hi > 0:
                raise check.fail(name, f"{value!r}; allowed: a symmetric bound b > 0 (|{key}| <= b [{unit}], as "
                                       f"ocp.{attr})")
            torque[attr] = hi
            continue
        if key in BASE_OUTPUTS and model.rigid_base:
            raise check.fail(name, "bounds the base, but the base is rigid (S1 = S2 = inf in [parameters]); allowed "
                                   "on a rigid base: " + ", ".join(k for k in CONSTRAINT_KEYS if k not in BASE_OUTPUTS))
        check.build(lambda k=key, a=lo, b=hi: PathConstraint(k, a, b), {}, name)
        bounds[key] = (lo, hi)
    return bounds, torque
