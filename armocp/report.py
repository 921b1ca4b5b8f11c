"""The figures that matter about a manoeuvre, as a plain dict (JSON-ready)."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _validate
from .errors import InvalidArgument, InvalidType
from .inputs import TorqueInput
from .model import ArmModel
from .signals import oscillation_frequency, residual_amplitude
from .simulation import Trajectory, simulate

__all__ = ["manoeuvre_summary", "replay", "replay_all", "residual_table", "REPLAY_RTOL", "REPLAY_ATOL"]

#: Tolerances of every verification run: the re-simulation of a torque that armocp reports on.
REPLAY_RTOL, REPLAY_ATOL = 1e-10, 1e-13


def replay(model: ArmModel, torque: object, t_end: float, *, coast: float = 5.0, samples_per_second: float = 200.0,
           extra_times: ArrayLike = (), rtol: float = REPLAY_RTOL, atol: float = REPLAY_ATOL,
           x0: ArrayLike | None = None) -> Trajectory:
    """Re-simulate a manoeuvre that ends at ``t_end`` from rest (or from ``x0``), through a coast after it.

    The one verification run of armocp: the OCP's verification, the baselines printed beside an
    optimal torque and :func:`residual_table` all call it, so their residuals are comparable.

    Parameters
    ----------
    model : ArmModel
        The model to replay the torque on (need not be the one it was designed on).
    torque : TorqueInput, callable or number
        Hub torque [N m].
    t_end : float
        End of the manoeuvre [s].
    coast : float
        Time simulated after ``t_end`` [s].
    samples_per_second : float
        Output rate of the uniform time grid [1/s].
    extra_times : array
        Further output times [s] (e.g. the mesh of an OCP).
    rtol, atol : float
        Integrator tolerances (default: :data:`REPLAY_RTOL`, :data:`REPLAY_ATOL`).
    x0 : array, shape (n_states,), optional
        The state at t = 0 (default: at rest, all zero), e.g. one reached mid-manoeuvre.

    Returns
    -------
    Trajectory
        From 0 to ``t_end + coast``.

    Raises
    ------
    InvalidArgument
        ``t_end`` or ``coast`` not a finite number > 0 (and whatever :func:`armocp.simulate` raises).
    """
    t_end = _validate.positive("t_end", t_end, unit="s")
    coast = _validate.positive("coast", coast, unit="s")
    tf = t_end + coast
    grid = np.linspace(0.0, tf, int(samples_per_second * tf) + 1)
    t_eval = np.union1d(grid, np.asarray(extra_times, dtype=float))
    return simulate(model, torque, tf, t_eval=t_eval, rtol=rtol, atol=atol, x0=x0)


def replay_all(cases: Sequence[tuple[ArmModel, object, float]], *, coast: float = 5.0,
               samples_per_second: float = 200.0, rtol: float = REPLAY_RTOL, atol: float = REPLAY_ATOL,
               workers: int | None = None) -> list[Trajectory]:
    """:func:`replay` of each (model, torque, t_end) of ``cases``, side by side on the machine's cores.

    The replays run in threads (CasADi lets go of Python's lock while it integrates), each exactly
    as :func:`replay` runs it alone: the same trajectories, bit for bit, in the order of ``cases``.

    Parameters
    ----------
    cases : sequence of (ArmModel, torque, float)
        The model, the hub torque [N m] (as :func:`replay` takes it) and the manoeuvre's end [s].
    coast, samples_per_second, rtol, atol : float
        As :func:`replay`, for every case.
    workers : int, optional
        Replays at a time (default: the number of cores, at most one per case; 1: one after another).

    Returns
    -------
    list of Trajectory
        One per case, in order.

    Raises
    ------
    InvalidArgument
        ``workers`` not an integer >= 1, and what :func:`replay` raises (for the first case, in
        order, that fails).
    """
    cases = list(cases)
    if workers is None:
        workers = os.cpu_count() or 1
    workers = min(_validate.integer("workers", workers, low=1), max(1, len(cases)))

    def run(case: tuple[ArmModel, object, float]) -> Trajectory:
        model, torque, t_end = case
        return replay(model, torque, t_end, coast=coast, samples_per_second=samples_per_second, rtol=rtol, atol=atol)

    if workers == 1:
        return [run(case) for case in cases]
    with ThreadPoolExecutor(workers, thread_name_prefix="armocp-replay") as pool:
        return list(pool.map(run, cases))


def manoeuvre_summary(traj: Trajectory, t_end: float) -> dict[str, Any]:
    """Summary of a rest-to-rest manoeuvre that ends at ``t_end`` [s], the rest being the coast.

    Keys (SI; angles also in degrees): final hub angle (at the last sample) and its mean over the
    coast, peak and residual (t > t_end) tip
    deflection, frequency of the residual tip oscillation, residual base amplitude, peak torque,
    torque energy int T^2 dt, work int T theta' dt, largest slope |w'|.

    Parameters
    ----------
    traj : Trajectory
        The manoeuvre and the coast after it, from rest.
    t_end : float
        End of the manoeuvre [s], inside the trajectory's time span.

    Returns
    -------
    dict of str to float
        Each key names its unit: ``final_hub_angle_rad``, ``final_hub_angle_deg``,
        ``coast_mean_hub_angle_deg``, ``peak_tip_deflection_m``, ``residual_tip_amplitude_m``,
        ``residual_hub_speed_amplitude_rad_s``, ``peak_torque_Nm``, ``torque_energy_N2m2s``,
        ``work_J``, ``max_slope``, ``coast_s``, ``residual_base_X_amplitude_m``,
        ``residual_base_Y_amplitude_m``, ``residual_tip_frequency_rad_s`` (nan without a uniform
        coast of more than 8 samples or without vibration).

    Raises
    ------
    InvalidArgument
        ``t_end`` outside the trajectory's time span.
    """
    t = traj.t
    if not t[0] <= t_end < t[-1]:
        raise InvalidArgument(f"t_end={t_end!r} must lie inside the trajectory's time span [{t[0]:g}, {t[-1]:g}) s")
    tip = traj.tip_deflection
    coast = t > t_end
    out: dict[str, Any] = {
        "final_hub_angle_rad": float(traj.hub_angle[-1]),
        "final_hub_angle_deg": math.degrees(float(traj.hub_angle[-1])),
        # the hub keeps oscillating with the arm after the manoeuvre: the value at the last sample
        # is a snapshot; the coast mean is where it settles
        "coast_mean_hub_angle_deg": math.degrees(float(np.mean(traj.hub_angle[coast]))) if coast.any() else math.nan,
        "peak_tip_deflection_m": float(np.abs(tip).max()),
        "residual_tip_amplitude_m": residual_amplitude(t, tip, t_end),
        "residual_hub_speed_amplitude_rad_s": residual_amplitude(t, traj.hub_speed, t_end),
        "peak_torque_Nm": float(np.abs(traj.u).max()),
        "torque_energy_N2m2s": _trapezoid(traj.u**2, t),
        "work_J": float(traj.work[-1]),
        "max_slope": float(traj.max_slope),
        "coast_s": float(t[-1] - t_end),
    }
    for name in ("base_X", "base_Y"):
        y = traj.outputs[name]
        out[f"residual_{name}_amplitude_m"] = residual_amplitude(t, y, t_end) if np.any(y) else 0.0
    uniform = np.ptp(np.diff(t[coast])) <= 1e-6 * np.diff(t[coast]).mean() if coast.sum() > 8 else False
    freq = float("nan")
    # no frequency for a coast without vibration (e.g. flapwise arms, which the torque does not excite)
    if uniform and out["residual_tip_amplitude_m"] > 1e-15:
        freq = oscillation_frequency(t, tip, t_end)
    out["residual_tip_frequency_rad_s"] = freq
    return out


def _trapezoid(y: np.ndarray, x: np.ndarray) -> float:
    """The trapezoidal rule on samples y(x), as scipy.integrate.trapezoid computes it for 1-D arrays (the same value,
    bit for bit), without importing scipy.integrate (and scipy.optimize with it) for one sum."""
    return float(np.sum((x[1:] - x[:-1]) * (y[1:] + y[:-1]) / 2.0))


def residual_table(torques: Mapping[str, tuple[TorqueInput, float]], models: Mapping[str, ArmModel], *,
                   coast: float = 5.0, rtol: float = 1e-10, atol: float = 1e-13,
                   samples_per_second: float = 200.0) -> list[dict[str, Any]]:
    """Every torque on every model: the residual vibration each leaves (a model-error study).

    ``torques`` maps a name to (torque, manoeuvre end [s]); ``models`` maps a label to a model.
    Each pair is simulated to end + ``coast`` at ``rtol`` (side by side: :func:`replay_all`); one row
    per pair with the torque's and the model's names and the :func:`manoeuvre_summary` figures.

    Parameters
    ----------
    torques : mapping of str to (TorqueInput, float)
        Name -> (torque [N m], end of its manoeuvre [s]).
    models : mapping of str to ArmModel
        Label -> model to replay every torque on.
    coast : float
        Time simulated after each manoeuvre's end [s].
    rtol, atol : float
        Integrator tolerances.
    samples_per_second : float
        Output rate of the replay [1/s].

    Returns
    -------
    list of dict
        One row per (model, torque): ``torque``, ``model``, ``manoeuvre_end_s`` and the
        :func:`manoeuvre_summary` keys.

    Raises
    ------
    InvalidArgument
        No torque or no model.
    InvalidType
        A model that is not an ArmModel.
    """
    if not torques or not models:
        raise InvalidArgument("residual_table needs at least one torque and one model")
    for label, model in models.items():
        if not isinstance(model, ArmModel):
            raise InvalidType(f"models[{label!r}] must be an ArmModel, got {type(model).__name__}")
    pairs = [(label, name) for label in models for name in torques]
    trajs = replay_all([(models[label], *torques[name]) for label, name in pairs], coast=coast,
                       samples_per_second=samples_per_second, rtol=rtol, atol=atol)
    return [{"torque": name, "model": label, "manoeuvre_end_s": float(torques[name][1]),
             **manoeuvre_summary(traj, torques[name][1])} for (label, name), traj in zip(pairs, trajs)]
