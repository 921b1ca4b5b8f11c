"""Declaring a rest-to-rest problem and its transcription: what to solve, and on which mesh."""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Literal

import numpy as np

from .. import _validate
from ..errors import InvalidArgument, InvalidType
from ..model import ArmModel

OBJECTIVES = ("effort", "rate", "jerk", "time")


@dataclasses.dataclass(frozen=True)
class RestToRest:
    """Turn the arm from rest at theta = 0 to rest at theta = angle in ``duration`` seconds.

    Parameters
    ----------
    model : ArmModel
    angle : float
        Rotation [rad].
    duration : float
        Manoeuvre time [s].
    torque_bound : float
        |T| <= torque_bound [N m] (inf: none), enforced on the whole interval, not only at the
        collocation points (see :func:`solve_rest_to_rest`).
    rate_bound : float
        |T'| <= rate_bound [N m/s] (inf: none).
    zero_end_torque : bool
        T = T' = 0 at both ends (default), so the torque is continuous with zero outside.
    objective : dict
        Weights of "effort" (int T^2 dt), "rate" (int T'^2 dt), "jerk" (int T''^2 dt) and, with
        ``free_time``, "time" (t_f / duration). The rest conditions (all modal coordinates, base
        displacements and velocities zero at the end) are constraints.
    free_time : bool
        The final time is a decision variable (``duration`` is the initial guess); with a "time"
        weight and a torque bound this is the minimum-time problem.
    robust_models : tuple of ArmModel
        Further models (e.g. EI +- 10 %, other S or Psi) driven by the *same* torque. ``model``
        keeps the exact rest-to-rest constraints; for each robust model the mechanical energy
        left at the end, E_j(t_f), is penalised, measured in units of E_1um, the strain energy of
        the first mode at a tip deflection of 1e-6 l (so sqrt(E_j / E_1um) reads as an equivalent
        residual amplitude in units of 1e-6 l).
    robust_measure : {"worst", "sum"}
        Minimise the largest (epigraph form) or the summed E_j / E_1um.
    robust_weight : float
        Weight of that term against the other objective terms (each O(1) for a smooth manoeuvre).

    Raises
    ------
    InvalidArgument
        A value outside what is allowed (the message names it).
    InvalidType
        A model that is not an ArmModel, an objective that is not a dict.
    """

    model: ArmModel
    angle: float
    duration: float
    torque_bound: float = math.inf
    rate_bound: float = math.inf
    zero_end_torque: bool = True
    objective: dict[str, float] = dataclasses.field(default_factory=lambda: {"jerk": 1.0})
    free_time: bool = False
    robust_models: tuple[ArmModel, ...] = ()
    robust_measure: Literal["worst", "sum"] = "worst"
    robust_weight: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.model, ArmModel):
            raise InvalidType(f"model must be an ArmModel, got {type(self.model).__name__}")
        for name in ("angle", "duration", "torque_bound", "rate_bound", "robust_weight"):
            v = getattr(self, name)                    # numpy numbers too, held as floats
            if isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)):
                object.__setattr__(self, name, float(v))
        for name in ("angle", "duration"):
            v = getattr(self, name)
            if not isinstance(v, float) or not math.isfinite(v):
                raise InvalidArgument(f"{name}={v!r} must be a finite number")
        for name in ("zero_end_torque", "free_time"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise InvalidArgument(f"{name}={getattr(self, name)!r} must be True or False")
            object.__setattr__(self, name, bool(getattr(self, name)))
        if self.duration <= 0:
            raise InvalidArgument(f"duration={self.duration!r} must be > 0 [s]")
        if self.angle == 0:
            raise InvalidArgument("angle=0 is not a manoeuvre: give a nonzero rotation [rad]")
        for name in ("torque_bound", "rate_bound"):
            v = getattr(self, name)
            if not isinstance(v, float) or math.isnan(v) or v <= 0:
                raise InvalidArgument(f"{name}={v!r} must be > 0 (math.inf for no bound)")
        if not isinstance(self.objective, dict):
            raise InvalidType(f"objective must be a dict of weights, got {type(self.objective).__name__}")
        if "time" in self.objective and not self.free_time:
            raise InvalidArgument("objective 'time' needs free_time=True")
        if self.free_time and not self.objective.get("time", 0):
            raise InvalidArgument(f"free_time=True with objective={self.objective!r}: a free final time needs a 'time' "
                                  "weight > 0 (without it the other weights fall as the time grows, and t_f would run "
                                  "to the solver's bracket)")
        if self.free_time and "time" in self.objective and math.isinf(self.torque_bound):
            raise InvalidArgument("a minimum-time problem needs a finite torque_bound (the time can shrink without limit)")
        if not self.objective or any(k not in OBJECTIVES for k in self.objective):
            raise InvalidArgument(f"objective={self.objective!r}: give weights for {', '.join(OBJECTIVES)}")
        if any(not (isinstance(w, numbers.Real) and not isinstance(w, (bool, np.bool_)) and math.isfinite(w) and w >= 0)
               for w in self.objective.values()) \
                or not any(w > 0 for w in self.objective.values()):
            raise InvalidArgument(f"objective={self.objective!r}: weights must be finite, >= 0, not all zero")
        if isinstance(self.robust_models, ArmModel):
            raise InvalidType("robust_models must be a sequence of ArmModel (wrap a single model in a tuple)")
        try:
            object.__setattr__(self, "robust_models", tuple(self.robust_models))
        except TypeError:
            raise InvalidType(f"robust_models must be a sequence of ArmModel, got {type(self.robust_models).__name__}"
                              ) from None
        for k, m in enumerate(self.robust_models):
            if not isinstance(m, ArmModel):
                raise InvalidType(f"robust_models[{k}] must be an ArmModel, got {type(m).__name__}")
        if self.robust_measure not in ("worst", "sum"):
            raise InvalidArgument(f"robust_measure={self.robust_measure!r}: allowed 'worst', 'sum'")
        w = self.robust_weight
        if not isinstance(w, float) or not (math.isfinite(w) and w > 0):
            raise InvalidArgument(f"robust_weight={w!r} must be a finite number > 0")

    @property
    def models(self) -> tuple[ArmModel, ...]:
        """The nominal model first, then the robust models."""
        return (self.model, *self.robust_models)


@dataclasses.dataclass(frozen=True)
class Collocation:
    """Direct collocation on ``intervals`` equal intervals with ``degree`` points (Radau IIA or Legendre).

    Parameters
    ----------
    intervals : int
        Mesh intervals, >= 2.
    degree : int
        Collocation points per interval, 1..7.
    scheme : {"radau", "legendre"}
        Radau IIA (L-stable, the default) or Gauss-Legendre points.

    Raises
    ------
    InvalidArgument
        A value outside those ranges.
    """

    intervals: int = 60
    degree: int = 5
    scheme: Literal["radau", "legendre"] = "radau"

    def __post_init__(self) -> None:
        for name in ("intervals", "degree"):           # numpy integers too, held as ints
            v = getattr(self, name)
            if isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_)):
                object.__setattr__(self, name, int(v))
        if isinstance(self.intervals, bool) or not isinstance(self.intervals, int) or self.intervals < 2:
            raise InvalidArgument(f"intervals={self.intervals!r} must be an integer >= 2")
        if isinstance(self.degree, bool) or not isinstance(self.degree, int) or not 1 <= self.degree <= 7:
            raise InvalidArgument(f"degree={self.degree!r} must be an integer in 1..7")
        if self.scheme not in ("radau", "legendre"):
            raise InvalidArgument(f"scheme={self.scheme!r}: allowed 'radau', 'legendre'")


@dataclasses.dataclass(frozen=True)
class SingleShooting:
    """Single shooting: the torque on its own grid of ``intervals`` pieces, the model integrated whole.

    The integrator resolves every mode (and the stiff base), so the cost does not follow the highest
    mode; the terminal state is driven to rest by Newton iterations whose Jacobian is the
    linearised model's (updated by Broyden's rule), each iteration one simulation per model. See
    :func:`armocp.ocp.single_shooting.solve_single_shooting`.

    Parameters
    ----------
    intervals : int, optional
        Torque pieces (constant jerk on each). Default: 60, or three per terminal condition if more.
    max_iter : int
        Newton iterations at most (each: one simulation of every model).
    rtol : float
        Integrator tolerance of the iterations (the verification runs at 1e-10 regardless).
    linear_modes : int
        Modes beyond the design model's (the next ones) that the torque also brings to rest, through
        their linearised model only: the design model's residual is measured, theirs predicted; the
        richer model's verification measures them. 0: the design modes only.
    """

    intervals: int | None = None
    max_iter: int = 15
    rtol: float = 1e-10
    linear_modes: int = 2

    def __post_init__(self) -> None:
        if self.intervals is not None:
            _validate.integer("intervals", self.intervals, low=4, high=5000)
        _validate.integer("max_iter", self.max_iter, low=1, high=1000)
        _validate.real("rtol", self.rtol, low=1e-14, high=1e-4)
        _validate.integer("linear_modes", self.linear_modes, low=0, high=20)


def _torque_scale(model: ArmModel, angle: float, duration: float) -> float:
    """T_n = 2 pi I angle / duration^2 [N m] (at least 1): the peak of the cycloid, the torque unit of the NLP."""
    return max(1.0, model.params.rigid_inertia * abs(angle) / duration**2 * 2 * math.pi)


def cycloid_duration(model: ArmModel, angle: float, torque_bound: float) -> float:
    """The duration [s] at which the paper's cycloidal torque for ``angle`` peaks at ``torque_bound``.

    Parameters
    ----------
    model : ArmModel
        The model (its rigid-body inertia).
    angle : float
        Rotation [rad].
    torque_bound : float
        Peak torque [N m], > 0.

    Returns
    -------
    float
        Duration [s].

    Raises
    ------
    InvalidArgument
        An angle that is not finite or a torque bound that is not > 0.
    """
    angle = _validate.real("angle", angle, unit="rad")
    torque_bound = _validate.positive("torque_bound", torque_bound, unit="N m")
    return math.sqrt(2 * math.pi * model.params.rigid_inertia * abs(angle) / torque_bound)
