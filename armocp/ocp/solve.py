"""The front door: :func:`solve_rest_to_rest` checks what it is given, picks the method (:func:`default_method`),
hands the problem to the method's own solve (:mod:`.collocation`, :mod:`.shooting`) and verifies the result on a
richer model (:mod:`.verification`)."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

from .. import _validate
from ..errors import InvalidArgument, InvalidType
from ..inputs import TorqueInput
from ..model import ArmModel
from .collocation import BASES, solve_collocation
from .options import SolverOptions
from .problem import Collocation, RestToRest, SingleShooting
from .ranges import solve_range
from .result import ConstraintCheck, OcpResult, Status
from .shooting import solve_single_shooting
from .verification import check_constraints, richer_model, verify_richer

#: a solved result whose verified constraints exceed their bounds is solved again with the bounds tightened
#: by the excess (times TIGHTEN_MARGIN), at most TIGHTENINGS times
TIGHTENINGS, TIGHTEN_MARGIN = 3, 1.5

__all__ = ["solve_rest_to_rest", "default_method", "default_method_for"]


def default_method(problem: RestToRest) -> Collocation | SingleShooting:
    """The method :func:`solve_rest_to_rest` takes when none is given (chosen by measurement, docs/guide/ocp.md).

    Single shooting, whose cost does not follow the highest mode (a collocation mesh must resolve
    it) and whose residual reaches the verification's own floor (~1 nm) for 1 to 8 modes; direct
    collocation (40 x Radau-5) for what single shooting does not solve: free final time, a torque free at
    the ends (``zero_end_torque=False``), a "motor_energy" weight, the printed equations.

    Parameters
    ----------
    problem : RestToRest

    Returns
    -------
    Collocation or SingleShooting
    """
    worst = bool(problem.robust_models) and problem.robust_measure == "worst"
    return default_method_for(problem.model, free_time=problem.free_time, robust_worst=worst,
                              zero_end_torque=problem.zero_end_torque,
                              motor_energy=bool(problem.objective.get("motor_energy", 0.0)))


def default_method_for(model: ArmModel, *, free_time: bool = False, robust_worst: bool = False,
                       zero_end_torque: bool = True, motor_energy: bool = False) -> Collocation | SingleShooting:
    """:func:`default_method` from what it depends on (for callers that have no RestToRest yet, e.g. problem files).

    Parameters
    ----------
    model : ArmModel
        The design model.
    free_time : bool
        A free final time (minimum time).
    robust_worst : bool
        Robust models, with the worst case as the measure (single shooting takes it, as it takes the sum: the
        choice does not depend on it; kept for callers that pass it).
    zero_end_torque : bool
        T = T' = 0 at both ends (single shooting's torque always is; False needs collocation).
    motor_energy : bool
        A "motor_energy" objective weight (a non-smooth integrand: collocation bounds it by a slack).

    Returns
    -------
    Collocation or SingleShooting
    """
    del robust_worst                # single shooting takes the worst case too (faster, and on the richer models)
    if free_time or not zero_end_torque or motor_energy or model.formulation != "derived":
        return Collocation(40, 5)
    return SingleShooting()


def solve_rest_to_rest(problem: RestToRest, method: Collocation | SingleShooting | None = None, *,
                       options: SolverOptions | None = None, coast: float = 5.0,
                       initial_guess: OcpResult | TorqueInput | None = None, base: str = "auto",
                       verify_result: bool = True, richer_modes: int = 2,
                       range_points: int | None = None) -> OcpResult:
    """Solve a rest-to-rest problem and verify the torque by re-simulation, on the design model and on a richer one.

    Parameters
    ----------
    problem : RestToRest
        What to solve.
    method : Collocation or SingleShooting, optional
        How; default :func:`default_method`: single shooting for a fixed-time problem on the derived
        formulation (any number of modes), direct collocation (40 x Radau-5) for a free final time, a torque
        free at the ends, a "motor_energy" weight or the printed equations.
    options : SolverOptions, optional
        IPOPT's settings (collocation); ``max_time`` also bounds single shooting's iterations.
    coast : float
        Coast simulated after the manoeuvre by the verification [s].
    initial_guess : OcpResult or TorqueInput, optional
        Warm start of collocation (single shooting starts from the linear model's optimum).
    base : {"auto", "flexible", "rigid"}
        How a compliant base enters a collocation NLP (see :func:`armocp.ocp.collocation.solve_collocation`).
    verify_result : bool
        Re-simulate the torque (on the design model, the robust models and the richer model).
    richer_modes : int
        Modes the richer model adds to the design model's (0: no richer verification).
    range_points : int, optional
        A range design (``problem.robust_ranges``): points per axis of the grid it is verified on (default
        :meth:`RestToRest.range_grid`'s: 41 for one parameter, 11 for two).

    Returns
    -------
    OcpResult
        ``verification`` on the design model, ``richer`` on the richer model, ``mode_converged``; each
        verification measures every path constraint (``verification.constraints``). A method's solved
        result whose verified constraints exceed their bounds (by more than
        :data:`~armocp.ocp.constraints.CONSTRAINT_TOLERANCE` of the bound) is solved again with those bounds
        tightened by the excess, at most :data:`TIGHTENINGS` times (``stats["tightened"]``); still over,
        its status is ``not_converged`` and the message names the constraint. The same for an excess on the
        richer model (the bounds are to hold on the arm, not only on its design model): tightened and solved
        again, and, if it stays, ``not_converged`` with a message that says the bounds hold on the design
        model only. The whole call, re-solves included, shares ``options.max_time`` (a re-solve starts only
        when the time left is more than the last solve took).

    Raises
    ------
    InvalidType
        ``problem``, ``method``, ``options`` or ``initial_guess`` of the wrong type.
    InvalidArgument
        A ``base`` other than "auto", "flexible", "rigid", a bad ``richer_modes``, and what the method refuses.
    """
    if not isinstance(problem, RestToRest):
        raise InvalidType(f"problem must be a RestToRest, got {type(problem).__name__}")
    method = method if method is not None else (SingleShooting() if problem.robust_ranges else default_method(problem))
    richer_modes = _validate.integer("richer_modes", richer_modes, low=0, high=20)
    # checked here for every method (single shooting reads neither base nor a warm start)
    if options is not None:
        _validate.instance("options", options, SolverOptions)
    _validate.choice("base", base, BASES)
    if initial_guess is not None and not isinstance(initial_guess, (OcpResult, TorqueInput)):
        raise InvalidType(f"initial_guess must be an OcpResult or a TorqueInput, got {type(initial_guess).__name__}")
    if not isinstance(method, (SingleShooting, Collocation)):
        raise InvalidType(f"method must be a Collocation or a SingleShooting, got {type(method).__name__}")

    options = options if options is not None else SolverOptions()
    if range_points is not None and not problem.robust_ranges:
        raise InvalidArgument(f"range_points={range_points!r} is given without a range; allowed: beside "
                              "RestToRest(robust_ranges=...)")
    if problem.robust_ranges:
        if not isinstance(method, SingleShooting):
            raise InvalidArgument(f"method={method!r} with robust_ranges: a range design takes single shooting's torque "
                                  "grid and step; allowed: method=None or SingleShooting(...)")
        return solve_range(problem, options=options, coast=coast, richer_modes=richer_modes,
                           verify_result=verify_result, check_points=range_points, intervals=method.intervals)
    t_start = time.perf_counter()

    def solve(pr: RestToRest, guess: OcpResult | TorqueInput | None) -> OcpResult:
        if isinstance(method, SingleShooting):
            # the call shares max_time: a re-solve gets what the solves before it left
            left = options if guess is initial_guess else dataclasses.replace(
                options, max_time=max(options.max_time - (time.perf_counter() - t_start), 1.0))
            return solve_single_shooting(pr, method, options=left, coast=coast, verify_result=verify_result)
        # collocation's NLP is cached by its IPOPT options' values: a re-solve keeps them, and starts only when
        # the time left is more than the last solve took (see _tightened)
        return solve_collocation(pr, method, options=options, coast=coast, initial_guess=guess, base=base,
                                 verify_result=verify_result)

    def richer(res: OcpResult) -> OcpResult:
        return verify_richer(problem, res, richer_modes=richer_modes if verify_result else 0, coast=coast)

    res = richer(solve(problem, initial_guess))
    if problem.constraints and verify_result:
        res = _tightened(problem, res, solve, richer, time_left=lambda: options.max_time - (time.perf_counter()
                                                                                            - t_start))
    return res


def _tightened(problem: RestToRest, res: OcpResult, solve: Callable[[RestToRest, OcpResult], OcpResult],
               richer: Callable[[OcpResult], OcpResult], *, time_left: Callable[[], float]) -> OcpResult:
    """``res`` solved again with the bounds its verifications (on the design model and on the richer one) exceed
    tightened by the largest excess (see :func:`solve_rest_to_rest`); both verifications' constraints measured
    against the problem's own bounds, and the status not ``solved`` if either is over."""
    tried, current, resolves = [], problem, 0
    last = float(res.stats.get("construction_time", 0.0)) + float(res.stats.get("solve_time", 0.0))

    def checks(r: OcpResult, constraints: tuple) -> list[tuple]:
        """The checks of ``constraints`` on each verification of r (the design model's, the richer model's)."""
        out = []
        for ver, model in ((r.verification, problem.model), (r.richer, _richer_of(problem, r))):
            if ver is not None and model is not None:
                out.append(check_constraints(constraints, model, ver.trajectory, r.torque, r.final_time))
        return out

    while res.status == Status.SOLVED and res.verification is not None and resolves < TIGHTENINGS:
        if all(c.satisfied for per in checks(res, problem.constraints) for c in per):
            break
        if time_left() <= last:                 # no time for another solve like the last one
            break
        tighter = []
        per_model = checks(res, current.constraints)     # against the bounds this solve was given
        for k, c in enumerate(current.constraints):
            lo, hi = c.lower, c.upper
            over_hi = max(chk[k].largest - hi for chk in per_model)
            over_lo = max(lo - chk[k].smallest for chk in per_model)
            if math.isfinite(hi) and over_hi > 0:
                hi -= TIGHTEN_MARGIN * over_hi
            if math.isfinite(lo) and over_lo > 0:
                lo += TIGHTEN_MARGIN * over_lo
            if (lo, hi) != (c.lower, c.upper):
                tried.append((c.name, lo, hi))
            tighter.append(c.tightened(lo, hi) if lo < hi else c)
        current = dataclasses.replace(current, constraints=tuple(tighter))
        t0 = time.perf_counter()
        again = richer(solve(current, res))
        last = time.perf_counter() - t0
        resolves += 1
        if again.status != Status.SOLVED:       # the tighter problem did not solve: the last solved one stands
            failed = f"; solved again with the bounds tightened by the excess, it ended {again.status}: {again.message}"
            res = dataclasses.replace(res, message=res.message + failed)
            break
        res = again
    if res.verification is None:
        return res
    design, *rich = checks(res, problem.constraints)
    res = dataclasses.replace(res, verification=dataclasses.replace(res.verification, constraints=tuple(design)),
                              stats={**res.stats, "tightened": tried})
    if rich and res.richer is not None:
        res = dataclasses.replace(res, richer=dataclasses.replace(res.richer, constraints=tuple(rich[0])))
    over = [chk for chk in design if not chk.satisfied]
    over_rich = [chk for chk in (rich[0] if rich else ()) if not chk.satisfied]
    again = (f" (after its bounds were tightened by the excess and it was solved again {resolves} time(s))"
             if resolves else "")
    if res.status == Status.SOLVED and over:
        res = dataclasses.replace(res, status=Status.NOT_CONVERGED, message=(
            f"{res.message}; but the verified trajectory exceeds " + "; ".join(_excess_text(c) for c in over) + again))
    elif res.status == Status.SOLVED and over_rich:
        res = dataclasses.replace(res, status=Status.NOT_CONVERGED, message=(
            f"{res.message}; the bounds hold on the design model, but on the richer model (modes "
            f"{', '.join(map(str, res.richer_modes))}) " + "; ".join(_excess_text(c) for c in over_rich) + again
            + ": design on more modes"))
    return res


def _richer_of(problem: RestToRest, res: OcpResult) -> ArmModel | None:
    """The richer model a result was verified on (None without one)."""
    if res.richer is None or not res.richer_modes:
        return None
    return richer_model(problem.model, len(res.richer_modes) - len(problem.model.modes))


def _excess_text(chk: ConstraintCheck) -> str:
    """``tip_deflection reaches 0.01012 m at t = 3.54 s (bound 0.01 m)``."""
    unit = f" {chk.unit}" if chk.unit else ""
    bound = chk.upper if chk.largest - chk.upper >= chk.lower - chk.smallest else chk.lower
    return (f"{chk.name} reaches {chk.extreme:.6g}{unit} at t = {chk.t_extreme:.4g} s (bound {bound:.6g}{unit}, "
            f"over by {chk.violation:.3g}{unit})")
