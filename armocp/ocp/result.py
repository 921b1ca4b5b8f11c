"""What a solve returns: the result and its verification."""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..inputs import PiecewiseQuadraticTorque
from ..trajectory import Trajectory


class Status(enum.StrEnum):
    """How an OCP solve ended. A ``str``: ``result.status == "solved"`` works, and JSON writes the value."""

    SOLVED = "solved"                    #: the NLP converged (and, for the drivers, the verified residual met the bar)
    INFEASIBLE = "infeasible"            #: IPOPT found the constraints infeasible (e.g. a torque bound too low)
    ITERATION_LIMIT = "iteration_limit"  #: SolverOptions.max_iter reached
    TIME_LIMIT = "time_limit"            #: SolverOptions.max_time reached
    FAILED = "failed"                    #: any other solver failure (restoration failed, evaluation error, ...)
    NOT_CONVERGED = "not_converged"      #: every NLP solved, but the verified residual stayed above the bar


#: IPOPT's return_status -> Status (anything not listed is FAILED)
IPOPT_STATUS: Mapping[str, Status] = {
    "Solve_Succeeded": Status.SOLVED, "Solved_To_Acceptable_Level": Status.SOLVED,
    "Infeasible_Problem_Detected": Status.INFEASIBLE, "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.TIME_LIMIT, "Maximum_WallTime_Exceeded": Status.TIME_LIMIT,
}


def status_from_ipopt(return_status: str) -> Status:
    """The :class:`Status` of an IPOPT ``return_status`` string.

    Parameters
    ----------
    return_status : str
        ``solver.stats()["return_status"]``.

    Returns
    -------
    Status
    """
    return IPOPT_STATUS.get(return_status, Status.FAILED)


#: Every key an :class:`OcpResult`'s ``stats`` can hold, with its meaning and unit (the one place they are written down).
STATS_KEYS: Mapping[str, str] = {
    "method": "the method that solved it, e.g. 'collocation (Radau-5, 40 intervals)' or 'multiple shooting (CVODES)'",
    "ipopt_status": "IPOPT's return_status, or 'evaluation error: ...'",
    "local_infeasibility": "True when IPOPT (or single shooting's first QP) found the problem infeasible but the "
                           "linearised arm has a torque within the bounds that ends at rest (status not_converged)",
    "iterations": "IPOPT iterations",
    "construction_time": "wall time before IPOPT starts: NLP (if not cached), warm-start simulation, scaling [s]",
    "solve_time": "wall time inside IPOPT [s]",
    "verification_time": "wall time of the verification runs [s]",
    "nlp_cached": "True when the NLP was reused from the model's cache",
    "nlp_build_time": "wall time that building this NLP took (when it was built) [s]",
    "n_variables": "NLP variables",
    "n_constraints": "NLP constraints",
    "intervals": "mesh intervals",
    "degree": "collocation degree",
    "scheme": "'radau' or 'legendre'",
    "transcription_base": "how the base entered the NLP, in words",
    "base_in_nlp": "'rigid' or 'flexible': the base the NLP carried",
    "final_time": "end of the manoeuvre [s]",
    "angle": "rotation [rad]",
    "peak_torque": "largest |T| of the optimal torque [N m]",
    "arm_omega_h": "the arm's highest free-hub frequency times the interval length (> ~8: not resolved by the mesh)",
    "refinement": "solve_refined: (intervals, verified residual [m]) for every mesh tried",
    "base_switch": "solve_refined: the mesh on which the base moved into the NLP, or None",
    "richer_verification_time": "wall time of the verification on the richer model [s]",
    "shooting": "single shooting: (predicted residual tip amplitude [m], angle error [rad]) per Newton iteration",
    "relinearised": "single shooting: the iterations after which the sensitivities were linearised along the best "
                    "iterate's trajectory (empty: the linearisation at rest sufficed)",
    "bisection": "minimum_time by single shooting: the bracket (lo, hi) [s] of the linearised minimum time per step",
    "linear_minimum_time": "minimum_time by single shooting: the linearised problem's minimum duration [s]",
    "lengthening": "minimum_time by single shooting: (t_f [s], richer residual [m], status) per full-model try",
    "mode_ladder": "solve_converged: (design modes, residual [m], richer modes, richer residual [m]) per round",
    "shooting_constraint_excess": "single shooting with path constraints: the largest excess over a bound per "
                                  "iteration, as a fraction of the bound",
    "tightened": "solve_rest_to_rest with constraints: (name, lower, upper) of every bound tightened by a verified "
                 "excess before a re-solve (empty: none was needed)",
    "smoothing": "minimum_time: (jerk weight, final time [s], verified residual [m], status) for every weight tried",
    "range_rounds": "a range design (robust_ranges): (points used, predicted worst [m], verified worst [m]) per round "
                    "of the exchange loop",
    "range_time": "a range design: wall time of the whole range design and its grid check [s]",
    "transcription": "collocation: 'full' (every collocation-point variable in the NLP) or 'condensed' (the mesh "
                     "states and the jerk only; Collocation(condensed=...))",
    "condensed": "the condensed transcription: counts of its block solves, block Jacobians, chord steps and "
                 "Hessians",
    "warm_start_time": "collocation: wall time of the warm start's simulations, within construction_time [s]",
    "evaluation_times": "collocation: IPOPT's own wall-time counters per evaluated function [s]",
    "rotation": "RestToRest.rotation: the end angle minus the start's [rad]",
    "worst_case_residual": "a worst-case robust design by single shooting: the residual the best iterate's largest "
                           "robust energy stands for [m]",
    "robust_target": "a worst-case robust design by single shooting: RestToRest.robust_target [m] (None: none)",
    "robust_target_met": "a worst-case robust design by single shooting with a target: whether the worst case is at "
                         "it (None without a target)",
}


#: the verified residual has converged in modes when the richer model's is at most this factor above the
#: design model's, or below :data:`RESIDUAL_FLOOR`
MODE_CONVERGENCE = 2.0
#: residual tip amplitudes below this [m] are at the verification's own accuracy (rtol 1e-10): not told apart
RESIDUAL_FLOOR = 1e-9


def residual_converged(design: float, richer: float) -> bool:
    """The convergence verdict of :attr:`OcpResult.mode_converged`.

    Parameters
    ----------
    design, richer : float
        Verified residual tip amplitudes [m] on the design model and on the richer model.

    Returns
    -------
    bool
    """
    return richer <= max(MODE_CONVERGENCE * design, RESIDUAL_FLOOR)


@dataclasses.dataclass(frozen=True)
class ConstraintCheck:
    """One path constraint measured on a re-simulation over the manoeuvre [0, t_f].

    Parameters
    ----------
    name : str
        The constraint's name (its output's, or the one given).
    unit : str
        Its unit (SI).
    lower, upper : float
        Its bounds (-inf / inf: none).
    largest, t_largest : float
        Its largest value and when [s].
    smallest, t_smallest : float
        Its smallest value and when [s].
    violation : float
        How far it went outside its bounds (0: never), in its unit.
    t_violation : float
        When that was [s] (nan: never).
    satisfied : bool
        ``violation <= CONSTRAINT_TOLERANCE x`` the bounds' magnitude
        (:data:`armocp.ocp.constraints.CONSTRAINT_TOLERANCE`).
    """

    name: str
    unit: str
    lower: float
    upper: float
    largest: float
    t_largest: float
    smallest: float
    t_smallest: float
    violation: float
    t_violation: float
    satisfied: bool

    @property
    def extreme(self) -> float:
        """The value nearest its bounds, or farthest past them: the largest or the smallest."""
        over_hi = self.largest - self.upper
        over_lo = self.lower - self.smallest
        return self.largest if over_hi >= over_lo else self.smallest

    @property
    def t_extreme(self) -> float:
        """When :attr:`extreme` was [s]."""
        return self.t_largest if self.extreme == self.largest else self.t_smallest


@dataclasses.dataclass(frozen=True)
class Verification:
    """The optimal torque re-simulated by CVODES (rtol 1e-10) over the manoeuvre and a coast.

    Parameters
    ----------
    residual_tip_amplitude : float
        Largest |tip deflection| over the coast [m] (the one residual of armocp,
        :data:`armocp.signals.RESIDUAL_DEFINITION`, as in :func:`armocp.manoeuvre_summary`).
    residual_base_amplitude : float
        The same for the base displacement [m].
    final_angle_error : float
        |theta - angle| at the end of the manoeuvre [rad].
    state_mismatch : float
        Largest |x_transcription - x_simulated| at the mesh points, each state scaled by its
        largest magnitude along the manoeuvre (dimensionless; nan when the method has no mesh states).
    coast : float
        Time simulated after the manoeuvre [s].
    trajectory : Trajectory
        The re-simulation.
    constraints : tuple of ConstraintCheck
        Each path constraint of the problem measured on it, in the problem's order.
    final_state_error : float
        For a problem with a given final state: the largest |x(t_f) - x_final| over the states, each in its
        unit (nan otherwise: the residual measures the rest).
    """

    residual_tip_amplitude: float
    residual_base_amplitude: float
    final_angle_error: float
    state_mismatch: float
    coast: float
    trajectory: Trajectory
    constraints: tuple[ConstraintCheck, ...] = ()
    final_state_error: float = float("nan")

    @property
    def constraints_met(self) -> bool:
        """Whether every constraint is met (within the tolerance) on this re-simulation."""
        return all(c.satisfied for c in self.constraints)


@dataclasses.dataclass(frozen=True)
class RangeCheck:
    """A range design's torque re-simulated at every point of a grid over its ranges (``robust_ranges``).

    Parameters
    ----------
    parameters : tuple of str
        The range keys, in order (the columns of ``points``).
    points : ndarray, shape (n_points, n_parameters)
        The grid checked, in the parameters' units.
    residual : ndarray, shape (n_points,)
        Verified residual tip amplitude on the design modes at each point [m].
    residual_richer : ndarray, shape (n_points,)
        The same on the richer model (nan where not checked) [m].
    tolerance : float
        The bar [m] (``RestToRest.range_tolerance``).
    design_points : ndarray, shape (k, n_parameters)
        The points the final design was solved on.
    worst : float
        The largest of ``residual`` and ``residual_richer`` [m].
    worst_point : dict of str to float
        Where it is.
    met : bool
        ``worst <= tolerance``.
    """

    parameters: tuple[str, ...]
    points: NDArray[np.float64]
    residual: NDArray[np.float64]
    residual_richer: NDArray[np.float64]
    tolerance: float
    design_points: NDArray[np.float64]
    worst: float
    worst_point: dict[str, float]
    met: bool

    @property
    def worst_design(self) -> float:
        """The largest residual on the design modes [m]."""
        return float(np.max(self.residual))

    @property
    def worst_richer(self) -> float:
        """The largest residual on the richer model [m] (nan if none was checked)."""
        r = self.residual_richer[np.isfinite(self.residual_richer)]
        return float(np.max(r)) if r.size else float("nan")

    @property
    def met_design(self) -> bool:
        """Whether the design modes' residual is within the tolerance at every point."""
        return self.worst_design <= self.tolerance

    @classmethod
    def from_residuals(cls, parameters: tuple[str, ...], points: NDArray, residual: NDArray,
                       residual_richer: NDArray, tolerance: float, design_points: NDArray) -> RangeCheck:
        """The check from its residuals: the worst, where, and whether it meets the tolerance.

        Parameters
        ----------
        parameters : tuple of str
        points : ndarray, shape (n_points, n_parameters)
        residual, residual_richer : ndarray, shape (n_points,)
            [m]; nan in ``residual_richer`` where not checked.
        tolerance : float
            [m]
        design_points : ndarray, shape (k, n_parameters)

        Returns
        -------
        RangeCheck
        """
        points = np.asarray(points, dtype=float).reshape(len(residual), len(parameters))
        residual = np.asarray(residual, dtype=float)
        residual_richer = np.asarray(residual_richer, dtype=float)
        both = np.fmax(residual, residual_richer)
        i = int(np.argmax(both))
        worst = float(both[i])
        return cls(parameters=tuple(parameters), points=points, residual=residual, residual_richer=residual_richer,
                   tolerance=float(tolerance),
                   design_points=np.asarray(design_points, dtype=float).reshape(-1, len(parameters)), worst=worst,
                   worst_point=dict(zip(parameters, map(float, points[i]))), met=bool(worst <= tolerance))


@dataclasses.dataclass(frozen=True)
class OcpResult:
    """Result of :func:`solve_rest_to_rest`: status, cost, statistics, the torque and its verification.

    ``cost`` is the objective: time integrals [s] of dimensionless ratios, each normalised by the
    manoeuvre's own magnitudes (T_n = 2 pi I angle / duration^2, T'_n = 2 pi T_n / duration,
    T''_n = 2 pi T'_n / duration), e.g. int (T'' / T''_n)^2 dt for the jerk objective; a free-time
    problem adds the dimensionless t_f / duration (so its cost mixes the two).

    ``robust`` holds the verification of each robust model (same torque), in the order given.

    ``richer`` is the verification of the same torque on a richer model than the design model: the
    design modes plus the next ones (``richer_modes``), the same parameters (the compliant base
    included). A residual measured on the design model says how well the problem was solved; the
    one on the richer model how well the arm will stop. ``mode_converged`` says whether adding the
    modes left the residual where it was (see :data:`MODE_CONVERGENCE`).

    Parameters
    ----------
    status : Status
        How the solve ended.
    message : str
        What happened, in words (the cause, for an unsolved problem).
    cost : float
        The objective (see above).
    torque : PiecewiseQuadraticTorque
        The optimal torque [N m], zero outside the manoeuvre.
    t : ndarray, shape (n_knots,)
        Mesh or torque-grid times [s].
    x : ndarray, shape (n_states, n_knots)
        The model's states at ``t`` (the transcription's, or the verification's for shooting).
    stats : dict
        Solver statistics; the keys are documented in :data:`STATS_KEYS`.
    verification : Verification or None
        The torque re-simulated on the design model.
    robust : tuple of Verification
        The same on each robust model.
    richer : Verification or None
        The same on the richer model.
    richer_modes : tuple of int
        The richer model's modes.
    range_check : RangeCheck or None
        A range design's residual over a grid of its ranges (None without ``robust_ranges``).
    """

    status: Status
    message: str
    cost: float
    torque: PiecewiseQuadraticTorque
    t: NDArray[np.float64]          # mesh times (n_intervals + 1,)
    x: NDArray[np.float64]          # model states at the mesh times (n_states, n_intervals + 1)
    stats: dict[str, Any]
    verification: Verification | None
    robust: tuple[Verification, ...] = ()
    richer: Verification | None = None
    richer_modes: tuple[int, ...] = ()
    range_check: RangeCheck | None = None

    @property
    def success(self) -> bool:
        """True when the status is ``Status.SOLVED``."""
        return self.status == Status.SOLVED

    @property
    def mode_converged(self) -> bool | None:
        """Whether the verified residual has converged in modes (None without a richer verification)."""
        if self.richer is None or self.verification is None:
            return None
        return residual_converged(self.verification.residual_tip_amplitude, self.richer.residual_tip_amplitude)

    @property
    def final_time(self) -> float:
        """End of the manoeuvre [s] (the duration, or the optimised one of a free-time problem)."""
        return float(self.t[-1])
