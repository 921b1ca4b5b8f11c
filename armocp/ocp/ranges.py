"""Robust designs over a range of an uncertain parameter (``RestToRest.robust_ranges``), verified over it.

A torque that brings the arm to rest for listed models notches those models; between them the residual rises.
A range design answers for the range: an exchange (semi-infinite) loop

1. solves the robust design on a few points of the range (its ends or corners and the design model's value):
   the terminal state of the design model at each point, z_j(v) = S_j v + delta_j, with S_j the linearised
   free-hub arm's sensitivity to the torque's jerks v (single shooting's torque grid and least-squares step,
   :mod:`.shooting.linear_step`) and delta_j the nonlinear remainder, measured by simulating the full model at
   the points simulated so far ("anchors") and fitted smoothly over the range (a low-degree polynomial); the
   squared modal amplitudes of every point are summed (weight :data:`RANGE_WEIGHT`), the design model's
   rigid-body end conditions exact; the richer model's extra modes (``richer_modes``) at each point enter by their
   linear prediction;
2. predicts the residual (the sum of the modes' amplitudes) at every point of a search grid of the range
   (:data:`SEARCH_POINTS`) from the same linear models, no simulation, and simulates the worst points (up to
   :data:`RANGE_ADD`, apart from each other; they become anchors and design points);
3. solves again from the last torque, until the predicted and the simulated worst are below
   :data:`RANGE_MARGIN` x the bar (``range_tolerance``), every anchor simulated again at that torque; or the
   rounds, ``max_time`` run out, or the loop stalls or diverges (the best round's torque then stands);

and the torque is then checked at every point of the check grid (:meth:`RestToRest.range_grid`), on the design
modes and on the richer model (:func:`check_range`: each point's manoeuvre simulated at :data:`CHECK_RTOL`,
the coast from its end by the linearised arm), and fully verified at the design model's value (the
verification's rtol 1e-10):
:class:`~.result.RangeCheck`.

Every point's model is the design model (or the richer one) at other values of its parameters: one
:class:`~armocp.parametric.ParametricArm` with the ranges' parameters as inputs gives every point's exact
linearisation and its simulation (one right-hand side for every point, compiled once it is kept, at the same
tolerances :data:`CHECK_RTOL`, :data:`CHECK_ATOL`), in the mode shapes the point's model has (the design model's
cantilever modes at every point; the payload's own at each point where the point's model takes them, as the
verification's richer model over a range of the tip mass does): no model is built per point. Elsewhere (a range
of the setting angle; a damped model in its cantilever modes over a range of the tip mass) the linear models are
interpolated from exact
linearisations at the box's corners (exact for matrices M, D, K affine in each parameter), else at Chebyshev
nodes, each interpolation checked against exact linearisations off its nodes, and where none holds each point's
model is built and linearised; each point's model is simulated.
"""


from __future__ import annotations

import dataclasses
import itertools
import math
import sys
import time
import types
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..errors import IntegrationError, InvalidArgument
from ..inputs import PiecewiseQuadraticTorque, TorqueInput
from ..model import ArmModel
from ..parametric import ParametricArm
from ..simulation import simulate
from .options import SolverOptions
from .problem import RestToRest
from .result import OcpResult, RangeCheck, Status
from .shooting.linear_step import (
    _bound_rows,
    _objective,
    _psd_sqrt,
    _sensitivity,
    _Step,
    _terminal,
    _torque_maps,
    default_intervals,
    jerk_unit,
    torque_knots,
)
from .verification import richer_model, verify

__all__ = ["solve_range", "check_range", "range_intervals", "SEARCH_POINTS", "RANGE_ROUNDS", "RANGE_MARGIN"]

#: points per axis of the grid the loop searches for the worst point (1, 2, 3+ parameters)
SEARCH_POINTS = (81, 11, 5)
#: rounds of the exchange loop at most
RANGE_ROUNDS = 40
#: the loop stops when the predicted worst (root-sum over the modes' amplitudes, an upper bound of the largest
#: tip deflection over the coast) and the simulated worst are below RANGE_MARGIN x the tolerance
RANGE_MARGIN = 0.7
#: the least-squares weight of a design point's modal amplitudes, per um^2 against the O(1) objective: a residual
#: of 1e-4 um costs as much as the smooth manoeuvre's jerk (measured: single shooting's 1e10 makes sub-nm gains at
#: neighbouring points worth a torque ten times larger, and the remainders measured at other torques then part;
#: 1e6 and 1e8 both hold EI +- 20 % on one and on five modes, 1e8 in fewer rounds)
RANGE_WEIGHT = 1e8
#: a round whose worst is this many times the best round's ends the loop (the least squares diverging)
RANGE_DIVERGED = 100.0
#: the degree of the polynomial fit of the nonlinear remainder over one parameter at most
DELTA_DEGREE = 3
#: points added per round at most (the worst predicted, and others above the bar apart from it), and how far apart
#: (two: a round's simulations run on two threads at once; measured on EI +- 20 %, five modes: 10 rounds instead of
#: 15 for the same CPU)
RANGE_ADD, RANGE_SEPARATION = 2, 0.1
#: the integrator's tolerances of every simulation of a range design and its check grid (the full verification at
#: the design model's value keeps the verification's 1e-10). Measured on the EI +- 20 % design's torque, nine points,
#: against rtol 1e-11: the residual off by at most 1.2e-10 m on five modes and 7.1e-11 m on seven (3.8e-4 of it;
#: 1e-10 1.3e-11 m), at three quarters of 1e-10's CPU (tests/test_robust_range.py holds the check to 1e-3 of its bar)
CHECK_RTOL, CHECK_ATOL = 1e-9, 1e-12
#: the linear matrices over the range: interpolated from nodes (2 per axis, the corners; else this many Chebyshev
#: points per axis for 1, 2, 3+ parameters) where they agree with exact linearisations off the nodes to this
#: fraction of their largest entry
INTERPOLATION_NODES, INTERPOLATION_TOLERANCE = (7, 5, 3), 1e-8
#: the range keys that a :class:`~armocp.parametric.ParametricArm` takes as inputs (the setting angle is not one:
#: its points keep their own models)
PARAMETRIC_KEYS: Mapping[str, str] = {"rigidity": "rigidity", "tip_mass": "tip_mass", "base_stiffness": "base_stiffness",
                                      "damping": "damping_ratio"}


# ----------------------------------------------------------------------------- linear models over the range
@dataclasses.dataclass
class _Lin:
    """The linearised free-hub arm at rest (hub-fixed frame): single shooting's ``_Linear`` from M, D, K."""

    A: NDArray
    B: NDArray
    n: int
    i_phi: int
    Qr: NDArray
    frequencies: NDArray


def _lin_from(model: ArmModel, M: NDArray, D: NDArray, K: NDArray) -> _Lin:
    n = model.n_dof
    bq = np.asarray(model.input_matrix, dtype=float).ravel()
    Minv_K, Minv_D, Minv_b = np.split(np.linalg.solve(M, np.column_stack([K, D, bq])), [n, 2 * n], axis=1)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_D]])
    B = np.r_[np.zeros(n), Minv_b.ravel()][:, None]
    lam, Phi = scipy.linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
    flexible = lam > 1e-9 * lam.max()
    w = np.sqrt(lam[flexible])
    Phi = Phi[:, flexible]
    tip = model.params.length * (model.tip_values @ Phi[model.i_q]) / 1e-6      # um per unit modal coordinate
    rows = Phi.T @ M
    Qr = np.vstack([np.hstack([tip[:, None] * rows, np.zeros_like(rows)]),
                    np.hstack([np.zeros_like(rows), (tip / w)[:, None] * rows])])
    return _Lin(A=A, B=B, n=n, i_phi=model.i_theta, Qr=Qr, frequencies=w)


class _Family:
    """The linear models of one model (the design model, or the richer one) at the points of the range.

    The matrices M, D, K at a point are interpolated from exact linearisations at nodes of the box: its corners
    (exact where the matrices are affine in each parameter: EI, the base's springs, the damping ratio), else
    :data:`INTERPOLATION_NODES` Chebyshev points per axis (the payload changes the mode shapes themselves, and the
    matrices with them, smoothly); each interpolation is checked against exact linearisations off its nodes (the
    design model's value, the box's centre, a point between nodes) to :data:`INTERPOLATION_TOLERANCE` of the
    matrices' largest entry, and where none holds every point's model is built and linearised."""

    def __init__(self, problem: RestToRest, extra: int, *, same_basis: bool = False, parametric: bool = True) -> None:
        self.problem, self.extra, self.same_basis = problem, extra, same_basis
        self.keys = tuple(problem.robust_ranges)
        self.meta = self._model({})
        ranges = list(problem.robust_ranges.values())
        nominal = tuple(problem.range_nominal(k) for k in self.keys)
        centre = tuple(0.5 * (lo + hi) for lo, hi in ranges)
        probe = tuple(lo + 0.37 * (hi - lo) for lo, hi in ranges)
        self.axes: list[NDArray] = []
        self.nodes: dict[tuple[float, ...], tuple[NDArray, ...]] = {}
        self.interpolated = False
        #: the model with the ranges' parameters as inputs, where every point's model has the meta model's mode
        #: shapes (its linearisations and simulations then need no model per point), else None
        self.param: ParametricArm | None = self._parametric() if parametric else None
        if self.param is not None:
            return
        if extra and not same_basis and not _same(problem, extra):
            return                          # the payload's mode shapes change with the point: each its own model
        exact = {p: self._model(dict(zip(self.keys, p))).linear_matrices() for p in dict.fromkeys((nominal, centre,
                                                                                                  probe))}
        for n in (2, INTERPOLATION_NODES[min(len(ranges), len(INTERPOLATION_NODES)) - 1]):
            self.axes = [np.array([lo]) if hi == lo else
                         0.5 * (lo + hi) - 0.5 * (hi - lo) * np.cos(np.pi * np.arange(n) / (n - 1)) for lo, hi in ranges]
            self.nodes = {c: self._model(dict(zip(self.keys, map(float, c)))).linear_matrices()
                          for c in itertools.product(*[tuple(a) for a in self.axes])}
            if all(self._agrees(self._interpolated(p), e) for p, e in exact.items()):
                self.interpolated = True
                break

    def _parametric(self) -> ParametricArm | None:
        """The meta model with the ranges' parameters as inputs, in the mode shapes of every point's model
        (:meth:`_model`): the meta model's own (``basis="model"``), or over a range of the tip mass where the points'
        models take their own payload's modes (a design model in a payload's basis; the verification's richer
        model, whose basis follows each point's payload) the payload's at each point (``basis="payload"``). None
        where a key is not one of :data:`PARAMETRIC_KEYS` (the setting angle) or the parametric model refuses the
        parameters (a damped model in fixed modes over a range of the tip mass)."""
        if not all(k in PARAMETRIC_KEYS for k in self.keys):
            return None
        names = tuple(PARAMETRIC_KEYS[k] for k in self.keys)
        basis = "model"
        if "tip_mass" in self.keys:
            fixed = self.meta.basis == "clamped_free" and (not self.extra or self.same_basis)
            # else every point's model is in its own payload's modes: the design model in a payload basis (range_model
            # keeps basis='payload'), the verification's richer model (basis 'auto')
            basis = "model" if fixed else "payload"
        try:
            return self.meta.cached(f"ocp.ranges.parametric.{names}.{basis}",
                                    lambda: ParametricArm(self.meta, names, basis=basis))
        except InvalidArgument:
            return None

    def values(self, values: tuple[float, ...]) -> NDArray:
        """The parametric model's input at a point (values in the keys' order), as :meth:`RestToRest.range_model`
        takes them (a tip mass or a damping ratio a rounding below zero as zero)."""
        return np.array([max(0.0, v) if k in ("tip_mass", "damping") else v for k, v in zip(self.keys, values)])

    def end_state(self, values: tuple[float, ...], torque: TorqueInput, tf: float) -> NDArray:
        """The state at ``tf`` of the point's model under ``torque`` from rest (CVODES at :data:`CHECK_RTOL`,
        :data:`CHECK_ATOL`): by the parametric model's integrator where there is one, else by the point's model."""
        if self.param is not None:
            return self.param.simulate(self.values(values), torque, tf, rtol=CHECK_RTOL, atol=CHECK_ATOL)[:, -1]
        m = self._model(dict(zip(self.keys, values)))
        return simulate(m, torque, tf, t_eval=np.array([0.0, tf]), rtol=CHECK_RTOL, atol=CHECK_ATOL).x[:, -1]

    def layout(self, values: tuple[float, ...]) -> ArmModel:
        """The point's model, or what of it the linear models and the coast need (its coordinates, input, length and
        tip values) where the parametric model stands for it."""
        if self.param is None:
            return self._model(dict(zip(self.keys, values)))
        if self.param.basis == "model":
            return self.meta
        m = self.meta
        return types.SimpleNamespace(n_dof=m.n_dof, n_states=m.n_states, i_q=m.i_q, i_theta=m.i_theta,
                                     rigid_base=m.rigid_base, input_matrix=m.input_matrix, params=m.params,
                                     tip_values=self.param.tip_values(self.values(values)))

    @staticmethod
    def _agrees(guess: tuple[NDArray, ...], exact: tuple[NDArray, ...]) -> bool:
        return all(np.abs(g - e).max() <= INTERPOLATION_TOLERANCE * max(np.abs(e).max(), 1e-300)
                   for g, e in zip(guess, exact))

    def _model(self, point: Mapping[str, float]) -> ArmModel:
        """The design model at the point (:meth:`RestToRest.range_model`), or the richer one: by
        :func:`~.verification.richer_model` (its basis chosen by the point's payload, as every verification's), or
        with ``same_basis`` in the design model's basis (the loop's prediction of the extra modes)."""
        m = self.problem.range_model(point)
        if not self.extra:
            return m
        if not self.same_basis or m.basis == ("payload" if m.params.has_payload else "clamped_free"):
            return richer_model(m, self.extra)
        top = max(m.modes)
        modes = tuple(sorted(set(m.modes) | set(range(top + 1, top + 1 + self.extra))))
        return m.cached(f"ocp.ranges.richer.{self.extra}", lambda: ArmModel(m.params, modes, basis=m.basis))

    def _interpolated(self, values: tuple[float, ...]) -> tuple[NDArray, ...]:
        """Tensor-product Lagrange interpolation of (M, D, K) over the nodes."""
        weights = []
        for ax, v in zip(self.axes, values):
            w = np.ones(ax.size)
            for i in range(ax.size):
                for j in range(ax.size):
                    if i != j:
                        w[i] *= (v - ax[j]) / (ax[i] - ax[j])
            weights.append(list(zip(ax, w)))
        out = None
        for combo in itertools.product(*weights):
            c = tuple(x for x, _ in combo)
            w = math.prod(wt for _, wt in combo)
            mats = self.nodes[c]
            out = [w * m for m in mats] if out is None else [o + w * m for o, m in zip(out, mats)]
        return tuple(out)

    def lin(self, values: tuple[float, ...]) -> _Lin:
        """The linear model at a point (values in the keys' order)."""
        if self.param is not None:
            return _lin_from(self.layout(values), *self.param.linear_matrices(self.values(values)))
        if self.interpolated:
            return _lin_from(self.meta, *self._interpolated(values))
        m = self._model(dict(zip(self.keys, values)))
        return m.cached("ocp.ranges.linear", lambda: _lin_from(m, *m.linear_matrices()))


@dataclasses.dataclass
class _Point:
    """One point of the range: the design model's linear terminal map, and the richer model's extra modes'."""

    values: tuple[float, ...]
    S: NDArray            # (2 n + 2, P) terminal (z, T, T') per unit jerk v
    target: NDArray       # (2 n,) the terminal state to reach (hub-fixed frame)
    Qr: NDArray           # (2 m, 2 n) modal tip amplitudes [um]
    S_ext: NDArray        # (2 n_r, P) the richer model's terminal state per unit v
    target_ext: NDArray   # (2 n_r,)
    Qr_ext: NDArray       # (2 m_e, 2 n_r) the extra modes' tip amplitudes [um]

    def residual(self, v: NDArray, delta: NDArray) -> NDArray:
        """The design model's terminal residual (2 n,) under v, the nonlinear remainder ``delta`` added."""
        return self.S[:-2] @ v + delta - self.target

    def amplitudes(self, v: NDArray, delta: NDArray) -> tuple[float, float]:
        """Predicted residual tip amplitude [m] of the design modes, and of the richer model's extra modes: each
        the sum over its modes' amplitudes (an upper bound of the largest tip deflection over the coast)."""
        return (_modal_sum(self.Qr @ self.residual(v, delta)),
                _modal_sum(self.Qr_ext @ (self.S_ext @ v - self.target_ext)) if self.Qr_ext.size else 0.0)


def range_intervals(model: ArmModel) -> int:
    """Torque pieces of a range design by default: single shooting's (:func:`~.shooting.linear_step.default_intervals`)
    on one or two modes, twice that on three or more.

    Measured (benchmarks/bench_robust_range.py): five modes, tip mass 0 ... 2 arm masses, 60 pieces stall at 1.1 um
    over the range and 120 hold 0.64 um on 11 points; one mode, EI +- 20 %, 60 pieces hold it on 5 points and 120
    let the least squares chase sub-nm gains with a torque that diverges.

    Parameters
    ----------
    model : ArmModel
        The design model.

    Returns
    -------
    int
    """
    base = default_intervals(model)
    return 2 * base if len(model.modes) >= 3 else base


def _same(problem: RestToRest, extra: int) -> bool:
    """Whether the richer model in the design model's basis is the verification's at every point (no payload)."""
    return problem.model.basis == "clamped_free" and "tip_mass" not in problem.robust_ranges and (
        not problem.model.params.has_payload)


def _modal_sum(a: NDArray) -> float:
    """Sum of the modes' amplitudes [m] from rows (positions, then rates) in um."""
    m = a.size // 2
    return float(np.sum(np.hypot(a[:m], a[m:]))) * 1e-6


# ----------------------------------------------------------------------------- the loop
class _RangeDesign:
    """One range design: the torque grid, the linear models over the search grid, the exchange loop."""

    def __init__(self, problem: RestToRest, *, options: SolverOptions, coast: float, richer_modes: int,
                 search_points: int | None, intervals: int | None = None) -> None:
        self.t0 = time.perf_counter()
        self.problem, self.options, self.coast, self.richer_modes = problem, options, coast, richer_modes
        model, tf = problem.model, problem.duration
        self.keys = tuple(problem.robust_ranges)
        self.P = intervals or range_intervals(model)
        self.knots = torque_knots(tf, self.P)
        self.h = np.diff(self.knots)
        self.u_n = jerk_unit(problem)
        Lt, Ld = _torque_maps(self.h)
        Hr, c = _objective(problem, self.h, Lt=Lt, Ld=Ld, u_n=self.u_n)
        if not np.any(c):
            Hr, c = _psd_sqrt(Hr.T @ Hr), np.zeros(self.P)
        self.Hr, self.c = Hr, c
        self.L, self.lower, self.upper = _bound_rows(problem, self.h, Lt=Lt, Ld=Ld, u_n=self.u_n)
        self.design = _Family(problem, 0)
        # the extra modes' prediction in the design model's basis (interpolated over the range); the check's richer
        # model is the verification's (its basis by each point's payload)
        self.rich = _Family(problem, richer_modes, same_basis=True) if richer_modes else None
        self.check_rich = (None if not richer_modes else self.rich if _same(problem, richer_modes)
                           else _Family(problem, richer_modes))
        n = max(1, len(self.keys))
        count = search_points or SEARCH_POINTS[min(n, len(SEARCH_POINTS)) - 1]
        self.search = [tuple(p.values()) for p in problem.range_grid(count)]
        nominal = tuple(problem.range_nominal(k) for k in self.keys)
        if nominal not in self.search:
            self.search.append(nominal)
        self.nominal = nominal
        self.points: dict[tuple[float, ...], _Point] = {}
        for v in self.search:
            self.points[v] = self._point(v)
        lo = np.array([r[0] for r in problem.robust_ranges.values()])
        hi = np.array([r[1] for r in problem.robust_ranges.values()])
        self.lo, self.span = lo, np.where(hi > lo, hi - lo, 1.0)
        self.anchors: dict[tuple[float, ...], NDArray] = {}     # point -> measured nonlinear remainder
        self._fit: tuple | None = None                          # the remainders' fit over the anchors
        self.ends: dict[tuple[float, ...], tuple[NDArray, NDArray]] = {}  # point -> (jerks, simulated end state)
        self.t_build = time.perf_counter() - self.t0

    def _point(self, values: tuple[float, ...]) -> _Point:
        problem, model = self.problem, self.problem.model
        lin = self.design.lin(values)
        S = _sensitivity(lin, self.h, spectral=True) * self.u_n
        target = _terminal(model, problem.x_final)
        if self.rich is not None:
            rich = self.rich.meta
            lr = self.rich.lin(values)
            S_ext = _sensitivity(lr, self.h, spectral=True)[:-2] * self.u_n
            x_final = np.zeros(rich.n_states)
            x_final[rich.i_theta] = problem.angle
            target_ext = _terminal(rich, x_final)
            f0 = lin.frequencies
            new = np.array([j for j, w in enumerate(lr.frequencies) if f0.size == 0 or np.min(np.abs(f0 - w)) > 0.1 * w],
                           int)
            m = lr.frequencies.size
            Qr_ext = lr.Qr[np.r_[new, m + new]]
        else:
            S_ext, target_ext, Qr_ext = np.zeros((0, self.P)), np.zeros(0), np.zeros((0, 0))
        return _Point(values=values, S=S, target=target, Qr=lin.Qr, S_ext=S_ext, target_ext=target_ext, Qr_ext=Qr_ext)

    # the nonlinear remainder
    def _torque(self, v: NDArray) -> PiecewiseQuadraticTorque:
        return PiecewiseQuadraticTorque(self.knots, 0.0, 0.0, v * self.u_n)

    def _simulate(self, values: tuple[float, ...], v: NDArray) -> NDArray:
        """The full design model at the point under v: its measured terminal state less the linear prediction
        (the state kept in ``ends`` for the check, with the torque it is of)."""
        x_end = self.design.end_state(values, self._torque(v), self.problem.duration)
        self.ends[values] = (v.copy(), x_end)
        z = _terminal(self.design.layout(values), x_end)
        return z - self.points[values].S[:-2] @ v

    def _measure(self, values: Sequence[tuple[float, ...]], v: NDArray) -> None:
        values = list(values)
        t_sim = time.perf_counter()
        if len(values) > 1:
            with ThreadPoolExecutor(2, thread_name_prefix="armocp-range") as pool:
                deltas = list(pool.map(lambda p: self._simulate(p, v), values))
        else:
            deltas = [self._simulate(p, v) for p in values]
        if self.options.verbose:             # the live log of --verbose, as single shooting's
            print(f"range design: simulated {len(values)} point(s) in {time.perf_counter() - t_sim:.2f} s",
                  file=sys.stderr, flush=True)
        self.anchors.update(zip(values, deltas))
        self._fit = None

    def _delta(self, values: tuple[float, ...]) -> NDArray:
        """The nonlinear remainder at a point, from the smooth fit over the anchors (:meth:`_deltas`)."""
        return self._deltas([values])[0]

    def _deltas(self, values: Sequence[tuple[float, ...]]) -> NDArray:
        """The nonlinear remainder at points, fitted over the anchors by a polynomial of the parameters (scaled to
        a unit box) by least squares: degree up to :data:`DELTA_DEGREE` (1 parameter) or 1 (several: measured on the
        box EI x tip mass, a quadratic fit let the loop diverge past 16 points, the affine one settles on 26), at
        most the anchors less one. A smooth fit, not an interpolation: remainders measured at the torques of earlier rounds
        differ a little from today's, and two neighbouring points given inconsistent remainders would ask the
        least squares for a torque large enough to part them by the small difference of their sensitivities."""
        keys = list(self.anchors)
        if self._fit is None or self._fit[0] != keys:
            D = np.array([self.anchors[k] for k in keys])
            X = (np.array(keys) - self.lo) / self.span
            degree = min(len(keys) - 1, DELTA_DEGREE if len(self.keys) == 1 else 1)
            powers = [c for d in range(degree + 1) for c in itertools.combinations_with_replacement(
                range(len(self.keys)), d)]
            F = np.column_stack([np.prod(X[:, list(c)], axis=1) for c in powers])
            coef = np.linalg.lstsq(F, D, rcond=None)[0]
            self._fit = (keys, powers, coef)
        _, powers, coef = self._fit
        Y = (np.array(values, dtype=float).reshape(len(values), -1) - self.lo) / self.span
        F = np.column_stack([np.prod(Y[:, list(c)], axis=1) for c in powers])
        return F @ coef

    # the design on the current points
    def _solve(self, design: list[tuple[float, ...]], v: NDArray) -> tuple[NDArray, str]:
        """The jerks of least objective plus the summed squared modal amplitudes of the design points (weight
        :data:`RANGE_WEIGHT`; the richer model's extra modes at each point too), the design model's rigid-body
        end conditions and T, T' at the end exact, the remainders fixed: single shooting's least-squares step
        (:class:`~.shooting.linear_step._Step`) from v."""
        pts = [self.points[p] for p in design]
        nominal = self.points[self.nominal]
        n = nominal.target.size // 2
        i_phi = self.problem.model.i_theta
        r = np.concatenate([nominal.residual(v, self._delta(self.nominal))]
                           + [pt.residual(v, self._delta(p)) for p, pt in zip(design, pts)]
                           + [pt.S_ext @ v - pt.target_ext for pt in pts] + [nominal.S[-2:] @ v])
        S = np.vstack([nominal.S[:-2]] + [pt.S[:-2] for pt in pts] + [pt.S_ext for pt in pts] + [nominal.S[-2:]])
        exact = np.array([i_phi, n + i_phi, S.shape[0] - 2, S.shape[0] - 1])
        w = math.sqrt(RANGE_WEIGHT)
        Qr = scipy.linalg.block_diag(np.zeros((0, 2 * n)), *[w * pt.Qr for pt in pts],
                                     *[w * pt.Qr_ext if pt.Qr_ext.size else np.zeros((0, pt.S_ext.shape[0]))
                                       for pt in pts])
        step = _Step(Hr=self.Hr, c=self.c, Qr=Qr, exact=exact, L=self.L, lower=self.lower, upper=self.upper)
        d, error = step.solve(v, r, S=S)
        return v + d, error

    def _predict(self, v: NDArray) -> tuple[NDArray, NDArray]:
        """Predicted residual [m] on the design modes and on the richer model (the extra modes added) at every
        search point."""
        deltas = self._deltas(self.search)
        out_d, out_r = np.empty(len(self.search)), np.empty(len(self.search))
        for i, p in enumerate(self.search):
            a_d, a_e = self.points[p].amplitudes(v, deltas[i])
            out_d[i], out_r[i] = a_d, a_d + a_e
        return out_d, out_r

    def _initial(self) -> list[tuple[float, ...]]:
        corners = [tuple(c) for c in itertools.product(*[sorted({lo, hi}) for lo, hi in
                                                         self.problem.robust_ranges.values()])]
        out = [self.nominal] + [c for c in corners if c != self.nominal]
        return list(dict.fromkeys(out))

    def run(self) -> tuple[NDArray, list[tuple[int, float, float]], list[tuple[float, ...]], Status, str]:
        """The exchange loop: (the jerks, the rounds, the design points, status, message)."""
        problem, tol = self.problem, self.problem.range_tolerance
        bar = RANGE_MARGIN * tol
        design = self._initial()
        v = np.zeros(self.P)
        self.anchors = {p: np.zeros(2 * problem.model.n_dof) for p in design}     # the linear design first
        self._fit = None
        v, error = self._solve(design, v)
        if error:
            return v, [], design, Status.FAILED, f"the first step's QP failed: {error}"
        self.anchors, self._fit = {}, None
        self._measure(design, v)
        rounds: list[tuple[int, float, float]] = []
        best = (math.inf, v, list(design))
        status, message, repeats = Status.NOT_CONVERGED, f"{RANGE_ROUNDS} rounds without the worst reaching the bar", 0
        for k in range(RANGE_ROUNDS):
            v, error = self._solve(design, v)
            if error:
                status, message = Status.FAILED, f"the QP of round {k + 1} failed: {error}"
                break
            worst = self._pick(self._worst(v), design, bar)
            self._measure(worst, v)                     # the worst points simulated at this torque
            fresh = set(worst)
            pred = self._worst(v)
            w_pred = float(np.max(pred))
            w_meas = max(self.points[p].amplitudes(v, self.anchors[p])[0] for p in worst)
            if w_pred <= bar and w_meas <= bar:
                # every anchor again at this torque: the remainders the prediction interpolates, all current
                self._measure([a for a in self.anchors if a not in fresh], v)
                fresh = set(self.anchors)
                pred = self._worst(v)
                w_pred = float(np.max(pred))
            rounds.append((len(design), w_pred, w_meas))
            if self.options.verbose:
                print(f"range design, round {k + 1}: {len(design)} points, predicted worst {w_pred:.3g} m, simulated "
                      f"worst {w_meas:.3g} m", file=sys.stderr, flush=True)
            if math.isfinite(best[0]) and min(w_pred, w_meas) > RANGE_DIVERGED * best[0]:
                status, message = Status.NOT_CONVERGED, (
                    f"the exchange loop diverged after {k + 1} rounds (predicted worst {w_pred:.3g} m, the best round's "
                    f"{best[0]:.3g} m): no torque of {self.P} pieces found that holds the range in "
                    f"{problem.duration:g} s; the best round's torque stands")
                break
            if max(w_pred, w_meas) < best[0]:
                best = (max(w_pred, w_meas), v, list(design))
            if w_pred <= bar and w_meas <= bar:
                status, message = Status.SOLVED, (f"the range design settled after {k + 1} rounds on {len(design)} "
                                                  f"points (predicted worst {w_pred:.3g} m)")
                best = (w_pred, v, list(design))
                break
            if time.perf_counter() - self.t0 > self.options.max_time:
                status, message = Status.TIME_LIMIT, (f"max_time = {self.options.max_time:g} s reached after {k + 1} "
                                                      "rounds")
                break
            new = [p for p in self._pick(pred, design, bar) if p not in design]
            if not new:
                repeats += 1
                if repeats >= 3:
                    status, message = Status.NOT_CONVERGED, (
                        f"the worst points are design points already after {k + 1} rounds: no torque of {self.P} "
                        f"pieces found that brings the range lower in {problem.duration:g} s")
                    break
                self._measure([a for a in design if a not in fresh], v)     # a re-solve with current remainders
                continue
            design += new
        if not math.isfinite(best[0]):          # no round measured every anchor at its torque: the last stands
            best = (math.inf, v, list(design))
        _, v, design = best
        if not np.array_equal(v, self.ends.get(self.nominal, (None,))[0]):
            self._measure(list(self.anchors), v)     # the check reuses the design model's end states at this torque
        return v, rounds, design, status, message

    def _pick(self, pred: NDArray, design: list[tuple[float, ...]], bar: float) -> list[tuple[float, ...]]:
        """The search points of the largest predicted residual: the worst, and up to RANGE_ADD - 1 more above
        the bar, each at least RANGE_SEPARATION (in the range scaled to a unit box) from those picked before."""
        order = np.argsort(pred)[::-1]
        picked: list[tuple[float, ...]] = []
        for i in order:
            if len(picked) >= RANGE_ADD or (picked and pred[i] <= bar):
                break
            p = self.search[int(i)]
            x = (np.array(p) - self.lo) / self.span
            if all(np.max(np.abs(x - (np.array(q) - self.lo) / self.span)) >= RANGE_SEPARATION for q in picked):
                picked.append(p)
        return picked

    def _worst(self, v: NDArray) -> NDArray:
        """The predicted residual [m] on the design modes at every search point."""
        return self._predict(v)[0]

    def _where(self, values: tuple[float, ...]) -> str:
        return ", ".join(f"{k} = {x:.4g}" for k, x in zip(self.keys, values))


def solve_range(problem: RestToRest, *, options: SolverOptions | None = None, coast: float = 5.0,
                richer_modes: int = 2, verify_result: bool = True, check_points: int | None = None,
                search_points: int | None = None, intervals: int | None = None) -> OcpResult:
    """A torque that holds ``problem.range_tolerance`` over ``problem.robust_ranges``, verified on a grid of them.

    Parameters
    ----------
    problem : RestToRest
        With ``robust_ranges``; from rest to rest, without path constraints.
    options : SolverOptions, optional
        ``max_time`` bounds the exchange loop.
    coast : float
        Coast of the verification [s].
    richer_modes : int
        Modes the richer model adds (its extra modes enter the design by their linear prediction).
    verify_result : bool
        Re-simulate the torque on the check grid.
    check_points : int, optional
        Points per axis of the check grid (default :meth:`RestToRest.range_grid`'s).
    search_points : int, optional
        Points per axis of the grid searched for the worst point (default :data:`SEARCH_POINTS`).
    intervals : int, optional
        Torque pieces (default :func:`range_intervals`).

    Returns
    -------
    OcpResult
        ``range_check`` the grid's verified residuals; ``verification`` and ``richer`` the design model's and the
        richer model's at the design model's value; ``stats["range_rounds"]`` per round (design points, predicted
        worst [m], simulated worst [m]); status ``solved`` when the check meets the bar on the design modes
        (whether or not the loop reached its own target, :data:`RANGE_MARGIN` x the bar), else ``not_converged``
        (``failed`` for a QP or simulation that failed) with the best worst case found and where.

    Raises
    ------
    InvalidArgument
        A problem without ranges, or with what a range design does not take.
    """
    if not problem.robust_ranges:
        raise InvalidArgument("robust_ranges={}: a range design needs a range; allowed: e.g. {'rigidity': (0.8, 1.2)}")
    _refuse(problem)
    options = options or SolverOptions()
    t0 = time.perf_counter()
    loop = _RangeDesign(problem, options=options, coast=coast, richer_modes=richer_modes, search_points=search_points,
                        intervals=intervals)
    try:
        v, rounds, design, status, message = loop.run()
    except IntegrationError as err:
        v, rounds, design = np.zeros(loop.P), [], loop._initial()
        status, message = Status.FAILED, f"a simulation of the range design failed: {err}"
    torque = loop._torque(v)
    tf = problem.duration
    t_solve = time.perf_counter() - t0
    stats = {"method": f"range design (exchange loop, single shooting's {loop.P} torque pieces)",
             "iterations": len(rounds), "construction_time": loop.t_build, "solve_time": t_solve - loop.t_build,
             "intervals": loop.P, "final_time": tf, "angle": problem.angle,
             "base_in_nlp": "flexible" if not problem.model.rigid_base else "rigid",
             "peak_torque": float(np.abs(torque(np.linspace(0.0, tf, 20 * loop.P + 1))).max()),
             "range_rounds": rounds}
    ver = rich_ver = None
    check = None
    rich_modes: tuple[int, ...] = ()
    if verify_result:
        t2 = time.perf_counter()
        check, ver, rich_ver, rich_modes = _check(loop, torque, v, design, coast=coast, points=check_points)
        stats["verification_time"] = time.perf_counter() - t2
        # the verified grid decides: the loop's own stop (RANGE_MARGIN x the bar, predicted) is only its target
        if check.met_design and status in (Status.SOLVED, Status.NOT_CONVERGED, Status.TIME_LIMIT):
            status = Status.SOLVED
        elif status == Status.SOLVED:
            status = Status.NOT_CONVERGED
        verdict = _verdict(check, status, problem, rich_modes)
        message = f"{message}; {verdict}" if message else verdict
    stats["range_time"] = time.perf_counter() - t0
    knots = loop.knots
    x = (np.array([np.interp(knots, ver.trajectory.t, row) for row in ver.trajectory.x]) if ver is not None
         else np.full((problem.model.n_states, knots.size), np.nan))
    robust = tuple(verify(dataclasses.replace(problem, model=m, robust_models=(), robust_ranges={}), torque, coast=coast)
                   for m in problem.robust_models) if verify_result else ()
    cost = 0.5 * float(np.sum((loop.Hr @ v + loop.c) ** 2))
    return OcpResult(status=status, message=message, cost=cost, torque=torque, t=knots, x=x, stats=stats,
                     verification=ver, robust=robust, richer=rich_ver, richer_modes=rich_modes, range_check=check)


def _where(check: RangeCheck, residual: NDArray) -> str:
    i = int(np.nanargmax(residual))
    return ", ".join(f"{k} = {x:.4g}" for k, x in zip(check.parameters, check.points[i]))


def _verdict(check: RangeCheck, status: Status, problem: RestToRest, rich_modes: tuple[int, ...]) -> str:
    """What the check found, in words: the worst residual and where, on the design modes and the richer model."""
    tol, tf = check.tolerance, problem.duration
    n = check.points.shape[0]
    design = f"{check.worst_design:.3g} m at {_where(check, check.residual)}"
    if status != Status.SOLVED:
        return (f"no torque found that holds the bar {tol:.3g} m over the range in {tf:g} s: the best worst-case "
                f"residual, verified at {n} points of the range, {check.worst:.3g} m at "
                + ", ".join(f"{k} = {x:.4g}" for k, x in check.worst_point.items())
                + f" (design modes {check.worst_design:.3g} m"
                + (f", richer model {check.worst_richer:.3g} m)" if rich_modes else ")"))
    text = f"verified at {n} points of the range: worst residual on the design modes {design}, within {tol:.3g} m"
    if rich_modes:
        modes = ", ".join(map(str, rich_modes))
        rich = f"{check.worst_richer:.3g} m at {_where(check, check.residual_richer)}"
        text += (f"; on the richer model (modes {modes}) {rich}" + ("" if check.met else
                 ", above the bar: the design modes do not hold it on the arm, design on more modes"))
    return text


def _refuse(problem: RestToRest) -> None:
    what = []
    if problem.constraints:
        what.append("path constraints")
    if not problem.from_rest or not problem.to_rest:
        what.append("a start or an end other than rest")
    if not problem.zero_end_torque:
        what.append("zero_end_torque=False")
    for k in ("vibration", "motor_energy", "time"):
        if problem.objective.get(k, 0.0):
            what.append(f"a {k!r} weight")
    if problem.model.formulation != "derived":
        what.append("the printed equations")
    if what:
        raise InvalidArgument(f"robust_ranges={problem.robust_ranges!r} with {', '.join(what)}: a range design takes a "
                              "fixed-time manoeuvre from rest to rest with torque and rate bounds and the effort, rate "
                              "and jerk weights; allowed: robust_ranges without those")


def _coast_residual(model: ArmModel, lin: _Lin, x_end: NDArray, *, coast: float, rate: float = 200.0) -> float:
    """The largest |tip deflection| [m] over the coast from the state ``x_end`` at the end of the manoeuvre, by
    the linearised free-hub arm (exact for the free vibration that an amplitude of um leaves: its geometric
    nonlinearity is of the order of the amplitude over the arm's length), sampled as :func:`armocp.report.replay`
    samples it (``rate`` per second, the end of the manoeuvre included)."""
    z = _terminal(model, x_end)
    steps = int(rate * coast)
    E = scipy.linalg.expm(lin.A * (1.0 / rate))
    c = np.zeros(z.size)
    c[model.i_q] = model.params.length * model.tip_values
    # the tip row propagated backwards: tip(t_k) = c' E^k z, k = 0 .. steps
    Z = np.empty((z.size, steps + 1))
    Z[:, 0] = z
    for k in range(steps):
        Z[:, k + 1] = E @ Z[:, k]
    return float(np.max(np.abs(c @ Z)))


def check_range(problem: RestToRest, torque: TorqueInput, *, points: int | None = None, richer_modes: int = 2,
                coast: float = 5.0) -> RangeCheck:
    """Any torque's residual over the ranges of a problem: what :func:`~armocp.ocp.solve_rest_to_rest` reports as
    ``range_check`` for its own, for another torque (a shaped one, a design on listed models).

    At each point of :meth:`RestToRest.range_grid`, the full model (the design modes; the richer model,
    :func:`~armocp.ocp.richer_model`) is simulated over the manoeuvre (CVODES at :data:`CHECK_RTOL`) and
    the largest |tip deflection| over the coast is taken from its end state by the linearised arm at that point
    (the free vibration of a residual of um is linear to the order of the amplitude over the arm's length), on the
    200 per second grid of :func:`armocp.report.replay` from the end of ``problem.duration``.

    Parameters
    ----------
    problem : RestToRest
        With ``robust_ranges``; its ``duration`` is where the coast starts.
    torque : TorqueInput
        The torque [N m], zero after ``problem.duration``.
    points : int, optional
        Points per axis (default :meth:`RestToRest.range_grid`'s).
    richer_modes : int
        Modes the richer model adds (0: the design modes only; ``residual_richer`` is then nan).
    coast : float
        Coast [s].

    Returns
    -------
    RangeCheck
        ``design_points`` empty.

    Raises
    ------
    InvalidArgument
        A problem without ``robust_ranges``.
    """
    if not problem.robust_ranges:
        raise InvalidArgument("robust_ranges={}: a range check needs a range; allowed: e.g. {'rigidity': (0.8, 1.2)}")
    design = _Family(problem, 0)
    rich = _Family(problem, richer_modes) if richer_modes else None
    res, res_r, grid = _grid_residuals(problem, torque, design, rich, points=points, coast=coast)
    keys = tuple(problem.robust_ranges)
    pts = np.array([[p[k] for k in keys] for p in grid])
    return RangeCheck.from_residuals(keys, pts, res, res_r, problem.range_tolerance, np.zeros((0, len(keys))))


def _grid_residuals(problem: RestToRest, torque: TorqueInput, design: _Family, rich: _Family | None, *,
                    points: int | None, coast: float,
                    ends: Callable[[tuple[float, ...]], NDArray | None] = lambda values: None
                    ) -> tuple[NDArray, NDArray, list[dict[str, float]]]:
    """The residuals [m] at every point of the check grid on the design modes and on the richer model (nan
    without one), and the grid; ``ends(values)`` a design model's end state already simulated with this torque."""
    tf = problem.duration
    grid = problem.range_grid(points)
    keys = tuple(problem.robust_ranges)

    def run(case: tuple[dict[str, float], bool]) -> float:
        point, is_rich = case
        values = tuple(point[k] for k in keys)
        family = rich if is_rich else design
        x_end = None if is_rich else ends(values)
        if x_end is None:
            x_end = family.end_state(values, torque, tf)
        return _coast_residual(family.layout(values), family.lin(values), x_end, coast=coast)

    cases = [(p, False) for p in grid] + ([(p, True) for p in grid] if rich is not None else [])
    with ThreadPoolExecutor(2, thread_name_prefix="armocp-range-check") as pool:
        out = list(pool.map(run, cases))
    n = len(grid)
    res = np.array(out[:n])
    res_r = np.array(out[n:]) if rich is not None else np.full(n, np.nan)
    return res, res_r, grid


def _check(loop: _RangeDesign, torque: PiecewiseQuadraticTorque, v: NDArray, design: list[tuple[float, ...]], *,
           coast: float, points: int | None) -> tuple[RangeCheck, object, object, tuple[int, ...]]:
    """The loop's torque checked over the range (:func:`_grid_residuals`, reusing the end states the loop simulated
    with it), and the full verification (:func:`~.verification.verify`, the coast simulated too) at the design
    model's value, on the design model and on the richer one."""
    problem = loop.problem
    keys = tuple(problem.robust_ranges)

    def ends(values: tuple[float, ...]) -> NDArray | None:
        end = loop.ends.get(values)
        return end[1] if end is not None and np.array_equal(end[0], v) else None

    plain = dataclasses.replace(problem, robust_models=(), robust_ranges={})
    with ThreadPoolExecutor(2, thread_name_prefix="armocp-range-verify") as pool:
        nominal = [pool.submit(verify, plain, torque, coast=coast)]
        if loop.check_rich is not None:
            nominal.append(pool.submit(verify, plain.on_model(loop.check_rich.meta), torque, coast=coast))
        res, res_r, grid = _grid_residuals(problem, torque, loop.design, loop.check_rich, points=points, coast=coast,
                                           ends=ends)
        vers = [f.result() for f in nominal]
    ver = vers[0]
    rich_ver = vers[1] if loop.check_rich is not None else None
    rich_modes = loop.check_rich.meta.modes if loop.check_rich is not None else ()
    pts = np.array([[p[k] for k in keys] for p in grid])
    check = RangeCheck.from_residuals(keys, pts, res, res_r, problem.range_tolerance, np.array(design))
    return check, ver, rich_ver, rich_modes
