"""Warm start and scaling: the guess torque, its simulation, variable and row scales, the initial point."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ... import _compiled
from ...errors import InvalidType
from ...inputs import PiecewiseQuadraticTorque, TorqueInput, cycloidal_torque
from ...model import ArmModel
from ...trajectory import Trajectory
from ..problem import RestToRest
from ..result import OcpResult
from .transcription import _Nlp


def _guess_torque(problem: RestToRest, initial_guess: Any) -> tuple[TorqueInput, float]:
    """The warm-start torque and its duration."""
    if initial_guess is None:
        return cycloidal_torque(problem.model, problem.rotation, problem.duration), problem.duration
    if isinstance(initial_guess, OcpResult):
        T = initial_guess.torque
        tf = initial_guess.final_time
        # the previous torque scaled in amplitude to this angle and stretched to this duration:
        # T_new(t) = k T(t / s) turns k s^2 times the previous angle (for the rigid arm)
        s = 1.0 if problem.free_time else problem.duration / tf
        k = problem.rotation / initial_guess.stats.get("rotation", initial_guess.stats.get("angle", problem.rotation)) / s**2
        if s == 1.0 and k == 1.0:
            return T, tf
        return PiecewiseQuadraticTorque(T.knots * s, k * T(T.knots[0]), k * T.rate(T.knots[:1])[0] / s,
                                        k * T.jerk / s**2), tf * s
    if isinstance(initial_guess, TorqueInput):
        return initial_guess, problem.duration
    raise InvalidType(f"initial_guess must be None, an OcpResult or a TorqueInput, got {type(initial_guess).__name__}")


def _torque_rate(torque: TorqueInput, t: NDArray, *, tf: float) -> NDArray:
    if isinstance(torque, PiecewiseQuadraticTorque):
        return torque.rate(t)
    dt = 1e-6
    hi, lo = np.minimum(t + dt, tf - 1e-12), np.maximum(t - dt, 0.0)
    return (torque(hi) - torque(lo)) / (hi - lo)


def _torque_jerk(torque: TorqueInput, tm: NDArray) -> NDArray:
    mid = 0.5 * (tm[1:] + tm[:-1])
    if isinstance(torque, PiecewiseQuadraticTorque):
        return torque._pp.derivative(2)(mid)
    d2 = np.gradient(np.gradient(torque(tm), tm), tm)
    return 0.5 * (d2[1:] + d2[:-1])                   # at the interval midpoints


def _scales(problem: RestToRest, models: tuple[ArmModel, ...], *, warms: list[Trajectory], torque_scale: float,
            tf: float) -> tuple[NDArray, NDArray, float, NDArray]:
    """Variable scales (state, acceleration, jerk) and equation-of-motion row scales from the warm start."""
    ys, an, rs = [], [], []
    for m, warm in zip(models, warms):
        nominal = np.maximum(np.abs(warm.x).max(axis=1), 1e-12)
        nominal[m.i_theta] = max(nominal[m.i_theta], abs(problem.angle))
        ode = _compiled.library(m.ode, jacobian=False) or m.ode        # the simulation's, once kept: the same values
        xdot = np.array(ode.map(warm.t.size)(warm.x, warm.u))
        acc = xdot[m.n_dof:]
        nom_acc = np.maximum(np.abs(acc).max(axis=1), 1e-12)
        # equation-of-motion rows scaled by the largest of their inertia, force and torque terms
        Ma = _inertia_force(m, warm.x[:m.n_dof], A=acc)
        fr = np.array(m.forces.map(warm.t.size)(warm.x[:m.n_dof], warm.x[m.n_dof:]))
        row = np.maximum(np.maximum(np.abs(Ma).max(axis=1), np.abs(fr).max(axis=1)),
                         np.abs(np.outer(m.input_matrix, warm.u)).max(axis=1))
        ys.append(nominal)
        an.append(nom_acc)
        rs.append(np.maximum(row, 1e-12 * row.max()))
    dT = torque_scale / tf * 2 * math.pi
    us = dT / tf * 2 * math.pi
    return np.concatenate(ys + [[torque_scale, dT]]), np.concatenate(an), us, np.concatenate(rs)


def _inertia_force(model: ArmModel, G: NDArray, *, A: NDArray) -> NDArray:
    """M(g) a for every column of G, A."""
    def build() -> ca.Function:       # in the model's symbols (an SX expansion of the node form is slow to build)
        g, a = model.symbolic.sym("g", model.n_dof), model.symbolic.sym("a", model.n_dof)
        return ca.Function("Ma", [g, a], [ca.mtimes(model.mass_matrix(g), a)])

    f = model.cached("ocp.inertia_force", build)
    f = _compiled.library(f, jacobian=False) or f                    # compiled once kept: the same values
    return np.array(f.map(G.shape[1])(G, A))


def _initial_point(nlp: _Nlp, warms: list[Trajectory], *, torque: TorqueInput, tf: float, ys: NDArray, an: NDArray,
                   us: float, models: tuple[ArmModel, ...], pn: float = 1.0) -> NDArray:
    """The NLP's initial point (scaled) from the warm starts' simulations and the guess torque."""
    sizes, lay = nlp.sizes, nlp.layout
    N = sizes["Us"][1]
    h = tf / N
    tau = lay["tau"]
    tm = np.arange(N + 1) * h
    tc = (np.arange(N)[:, None] * h + tau[None, 1:] * h).ravel()

    def states(t):
        rows = []
        for m, warm in zip(models, warms):
            x = np.array([np.interp(t, warm.t, warm.x[i]) for i in range(m.n_states)])
            # the base ringing of the warm start (hundreds of rad/s) is not something the mesh can
            # carry: start the base at rest and let the solver find its quasi-static response
            nb = m.i_base.stop
            x[:nb] = 0.0
            x[m.n_dof:m.n_dof + nb] = 0.0
            rows.append(x)
        return np.vstack(rows + [torque(t), _torque_rate(torque, t, tf=tf)])

    Y = states(tm) / ys[:, None]
    Yc = states(tc) / ys[:, None]
    acc = []
    for m, warm in zip(models, warms):
        a = np.array([np.interp(tc, warm.t, np.gradient(warm.x[m.n_dof + i], warm.t)) for i in range(m.n_dof)])
        a[:m.i_base.stop] = 0.0
        acc.append(a)
    Ac = np.vstack(acc) / an[:, None]
    jerk = _torque_jerk(torque, tm) / us
    p = np.zeros(sizes["p"][1])
    if p.size:                                       # the motor-energy slack: max(T theta', 0) of the warm start
        m0 = models[0]
        thd = np.interp(tc, warms[0].t, warms[0].x[m0.n_dof + m0.i_theta])
        p = np.maximum(torque(tc) * thd, 0.0) / pn
    parts = [Y, Yc, Ac, jerk, np.ones(sizes["tf"][1]), np.zeros(sizes["s"][1]), p]
    return np.concatenate([np.ravel(p, order="F") for p in parts])


def _energy_1um(model: ArmModel) -> float:
    """Strain energy of the first modal coordinate at 1e-6 / Phi_1(1) [J] (robust-objective unit).

    For the cantilever's modes (Phi_1(1) = 1) a tip deflection of 1e-6 l.
    """
    x = np.zeros(model.n_states)
    x[model.i_q.start] = 1e-6 / model.tip_values[0]
    return float(model.energy(x))
