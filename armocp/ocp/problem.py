"""Declaring a rest-to-rest problem and its transcription: what to solve, and on which mesh."""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np

from .. import _validate
from ..errors import InvalidArgument, InvalidType
from ..model import ArmModel
from .constraints import PathConstraint, normalise

OBJECTIVES = ("effort", "rate", "jerk", "time", "vibration", "motor_energy")

#: The uncertain parameters a robust design can hold over a range (:attr:`RestToRest.robust_ranges`), each with
#: what it changes and its allowed values: "rigidity" the EI factor (:meth:`ArmParameters.with_rigidity_error`,
#: the physical base stiffness kept), "tip_mass" the payload mass [kg] (its rotary inertia kept),
#: "base_stiffness" a factor on S1 and S2 (a compliant base only), "setting_angle" Psi [rad], "damping" the modal
#: damping ratio.
RANGE_KEYS: Mapping[str, str] = {
    "rigidity": "EI factor, > 0",
    "tip_mass": "payload mass [kg], >= 0",
    "base_stiffness": "factor on S1, S2, > 0 (a compliant base)",
    "setting_angle": "Psi [rad], in [0, pi/2]",
    "damping": "modal damping ratio, in [0, 1)",
}
#: the grid a range design is verified on by default: points per axis for 1, 2, 3+ parameters
RANGE_GRID_POINTS = (41, 11, 5)
#: by the worst case, the weight that each unit of the worst model's E_j / E_1um above
#: :attr:`RestToRest.robust_target` costs beside ``robust_weight``: a thousand times the manoeuvre's own normalised
#: objective (about 10 for the robust designs on the paper's arm), so that a target the torque can reach is reached
#: (measured on one mode over EI x 0.8 ... 1.2, eight models, by the weight alone: the worst falls from 1.4 um at
#: weight 1 to 23 nm at 1e4, for 23 % more of the objective)
ROBUST_TARGET_WEIGHT = 1e4


@dataclasses.dataclass(frozen=True)
class RestToRest:
    """Turn the arm from rest at theta = 0 (or from a given state) to rest at theta = angle (or to a given
    state) in ``duration`` seconds, within bounds on the torque and on what the arm does on the way.

    Parameters
    ----------
    model : ArmModel
    angle : float
        The hub angle at the end [rad]: from rest at theta = 0, the rotation.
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
        Weights of "effort" (int T^2 dt), "rate" (int T'^2 dt), "jerk" (int T''^2 dt), "vibration"
        (int tip^2 dt, the tip deflection during the move), "motor_energy" (int max(T theta', 0) dt, the
        mechanical energy the motor delivers, none recovered; collocation only) and, with ``free_time``,
        "time" (t_f / duration). Each term is normalised by the manoeuvre's own magnitudes (T_n, its
        rate and jerk, :attr:`tip_scale`, :attr:`energy_scale`). The end conditions (rest: all modal
        coordinates, base displacements and velocities zero) are constraints.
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
    constraints : dict or sequence of PathConstraint
        Bounds on outputs over the whole manoeuvre: ``{"tip_deflection": 0.01}`` (|tip| <= 10 mm),
        ``{"hub_speed": (-0.05, 0.12)}`` (lower, upper), any name of
        :data:`armocp.ocp.constraints.OUTPUTS`, or :class:`~armocp.ocp.constraints.PathConstraint` objects
        (also of a CasADi expression of ``model.symbols()``). "torque" and "torque_rate" with symmetric
        bounds set ``torque_bound`` and ``rate_bound``. Verified on the re-simulation (each constraint's
        extreme and when, in ``Verification.constraints``).
    initial_state : array, shape (n_states,), optional
        The state at t = 0 (default: at rest at theta = 0), e.g. one simulated or measured mid-manoeuvre.
    initial_torque : (float, float)
        T(0) [N m] and T'(0) [N m/s]: where the torque starts (a restart mid-manoeuvre). With
        ``zero_end_torque`` the torque ends at T = T' = 0.
    final_state : array, shape (n_states,), optional
        The state to reach at t_f (default: at rest at ``angle``); its theta must be ``angle``.
    start : (TorqueInput, float), optional
        A torque and a time t_s > 0: the manoeuvre starts where that torque, from rest at theta = 0, has
        brought the arm at t_s (``initial_state`` and ``initial_torque`` are then that state and the
        torque's value and rate, computed by :func:`start_state` when not given). On another model
        (:meth:`on_model`: the richer model of the verification) the start is simulated on that model, so
        its extra modes start where that torque left them, not at rest.
    robust_ranges : dict of str to (float, float)
        Uncertain parameters held over a range, not at listed points: e.g. ``{"rigidity": (0.8, 1.2)}``
        (EI within +- 20 %), ``{"tip_mass": (0.0, 24.08)}`` [kg], several at once for a box; the keys and
        their values in :data:`RANGE_KEYS`, each range holding the design model's value (1 for the factors).
        :func:`~armocp.ocp.solve_rest_to_rest` then designs a torque whose residual stays within
        ``range_tolerance`` over the whole range (:mod:`armocp.ocp.ranges`) and verifies it on a grid of it
        (``OcpResult.range_check``). ``robust_models`` are kept beside the range as further points.
    range_tolerance : float
        The bar of a range design [m]: the largest residual tip amplitude over the range (default 1 um).
    robust_target : float or None
        By the worst case (``robust_measure="worst"``), the residual [m] the worst model is driven to: its
        equivalent residual amplitude sqrt(E_j / E_1um) 1e-6 l costs ``robust_weight`` per unit of E_j / E_1um
        below the target and :data:`ROBUST_TARGET_WEIGHT` more above it (an exact penalty: single shooting's
        step raises the worst case's weight until the worst model is at the target; a target out of reach even
        at that weight is reported missed, the step then aiming 10 % above the worst that weight reaches).
        Default 1e-7 m; None: ``robust_weight`` alone. Not used by the sum, by collocation or by a range design.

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
    constraints: tuple[PathConstraint, ...] = ()
    initial_state: tuple[float, ...] | None = None
    initial_torque: tuple[float, float] = (0.0, 0.0)
    final_state: tuple[float, ...] | None = None
    start: tuple[Any, float] | None = None
    robust_ranges: Mapping[str, tuple[float, float]] = dataclasses.field(default_factory=dict)
    range_tolerance: float = 1e-6
    robust_target: float | None = 1e-7

    def __post_init__(self) -> None:
        set_ = functools.partial(object.__setattr__, self)
        _validate.instance("model", self.model, ArmModel)
        # numbers (numpy's too) held as floats, flags (numpy's too) as bools
        set_("angle", _validate.real("angle", self.angle, unit="rad"))
        set_("duration", _validate.real("duration", self.duration, unit="s"))
        for name in ("zero_end_torque", "free_time"):
            v = getattr(self, name)
            set_(name, _validate.flag(name, bool(v) if isinstance(v, np.bool_) else v))
        set_("duration", _validate.positive("duration", self.duration, unit="s"))
        set_("torque_bound", _validate.positive("torque_bound", self.torque_bound, unit="N m (inf: no bound)",
                                                allow_inf=True))
        set_("rate_bound", _validate.positive("rate_bound", self.rate_bound, unit="N m/s (inf: no bound)",
                                              allow_inf=True))
        w = _validate.instance("objective", self.objective, dict)
        if "time" in w and not self.free_time:
            raise InvalidArgument(f"objective={w!r} weighs 'time' with free_time=False; allowed: a 'time' weight with "
                                  "free_time=True only")
        if self.free_time and not w.get("time", 0):
            raise InvalidArgument(f"free_time=True with objective={w!r}: a free final time needs a 'time' weight > 0 "
                                  "(without it the other weights fall as the time grows, and t_f would run to the "
                                  "solver's bracket); allowed: free_time=True with a 'time' weight > 0")
        if self.free_time and "time" in w and math.isinf(self.torque_bound):
            raise InvalidArgument("torque_bound=inf: a minimum-time problem needs a finite torque_bound (the time can "
                                  "shrink without limit); allowed: (0, inf) N m with free_time=True")
        names = ", ".join(map(repr, OBJECTIVES))
        if not w:
            raise InvalidArgument(f"objective={w!r} has no weight; allowed: weights for {names}")
        for k in w:
            if k not in OBJECTIVES:
                raise InvalidArgument(f"objective={w!r} has an unknown weight {k!r}{_validate.suggestion(str(k), OBJECTIVES)}"
                                      f"; allowed: weights for {names}")
        for k, v in w.items():
            _validate.real(f"objective[{k!r}]", v, low=0.0)
        if not any(v > 0 for v in w.values()):
            raise InvalidArgument(f"objective={w!r} has no weight > 0; allowed: weights >= 0, not all zero")
        if isinstance(self.robust_models, ArmModel):
            raise InvalidType("robust_models must be a sequence of ArmModel (wrap a single model in a tuple)")
        try:
            set_("robust_models", tuple(self.robust_models))
        except TypeError:
            raise InvalidType(f"robust_models must be a sequence of ArmModel, got {type(self.robust_models).__name__}"
                              ) from None
        for k, m in enumerate(self.robust_models):
            _validate.instance(f"robust_models[{k}]", m, ArmModel)
        _validate.choice("robust_measure", self.robust_measure, ("worst", "sum"))
        set_("robust_weight", _validate.positive("robust_weight", self.robust_weight))
        if self.robust_target is not None:
            set_("robust_target", _validate.positive("robust_target", self.robust_target, unit="m (None: no target)"))
        self._check_ranges(set_)
        self._check_constraints(set_)
        self._check_ends(set_)

    def _check_ranges(self, set_: functools.partial) -> None:
        """``robust_ranges`` normalised to a dict of (lo, hi) floats, each inside the model's limits and holding
        the nominal model's value; ``range_tolerance`` > 0."""
        set_("range_tolerance", _validate.positive("range_tolerance", self.range_tolerance, unit="m"))
        ranges = self.robust_ranges
        if not isinstance(ranges, Mapping):
            raise InvalidType(f"robust_ranges must be a mapping of parameter name to (lo, hi), got "
                              f"{type(ranges).__name__}")
        keys = ", ".join(map(repr, RANGE_KEYS))
        out: dict[str, tuple[float, float]] = {}
        for key, value in ranges.items():
            if key not in RANGE_KEYS:
                raise InvalidArgument(f"robust_ranges has an unknown parameter {key!r}"
                                      f"{_validate.suggestion(str(key), tuple(RANGE_KEYS))}; allowed: {keys}")
            name = f"robust_ranges[{key!r}]"
            try:
                lo, hi = value
            except (TypeError, ValueError):
                raise InvalidArgument(f"{name}={value!r} is not a range; allowed: (lo, hi), two numbers with "
                                      f"lo <= hi ({RANGE_KEYS[key]})") from None
            limits = _RANGE_LIMITS[key]
            lo = _validate.real(f"{name}[0]", lo, **limits)
            hi = _validate.real(f"{name}[1]", hi, **limits)
            if lo > hi:
                raise InvalidArgument(f"{name}=({lo:g}, {hi:g}) is reversed; allowed: (lo, hi) with lo <= hi")
            if key == "base_stiffness" and self.model.params.rigid_base:
                raise InvalidArgument(f"{name}=({lo:g}, {hi:g}) on a model with a rigid base (S1 = S2 = inf); "
                                      "allowed: a base_stiffness range on a compliant base only")
            nominal = self.range_nominal(key)
            if not lo - 1e-12 * max(1.0, abs(nominal)) <= nominal <= hi + 1e-12 * max(1.0, abs(nominal)):
                raise InvalidArgument(f"{name}=({lo:g}, {hi:g}) does not hold the design model's value "
                                      f"{nominal:g}; allowed: a range that holds it ({RANGE_KEYS[key]})")
            out[key] = (lo, hi)
        set_("robust_ranges", out)
        if not out:
            return
        what = [name for name, bad in (
            ("free_time=True", self.free_time), ("path constraints", bool(self.constraints)),
            ("a start or an end other than rest", self.initial_state is not None or self.final_state is not None
             or self.start is not None or tuple(self.initial_torque) != (0.0, 0.0)),
            ("zero_end_torque=False", not self.zero_end_torque),
            ("a 'vibration' or 'motor_energy' weight", any(self.objective.get(k, 0.0) for k in ("vibration",
                                                                                                 "motor_energy"))),
            ("the printed equations (formulation='paper')", self.model.formulation != "derived")) if bad]
        if what:
            raise InvalidArgument(f"robust_ranges={out!r} with {', '.join(what)}: a range design takes a fixed-time "
                                  "manoeuvre from rest to rest with torque and rate bounds and the effort, rate and jerk "
                                  "weights; allowed: robust_ranges without those")

    def _check_constraints(self, set_: functools.partial) -> None:
        """``constraints`` normalised to PathConstraint objects; the torque's own folded into its bounds."""
        constraints, torque = normalise(self.constraints)
        for key, attr in (("torque", "torque_bound"), ("torque_rate", "rate_bound")):
            if key not in torque:
                continue
            lo, hi = torque[key]
            if lo != -hi or hi <= 0:
                raise InvalidArgument(f"constraints[{key!r}]=({lo:g}, {hi:g}); allowed: a symmetric bound b > 0 "
                                      f"(|{key}| <= b, as {attr})")
            set_(attr, min(getattr(self, attr), hi))
        bound = []
        for c in constraints:
            if not c.named and c.design is None:       # an expression is written in the design model's symbols
                c = dataclasses.replace(c, design=self.model)
            for m in self.models:
                c.check(m)
            bound.append(c)
        set_("constraints", tuple(bound))

    def _check_ends(self, set_: functools.partial) -> None:
        """The start and end states and the start torque: shapes, finite values, theta at the end = angle."""
        if self.start is not None:
            from ..inputs import TorqueInput
            try:
                torque, t_s = self.start
            except (TypeError, ValueError):
                raise InvalidArgument(f"start={self.start!r}; allowed: (a TorqueInput, a time > 0 [s])") from None
            _validate.instance("start[0]", torque, TorqueInput)
            t_s = _validate.positive("start[1]", t_s, unit="s")
            set_("start", (torque, t_s))
            if self.initial_state is None:
                x0, T0, dT0 = start_state(self.model, torque, t_s)
                set_("initial_state", x0)
                set_("initial_torque", (T0, dT0))
        n = self.model.n_states
        for name in ("initial_state", "final_state"):
            value = getattr(self, name)
            if value is None:
                continue
            try:
                x = np.asarray(value, dtype=float).ravel()
            except (TypeError, ValueError):
                raise InvalidArgument(f"{name}={value!r} is not a state vector; allowed: {n} numbers "
                                      f"({', '.join(self.model.state_names)})") from None
            if x.shape != (n,):
                raise InvalidArgument(f"{name} has {x.size} entries; allowed: {n}, the model's states "
                                      f"({', '.join(self.model.state_names)})")
            if not np.all(np.isfinite(x)):
                raise InvalidArgument(f"{name} has an entry that is not finite ({x.tolist()}); allowed: finite numbers")
            set_(name, tuple(float(v) for v in x))
        if self.final_state is not None:
            th = self.final_state[self.model.i_theta]
            if abs(th - self.angle) > 1e-12 * max(1.0, abs(self.angle)):
                raise InvalidArgument(f"final_state has theta={th:.10g} rad, but angle={self.angle:.10g} rad; allowed: "
                                      "a final state whose theta is angle")
        if (self.initial_state is not None or self.final_state is not None) and any(
                m.state_names != self.model.state_names for m in self.robust_models):
            raise InvalidArgument("initial_state / final_state with robust models of other states; allowed: robust "
                                  "models with the design model's states (the same modes and base)")
        try:
            T0, dT0 = (float(v) for v in self.initial_torque)
        except (TypeError, ValueError):
            raise InvalidArgument(f"initial_torque={self.initial_torque!r}; allowed: (T(0) [N m], T'(0) [N m/s])"
                                  ) from None
        T0 = _validate.real("initial_torque[0]", T0, unit="N m")
        dT0 = _validate.real("initial_torque[1]", dT0, unit="N m/s")
        if not self.zero_end_torque and (T0 or dT0):
            raise InvalidArgument(f"initial_torque=({T0:g}, {dT0:g}) with zero_end_torque=False (the torque is free "
                                  "at both ends); allowed: (0, 0) there")
        if abs(T0) > self.torque_bound or abs(dT0) > self.rate_bound:
            raise InvalidArgument(f"initial_torque=({T0:g}, {dT0:g}) is outside |T| <= {self.torque_bound:g} N m, "
                                  f"|T'| <= {self.rate_bound:g} N m/s; allowed: a start within the bounds")
        set_("initial_torque", (T0, dT0))
        if np.array_equal(self.x0, self.x_final) and not (T0 or dT0):
            raise InvalidArgument(f"angle={self.angle!r} is not a manoeuvre from "
                                  f"{'rest at theta = 0' if self.initial_state is None else 'initial_state'}; "
                                  "allowed: a nonzero rotation [rad], or an end other than the start")

    def range_nominal(self, key: str) -> float:
        """The design model's value of a range parameter (:data:`RANGE_KEYS`): 1 for the factors.

        Parameters
        ----------
        key : str
            A key of :data:`RANGE_KEYS`.

        Returns
        -------
        float
        """
        p = self.model.params
        return {"rigidity": 1.0, "base_stiffness": 1.0, "tip_mass": p.tip_mass, "setting_angle": p.setting_angle,
                "damping": p.damping_ratio}[key]

    def range_model(self, point: Mapping[str, float]) -> ArmModel:
        """The design model at a point of the range: its modes, formulation, nodes and assumed modes (its
        ``basis``, so that the points differ by their parameters only: a payload on a range of tip masses does not
        change the mode shapes), the parameters changed.

        Parameters
        ----------
        point : mapping of str to float
            A value for some keys of :attr:`robust_ranges` (the others keep the design model's value), e.g.
            ``{"rigidity": 0.9}``; each inside its range.

        Returns
        -------
        ArmModel
            Cached on the design model (the same point gives the same object).

        Raises
        ------
        InvalidArgument
            A key that is not a range of this problem, or a value outside its range.
        InvalidType
            ``point`` is not a mapping.
        """
        if not isinstance(point, Mapping):
            raise InvalidType(f"point must be a mapping of parameter name to value, got {type(point).__name__}")
        values: dict[str, float] = {}
        for key, v in point.items():
            if key not in self.robust_ranges:
                raise InvalidArgument(f"point has {key!r}, not a range of this problem; allowed: "
                                      f"{', '.join(map(repr, self.robust_ranges)) or 'none (no robust_ranges)'}")
            lo, hi = self.robust_ranges[key]
            slack = 1e-9 * max(1.0, abs(lo), abs(hi))
            values[key] = _validate.real(f"point[{key!r}]", v, low=lo - slack, high=hi + slack)
        p = self.model.params
        if "rigidity" in values:
            p = p.with_rigidity_error(values["rigidity"])
        if "base_stiffness" in values:
            p = p.replace(S1=p.S1 * values["base_stiffness"], S2=p.S2 * values["base_stiffness"])
        if "tip_mass" in values:
            p = p.replace(tip_mass=max(0.0, values["tip_mass"]))
        if "setting_angle" in values:
            p = p.replace(setting_angle=min(max(values["setting_angle"], 0.0), math.pi / 2))
        if "damping" in values:
            p = p.replace(damping_ratio=max(0.0, values["damping"]))
        if p == self.model.params:
            return self.model
        m = self.model
        key = "ocp.range_model." + repr(sorted(dataclasses.asdict(p).items()))
        return m.cached(key, lambda: ArmModel(p, m.modes, m.formulation, nodes=m.nodes, basis=m.basis))

    def range_grid(self, points_per_axis: int | None = None) -> list[dict[str, float]]:
        """The points of a grid over :attr:`robust_ranges`: ``points_per_axis`` equally spaced values of each
        range (one for a range of zero width), every combination, the first key varying slowest.

        Parameters
        ----------
        points_per_axis : int, optional
            Default :data:`RANGE_GRID_POINTS`: 41 for one parameter, 11 for two, 5 for more.

        Returns
        -------
        list of dict
            Each a point (key: value), for :meth:`range_model`; empty without ranges.
        """
        if not self.robust_ranges:
            return []
        if points_per_axis is None:
            points_per_axis = RANGE_GRID_POINTS[min(len(self.robust_ranges), len(RANGE_GRID_POINTS)) - 1]
        n = _validate.integer("points_per_axis", points_per_axis, low=2, high=10000)
        axes = [np.linspace(lo, hi, n) if hi > lo else np.array([lo]) for lo, hi in self.robust_ranges.values()]
        return [dict(zip(self.robust_ranges, map(float, values))) for values in itertools.product(*axes)]

    def on_model(self, model: ArmModel) -> RestToRest:
        """The same problem on another model (more modes, the richer model): the start and the end read by state
        name (a state this problem's model lacks, an added mode, is zero; a ``start`` by a torque is simulated
        on that model).

        Parameters
        ----------
        model : ArmModel
            The other model.

        Returns
        -------
        RestToRest
        """
        names = self.model.state_names

        def by_name(x: tuple[float, ...] | None) -> tuple[float, ...] | None:
            return None if x is None else tuple(float(x[names.index(nm)]) if nm in names else 0.0
                                                for nm in model.state_names)
        start = {"initial_state": None, "initial_torque": (0.0, 0.0)} if self.start is not None else {
            "initial_state": by_name(self.initial_state)}             # a simulated start: simulated on that model
        fields = {**start, "final_state": by_name(self.final_state)}
        return dataclasses.replace(self, model=model, **fields)

    @property
    def x0(self) -> np.ndarray:
        """The state at t = 0, shape (n_states,) (all zero: at rest at theta = 0)."""
        return np.zeros(self.model.n_states) if self.initial_state is None else np.array(self.initial_state)

    @property
    def x_final(self) -> np.ndarray:
        """The state at t_f, shape (n_states,) (at rest at ``angle`` unless ``final_state``)."""
        if self.final_state is not None:
            return np.array(self.final_state)
        x = np.zeros(self.model.n_states)
        x[self.model.i_theta] = self.angle
        return x

    @property
    def from_rest(self) -> bool:
        """Whether the manoeuvre starts at rest at theta = 0 with no torque (the paper's case)."""
        return not np.any(self.x0) and self.initial_torque == (0.0, 0.0)

    @property
    def to_rest(self) -> bool:
        """Whether the manoeuvre ends at rest (all rates, modal coordinates and base displacements zero)."""
        x = self.x_final.copy()
        x[self.model.i_theta] = 0.0
        return not np.any(x)

    @property
    def rotation(self) -> float:
        """angle - theta(0) [rad]: the rotation the manoeuvre makes."""
        return self.angle - float(self.x0[self.model.i_theta])

    @property
    def tip_scale(self) -> float:
        """tip_n = T_n l^2 / (3 EI) [m] (at least 1e-6 m): the tip deflection that the "vibration" objective
        and reports measure in (the static deflection of a cantilever under a tip force T_n / l)."""
        p = self.model.params
        return max(1e-6, _torque_scale(self.model, self.rotation, self.duration) * p.length**2
                   / (3 * p.flexural_rigidity))

    @property
    def energy_scale(self) -> float:
        """E_n = 1/2 I (rotation / duration)^2 [J] (at least 1e-9 J): the "motor_energy" objective's unit."""
        return max(1e-9, 0.5 * self.model.params.rigid_inertia * (self.rotation / self.duration) ** 2)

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
    condensed : {False, "auto", True}
        The condensed transcription (``armocp.ocp.collocation.condensed``: the same discrete equations, IPOPT's
        variables the mesh states and the jerk only, each interval's collocation points eliminated; faster on
        five modes and more). "auto" takes it for the problems it takes (a fixed final time, the nominal model,
        the jerk objective, no path constraints, no torque or rate bound, IPOPT; any start and end state) and the
        full transcription otherwise (the default); True insists (a problem it cannot take is refused, naming
        what); False never. ``result.stats["transcription"]`` says which ran.

    Raises
    ------
    InvalidArgument
        A value outside those ranges.
    """

    intervals: int = 60
    degree: int = 5
    scheme: Literal["radau", "legendre"] = "radau"
    condensed: Literal["auto"] | bool = "auto"

    def __post_init__(self) -> None:
        # numpy integers too, held as ints
        object.__setattr__(self, "intervals", _validate.integer("intervals", self.intervals, low=2))
        object.__setattr__(self, "degree", _validate.integer("degree", self.degree, low=1, high=7))
        _validate.choice("scheme", self.scheme, ("radau", "legendre"))
        if not (self.condensed is True or self.condensed is False or self.condensed == "auto"):
            raise InvalidArgument(f"condensed={self.condensed!r}; allowed: 'auto', True, False")


@dataclasses.dataclass(frozen=True)
class SingleShooting:
    """Single shooting: the torque on its own grid of ``intervals`` pieces, the model integrated whole.

    The integrator resolves every mode (and the stiff base), so the cost does not follow the highest
    mode; the terminal state is driven to rest by Newton iterations whose Jacobian is the
    linearised model's (updated by Broyden's rule), each iteration one simulation per model. With path
    constraints, a start or an end other than rest, the steps are linearised along each iterate's own
    trajectory instead (the constraint rows at the points near a bound), without Broyden's update. See
    :func:`armocp.ocp.shooting.solve_single_shooting`.

    Parameters
    ----------
    intervals : int, optional
        Torque pieces (constant jerk on each). Default: 60, or three per terminal condition if more; for a
        worst-case design with models between the listed ones (``robust_between``), also enough that the
        grid's Nyquist frequency pi / h is 4/3 of the highest frequency of the modes the torque reaches.
    max_iter : int
        Newton iterations at most (each: one simulation of every model).
    rtol : float
        Integrator tolerance of the iterations (the verification runs at 1e-10 regardless).
    linear_modes : int
        Modes beyond the design model's (the next ones) that the torque also brings to rest, through
        their linearised model only: the design model's residual is measured, theirs predicted; the
        richer model's verification measures them. 0: the design modes only.
    robust_between : int, optional
        A worst-case robust design (``robust_measure="worst"``) with ``linear_modes``: the richer models
        between neighbouring listed models (the nominal and the robust ones, ordered by their first
        frequency) that also join the worst case, by their linear prediction, between every two that differ
        in stiffness or damping only (EI, the base's springs, the damping ratio; not a payload), so that the
        torque holds between the listed models and not only at them. Default: as many as keep each mode
        the torque reaches within pi / t_f of its frequency from one to the next (at most 32 between two);
        0: none, the listed models only.
    """

    intervals: int | None = None
    max_iter: int = 15
    rtol: float = 1e-10
    linear_modes: int = 2
    robust_between: int | None = None

    def __post_init__(self) -> None:
        set_ = functools.partial(object.__setattr__, self)
        if self.intervals is not None:
            set_("intervals", _validate.integer("intervals", self.intervals, low=4, high=5000))
        set_("max_iter", _validate.integer("max_iter", self.max_iter, low=1, high=1000))
        set_("rtol", _validate.real("rtol", self.rtol, low=1e-14, high=1e-4))
        set_("linear_modes", _validate.integer("linear_modes", self.linear_modes, low=0, high=20))
        if self.robust_between is not None:
            set_("robust_between", _validate.integer("robust_between", self.robust_between, low=0, high=1000))


#: the allowed values of each range's ends (keywords of :func:`armocp._validate.real`)
_RANGE_LIMITS: Mapping[str, Mapping[str, Any]] = {
    "rigidity": dict(low=0.0, low_open=True),
    "tip_mass": dict(low=0.0, unit="kg"),
    "base_stiffness": dict(low=0.0, low_open=True),
    "setting_angle": dict(low=0.0, high=math.pi / 2, unit="rad"),
    "damping": dict(low=0.0, high=0.999999),
}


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


def start_state(model: ArmModel, torque: Any, time: float) -> tuple[tuple[float, ...], float, float]:
    """The state ``torque`` drives the arm to from rest at ``time`` (CVODES, rtol 1e-10, as the verification), and
    the torque's value and rate there.

    Parameters
    ----------
    model : ArmModel
    torque : TorqueInput
        The torque [N m].
    time : float
        When [s], > 0.

    Returns
    -------
    x : tuple of float
        The state, of ``model.state_names``.
    T, dT : float
        ``torque(time)`` [N m] and its rate [N m/s] (from its CasADi expression).
    """
    import casadi as ca

    from ..report import REPLAY_ATOL, REPLAY_RTOL
    from ..simulation import simulate

    traj = simulate(model, torque, time, t_eval=np.array([0.0, time]), rtol=REPLAY_RTOL, atol=REPLAY_ATOL)
    s = ca.MX.sym("t")
    rate = ca.Function("rate", [s], [ca.jacobian(torque.expression(s), s)])
    return tuple(float(v) for v in traj.x[:, -1]), float(torque(time)), float(rate(time))
