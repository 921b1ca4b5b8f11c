"""Drivers built on solve_rest_to_rest: mesh refinement and minimum time."""

from __future__ import annotations

import dataclasses
import math
import time

from .. import _validate
from ..errors import InvalidArgument, InvalidType
from ..inputs import TorqueInput
from ..model import ArmModel
from .collocation import resolving_intervals
from .options import SolverOptions
from .problem import Collocation, RestToRest, SingleShooting, cycloid_duration
from .result import OcpResult, Status, residual_converged
from .shooting import linear_feasible
from .solve import default_method, solve_rest_to_rest
from .verification import verify_richer


def first_mesh(problem: RestToRest, max_intervals: int) -> int:
    """The intervals of :func:`solve_refined`'s first collocation mesh: the fewest that resolve the arm's modes.

    Parameters
    ----------
    problem : RestToRest
        The problem to solve.
    max_intervals : int
        The refinement's limit.

    Returns
    -------
    int

    Raises
    ------
    InvalidArgument
        More than ``max_intervals`` are needed (checked before anything is solved or simulated, so a task asks
        first).
    """
    start = resolving_intervals(problem)
    if start > max_intervals:
        raise InvalidArgument(f"resolving the arm's highest mode over {problem.duration:g} s needs at least {start} "
                              f"intervals, more than max_intervals={max_intervals}: shorten the manoeuvre, use fewer "
                              "modes or raise max_intervals")
    return start


def solve_refined(problem: RestToRest, method: Collocation | SingleShooting | None = None, *,
                  residual_tol: float = 1e-6, max_intervals: int = 640, progress: bool = False,
                  options: SolverOptions | None = None, coast: float = 5.0, base: str = "auto",
                  initial_guess: OcpResult | TorqueInput | None = None, richer_modes: int = 2) -> OcpResult:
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

    Parameters
    ----------
    problem : RestToRest
        The problem.
    method : Collocation or SingleShooting, optional
        The first mesh (collocation) or the shooting method (solved once: no mesh to refine);
        default :func:`default_method`.
    residual_tol : float
        Verified residual tip amplitude [m] to reach.
    max_intervals : int
        Largest mesh.
    progress : bool
        A progress bar over the meshes on stderr.
    options : SolverOptions, optional
        IPOPT's settings.
    coast : float
        Coast of the verification [s].
    base : {"auto", "flexible", "rigid"}
        How a compliant base enters the NLP.
    initial_guess : OcpResult or TorqueInput, optional
        Warm start of the first mesh.
    richer_modes : int
        Modes the richer verification adds (0: none).

    Returns
    -------
    OcpResult
        The last mesh's result, also verified on the richer model.

    Raises
    ------
    InvalidArgument
        A first mesh that cannot resolve the arm's modes within ``max_intervals``, or a bad argument.
    InvalidType
        ``problem`` is not a RestToRest.
    """
    from tqdm.std import tqdm

    if not isinstance(problem, RestToRest):
        raise InvalidType(f"problem must be a RestToRest, got {type(problem).__name__}")
    residual_tol = _validate.positive("residual_tol", residual_tol, unit="m")
    method = method if method is not None else default_method(problem)
    if isinstance(method, SingleShooting):       # no mesh to refine: its residual is at the integrator's floor
        res = solve_rest_to_rest(problem, method, options=options, coast=coast, richer_modes=richer_modes)
        return _against_tolerance(res, residual_tol, what="single shooting")
    start = first_mesh(problem, max_intervals)
    if method.intervals < start:            # never start on a mesh that cannot carry the arm's modes
        method = dataclasses.replace(method, intervals=start)
    residual_tol = _validate.positive("residual_tol", residual_tol, unit="m")
    history = []
    guess = initial_guess
    base_switch = None
    steps = 2 + max(0, math.floor(math.log2(max_intervals / method.intervals)))
    with tqdm(total=steps, desc="mesh refinement", unit="mesh", disable=not progress, leave=False) as bar:
        while True:
            res = solve_rest_to_rest(problem, method, initial_guess=guess, options=options, coast=coast, base=base,
                                     richer_modes=0)
            resid = res.verification.residual_tip_amplitude if res.verification else math.inf
            history.append((method.intervals, resid))
            bar.update(1)
            bar.set_postfix(intervals=method.intervals, residual=f"{resid:.2e} m")
            # a finer mesh does not make an infeasible or failed NLP solvable: stop and report it (but a local
            # infeasibility of a problem the linearised arm can do is the mesh's: refine)
            local = res.stats.get("local_infeasibility", False) and 2 * method.intervals <= max_intervals
            if (not res.success and not local) or resid <= residual_tol:
                break
            guess = res if res.success else guess
            if local:
                method = dataclasses.replace(method, intervals=2 * method.intervals)
                continue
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
    res = dataclasses.replace(res, status=status, message=message, stats=stats)
    return verify_richer(problem, res, richer_modes=richer_modes, coast=coast)


def _against_tolerance(res: OcpResult, residual_tol: float, *, what: str) -> OcpResult:
    """``res`` with status NOT_CONVERGED when its verified residual is above ``residual_tol``."""
    resid = res.verification.residual_tip_amplitude if res.verification else math.inf
    if res.success and resid > residual_tol:
        return dataclasses.replace(res, status=Status.NOT_CONVERGED, message=(
            f"verified residual {resid:.3g} m is above residual_tol = {residual_tol:g} m ({what}: the residual is at "
            "its floor; use more torque pieces or a longer duration)"))
    return res


def solve_converged(problem: RestToRest, method: Collocation | SingleShooting | None = None, *,
                    residual_tol: float = 1e-6, max_modes: int = 8, step: int = 2, options: SolverOptions | None = None,
                    coast: float = 5.0) -> OcpResult:
    """A design on a model converged in modes: modes added until the richer model's residual stops changing.

    Designs on ``problem.model``, verifies on the richer model (its modes plus ``step`` more); while
    the richer model's residual is above both ``residual_tol`` and :data:`MODE_CONVERGENCE` times the
    design model's, designs again on the richer model's modes (up to ``max_modes``). A design that
    missed its method's own bar (``not_converged``, ``iteration_limit``) but whose verified residual is within
    ``residual_tol`` counts as solved (its message says so). The result is ``solved`` only when the richer
    model's residual is within ``residual_tol``: one that has converged in modes above it is
    ``not_converged``, with a message that says the design, not the modes, is the limit.

    Parameters
    ----------
    problem : RestToRest
        The problem on the first design model (its robust models keep their modes).
    method : Collocation or SingleShooting, optional
        As :func:`solve_rest_to_rest` (default: :func:`default_method` for each model).
    residual_tol : float
        Residual tip amplitude [m] on the richer model below which the design counts as converged.
    max_modes : int
        Largest number of design modes tried.
    step : int
        Modes added per round (and the richer model's extra modes).
    options : SolverOptions, optional
        The solver's settings; ``max_time`` [s] is the budget of the whole ladder (each design gets what the
        earlier ones left; the status is TIME_LIMIT when it runs out before the residual converged).
    coast : float
        Coast of the verifications [s].

    Returns
    -------
    OcpResult
        The last design; ``stats["mode_ladder"]`` lists (design modes, design residual [m], richer
        modes, richer residual [m]) per round; the status is NOT_CONVERGED when ``max_modes`` was
        reached first.
    """
    residual_tol = _validate.positive("residual_tol", residual_tol, unit="m")
    max_modes = _validate.integer("max_modes", max_modes, low=1, high=30)
    step = _validate.integer("step", step, low=1, high=10)
    options = options or SolverOptions()
    ladder, current, t_start = [], problem, time.perf_counter()
    while True:
        # the whole ladder shares max_time: each design gets what the earlier ones left
        rung_start = time.perf_counter()
        left = options.max_time - (rung_start - t_start)
        res = solve_rest_to_rest(current, method, options=dataclasses.replace(options, max_time=max(left, 1.0)),
                                 coast=coast, richer_modes=step)
        d = res.verification.residual_tip_amplitude if res.verification else math.inf
        if res.status in (Status.NOT_CONVERGED, Status.ITERATION_LIMIT) and d <= residual_tol:
            # the method's own bar (single shooting: 1 nm) was missed, the caller's was not: keep climbing
            res = dataclasses.replace(res, status=Status.SOLVED, message=(
                f"{res.message}; its verified residual on the design model, {d:.3g} m, is within residual_tol = "
                f"{residual_tol:g} m"))
        r = res.richer.residual_tip_amplitude if res.richer else math.inf
        ladder.append((current.model.modes, d, res.richer_modes, r))
        done = r <= residual_tol or residual_converged(d, r)
        if done or not res.success or len(res.richer_modes) > max_modes:
            break
        now = time.perf_counter()
        elapsed = now - t_start
        # a design on `step` more modes costs about twice the last one (benchmarks/bench_ocp_modes.py): do not
        # start what cannot end within max_time
        if elapsed + 2.0 * (now - rung_start) > options.max_time:
            return dataclasses.replace(res, stats={**res.stats, "mode_ladder": ladder}, status=Status.TIME_LIMIT, message=(
                f"max_time = {options.max_time:g} s would be passed by a design on modes {res.richer_modes} after "
                f"{elapsed:.0f} s on {len(ladder)} mode set(s): the residual on modes {res.richer_modes} is {r:.3g} m, "
                f"above residual_tol = {residual_tol:g} m"))
        current = current.on_model(ArmModel(current.model.params, res.richer_modes))
    stats = {**res.stats, "mode_ladder": ladder}
    if res.success and not done:
        return dataclasses.replace(res, stats=stats, status=Status.NOT_CONVERGED, message=(
            f"the residual on modes {res.richer_modes} ({r:.3g} m) is above residual_tol = {residual_tol:g} m and has not "
            f"converged in modes up to max_modes = {max_modes}"))
    if res.success and r > residual_tol:
        # converged in modes, but not to the caller's bar: more modes would not help, a better design would
        return dataclasses.replace(res, stats=stats, status=Status.NOT_CONVERGED, message=(
            f"{res.message}; the residual on modes {res.richer_modes} ({r:.3g} m) has converged in modes (design model: "
            f"{d:.3g} m) but is above residual_tol = {residual_tol:g} m: the design, not the number of modes, limits it"))
    return dataclasses.replace(res, stats=stats)


def minimum_time(model: ArmModel, angle: float, torque_bound: float, *, rate_bound: float = math.inf,
                 residual_tol: float = 1e-6, method: Collocation | SingleShooting | None = None,
                 smoothing: tuple[float, ...] = (1e-6, 1e-5, 1e-4, 1e-3, 1e-2), options: SolverOptions | None = None,
                 coast: float = 5.0, base: str = "auto", richer_modes: int = 2) -> OcpResult:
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

    With ``method=SingleShooting(...)`` (the default for the derived formulation) the minimum
    duration is found instead by bisection on the linearised model's problem (is there a torque of
    the method's pieces within the bounds that leaves the linear arm less than residual_tol / 10?), which costs no
    simulation; the full model is then solved by single shooting at that duration, lengthened in
    steps of 0.5 % while the Newton iterations find no torque within the bounds, and in steps of 2 %
    while the residual on the richer model (``richer_modes`` more) is above ``residual_tol``: a
    near-bang-bang torque rings the modes a design does not carry, and the bar is the arm's
    (``stats["bisection"]``: the bracket [s] after each step; ``stats["lengthening"]``: (t_f [s],
    richer residual [m], status) per try). ``smoothing`` is not used then.

    Parameters
    ----------
    model : ArmModel
        The design model.
    angle : float
        Rotation [rad], nonzero.
    torque_bound : float
        |T| <= torque_bound [N m].
    rate_bound : float
        |T'| <= rate_bound [N m/s] (inf: none).
    residual_tol : float
        Verified residual tip amplitude [m] the manoeuvre must meet.
    method : Collocation or SingleShooting, optional
        The method (default: single shooting for the derived formulation).
    smoothing : tuple of float
        Jerk weights tried in turn (collocation only).
    options : SolverOptions, optional
        IPOPT's settings.
    coast : float
        Coast of the verification [s].
    base : {"auto", "flexible", "rigid"}
        How a compliant base enters a collocation NLP.
    richer_modes : int
        Modes the richer verification adds (0: none).

    Returns
    -------
    OcpResult
        Its ``final_time`` is the minimum duration found.

    Raises
    ------
    InvalidArgument
        A bad argument, or no duration found that turns the arm within the bounds.
    InvalidType
        ``model`` is not an ArmModel.
    """
    model = _validate.instance("model", model, ArmModel)
    torque_bound = _validate.positive("torque_bound", torque_bound, unit="N m")
    angle = _validate.real("angle", angle, unit="rad")
    if angle == 0:
        raise InvalidArgument("angle=0 is not a manoeuvre: give a nonzero rotation [rad]")
    if not smoothing or isinstance(smoothing, str):
        raise InvalidArgument(f"smoothing={smoothing!r} must be a non-empty sequence of weights > 0")
    smoothing = tuple(_validate.positive("smoothing", w) for w in smoothing)
    residual_tol = _validate.positive("residual_tol", residual_tol, unit="m")
    if method is None:
        method = SingleShooting() if model.formulation == "derived" else Collocation(80, 5)
    if isinstance(method, SingleShooting):
        return _minimum_time_shooting(model, angle, torque_bound=torque_bound, rate_bound=rate_bound,
                                      residual_tol=residual_tol, method=method, options=options, coast=coast,
                                      richer_modes=richer_modes)
    guess = cycloid_duration(model, angle, torque_bound) * 1.05
    history, res = [], None
    for w in sorted(smoothing):
        problem = RestToRest(model, angle, guess, torque_bound=torque_bound, rate_bound=rate_bound, free_time=True,
                             objective={"time": 1.0, "jerk": float(w)})
        res = solve_rest_to_rest(problem, method, options=options, coast=coast, base=base, richer_modes=0)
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
    res = dataclasses.replace(res, status=status, message=message, stats=stats)
    return verify_richer(RestToRest(model, angle, res.final_time), res, richer_modes=richer_modes, coast=coast)


def _minimum_time_shooting(model: ArmModel, angle: float, *, torque_bound: float, rate_bound: float,
                           residual_tol: float, method: SingleShooting, options: SolverOptions | None, coast: float,
                           richer_modes: int) -> OcpResult:
    """minimum_time by bisection on the linearised problem, then single shooting on the full model."""
    def problem(tf: float) -> RestToRest:
        return RestToRest(model, angle, tf, torque_bound=torque_bound, rate_bound=rate_bound)

    lo = 2 * math.sqrt(abs(angle) * model.params.rigid_inertia / torque_bound)      # bang-bang: infeasible below
    hi = cycloid_duration(model, angle, torque_bound) * 1.02
    while not linear_feasible(problem(hi), method, amplitude=0.1 * residual_tol):
        lo, hi = hi, hi * 1.5
        if hi > 100 * lo:
            raise InvalidArgument(f"no duration up to {hi:.4g} s turns {math.degrees(angle):.4g} deg within the bounds")
    bracket = [(lo, hi)]
    while hi - lo > 1e-4 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if linear_feasible(problem(mid), method, amplitude=0.1 * residual_tol) else (mid, hi)
        bracket.append((lo, hi))
    tf, res, tries = hi, None, []
    for _ in range(40):
        res = solve_rest_to_rest(problem(tf), method, options=options, coast=coast, richer_modes=0)
        if (res.status == Status.INFEASIBLE or res.stats.get("local_infeasibility")
                or (res.status == Status.FAILED and "QP" in res.message)):
            tries.append((tf, math.nan, str(res.status)))
            tf *= 1.005
            continue
        res = verify_richer(problem(tf), res, richer_modes=richer_modes, coast=coast)
        rich = res.richer.residual_tip_amplitude if res.richer else 0.0
        tries.append((tf, rich, str(res.status)))
        # the bar holds on the richer model too: a faster, harder torque rings the modes the design does not have
        if not res.success or rich <= residual_tol:
            break
        tf *= 1.02
    res = _against_tolerance(res, residual_tol, what="minimum time by single shooting")
    if res.success and res.richer is not None and res.richer.residual_tip_amplitude > residual_tol:
        res = dataclasses.replace(res, status=Status.NOT_CONVERGED, message=(
            f"the residual on the richer model (modes {res.richer_modes}) stayed above residual_tol = {residual_tol:g} m "
            f"up to t_f = {tf:.4g} s; design on more modes"))
    return dataclasses.replace(res, stats={**res.stats, "bisection": bracket, "linear_minimum_time": hi,
                                           "lengthening": tries})
