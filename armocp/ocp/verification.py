"""Verification: every torque re-simulated with an adaptive integrator, past the end of the manoeuvre, on the
design model and on a richer one (:func:`richer_model`: the design modes and the next ones)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from numpy.typing import NDArray

from .. import _validate
from ..inputs import TorqueInput
from ..model import ArmModel
from ..report import replay
from ..signals import residual_amplitude
from .problem import RestToRest
from .result import OcpResult, Verification

__all__ = ["verify", "richer_model", "verify_richer"]


def verify(problem: RestToRest, torque: TorqueInput, *, x_mesh: NDArray | None = None,
           t_mesh: NDArray | None = None, coast: float = 5.0,
           state_names: tuple[str, ...] | None = None) -> Verification:
    """Re-simulate ``torque`` at rtol 1e-10 to t = duration + coast and measure what it leaves.

    Parameters
    ----------
    problem : RestToRest
        The model, angle and duration to verify against.
    torque : TorqueInput
        The torque [N m].
    x_mesh : ndarray, shape (n_states, n_mesh), optional
        States a transcription predicted at ``t_mesh``, compared with the simulation.
    t_mesh : ndarray, shape (n_mesh,), optional
        Their times [s].
    coast : float
        Time simulated after the manoeuvre [s].
    state_names : tuple of str, optional
        Names of the rows of ``x_mesh`` (default: the model's states).

    Returns
    -------
    Verification
    """
    model = problem.model
    tf = problem.duration
    traj = replay(model, torque, tf, coast=coast, extra_times=t_mesh if t_mesh is not None else ())
    base = np.hypot(traj.outputs["base_X"], traj.outputs["base_Y"])
    i_end = int(np.argmin(np.abs(traj.t - tf)))
    angle_error = abs(float(traj.hub_angle[i_end]) - problem.angle)
    mismatch = float("nan")
    if x_mesh is not None and t_mesh is not None:
        names = state_names or model.state_names
        sim = np.array([np.interp(t_mesh, traj.t, traj.state(nm)) for nm in names])
        scale = np.maximum(np.abs(sim).max(axis=1, keepdims=True), 1e-300)
        mismatch = float(np.abs((x_mesh - sim) / scale).max())
    return Verification(residual_tip_amplitude=residual_amplitude(traj.t, traj.tip_deflection, tf),
                        residual_base_amplitude=residual_amplitude(traj.t, base, tf),
                        final_angle_error=angle_error, state_mismatch=mismatch, coast=coast, trajectory=traj)


def richer_model(model: ArmModel, extra: int = 2) -> ArmModel:
    """The model a result is also verified on: the design modes plus the ``extra`` next mode numbers.

    Parameters
    ----------
    model : ArmModel
        The design model.
    extra : int
        Modes to add (the next ones after the highest design mode).

    Returns
    -------
    ArmModel
        Same parameters (the compliant base included), derived formulation; cached on the design model.
    """
    extra = _validate.integer("extra", extra, low=1, high=20)
    top = max(model.modes)
    modes = tuple(sorted(set(model.modes) | set(range(top + 1, top + 1 + extra))))
    return model.cached(f"ocp.richer_model.{extra}", lambda: ArmModel(model.params, modes))


def verify_richer(problem: RestToRest, res: OcpResult, *, richer_modes: int, coast: float = 5.0) -> OcpResult:
    """``res`` with its torque also verified on :func:`richer_model` (``richer_modes`` more modes; 0: unchanged).

    Parameters
    ----------
    problem : RestToRest
        The problem ``res`` solves.
    res : OcpResult
        A verified result.
    richer_modes : int
        Modes the richer model adds.
    coast : float
        Coast of the verification [s].

    Returns
    -------
    OcpResult
    """
    if not richer_modes or res.verification is None:
        return res
    t0 = time.perf_counter()
    rich = richer_model(problem.model, richer_modes)
    full = dataclasses.replace(problem, model=rich, robust_models=(), duration=res.final_time,
                               free_time=False, objective={"jerk": 1.0})
    ver = verify(full, res.torque, coast=coast)
    stats = {**res.stats, "richer_verification_time": time.perf_counter() - t0}
    return dataclasses.replace(res, richer=ver, richer_modes=rich.modes, stats=stats)
