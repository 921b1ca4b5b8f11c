"""Path constraints: bounds on what the arm does along a manoeuvre (its outputs, or any expression of its state).

    RestToRest(model, angle, duration, constraints={"tip_deflection": 0.01, "hub_speed": (-0.05, 0.12)})
    PathConstraint(expr, upper=80.0, name="my_output")       # expr: CasADi, of model.symbols()["x"] and ["T"]

A constraint is one scalar c(x, T, T') with a lower and an upper bound, held over the whole manoeuvre
[0, t_f]. Every method and the verification evaluate it through :meth:`PathConstraint.function` (the value,
SI) or :meth:`PathConstraint.nlp_function` (what a transcription bounds: the same, smooth); nothing else
re-derives the outputs.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .. import _validate
from ..errors import InvalidArgument, InvalidType
from ..model import ArmModel

__all__ = ["PathConstraint", "OUTPUTS", "CONSTRAINT_TOLERANCE", "evaluate"]

#: the outputs a constraint can name, with their SI units
OUTPUTS: Mapping[str, str] = {
    "tip_deflection": "m", "hub_speed": "rad/s", "hub_acceleration": "rad/s^2", "root_moment": "N m",
    "base_X": "m", "base_Y": "m", "base_displacement": "m",
}
#: the torque's own bounds, written as constraints (they become RestToRest.torque_bound / rate_bound)
TORQUE_OUTPUTS: Mapping[str, str] = {"torque": "N m", "torque_rate": "N m/s"}
#: outputs a rigid base does not have
BASE_OUTPUTS = ("base_X", "base_Y", "base_displacement")
#: a verified constraint is met when it exceeds its bound by at most this fraction of the bound's magnitude
CONSTRAINT_TOLERANCE = 1e-3


@dataclasses.dataclass(frozen=True, eq=False)
class PathConstraint:
    """lower <= c(x, T, T') <= upper over the whole manoeuvre.

    Parameters
    ----------
    output : str or casadi.SX or casadi.MX
        A name of :data:`OUTPUTS` (tip_deflection [m], hub_speed [rad/s], hub_acceleration [rad/s^2],
        root_moment [N m], base_X, base_Y [m] (inertial), base_displacement [m] (its distance from the
        origin, an upper bound only)), or a scalar CasADi expression of the design model's symbols
        ``model.symbols()["x"]`` and ``["T"]`` (nothing else).
    lower, upper : float
        The bounds, in the output's unit (-inf / inf: none; at least one finite).
    name : str, optional
        How reports name it (default: the output's name; "expression" for an expression).
    unit : str, optional
        The unit of an expression, for the reports (the named outputs know theirs).
    design : ArmModel, optional
        The model whose symbols an expression is written in (RestToRest sets it to its model). On any
        other model (a robust model, the richer model) the expression reads the states of the same names
        (a state that model lacks is zero).

    Raises
    ------
    InvalidArgument
        An unknown output name, a bound that is nan, lower > upper, no finite bound, a lower bound on
        base_displacement, a non-scalar expression.
    InvalidType
        ``output`` neither a name nor a CasADi expression.
    """

    output: Any
    lower: float = -math.inf
    upper: float = math.inf
    name: str | None = None
    unit: str = ""
    design: ArmModel | None = dataclasses.field(default=None, repr=False)

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        out = self.output
        if isinstance(out, str):
            if out not in OUTPUTS:
                known = (*OUTPUTS, *TORQUE_OUTPUTS)
                raise InvalidArgument(f"output={out!r} is not an output{_validate.suggestion(out, known)}; allowed: "
                                      f"{', '.join(known[:-2])} (torque and torque_rate: RestToRest's torque_bound, "
                                      "rate_bound, or constraints={'torque': ...}), or a CasADi expression of the "
                                      "model's symbols")
            set_("unit", OUTPUTS[out])
        elif isinstance(out, (ca.SX, ca.MX)):
            if out.numel() != 1:
                raise InvalidArgument(f"output has shape {out.shape}; allowed: a scalar expression")
        else:
            raise InvalidType(f"output must be an output name or a CasADi SX/MX expression, got {type(out).__name__}")
        label = self.name if self.name is not None else (out if isinstance(out, str) else "expression")
        if not isinstance(label, str) or not label:
            raise InvalidArgument(f"name={self.name!r}; allowed: a non-empty string")
        set_("name", label)
        lo = _bound_value(f"{label} lower bound", self.lower)
        hi = _bound_value(f"{label} upper bound", self.upper)
        if lo > hi:
            raise InvalidArgument(f"{label}: lower={lo:g} > upper={hi:g}; allowed: lower <= upper")
        if math.isinf(lo) and math.isinf(hi):
            raise InvalidArgument(f"{label}: no finite bound (lower={lo:g}, upper={hi:g}); allowed: at least one")
        if out == "base_displacement" and (math.isfinite(lo) or hi <= 0):
            raise InvalidArgument(f"base_displacement: lower={lo:g}, upper={hi:g}; allowed: an upper bound > 0 only "
                                  "(it is a distance)")
        set_("lower", lo)
        set_("upper", hi)

    @property
    def named(self) -> bool:
        """Whether the constraint bounds a named output (not an expression)."""
        return isinstance(self.output, str)

    @property
    def scale(self) -> float:
        """The magnitude of its bounds (the larger finite |bound|, at least 1e-12): what the tolerance is relative to."""
        return max([abs(b) for b in (self.lower, self.upper) if math.isfinite(b)] + [1e-12])

    @property
    def bounds_text(self) -> str:
        """The bounds as a user reads them, e.g. ``|tip_deflection| <= 0.01 m`` or ``-0.05 <= hub_speed <= 0.12 rad/s``."""
        unit = f" {self.unit}" if self.unit else ""
        if math.isfinite(self.lower) and self.lower == -self.upper:
            return f"|{self.name}| <= {self.upper:.6g}{unit}"
        if math.isinf(self.lower):
            return f"{self.name} <= {self.upper:.6g}{unit}"
        if math.isinf(self.upper):
            return f"{self.name} >= {self.lower:.6g}{unit}"
        return f"{self.lower:.6g} <= {self.name} <= {self.upper:.6g}{unit}"

    def tightened(self, lower: float, upper: float) -> PathConstraint:
        """The same constraint with other bounds (the front door's re-solve after a verified excess).

        Parameters
        ----------
        lower, upper : float
            The new bounds.

        Returns
        -------
        PathConstraint
        """
        return dataclasses.replace(self, lower=lower, upper=upper)

    def check(self, model: ArmModel) -> None:
        """Raise if the constraint cannot hold on ``model``: a base output on a rigid base, an expression
        of symbols that are not the model's.

        Parameters
        ----------
        model : ArmModel
            A model the constraint will be evaluated on.

        Raises
        ------
        InvalidArgument
            As above, naming the constraint.
        """
        if self.output in BASE_OUTPUTS and model.rigid_base:
            raise InvalidArgument(f"constraints: {self.name!r} bounds the base, but the model's base is rigid "
                                  "(base_stiffness = inf); allowed on a rigid base: "
                                  + ", ".join(k for k in OUTPUTS if k not in BASE_OUTPUTS))
        if not self.named:
            self._expression_function(self.design if self.design is not None else model)

    def _expression_function(self, model: ArmModel) -> ca.Function:
        """The expression as f(x, T) of the model whose symbols it is written in (raises if it is not)."""
        sym = model.symbols()
        expr = self.output
        if type(expr) is not type(sym["x"]):
            raise InvalidArgument(f"constraints: {self.name!r} is a {type(expr).__name__} expression, but the model's "
                                  f"symbols are {type(sym['x']).__name__}; allowed: an expression of "
                                  "model.symbols()['x'] and ['T']")
        try:
            return ca.Function(f"constraint_{self.name}", [sym["x"], sym["T"]], [expr])
        except RuntimeError:
            raise InvalidArgument(f"constraints: {self.name!r} is not an expression of this model's symbols "
                                  "(it depends on something else); allowed: an expression of model.symbols()['x'] "
                                  "and ['T'] of the design model") from None

    def function(self, model: ArmModel) -> ca.Function:
        """c(x, T, T') on ``model`` [the output's unit] (cached on the model).

        Parameters
        ----------
        model : ArmModel
            The model whose state x is (the design model, a robust model, the richer model). An
            expression on a model other than its ``design`` reads the states of the same names.

        Returns
        -------
        casadi.Function
            ``(x[n_states], T, dT) -> value``.
        """
        return self._function(model, squared=False)

    def nlp_function(self, model: ArmModel) -> tuple[ca.Function, float, float]:
        """What a transcription bounds: (f(x, T, T'), lower, upper), smooth everywhere.

        The same as :meth:`function` except base_displacement, bounded squared (X^2 + Y^2 <= upper^2 [m^2]).

        Parameters
        ----------
        model : ArmModel
            The model whose state x is.

        Returns
        -------
        f : casadi.Function
            ``(x[n_states], T, dT) -> value``.
        lower, upper : float
            Its bounds.
        """
        if self.output == "base_displacement":
            return self._function(model, squared=True), -math.inf, self.upper**2
        return self._function(model, squared=False), self.lower, self.upper

    def _function(self, model: ArmModel, *, squared: bool) -> ca.Function:
        design = self.design
        key = f"ocp.constraint.{self.name}.{id(self.output) if not self.named else self.output}.{squared}"
        if not self.named:
            key += f".{id(design) if design is not None else 'own'}"

        def build() -> ca.Function:
            x, T, dT = ca.MX.sym("x", model.n_states), ca.MX.sym("T"), ca.MX.sym("dT")
            n = model.n_dof
            if self.named:
                y = model.outputs(x)
                value = {"tip_deflection": y[0], "hub_speed": x[n + model.i_theta], "root_moment": y[5],
                         "base_X": y[3], "base_Y": y[4],
                         "hub_acceleration": model.ode(x, T)[n + model.i_theta]}.get(self.output)
                if self.output == "base_displacement":
                    value = y[3] ** 2 + y[4] ** 2 if squared else ca.sqrt(y[3] ** 2 + y[4] ** 2)
            else:
                own = design if design is not None else model
                f = self._expression_function(own)
                if own is model:
                    x_own = x
                else:
                    rows = [x[model.state_names.index(nm)] if nm in model.state_names else ca.MX(0)
                            for nm in own.state_names]
                    x_own = ca.vertcat(*rows)
                value = f(x_own, T)
            return ca.Function(f"constraint_{self.name}", [x, T, dT], [value], ["x", "T", "dT"], ["c"])

        # the entry keeps the expression and its design model alive with it, so their ids in the key cannot be
        # reused by other objects while it is cached
        return model.cached(key, lambda: (self.output, design, build()))[2]


def normalise(constraints: object) -> tuple[tuple[PathConstraint, ...], dict[str, tuple[float, float]]]:
    """``RestToRest.constraints`` as given (a dict of name -> bound or (lower, upper), or a sequence of
    PathConstraint) as a tuple of PathConstraint, and the torque's own bounds ("torque", "torque_rate")
    apart, as (lower, upper).

    Raises
    ------
    InvalidArgument, InvalidType
        What PathConstraint raises, a bound that is neither a number nor a pair, a name given twice.
    """
    torque: dict[str, tuple[float, float]] = {}
    out: list[PathConstraint] = []
    if isinstance(constraints, PathConstraint):
        constraints = (constraints,)
    if isinstance(constraints, Mapping):
        for key, bound in constraints.items():
            if not isinstance(key, str):
                raise InvalidType(f"constraints: key {key!r} is not an output name; allowed: "
                                  f"{', '.join((*OUTPUTS, *TORQUE_OUTPUTS))}")
            lo, hi = _bound_pair(key, bound)
            if key in TORQUE_OUTPUTS:
                torque[key] = (lo, hi)
            else:
                out.append(PathConstraint(key, lo, hi))
    elif isinstance(constraints, Sequence) and not isinstance(constraints, str):
        for k, c in enumerate(constraints):
            if not isinstance(c, PathConstraint):
                raise InvalidType(f"constraints[{k}] must be a PathConstraint, got {type(c).__name__} (or give "
                                  "constraints as a dict of output name -> bound)")
            out.append(c)
    else:
        raise InvalidType(f"constraints must be a dict of output name -> bound or a sequence of PathConstraint, got "
                          f"{type(constraints).__name__}")
    names = [c.name for c in out]
    for nm in names:
        if names.count(nm) > 1:
            raise InvalidArgument(f"constraints: {nm!r} is given twice; allowed: one constraint per name (name= tells "
                                  "expressions apart)")
    return tuple(out), torque


def _bound_pair(key: str, bound: object) -> tuple[float, float]:
    """A dict entry's bound: a number b > 0 (|y| <= b) or a pair (lower, upper)."""
    if isinstance(bound, (list, tuple, np.ndarray)):
        if len(bound) != 2:
            raise InvalidArgument(f"constraints[{key!r}]={bound!r}; allowed: a bound b > 0 (|{key}| <= b) or a pair "
                                  "(lower, upper), -inf / inf for none")
        lo = _bound_value(f"constraints[{key!r}] lower bound", bound[0])
        hi = _bound_value(f"constraints[{key!r}] upper bound", bound[1])
        return lo, hi
    b = _validate.real(f"constraints[{key!r}]", bound, low=0.0, low_open=True, allow_inf=True)
    if key == "base_displacement":
        return -math.inf, b
    return -b, b


def _bound_value(name: str, value: object) -> float:
    """A bound as a float: a real number or +-inf, not nan."""
    v = _validate.number(name, value)
    if math.isnan(v):
        raise InvalidArgument(f"{name}={value!r} is not a number; allowed: a real number, -inf or inf (no bound)")
    return v


def evaluate(constraints: Sequence[PathConstraint], model: ArmModel, x: NDArray, T: NDArray, dT: NDArray
             ) -> NDArray:
    """Each constraint's value c(x, T, T') at each sample, shape (n_constraints, n) [each output's unit].

    Parameters
    ----------
    constraints : sequence of PathConstraint
    model : ArmModel
        The model whose states ``x`` are.
    x : ndarray, shape (n_states, n)
    T, dT : ndarray, shape (n,)
        The torque [N m] and its rate [N m/s] at the samples.

    Returns
    -------
    ndarray, shape (n_constraints, n)
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[1]
    T, dT = np.asarray(T, float)[None, :], np.asarray(dT, float)[None, :]
    rows = [np.asarray(c.function(model).map(n)(x, T, dT)).ravel() for c in constraints]
    return np.array(rows).reshape(len(constraints), n)
