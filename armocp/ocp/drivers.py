"""Drivers built on solve_rest_to_rest: mesh refinement and minimum time."""

from __future__ import annotations

import dataclasses
import math

from .. import _validate
from ..errors import InvalidArgument
from ..inputs import TorqueInput
from ..model import ArmModel
from .nlp_model import resolving_intervals
from .options import SolverOptions
from .problem import Collocation, RestToRest, cycloid_duration
from .result import OcpResult, Status
from .solve import solve_rest_to_rest


def solve_refined(problem: RestToRest, method: Collocation | None = None, *, residual_tol: float = 1e-6,
                  max_intervals: int = 640, progress: bool = False, options: SolverOptions | None = None,
                  coast: float = 5.0, base: str = "auto", initial_guess: OcpResult | TorqueInput | None = None
                  ) -> OcpResult:
    """Solve, verify, and double the number of intervals until the verified residual tip amplitude
    (of the nominal model) is below ``residual_tol`` [m] (or ``max_intervals`` is reached; then the
    status says so). Each mesh is warm-started from the solution on the previous one; a mesh on
    which the NLP is not solved (infeasible, iteration or time limit) ends the loop with its status.

    The first mesh has at least :func:`resolving_intervals` intervals (omega h <= 8 for the arm's
    highest free-hub mode): on coarser meshes unresolved arm modes make IPOPT stall.

    ``result.stats["refinement"]`` lists (intervals, verified residual [m]) for every mesh tried;
    ``progress`` shows a progress bar (one step per mesh) on stderr.

    With ``base="auto"`` (the default) a stiff base the mesh does not resolve is rigid in the NLP,
    which leaves a floor (~1e-7 m for the paper's case: the compliance detunes the arm's mode).
    When doubling the mesh no longer halves the verified residual above the tolerance, the same
    mesh is solved again with the compliant base in the NLP (``base="flexible"``, warm-started) and
    the refinement goes on from there; ``stats["base_switch"]`` is the mesh where that happened.

    ``options``, ``coast``, ``base`` and ``initial_guess`` are those of :func:`solve_rest_to_rest`
    (the guess is used on the first mesh).
    """
    from tqdm.std import tqdm

    method = method or Collocation(intervals=20)
    start = resolving_intervals(problem)
    if start > max_intervals:
        raise InvalidArgument(f"resolving the arm's highest mode over {problem.duration:g} s needs at least {start} intervals, "
                         f"more than max_intervals={max_intervals}: shorten the manoeuvre, use fewer modes or raise "
                         "max_intervals")
    if method.intervals < start:            # never start on a mesh that cannot carry the arm's modes
        method = dataclasses.replace(method, intervals=start)
    residual_tol = _validate.positive("residual_tol", residual_tol, unit="m")
    history = []
    guess = initial_guess
    base_switch = None
    steps = 2 + max(0, math.floor(math.log2(max_intervals / method.intervals)))
    with tqdm(total=steps, desc="mesh refinement", unit="mesh", disable=not progress, leave=False) as bar:
        while True:
            res = solve_rest_to_rest(problem, method, initial_guess=guess, options=options, coast=coast, base=base)
            resid = res.verification.residual_tip_amplitude if res.verification else math.inf
            history.append((method.intervals, resid))
            bar.update(1)
            bar.set_postfix(intervals=method.intervals, residual=f"{resid:.2e} m")
            # a finer mesh does not make an infeasible or failed NLP solvable: stop and report it
            if not res.success or resid <= residual_tol:
                break
            guess = res
            stalled = len(history) >= 2 and resid > 0.5 * history[-2][1]
            rigid_floor = base == "auto" and not problem.model.rigid_base and res.stats["base_in_nlp"] == "rigid"
            if stalled and rigid_floor:
                base = "flexible"                      # the rigid-base floor: carry the compliant base, same mesh
                base_switch = method.intervals
                continue
            if 2 * method.intervals > max_intervals:
                break
            method = dataclasses.replace(method, intervals=2 * method.intervals)
    stats = {**res.stats, "refinement": history, "base_switch": base_switch}
    status, message = res.status, res.message
    if res.success and resid > residual_tol:
        status = Status.NOT_CONVERGED
        message = (f"verified residual {resid:.3g} m is above residual_tol = {residual_tol:g} m at the largest mesh "
                   f"({method.intervals} intervals); raise max_intervals or the degree")
    return dataclasses.replace(res, status=status, message=message, stats=stats)


def minimum_time(model: ArmModel, angle: float, torque_bound: float, *, rate_bound: float = math.inf,
                 residual_tol: float = 1e-6, method: Collocation | None = None,
                 smoothing: tuple[float, ...] = (1e-6, 1e-5, 1e-4, 1e-3, 1e-2), options: SolverOptions | None = None,
                 coast: float = 5.0, base: str = "auto") -> OcpResult:
    """The shortest rest-to-rest manoeuvre under |T| <= torque_bound whose *verified* residual tip
    amplitude is below ``residual_tol`` [m].

    Solves the free-final-time problem with the objective t_f / t_guess + w int (T''/T''_n)^2 dt for
    the smoothing weights w in ``smoothing``, smallest first, and returns the first whose
    re-simulation (flexible base included) meets the tolerance: the time-optimal torque is
    bang-bang-like, and the faster its switches the more it excites what the NLP does not carry
    (the stiff base when it is rigid in the transcription). The initial guess is the cycloidal
    torque at the duration where its peak equals the bound (feasible for the rigid arm).

    ``result.stats["smoothing"]`` lists (w, t_f [s], verified residual [m], status) for each try;
    the status is "not_converged" when no weight meets the tolerance (the last result is returned).
    ``options``, ``coast`` and ``base`` are those of :func:`solve_rest_to_rest`.
    """
    torque_bound = _validate.positive("torque_bound", torque_bound, unit="N m")
    angle = _validate.real("angle", angle, unit="rad")
    if angle == 0:
        raise InvalidArgument("angle=0 is not a manoeuvre: give a nonzero rotation [rad]")
    if not smoothing or isinstance(smoothing, str):
        raise InvalidArgument(f"smoothing={smoothing!r} must be a non-empty sequence of weights > 0")
    smoothing = tuple(_validate.positive("smoothing", w) for w in smoothing)
    residual_tol = _validate.positive("residual_tol", residual_tol, unit="m")
    method = method or Collocation(80, 5)
    guess = cycloid_duration(model, angle, torque_bound) * 1.05
    history, res = [], None
    for w in sorted(smoothing):
        problem = RestToRest(model, angle, guess, torque_bound=torque_bound, rate_bound=rate_bound, free_time=True,
                             objective={"time": 1.0, "jerk": float(w)})
        res = solve_rest_to_rest(problem, method, options=options, coast=coast, base=base)
        resid = res.verification.residual_tip_amplitude if res.verification else math.inf
        history.append((float(w), res.final_time, resid, res.status))
        if res.success and resid <= residual_tol:
            break
    stats = {**res.stats, "smoothing": history}
    status, message = res.status, res.message
    if not (res.success and history[-1][2] <= residual_tol):
        status = Status.NOT_CONVERGED
        message = (f"no smoothing weight in {tuple(smoothing)} met residual_tol = {residual_tol:g} m "
                   f"(last: {history[-1][2]:.3g} m, {history[-1][3]}); raise the weights or the mesh")
    return dataclasses.replace(res, status=status, message=message, stats=stats)
