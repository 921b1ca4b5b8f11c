"""Single shooting by Newton iterations: the torque on a coarse grid, the model integrated whole.

A rest-to-rest manoeuvre of the arm is nearly linear in the torque: the hub turns through a large
angle, but in the hub-fixed frame the equations depend on the rotation only through the small
centrifugal and Coriolis terms of the hub speed, and on the deflection only through the small
geometric nonlinearity. So the map from the torque to the terminal state is close to the one of
the linearised free-hub model at rest, which costs a matrix exponential to evaluate.

The method:

* the torque is the C1 piecewise quadratic of the collocation method (jerk u_k constant on each of
  P equal intervals, T(0) = T'(0) = 0), replayed exactly by :func:`armocp.simulate`;
* the terminal state z(t_f) in the hub-fixed frame (base displacement r, s, hub angle phi, modal
  coordinates q, their rates, and T, T') is predicted by the linearised model, z = S u (S by the
  exact discretisation of the linear model with the jerk as input);
* each Newton iteration simulates the full model (every mode, the stiff base) with the current
  torque, measures the terminal residual r and solves the quadratic programme

      min  J(u + d) + w_v E(r + S d) / E_1um   s.t.  (phi, phi', T, T') of r + S d = 0,  bounds,

  where J is the manoeuvre's objective (the weights of effort, rate, jerk, normalised as in
  collocation) and E the vibration energy left at t_f (the linear model's 1/2 z^T diag(K, M) z,
  in units of the strain energy of a 1 um tip deflection). The rigid-body conditions are exact;
  the vibration energy is a stiff penalty (w_v = 1e10), so modes the coarse torque can hardly
  reach (the base at ~700 rad/s) cost no wild torque. S is refined by Broyden's rank-one update
  from each step's observed change of the residual.

The iterations stop when the nominal model's predicted residual tip amplitude and hub-angle error are
at the verification's floor (1 nm, 1e-9 rad), or stop improving. A robust design's summed residuals
cannot all vanish: there the iterations stop when the objective itself (effort plus the weighted
residuals of every model, what each step minimises) changes by less than ``ROBUST_SETTLED`` (1e-3) of
itself with the hub angle within ``ROBUST_ANGLE``, and the torque returned is the iterate with the
smallest objective (not the one best for the nominal model alone).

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
from ..options import SolverOptions
from ..problem import RestToRest, SingleShooting, _torque_scale
from ..result import OcpResult, Status
from ..verification import richer_model, verify
from .linear_step import (
    VIBRATION_WEIGHT,
    _bound_rows,
    _Linear,
    _linear,
    _objective,
    _psd_sqrt,
    _sensitivity,
    _Step,
    _terminal,
    _torque_maps,
    _trajectory_sensitivity,
    default_intervals,
    linear_feasible,
    torque_knots,
)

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


def solve_single_shooting(problem: RestToRest, method: SingleShooting | None = None, *,
                          options: SolverOptions | None = None, coast: float = 5.0,
                          initial_guess: object = None, verify_result: bool = True) -> OcpResult:
    """Solve a fixed-time rest-to-rest problem by single shooting with Newton iterations (see the module).

    Parameters
    ----------
    problem : RestToRest
        A fixed-time problem (``free_time=False``), nominal model and optional robust models (their
        terminal vibration energies enter the objective, summed, with ``robust_weight``).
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
        best iterate's trajectory. An iterate the integrator cannot follow ends the solve with status
        ``failed`` and a message that says where (not an exception).

    Raises
    ------
    InvalidType
        ``problem`` is not a RestToRest.
    InvalidArgument
        A free-time problem, a robust design by the worst case, or ``zero_end_torque=False`` (use
        Collocation).
    """
    if not isinstance(problem, RestToRest):
        raise InvalidType(f"problem must be a RestToRest, got {type(problem).__name__}")
    if problem.free_time:
        raise InvalidArgument("free_time=True: single shooting solves fixed-time problems; use "
                              "minimum_time(...) or Collocation()")
    if not problem.zero_end_torque:
        raise InvalidArgument("zero_end_torque=False: single shooting's torque is zero with zero rate at both ends; "
                              "use Collocation() for a torque free at the ends")
    if problem.robust_models and problem.robust_measure == "worst":
        raise InvalidArgument("robust_measure='worst': single shooting minimises the summed residuals of the robust "
                              "models; use robust_measure='sum' or Collocation()")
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
    extra modes' linear prediction, then T and T' at the end; its sensitivities S follow the same rows.
    """

    def __init__(self, problem: RestToRest, method: SingleShooting, *, options: SolverOptions) -> None:
        self.problem, self.method, self.options = problem, method, options
        self.t_start = time.perf_counter()
        model, tf = problem.model, problem.duration
        # the torque grid: jerks v per unit u_n on P pieces, and the maps to T, T' at the knots
        self.P = method.intervals or default_intervals(model)
        self.knots = torque_knots(tf, self.P)
        self.h = np.diff(self.knots)
        T_n = _torque_scale(model, problem.angle, tf)
        self.u_n = T_n / tf**2 * (2 * math.pi) ** 2
        self.Lt, self.Ld = _torque_maps(self.h)
        self.H = _objective(problem, self.h, Lt=self.Lt, Ld=self.Ld, u_n=self.u_n)
        L, lim = _bound_rows(problem, self.h, Lt=self.Lt, Ld=self.Ld, u_n=self.u_n)
        # the linear models: each model's sensitivities (per unit v) and target, the extra modes' prediction
        self.models = problem.models
        self.robust = len(self.models) > 1
        self.lins = [_linear(m) for m in self.models]
        self.Ss = [_sensitivity(lin, self.h) * self.u_n for lin in self.lins]
        self.targets = []
        for m in self.models:
            zt = np.zeros(2 * m.n_dof + 2)
            zt[m.i_theta] = problem.angle
            self.targets.append(zt)
        self.lin0 = lin0 = self.lins[0]
        self.S_ext, Qr_ext, self.target_ext = _extra_modes(model, self.h, extra=method.linear_modes, u_n=self.u_n,
                                                           angle=problem.angle, lin0=lin0)
        # the stacked system's step: the robust models' residuals join the nominal one's, weighted; the rigid-body
        # conditions and T, T' at the end exact
        weights = ([math.sqrt(VIBRATION_WEIGHT)]
                   + [math.sqrt(VIBRATION_WEIGHT * problem.robust_weight)] * (len(self.models) - 1))
        exact = np.array([lin0.i_phi, lin0.n + lin0.i_phi, 2 * lin0.n, 2 * lin0.n + 1])
        exact[2:] = sum(2 * m.n_dof for m in self.models) + self.S_ext.shape[0] + np.array([0, 1])
        Qr = scipy.linalg.block_diag(*[w * lin.Qr for w, lin in zip(weights, self.lins)], weights[0] * Qr_ext)
        self.step = _Step(Hr=_psd_sqrt(self.H), Qr=Qr, exact=exact, L=L, lim=lim)
        self.t_build = time.perf_counter() - self.t_start
        # the iterations: the current iterate v, its stacked residual r, the sensitivities S, the last step d; the
        # best iterate so far; the history
        self.v = np.zeros(self.P)
        self.r = self.S = self.d = self.best_v = self.best_r = np.zeros(0)
        self.qp_error, self.stepped = "", False
        self.best, self.worse, self.iterations = math.inf, 0, 0
        self.history: list[tuple[float, float]] = []
        self.objectives: list[float] = []
        self.relinearised: list[int] = []
        self.t_solve0 = self.t_start

    def run(self, *, coast: float, verify_result: bool) -> OcpResult:
        """The solve: the first step, the iterations, the verified result."""
        self.t_solve0 = time.perf_counter()
        unsolved = self._first_step()
        if unsolved is not None:
            return unsolved
        status, message = self._iterate()
        return self._result(status, message, coast=coast, verify_result=verify_result)

    # the stacked system
    def _residuals(self, v: NDArray) -> list[NDArray]:
        """Each model's terminal residual (hub-fixed frame; then T, T' at the end) under the torque v, simulated."""
        torque = _torque(v, self.knots, u_n=self.u_n)
        tf, rtol = self.problem.duration, self.method.rtol
        out = []
        for m, zt in zip(self.models, self.targets):
            tr = simulate(m, torque, tf, t_eval=np.array([0.0, tf]), rtol=rtol, atol=rtol * 1e-3)
            z = _terminal(m, tr.x[:, -1])
            out.append(np.r_[z - zt[:-2], self.Lt[-1] @ v * self.u_n, self.Ld[-1] @ v * self.u_n])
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
        """The linear model's optimum from rest; a result (infeasible, or not shown feasible) if there is none."""
        problem, tf, P = self.problem, self.problem.duration, self.P
        rs0 = [np.r_[-zt[:-2], 0.0, 0.0] for zt in self.targets]        # the linear model from rest: z = S v
        self.r = self._stacked(rs0, self.v)
        self.S = self._stacked_sensitivities()
        bang_bang = 2 * math.sqrt(abs(problem.angle) * problem.model.params.rigid_inertia / problem.torque_bound)
        infeasible = (f"turning {math.degrees(problem.angle):.4g} deg in {tf:g} s at rest at both ends is not possible "
                      f"within |T| <= {problem.torque_bound:g} N m, |T'| <= {problem.rate_bound:g} N m/s")
        if tf < bang_bang:           # even the rigid arm's bang-bang torque is too slow
            return _unsolved(problem, self.knots, status=Status.INFEASIBLE, elapsed=time.perf_counter() - self.t_start,
                             message=f"{infeasible}: the rigid arm needs at least {bang_bang:.4g} s (bang-bang); raise "
                                     "the bounds or the duration")
        d, qp_error = self.step.solve(self.v, self.r, S=self.S)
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
        self.v = self.v + d
        self.d, self.stepped = d, False
        self.best, self.best_v, self.best_r, self.worse = math.inf, self.v, self.r, 0
        return None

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
            self.stepped = True

    def _measure(self) -> tuple[float, float]:
        """Simulate the iterate: its residuals into the history, the best iterate so far, Broyden's update of S
        (S learns the change it did not predict); the predicted residual tip amplitude [um] and angle error [rad]."""
        rs = self._residuals(self.v)
        r_new = self._stacked(rs, self.v)
        amp, angle_error = self._amplitude(rs), abs(float(rs[0][self.lin0.i_phi]))
        self.history.append((amp * 1e-6, angle_error))
        if self.options.verbose:                 # the live log of --verbose: shooting's own, as IPOPT's is collocation's
            print(f"single shooting, iteration {self.iterations}: predicted residual tip {amp * 1e-6:.4g} m, hub angle "
                  f"error {angle_error:.3g} rad", file=sys.stderr, flush=True)
        if self.robust:
            # the summed residuals cannot all vanish: the merit is the objective the steps minimise
            self.objectives.append(self.step.objective(self.v, r_new))
            merit = self.objectives[-1] * (1.0 + (angle_error > ROBUST_ANGLE))
        else:
            merit = amp * 1e-6 + angle_error * self.problem.model.params.length
        if merit < self.best:
            self.best, self.best_v, self.best_r, self.worse = merit, self.v, r_new, 0
        else:
            self.worse += 1
        if self.stepped:
            self.S = self.S + np.outer(r_new - self.r - self.S @ self.d, self.d) / float(self.d @ self.d)
        self.stepped = False
        self.r = r_new
        self.iterations += 1
        return amp, angle_error

    def _settled(self, amp: float, angle_error: float) -> tuple[Status, str] | None:
        """Done: the last step's QP failed, the residual is at the verification's floor, or the robust objective settled."""
        it, obj = self.iterations, self.objectives
        if self.qp_error:
            return Status.FAILED, f"the QP of iteration {it} failed: {self.qp_error}"
        if amp < SETTLED_AMPLITUDE and angle_error < SETTLED_ANGLE:
            return Status.SOLVED, f"terminal residual settled after {it} iterations"
        if (self.robust and len(obj) > 1 and angle_error < ROBUST_ANGLE
                and abs(obj[-2] - obj[-1]) <= ROBUST_SETTLED * obj[-1]):
            return Status.SOLVED, (f"the robust objective settled after {it} iterations (changed by "
                                   f"{abs(obj[-2] - obj[-1]) / obj[-1]:.1e} of itself in the last one)")
        return None

    def _slow(self, best_amp: float) -> bool:
        """Whether to relinearise: stalled or slow with the residual above the floor, a relinearisation and time left."""
        slow = self.worse >= 2 or (self.iterations >= 4 and self.history[-1][0] > 0.5 * self.history[-2][0])
        return (slow and best_amp > RELINEARISE_AMPLITUDE and not self.robust
                and len(self.relinearised) < RELINEARISATIONS
                and time.perf_counter() - self.t_start < self.options.max_time)

    def _relinearise(self) -> None:
        """The linearisation at rest no longer predicts the manoeuvre: from the best iterate on, the sensitivities
        of its own trajectory (the design model's rows), and a step from there."""
        self.relinearised.append(self.iterations)
        self.v, self.r, self.worse = self.best_v, self.best_r, 0
        model, tf, rtol = self.problem.model, self.problem.duration, self.method.rtol
        torque = _torque(self.v, self.knots, u_n=self.u_n)
        mid = 0.5 * (self.knots[1:] + self.knots[:-1])
        tr = simulate(model, torque, tf, t_eval=np.r_[0.0, mid, tf], rtol=rtol, atol=rtol * 1e-3)
        self.Ss[0] = _trajectory_sensitivity(model, self.h, x_mid=tr.x[:, 1:-1], x_end=tr.x[:, -1],
                                             T_mid=np.asarray(torque(mid), dtype=float)) * self.u_n
        self.S = self._stacked_sensitivities()
        self._newton_step()
        self.stepped = False

    def _stalled(self, best_amp: float) -> tuple[Status, str] | None:
        """Done: no better iterate for a while (at the integrator's floor, or not)."""
        if not (self.worse >= 4 or (self.worse >= 2 and best_amp <= STALL_AMPLITUDE)):
            return None
        problem, it = self.problem, self.iterations
        if best_amp <= STALL_AMPLITUDE:
            return Status.SOLVED, (f"the robust objective stopped decreasing after {it} iterations, the nominal model's "
                                   "terminal residual at its floor (the integrator's accuracy)" if self.robust else
                                   f"terminal residual at its floor after {it} iterations (the integrator's accuracy)")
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

    def _limit(self) -> tuple[Status, str] | None:
        """Done: the iteration limit or max_time reached."""
        if self.iterations >= self.method.max_iter:
            return Status.ITERATION_LIMIT, f"{self.method.max_iter} Newton iterations without the residual settling"
        if time.perf_counter() - self.t_start > self.options.max_time:
            return Status.TIME_LIMIT, f"max_time = {self.options.max_time:g} s reached after {self.iterations} iterations"
        return None

    def _newton_step(self) -> None:
        """The step of the stacked system's quadratic programme from the iterate."""
        self.d, self.qp_error = self.step.solve(self.v, self.r, S=self.S)
        self.v = self.v + self.d

    def _result(self, status: Status, message: str, *, coast: float, verify_result: bool) -> OcpResult:
        """The best iterate's torque, verified by re-simulation (nominal and robust models), with the statistics."""
        problem, model, tf, P = self.problem, self.problem.model, self.problem.duration, self.P
        if self.relinearised:
            message += (f" (the linearisation at rest stalled; sensitivities linearised along the best iterate's "
                        f"trajectory after iteration {', '.join(map(str, self.relinearised))})")
        v = self.best_v
        t_solve = time.perf_counter() - self.t_solve0
        torque = _torque(v, self.knots, u_n=self.u_n)
        cost = 0.5 * float(v @ self.H @ v)
        ver, robust = None, ()
        t2 = time.perf_counter()
        if verify_result:
            ver = verify(problem, torque, coast=coast)
            robust = tuple(verify(RestToRest(m, problem.angle, tf), torque, coast=coast) for m in problem.robust_models)
        it = self.iterations
        stats = {"method": f"single shooting ({P} torque pieces, {it} Newton iterations)", "iterations": it,
                 "construction_time": self.t_build, "solve_time": t_solve, "verification_time": time.perf_counter() - t2,
                 "intervals": P, "final_time": tf, "angle": problem.angle,
                 "base_in_nlp": "flexible" if not model.rigid_base else "rigid",
                 "peak_torque": float(np.abs(torque(np.linspace(0.0, tf, 20 * P + 1))).max()),
                 "shooting": self.history, "relinearised": self.relinearised}
        knots = self.knots
        x_knots = (np.array([np.interp(knots, ver.trajectory.t, row) for row in ver.trajectory.x]) if ver is not None
                   else np.full((model.n_states, knots.size), np.nan))
        return OcpResult(status=status, message=message, cost=cost, torque=torque, t=knots, x=x_knots, stats=stats,
                         verification=ver, robust=robust)


def _extra_modes(model: ArmModel, h: NDArray, *, extra: int, u_n: float, angle: float, lin0: _Linear
                 ) -> tuple[NDArray, NDArray, NDArray]:
    """The linear prediction of the terminal state of the modes a richer model (``extra`` more) adds.

    Returns S (2 n_rich, P) per unit v, Qr rows of the flexible modes it adds (no design-model mode
    within 10 % of their frequency; the tip amplitude [um] of each), and the target; empty arrays
    for ``extra = 0``.
    """
    P = h.size
    if not extra:
        return np.zeros((0, P)), np.zeros((0, 0)), np.zeros(0)
    rich = richer_model(model, extra)
    lin = _linear(rich)
    S = _sensitivity(lin, h)[:-2] * u_n
    n_m = lin.frequencies.size
    # the richer model's modes that the design model does not have: no design frequency within 10 %
    f0 = lin0.frequencies
    new = np.array([j for j, w in enumerate(lin.frequencies) if f0.size == 0 or np.min(np.abs(f0 - w)) > 0.1 * w], int)
    Qr = lin.Qr[np.r_[new, n_m + new]]
    target = np.zeros(2 * rich.n_dof)
    target[rich.i_theta] = angle
    return S, Qr, target


def _unsolved(problem: RestToRest, knots: NDArray, *, status: Status, message: str, elapsed: float) -> OcpResult:
    """A result without a torque worth verifying (zero torque), with its status and message."""
    model = problem.model
    torque = _torque(np.zeros(knots.size - 1), knots, u_n=1.0)
    stats = {"method": f"single shooting ({knots.size - 1} torque pieces)", "iterations": 0, "construction_time": elapsed,
             "solve_time": 0.0, "intervals": knots.size - 1, "final_time": problem.duration, "angle": problem.angle,
             "peak_torque": 0.0, "shooting": [], "relinearised": []}
    return OcpResult(status=status, message=message, cost=math.nan, torque=torque, t=knots,
                     x=np.full((model.n_states, knots.size), np.nan), stats=stats, verification=None)


def _torque(v: NDArray, knots: NDArray, *, u_n: float) -> PiecewiseQuadraticTorque:
    """The torque of the jerks v (per unit u_n) on the knots, zero with zero rate at t = 0 [N m]."""
    return PiecewiseQuadraticTorque(knots, 0.0, 0.0, v * u_n)
