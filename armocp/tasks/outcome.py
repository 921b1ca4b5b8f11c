"""Whether a task's summary reached its goal: the one rule behind the CLI's exit code 1 and a sweep's ``n_unsolved``.

A task that ran to the end writes its outputs even when what it was asked for did not come out: an optimal
control problem that did not solve, a closed loop that is unstable. Both the command line (exit code 1) and a
sweep (each case's count in ``n_unsolved``) read that from the summary with :func:`goal_missed`. No heavy
imports: the CLI calls it.
"""

from __future__ import annotations

from typing import Any

__all__ = ["goal_missed"]


def goal_missed(summary: Any) -> str:
    """Why a task's summary did not reach its goal, or "" when it did (or has no goal to miss).

    Parameters
    ----------
    summary : dict
        A task's summary (what it writes to ``summary.json``).

    Returns
    -------
    str
        "" when the summary's optimal control solved (``ocp.status == "solved"``, or no ``ocp`` section) and its
        closed loop, if any, is stable on its design model (``closed_loop.controller_status``), on the true plant
        (``closed_loop.loop.stable``) and on the plant with every mode the loop can move
        (``closed_loop.loop_spillover_plant.stable``), and so is its adaptive loop's second phase on that plant
        (``closed_loop.adaptive.second_loop_spillover_plant.stable``); else the first of these that failed, with its
        message. An identification (``identification.status``) must end ``"success"`` and a predictive loop
        (``mpc.status``) ``"done"``.
    """
    if not isinstance(summary, dict):
        return ""
    ocp = summary.get("ocp")
    if isinstance(ocp, dict) and ocp.get("status", "solved") != "solved":
        return f"the OCP ended {ocp.get('status')!r}: {ocp.get('message', '')}".rstrip(": ")
    fit = summary.get("identification")
    if isinstance(fit, dict) and fit.get("status", "success") != "success":
        return f"the identification ended {fit.get('status')!r}: {fit.get('message', '')}".rstrip(": ")
    mpc = summary.get("mpc")
    if isinstance(mpc, dict) and mpc.get("status", "done") != "done":
        return f"the predictive loop ended {mpc.get('status')!r}: {mpc.get('message', '')}".rstrip(": ")
    loop = summary.get("closed_loop")
    if not isinstance(loop, dict):
        return ""
    if loop.get("controller_status") == "unstable":
        return f"the controller is unstable on its design model: {loop.get('controller_message', '')}".rstrip(": ")
    for key, where in (("loop", "the true plant"), ("loop_spillover_plant", "the plant with every mode it can move")):
        part = loop.get(key)
        if isinstance(part, dict) and part.get("stable") is False:
            modes = part.get("modes")
            on = f"{where} (modes 1-{modes[-1]})" if key == "loop_spillover_plant" and modes else where
            return f"the closed loop is unstable on {on}: {part.get('message', '')}".rstrip(": ")
    second = (loop.get("adaptive") or {}).get("second_loop_spillover_plant")
    if isinstance(second, dict) and second.get("stable") is False:
        modes = second.get("modes") or [0]
        return (f"the adaptive loop's second phase is unstable on the plant with every mode it can move (modes "
                f"1-{modes[-1]}): {second.get('message', '')}").rstrip(": ")
    return ""
