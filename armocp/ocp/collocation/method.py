"""The collocation method's solve: transcribe (:mod:`.transcription`), warm-start and scale (:mod:`.warmstart`),
solve with IPOPT, verify; a free final time that ends on its bracket solved again around it."""

from __future__ import annotations

import dataclasses
import math
import threading
import time

import numpy as np

from ... import _validate
from ...errors import ArmocpError, InvalidArgument, InvalidType
from ...inputs import PiecewiseQuadraticTorque, TorqueInput
from ...model import ArmModel
from ...simulation import simulate
from ..constraints import BASE_OUTPUTS
from ..options import SolverOptions
from ..problem import Collocation, RestToRest, _torque_scale
from ..result import OcpResult, Status, status_from_ipopt
from ..shooting.linear_step import linear_feasible
from ..verification import verify
from . import condensed
from .nlp_model import BASE_TRANSITION_ERROR, BASES, UNRESOLVED_OMEGA_H, _highest_arm_frequency, _nlp_model, resolving_intervals
from .transcription import _bounds, _message, _nlp_for, _on_model, _path_scale
from .warmstart import _energy_1um, _guess_torque, _initial_point, _scales, _torque_jerk, _torque_rate

__all__ = ["solve_collocation"]


def solve_collocation(problem: RestToRest, method: Collocation | None = None, *, options: SolverOptions | None = None,
                      coast: float = 5.0, initial_guess: OcpResult | TorqueInput | None = None, base: str = "auto",
                      verify_result: bool = True) -> OcpResult:
    """Solve a rest-to-rest problem by direct collocation with IPOPT, then verify by re-simulation.

    One NLP solve (:func:`_solve_once`); for a free final time that ended on its bracket
    (:data:`TF_BRACKET` x the guessed duration), solved again around that time (:func:`_free_time_bracket`).
    Solves on one model from several threads take turns (the NLPs cached on the model are one solver's state);
    solves on distinct models run side by side.

    Parameters
    ----------
    problem : RestToRest
        What to solve.
    method : Collocation, optional
        The mesh and the scheme (default ``Collocation()``).
    options : SolverOptions, optional
        IPOPT's tolerance, limits, linear solver and verbosity.
    coast : float
        Coast simulated after the manoeuvre by the verification [s].
    initial_guess : OcpResult or TorqueInput, optional
        Warm start: None (the cycloidal torque), a previous result (any mesh; its final time too for a
        free-time problem) or any torque; the warm start is its forward simulation.
    base : {"auto", "flexible", "rigid"}
        How a compliant base enters the NLP (see :func:`_solve_once`).
    verify_result : bool
        Re-simulate the torque (on the design model and the robust models).

    Returns
    -------
    OcpResult
        Never raises for solver failures: the status says what happened and the last iterate is returned.

    Raises
    ------
    InvalidType
        ``problem``, ``method`` or ``options`` of the wrong type.
    InvalidArgument
        A bad ``base`` or ``coast``; ``method.condensed=True`` on a problem the condensed transcription does not take
        (:func:`.condensed.refusal` names what).
    """
    with _model_lock(problem.model):
        res = _solve_once(problem, method, options=options, coast=coast, initial_guess=initial_guess, base=base,
                          verify_result=verify_result)
        return _free_time_bracket(problem, method, res=res, options=options, coast=coast, base=base,
                                  verify_result=verify_result)


_LOCKS = threading.Lock()


def _model_lock(model: ArmModel) -> threading.RLock:
    """The lock that one collocation solve on ``model`` holds: the NLPs cached on a model (and the condensed
    route's buffers) are one solver's state, so two threads solving on one model take turns (a fresh model per
    thread runs them side by side)."""
    with _LOCKS:
        return model.cached("ocp.collocation_lock", threading.RLock)


#: IPOPT's options for the collocation NLP beyond :meth:`SolverOptions.ipopt`: MUMPS without its own scaling and
#: permutation (MC64) of the KKT matrix, which the scaled NLP does not need and which made the solves of the
#: paper's case on five modes inaccurate enough to take 33 iterations instead of 4 (benchmarks/bench_collocation.py)
IPOPT_OPTIONS = {"ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0}

#: the collocation NLP's bracket on a free final time, as factors of the problem's duration (its guess)
TF_BRACKET = (0.05, 10.0)


def _free_time_bracket(problem: RestToRest, method: Collocation | None, *, res: OcpResult, options: SolverOptions | None,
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
        res = _solve_once(problem, method, options=options, coast=coast, initial_guess=res, base=base,
                          verify_result=verify_result)
    if not on_bracket(problem, res):
        return res
    return dataclasses.replace(res, status=Status.NOT_CONVERGED, message=(
        f"the final time {res.final_time:.6g} s stayed on its bracket ([{lo:g}, {hi:g}] x the guessed duration) after "
        f"{tries} re-solves from a guess of {first:.6g} s: the bracket, not the problem, sets it"))


def _check_base_end(problem: RestToRest, method: Collocation, nlp_model: ArmModel, note: str, free: bool,
                    base: str) -> None:
    """Refuse a given final state that moves the base where the NLP cannot impose the base's end state.

    Where the base is rigid in the NLP, or in it with its end state free (:func:`_nlp_model`), the base's end
    is not a condition of the NLP: a ``final_state`` that puts it anywhere but at rest would be dropped, and the
    torque solved for another problem."""
    model = problem.model
    if problem.final_state is None or model.rigid_base or not (free or nlp_model.rigid_base):
        return
    idx = [i for j in range(model.i_base.start, model.i_base.stop) for i in (j, model.n_dof + j)]
    end = problem.x_final[idx]
    if np.any(end != 0.0):
        moved = ", ".join(f"{model.state_names[i]}={v:.6g}" for i, v in zip(idx, end) if v != 0.0)
        raise InvalidArgument(
            f"final_state has the base away from rest ({moved}), but on Collocation(intervals={method.intervals}, "
            f"degree={method.degree}, scheme={method.scheme!r}) the base is {note}: its end state is no condition "
            "of the NLP; allowed: the base at rest (its entries 0) here, SingleShooting()"
            + (", or base='auto' or 'flexible'" if base == "rigid" else "")
            + f" on a mesh that carries the base mode (more intervals: N |R(i omega h) - exp(i omega h)| <= "
              f"{BASE_TRANSITION_ERROR:g})")


def _solve_once(problem: RestToRest, method: Collocation | None = None, *, options: SolverOptions | None = None,
                coast: float = 5.0, initial_guess: OcpResult | TorqueInput | None = None, base: str = "auto",
                verify_result: bool = True) -> OcpResult:
    """One NLP solve of the rest-to-rest problem by direct collocation with IPOPT, then verify by re-simulation.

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
    if base == "auto" and any(c.output in BASE_OUTPUTS for c in problem.constraints):
        base = "flexible"                            # a bound on the base needs the base in the NLP
    pairs = [_nlp_model(m, tf0, intervals=method.intervals, base=base, degree=method.degree,
                        scheme=method.scheme) for m in problem.models]
    models = tuple(m for m, _, _ in pairs)
    _check_base_end(problem, method, models[0], pairs[0][1], pairs[0][2], base)
    names = problem.model.state_names
    starts = _starts(problem, models)
    t_warm = np.linspace(0, tf0, 20 * method.intervals + 1)
    tw0 = time.perf_counter()
    warms = [simulate(m, guess, tf0, t_eval=t_warm, rtol=1e-8, atol=1e-11, x0=None if problem.from_rest else x0)
             for m, x0 in zip(models, starts)]
    t_warm_start = time.perf_counter() - tw0
    Tn = _torque_scale(problem.model, problem.rotation, tf0)
    ys, an, us, rs = _scales(problem, models, warms=warms, torque_scale=Tn, tf=tf0)
    if options.solver == "fatrop" and problem.free_time:
        raise InvalidArgument("options.solver='fatrop' with a free final time: fatrop takes a fixed final time; "
                              "allowed: solver='ipopt'")
    solver_opts = options.fatrop() if options.solver == "fatrop" else {**options.ipopt(), **IPOPT_OPTIONS}
    refused = condensed.refusal(problem, method, options.solver)
    if method.condensed is True and refused:
        raise InvalidArgument(f"method.condensed=True: the condensed transcription does not take {refused}; allowed: "
                              "condensed='auto' or False (the full transcription)")
    if method.condensed is not False and not refused:
        return _solve_condensed(problem, method, options=options, coast=coast, verify_result=verify_result, t0=t0,
                                models=models, pairs=pairs, starts=starts, warms=warms, guess=guess,
                                scales=(ys, an, us, rs), opts=solver_opts, t_warm_start=t_warm_start)
    nlp, cached = _nlp_for(problem, models, method=method, opts=solver_opts, solver_name=options.solver)
    lay = nlp.layout
    w = problem.objective
    e_ref = [_energy_1um(m) for m in problem.robust_models]
    # the objective is normalised by the problem's own magnitudes (not the warm start's), so it is
    # the same function whatever the guess: (T / T_n)^2, (T' / T'_n)^2, (T'' / T''_n)^2, t_f / duration,
    # (tip / tip_n)^2, max(T theta', 0) / E_n
    T_n = _torque_scale(problem.model, problem.rotation, problem.duration)
    dT_n = T_n / problem.duration * 2 * math.pi
    u_n = dT_n / problem.duration * 2 * math.pi
    iT = lay["iT"]
    pn = ys[iT] * ys[lay["ith_dot"]]
    x_final = np.concatenate([_on_model(m, names, problem.x_final) for m in models])
    for k, m in enumerate(models):
        x_final[lay["xo"][k] + m.i_theta] = 0.0      # the robust models' energy at the end, about the end state
    values = {"duration": [tf0], "ys": ys, "an": an, "us": [us], "rs": rs,
              "w": [w.get("effort", 0.0) * (ys[iT] / T_n) ** 2, w.get("rate", 0.0) * (ys[iT + 1] / dT_n) ** 2,
                    w.get("jerk", 0.0) * (us / u_n) ** 2],
              "w_time": [w.get("time", 0.0) * tf0 / problem.duration], "w_robust": [problem.robust_weight],
              "e_ref": e_ref, "w_vibration": [w.get("vibration", 0.0) / problem.tip_scale**2],
              "w_energy": [w.get("motor_energy", 0.0) / problem.energy_scale], "pn": [pn], "x_final": x_final,
              "path_scales": [_path_scale(problem.constraints[i]) for _, i, _ in lay["paths"]]}
    P = np.concatenate([np.asarray(values[k], dtype=float).ravel() for k in lay["parameters"]])
    lbz, ubz, lbg, ubg = _bounds(problem, nlp, scale_y=ys, free_base_end=pairs[0][2], starts=starts)
    z0 = _initial_point(nlp, warms, torque=guess, tf=tf0, ys=ys, an=an, us=us, models=models, pn=pn)
    if nlp.sizes["s"][1]:           # the epigraph variable starts feasible: the warm start's worst E_j / E_1um
        ny_, n1_ = nlp.sizes["Ys"]
        y_end = z0[: ny_ * n1_].reshape((ny_, n1_), order="F")[:, -1] * ys
        xo_ = lay["xo"]
        xf_ = x_final
        z0[lay["offsets"]["s"]] = max(float(m.energy(y_end[xo_[k + 1]:xo_[k + 2]] - xf_[xo_[k + 1]:xo_[k + 2]])) / e
                                      for k, (m, e) in enumerate(zip(models[1:], e_ref)))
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
    sizes, offs = nlp.sizes, lay["offsets"]
    ny, N1 = sizes["Ys"]
    N = N1 - 1
    Y = zs[: ny * N1].reshape((ny, N1), order="F") * ys[:, None]
    jerk = zs[offs["Us"]: offs["Us"] + N] * us
    tf = zs[offs["tf"]] * tf0 if problem.free_time else tf0
    tm = np.linspace(0.0, tf, N1)
    torque = PiecewiseQuadraticTorque(tm, Y[lay["iT"], 0], Y[lay["idT"], 0], jerk)
    message = _message(problem, nlp, status=status, ret=ret, gval=np.array(sol["g"]).ravel(), h=tf / N)
    stats = {"method": f"collocation ({method.scheme.capitalize()}-{method.degree}, {N} intervals)",
             "transcription": "full", "ipopt_status": ret, "iterations": int(st.get("iter_count", -1)),
             "construction_time": t_build, "warm_start_time": t_warm_start, "solve_time": t_solve,
             "evaluation_times": _evaluation_times(st),
             "nlp_cached": cached, "nlp_build_time": nlp.build_time,
             "n_variables": nlp.n_variables, "n_constraints": nlp.n_constraints,
             "intervals": N, "degree": method.degree, "scheme": method.scheme,
             "transcription_base": pairs[0][1], "base_in_nlp": "rigid" if models[0].rigid_base else "flexible",
             "final_time": tf, "angle": problem.angle, "rotation": problem.rotation,
             "peak_torque": float(np.abs(torque(np.linspace(0.0, tf, 20 * N + 1))).max())}
    return _finish(problem, status=status, ret=ret, message=message, stats=stats, torque=torque, tm=tm, Y=Y,
                   cost=float(sol["f"]), xo=lay["xo"], models=models, coast=coast, verify_result=verify_result)


def _finish(problem: RestToRest, *, status: Status, ret: str, message: str, stats: dict, torque: PiecewiseQuadraticTorque,
            tm: np.ndarray, Y: np.ndarray, cost: float, xo: np.ndarray, models: tuple[ArmModel, ...], coast: float,
            verify_result: bool) -> OcpResult:
    """The result of either transcription: a local infeasibility told apart, the mesh's hint, the verification."""
    tf = float(tm[-1])
    N = tm.size - 1
    if (status == Status.INFEASIBLE and not problem.free_time and not problem.robust_models and not problem.constraints
            and problem.from_rest and problem.to_rest and _linear_feasible(problem)):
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
        ver = verify(full_tf, torque, x_mesh=Y[: xo[1]], t_mesh=tm, coast=coast, state_names=models[0].state_names)
        robust = tuple(verify(dataclasses.replace(full_tf.on_model(m), robust_models=()), torque,
                              x_mesh=Y[xo[k + 1]: xo[k + 2]], t_mesh=tm, coast=coast,
                              state_names=models[k + 1].state_names)
                       for k, m in enumerate(problem.robust_models))
    stats["verification_time"] = time.perf_counter() - t2
    return OcpResult(status=status, message=message, cost=cost, torque=torque, t=tm, x=Y[: xo[1]], stats=stats,
                     verification=ver, robust=robust)


def _solve_condensed(problem: RestToRest, method: Collocation, *, options: SolverOptions, coast: float,
                     verify_result: bool, t0: float, models: tuple[ArmModel, ...], pairs: list, starts: list[np.ndarray],
                     warms: list, guess: TorqueInput, scales: tuple, opts: dict, t_warm_start: float) -> OcpResult:
    """One solve by the condensed transcription (:mod:`.condensed`), its result as the full transcription's."""
    model = models[0]
    ys, an, us, rs = scales
    end = _on_model(model, problem.model.state_names, problem.x_final)
    t_build = time.perf_counter() - t0
    t1 = time.perf_counter()
    out = condensed.solve_condensed(problem, method, model=model, opts=opts, warm=warms[0], guess=guess,
                                    scales=(np.asarray(ys, dtype=float), np.asarray(an, dtype=float), us,
                                            np.asarray(rs, dtype=float)),
                                    start=starts[0], end=end, free_base_end=pairs[0][2], torque_rate=_torque_rate,
                                    torque_jerk=_torque_jerk)
    t_solve = time.perf_counter() - t1
    st = out["stats"]
    ret = st.get("return_status", "") if not out["error"] else f"evaluation error: {out['error']}"
    status = status_from_ipopt(ret)
    N, tf = method.intervals, problem.duration
    tm = np.linspace(0.0, tf, N + 1)
    Y = out["Y"]
    torque = PiecewiseQuadraticTorque(tm, Y[model.n_states, 0], Y[model.n_states + 1, 0], out["jerk"])
    message = "optimal solution found" if status == Status.SOLVED else f"IPOPT: {ret}; " + _gap_text(out["gap"], N, tf)
    stats = {"method": f"collocation ({method.scheme.capitalize()}-{method.degree}, {N} intervals)",
             "transcription": "condensed", "ipopt_status": ret, "iterations": int(st.get("iter_count", -1)),
             "construction_time": t_build, "warm_start_time": t_warm_start, "solve_time": t_solve,
             "evaluation_times": _evaluation_times(st), "nlp_cached": out["cached"], "nlp_build_time": out["build_time"],
             "n_variables": out["n_variables"], "n_constraints": out["n_constraints"], "condensed": out["counts"],
             "intervals": N, "degree": method.degree, "scheme": method.scheme,
             "transcription_base": pairs[0][1], "base_in_nlp": "rigid" if model.rigid_base else "flexible",
             "final_time": tf, "angle": problem.angle, "rotation": problem.rotation,
             "peak_torque": float(np.abs(torque(np.linspace(0.0, tf, 20 * N + 1))).max())}
    return _finish(problem, status=status, ret=ret, message=message, stats=stats, torque=torque, tm=tm, Y=Y,
                   cost=out["cost"], xo=np.r_[0, model.n_states], models=models, coast=coast,
                   verify_result=verify_result)


def _gap_text(gap: np.ndarray, N: int, tf: float) -> str:
    """Where the condensed NLP's largest remaining violation is (its constraints are the continuity alone)."""
    if not (gap.size and np.all(np.isfinite(gap))):
        return ("the collocation blocks (each interval's equations of motion, solved by Newton's method) could not "
                "be solved at the last iterate, so the continuity has no value there; allowed: a finer mesh, a "
                "longer duration, or condensed=False (the full transcription)")
    i = int(np.argmax(np.abs(gap)))
    k = i // (gap.size // N)
    return (f"the largest remaining violation ({abs(gap[i]):.3g}, scaled) is in the continuity on interval {k} "
            f"(t = {k * tf / N:.3g} s)")


#: the NLP solver's function evaluations, by kind (:func:`_evaluation_times`): its own callback names
EVALUATIONS = {"hessian": ("nlp_hess_l",), "jacobian": ("nlp_jac_g",), "other": ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_grad")}


def _evaluation_times(st: dict) -> dict[str, float]:
    """Wall time [s] of the NLP solver's function evaluations in one solve, by kind (:data:`EVALUATIONS`: the
    Lagrangian's Hessian, the constraints' Jacobian, the rest), from its own counters (``t_wall_<name>``)."""
    return {kind: float(sum(st.get(f"t_wall_{name}", 0.0) for name in names)) for kind, names in EVALUATIONS.items()}


def _starts(problem: RestToRest, models: tuple[ArmModel, ...]) -> list[np.ndarray]:
    """Each NLP model's state at t = 0: the problem's start read by state name; a robust model's start by a
    torque (``problem.start``) simulated on that model (:meth:`RestToRest.on_model`)."""
    names = problem.model.state_names
    out = [_on_model(models[0], names, problem.x0)]
    for m in models[1:]:
        x0 = problem.on_model(m).x0 if problem.start is not None else problem.x0
        out.append(_on_model(m, m.state_names if problem.start is not None else names, x0))
    return out


def _linear_feasible(problem: RestToRest) -> bool:
    """:func:`linear_feasible`, False where the linearised arm cannot be formed (a second opinion, never an error)."""
    try:
        return linear_feasible(problem)
    except (ArmocpError, ValueError, np.linalg.LinAlgError):
        return False
