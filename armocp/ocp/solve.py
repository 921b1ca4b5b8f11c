"""The front door of the collocation method: transcribe, warm-start, solve with IPOPT, verify."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .. import _validate
from ..errors import ArmocpError, IntegrationError, InvalidType
from ..inputs import PiecewiseQuadraticTorque, TorqueInput
from ..model import ArmModel
from ..simulate import simulate
from .collocation import _bounds, _message, _nlp_for
from .nlp_model import BASES, UNRESOLVED_OMEGA_H, _highest_arm_frequency, _nlp_model, resolving_intervals
from .options import SolverOptions
from .problem import Collocation, RestToRest, SingleShooting, _torque_scale
from .result import OcpResult, Status, status_from_ipopt
from .single_shooting import _unsolved, default_intervals, linear_feasible, solve_single_shooting, torque_knots
from .verification import verify
from .warmstart import _energy_1um, _guess_torque, _initial_point, _scales


def default_method(problem: RestToRest) -> Collocation | SingleShooting:
    """The method :func:`solve_rest_to_rest` takes when none is given (chosen by measurement, docs/ocp.md).

    Single shooting, whose cost does not follow the highest mode (a collocation mesh must resolve
    it) and whose residual reaches the verification's own floor (~1 nm) for 1 to 8 modes; direct
    collocation (40 x Radau-5) for what single shooting does not solve: free final time, a robust
    design by the worst case, a torque free at the ends (``zero_end_torque=False``), the printed equations.

    Parameters
    ----------
    problem : RestToRest

    Returns
    -------
    Collocation or SingleShooting
    """
    worst = bool(problem.robust_models) and problem.robust_measure == "worst"
    return default_method_for(problem.model, free_time=problem.free_time, robust_worst=worst,
                              zero_end_torque=problem.zero_end_torque)


def default_method_for(model: ArmModel, *, free_time: bool = False, robust_worst: bool = False,
                       zero_end_torque: bool = True) -> Collocation | SingleShooting:
    """:func:`default_method` from what it depends on (for callers that have no RestToRest yet, e.g. problem files).

    Parameters
    ----------
    model : ArmModel
        The design model.
    free_time : bool
        A free final time (minimum time).
    robust_worst : bool
        Robust models, with the worst case as the measure.
    zero_end_torque : bool
        T = T' = 0 at both ends (single shooting's torque always is; False needs collocation).

    Returns
    -------
    Collocation or SingleShooting
    """
    if free_time or robust_worst or not zero_end_torque or model.formulation != "derived":
        return Collocation(40, 5)
    return SingleShooting()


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


def solve_rest_to_rest(problem: RestToRest, method: Collocation | SingleShooting | None = None, *,
                       options: SolverOptions | None = None, coast: float = 5.0,
                       initial_guess: OcpResult | TorqueInput | None = None, base: str = "auto",
                       verify_result: bool = True, richer_modes: int = 2) -> OcpResult:
    """Solve a rest-to-rest problem and verify the torque by re-simulation, on the design model and on a richer one.

    Parameters
    ----------
    problem : RestToRest
        What to solve.
    method : Collocation or SingleShooting, optional
        How; default :func:`default_method` (collocation for one mode and for free time, single
        shooting otherwise).
    options : SolverOptions, optional
        IPOPT's settings (collocation); ``max_time`` also bounds single shooting's iterations.
    coast : float
        Coast simulated after the manoeuvre by the verification [s].
    initial_guess : OcpResult or TorqueInput, optional
        Warm start of collocation (single shooting starts from the linear model's optimum).
    base : {"auto", "flexible", "rigid"}
        How a compliant base enters a collocation NLP (see :func:`_solve_collocation`).
    verify_result : bool
        Re-simulate the torque (on the design model, the robust models and the richer model).
    richer_modes : int
        Modes the richer model adds to the design model's (0: no richer verification).

    Returns
    -------
    OcpResult
        ``verification`` on the design model, ``richer`` on the richer model, ``mode_converged``.

    Raises
    ------
    InvalidType
        ``problem``, ``method``, ``options`` or ``initial_guess`` of the wrong type.
    InvalidArgument
        A ``base`` other than "auto", "flexible", "rigid", a bad ``richer_modes``, and what the method refuses.
    """
    if not isinstance(problem, RestToRest):
        raise InvalidType(f"problem must be a RestToRest, got {type(problem).__name__}")
    method = method if method is not None else default_method(problem)
    richer_modes = _validate.integer("richer_modes", richer_modes, low=0, high=20)
    # checked here for every method (single shooting reads neither base nor a warm start)
    if options is not None:
        _validate.instance("options", options, SolverOptions)
    _validate.choice("base", base, BASES)
    if initial_guess is not None and not isinstance(initial_guess, (OcpResult, TorqueInput)):
        raise InvalidType(f"initial_guess must be an OcpResult or a TorqueInput, got {type(initial_guess).__name__}")
    if isinstance(method, SingleShooting):
        try:
            res = solve_single_shooting(problem, method, options=options, coast=coast, verify_result=verify_result)
        except IntegrationError as err:         # an iterate the integrator cannot follow: a status, not a raise
            knots = torque_knots(problem.duration, method.intervals or default_intervals(problem.model))
            res = _unsolved(problem, knots, Status.FAILED, f"single shooting stopped: the simulation of an iterate "
                            f"failed at t = {err.t_reached:.6g} s of {problem.duration:g} s ({err.cause}); for a "
                            "manoeuvre this short or this violent try a longer duration or Collocation()", 0.0)
    elif isinstance(method, Collocation):
        res = _solve_collocation(problem, method, options=options, coast=coast, initial_guess=initial_guess, base=base,
                                 verify_result=verify_result)
        res = _free_time_bracket(problem, method, res, options=options, coast=coast, base=base,
                                 verify_result=verify_result)
    else:
        raise InvalidType(f"method must be a Collocation or a SingleShooting, got {type(method).__name__}")
    return verify_richer(problem, res, richer_modes if verify_result else 0, coast=coast)


def _linear_feasible(problem: RestToRest) -> bool:
    """:func:`linear_feasible`, False where the linearised arm cannot be formed (a second opinion, never an error)."""
    try:
        return linear_feasible(problem)
    except (ArmocpError, ValueError, np.linalg.LinAlgError):
        return False


#: the collocation NLP's bracket on a free final time, as factors of the problem's duration (its guess)
TF_BRACKET = (0.05, 10.0)


def _free_time_bracket(problem: RestToRest, method: Collocation, res: OcpResult, *, options: SolverOptions | None,
                       coast: float, base: str, verify_result: bool, tries: int = 3) -> OcpResult:
    """A free-time result whose final time ended on its bracket (``TF_BRACKET`` x the guessed duration) solved
    again around that time, warm-started, up to ``tries`` times; if it still ends there, status
    ``not_converged`` with a message that says so (the bracket, not the problem, set the time)."""
    lo, hi = TF_BRACKET

    def on_bracket(pr: RestToRest, r: OcpResult) -> bool:
        return (pr.free_time and r.status == Status.SOLVED and (r.final_time <= lo * pr.duration * (1 + 1e-6)
                                                              or r.final_time >= hi * pr.duration * (1 - 1e-6)))
    first = problem.duration
    for _ in range(tries):
        if not on_bracket(problem, res):
            return res
        problem = dataclasses.replace(problem, duration=res.final_time)
        res = _solve_collocation(problem, method, options=options, coast=coast, initial_guess=res, base=base,
                                 verify_result=verify_result)
    if not on_bracket(problem, res):
        return res
    return dataclasses.replace(res, status=Status.NOT_CONVERGED, message=(
        f"the final time {res.final_time:.6g} s stayed on its bracket ([{lo:g}, {hi:g}] x the guessed duration) after "
        f"{tries} re-solves from a guess of {first:.6g} s: the bracket, not the problem, sets it"))


def verify_richer(problem: RestToRest, res: OcpResult, richer_modes: int, *, coast: float = 5.0) -> OcpResult:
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
    full = dataclasses.replace(problem, model=rich, robust_models=(), duration=res.final_time,
                               free_time=False, objective={"jerk": 1.0})
    ver = verify(full, res.torque, coast=coast)
    stats = {**res.stats, "richer_verification_time": time.perf_counter() - t0}
    return dataclasses.replace(res, richer=ver, richer_modes=rich.modes, stats=stats)


def _solve_collocation(problem: RestToRest, method: Collocation | None = None, *, options: SolverOptions | None = None,
                       coast: float = 5.0, initial_guess: OcpResult | TorqueInput | None = None, base: str = "auto",
                       verify_result: bool = True) -> OcpResult:
    """Solve the rest-to-rest problem by direct collocation with IPOPT, then verify by re-simulation.

    ``initial_guess``: None (the cycloidal torque), a previous :class:`OcpResult` (any mesh; its
    final time too for a free-time problem) or any TorqueInput; the warm start is its forward
    simulation. ``options`` (:class:`SolverOptions`) sets IPOPT's tolerance, limits, linear solver
    and verbosity.

    The torque bound holds on the whole manoeuvre: besides |T| <= bound at every mesh and
    collocation point, |T_k| + |T''| h^2 / 8 <= bound at both ends of every interval, a sufficient
    condition for the quadratic piece (conservative by at most |T''| h^2 / 8, which vanishes as h^2).

    The NLP is built once per model set, mesh and option set, and cached on the model: later
    problems with the same structure (other angles, durations, bounds, weights) reuse it
    (``stats["nlp_cached"]``, ``stats["nlp_build_time"]``).

    ``base``: how a compliant base enters the NLP (the verification always simulates the full
    model): "auto" takes a base the mesh does not resolve (omega h > 10) as rigid, "flexible"
    keeps it (an unresolved base's end state is then free: see :func:`_nlp_model`), "rigid"
    always takes it as rigid.

    Never raises for solver failures: the status says what happened and the last iterate is returned.
    """
    if not isinstance(problem, RestToRest):
        raise InvalidType(f"problem must be a RestToRest, got {type(problem).__name__}")
    method = method or Collocation()
    if not isinstance(method, Collocation):
        raise InvalidType(f"method must be a Collocation, got {type(method).__name__}")
    options = _validate.instance("options", options if options is not None else SolverOptions(), SolverOptions)
    _validate.choice("base", base, BASES)
    coast = _validate.positive("coast", coast, unit="s")
    t0 = time.perf_counter()
    guess, tf0 = _guess_torque(problem, initial_guess)
    pairs = [_nlp_model(m, tf0, method.intervals, base) for m in problem.models]
    models = tuple(m for m, _, _ in pairs)
    warms = [simulate(m, guess, tf0, t_eval=np.linspace(0, tf0, 20 * method.intervals + 1), rtol=1e-8, atol=1e-11)
             for m in models]
    Tn = _torque_scale(problem.model, problem.angle, tf0)
    ys, an, us, rs = _scales(problem, models, warms, Tn, tf0)
    nlp, cached = _nlp_for(problem, models, method, options.ipopt())
    w = problem.objective
    e_ref = [_energy_1um(m) for m in problem.robust_models]
    # the objective is normalised by the problem's own magnitudes (not the warm start's), so it is
    # the same function whatever the guess: (T / T_n)^2, (T' / T'_n)^2, (T'' / T''_n)^2, t_f / duration
    T_n = _torque_scale(problem.model, problem.angle, problem.duration)
    dT_n = T_n / problem.duration * 2 * math.pi
    u_n = dT_n / problem.duration * 2 * math.pi
    iT = nlp.layout["iT"]
    weights = [w.get("effort", 0.0) * (ys[iT] / T_n) ** 2, w.get("rate", 0.0) * (ys[iT + 1] / dT_n) ** 2,
               w.get("jerk", 0.0) * (us / u_n) ** 2, w.get("time", 0.0) * tf0 / problem.duration, problem.robust_weight]
    P = np.concatenate([[tf0], ys, an, [us], rs, weights, e_ref])
    lbz, ubz, lbg, ubg = _bounds(problem, nlp, ys, free_base_end=pairs[0][2])
    z0 = _initial_point(nlp, warms, guess, tf0, ys, an, us, models)
    if nlp.sizes["s"][1]:           # the epigraph variable starts feasible: the warm start's worst E_j / E_1um
        ny_, n1_ = nlp.sizes["Ys"]
        y_end = z0[: ny_ * n1_].reshape((ny_, n1_), order="F")[:, -1] * ys
        xo_ = nlp.layout["xo"]
        z0[-1] = max(float(m.energy(y_end[xo_[k + 1]:xo_[k + 2]])) / e for k, (m, e) in enumerate(zip(models[1:], e_ref)))
    t_build = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        sol = nlp.solver(x0=np.clip(z0, lbz, ubz), p=P, lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
    except RuntimeError as err:      # an evaluation error IPOPT could not recover from: report, keep the guess
        sol = {"x": np.clip(z0, lbz, ubz), "f": np.nan, "g": np.full(nlp.n_constraints, np.nan)}
        solver_error = str(err).strip().splitlines()[-1]
    else:
        solver_error = ""
    t_solve = time.perf_counter() - t1
    st = nlp.solver.stats()
    ret = st.get("return_status", "") if not solver_error else f"evaluation error: {solver_error}"
    status = status_from_ipopt(ret)
    zs = np.array(sol["x"]).ravel()
    sizes, lay = nlp.sizes, nlp.layout
    ny, N1 = sizes["Ys"]
    N = N1 - 1
    Y = zs[: ny * N1].reshape((ny, N1), order="F") * ys[:, None]
    off = ny * N1 + ny * N * method.degree + lay["na"] * N * method.degree
    jerk = zs[off: off + N] * us
    tf = zs[off + N] * tf0 if problem.free_time else tf0
    tm = np.linspace(0.0, tf, N1)
    torque = PiecewiseQuadraticTorque(tm, Y[lay["iT"], 0], Y[lay["idT"], 0], jerk)
    message = _message(status, ret, np.array(sol["g"]).ravel(), nlp, problem, tf / N)
    stats = {"method": f"collocation ({method.scheme.capitalize()}-{method.degree}, {N} intervals)",
             "ipopt_status": ret, "iterations": int(st.get("iter_count", -1)), "construction_time": t_build,
             "solve_time": t_solve, "nlp_cached": cached, "nlp_build_time": nlp.build_time,
             "n_variables": nlp.n_variables, "n_constraints": nlp.n_constraints,
             "intervals": N, "degree": method.degree, "scheme": method.scheme,
             "transcription_base": pairs[0][1], "base_in_nlp": "rigid" if models[0].rigid_base else "flexible",
             "final_time": tf, "angle": problem.angle,
             "peak_torque": float(np.abs(torque(np.linspace(0.0, tf, 20 * N + 1))).max())}
    if status == Status.INFEASIBLE and not problem.free_time and not problem.robust_models and _linear_feasible(problem):
        # IPOPT's infeasibility is local: where the linearised arm has a torque of single shooting's pieces within
        # the bounds that ends at rest, the problem is not shown to be impossible (a finer mesh often solves it)
        status, stats["local_infeasibility"] = Status.NOT_CONVERGED, True
        message = (f"IPOPT: {ret} on this mesh ({N} intervals), a local infeasibility: the linearised arm has a torque "
                   f"within |T| <= {problem.torque_bound:g} N m, |T'| <= {problem.rate_bound:g} N m/s that ends at rest, "
                   "so the problem is not shown impossible; refine the mesh (solve_refined) or use SingleShooting()")
    w_arm = _highest_arm_frequency(problem.model)
    stats["arm_omega_h"] = w_arm * tf / N
    if status != Status.SOLVED and w_arm * tf / N > UNRESOLVED_OMEGA_H:
        message += (f"; the arm's highest mode ({w_arm:.4g} rad/s) is not resolved by the mesh (omega h = "
                    f"{w_arm * tf / N:.3g}): use at least {resolving_intervals(problem):d} intervals")
    full_tf = dataclasses.replace(problem, duration=tf) if tf != problem.duration else problem
    ver, robust = None, ()
    t2 = time.perf_counter()
    if verify_result:
        xo = lay["xo"]
        ver = verify(full_tf, torque, Y[: xo[1]], tm, coast=coast, state_names=models[0].state_names)
        robust = tuple(verify(dataclasses.replace(full_tf, model=m, robust_models=()), torque,
                              Y[xo[k + 1]: xo[k + 2]], tm, coast=coast, state_names=models[k + 1].state_names)
                       for k, m in enumerate(problem.robust_models))
    stats["verification_time"] = time.perf_counter() - t2
    return OcpResult(status=status, message=message, cost=float(sol["f"]), torque=torque, t=tm,
                     x=Y[: lay["xo"][1]], stats=stats, verification=ver, robust=robust)
