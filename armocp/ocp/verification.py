"""Verification: every torque re-simulated with an adaptive integrator, past the end of the manoeuvre."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..inputs import TorqueInput
from ..simulate import simulate
from .problem import RestToRest
from .result import Verification


def verify(problem: RestToRest, torque: TorqueInput, x_mesh: NDArray | None = None,
           t_mesh: NDArray | None = None, *, coast: float = 5.0,
           state_names: tuple[str, ...] | None = None) -> Verification:
    """Re-simulate ``torque`` at rtol 1e-10 to t = duration + coast and measure what it leaves."""
    model = problem.model
    tf = problem.duration
    t_eval = np.union1d(np.linspace(0.0, tf + coast, int(200 * (tf + coast)) + 1),
                        t_mesh if t_mesh is not None else [])
    traj = simulate(model, torque, tf + coast, t_eval=t_eval, rtol=1e-10, atol=1e-13)
    after = traj.t >= tf
    tip = traj.tip_deflection[after]
    base = np.hypot(traj.outputs["base_X"][after], traj.outputs["base_Y"][after])
    i_end = int(np.argmin(np.abs(traj.t - tf)))
    angle_error = abs(float(traj.hub_angle[i_end]) - problem.angle)
    mismatch = float("nan")
    if x_mesh is not None and t_mesh is not None:
        names = state_names or model.state_names
        sim = np.array([np.interp(t_mesh, traj.t, traj.state(nm)) for nm in names])
        scale = np.maximum(np.abs(sim).max(axis=1, keepdims=True), 1e-300)
        mismatch = float(np.abs((x_mesh - sim) / scale).max())
    return Verification(residual_tip_amplitude=float(np.abs(tip).max()), residual_base_amplitude=float(base.max()),
                        final_angle_error=angle_error, state_mismatch=mismatch, coast=coast, trajectory=traj)
