"""The table of task ``identify``: a recording, the parameters to fit and the manoeuvre to re-design
(:mod:`armocp.tasks.identify` runs it; the fit is :func:`armocp.identification.identify`).

The ``[identify]`` table:

``recording`` (required): the recording's file, CSV or NPZ (:mod:`armocp.identification.recording`), relative to
the problem file; ``parameters`` (list from :data:`armocp.identification.IDENTIFIABLE`, default
["rigidity", "tip_mass"]); ``noise_std`` (table output -> noise standard deviation in the output's unit; an output
not named is estimated from the residuals); ``initial`` (table parameter -> starting value, default the model's);
``max_time`` [s] (wall-clock limit of the fit, default none); ``rtol`` (of the fit's simulations, default 1e-8).
The ``[ocp]`` table (optional, keys of task rest_to_rest; default 22.5 deg in 5 s) is written into the
identified problem file, which re-designs that manoeuvre on the identified arm (``armocp run identified.toml``).
The ``[parameters]`` and ``[model]`` tables are the fit model: its modes, the values it does not fit and where
the fit starts.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .. import _validate
from .check import _suggest

__all__ = ["IDENTIFY_KEYS", "parse_identify"]

#: the keys of ``[identify]`` and their types
IDENTIFY_KEYS: dict[str, type] = {"recording": str, "parameters": list, "noise_std": dict, "initial": dict,
                                  "max_time": float, "rtol": float}
_OUTPUTS = ("hub_angle", "hub_speed", "tip_deflection", "root_moment", "base_X", "base_Y")
_NAMES = ("rigidity", "mass_per_length", "tip_mass", "tip_inertia", "damping_ratio", "base_stiffness",
          "base_stiffness_x", "base_stiffness_y")


def parse_identify(table: dict[str, Any], source: str, check: Any, ocp: dict[str, Any]) -> dict[str, Any]:
    """The validated options of ``[identify]`` (see the module docstring).

    Parameters
    ----------
    table : dict
        The ``[identify]`` table as read.
    source : str
        The problem file (the recording's path is relative to it).
    check : _Checker
        Turns the validators' errors into ProblemErrors naming the file and key.
    ocp : dict
        The raw ``[ocp]`` table (written into the identified problem file, checked when that is run).

    Returns
    -------
    dict
        ``recording`` (str, a path), ``parameters`` (tuple of str), ``noise_std``, ``initial`` (dicts), ``max_time``,
        ``rtol``, ``ocp``.
    """
    if "recording" not in table:
        raise check.fail("identify.recording", "required: the recording's file (CSV or NPZ), relative to the problem "
                                               "file")
    path = Path(table["recording"])
    if not path.is_absolute():
        base = Path(source).parent if Path(source).is_file() else Path.cwd()
        path = base / path
    if path.suffix.lower() not in (".csv", ".npz"):
        raise check.fail("identify.recording", f"{table['recording']!r} has suffix {path.suffix!r}; allowed: .csv, .npz")
    if not path.is_file():
        raise check.fail("identify.recording", f"{str(path)!r} is not a file")
    names = table.get("parameters", ["rigidity", "tip_mass"])
    if not names:
        raise check.fail("identify.parameters", "is empty; allowed: a list from " + ", ".join(_NAMES))
    for i, name in enumerate(names):
        if name not in _NAMES:
            raise check.fail(f"identify.parameters[{i}]", f"{name!r} is not a parameter{_suggest(str(name), list(_NAMES))}"
                                                         f"; allowed: {', '.join(_NAMES)}")
    noise = {}
    for key, value in table.get("noise_std", {}).items():
        if key not in _OUTPUTS:
            raise check.fail(f"identify.noise_std.{key}", f"unknown output{_suggest(key, list(_OUTPUTS))}; allowed: "
                                                         f"{', '.join(_OUTPUTS)}")
        noise[key] = check(_validate.positive, f"identify.noise_std.{key}", value)
    initial = {}
    for key, value in table.get("initial", {}).items():
        if key not in names:
            raise check.fail(f"identify.initial.{key}", f"not fitted; allowed: {', '.join(names)}")
        initial[key] = check(_validate.real, f"identify.initial.{key}", value)
    max_time = check(_validate.positive, "identify.max_time", table.get("max_time", math.inf), unit="s",
                     allow_inf=True)
    rtol = check(_validate.real, "identify.rtol", table.get("rtol", 1e-8), low=0.0, low_open=True, high=1e-3)
    return dict(recording=str(path), parameters=tuple(names), noise_std=noise, initial=initial, max_time=max_time,
                rtol=rtol, ocp=dict(ocp) if ocp else {"angle_deg": 22.5, "duration": 5.0})
