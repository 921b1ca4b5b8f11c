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
from ..report import REPLAY_ATOL, REPLAY_RTOL
from ..signals import residual_amplitude
from ..simulation import simulate_coasting
from ..trajectory import Trajectory
from .constraints import CONSTRAINT_TOLERANCE, PathConstraint, evaluate
from .problem import RestToRest
from .result import ConstraintCheck, OcpResult, Verification

__all__ = ["verify", "richer_model", "verify_richer", "check_constraints"]

#: samples per second over the manoeuvre at which a verification measures the path constraints (a peak of
#: the first mode, ~15 rad/s on the paper's arm, between two samples is missed by (omega dt)^2 / 8 ~ 3e-5 of itself)
CONSTRAINT_SAMPLES_PER_SECOND = 1000.0


def replay_coasting(model: ArmModel, torque: object, t_end: float, *, coast: float = 5.0,
                    extra_times: NDArray | tuple = (), x0: NDArray | None = None) -> Trajectory:
    """:func:`armocp.report.replay` (the same time grid and tolerances), the coast by the linearised arm where it
    holds (:func:`armocp.simulation.simulate_coasting`): the run of every verification and of the baselines beside
    an optimal torque.

    Parameters
    ----------
    model : ArmModel
    torque : TorqueInput, callable or number
        Hub torque [N m].
    t_end : float
        End of the manoeuvre [s].
    coast : float
        Time after ``t_end`` [s].
    extra_times : array
        Further output times [s].
    x0 : array, shape (n_states,), optional
        The state at t = 0 (default: at rest).

    Returns
    -------
    Trajectory
        From 0 to ``t_end + coast``.
    """
    t_end = _validate.positive("t_end", t_end, unit="s")
    coast = _validate.positive("coast", coast, unit="s")
    tf = t_end + coast
    grid = np.linspace(0.0, tf, int(200.0 * tf) + 1)          # armocp.report.replay's samples_per_second
    t_eval = np.union1d(grid, np.asarray(extra_times, dtype=float))
    return simulate_coasting(model, torque, t_end, t_eval, rtol=REPLAY_RTOL, atol=REPLAY_ATOL, x0=x0)


def verify(problem: RestToRest, torque: TorqueInput, *, x_mesh: NDArray | None = None,
           t_mesh: NDArray | None = None, coast: float = 5.0,
           state_names: tuple[str, ...] | None = None) -> Verification:
    """Re-simulate ``torque`` at rtol 1e-10 from the problem's start to t = duration + coast and measure what
    it leaves, and every path constraint over the manoeuvre.

    Parameters
    ----------
    problem : RestToRest
        The model, start, end and duration to verify against, and the constraints to measure.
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
    extra = [] if t_mesh is None else [np.asarray(t_mesh, dtype=float)]
    if problem.constraints:
        extra.append(np.linspace(0.0, tf, int(CONSTRAINT_SAMPLES_PER_SECOND * tf) + 1))
    x0 = None if problem.initial_state is None else problem.x0
    traj = replay_coasting(model, torque, tf, coast=coast, extra_times=np.concatenate(extra) if extra else (), x0=x0)
    base = np.hypot(traj.outputs["base_X"], traj.outputs["base_Y"])
    i_end = int(np.argmin(np.abs(traj.t - tf)))
    angle_error = abs(float(traj.hub_angle[i_end]) - problem.angle)
    final_error = (float(np.abs(traj.x[:, i_end] - problem.x_final).max()) if problem.final_state is not None
                   else float("nan"))
    mismatch = float("nan")
    if x_mesh is not None and t_mesh is not None:
        names = state_names or model.state_names
        sim = np.array([np.interp(t_mesh, traj.t, traj.state(nm)) for nm in names])
        scale = np.maximum(np.abs(sim).max(axis=1, keepdims=True), 1e-300)
        mismatch = float(np.abs((x_mesh - sim) / scale).max())
    return Verification(residual_tip_amplitude=residual_amplitude(traj.t, traj.tip_deflection, tf),
                        residual_base_amplitude=residual_amplitude(traj.t, base, tf),
                        final_angle_error=angle_error, state_mismatch=mismatch, coast=coast, trajectory=traj,
                        constraints=check_constraints(problem.constraints, model, traj, torque, tf),
                        final_state_error=final_error)


def check_constraints(constraints: tuple[PathConstraint, ...], model: ArmModel, traj: object, torque: TorqueInput,
                      t_end: float) -> tuple[ConstraintCheck, ...]:
    """Each constraint measured on a trajectory over [0, t_end]: its extremes, when, and its violation.

    Parameters
    ----------
    constraints : tuple of PathConstraint
    model : ArmModel
        The model the trajectory is of.
    traj : Trajectory
        A simulation from t = 0 (its samples in [0, t_end] are measured).
    torque : TorqueInput
        The torque it was driven by (its rate too, where it has one).
    t_end : float
        End of the manoeuvre [s].

    Returns
    -------
    tuple of ConstraintCheck
    """
    if not constraints:
        return ()
    inside = traj.t <= t_end * (1 + 1e-12)
    t, x = traj.t[inside], traj.x[:, inside]
    T = np.asarray(traj.u, dtype=float)[inside]
    rate = getattr(torque, "rate", None)
    dT = np.asarray(rate(t), dtype=float) if callable(rate) else np.gradient(T, t)
    values = evaluate(constraints, model, x, T, dT)
    out = []
    for c, v in zip(constraints, values):
        i_hi, i_lo = int(np.argmax(v)), int(np.argmin(v))
        excess = np.maximum(v - c.upper, c.lower - v)
        i_ex = int(np.argmax(excess))
        violation = max(0.0, float(excess[i_ex]))
        out.append(ConstraintCheck(name=c.name, unit=c.unit, lower=c.lower, upper=c.upper, largest=float(v[i_hi]),
                                   t_largest=float(t[i_hi]), smallest=float(v[i_lo]), t_smallest=float(t[i_lo]),
                                   violation=violation, t_violation=float(t[i_ex]) if violation > 0 else float("nan"),
                                   satisfied=violation <= CONSTRAINT_TOLERANCE * c.scale))
    return tuple(out)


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
    full = dataclasses.replace(problem.on_model(rich), robust_models=(), duration=res.final_time, free_time=False,
                               objective={"jerk": 1.0})
    ver = verify(full, res.torque, coast=coast)
    stats = {**res.stats, "richer_verification_time": time.perf_counter() - t0}
    return dataclasses.replace(res, richer=ver, richer_modes=rich.modes, stats=stats)

