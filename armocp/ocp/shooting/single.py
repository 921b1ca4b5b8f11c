"""Single shooting by Newton iterations: the torque on a coarse grid, the model integrated whole.

A rest-to-rest manoeuvre of the arm is nearly linear in the torque: the hub turns through a large
angle, but in the hub-fixed frame the equations depend on the rotation only through the small
centrifugal and Coriolis terms of the hub speed, and on the deflection only through the small
geometric nonlinearity. So the map from the torque to the terminal state is close to the one of
the linearised free-hub model at rest, which costs a matrix exponential to evaluate.

The method:

* the torque is the C1 piecewise quadratic of the collocation method (jerk u_k constant on each of
  P intervals, T(0), T'(0) = ``problem.initial_torque``), replayed exactly by :func:`armocp.simulate`
  from ``problem.x0``;
* the terminal state z(t_f) in the hub-fixed frame (base displacement r, s, hub angle phi, modal
  coordinates q, their rates, and T, T') is predicted by the linearised model, z = F + S u (F the free
  response from the start, S by the exact discretisation of the linear model with the jerk as input);
* each Newton iteration simulates the full model (every mode, the stiff base) with the current
  torque, measures the terminal residual r (against ``problem.x_final``) and solves the quadratic programme

      min  J(u + d) + w_v E(r + S d) / E_1um   s.t.  (phi, phi', T, T') of r + S d = 0,  bounds,

  where J is the manoeuvre's objective (the weights of effort, rate, jerk, normalised as in
  collocation) and E the vibration energy left at t_f (the linear model's 1/2 z^T diag(K, M) z,
  in units of the strain energy of a 1 um tip deflection). The rigid-body conditions are exact;
  the vibration energy is a stiff penalty (w_v = 1e10), so modes the coarse torque can hardly
  reach (the base at ~700 rad/s) cost no wild torque. S is refined by Broyden's rank-one update
  from each step's observed change of the residual (for a problem from rest without path constraints;
  see :class:`_SingleShooting`).
* path constraints and the "vibration" objective are sampled along each iterate's simulation on the
  verification's 1 ms grid and enter the programme as linearised rows (:mod:`.path`): bounds on the
  grid points near a bound, Gauss-Newton rows of the tip deflection. A programme that cannot meet the
  constraints is answered by a linear programme on the same rows: status ``infeasible``, naming each
  constraint and the tightest bound the linearised arm could meet. "motor_energy" is refused.

A robust design by the worst case (``robust_measure="worst"``) keeps the nominal model's stiff penalty and
rigid-body rows and minimises, beside J, the largest of the robust models' weighted energies,
``robust_weight`` E_j / E_1um as collocation's epigraph has it (E_j of the linearised model's flexible modes
at the terminal residual; E_1um the strain energy of a tip deflection of 1e-6 l): the step's programme is a
convex QCQP in the jerks, solved through its dual (:func:`~.linear_step._minimax`: weights on the models,
Newton's steps on the simplex, each a least-squares solve of the linear prediction, no simulation) to a
duality gap of 1e-10, where the active models' energies are equal. With ``robust_target`` (default 1e-7 m) the
largest energy costs :data:`~armocp.ocp.problem.ROBUST_TARGET_WEIGHT` more per unit of E_j / E_1um above the
target's, an exact penalty: the dual then also searches the weights' sum (from 1 to 1 + ROBUST_TARGET_WEIGHT /
``robust_weight``) at which the largest predicted energy is at the target, so that the worst model is driven to
the target rather than traded against J at ``robust_weight`` (a target out of reach even at that weight: the
least J within :data:`~.linear_step.FLOOR_MARGIN` of the least worst case), and the message says whether the best
iterate's worst case met it (within :data:`TARGET_MET`). With ``linear_modes`` each robust model's
richer model joins the worst case (its shared modes as the measured residual plus the difference of the two
linear predictions, its extra modes predicted), so the torque is robust on the arm, not only on the truncated
models. Between neighbouring listed models (the nominal and the robust ones) further richer models join the
worst case by their linear prediction alone (``SingleShooting.robust_between``, :func:`_between`: stiffness and
damping matrices interpolated between the neighbours'), so that the torque holds between the listed models and not
only at them; the default torque grid then resolves the modes they hold (:func:`_between_intervals`). One
simulation of every listed model per iteration, as for the sum.

The iterations stop when the nominal model's predicted residual tip amplitude and hub-angle error are
at the verification's floor (1 nm, 1e-9 rad) with every path constraint met on the grid (within
:data:`~.path.SETTLED_VIOLATION` of its bound), or stop improving. A robust design's summed residuals
cannot all vanish: there the iterations stop when the objective itself (effort plus the weighted
residuals of every model, what each step minimises) changes by less than ``ROBUST_SETTLED`` (1e-3) of
itself with the hub angle within ``ROBUST_ANGLE``, and the torque returned is the iterate with the
smallest objective (not the one best for the nominal model alone). By the worst case the objective is J plus
the largest energy (the nominal model's penalty only above the settled residual), and the iterations also
wait for the worst model's residual to change by less than ``WORST_SETTLED`` (1 %) of itself; the message
names the active models and the worst residual verified on the robust models.

The residual is measured, never modelled: the last iteration's simulation is the full model's, and
the result is verified by re-simulation at rtol 1e-10 like every other method's. The NLP is tiny
(P variables) and its cost does not grow with the highest mode; each iteration costs one
simulation of the full model per model (nominal and robust).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ... import _validate
from ...errors import IntegrationError, InvalidArgument, InvalidType
from ...inputs import PiecewiseQuadraticTorque
from ...model import ArmModel
from ...simulation import simulate
from ..constraints import CONSTRAINT_TOLERANCE
from ..options import SolverOptions
from ..problem import ROBUST_TARGET_WEIGHT, RestToRest, SingleShooting
from ..result import OcpResult, Status, Verification
from ..verification import richer_model, verify
from .linear_step import (
    VIBRATION_WEIGHT,
    _bound_rows,
    _by_name,
    _free_response,
    _Linear,
    _linear,
    _objective,
    _psd_sqrt,
    _SampleSensitivity,
    _sensitivity,
    _start,
    _Step,
    _terminal,
    _torque_maps,
    _trajectory_sensitivity,
    default_intervals,
    jerk_unit,
    linear_feasible,
    torque_knots,
)
from .path import SETTLED_VIOLATION, _hub_frame, _Sampled, hub_system, tightest

__all__ = ["solve_single_shooting"]

#: the iterations stop when the predicted residual tip amplitude [um] and angle error [rad] are below these
#: (1 nm and 1e-9 rad: the accuracy of the verification itself, RESIDUAL_FLOOR)
SETTLED_AMPLITUDE, SETTLED_ANGLE = 1e-3, 1e-9
#: [m] a residual that stops decreasing above this is not the integrator's floor: the iterations failed
STALL_AMPLITUDE = 1e-7
#: when the iterations stop improving (two without a better one, or from the fourth on less than halving)
#: with the best residual tip amplitude above RELINEARISE_AMPLITUDE [m] (ten times the settled one, above the
#: integrator's floor), they go on from the best iterate with sensitivities linearised along its trajectory,
#: at most RELINEARISATIONS times (a single model: robust designs do not)
RELINEARISATIONS, RELINEARISE_AMPLITUDE = 3, 1e-8
#: robust designs: the iterations stop when the objective (torque effort + weighted residuals of every model)
#: changes by less than this fraction of itself in one iteration, with the hub angle within ROBUST_ANGLE [rad]
ROBUST_SETTLED, ROBUST_ANGLE = 1e-3, 1e-8
#: by the worst case: the iterations stop when the worst robust model's residual (the amplitude its weighted energy
#: stands for, [m]) changes by less than this fraction of itself, or by less than WORST_FLOOR [m] (the integrator's
#: accuracy), with the objective settled as above
WORST_SETTLED, WORST_FLOOR = 1e-2, 1e-9
#: the message names the robust models whose energy is within this fraction of the largest (the active ones)
WORST_ACTIVE = 0.05
#: a worst case within this factor of ``robust_target`` has met it (the iterations settle the worst to WORST_SETTLED)
TARGET_MET = 1.05
#: by the worst case with ``linear_modes``: richer models between neighbouring listed ones (:func:`_between`) so many
#: that no mode the torque reaches (tip amplitude per unit jerk at least BETWEEN_GAIN of the largest mode's) moves
#: by more than BETWEEN_SPACING pi / t_f in frequency from one to the next, at most BETWEEN_MAX between two (a
#: mode's residual varies with its frequency on the scale 2 pi / t_f, the spacing of the torque spectrum's lobes)
BETWEEN_SPACING, BETWEEN_GAIN, BETWEEN_MAX = 1.0, 1e-2, 32
#: their default torque pieces: the grid's Nyquist frequency BETWEEN_PIECES times the highest reached mode's
#: frequency (measured on one mode over EI x 0.8 ... 1.2, mode 2 up to 56.6 rad/s: 90 pieces, a ratio of 1.0,
#: leave 1.2 um at robust_weight 100; 120 pieces, 1.33, 0.64 um), at most BETWEEN_MAX_PIECES
BETWEEN_PIECES, BETWEEN_MAX_PIECES = 4.0 / 3.0, 400
#: with a "vibration" weight the iterations also wait for its value to change by less than this fraction of itself
VIBRATION_SETTLED = 1e-3


def solve_single_shooting(problem: RestToRest, method: SingleShooting | None = None, *,
                          options: SolverOptions | None = None, coast: float = 5.0,
                          initial_guess: object = None, verify_result: bool = True) -> OcpResult:
    """Solve a fixed-time rest-to-rest problem by single shooting with Newton iterations (see the module).

    Parameters
    ----------
    problem : RestToRest
        A fixed-time problem (``free_time=False``), nominal model and optional robust models (their
        terminal vibration energies enter the objective with ``robust_weight``, summed or by the worst case,
        ``robust_measure``, the worst driven to ``robust_target``); its path constraints (on the nominal
        model), start and end states, start torque and the "vibration" weight.
    method : SingleShooting, optional
        Torque grid, iteration limit and integrator tolerance.
    options : SolverOptions, optional
        ``max_time`` bounds the wall time of the iterations; ``verbose`` prints one line per iteration on stderr.
    coast : float
        Coast of the verification [s].
    initial_guess : None
        Not used (the first iterate is the linear model's optimum); accepted for a common signature.
    verify_result : bool
        Re-simulate the torque at rtol 1e-10 over the manoeuvre and the coast.

    Returns
    -------
    OcpResult
        ``stats["shooting"]`` lists, per iteration, (predicted residual tip amplitude [m], angle error [rad]);
        ``stats["relinearised"]`` the iterations after which the sensitivities were linearised along the
        best iterate's trajectory; with path constraints ``stats["shooting_constraint_excess"]`` the largest
        excess over a bound per iteration (relative to the bound, on the 1 ms grid); by the worst case
        ``stats["worst_case_residual"]`` the residual the best iterate's largest robust energy stands for [m],
        ``stats["robust_target"]`` and ``stats["robust_target_met"]``. An iterate the integrator
        cannot follow ends the solve with status ``failed`` and a message that says where (not an exception);
        constraints the linearised arm cannot meet end it ``infeasible``, the message naming each and the
        tightest bound it could meet.

    Raises
    ------
    InvalidType
        ``problem`` is not a RestToRest.
    InvalidArgument
        A free-time problem, ``zero_end_torque=False`` or a "motor_energy" weight (use Collocation).
    """
    if not isinstance(problem, RestToRest):
        raise InvalidType(f"problem must be a RestToRest, got {type(problem).__name__}")
    if problem.free_time:
        raise InvalidArgument("free_time=True: single shooting solves fixed-time problems; use "
                              "minimum_time(...) or Collocation()")
    if not problem.zero_end_torque:
        raise InvalidArgument("zero_end_torque=False: single shooting's torque is zero with zero rate at both ends; "
                              "use Collocation() for a torque free at the ends")
    if problem.objective.get("motor_energy", 0.0):
        raise InvalidArgument(f"objective['motor_energy']={problem.objective['motor_energy']!r}: single shooting cannot "
                              "weigh the motor's energy (int max(T theta', 0) dt is not smooth); use Collocation()")
    method = method or SingleShooting()
    options = options or SolverOptions()
    coast = _validate.positive("coast", coast, unit="s")
    try:
        return _SingleShooting(problem, method, options=options).run(coast=coast, verify_result=verify_result)
    except IntegrationError as err:         # an iterate the integrator cannot follow: a status, not a raise
        knots = torque_knots(problem.duration, method.intervals or default_intervals(problem.model))
        return _unsolved(problem, knots, status=Status.FAILED, elapsed=0.0, message=(
            f"single shooting stopped: the simulation of an iterate failed at t = {err.t_reached:.6g} s of "
            f"{problem.duration:g} s ({err.cause}); for a manoeuvre this short or this violent try a longer duration "
            "or Collocation()"))


class _SingleShooting:
    """One solve by single shooting: the torque grid, the linear models, the stacked system and the iterations.

    Built from the problem (:meth:`__init__`: the grid and its maps, each model's linearisation, the step's
    quadratic programme), then :meth:`run`: the first step from the linear model at rest
    (:meth:`_first_step`), the Newton iterations (:meth:`_iterate`: :meth:`_measure` an iterate,
    :meth:`_settled`, :meth:`_relinearise` when the linearisation at rest stops predicting, :meth:`_stalled`,
    :meth:`_limit`, :meth:`_newton_step`) and the verified result (:meth:`_result`).

    The stacked system: the residuals of every model (nominal first, then the robust ones), then the
    extra modes' linear prediction (with path constraints or a start that is not rest, then the design
    model's linear prediction too: :meth:`_shared_mode_rows`), then T and T' at the end; its sensitivities S
    follow the same rows. What is sampled along the trajectory (path constraints, the vibration objective) is
    :attr:`path` (:class:`~.path._Sampled`), its sensitivities :attr:`sens` (the design model's state on the
    1 ms grid per unit jerk).
    """

    def __init__(self, problem: RestToRest, method: SingleShooting, *, options: SolverOptions) -> None:
        self.problem, self.method, self.options = problem, method, options
        self.t_start = time.perf_counter()
        model, tf = problem.model, problem.duration
        # the torque grid: jerks v per unit u_n on P pieces, and the maps to T, T' at the knots
        self.P = method.intervals or default_intervals(model)
        worst_between = (len(problem.models) > 1 and problem.robust_measure == "worst" and method.linear_modes
                         and method.robust_between != 0)
        if worst_between and method.intervals is None:
            self.P = _between_intervals([richer_model(m, method.linear_modes) for m in problem.models], tf, self.P,
                                        count=method.robust_between)
        self.knots = torque_knots(tf, self.P)
        self.h = np.diff(self.knots)
        self.u_n = jerk_unit(problem)
        self.T0, self.dT0 = problem.initial_torque
        self.Lt, self.Ld = _torque_maps(self.h)
        Hr, c = _objective(problem, self.h, Lt=self.Lt, Ld=self.Ld, u_n=self.u_n)
        if not np.any(c):       # no offset (a start without torque): the square root of the Hessian, P rows
            Hr, c = _psd_sqrt(Hr.T @ Hr), np.zeros(self.P)
        L, lower, upper = _bound_rows(problem, self.h, Lt=self.Lt, Ld=self.Ld, u_n=self.u_n)
        # the linear models: each model's sensitivities (per unit v), free response from the start and target
        # (hub-fixed frame), the extra modes' prediction
        self.models = problem.models
        self.robust = len(self.models) > 1
        self.lins = [_linear(m) for m in self.models]
        self.Ss = [_sensitivity(lin, self.h) * self.u_n for lin in self.lins]
        x_final = problem.x_final
        self.targets = [np.r_[_terminal(m, _by_name(x_final, model, m)), 0.0, 0.0] for m in self.models]
        self.free = [_free_response(lin, _start(problem, m), tf) for lin, m in zip(self.lins, self.models)]
        self.x0s = [problem.on_model(m).x0 if problem.start is not None and m is not model else
                    _by_name(problem.x0, model, m) for m in self.models]      # a start by a torque: each model's own
        self.lin0 = lin0 = self.lins[0]
        self.S_ext, Qr_ext, _, self.target_ext = _extra_modes(problem, self.h, extra=method.linear_modes,
                                                              u_n=self.u_n, lin0=lin0)
        # the stacked system's step: the robust models' residuals join the nominal one's, weighted; the rigid-body
        # conditions and T, T' at the end exact
        # (by the worst case the robust models' rows carry no least-squares weight: their energies enter the step's
        # minimax, :meth:`_worst_rows`)
        self.worst = self.robust and problem.robust_measure == "worst"
        weights = ([math.sqrt(VIBRATION_WEIGHT)]
                   + [0.0 if self.worst else math.sqrt(VIBRATION_WEIGHT * problem.robust_weight)] * (len(self.models) - 1))
        exact = np.array([lin0.i_phi, lin0.n + lin0.i_phi, 2 * lin0.n, 2 * lin0.n + 1])
        exact[2:] = sum(2 * m.n_dof for m in self.models) + self.S_ext.shape[0] + np.array([0, 1])
        Qr = scipy.linalg.block_diag(*[w * lin.Qr for w, lin in zip(weights, self.lins)], weights[0] * Qr_ext)
        # by the worst case (with linear_modes), each robust model's energy is its richer model's (:meth:`_worst_rows`):
        # a torque robust on the design modes alone excites a richer model's modes off its nominal frequencies (designed
        # on one mode over EI x 0.8 ... 1.2, 0.41 mm at EI x 0.8 on three modes); their linear predictions join the
        # extra block after the design model's
        self.worst_ext: list[tuple[_Linear, _Linear, int, NDArray]] = []  # (design, richer linear, ext row, cols)
        #: (the nearer listed model, the two neighbours with their weights, the linear model between them, ext row, cols)
        self.worst_between: list[tuple[int, tuple[tuple[int, float], ...], _Linear, int, NDArray]] = []
        self.d_rows: dict[int, int] = {}
        if self.worst and method.linear_modes:
            n_cols = Qr.shape[1]
            row = self.S_ext.shape[0]
            for m, lin, S_j in zip(self.models[1:], self.lins[1:], self.Ss[1:]):
                rich = richer_model(m, method.linear_modes)
                lin_r = _linear(rich)
                S_r = _sensitivity(lin_r, self.h)[:-2] * self.u_n
                S_d = S_j[:-2].copy()                      # the robust model's own linear prediction
                t_r = (_terminal(rich, _by_name(x_final, model, rich))
                       - _free_response(lin_r, _start(problem, rich), tf)[:-2])
                t_d = _terminal(m, _by_name(x_final, model, m)) - _free_response(lin, _start(problem, m), tf)[:-2]
                self.S_ext = np.vstack([self.S_ext, S_r, S_d])
                self.target_ext = np.r_[self.target_ext, t_r, t_d]
                self.worst_ext.append((lin, lin_r, row, _cols_by_name(m, rich)))
                row += S_r.shape[0] + S_d.shape[0]
            # between neighbouring listed models, richer models in between (:func:`_between`): each joins the worst
            # case as a listed model's richer one does, its shared modes from both neighbours' measured residuals less
            # their design models' linear predictions, weighted by the distance (the nonlinear remainder interpolated;
            # the nominal model's prediction joins the extra block for it)
            d_rows = {j + 1: ext + 2 * richer_model(self.models[j + 1], method.linear_modes).n_dof
                      for j, (_, _, ext, _) in enumerate(self.worst_ext)}
            listed = [richer_model(m, method.linear_modes) for m in self.models]
            for a, b, frac, lin_v in _between(listed, self.h, tf, count=method.robust_between) if worst_between else ():
                if 0 in (a, b) and 0 not in d_rows:        # the nominal model's linear prediction
                    d_rows[0] = row
                    self.S_ext = np.vstack([self.S_ext, self.Ss[0][:-2]])
                    self.target_ext = np.r_[self.target_ext, self.targets[0][:-2] - self.free[0][:-2]]
                    row += 2 * self.models[0].n_dof
                rich = listed[a]
                t_v = (_terminal(rich, _by_name(x_final, model, rich))
                       - _free_response(lin_v, _start(problem, rich), tf)[:-2])
                self.S_ext = np.vstack([self.S_ext, _sensitivity(lin_v, self.h, spectral=True)[:-2] * self.u_n])
                self.target_ext = np.r_[self.target_ext, t_v]
                near = a if frac <= 0.5 else b
                self.worst_between.append((near, ((a, 1.0 - frac), (b, frac)), lin_v, row,
                                           _cols_by_name(self.models[a], rich)))
                row += 2 * rich.n_dof
            self.d_rows = d_rows
            Qr = np.hstack([Qr, np.zeros((Qr.shape[0], self.S_ext.shape[0] - (n_cols - sum(2 * m.n_dof
                                                                                            for m in self.models))))])
        # a torque shaped by path constraints excites the design modes harder, and a start mid-manoeuvre is a state
        # of the design model's modes: a richer model's modes differ from them (truncation), so its shared modes are
        # brought to rest as well, predicted as the design model's measured residual plus the difference of the two
        # linear models. These rows couple the residual to the richer model's near-cancelling linear prediction,
        # and Broyden's updates of S (learnt from steps along the valleys that coupling leaves) then did more harm
        # than good (measured: from the paper's state at 2.5 s, 4e-9 m then 6e-7 m with them, 1.4e-9 m then 3e-10 m
        # without); S stays the linear model's, relinearised along the trajectory if the iterations stall
        self.broyden = not self.worst
        if (problem.constraints or not problem.from_rest) and self.S_ext.shape[0] and not self.robust:
            Qr = self._shared_mode_rows(Qr, weights[0])
            self.broyden = False
        exact[2:] = sum(2 * m.n_dof for m in self.models) + self.S_ext.shape[0] + np.array([0, 1])
        # by the worst case with a target: the largest weighted energy above the target's (robust_weight E_1um's
        # multiple at the target's amplitude) costs ROBUST_TARGET_WEIGHT more per unit of E / E_1um
        self.target = problem.robust_target if self.worst else None
        target_energy = (math.inf if self.target is None else
                         problem.robust_weight * (self.target / (1e-6 * model.params.length)) ** 2)
        self.step = _Step(Hr=Hr, c=c, Qr=Qr, exact=exact, L=L, lower=lower, upper=upper,
                          worst=self._worst_rows(Qr.shape[1]) if self.worst else (), worst_target=target_energy,
                          worst_cap=1.0 + ROBUST_TARGET_WEIGHT / problem.robust_weight)
        # what is sampled along the trajectory (path constraints, the vibration objective), and the sensitivities
        # of the design model's state on its grid (the model at rest, hub-fixed frame; along a trajectory after a
        # relinearisation)
        self.path = _Sampled(problem, self.knots, u_n=self.u_n)
        self.sens: _SampleSensitivity | None = None
        self.frame = "hub"
        if self.path.active:
            self.sens = _SampleSensitivity(lambda k: (lin0.A, lin0.B[:, 0]), self.knots, self.path.grid,
                                           _start(problem), constant=True)
        self.t_build = time.perf_counter() - self.t_start
        # the iterations: the current iterate v, its stacked residual r, the sensitivities S, the last step d; the
        # best iterate so far; the history; the iterate's simulation on the grid (x, T, T') when sampled
        self.v = np.zeros(self.P)
        self.r = self.S = self.d = self.best_v = self.best_r = np.zeros(0)
        self.qp_error, self.stepped = "", False
        self.best, self.worse, self.iterations = math.inf, 0, 0
        self.history: list[tuple[float, float]] = []
        self.objectives: list[float] = []
        self.worst_residuals: list[float] = []
        self.relinearised: list[int] = []
        self.violations: list[float] = []
        self.vibration_costs: list[float] = []
        self.sampled: tuple[NDArray, NDArray, NDArray] | None = None
        self.best_sampled: tuple[NDArray, NDArray, NDArray] | None = None
        self.infeasible = ""
        self.t_solve0 = self.t_start

    def _worst_rows(self, n_cols: int) -> tuple[NDArray, ...]:
        """Per robust model, W_j over the stacked residual's first ``n_cols`` rows with 1/2 |W_j r|^2 =
        ``robust_weight`` E_j / E_1um,j.

        E_j is the energy of the model's flexible modes at its terminal residual z_j (its linearised model's modes,
        hub-fixed frame; the rigid body holds none, its angular momentum being the nominal model's, zero). With
        ``linear_modes`` each robust model has a second matrix after it, its richer model's energy: each mode the
        robust model shares (the nearest frequency within 10 %) as its measured residual plus the difference of the
        two linear predictions (the measured nonlinearity kept), the others as predicted; the worst case is then over
        the robust models and their richer models. E_1um,j is the strain energy of the model's first modal
        coordinate at a tip deflection of 1e-6 l (the problem's unit, as collocation's).
        """
        out, row0 = [], 2 * self.models[0].n_dof
        n_z = sum(2 * m.n_dof for m in self.models)
        blocks, scales = [slice(0, row0)], [self._energy_scale(self.models[0])]
        for j, (m, lin) in enumerate(zip(self.models[1:], self.lins[1:])):
            scale = self._energy_scale(m)
            block = slice(row0, row0 + 2 * m.n_dof)
            blocks.append(block)
            scales.append(scale)
            row0 += 2 * m.n_dof
            W = np.zeros((lin.Er.shape[0], n_cols))
            W[:, block] = scale * lin.Er
            out.append(W)
            if not self.worst_ext:
                continue
            _, lin_r, ext, cols = self.worst_ext[j]
            out.append(_richer_rows(((lin, block, n_z + ext + lin_r.Er.shape[1], 1.0),), lin_r, at_r=n_z + ext,
                                    cols=cols, scale=scale, n_cols=n_cols))
        for near, anchors, lin_v, ext, cols in self.worst_between:
            out.append(_richer_rows(tuple((self.lins[k], blocks[k], n_z + self.d_rows[k], wt) for k, wt in anchors),
                                    lin_v, at_r=n_z + ext, cols=cols, scale=scales[near], n_cols=n_cols))
        return tuple(out)

    def _energy_scale(self, m: ArmModel) -> float:
        """sqrt(``robust_weight`` / E_1um) of model m (E_1um the strain energy of its first modal coordinate at a
        tip deflection of 1e-6 l)."""
        x = np.zeros(m.n_states)
        x[m.i_q.start] = 1e-6 / m.tip_values[0]
        return math.sqrt(self.problem.robust_weight / float(m.energy(x)))

    def _shared_mode_rows(self, Qr: NDArray, weight: float) -> NDArray:
        """``Qr`` with rows for the modes the richer model shares with the design model (see :meth:`__init__`);
        the extra block grows by the design model's linear prediction (rows of the richer one, then its own)."""
        problem, model, lin0 = self.problem, self.problem.model, self.lin0
        rich = richer_model(model, self.method.linear_modes)
        lin_r = _linear(rich)
        n2d, n2r = 2 * model.n_dof, 2 * rich.n_dof
        S_d = _sensitivity(lin0, self.h)[:-2] * self.u_n
        free_d = _free_response(lin0, _start(problem), problem.duration)[:-2]
        target_d = _terminal(model, problem.x_final) - free_d
        self.S_ext = np.vstack([self.S_ext, S_d])
        self.target_ext = np.r_[self.target_ext, target_d]
        # columns: the design block, then the extra block (richer, then the design's linear prediction)
        i_ext = Qr.shape[1] - n2r
        cols = np.array([rich.state_names.index(nm) for nm in model.state_names])
        cols = np.r_[cols, rich.n_dof + cols][:n2d]
        n_r, n_d = lin_r.frequencies.size, lin0.frequencies.size
        rows = []
        for m, w in enumerate(lin_r.frequencies):
            k = int(np.argmin(np.abs(lin0.frequencies - w))) if n_d else -1
            if k < 0 or abs(lin0.frequencies[k] - w) > 0.1 * w:
                continue
            for part in (0, 1):                            # the modal position and rate rows
                qr, qd = lin_r.Qr[part * n_r + m], lin0.Qr[part * n_d + k]
                sign = 1.0 if float(qr[cols] @ qd) >= 0 else -1.0
                row = np.zeros(Qr.shape[1] + n2d)
                row[:n2d] = sign * qd                      # the design model's measured residual
                row[i_ext:i_ext + n2r] = qr                # the richer model's linear prediction
                row[i_ext + n2r:] = -sign * qd             # less the design model's
                rows.append(weight * row)
        Qr = np.hstack([Qr, np.zeros((Qr.shape[0], n2d))])
        return np.vstack([Qr] + rows) if rows else Qr

    def run(self, *, coast: float, verify_result: bool) -> OcpResult:
        """The solve: the first step, the iterations, the verified result."""
        self.t_solve0 = time.perf_counter()
        unsolved = self._first_step()
        if unsolved is not None:
            return unsolved
        status, message = self._iterate()
        return self._result(status, message, coast=coast, verify_result=verify_result)

    # the stacked system
    def _torque(self, v: NDArray) -> PiecewiseQuadraticTorque:
        return PiecewiseQuadraticTorque(self.knots, self.T0, self.dT0, v * self.u_n)

    def _end_torque(self, v: NDArray) -> NDArray:
        """T and T' at t_f under the jerks v."""
        tf = self.problem.duration
        return np.array([self.T0 + self.dT0 * tf + self.Lt[-1] @ v * self.u_n, self.dT0 + self.Ld[-1] @ v * self.u_n])

    def _residuals(self, v: NDArray) -> list[NDArray]:
        """Each model's terminal residual (hub-fixed frame; then T, T' at the end) under the torque v, simulated
        (the design model's on the grid of what is sampled, kept in ``sampled``)."""
        torque = self._torque(v)
        tf, rtol = self.problem.duration, self.method.rtol
        out = []
        for j, (m, zt, x0) in enumerate(zip(self.models, self.targets, self.x0s)):
            grid = self.path.grid if j == 0 and self.path.active else np.array([0.0, tf])
            tr = simulate(m, torque, tf, t_eval=grid, x0=x0, rtol=rtol, atol=rtol * 1e-3)
            if j == 0 and self.path.active:
                t = tr.t
                self.sampled = (tr.x, np.asarray(torque(t), dtype=float), np.asarray(torque.rate(t), dtype=float))
            z = _terminal(m, tr.x[:, -1])
            out.append(np.r_[z - zt[:-2], self._end_torque(v)])
        return out

    def _stacked(self, rs: list[NDArray], v: NDArray) -> NDArray:
        """One residual: every model's, then the extra modes' linear prediction at v, then T, T' at the end."""
        return np.concatenate([rs[0][:-2]] + [ri[:-2] for ri in rs[1:]] + [self.S_ext @ v - self.target_ext, rs[0][-2:]])

    def _stacked_sensitivities(self) -> NDArray:
        """The sensitivities of :meth:`_stacked`'s rows (per unit v)."""
        return np.vstack([self.Ss[0][:-2]] + [Si[:-2] for Si in self.Ss[1:]] + [self.S_ext, self.Ss[0][-2:]])

    def _amplitude(self, rs: list[NDArray]) -> float:
        """Residual tip amplitude of the nominal model's flexible modes (root-sum-square) [um], predicted
        from its terminal state by the linear model."""
        return float(np.linalg.norm(self.lin0.Qr @ rs[0][:-2]))

    # the steps
    def _first_step(self) -> OcpResult | None:
        """The linear model's optimum from the start (its free response, then the jerks); with constraints or a
        vibration objective, a second step from there on the linear model's prediction along the manoeuvre; a
        result (infeasible, or not shown feasible) if there is none."""
        problem, tf, P = self.problem, self.problem.duration, self.P
        rs0 = [np.r_[f[:-2] - zt[:-2], f[-2:]] for f, zt in zip(self.free, self.targets)]   # z = free + S v
        self.r = self._stacked(rs0, self.v)
        self.S = self._stacked_sensitivities()
        rotation = problem.rotation
        bang_bang = 2 * math.sqrt(abs(rotation) * problem.model.params.rigid_inertia / problem.torque_bound)
        infeasible = (f"turning {math.degrees(rotation):.4g} deg in {tf:g} s at rest at both ends is not possible "
                      f"within |T| <= {problem.torque_bound:g} N m, |T'| <= {problem.rate_bound:g} N m/s")
        if problem.from_rest and problem.to_rest and tf < bang_bang:   # even the rigid arm's bang-bang is too slow
            return _unsolved(problem, self.knots, status=Status.INFEASIBLE, elapsed=time.perf_counter() - self.t_start,
                             message=f"{infeasible}: the rigid arm needs at least {bang_bang:.4g} s (bang-bang); raise "
                                     "the bounds or the duration")
        d, qp_error = self.step.solve(self.v, self.r, S=self.S)
        if qp_error and self.worst and not self.step.L.shape[0]:    # no bounds: a failure of the step, not an answer
            return _unsolved(problem, self.knots, status=Status.FAILED, elapsed=time.perf_counter() - self.t_start,
                             message=f"the first step failed: {qp_error}")
        if qp_error:
            if not self.robust and linear_feasible(problem, self.method):
                # the stacked QP (with the extra modes' rows) failed where the design model's own has a solution:
                # not a proof that the manoeuvre is impossible
                res = _unsolved(problem, self.knots, status=Status.NOT_CONVERGED,
                                elapsed=time.perf_counter() - self.t_start, message=(
                                    f"the first step's QP failed ({qp_error}), but the linearised arm has a torque of {P} "
                                    f"pieces within |T| <= {problem.torque_bound:g} N m, |T'| <= {problem.rate_bound:g} "
                                    "N m/s that ends at rest: not shown impossible; try Collocation() or another number "
                                    "of torque pieces"))
                return dataclasses.replace(res, stats={**res.stats, "local_infeasibility": True})
            return _unsolved(problem, self.knots, status=Status.INFEASIBLE, elapsed=time.perf_counter() - self.t_start,
                             message=f"{infeasible} with a torque of {P} pieces (the linearised model's problem has no "
                                     f"solution: {qp_error}); raise the bounds, the duration or the torque pieces")
        if self.path.active:
            # the linear model's prediction along the manoeuvre at the linear optimum, its rows at every coarse point
            r1 = self.r + self.S @ d
            v1 = self.v + d
            rows, ls, values = self.path.rows(self.sens, v=v1)
            # the linear model at rest predicts the arm's deflection and speed, not what the hub speed does to the
            # base (a centrifugal load, quadratic in it): a verdict of infeasibility waits for the first iterate's
            # own rows (:meth:`_newton_step`)
            if not self._infeasibility(v1, r1, rows, values, verdict_only=True):
                d2, qp_error = self.step.solve(v1, r1, S=self.S, rows=rows, ls=ls)
                if not qp_error:
                    d = d + d2
        self.v = self.v + d
        self.d, self.stepped = d, False
        self.best, self.best_v, self.best_r, self.worse = math.inf, self.v, self.r, 0
        return None

    def _infeasibility(self, v: NDArray, r: NDArray, rows: tuple[NDArray, NDArray, NDArray], values: list[NDArray],
                       *, verdict_only: bool = False) -> str:
        """"" if the linearised problem (the step's rows at v, r) can meet the constraints (within the
        verification's tolerance), else a message naming the constraints and the tightest bound each could meet."""
        if not self.path.constraints:
            return ""
        nz = self.lin0.Qr.shape[1]
        Q = self.lin0.Qr
        step_rows = {"Ae": self.S[self.step.exact], "be": -r[self.step.exact], "Qr": Q @ self.S[:nz], "qr": Q @ r[:nz],
                     "L": self.step.L, "lb": self.step.lower - self.step.L @ v, "ub": self.step.upper - self.step.L @ v}
        delta = tightest(step_rows, rows, values, self.path)
        if delta <= CONSTRAINT_TOLERANCE:
            if delta > 0.1 * SETTLED_VIOLATION:
                # the linearised arm meets the bounds within the verification's tolerance, not exactly: the rows hold
                # them so relaxed (else the step keeps the bounds and leaves the arm vibrating)
                self.path.relax = min(CONSTRAINT_TOLERANCE - SETTLED_VIOLATION, 1.2 * delta)
            return ""
        if verdict_only:
            return "infeasible"
        problem = self.problem
        parts = []
        for j, c in enumerate(self.path.constraints):
            single = len(self.path.constraints) == 1       # relaxed alone is relaxed all
            dj = delta if single else tightest(step_rows, rows, values, self.path, relax=j)
            if dj <= CONSTRAINT_TOLERANCE:
                continue
            if math.isinf(dj):
                parts.append(f"{c.bounds_text} (with the others as they are, no bound on it would do)")
                continue
            lo, hi, scale = self.path.bounds[j]
            if c.output == "base_displacement":
                tight = c.tightened(c.lower, math.sqrt(hi + dj * scale))
            else:
                tight = c.tightened(lo - dj * scale if math.isfinite(lo) else lo,
                                    hi + dj * scale if math.isfinite(hi) else hi)
            parts.append(f"{c.bounds_text} (the tightest it could meet: {tight.bounds_text})")
        names = "; ".join(parts) if parts else ("the constraints together: " + ", ".join(
            c.bounds_text for c in self.path.constraints) + f" (each relaxed by {delta:.3g} of its bound they could)")
        torque = ""
        if math.isfinite(problem.torque_bound) or math.isfinite(problem.rate_bound):
            torque = f" within |T| <= {problem.torque_bound:g} N m, |T'| <= {problem.rate_bound:g} N m/s"
        end = "rest" if problem.to_rest else "the final state"
        return (f"turning {math.degrees(problem.rotation):.4g} deg in {problem.duration:g} s to {end} is not possible "
                f"within {names}, for the arm linearised along the first iterate with a torque of {self.P} "
                f"pieces{torque}; relax the constraint, lengthen the manoeuvre or give more torque pieces")

    def _iterate(self) -> tuple[Status, str]:
        """Newton iterations until the residual settles, stalls or a limit is reached: the status and message."""
        while True:
            amp, angle_error = self._measure()
            done = self._settled(amp, angle_error)
            if done is not None:
                return done
            best_amp = min(a for a, _ in self.history)
            if self._slow(best_amp):
                self._relinearise()
                continue
            done = self._stalled(best_amp) or self._limit()
            if done is not None:
                return done
            self._newton_step()
            if self.infeasible:
                return Status.INFEASIBLE, self.infeasible
            self.stepped = True

    def _measure(self) -> tuple[float, float]:
        """Simulate the iterate: its residuals into the history, the best iterate so far, Broyden's update of S
        (S learns the change it did not predict); the predicted residual tip amplitude [um] and angle error [rad]."""
        rs = self._residuals(self.v)
        r_new = self._stacked(rs, self.v)
        amp, angle_error = self._amplitude(rs), abs(float(rs[0][self.lin0.i_phi]))
        self.history.append((amp * 1e-6, angle_error))
        violation, worst = 0.0, ""
        if self.sampled is not None:
            self.path.measure(*self.sampled, frame=self.frame)
            violation, worst = self.path.violation()
            if self.path.vibration.size:
                self.vibration_costs.append(self.path.vibration_cost())
        self.violations.append(violation)
        if self.options.verbose:                 # the live log of --verbose: shooting's own, as IPOPT's is collocation's
            extra = f", constraint excess {violation:.3g} of its bound ({worst})" if violation > 0 else ""
            print(f"single shooting, iteration {self.iterations}: predicted residual tip {amp * 1e-6:.4g} m, hub angle "
                  f"error {angle_error:.3g} rad{extra}", file=sys.stderr, flush=True)
        if self.worst:
            # the manoeuvre's objective and the cost of the largest weighted energy, the nominal model's rest a
            # constraint: its stiff penalty counts above the settled residual only (below, it is the integrator's
            # noise, which would outweigh the rest); so does the target's, above TARGET_MET of the target (the steps
            # aim at it, and the iterates land on it within the noise of their residuals)
            self.worst_residuals.append(self._worst_residual(r_new))
            excess = max(0.0, amp - SETTLED_AMPLITUDE)
            self.objectives.append(0.5 * float(np.sum((self.step.Hr @ self.v + self.step.c) ** 2))
                                   + self.step.worst_cost(r_new, slack=TARGET_MET**2)
                                   + 0.5 * VIBRATION_WEIGHT * excess**2)
            merit = self.objectives[-1] * (1.0 + (angle_error > ROBUST_ANGLE))
        elif self.robust:
            # the summed residuals cannot all vanish: the merit is the objective the steps minimise
            self.objectives.append(self.step.objective(self.v, r_new))
            merit = self.objectives[-1] * (1.0 + (angle_error > ROBUST_ANGLE))
        else:
            merit = amp * 1e-6 + angle_error * self.problem.model.params.length
        if violation > SETTLED_VIOLATION + self.path.relax:    # an excess of the tolerance counts as 1 um of residual
            merit += 1e-6 * violation / CONSTRAINT_TOLERANCE
        if merit < self.best:
            self.best, self.best_v, self.best_r, self.worse = merit, self.v, r_new, 0
            self.best_sampled = self.sampled
        else:
            self.worse += 1
        if self.stepped and self.broyden:
            self.S = self.S + np.outer(r_new - self.r - self.S @ self.d, self.d) / float(self.d @ self.d)
        self.stepped = False
        self.r = r_new
        self.iterations += 1
        return amp, angle_error

    def _settled(self, amp: float, angle_error: float) -> tuple[Status, str] | None:
        """Done: the last step's QP failed, the residual is at the verification's floor with the constraints met
        (and the vibration objective settled), or the robust objective settled."""
        it, obj = self.iterations, self.objectives
        if self.infeasible:
            return Status.INFEASIBLE, self.infeasible
        if self.qp_error:
            return Status.FAILED, f"the QP of iteration {it} failed: {self.qp_error}"
        met = self.violations[-1] <= SETTLED_VIOLATION + self.path.relax
        vib = self.vibration_costs
        vib_settled = not vib or (len(vib) > 1 and abs(vib[-1] - vib[-2]) <= VIBRATION_SETTLED * max(vib[-1], 1e-300))
        if self.worst:
            wr = self.worst_residuals
            if (len(obj) > 1 and angle_error < ROBUST_ANGLE and met and abs(obj[-2] - obj[-1]) <= ROBUST_SETTLED * obj[-1]
                    and abs(wr[-1] - wr[-2]) <= max(WORST_SETTLED * wr[-1], WORST_FLOOR)):
                return Status.SOLVED, (f"the worst case settled after {it} iterations (the worst robust model's "
                                       f"residual changed by {abs(wr[-1] - wr[-2]):.2g} m of {wr[-1]:.3g} m in the "
                                       "last one)")
            return None
        if amp < SETTLED_AMPLITUDE and angle_error < SETTLED_ANGLE and met and vib_settled:
            what = " with the path constraints met" if self.path.constraints else ""
            if self.path.relax:
                what += (f" (within {self.path.relax:.2g} of their bounds: the linearised arm cannot meet them exactly, "
                         f"the verification allows {CONSTRAINT_TOLERANCE:g})")
            return Status.SOLVED, f"terminal residual settled after {it} iterations{what}"
        if (self.robust and len(obj) > 1 and angle_error < ROBUST_ANGLE and met
                and abs(obj[-2] - obj[-1]) <= ROBUST_SETTLED * obj[-1]):
            return Status.SOLVED, (f"the robust objective settled after {it} iterations (changed by "
                                   f"{abs(obj[-2] - obj[-1]) / obj[-1]:.1e} of itself in the last one)")
        return None

    def _worst_text(self, robust: tuple[Verification, ...], *, settled: bool = True) -> str:
        """What the message says of the worst case: the robust models at the largest energy (with their richer
        models, each model's larger one), the verified worst; a target missed although the iterations ``settled``
        is out of reach of the torque grid and the models, else the iterations stopped short of it."""
        e = np.array(self.step.energies(self.best_r))
        n_rob = len(self.models) - 1
        per_model = e[:2 * n_rob].reshape(-1, 2).max(axis=1) if self.worst_ext else e[:n_rob]
        between = e[per_model.size * (2 if self.worst_ext else 1):]
        active = [str(j + 1) for j, ej in enumerate(per_model) if ej >= (1 - WORST_ACTIVE) * e.max()]
        inner = sorted({self.worst_between[i][0] for i, ei in enumerate(between) if ei >= (1 - WORST_ACTIVE) * e.max()})
        near = ", ".join(("the nominal model" if k == 0 else f"robust model {k}") for k in inner)
        text = f"; the worst case over the {per_model.size} robust models"
        if self.worst_ext:
            text += (f" and their richer models (their extra modes predicted by the linearised models, "
                     f"linear_modes={self.method.linear_modes})")
        if self.worst_between:
            text += f", and {len(self.worst_between)} richer models between the listed ones (predicted)"
        who = [f"robust model{'s' if len(active) > 1 else ''} {', '.join(active)}"] if active else []
        who += [f"models between the listed ones next to {near}"] if inner else []
        text += f": {' and '.join(who)} at the largest energy (within {WORST_ACTIVE:.0%})"
        if self.target is not None:
            worst, met = self._target_met()
            if met:
                text += f", at {worst:.3g} m within robust_target={self.target:g} m"
            elif not settled:
                text += (f", at {worst:.3g} m: robust_target={self.target:g} m NOT met (the iterations stopped "
                         "before the worst case reached it)")
            else:
                text += (f", at {worst:.3g} m: robust_target={self.target:g} m NOT met (out of reach of this torque "
                         f"grid and these models at the target's weight {ROBUST_TARGET_WEIGHT:g}: the iterations settled "
                         "above it; give SingleShooting(intervals=...) more pieces, robust models closer together, or a "
                         "larger robust_target)")
        if robust:
            res = [v.residual_tip_amplitude for v in robust]
            k = int(np.argmax(res))
            text += f"; verified on the robust models, the worst residual is {res[k]:.3g} m (robust model {k + 1})"
        return text

    def _target_met(self) -> tuple[float, bool]:
        """The best iterate's worst case as the residual it stands for [m] (:meth:`_worst_residual`), and whether
        it is within :data:`TARGET_MET` of ``robust_target``."""
        worst = self._worst_residual(self.best_r)
        return worst, self.target is not None and worst <= TARGET_MET * self.target

    def _worst_residual(self, r: NDArray) -> float:
        """The largest robust energy at the stacked residual r as the tip amplitude it stands for [m]: e =
        ``robust_weight`` E / E_1um, and E / E_1um = (a / 1e-6 l)^2 for a first mode vibrating at amplitude a."""
        e = max(self.step.energies(r))
        return 1e-6 * self.problem.model.params.length * math.sqrt(max(e, 0.0) / self.problem.robust_weight)

    def _slow(self, best_amp: float) -> bool:
        """Whether to relinearise: stalled or slow with the residual above the floor, a relinearisation and time left
        (not with path constraints: their steps are linearised along each iterate already)."""
        slow = self.worse >= 2 or (self.iterations >= 4 and self.history[-1][0] > 0.5 * self.history[-2][0])
        return (slow and best_amp > RELINEARISE_AMPLITUDE and not self.robust and not self.path.constraints
                and len(self.relinearised) < RELINEARISATIONS
                and time.perf_counter() - self.t_start < self.options.max_time)

    def _relinearise(self) -> None:
        """The linearisation at rest no longer predicts the manoeuvre: from the best iterate on, the sensitivities
        of its own trajectory (the design model's rows), and a step from there."""
        self.relinearised.append(self.iterations)
        self.v, self.r, self.worse = self.best_v, self.best_r, 0
        model, tf, rtol = self.problem.model, self.problem.duration, self.method.rtol
        torque = self._torque(self.v)
        mid = 0.5 * (self.knots[1:] + self.knots[:-1])
        tr = simulate(model, torque, tf, t_eval=np.r_[0.0, mid, tf], x0=self.x0s[0], rtol=rtol, atol=rtol * 1e-3)
        x_mid, T_mid = tr.x[:, 1:-1], np.asarray(torque(mid), dtype=float)
        self.Ss[0] = _trajectory_sensitivity(model, self.h, x_mid=x_mid, x_end=tr.x[:, -1], T_mid=T_mid) * self.u_n
        self.S = self._stacked_sensitivities()
        if self.path.active:          # the rows from the best iterate (the path's sensitivities follow it already)
            self.sampled = self.best_sampled
            self.path.measure(*self.sampled, frame=self.frame)
        self._newton_step()
        self.stepped = False

    def _stalled(self, best_amp: float) -> tuple[Status, str] | None:
        """Done: no better iterate for a while (at the integrator's floor, or not)."""
        if not (self.worse >= 4 or (self.worse >= 2 and best_amp <= STALL_AMPLITUDE)):
            return None
        problem, it = self.problem, self.iterations
        if best_amp <= STALL_AMPLITUDE:
            what = "the worst case" if self.worst else "the robust objective"
            return Status.SOLVED, (f"{what} stopped decreasing after {it} iterations, the nominal model's "
                                   "terminal residual at its floor (the integrator's accuracy)" if self.robust else
                                   f"terminal residual at its floor after {it} iterations (the integrator's accuracy)")
        active = self._active_constraints()
        if active:
            return Status.NOT_CONVERGED, (
                f"the terminal residual stopped at {best_amp:.3g} m after {it} iterations with {', '.join(active)} at "
                f"its bound: either no torque of {self.P} pieces meets the path constraints and brings the arm to rest "
                f"in {problem.duration:g} s, or the linearised steps cannot find it; relax them, lengthen the manoeuvre, "
                "give more torque pieces or try Collocation()")
        if self.step.L.shape[0]:
            # not a proof of infeasibility: 90 deg in 2 s under |T| <= 100 N m stalls here at 2.7e-7 m,
            # and the collocation NLP solves it (docs/guide/ocp.md, the matrix)
            return Status.NOT_CONVERGED, (
                f"the terminal residual stopped at {best_amp:.3g} m after {it} iterations with the bounds active: "
                f"either no torque of {self.P} pieces within |T| <= {problem.torque_bound:g} N m, "
                f"|T'| <= {problem.rate_bound:g} N m/s brings the arm to rest in {problem.duration:g} s, or the "
                "linearised steps cannot find it; raise the bounds or the duration, or try Collocation()")
        return Status.NOT_CONVERGED, (f"the terminal residual stopped at {best_amp:.3g} m after {it} iterations: the "
                                      "linearised model does not predict this manoeuvre well enough (too large a "
                                      "rotation or deflection for its time); try Collocation()")

    def _active_constraints(self) -> list[str]:
        """The path constraints (their bounds as text) within 1 % of a bound on the best iterate's grid."""
        if not self.path.constraints or self.best_sampled is None:
            return []
        self.path.measure(*self.best_sampled, frame=self.frame)
        out = []
        for c, v in zip(self.path.constraints, self.path.values):
            if c.output == "base_displacement":
                v = np.sqrt(np.maximum(v, 0.0))
            if float(np.max(np.maximum(v - c.upper, c.lower - v))) >= -0.01 * c.scale:
                out.append(c.bounds_text)
        return out

    def _limit(self) -> tuple[Status, str] | None:
        """Done: the iteration limit or max_time reached."""
        if self.iterations >= self.method.max_iter:
            return Status.ITERATION_LIMIT, f"{self.method.max_iter} Newton iterations without the residual settling"
        if time.perf_counter() - self.t_start > self.options.max_time:
            return Status.TIME_LIMIT, f"max_time = {self.options.max_time:g} s reached after {self.iterations} iterations"
        return None

    def _newton_step(self) -> None:
        """The step of the stacked system's quadratic programme from the iterate (with the rows of what is sampled
        along its trajectory); a QP that fails with path constraints is asked whether they can be met."""
        rows = ls = None
        if self.path.constraints:
            # the rows' sensitivities linearised along the iterate itself, in the hub-fixed frame
            x, T, _ = self.sampled
            grid = self.path.grid
            mid = np.clip(np.searchsorted(grid, 0.5 * (self.knots[1:] + self.knots[:-1])), 0, grid.size - 1)
            system = hub_system(self.problem.model, z_mid=_hub_frame(self.problem.model, x[:, mid]), T_mid=T[mid])
            self.sens = _SampleSensitivity(system, self.knots, grid, _start(self.problem))
            # and the terminal state's (the same linearisation at t_f): a Newton step along the iterate
            self.Ss[0] = self.sens.K[-1][:, 1:] * self.u_n
            self.S = self._stacked_sensitivities()
        if self.path.active:
            rows, ls, values = self.path.rows(self.sens)
        if self.path.constraints and self.iterations == 1:   # the first iterate's rows: can the arm meet the bounds?
            self.infeasible = self._infeasibility(self.v, self.r, rows, values)
            if self.infeasible:
                self.d, self.qp_error = np.zeros(self.P), ""
                return
        self.d, self.qp_error = self.step.solve(self.v, self.r, S=self.S, rows=rows, ls=ls)
        if self.qp_error and self.path.constraints:
            self.infeasible = self._infeasibility(self.v, self.r, rows, values)
        self.v = self.v + self.d

    def _result(self, status: Status, message: str, *, coast: float, verify_result: bool) -> OcpResult:
        """The best iterate's torque, verified by re-simulation (nominal and robust models), with the statistics."""
        problem, model, tf, P = self.problem, self.problem.model, self.problem.duration, self.P
        if self.relinearised:
            message += (f" (the linearisation at rest stalled; sensitivities linearised along the best iterate's "
                        f"trajectory after iteration {', '.join(map(str, self.relinearised))})")
        if status == Status.INFEASIBLE:
            return _unsolved(problem, self.knots, status=status, message=message,
                             elapsed=time.perf_counter() - self.t_start)
        v = self.best_v
        t_solve = time.perf_counter() - self.t_solve0
        torque = self._torque(v)
        cost = 0.5 * float(np.sum((self.step.Hr @ v + self.step.c) ** 2))
        if self.path.vibration.size and self.best_sampled is not None:
            self.path.measure(*self.best_sampled, frame=self.frame)
            cost += self.path.vibration_cost()
        ver, robust = None, ()
        t2 = time.perf_counter()
        if verify_result:
            ver = verify(problem, torque, coast=coast)
            robust = tuple(verify(dataclasses.replace(problem, model=m, robust_models=()), torque, coast=coast)
                           for m in problem.robust_models)
        if self.worst:
            message += self._worst_text(robust, settled=status == "solved")
        it = self.iterations
        stats = {"method": f"single shooting ({P} torque pieces, {it} Newton iterations)", "iterations": it,
                 "construction_time": self.t_build, "solve_time": t_solve, "verification_time": time.perf_counter() - t2,
                 "intervals": P, "final_time": tf, "angle": problem.angle,
                 "base_in_nlp": "flexible" if not model.rigid_base else "rigid",
                 "peak_torque": float(np.abs(torque(np.linspace(0.0, tf, 20 * P + 1))).max()),
                 "shooting": self.history, "relinearised": self.relinearised}
        if self.path.constraints:
            stats["shooting_constraint_excess"] = self.violations
        if self.worst:
            worst, met = self._target_met()
            stats.update(worst_case_residual=worst, robust_target=self.target,
                         robust_target_met=met if self.target is not None else None)
        knots = self.knots
        x_knots = (np.array([np.interp(knots, ver.trajectory.t, row) for row in ver.trajectory.x]) if ver is not None
                   else np.full((model.n_states, knots.size), np.nan))
        return OcpResult(status=status, message=message, cost=cost, torque=torque, t=knots, x=x_knots, stats=stats,
                         verification=ver, robust=robust)


def _extra_modes(problem: RestToRest, h: NDArray, *, extra: int, u_n: float, lin0: _Linear,
                 model: ArmModel | None = None) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The linear prediction of the terminal state of the modes a richer model (``extra`` more) adds.

    Returns S (2 n_rich, P) per unit v, Qr rows of the flexible modes it adds (no mode of ``model``, default the
    design model, whose linear model is ``lin0``, within 10 % of their frequency; the tip amplitude [um] of
    each), the same modes' energy rows (``_Linear.Er``), and the target less the free response from the start
    (the richer model's states matched by name, its extra modes at rest), so that the prediction's residual is
    S v - target; empty arrays for ``extra = 0``.
    """
    P = h.size
    if not extra:
        return np.zeros((0, P)), np.zeros((0, 0)), np.zeros((0, 0)), np.zeros(0)
    design = problem.model
    model = model or design
    rich = richer_model(model, extra)
    lin = _linear(rich)
    S = _sensitivity(lin, h)[:-2] * u_n
    n_m = lin.frequencies.size
    # the richer model's modes that the design model does not have: no design frequency within 10 %
    f0 = lin0.frequencies
    new = np.array([j for j, w in enumerate(lin.frequencies) if f0.size == 0 or np.min(np.abs(f0 - w)) > 0.1 * w], int)
    Qr, Er = lin.Qr[np.r_[new, n_m + new]], lin.Er[np.r_[new, n_m + new]]
    target = _terminal(rich, _by_name(problem.x_final, design, rich))
    free = _free_response(lin, _start(problem, rich), problem.duration)[:-2]
    return S, Qr, Er, target - free


def _richer_rows(anchors: tuple[tuple[_Linear, slice, int, float], ...], lin_r: _Linear, *, at_r: int, cols: NDArray,
                 scale: float, n_cols: int) -> NDArray:
    """The rows W of a richer model's energy 1/2 |W r|^2 over the stacked residual r (``n_cols`` rows), weighted by
    ``scale``: each mode of ``lin_r`` (its linear prediction from row ``at_r`` of r) plus, for each anchor (a listed
    design model's linear model, the rows ``block`` of r of its measured residual, the row ``at_d`` of its linear
    prediction, a weight) that shares the mode (the nearest frequency within 10 %), the weighted difference of its
    measured residual and its prediction (the measured nonlinearity kept); a mode no anchor shares, as predicted."""
    n2r = lin_r.Er.shape[1]
    n_r = lin_r.frequencies.size
    rows = []
    for k_r, w in enumerate(lin_r.frequencies):
        for part in (0, 1):                                # the modal position and rate rows
            er = lin_r.Er[part * n_r + k_r]
            row = np.zeros(n_cols)
            row[at_r:at_r + n2r] = er                      # the richer model's linear prediction
            for lin, block, at_d, weight in anchors:
                n_d = lin.frequencies.size
                k = int(np.argmin(np.abs(lin.frequencies - w))) if n_d else -1
                if k < 0 or abs(lin.frequencies[k] - w) > 0.1 * w:
                    continue
                ed = lin.Er[part * n_d + k]
                sign = 1.0 if float(er[cols] @ ed) >= 0 else -1.0
                row[block] += weight * sign * ed           # the design model's measured residual
                row[at_d:at_d + lin.Er.shape[1]] -= weight * sign * ed     # less its linear prediction
            rows.append(scale * row)
    return np.array(rows)


def _between(listed: list[ArmModel], h: NDArray, duration: float, *,
             count: int | None) -> list[tuple[int, int, float, _Linear]]:
    """The worst case's richer models between the listed ones (the nominal model's and the robust models' richer
    models, ``listed``): (the two neighbours a, b, the fraction s of the way from a to b, its linear model).

    The listed models are ordered by their first flexible frequency; between two neighbours that share their
    coordinates and their mass matrix (models that differ in stiffness or damping: EI, the base's springs, the damping
    ratio; not a payload), ``count`` models whose stiffness and damping matrices lie evenly between the two's (linear
    interpolation: the arm in between where the matrices are affine in what differs, as in EI and the springs).
    ``count`` None: as many as keep every mode the torque reaches (its tip amplitude
    per unit jerk at least :data:`BETWEEN_GAIN` of the largest mode's, on the nominal model's richer model) within
    :data:`BETWEEN_SPACING` pi / t_f of its frequency from one model to the next, at most :data:`BETWEEN_MAX`.
    """
    if count == 0 or len(listed) < 2:
        return []
    lins = [_linear(m) for m in listed]
    reached = _reached(lins[0], h)
    out: list[tuple[int, int, float, _Linear]] = []
    for a, b in _neighbours(listed):
        (Ma, Da, Ka), (_, Db, Kb) = listed[a].linear_matrices(), listed[b].linear_matrices()
        k = _count(lins[a], lins[b], reached, duration, count)
        for i in range(1, k + 1):
            s = i / (k + 1)
            out.append((a, b, s, _Linear(listed[a], (Ma, (1 - s) * Da + s * Db, (1 - s) * Ka + s * Kb))))
    return out


def _reached(lin: _Linear, h: NDArray) -> NDArray:
    """Which of the linear model's flexible modes a torque on the pieces h reaches: the tip amplitude per unit jerk
    at least :data:`BETWEEN_GAIN` of the largest mode's (bool, shape (n_modes,))."""
    n_m = lin.frequencies.size
    if not n_m:
        return np.zeros(0, bool)
    S = _sensitivity(lin, h, spectral=True)[:-2]
    gain = np.array([np.linalg.norm(lin.Qr[[i, n_m + i]] @ S) for i in range(n_m)])
    return gain >= BETWEEN_GAIN * gain.max()


def _count(lin_a: _Linear, lin_b: _Linear, reached: NDArray, duration: float, count: int | None) -> int:
    """How many models :func:`_between` puts between two neighbours: ``count``, or (None) as many as keep every
    reached mode within :data:`BETWEEN_SPACING` pi / t_f of its frequency from one to the next, at most
    :data:`BETWEEN_MAX`."""
    if count is not None:
        return count
    shift = float(np.max(np.abs(lin_a.frequencies - lin_b.frequencies)[_mask(reached, lin_a)], initial=0.0))
    return min(BETWEEN_MAX, max(0, math.ceil(shift / (BETWEEN_SPACING * math.pi / duration)) - 1))


def _mask(reached: NDArray, lin: _Linear) -> NDArray:
    """``reached`` (the nominal model's richer model's) for a model with as many flexible modes, else every mode."""
    return reached if reached.size == lin.frequencies.size else np.ones(lin.frequencies.size, bool)


def _neighbours(listed: list[ArmModel]) -> list[tuple[int, int]]:
    """The pairs of neighbouring listed models (ordered by their first flexible frequency) that models between them
    can join (:func:`_between`): the same coordinates, flexible modes and mass matrix."""
    lins = [_linear(m) for m in listed]
    order = sorted(range(len(listed)), key=lambda k: lins[k].frequencies[0] if lins[k].frequencies.size else 0.0)
    out = []
    for a, b in zip(order[:-1], order[1:]):
        ma, mb = listed[a], listed[b]
        if ma.state_names != mb.state_names or lins[a].frequencies.size != lins[b].frequencies.size:
            continue
        Ma, Mb = ma.linear_matrices()[0], mb.linear_matrices()[0]
        if np.abs(Ma - Mb).max() <= 1e-12 * np.abs(Ma).max():
            out.append((a, b))
    return out


def _between_intervals(listed: list[ArmModel], duration: float, intervals: int, *, count: int | None) -> int:
    """The default torque pieces of a worst-case design with models between the listed ones: at least
    ``intervals``, and enough that the torque grid's Nyquist frequency pi / h lies :data:`BETWEEN_PIECES` times above
    the highest frequency a mode the torque reaches takes on a listed model with models between it and a neighbour
    (a jerk constant on pieces h shapes the torque's spectrum up to pi / h; a mode above it sees the spectrum
    aliased). ``intervals`` where there are none (listed models that differ in damping or mass only)."""
    reached = _reached(_linear(listed[0]), np.diff(torque_knots(duration, intervals)))
    pairs = [(a, b) for a, b in _neighbours(listed)
             if _count(_linear(listed[a]), _linear(listed[b]), reached, duration, count) > 0]
    if not pairs:
        return intervals
    top = max(float(np.max(_linear(listed[k]).frequencies[_mask(reached, _linear(listed[k]))], initial=0.0))
              for pair in pairs for k in pair)
    return max(intervals, min(BETWEEN_MAX_PIECES, math.ceil(BETWEEN_PIECES * duration * top / math.pi)))


def _cols_by_name(model: ArmModel, rich: ArmModel) -> NDArray:
    """The richer model's state indices of ``model``'s states, (g, g') by name."""
    cols = np.array([rich.state_names.index(nm) for nm in model.state_names[:model.n_dof]])
    return np.r_[cols, rich.n_dof + cols]


def _unsolved(problem: RestToRest, knots: NDArray, *, status: Status, message: str, elapsed: float) -> OcpResult:
    """A result without a torque worth verifying (zero jerk from the start's torque), with its status and message."""
    model = problem.model
    torque = PiecewiseQuadraticTorque(knots, *problem.initial_torque, np.zeros(knots.size - 1))
    stats = {"method": f"single shooting ({knots.size - 1} torque pieces)", "iterations": 0, "construction_time": elapsed,
             "solve_time": 0.0, "intervals": knots.size - 1, "final_time": problem.duration, "angle": problem.angle,
             "peak_torque": 0.0, "shooting": [], "relinearised": []}
    return OcpResult(status=status, message=message, cost=math.nan, torque=torque, t=knots,
                     x=np.full((model.n_states, knots.size), np.nan), stats=stats, verification=None)


def _torque(v: NDArray, knots: NDArray, *, u_n: float) -> PiecewiseQuadraticTorque:
    """The torque of the jerks v (per unit u_n) on the knots, zero with zero rate at t = 0 [N m]."""
    return PiecewiseQuadraticTorque(knots, 0.0, 0.0, v * u_n)
