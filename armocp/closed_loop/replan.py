"""A feedforward re-planned from a state reached part-way through the manoeuvre."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from ..errors import InvalidArgument
from ..inputs import TabulatedTorque, TorqueInput, as_torque
from ..model import ArmModel
from .controller import design_linear_model
from .loop import ClosedLoopRun, _on_sample_grid, simulate_closed_loop

__all__ = ["Replan", "replan_feedforward"]


@dataclasses.dataclass(frozen=True)
class Replan:
    """A feedforward re-planned from a state reached part-way through the manoeuvre.

    Attributes
    ----------
    torque : TabulatedTorque
        The new feedforward at the sample times from 0 to the reference's end [N m]: the old one before
        ``t_start``, the old one plus the correction from there on (what the loop samples and holds).
    correction : ndarray, shape (n_basis,)
        The coefficients c_j of the correction sum_j c_j sin(j pi (t - t_start) / (t_end - t_start)) [N m].
    reference : ClosedLoopRun
        The model's run from ``x_start`` at ``t_start`` under the new feedforward, without feedback (the
        loop's reference from there on).
    terminal_error : ndarray
        At t_end on the model: hub angle - target [rad], q_i [-], hub speed [rad/s], q_i' [1/s].
    iterations : int
        Newton iterations (each one simulation of the nonlinear model).
    status : str
        ``"success"`` (every entry of ``terminal_error`` below ``tol``), ``"not_converged"`` (the last
        iterate that improved), or ``"integrator_failure"`` (the model's run under the old torque failed:
        nothing re-planned, ``reference`` up to where it stopped).
    message : str
        For a person.
    """

    torque: TorqueInput
    correction: NDArray[np.float64]
    reference: ClosedLoopRun
    terminal_error: NDArray[np.float64]
    iterations: int
    status: str
    message: str

    @property
    def success(self) -> bool:
        """``status == "success"``."""
        return self.status == "success"


def replan_feedforward(model: ArmModel, x_start: ArrayLike, t_start: float, feedforward: object, t_end: float,
                       angle: float, *, sample_time: float, t_final: float | None = None, n_basis: int | None = None,
                       handover: float = 0.0, tol: float = 1e-9, max_iterations: int = 8, rtol: float = 1e-10,
                       atol: float = 1e-12) -> Replan:
    """Correct a feedforward so that the model, from ``x_start`` at ``t_start``, is at rest at ``angle`` at t_end.

    The correction is a sine series on [t_start, t_end], zero at both ends (the torque stays continuous
    where the correction begins and keeps the old torque's end value), with the smallest integral of
    its rate squared that brings the hub angle to ``angle`` and the hub speed, the modal coordinates and their
    rates to zero at t_end. The torque is sampled and held at ``sample_time`` as the loop applies it.
    Newton's method on the nonlinear model (:func:`~armocp.closed_loop.simulate_closed_loop` without
    feedback), the sensitivities of the terminal state from the zero-order-hold discretisation of
    :func:`~armocp.closed_loop.design_linear_model` (the base residualised; its states are not targets).

    Parameters
    ----------
    model : ArmModel
        The model to plan on (e.g. the identified one).
    x_start : array, shape (model.n_states,)
        Its state at ``t_start``.
    t_start : float
        A sample time (a multiple of ``sample_time``) [s], >= 0, before ``t_end``.
    feedforward : TorqueInput or callable
        The old feedforward [N m].
    t_end : float
        End of the manoeuvre [s], a sample time after ``t_start``.
    angle : float
        Target hub angle [rad].
    sample_time : float
        [s], > 0.
    t_final : float, optional
        End of the reference run [s] (default ``t_end``), >= t_end.
    handover : float
        A torque [N m] added to the old feedforward at ``t_start`` (a feedback loop's torque there),
        faded out in the new feedforward as ``handover (1 + cos(pi s)) / 2``, s = (t - t_start) /
        (t_end - t_start): the torque stays continuous and the plan accounts for it.
    n_basis : int, optional
        Number of sines, at least 2 (1 + N) for N modes (the conditions); default: the sines up to the
        model's highest flexible frequency at rest and at least up to four times its first, at least
        3 (1 + N). Fewer sines need larger coefficients to set the flexible modes' end state (a few sines
        for 2 modes: corrections of 100 N m, which the nonlinear model no longer follows; sines only up to
        four times the first frequency on five modes: Newton stalled, docs/guide/closed_loop.md).
    tol : float
        Bound on every entry of the terminal error (rad, -, rad/s, 1/s), > 0.
    max_iterations : int
        >= 1.
    rtol, atol : float
        CVODES tolerances of the model's runs, > 0 (tighter than the loop's default: at rtol 1e-8 the
        terminal hub speed is only good to ~1e-9 rad/s, the default ``tol``).

    Returns
    -------
    Replan
        ``status="not_converged"`` with the last iterate when Newton's method does not reach ``tol``;
        ``"integrator_failure"`` when the model's run under the old torque fails.

    Raises
    ------
    InvalidArgument
        Times off the sample grid or out of order, fewer sines than conditions, an ``x_start`` of the
        wrong shape, non-positive values.
    """
    model = _validate.instance("model", model, ArmModel)
    Ts = _validate.positive("sample_time", sample_time, unit="s")
    t_start = _validate.real("t_start", t_start, low=0.0, unit="s")
    t_end = _validate.real("t_end", t_end, low=t_start, low_open=True, unit="s")
    t_final = t_end if t_final is None else _validate.real("t_final", t_final, low=t_end, unit="s")
    angle = _validate.real("angle", angle, unit="rad")
    handover = _validate.real("handover", handover, unit="N m")
    tol = _validate.positive("tol", tol)
    max_iterations = _validate.integer("max_iterations", max_iterations, low=1)
    for name, value in (("t_start", t_start), ("t_end", t_end), ("t_final", t_final)):
        _on_sample_grid(name, value, Ts)
    x_start = np.asarray(x_start, dtype=float).ravel()
    if x_start.shape != (model.n_states,) or not np.all(np.isfinite(x_start)):
        raise InvalidArgument(f"x_start must be finite with shape ({model.n_states},) ordered as {model.state_names}")
    N = len(model.modes)
    n_conditions = 2 * (1 + N)
    linear = design_linear_model(model)
    if n_basis is None:        # sines up to the highest mode, and to 4 x the first flexible frequency at rest
        rates = np.abs(np.linalg.eigvals(np.asarray(linear.A)))
        first, highest = float(np.min(rates[rates > 1e-6 * max(1.0, rates.max())])), float(rates.max())
        n_basis = max(3 * (1 + N), math.ceil(max(4.0 * first, highest) * (t_end - t_start) / math.pi))
    else:
        n_basis = _validate.integer("n_basis", n_basis, low=n_conditions)
    ff = as_torque(feedforward)

    k0, k_end, k_final = (int(round(v / Ts)) for v in (t_start, t_end, t_final))
    t_all = np.arange(k_final + 2) * Ts                 # one sample past t_final: the table covers the last one
    base = np.asarray(ff(t_all), dtype=float).reshape(t_all.size)
    s = (t_all - t_start) / (t_end - t_start)
    active = (t_all >= t_start - 1e-9 * Ts) & (t_all <= t_end + 1e-9 * Ts)
    base = base + np.where(active, handover * 0.5 * (1.0 + np.cos(np.pi * s)), 0.0)
    Phi = np.where(active[:, None], np.sin(np.pi * np.outer(s, np.arange(1, n_basis + 1))), 0.0)

    # sensitivities of the terminal state to the coefficients, on the linear model
    dsys = control.c2d(linear, Ts, "zoh")
    A, B = np.asarray(dsys.A), np.asarray(dsys.B)[:, 0]
    S = np.zeros((A.shape[0], n_basis))
    for k in range(k0, k_end):
        S = A @ S + np.outer(B, Phi[k])
    names = list(linear.state_labels)
    targets = ["phi"] + [f"q{m}" for m in model.modes] + ["phi_dot"] + [f"q{m}_dot" for m in model.modes]
    S = S[[names.index(n) for n in targets]]
    rows = [model.state_names.index(n) for n in
            ["theta"] + [f"q{m}" for m in model.modes] + ["theta_dot"] + [f"q{m}_dot" for m in model.modes]]
    goal = np.zeros(n_conditions)
    goal[0] = angle
    # the smallest integral of the correction's rate squared: weights j^2 on c_j^2 (sum c_j sin(j pi s))
    w = np.arange(1, n_basis + 1, dtype=float) ** -2
    pinv = (w[:, None] * S.T) @ np.linalg.pinv(S @ (w[:, None] * S.T))

    def reference(c: NDArray) -> tuple[TabulatedTorque, ClosedLoopRun, NDArray | None]:
        torque = TabulatedTorque(t_all, base + Phi @ c, fill=0.0)
        ref = simulate_closed_loop(model, torque, t_final, sample_time=Ts, noise=False, t0=t_start, x0=x_start,
                                   rtol=rtol, atol=atol)
        return torque, ref, (ref.x[rows, k_end - k0] - goal) if ref.success else None

    c = np.zeros(n_basis)
    torque, ref, error = reference(c)
    if error is None:
        return Replan(torque=torque, correction=c, reference=ref, terminal_error=np.full(n_conditions, np.nan),
                      iterations=0, status="integrator_failure",
                      message=f"not re-planned: the model's run from x_start under the old torque failed ({ref.message})")
    iterations = 0
    while np.max(np.abs(error)) > tol and iterations < max_iterations:
        step = pinv @ error
        trial = reference(c - step)
        iterations += 1
        if trial[2] is None or np.max(np.abs(trial[2])) >= np.max(np.abs(error)):
            break                                         # Newton stopped improving (or left the model's range)
        c = c - step
        torque, ref, error = trial
    status = "success" if np.max(np.abs(error)) <= tol else "not_converged"
    message = (f"re-planned from t = {t_start:g} s with {n_basis} sines, largest correction "
               f"{np.max(np.abs(Phi @ c)):.3g} N m; terminal error at t = {t_end:g} s: angle {error[0]:.2e} rad, "
               f"largest |q| {np.max(np.abs(error[1:1 + N])):.2e}, hub speed {error[1 + N]:.2e} rad/s, largest "
               f"|q'| {np.max(np.abs(error[2 + N:])):.2e} 1/s after {iterations} Newton iterations"
               + ("" if status == "success" else f" (tol {tol:g} not reached)"))
    return Replan(torque=torque, correction=c, reference=ref, terminal_error=error, iterations=iterations,
                  status=status, message=message)
