"""The arm's physical parameters fitted to a recording, on the nonlinear model (weighted nonlinear least squares).

The model of the fit is the nonlinear :class:`~armocp.ArmModel` given (its modes, formulation, basis rule) with
the fitted parameters as inputs (:class:`armocp.parametric.ParametricArm`; in the payload's own modes at every
value when the model's basis rule is "auto", the damping's clamped frequencies the payload's): the recorded torque
held between its samples (zero-order hold), the state from rest (or ``x0``) at the first sample, integrated with
its forward sensitivities d outputs / d parameters by one CVODES Adams-Moulton integrator built once per fit
(:class:`.sensitivity.Sensitivities`), and its outputs compared with the recorded ones, each residual divided by
that output's noise standard deviation. Levenberg-Marquardt steps on that Jacobian (held in each parameter's
range: a parameter at its bound that the step pushes past it is held there and the step solved for the others,
``_bounded_step``; each trial point's outputs and Jacobian from one integration) until the Gauss-Newton step moves no
parameter by more than :data:`STEP_TOLERANCE` (0.01) of its own standard deviation. The fit runs on the first
sixteenth of the recording, then the first eighth, the first quarter, then all of it (a window of fewer than 40
samples left out), each from the last answer: over a short window a wrong starting frequency has not yet become a
phase error that would hold the fit in a local minimum (measured: a one-mode fit from EI x 1 to a truth at EI x 0.9
over the whole of a 3 s recording converged to EI x 1.6), and the iterations from a far start are cheapest there. A
window before the last ends where its Gauss-Newton step moves no parameter by more than ``WINDOW_TOLERANCE``
(1) of that window's standard deviation, the step taken (the next window simulates there).

Noise: given, or estimated (``None``) from the residuals, per output, as sqrt(RSS / (n - k / n_outputs)) at
each iterate (iteratively reweighted), the last at the answer. The covariance is the linearised one,
(J^T J)^-1 of the weighted residuals' Jacobian at the answer; the 95 % intervals are value +- 1.96 std. Both
say what the noise alone leaves. The model's truncation in modes is measured, not assumed
(``truncation_modes``, default 2, and ``aliased_modes``): at the answer the model with that many more modes (the
next mode numbers, the same basis rule) and on up to the first mode above the outputs' sampling frequency
(:func:`_check_modes`: a mode near it rings between the samples after each step of the held torque and shows at
the samples near the arm's low frequencies, where the fit model takes it for damping) is simulated, an ArmModel at
the answer (:func:`_held_outputs`), and one Gauss-Newton step is taken on it (on the fit model's Jacobian where the
two are close, :func:`_truncation`); the
values reported are that richer model's, the change of the estimate from the fit model to it is the truncation
term (``truncation``), and its outer product is added to the noise's covariance (reported apart,
``covariance_noise``, ``std_noise``). What neither holds: the model's other errors (a disturbance the recording
does not hold, a wrong base), and the richer model's own truncation (measured on bench_identify's damping2 case,
noise-free, five fit modes: the check's model of modes 1-11 and the eleven-mode plant give the same step to 0.04
of the noise's standard deviation; models of modes 1-13 and 1-15 move the damping ratio by a further 0.07 and
0.19 of it, the arm above eleven modes that the plant lacks).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from ..errors import IntegrationError, InvalidArgument, InvalidType
from ..model import ArmModel
from ..parameters import ArmParameters
from .recording import OUTPUT_UNITS, Recording

__all__ = ["identify", "IdentificationResult", "IDENTIFIABLE", "MIN_SAMPLES_PER_PARAMETER", "CONFIDENCE_FACTOR",
           "STEP_TOLERANCE", "WINDOW_TOLERANCE", "MISFIT", "TRUNCATION_MODES"]

#: the parameters :func:`identify` can fit, their units and what they are (the names of
#: :data:`armocp.parametric.PARAMETRIC_NAMES`, with the same meaning)
IDENTIFIABLE: Mapping[str, tuple[str, str]] = MappingProxyType({
    "rigidity": ("-", "factor on EI, the physical base stiffness K_X, K_Y kept"),
    "mass_per_length": ("-", "factor on the arm's mass per length"),
    "tip_mass": ("kg", "payload mass (its inertia kept unless fitted)"),
    "tip_inertia": ("kg m^2", "payload rotary inertia"),
    "damping_ratio": ("-", "modal damping ratio of every arm mode"),
    "base_stiffness": ("-", "factor on both base stiffnesses"),
    "base_stiffness_x": ("N/m", "base stiffness K_X"),
    "base_stiffness_y": ("N/m", "base stiffness K_Y"),
})
#: a recording needs at least this many samples (rows) per parameter fitted (and 20 at least)
MIN_SAMPLES_PER_PARAMETER = 10
#: the fit has converged when the Gauss-Newton step moves no parameter by more than this many of its standard deviations
STEP_TOLERANCE = 0.01
#: a window before the whole recording ends when its Gauss-Newton step moves no parameter by more than this many of
#: that window's standard deviations (the step taken without simulating there: the next window starts with that)
WINDOW_TOLERANCE = 1.0
#: a residual rms over the given noise above this is reported in the message (the model's own error shows)
MISFIT = 1.5
#: the modes the truncation check adds above the fit model's highest (:func:`identify`'s ``truncation_modes``)
TRUNCATION_MODES = 2
#: the truncation check's model holds at most this many mode numbers above the fit model's highest for the modes up to
#: the sampling frequency (:func:`identify`'s ``aliased_modes``; each mode adds to the check's simulation, the highest
#: one's frequency sets its step size)
ALIAS_MODES = 10
#: with the truncation check, the last Gauss-Newton step on the whole recording is taken without a further
#: simulation of the fit model when it moves no parameter by more than this many of its standard deviations
#: (measured on bench_identify's payload2 case: a step of 14 standard deviations left 0.03 of one; on damping0.1,
#: seeds 7 and 12, steps of up to 26 (the tip mass) moved the values reported by at most 0.003 of one against a
#: second simulation there)
LAST_STEP = 30.0
#: the truncation check takes its Gauss-Newton steps on the fit model's Jacobian when a second such step moves no
#: parameter by more than this fraction of the first (or of its standard deviation); else on the richer model's own
CHORD = 0.1
#: the half width of a 95 % interval in standard deviations (normal)
CONFIDENCE_FACTOR = 1.959963984540054
#: the windows before the whole recording: its first 1/16, 1/8, then 1/4
_WINDOWS = (16, 8, 4)
_BASE = ("base_stiffness", "base_stiffness_x", "base_stiffness_y")
_BOUNDS = {"rigidity": (0.05, 20.0), "mass_per_length": (0.05, 20.0), "tip_mass": (0.0, math.inf),
           "tip_inertia": (0.0, math.inf), "damping_ratio": (0.0, 0.5), "base_stiffness": (1e-4, 1e4),
           "base_stiffness_x": (1.0, math.inf), "base_stiffness_y": (1.0, math.inf)}   # N/m: > 0, as ParametricArm takes them


@dataclasses.dataclass(frozen=True)
class IdentificationResult:
    """The parameters fitted to a recording, their uncertainty and the fit's residuals.

    Attributes
    ----------
    names : tuple of str
        The parameters fitted (:data:`IDENTIFIABLE`).
    units : tuple of str
        Their units.
    values : ndarray, shape (k,)
        The fitted values (the last iterate when the fit failed).
    std : ndarray, shape (k,)
        One standard deviation of each, from ``covariance`` (inf when the data do not determine it).
    intervals : ndarray, shape (k, 2)
        95 % confidence intervals, value -+ 1.96 std.
    covariance : ndarray, shape (k, k)
        ``covariance_noise`` plus the outer product of ``truncation`` (``covariance_noise`` without a check).
    initial : ndarray, shape (k,)
        Where the fit started.
    parameters : ArmParameters
        The model's parameters with the fitted values.
    model : ArmModel
        The model at ``parameters`` (the fit model's modes, formulation and basis rule).
    noise : dict of str to float
        Each output's noise standard deviation used in the weights (given, or estimated).
    noise_estimated : dict of str to bool
        Whether it was estimated from the residuals.
    residuals : dict of str to ndarray, shape (n,)
        Measured minus fitted, per output, in the output's unit.
    fitted : dict of str to ndarray, shape (n,)
        The fitted model's outputs at the recording's times.
    rms : dict of str to float
        Root mean square of each output's residuals over its noise standard deviation (1: down to the noise).
    t : ndarray, shape (n,)
        The recording's times [s].
    status : str
        ``"success"``; ``"not_converged"`` (the least squares stopped without converging, e.g. at
        ``max_evaluations``), ``"not_identifiable"`` (converged, but a standard deviation exceeds the parameter's
        own scale, or the normal matrix is singular: the recording does not determine it), ``"time_limit"``
        (``max_time`` reached) or ``"integrator_failure"`` (the model could not be integrated at an iterate).
    message : str
        For a person.
    iterations : int
        Least-squares iterations (Jacobian evaluations), over every noise round.
    evaluations : int
        Integrations of the model with its sensitivities (each gives the residuals and the Jacobian).
    wall_time : float
        Wall-clock time of the whole fit [s].
    cpu_time : float
        CPU time of this process over the fit [s].
    source : str
        The recording's source.
    covariance_noise : ndarray, shape (k, k)
        The linearised covariance (J^T J)^-1 of the weighted residuals at the answer: the noise's part only.
    std_noise : ndarray, shape (k,)
        One standard deviation of each from ``covariance_noise``.
    truncation : ndarray, shape (k,)
        The change of each estimate from the fit model to the model with ``truncation_modes`` more modes (the
        values are the richer model's); zero without the check.
    truncation_model_modes : tuple of int
        The richer model's modes (empty without the check).
    fit_model_values : ndarray, shape (k,)
        The fit model's own least-squares answer (``values - truncation``).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    values: NDArray[np.float64]
    std: NDArray[np.float64]
    intervals: NDArray[np.float64]
    covariance: NDArray[np.float64]
    initial: NDArray[np.float64]
    parameters: ArmParameters
    model: ArmModel
    noise: dict[str, float]
    noise_estimated: dict[str, bool]
    residuals: dict[str, NDArray[np.float64]]
    fitted: dict[str, NDArray[np.float64]]
    rms: dict[str, float]
    t: NDArray[np.float64]
    status: str
    message: str
    iterations: int
    evaluations: int
    wall_time: float
    cpu_time: float
    source: str
    covariance_noise: NDArray[np.float64] = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))
    std_noise: NDArray[np.float64] = dataclasses.field(default_factory=lambda: np.zeros(0))
    truncation: NDArray[np.float64] = dataclasses.field(default_factory=lambda: np.zeros(0))
    truncation_model_modes: tuple[int, ...] = ()
    fit_model_values: NDArray[np.float64] = dataclasses.field(default_factory=lambda: np.zeros(0))

    @property
    def success(self) -> bool:
        """``status == "success"``."""
        return self.status == "success"

    def value(self, name: str) -> float:
        """The fitted value of one parameter.

        Parameters
        ----------
        name : str
            One of :attr:`names`.

        Returns
        -------
        float
        """
        _validate.choice("name", name, self.names)
        return float(self.values[self.names.index(name)])

    def summary(self) -> dict[str, Any]:
        """The fit as a JSON-ready dict (what ``fit_report.json`` holds).

        Returns
        -------
        dict
        """
        from ..problems import PARAMETER_FIELDS

        return {
            "status": self.status, "message": self.message, "source": self.source,
            "parameters_fitted": {n: {"value": float(v), "std": float(s), "interval_95": [float(a), float(b)],
                                      "initial": float(i), "unit": u, "std_noise": float(sn),
                                      "truncation": float(d), "fit_model_value": float(fv)}
                                  for n, u, v, s, (a, b), i, sn, d, fv in zip(
                                      self.names, self.units, self.values, self.std, self.intervals, self.initial,
                                      self.std_noise, self.truncation, self.fit_model_values)},
            "covariance": self.covariance.tolist(), "covariance_noise": self.covariance_noise.tolist(),
            "truncation_model_modes": list(self.truncation_model_modes),
            "noise_std": dict(self.noise), "noise_estimated": dict(self.noise_estimated),
            "residual_rms_over_noise": dict(self.rms),
            "residual_max": {k: float(np.max(np.abs(v))) for k, v in self.residuals.items()},
            "output_units": {k: OUTPUT_UNITS[k] for k in self.residuals},
            "samples": int(self.t.size), "window_s": [float(self.t[0]), float(self.t[-1])],
            "modes": list(self.model.modes), "basis": self.model.basis,
            "identified_parameters": {k: getattr(self.parameters, k) for k in PARAMETER_FIELDS},
            "iterations": self.iterations, "evaluations": self.evaluations,
            "wall_time_s": self.wall_time, "cpu_time_s": self.cpu_time,
        }

    def write_problem(self, path: str | os.PathLike[str], *, name: str = "identified",
                      ocp: Mapping[str, Any] | None = None,
                      constraints: Mapping[str, Any] | None = None, robust: Mapping[str, Any] | None = None) -> Path:
        """Write the identified arm as a problem file of task ``rest_to_rest`` (TOML).

        ``[parameters]`` holds every field of the fitted :attr:`parameters` in the schema's own keys
        (``preset = "none"``), ``[model]`` the fit model's modes, formulation and basis rule; ``armocp run``
        on the file re-designs the torque on the identified arm.

        Parameters
        ----------
        path : path
            The file to write (replaced if it exists).
        name : str
            ``[problem] name``.
        ocp : mapping, optional
            The ``[ocp]`` table (keys of task rest_to_rest, e.g. ``{"angle_deg": 22.5, "duration": 5.0}``);
            default that manoeuvre.
        constraints : mapping, optional
            A ``[constraints]`` table to write as well.
        robust : mapping, optional
            A ``[robust]`` table to write as well (the identify task's: ``damping_ratios``,
            :func:`~armocp.identification.robust_damping_ratios`).

        Returns
        -------
        Path
            ``path``.
        """
        from ..problems import PARAMETER_FIELDS

        fitted = ", ".join(f"{n} {v:.6g} +- {s:.2g}" for n, v, s in zip(self.names, self.values, self.std))
        tables: dict[str, dict[str, Any]] = {
            "problem": {"name": name, "task": "rest_to_rest",
                        "description": f"identified from {self.source} ({self.status}): {fitted}"},
            "parameters": {"preset": "none", **{k: float(getattr(self.parameters, k)) for k in PARAMETER_FIELDS}},
            "model": {"modes": list(self.model.modes), "formulation": self.model.formulation,
                      "basis": self.model.requested_basis},
            "ocp": dict(ocp) if ocp is not None else {"angle_deg": 22.5, "duration": 5.0},
        }
        if constraints:
            tables["constraints"] = dict(constraints)
        if robust:
            tables["robust"] = dict(robust)
        path = Path(path)
        path.write_text(_toml(tables), encoding="utf-8")
        return path


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return ("inf" if f > 0 else "-inf") if math.isinf(f) else "nan" if math.isnan(f) else repr(f)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise InvalidType(f"cannot write {type(v).__name__} to TOML")


def _toml(tables: Mapping[str, Mapping[str, Any]]) -> str:
    lines = ["# written by armocp (armocp.identification): the identified arm; `armocp run` re-designs from it"]
    for table, content in tables.items():
        lines += ["", f"[{table}]"] + [f"{k} = {_toml_value(v)}" for k, v in content.items()]
    return "\n".join(lines) + "\n"


def _parameters_at(p0: ArmParameters, values: Mapping[str, float]) -> ArmParameters:
    """``p0`` with the fitted values (the rules of :data:`IDENTIFIABLE`)."""
    p = p0
    if "rigidity" in values:
        p = p.with_rigidity_error(values["rigidity"])
    changes: dict[str, float] = {}
    if "mass_per_length" in values:
        changes["mass_per_length"] = p0.mass_per_length * values["mass_per_length"]
    for k in ("tip_mass", "tip_inertia", "damping_ratio"):
        if k in values:
            changes[k] = values[k]
    if "base_stiffness" in values:
        changes.update(S1=p.S1 * values["base_stiffness"], S2=p.S2 * values["base_stiffness"])
    scale = p.length**3 / p.flexural_rigidity
    if "base_stiffness_x" in values:
        changes["S1"] = values["base_stiffness_x"] * scale
    if "base_stiffness_y" in values:
        changes["S2"] = values["base_stiffness_y"] * scale
    return p.replace(**changes) if changes else p


def _nominal(p0: ArmParameters, name: str) -> float:
    return {"rigidity": 1.0, "mass_per_length": 1.0, "tip_mass": p0.tip_mass, "tip_inertia": p0.tip_inertia,
            "damping_ratio": p0.damping_ratio, "base_stiffness": 1.0, "base_stiffness_x": p0.K_X,
            "base_stiffness_y": p0.K_Y}[name]


def _scale(p0: ArmParameters, name: str, value: float) -> float:
    """The unit of the fit's unknown for ``name``: the unknowns are value / scale (order one)."""
    if name == "tip_mass":
        return max(abs(value), 0.1 * p0.arm_mass)
    if name == "tip_inertia":
        return max(abs(value), 0.01 * p0.arm_mass * p0.length**2)
    if name == "damping_ratio":
        return max(abs(value), 0.005)
    return max(abs(value), 1e-12)


def _bounded_step(A: NDArray[np.float64], g: NDArray[np.float64], z: NDArray[np.float64], lo: NDArray[np.float64],
                  hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """The step dz minimising the quadratic model dz^T g + dz^T A dz / 2 from ``z`` with the unknowns at a bound that
    the step pushes past it held there (the step solved for the others, again until no held one changes), the rest
    clipped to [lo, hi]: a parameter at its bound no longer drags the others with it, as the full step clipped did
    (on bench_identify's payload0, the tip mass at 0 made EI and the damping ratio zigzag for a window's every
    iteration). Without a bound reached it is the full step, clipped. Raises numpy.linalg.LinAlgError (singular)."""
    k = z.size
    at_lo, at_hi = z <= lo, z >= hi
    held = np.zeros(k, dtype=bool)
    for _ in range(k + 1):
        free = ~held
        dz = np.zeros(k)
        if free.any():
            dz[free] = np.linalg.solve(A[np.ix_(free, free)], -g[free])
        push = free & ((at_lo & (dz < 0.0)) | (at_hi & (dz > 0.0)))
        if not push.any():
            break
        held |= push
    return np.clip(z + dz, lo, hi) - z


class _Stop(Exception):
    """Raised inside the least squares to end it (time limit)."""


class _Fit:
    """The residuals of one recording on one model family and their Jacobian (:class:`.sensitivity.Sensitivities`)."""

    def __init__(self, model: ArmModel, rec: Recording, names: tuple[str, ...], x0: NDArray[np.float64],
                 rtol: float, atol: float, deadline: float, *, derivatives: bool = True) -> None:
        from .sensitivity import Sensitivities

        self.model, self.rec, self.names, self.x0 = model, rec, names, x0
        self.deadline = deadline
        self.p0 = model.params
        t = rec.t - rec.t[0]
        tau = np.clip(rec.torque_t - rec.t[0], 0.0, None)
        keep = tau < t[-1]
        knots = tau[keep]
        if knots[0] > 0.0:
            knots[0] = 0.0
        self.knots, self.levels = knots, rec.torque[keep]
        self.t_all = t
        self.outputs = rec.names
        self.Y_all = np.vstack([rec.outputs[k] for k in self.outputs])
        self.evaluations = 0
        self.sigma = np.ones(len(self.outputs))
        self.sens = Sensitivities(model, names, self.outputs, rtol, atol, derivatives=derivatives)
        self.window(t.size)

    def window(self, n: int) -> None:
        """Fit the first ``n`` samples: the grid of the output samples and the torque's own sample times."""
        self.t, self.Y = self.t_all[:n], self.Y_all[:, :n]
        end = self.t[-1]
        knots = self.knots[self.knots < end]
        grid = np.union1d(self.t, knots)
        self.grid = grid
        self.take = np.isin(grid, self.t)
        idx = np.searchsorted(self.knots, grid[:-1], side="right") - 1      # the torque sample held on each interval
        self.torque = self.levels[np.clip(idx, 0, None)]

    def params(self, values: NDArray[np.float64]) -> ArmParameters:
        return _parameters_at(self.p0, dict(zip(self.names, map(float, values))))

    def model_at(self, values: NDArray[np.float64]) -> ArmModel:
        m = self.model
        return ArmModel(self.params(values), m.modes, m.formulation, nodes=m.nodes, basis=m.requested_basis)

    def evaluate(self, values: NDArray[np.float64], scale: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """The model's recorded outputs at ``values``, shape (n_outputs, n), and their derivatives in the scaled
        unknowns (values / scale), shape (n_outputs, n, k)."""
        if time.perf_counter() > self.deadline:
            raise _Stop
        Y, dY = self.sens.evaluate(np.asarray(values, dtype=float), self.grid, self.torque, self.take, self.x0)
        self.evaluations += 1
        return Y, dY * scale[None, None, :]


def identify(model: ArmModel, recording: Recording, parameters: Sequence[str] = ("rigidity", "tip_mass"), *,
             initial: Mapping[str, float] | None = None, x0: ArrayLike | None = None, rtol: float = 1e-8,
             atol: float = 1e-10, max_iterations: int = 30, max_time: float = math.inf,
             truncation_modes: int = TRUNCATION_MODES, aliased_modes: bool = True) -> IdentificationResult:
    """Fit physical parameters of the nonlinear model to a recording (weighted nonlinear least squares).

    Parameters
    ----------
    model : ArmModel
        The fit model: its modes, formulation and basis rule, and the values of every parameter not fitted (and
        the starting values of those fitted, unless ``initial``). Formulation ``"derived"``.
    recording : Recording
        From :func:`~armocp.identification.read_recording` or :meth:`Recording.from_arrays`. Every output it holds
        is fitted; base outputs need a compliant base.
    parameters : sequence of str
        The parameters to fit, from :data:`IDENTIFIABLE`: ``rigidity`` (EI factor), ``mass_per_length`` (factor),
        ``tip_mass`` [kg], ``tip_inertia`` [kg m^2], ``damping_ratio``, ``base_stiffness`` (factor),
        ``base_stiffness_x``, ``base_stiffness_y`` [N/m] (not the factor with these two).
    initial : mapping of str to float, optional
        Starting values by name (default the model's own: factor 1, its payload, damping, K_X, K_Y).
    x0 : array, shape (model.n_states,), optional
        The state at the first sample (default at rest).
    rtol, atol : float
        Tolerances of the simulations (CVODES), > 0.
    max_iterations : int
        Levenberg-Marquardt iterations, >= 1.
    max_time : float
        Wall-clock limit of the whole fit [s], > 0 (inf: none); reached, the last iterate comes back with
        ``status="time_limit"``.
    truncation_modes : int
        The truncation check, >= 0 (0: none): at the fit model's answer the model with this many more modes (the
        mode numbers above its highest, the same basis rule and formulation; and further ones, ``aliased_modes``)
        is simulated without sensitivities (an ArmModel at the answer), and one Gauss-Newton
        step on its residuals (on the fit model's Jacobian where the fit model explains the recording down to its
        given noise, else verified by a second step or on the richer model's own sensitivities) gives the values
        reported; the step is the
        truncation term, its outer product added to the noise's covariance (``covariance_noise`` apart).
    aliased_modes : bool
        With the truncation check, its model also holds every mode up to the first whose clamped frequency (at the
        fitted values) exceeds the outputs' sampling frequency 2 pi / h (h the median sample interval; at most
        ``ALIAS_MODES`` (10) mode numbers above the fit model's highest): a mode near the sampling frequency rings
        between the samples after each step of the held torque and appears at the samples near the arm's own low
        frequencies (docs: the guide's truncation check). False: the ``truncation_modes`` alone.

    Returns
    -------
    IdentificationResult
        A failure (not converged, not identifiable, time limit, integrator failure) comes back with its status,
        a message and the last iterate, not as an exception.

    Raises
    ------
    InvalidArgument
        An unknown or repeated parameter, base parameters or base outputs on a rigid base, both the base
        stiffness factor and K_X or K_Y, a starting value outside its range, too few samples
        (:data:`MIN_SAMPLES_PER_PARAMETER` per parameter, 20 at least), an ``x0`` of the wrong shape, the
        printed formulation.
    InvalidType
        ``model`` not an ArmModel, ``recording`` not a Recording.

    Examples
    --------
    >>> rec = read_recording("trajectory.csv")                                   # doctest: +SKIP
    >>> fit = identify(ArmModel(ArmParameters.paper(), modes=(1, 2, 3)), rec)    # doctest: +SKIP
    >>> fit.value("rigidity"), fit.intervals                                     # doctest: +SKIP
    """
    wall0, cpu0 = time.perf_counter(), time.process_time()
    model = _validate.instance("model", model, ArmModel)
    recording = _validate.instance("recording", recording, Recording)
    if model.formulation != "derived":
        raise InvalidArgument(f"model has formulation={model.formulation!r}; allowed: 'derived' (the fit changes "
                              "parameters that the printed one-mode equations fix)")
    if isinstance(parameters, str):
        parameters = tuple(p.strip() for p in parameters.split(",") if p.strip())
    names = tuple(parameters)
    if not names:
        raise InvalidArgument("parameters=() is empty; allowed: one or more of " + ", ".join(IDENTIFIABLE))
    for name in names:
        if name not in IDENTIFIABLE:
            raise InvalidArgument(f"parameters has {name!r}{_validate.suggestion(name, list(IDENTIFIABLE))}; "
                                  f"allowed: {', '.join(IDENTIFIABLE)}")
        if names.count(name) > 1:
            raise InvalidArgument(f"parameters has {name!r} twice; allowed: each once")
    p0 = model.params
    if model.rigid_base:
        base = [n for n in names if n in _BASE]
        if base:
            raise InvalidArgument(f"parameters has {base[0]!r} on a rigid base (S1 = S2 = inf); allowed without a "
                                  "base: " + ", ".join(n for n in IDENTIFIABLE if n not in _BASE))
        bad = [k for k in recording.outputs if k in ("base_X", "base_Y")]
        if bad:
            raise InvalidArgument(f"{recording.source}: column {bad[0]!r} is no output of a model on a rigid base "
                                  "(S1 = S2 = inf); allowed: a compliant base, or a recording without base columns")
    if "base_stiffness" in names and ({"base_stiffness_x", "base_stiffness_y"} & set(names)):
        raise InvalidArgument("parameters has 'base_stiffness' with 'base_stiffness_x'/'base_stiffness_y'; allowed: "
                              "the factor on both, or K_X and K_Y themselves, not both kinds")
    k = len(names)
    need = max(20, MIN_SAMPLES_PER_PARAMETER * k)
    if recording.n_samples < need:
        raise InvalidArgument(f"{recording.source}: {recording.n_samples} samples for {k} parameter(s) "
                              f"({', '.join(names)}); allowed: at least {need} ({MIN_SAMPLES_PER_PARAMETER} per "
                              "parameter, 20 at least)")
    initial = dict(initial or {})
    for key in initial:
        if key not in names:
            raise InvalidArgument(f"initial has {key!r}, which is not fitted; allowed: {', '.join(names)}")
    start = np.empty(k)
    for i, name in enumerate(names):
        lo, hi = _BOUNDS[name]
        value = initial.get(name, _nominal(p0, name))
        start[i] = _validate.real(f"initial[{name!r}]", value, low=lo, high=hi, unit=IDENTIFIABLE[name][0])
    x0v = np.zeros(model.n_states) if x0 is None else np.asarray(x0, dtype=float).ravel()
    if x0v.shape != (model.n_states,) or not np.all(np.isfinite(x0v)):
        raise InvalidArgument(f"x0 must be finite with shape ({model.n_states},) ordered as {model.state_names}")
    rtol, atol = _validate.positive("rtol", rtol), _validate.positive("atol", atol)
    max_iterations = _validate.integer("max_iterations", max_iterations, low=1)
    max_time = _validate.positive("max_time", max_time, unit="s", allow_inf=True)
    truncation_modes = _validate.integer("truncation_modes", truncation_modes, low=0, high=20)
    aliased_modes = _validate.flag("aliased_modes", aliased_modes)

    fit = _Fit(model, recording, names, x0v, rtol, atol, wall0 + max_time)
    scale = np.array([_scale(p0, n, v) for n, v in zip(names, start)])
    lo = np.array([_BOUNDS[n][0] for n in names]) / scale
    hi = np.array([_BOUNDS[n][1] for n in names]) / scale
    given = {k2: recording.noise.get(k2) for k2 in fit.outputs}
    estimate = np.array([given[k2] is None for k2 in fit.outputs])
    sigma = np.array([given[k2] if given[k2] is not None else 1.0 for k2 in fit.outputs])   # estimated: below
    N = recording.n_samples
    z = start / scale
    status, message, iterations = "success", "", 0
    Y = S = None
    cov_w = np.full((k, k), np.inf)
    # windows: the first sixteenth of the recording, an eighth, a quarter, then all of it (each fit starting from the
    # last): a short window keeps the start's phase error small where a wrong frequency would land in a local minimum
    windows = [n for n in (N // d for d in _WINDOWS) if n >= max(need, 40)] + [N]
    try:
        for w, n in enumerate(windows):
            fit.window(n)
            last = w == len(windows) - 1
            dof = max(1.0, n - k / len(fit.outputs))
            Y, S = fit.evaluate(z * scale, scale)
            lam = 1e-4
            converged = False
            limit = iterations + (max_iterations if last else max(3, max_iterations // 4))
            while not converged:
                if iterations >= limit:
                    if last:
                        status, message = "not_converged", f"max_iterations={max_iterations} reached"
                    break
                iterations += 1
                R = fit.Y - Y
                if estimate.any():     # the weights from the residuals at the current iterate (iteratively reweighted)
                    sigma = np.where(estimate, np.sqrt(np.sum(R**2, axis=1) / dof), sigma)
                    sigma = np.maximum(sigma, 1e-300)
                r = (R / sigma[:, None]).ravel()
                J = -(S / sigma[:, None, None]).reshape(-1, k)
                A, g = J.T @ J, J.T @ r
                cost = float(r @ r)
                try:
                    cov_w = np.linalg.inv(A)
                except np.linalg.LinAlgError:
                    cov_w = np.full((k, k), np.inf)
                sd = np.sqrt(np.clip(np.diag(cov_w), 0.0, None))
                tol = STEP_TOLERANCE if last else WINDOW_TOLERANCE
                try:             # converged where the Gauss-Newton step is below tol standard deviations: no trial
                    gn = _bounded_step(A, g, z, lo, hi)
                except np.linalg.LinAlgError:
                    gn = np.full(k, np.nan)
                if np.all(np.isfinite(sd)) and np.all(np.isfinite(gn)) and np.all(np.abs(gn) <= tol * sd):
                    if not last:       # the next window starts from the step's end (it simulates there)
                        z = z + gn
                    converged = True
                    break
                if (last and truncation_modes and np.all(np.isfinite(sd)) and np.all(np.isfinite(gn))
                        and np.all(np.abs(gn) <= LAST_STEP * sd)):
                    # a step of a few standard deviations, where the model is linear to far below the noise: taken
                    # without simulating the fit model again (the truncation check simulates there), its outputs
                    # linearised, its Jacobian and the noise's covariance the last simulated iterate's (not in the
                    # windows before: on the test_cli_round_trip recording, one mode, that lands in another minimum)
                    z, Y = z + gn, Y + S @ gn
                    converged = True
                    break
                while True:
                    try:
                        dz = _bounded_step(A + lam * np.diag(np.diag(A)), g, z, lo, hi)
                    except np.linalg.LinAlgError:
                        dz = np.full(k, np.nan)
                    if not np.all(np.isfinite(dz)):
                        lam *= 10.0
                    else:
                        z_new = z + dz
                        try:
                            Y_new, S_new = fit.evaluate(z_new * scale, scale)
                            cost_new = float(np.sum(((fit.Y - Y_new) / sigma[:, None]) ** 2))
                        except IntegrationError:
                            cost_new = math.inf
                        if cost_new <= cost:
                            lam = max(lam / 10.0, 1e-9)
                            break
                        lam *= 10.0
                    if lam > 1e10:
                        if last:
                            status, message = "not_converged", ("no step lowers the residuals (Levenberg-Marquardt "
                                                                "damping 1e10)")
                        break
                if lam > 1e10:
                    break
                z, Y, S = z_new, Y_new, S_new
        if status == "success" and estimate.any():
            sigma = np.where(estimate, np.sqrt(np.sum((fit.Y - Y) ** 2, axis=1) / dof), sigma)
    except _Stop:
        status, message = "time_limit", f"stopped at max_time={max_time:g} s"
    except IntegrationError as err:
        status, message = "integrator_failure", f"the model could not be integrated at an iterate: {err}"
    values = z * scale
    if Y is None:
        Y = np.full_like(fit.Y, np.nan)
    cov = np.full((k, k), math.inf)
    std = np.full(k, math.inf)
    if status == "success" and S is not None:
        J = -(S / sigma[:, None, None]).reshape(-1, k)
        try:
            cov = np.linalg.inv(J.T @ J) * np.outer(scale, scale)
            std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        except np.linalg.LinAlgError:
            pass
        if not np.all(np.isfinite(std)) or np.any(std > scale):
            status = "not_identifiable"
            worst = names[int(np.argmax(np.where(np.isfinite(std), std / scale, np.inf)))]
            message = (f"the recording does not determine {worst!r} (one standard deviation above its scale, or a "
                       "singular normal matrix): fit fewer parameters, or record more of the motion")
        else:
            message = f"converged in {iterations} iterations"
    bounded = [(n, b, s0) for n, v, s0 in zip(names, values, start) for b in _BOUNDS[n]
               if math.isfinite(b) and v != s0 and math.isclose(v, b, rel_tol=1e-9, abs_tol=1e-15)]
    if bounded:
        h = float(np.median(np.diff(recording.t)))
        message += "; " + ", ".join(f"{n} ran to its bound {b:g} {IDENTIFIABLE[n][0]} (from {s0:g})".replace(" - ", " ")
                                    for n, b, s0 in bounded)
        message += (": its interval is not a confidence interval at a bound (the fit would go past it: the model "
                    "lacks what the recording holds, or the truth is at the bound)" if status == "success" else
                    ": the recording barely determines it" + (
            f" (a base stiffness acts through the base modes: those near or above the outputs' Nyquist frequency "
            f"pi/h = {math.pi / h:.0f} rad/s are not seen, and no base_X/base_Y column is recorded)"
            if any(n in _BASE for n, _, _ in bounded) and not {"base_X", "base_Y"} & set(fit.outputs) else "")
            + "; fit it fixed at a known value, start nearer the truth (initial), or record what it moves")
    fit_values, cov_noise, std_noise = values.copy(), cov, std
    delta = np.zeros(k)
    rich_modes: tuple[int, ...] = ()
    if status == "success" and truncation_modes:
        rich_modes = _check_modes(model, fit.params(values), truncation_modes,
                                  float(np.median(np.diff(recording.t))) if aliased_modes else math.inf)
        try:
            close = bool(not estimate.any() and np.all(np.sqrt(np.mean(((fit.Y - Y) / sigma[:, None]) ** 2, axis=1))
                                                         <= MISFIT))
            delta = _truncation(model, rich_modes, recording, fit, names, x0v, rtol, atol, wall0 + max_time, values, scale,
                                sigma, S, std, close)
        except _Stop:
            status, message = "time_limit", f"stopped at max_time={max_time:g} s in the truncation check"
        except (IntegrationError, np.linalg.LinAlgError) as err:
            status, message = "integrator_failure", f"the truncation check's model (modes {rich_modes}) failed: {err}"
        else:
            values = np.clip(values + delta, [_BOUNDS[n][0] for n in names], [_BOUNDS[n][1] for n in names])
            delta = values - fit_values
            cov = cov_noise + np.outer(delta, delta)
            std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
            message += (f"; truncation check on modes {rich_modes}: the estimates changed by "
                        + ", ".join(f"{n} {d:.3g}" for n, d in zip(names, delta)) + " (values: the richer model's)")
    Yfit = Y
    fit.sigma = sigma
    residuals = {k2: fit.Y[j] - Yfit[j] for j, k2 in enumerate(fit.outputs)}
    rms = {k2: float(np.sqrt(np.mean((residuals[k2] / fit.sigma[j]) ** 2))) for j, k2 in enumerate(fit.outputs)}
    fitted_params = fit.params(values)
    units = tuple(IDENTIFIABLE[n][0] for n in names)
    intervals = np.column_stack([values - CONFIDENCE_FACTOR * std, values + CONFIDENCE_FACTOR * std])
    text = ", ".join(f"{n} {v:.6g} +- {s:.2g} {u}".rstrip(" -") for n, v, s, u in zip(names, values, std, units))
    misfit = [f"{k2} {rms[k2]:.2f}" for j, k2 in enumerate(fit.outputs) if not estimate[j] and rms[k2] > MISFIT]
    if misfit:
        message += ("; " if message else "") + (
            f"the residuals' rms over the given noise is {', '.join(misfit)}: the model's own error (its modes, its "
            "basis, what the recording holds that it does not) is larger than the noise, and the intervals do not "
            "hold it")
    message = (f"{text} from {recording.n_samples} samples of {', '.join(fit.outputs)} "
               f"({status}{': ' + message if message else ''})")
    return IdentificationResult(
        names=names, units=units, values=values, std=std, intervals=intervals, covariance=cov, initial=start,
        parameters=fitted_params, model=fit.model_at(values), noise=dict(zip(fit.outputs, map(float, fit.sigma))),
        noise_estimated={k2: bool(e) for k2, e in zip(fit.outputs, estimate)}, residuals=residuals,
        fitted={k2: Yfit[j] for j, k2 in enumerate(fit.outputs)}, rms=rms, t=recording.t.copy(), status=status,
        message=message, iterations=iterations, evaluations=fit.evaluations,
        wall_time=time.perf_counter() - wall0, cpu_time=time.process_time() - cpu0, source=recording.source,
        covariance_noise=cov_noise, std_noise=std_noise, truncation=delta, truncation_model_modes=rich_modes,
        fit_model_values=fit_values)


def _check_modes(model: ArmModel, values: ArmParameters, extra: int, h: float) -> tuple[int, ...]:
    """The truncation check's modes: the fit model's, the ``extra`` mode numbers above its highest, then the next
    ones up to the first whose clamped frequency (the payload's own, at the fitted ``values``) exceeds the
    outputs' sampling frequency 2 pi / h [rad/s] (h inf: none), at most ``ALIAS_MODES`` (10) above the fit model's
    highest.

    A mode above the Nyquist frequency pi / h still rings between the samples after each step of the held torque,
    and at the samples that ringing is a slow oscillation at its alias |omega - 2 pi / h| (the sampled pole
    exp((-zeta omega + i omega) h)), decaying at zeta omega: a mode near the sampling frequency appears among the
    arm's own low frequencies, where a fit model without it takes it for their damping (measured on
    bench_identify's damping2 case, noise-free: mode 10 at 1291 rad/s, h = 5 ms, alias 34 rad/s, moved the damping
    ratio of fit models of modes 1-5, 1-7 and 1-9 by +2.1-2.2 of its noise's standard deviations; modes 1-5 and 10,
    +0.15; h = 4.5 or 5.5 ms, modes 1-5, +0.4-0.5)."""
    from ..payload_modes import payload_mode_shape

    top = max(model.modes)
    modes = tuple(model.modes) + tuple(range(top + 1, top + 1 + extra))
    mu, j = values.tip_mass / values.arm_mass, values.tip_inertia / (values.arm_mass * values.length**2)
    limit = 2.0 * math.pi / h
    frequency = lambda n: values.beta * payload_mode_shape(n, mu, j).p ** 2      # noqa: E731  [rad/s]
    while frequency(modes[-1]) <= limit and modes[-1] < top + ALIAS_MODES:
        modes += (modes[-1] + 1,)
    return modes


def _held_outputs(model: ArmModel, fit: _Fit, x0: NDArray[np.float64], rtol: float,
                  atol: float) -> NDArray[np.float64]:
    """The recorded outputs of ``model`` (a plain ArmModel: the truncation check's, at one set of values) on
    ``fit``'s grid, the torque held, from ``x0``: shape (n_outputs, n). One CVODES integration over the grid with
    the torque a piecewise-constant input (restarted where it jumps, as :class:`.sensitivity.Sensitivities`
    integrates), the Newton matrix the arm's at rest (:func:`armocp._newton.rest_jacobian_ode`)."""
    import casadi as ca

    from .._newton import rest_jacobian_ode, value_ode
    from .._quiet import captured_stderr

    if time.perf_counter() > fit.deadline:
        raise _Stop
    x, T, ts = ca.MX.sym("x", model.n_states), ca.MX.sym("T"), ca.MX.sym("t")
    # "zero": an event function, so that CVODES restarts where the held torque jumps
    dae = {"x": x, "t": ts, "u": T, "ode": rest_jacobian_ode(model, x, T, value_ode(model)[0]), "zero": 1 + 0 * ts}
    grid = fit.grid
    with captured_stderr():
        F = ca.integrator("truncation_check", "cvodes", dae, 0.0, [float(v) for v in grid[1:]],
                          {"reltol": rtol, "abstol": atol, "max_num_steps": 200_000})
        try:
            xf = np.array(F(x0=x0, u=np.asarray(fit.torque, dtype=float).reshape(1, -1))["xf"])
        except RuntimeError as err:
            raise IntegrationError(f"cvodes (the truncation check's model, modes {model.modes}) failed: "
                                   f"{str(err).strip().splitlines()[-1] if str(err).strip() else 'failure'}",
                                   float("nan"), None) from None
    X = np.hstack([np.asarray(x0, dtype=float)[:, None], xf])[:, fit.take]
    rows = [model.output_names.index(o) for o in fit.outputs]
    return np.array(model.outputs.map(X.shape[1])(X))[rows]


def _truncation(model: ArmModel, modes: tuple[int, ...], rec: Recording, fit: _Fit, names: tuple[str, ...],
                x0: NDArray[np.float64], rtol: float, atol: float, deadline: float, values: NDArray[np.float64],
                scale: NDArray[np.float64],
                sigma: NDArray[np.float64], S: NDArray[np.float64], std: NDArray[np.float64],
                close: bool) -> NDArray[np.float64]:
    """The Gauss-Newton step from ``values`` on the residuals of the model in ``modes`` (the same weights): the
    truncation term.

    The richer model is simulated without its sensitivities and the step taken with the fit model's Jacobian
    ``S`` at ``values`` (scaled unknowns). Where the fit model explains the recording down to its given noise
    (``close``: every output's residual rms over its noise at most :data:`MISFIT`) the two models, and so their
    Jacobians, differ by less than the noise, and that step is the answer (measured on bench_identify's ei1.2
    case, steps of 1-1.5 std: a second step moved the estimates by 0.001-0.003 std). Otherwise a second such step
    from there (held in the parameters' ranges) measures how far the two Jacobians differ (it is the first one's
    error, to first order); where it
    moves no parameter by more than :data:`CHORD` of the first step (or of the noise's standard deviation ``std``;
    a parameter held at its bound and pushed past it again aside)
    the two steps are the answer, else the step is taken again from ``values`` on the richer model's own
    sensitivities."""
    rich = ArmModel(model.params, modes, model.formulation, basis=model.requested_basis)
    x0r = np.zeros(rich.n_states)
    for i, name in enumerate(model.state_names):
        x0r[rich.state_names.index(name)] = x0[i]
    J = -(S / sigma[:, None, None]).reshape(-1, len(names))

    def residuals(at: NDArray[np.float64]) -> NDArray[np.float64]:
        # a plain ArmModel at these values (the model family's member there: its payload's own modes with basis
        # "auto"), simulated without sensitivities
        at_model = ArmModel(_parameters_at(model.params, dict(zip(names, map(float, at)))), modes, model.formulation,
                            nodes=rich.nodes, basis=model.requested_basis)
        Y = _held_outputs(at_model, fit, x0r, rtol, atol)
        return ((fit.Y - Y) / sigma[:, None]).ravel()

    # each step held in the parameters' ranges, a parameter at its bound that the step pushes past it held there and
    # the step solved for the others (_bounded_step: a tip mass fitted at 0)
    lo, hi = np.array([_BOUNDS[n][0] for n in names]), np.array([_BOUNDS[n][1] for n in names])

    def step(at: NDArray[np.float64], J: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
        return _bounded_step(J.T @ J, J.T @ r, at / scale, lo / scale, hi / scale) * scale

    r = residuals(values)
    first = step(values, J, r)
    if close:
        return first
    mid = values + first
    second = step(mid, J, residuals(mid))
    # a parameter held at its bound whose second step pushes past it again stays there: not a measure of the
    # Jacobians' difference
    held = ((mid <= lo) & (second <= 0)) | ((mid >= hi) & (second >= 0))
    if np.all(held | (np.abs(second) <= CHORD * np.maximum(np.abs(first), std))):
        return mid - values + second
    own = _Fit(rich, rec, names, x0r, rtol, atol, deadline)
    _, Sr = own.evaluate(values, scale)
    return step(values, -(Sr / sigma[:, None, None]).reshape(-1, len(names)), r)
