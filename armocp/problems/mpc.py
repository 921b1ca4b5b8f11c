"""The table of task ``mpc`` (the optimal torque as feedforward, a predictive controller around it, run on a true
plant beside the feedforward alone; :mod:`armocp.tasks.mpc` runs it).

The ``[mpc]`` table (every key optional):

the loop and the plant as in ``[closed_loop]`` (:mod:`armocp.problems.closed_loop`, which reads them):
``sample_time`` [s], ``sensors``, ``noise_std``, ``torque_bound`` [N m] (the saturation, also the plan's bound on
|T|), ``noise``, ``seed``, ``delay``, ``window`` and the ``[mpc.plant]`` table (``modes``, ``rigidity_factor``,
``base_stiffness_factor``, ``tip_mass``, ``tip_inertia``, ``damping_ratio``);
the predictive controller (:func:`armocp.closed_loop.design_mpc`'s keywords): ``blocks`` (list of sample counts,
each move's hold; the horizon is their sum), ``tip_bound`` [m], ``hub_speed_bound`` [rad/s],
``torque_rate_bound`` [N m/s], the weights ``tip_error`` [m], ``angle_error`` [rad], ``tip_rate_error`` [m/s],
``torque_weight`` [N m], ``moving_tip_error`` [m], ``moving_angle_error`` [rad], ``torque_rate_weight``
[N m/s], the filter's ``torque_noise`` [N m], ``state_noise``, ``disturbance_noise`` [N m], ``bias_noise``
[N m], ``design_damping`` (the filter's model's modal damping), ``t_end`` [s] (where the moving weights give way to
the rest weights; default the manoeuvre's end), ``fade_start`` [s] and ``fade_duration`` [s] (the feedback faded
to zero from that time over that span; default no fade) and ``solver`` (a key of :data:`armocp.closed_loop.QP_SOLVERS`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from .. import _validate
from ..model import ArmModel
from .closed_loop import parse_closed_loop

__all__ = ["MPC_KEYS", "parse_mpc"]

#: the keys [mpc] shares with [closed_loop] (read by parse_closed_loop)
_LOOP_KEYS: dict[str, type] = {"sample_time": float, "sensors": list, "noise_std": dict, "torque_bound": float,
                               "noise": bool, "seed": int, "delay": float, "window": float, "plant": dict}
#: the predictive controller's keys: name -> (type, unit, low, low_open); the values go to design_mpc
_CONTROLLER_KEYS: dict[str, tuple[type, str, float, bool]] = {
    "tip_bound": (float, "m", 0.0, True), "hub_speed_bound": (float, "rad/s", 0.0, True),
    "torque_rate_bound": (float, "N m/s", 0.0, True), "tip_error": (float, "m", 0.0, True),
    "angle_error": (float, "rad", 0.0, True), "tip_rate_error": (float, "m/s", 0.0, True),
    "torque_weight": (float, "N m", 0.0, True), "moving_tip_error": (float, "m", 0.0, True),
    "moving_angle_error": (float, "rad", 0.0, True), "torque_rate_weight": (float, "N m/s", 0.0, True),
    "torque_noise": (float, "N m", 0.0, False), "state_noise": (float, "", 0.0, False),
    "disturbance_noise": (float, "N m", 0.0, False), "bias_noise": (float, "N m", 0.0, False),
    "design_damping": (float, "", 0.0, False), "t_end": (float, "s", 0.0, False),
    "fade_start": (float, "s", 0.0, False), "fade_duration": (float, "s", 0.0, True)}
#: the keys of ``[mpc]`` and their types
MPC_KEYS: dict[str, type] = {**_LOOP_KEYS, "blocks": list, "solver": str,
                             **{k: v[0] for k, v in _CONTROLLER_KEYS.items()}}


def parse_mpc(table: dict[str, Any], model: ArmModel, check: Any, fail: Callable[[str, str], Exception],
              duration: float = math.inf) -> dict[str, Any]:
    """The validated options of ``[mpc]`` (see the module docstring).

    Parameters
    ----------
    table : dict
        The ``[mpc]`` table of the problem file.
    model : ArmModel
        The design model (its modes and parameters are the plant's defaults).
    check : callable
        The problem's checker: ``check(validator, key, value, **limits)`` raises a ProblemError naming the key.
    fail : callable
        ``fail(key, message)``: the ProblemError to raise.
    duration : float
        The manoeuvre's duration [s].

    Returns
    -------
    dict
        What :func:`~armocp.problems.closed_loop.parse_closed_loop` returns for the loop and the plant, and
        ``controller``: the keyword arguments of :func:`~armocp.closed_loop.design_mpc`.
    """
    from ..closed_loop.mpc import QP_SOLVERS

    loop = {k: v for k, v in table.items() if k in _LOOP_KEYS}

    def renamed(key: str, message: str) -> Exception:      # parse_closed_loop names its keys closed_loop.*
        return fail(key.replace("closed_loop.", "mpc.", 1), message)

    def checked(validator: Any, key: str, *args: Any, **limits: Any) -> Any:
        return check(validator, key.replace("closed_loop.", "mpc.", 1), *args, **limits)

    o = parse_closed_loop(loop, model, checked, renamed, duration=duration)
    ctrl: dict[str, Any] = {"sample_time": o["sample_time"], "sensors": o["sensors"],
                            "noise_std": o["noise_std"] or None, "torque_bound": o["torque_bound"]}
    for key, (_, unit, low, low_open) in _CONTROLLER_KEYS.items():
        if key in table:
            high = 1.0 if key == "design_damping" else math.inf
            ctrl[key] = check(_validate.real, f"mpc.{key}", table[key], low=low, low_open=low_open, high=high,
                              high_open=key == "design_damping", unit=unit or None)
    if "blocks" in table:
        blocks = table["blocks"]
        if not blocks:
            raise fail("mpc.blocks", "[] has no move; allowed: a list of sample counts, each an integer >= 1")
        ctrl["blocks"] = tuple(check(_validate.integer, f"mpc.blocks[{i}]", b, low=1) for i, b in enumerate(blocks))
        if sum(ctrl["blocks"]) > 2000:
            raise fail("mpc.blocks", f"sum to {sum(ctrl['blocks'])} samples; allowed: a horizon of at most 2000 samples")
    ctrl["solver"] = check(_validate.choice, "mpc.solver", table.get("solver", "qpoases"), tuple(QP_SOLVERS))
    o["controller"] = ctrl
    return o
