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

from .. import _validate
from ..errors import InvalidArgument, InvalidType
from ..inputs import PiecewiseQuadraticTorque
from ..model import ArmModel
from ..simulate import simulate
from .options import SolverOptions
from .problem import RestToRest, SingleShooting, _torque_scale
from .result import OcpResult, Status
from .shooting_step import (
    _bound_rows,
    _Linear,
    _linear,
    _objective,
    _objective_value,
    _psd_sqrt,
    _sensitivity,
    _step,
    _torque_maps,
    _trajectory_sensitivity,
)
from .verification import verify

__all__ = ["solve_single_shooting", "default_intervals", "linear_feasible", "torque_knots"]

#: weight of the squared residual tip amplitude (per um^2) against the O(1) manoeuvre objective
VIBRATION_WEIGHT = 1e10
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


def default_intervals(model: ArmModel) -> int:
    """Torque pieces by default: 60, or three per terminal condition (2 n_dof + 2) if more.

    Parameters
    ----------
    model : ArmModel
        The design model.

    Returns
    -------
    int
    """
    return max(60, 3 * (2 * model.n_dof + 2))


def torque_knots(duration: float, intervals: int) -> NDArray:
    """Knots of the torque grid [s]: ``intervals`` pieces whose lengths vary by +-25 % around the mean.

    On a uniform grid a piecewise polynomial has no content at omega h = 2 pi m: a mode at such a
    frequency cannot be reached by the torque (measured: mode 3 of the paper's arm, 106 rad/s, with
    42 pieces over 5 s needs a torque 30 times larger). Lengths that vary along the grid (by the
    golden-ratio sequence, deterministic) leave no frequency unreachable.

    Parameters
    ----------
    duration : float
        Length of the manoeuvre [s].
    intervals : int
        Number of pieces.

    Returns
    -------
    ndarray, shape (intervals + 1,)
        Knot times [s] from 0 to ``duration``.
    """
    k = np.arange(intervals)
    h = 1.0 + 0.25 * np.sin(2 * math.pi * ((k * 0.6180339887498949) % 1.0))
    return np.r_[0.0, np.cumsum(h)] * (duration / h.sum())


def _terminal(model: ArmModel, x: NDArray) -> NDArray:
    """The state at t_f in the hub-fixed frame of the linear model: (r, s, theta, q, rates)."""
    n = model.n_dof
    g, gd = x[:n].copy(), x[n:].copy()
    if not model.rigid_base:
        th, thd = g[model.i_theta], gd[model.i_theta]
        c, s = math.cos(th), math.sin(th)
        R = np.array([[c, -s], [s, c]])
        rs = R.T @ g[:2]
        g[:2] = rs
        gd[:2] = R.T @ gd[:2] - thd * np.array([-rs[1], rs[0]])
    return np.r_[g, gd]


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
        ``max_time`` bounds the wall time of the iterations; ``tol`` is the relative change of the
        residual energy below which the iterations count as stalled.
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
        best iterate's trajectory.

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
    t_start = time.perf_counter()
    model, tf = problem.model, problem.duration
    P = method.intervals or default_intervals(model)
    knots = torque_knots(tf, P)
    h = np.diff(knots)
    T_n = _torque_scale(model, problem.angle, tf)
    u_n = T_n / tf**2 * (2 * math.pi) ** 2
    Lt, Ld = _torque_maps(h)
    H = _objective(problem, h, Lt, Ld, u_n)
    L, lim = _bound_rows(problem, Lt, Ld, h, u_n)
    Hr = _psd_sqrt(H)
    models = problem.models
    lins = [_linear(m) for m in models]
    Ss = [_sensitivity(lin, h) * u_n for lin in lins]          # per unit v
    targets = []
    for m in models:
        zt = np.zeros(2 * m.n_dof + 2)
        zt[m.i_theta] = problem.angle
        targets.append(zt)
    lin0 = lins[0]
    exact = np.array([lin0.i_phi, lin0.n + lin0.i_phi, 2 * lin0.n, 2 * lin0.n + 1])
    S_ext, Qr_ext, target_ext = _extra_modes(model, method.linear_modes, h, u_n, problem.angle, lin0)
    # the robust models' residuals join the nominal one's, weighted; one stacked system
    weights = [math.sqrt(VIBRATION_WEIGHT)] + [math.sqrt(VIBRATION_WEIGHT * problem.robust_weight)] * (len(models) - 1)
    t_build = time.perf_counter() - t_start

    def stacked(rs: list[NDArray], v: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """One system: residuals, sensitivities and tip-amplitude weights of every model, then the extra
        modes' linear prediction, then T, T' at the end."""
        r = np.concatenate([rs[0][:-2]] + [ri[:-2] for ri in rs[1:]] + [S_ext @ v - target_ext, rs[0][-2:]])
        S = np.vstack([Ss[0][:-2]] + [Si[:-2] for Si in Ss[1:]] + [S_ext, Ss[0][-2:]])
        Qr = scipy.linalg.block_diag(*[w * lin.Qr for w, lin in zip(weights, lins)], weights[0] * Qr_ext)
        return r, S, Qr

    def residuals(v: NDArray, rtol: float) -> list[NDArray]:
        torque = _torque(v, knots, u_n)
        out = []
        for m, zt in zip(models, targets):
            tr = simulate(m, torque, tf, t_eval=np.array([0.0, tf]), rtol=rtol, atol=rtol * 1e-3)
            z = _terminal(m, tr.x[:, -1])
            out.append(np.r_[z - zt[:-2], Lt[-1] @ v * u_n, Ld[-1] @ v * u_n])
        return out

    n_exact_rows = exact.copy()
    n_exact_rows[2:] = sum(2 * m.n_dof for m in models) + S_ext.shape[0] + np.array([0, 1])   # T, T' at the end

    def amplitude(rs: list[NDArray]) -> float:
        """Residual tip amplitude of the nominal model's flexible modes (root-sum-square) [um], predicted
        from its terminal state by the linear model."""
        return float(np.linalg.norm(lin0.Qr @ rs[0][:-2]))

    v = np.zeros(P)
    rs0 = [np.r_[-zt[:-2], 0.0, 0.0] for zt in targets]        # the linear model from rest: z = S v
    r, S, Qr = stacked(rs0, v)
    history, message, status = [], "", Status.SOLVED
    t_solve0 = time.perf_counter()
    bang_bang = 2 * math.sqrt(abs(problem.angle) * model.params.rigid_inertia / problem.torque_bound)
    infeasible = (f"turning {math.degrees(problem.angle):.4g} deg in {tf:g} s at rest at both ends is not possible within "
                  f"|T| <= {problem.torque_bound:g} N m, |T'| <= {problem.rate_bound:g} N m/s")
    if tf < bang_bang:           # even the rigid arm's bang-bang torque is too slow
        return _unsolved(problem, knots, Status.INFEASIBLE, f"{infeasible}: the rigid arm needs at least {bang_bang:.4g} s "
                         "(bang-bang); raise the bounds or the duration", time.perf_counter() - t_start)
    robust_design = bool(problem.robust_models)
    d, qp_error = _step(Hr, v, S, r, Qr, n_exact_rows, L, lim, 1.0)
    if qp_error:
        if not robust_design and linear_feasible(problem, method):
            # the stacked QP (with the extra modes' rows) failed where the design model's own has a solution: not
            # a proof that the manoeuvre is impossible
            res = _unsolved(problem, knots, Status.NOT_CONVERGED, f"the first step's QP failed ({qp_error}), but the "
                            f"linearised arm has a torque of {P} pieces within |T| <= {problem.torque_bound:g} N m, "
                            f"|T'| <= {problem.rate_bound:g} N m/s that ends at rest: not shown impossible; try "
                            "Collocation() or another number of torque pieces", time.perf_counter() - t_start)
            return dataclasses.replace(res, stats={**res.stats, "local_infeasibility": True})
        return _unsolved(problem, knots, Status.INFEASIBLE, f"{infeasible} with a torque of {P} pieces (the linearised "
                         f"model's problem has no solution: {qp_error}); raise the bounds, the duration or the torque "
                         "pieces", time.perf_counter() - t_start)
    v = v + d
    best, best_v, worse = math.inf, v, 0
    it, rtol, stepped = 0, method.rtol, False
    robust, objectives = len(models) > 1, []
    relinearised: list[int] = []

    def relinearise(v: NDArray) -> NDArray:
        """The stacked S with the design model's rows linearised along the trajectory of torque v."""
        torque = _torque(v, knots, u_n)
        mid = 0.5 * (knots[1:] + knots[:-1])
        tr = simulate(model, torque, tf, t_eval=np.r_[0.0, mid, tf], rtol=rtol, atol=rtol * 1e-3)
        Ss[0] = _trajectory_sensitivity(model, tr.x[:, 1:-1], np.asarray(torque(mid), dtype=float), tr.x[:, -1], h) * u_n
        return stacked(rs0, v)[1]

    best_r = r
    while True:
        rs = residuals(v, rtol)
        r_new = stacked(rs, v)[0]
        amp, angle_error = amplitude(rs), abs(float(rs[0][lin0.i_phi]))
        history.append((amp * 1e-6, angle_error))
        if options.verbose:                      # the live log of --verbose: shooting's own, as IPOPT's is collocation's
            print(f"single shooting, iteration {it}: predicted residual tip {amp * 1e-6:.4g} m, hub angle error "
                  f"{angle_error:.3g} rad", file=sys.stderr, flush=True)
        if robust:
            # the summed residuals cannot all vanish: the merit is the objective the steps minimise
            objectives.append(_objective_value(Hr, v, Qr, r_new))
            merit = objectives[-1] * (1.0 + (angle_error > ROBUST_ANGLE))
        else:
            merit = amp * 1e-6 + angle_error * problem.model.params.length
        if merit < best:
            best, best_v, best_r, worse = merit, v, r_new, 0
        else:
            worse += 1
        if stepped:                              # Broyden: S learns the change it did not predict
            S = S + np.outer(r_new - r - S @ d, d) / float(d @ d)
        stepped = False
        r = r_new
        it += 1
        if qp_error:
            status, message = Status.FAILED, f"the QP of iteration {it} failed: {qp_error}"
            break
        if amp < SETTLED_AMPLITUDE and angle_error < SETTLED_ANGLE:
            message = f"terminal residual settled after {it} iterations"
            break
        if (robust and len(objectives) > 1 and angle_error < ROBUST_ANGLE
                and abs(objectives[-2] - objectives[-1]) <= ROBUST_SETTLED * objectives[-1]):
            message = (f"the robust objective settled after {it} iterations (changed by "
                       f"{abs(objectives[-2] - objectives[-1]) / objectives[-1]:.1e} of itself in the last one)")
            break
        best_amp = min(a for a, _ in history)
        stalled = worse >= 4 or (worse >= 2 and best_amp <= STALL_AMPLITUDE)
        slow = worse >= 2 or (it >= 4 and history[-1][0] > 0.5 * history[-2][0])     # stalled, or on the way
        if (slow and best_amp > RELINEARISE_AMPLITUDE and not robust and len(relinearised) < RELINEARISATIONS
                and time.perf_counter() - t_start < options.max_time):
            # the linearisation at rest no longer predicts the manoeuvre: from the best iterate on, the
            # sensitivities of its own trajectory
            relinearised.append(it)
            v, r, worse = best_v, best_r, 0
            S = relinearise(v)
            d, qp_error = _step(Hr, v, S, r, Qr, n_exact_rows, L, lim, 1.0)
            v, stepped = v + d, False
            continue
        if stalled:
            if best_amp <= STALL_AMPLITUDE:
                message = (f"the robust objective stopped decreasing after {it} iterations, the nominal model's "
                           "terminal residual at its floor (the integrator's accuracy)" if robust else
                           f"terminal residual at its floor after {it} iterations (the integrator's accuracy)")
            elif L.shape[0]:
                # not a proof of infeasibility: 90 deg in 2 s under |T| <= 100 N m stalls here at 2.7e-7 m,
                # and the collocation NLP solves it (docs/ocp.md, the matrix)
                status = Status.NOT_CONVERGED
                message = (f"the terminal residual stopped at {best_amp:.3g} m after {it} iterations with the bounds "
                           f"active: either no torque of {P} pieces within |T| <= {problem.torque_bound:g} N m, "
                           f"|T'| <= {problem.rate_bound:g} N m/s brings the arm to rest in {tf:g} s, or the "
                           "linearised steps cannot find it; raise the bounds or the duration, or try Collocation()")
            else:
                status = Status.NOT_CONVERGED
                message = (f"the terminal residual stopped at {best_amp:.3g} m after {it} iterations: the linearised "
                           "model does not predict this manoeuvre well enough (too large a rotation or deflection "
                           "for its time); try Collocation()")
            break
        if it >= method.max_iter:
            status = Status.ITERATION_LIMIT
            message = f"{method.max_iter} Newton iterations without the residual settling"
            break
        if time.perf_counter() - t_start > options.max_time:
            status = Status.TIME_LIMIT
            message = f"max_time = {options.max_time:g} s reached after {it} iterations"
            break
        d, qp_error = _step(Hr, v, S, r, Qr, n_exact_rows, L, lim, 1.0)
        v, stepped = v + d, True
    if relinearised:
        message += (f" (the linearisation at rest stalled; sensitivities linearised along the best iterate's "
                    f"trajectory after iteration {', '.join(map(str, relinearised))})")
    v = best_v
    t_solve = time.perf_counter() - t_solve0
    torque = _torque(v, knots, u_n)
    cost = 0.5 * float(v @ H @ v)
    ver, robust = None, ()
    t2 = time.perf_counter()
    if verify_result:
        ver = verify(problem, torque, coast=coast)
        robust = tuple(verify(RestToRest(m, problem.angle, tf), torque, coast=coast) for m in problem.robust_models)
    stats = {"method": f"single shooting ({P} torque pieces, {it} Newton iterations)", "iterations": it,
             "construction_time": t_build, "solve_time": t_solve, "verification_time": time.perf_counter() - t2,
             "intervals": P, "final_time": tf, "angle": problem.angle, "base_in_nlp": "flexible" if not model.rigid_base
             else "rigid", "peak_torque": float(np.abs(torque(np.linspace(0.0, tf, 20 * P + 1))).max()),
             "shooting": history, "relinearised": relinearised}
    x_knots = (np.array([np.interp(knots, ver.trajectory.t, row) for row in ver.trajectory.x]) if ver is not None
               else np.full((model.n_states, knots.size), np.nan))
    return OcpResult(status=status, message=message, cost=cost, torque=torque, t=knots, x=x_knots, stats=stats,
                     verification=ver, robust=robust)


def _extra_modes(model: ArmModel, extra: int, h: NDArray, u_n: float, angle: float, lin0: _Linear
                 ) -> tuple[NDArray, NDArray, NDArray]:
    """The linear prediction of the terminal state of the modes a richer model (``extra`` more) adds.

    Returns S (2 n_rich, P) per unit v, Qr rows of the flexible modes it adds (no design-model mode
    within 10 % of their frequency; the tip amplitude [um] of each), and the target; empty arrays
    for ``extra = 0``.
    """
    P = h.size
    if not extra:
        return np.zeros((0, P)), np.zeros((0, 0)), np.zeros(0)
    from .solve import richer_model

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


def linear_feasible(problem: RestToRest, method: SingleShooting | None = None, *, amplitude: float = 1e-9) -> bool:
    """Whether the linearised model has a torque of the method's pieces within the bounds that ends at rest.

    The question :func:`armocp.ocp.minimum_time` bisects on: it costs matrix exponentials and one
    QP, no simulation.

    Parameters
    ----------
    problem : RestToRest
        A fixed-time problem with bounds.
    method : SingleShooting, optional
        The torque grid.
    amplitude : float
        Residual tip amplitude [m] (root-sum-square over the modes) that counts as at rest.

    Returns
    -------
    bool
    """
    method = method or SingleShooting()
    model, tf = problem.model, problem.duration
    P = method.intervals or default_intervals(model)
    knots = torque_knots(tf, P)
    h = np.diff(knots)
    T_n = _torque_scale(model, problem.angle, tf)
    u_n = T_n / tf**2 * (2 * math.pi) ** 2
    Lt, Ld = _torque_maps(h)
    L, lim = _bound_rows(problem, Lt, Ld, h, u_n)
    lin = _linear(model)
    S = _sensitivity(lin, h) * u_n
    nz = 2 * model.n_dof
    r = np.zeros(nz + 2)
    r[model.i_theta] = -problem.angle
    exact = np.array([lin.i_phi, lin.n + lin.i_phi, nz, nz + 1])
    Hr = _psd_sqrt(_objective(problem, h, Lt, Ld, u_n))
    d, error = _step(Hr, np.zeros(P), S, r, math.sqrt(VIBRATION_WEIGHT) * lin.Qr, exact, L, lim, 1.0)
    left = r + S @ d
    return not error and float(np.linalg.norm(lin.Qr @ left[:nz])) * 1e-6 <= amplitude


def _unsolved(problem: RestToRest, knots: NDArray, status: Status, message: str, elapsed: float) -> OcpResult:
    """A result without a torque worth verifying (zero torque), with its status and message."""
    model = problem.model
    torque = _torque(np.zeros(knots.size - 1), knots, 1.0)
    stats = {"method": f"single shooting ({knots.size - 1} torque pieces)", "iterations": 0, "construction_time": elapsed,
             "solve_time": 0.0, "intervals": knots.size - 1, "final_time": problem.duration, "angle": problem.angle,
             "peak_torque": 0.0, "shooting": [], "relinearised": []}
    return OcpResult(status=status, message=message, cost=math.nan, torque=torque, t=knots,
                     x=np.full((model.n_states, knots.size), np.nan), stats=stats, verification=None)


def _torque(v: NDArray, knots: NDArray, u_n: float) -> PiecewiseQuadraticTorque:
    return PiecewiseQuadraticTorque(knots, 0.0, 0.0, v * u_n)

