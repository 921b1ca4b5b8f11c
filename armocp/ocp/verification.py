"""Verification: every torque re-simulated with an adaptive integrator, past the end of the manoeuvre."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..analysis import residual_amplitude
from ..inputs import TorqueInput
from ..report import replay
from .problem import RestToRest
from .result import Verification


def verify(problem: RestToRest, torque: TorqueInput, x_mesh: NDArray | None = None,
           t_mesh: NDArray | None = None, *, coast: float = 5.0,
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
