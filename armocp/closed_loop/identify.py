"""The tip mass, EI and (optionally) the modal damping of the design model fitted to what a closed loop's sensors read
(least squares)."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from .. import _validate
from ..errors import InvalidArgument
from ..model import ArmModel
from ..parameters import ArmParameters
from .controller import TrackingController, _model_like, design_linear_model
from .loop import ClosedLoopRun

__all__ = ["Identification", "identify_arm"]



#: the scale of the modal damping ratio in the fit: its unknown is 1 + zeta / DAMPING_SCALE, and a standard deviation
#: above it is "not identifiable"
DAMPING_SCALE = 0.01


def _payload(design: ArmParameters, tip_mass: float, rigidity: float, damping: float | None = None) -> ArmParameters:
    """The design's parameters with the tip mass ``tip_mass`` (J_t scaled with it), EI x ``rigidity`` and, unless None,
    the modal damping ratio ``damping``."""
    m0 = design.tip_mass
    inertia = design.tip_inertia * (tip_mass / m0) if m0 > 0 else design.tip_inertia
    params = design.replace(tip_mass=tip_mass, tip_inertia=inertia).with_rigidity_error(rigidity)
    return params if damping is None else params.replace(damping_ratio=damping)


def _linear_response(model: ArmModel, Ts: float, torque: NDArray, outputs: tuple[str, ...]) -> NDArray:
    """The named outputs of the zero-order-hold discretised design_linear_model from rest at the samples, torque held."""
    sys = design_linear_model(model)
    rows = [list(sys.output_labels).index(name) for name in outputs]
    dsys = control.c2d(sys, Ts, "zoh")
    A, B, C = np.asarray(dsys.A), np.asarray(dsys.B)[:, 0], np.asarray(dsys.C)[rows]
    x = np.zeros(A.shape[0])
    Y = np.empty((torque.size, len(rows)))
    for k, u in enumerate(torque):
        Y[k] = C @ x
        x = A @ x + B * u
    return Y


@dataclasses.dataclass(frozen=True)
class Identification:
    """The tip mass, EI and, when asked for, the modal damping fitted to a closed-loop run's measurements.

    Attributes
    ----------
    parameters : ArmParameters
        The design model's parameters with the identified tip mass (the tip inertia scaled with it,
        J_t / m_t kept), EI (at the same physical base stiffness) and, when fitted, damping ratio.
    tip_mass : float
        Identified tip mass [kg].
    rigidity_factor : float
        Identified EI over the design's EI [-].
    std : tuple of float
        One standard deviation of (tip_mass [kg], rigidity_factor [-]) from the fit's normal matrix
        with the sensors' noise (what the noise alone would leave; the model's own error is not in it).
    damping_ratio : float
        The modal damping ratio of ``parameters`` [-]: fitted with ``fit_damping``, else the design's.
    damping_ratio_std : float or None
        Its standard deviation [-] like ``std``'s; None when it was not fitted.
    rms : float
        Root mean square of the residuals in units of each sensor's noise standard deviation (1: the
        fit explains the measurements down to their noise).
    window : tuple of float
        The samples used, [t_first, t_last] [s].
    evaluations : int
        Model evaluations of the least-squares solver.
    status : str
        ``"success"``, ``"not_converged"`` (scipy's least squares stopped without converging) or
        ``"not_identifiable"`` (converged, but one standard deviation of the tip mass exceeds
        max(design tip mass, 0.1 arm mass), that of the EI factor exceeds 1 or, when fitted, that of the
        damping ratio exceeds ``DAMPING_SCALE`` (0.01), or one is not finite: the window does not determine them).
    message : str
        For a person.
    """

    parameters: ArmParameters
    tip_mass: float
    rigidity_factor: float
    std: tuple[float, float]
    damping_ratio: float
    damping_ratio_std: float | None
    rms: float
    window: tuple[float, float]
    evaluations: int
    status: str
    message: str

    @property
    def success(self) -> bool:
        """``status == "success"``."""
        return self.status == "success"


def identify_arm(run: ClosedLoopRun, controller: TrackingController, *, t_last: float | None = None,
                 fit_damping: bool = False) -> Identification:
    """Fit the tip mass and EI (and the modal damping) of the controller's design model to a run's measurements.

    The model of the fit is the controller's: the free-hub linearisation at rest of its design model
    (:func:`~armocp.closed_loop.design_linear_model`, base residualised), zero-order hold at the run's
    sample time, driven by the motor torque the run applied (an external disturbance is not known to
    the fit), started at rest; its hub angle and root moment are compared with what the controller's
    sensors read, each residual divided by that sensor's noise standard deviation (least squares). Two
    parameters: the tip mass m_t (the tip inertia J_t scaled with it) and the factor on EI (the physical
    base stiffness kept); with ``fit_damping`` a third, the modal damping ratio of every mode
    (``ArmParameters.damping_ratio``), which the design model may lack or have wrong. Fitted by
    ``scipy.optimize.least_squares`` (trust region, bounds m_t >= 0, 0.2 <= EI factor <= 5,
    0 <= damping ratio <= 0.5). The linearisation is at rest: the fit is meant for the first seconds of a
    manoeuvre at moderate speed (centrifugal stiffening ~ hub speed^2 / first frequency^2).

    Parameters
    ----------
    run : ClosedLoopRun
        A run from rest at t = 0 (:func:`~armocp.closed_loop.simulate_closed_loop`), with noise or without.
    controller : TrackingController
        Gives the design model, the sensors and their noise standard deviations.
    t_last : float, optional
        Use the samples up to this time [s] (default: all of them); at least 20 samples.
    fit_damping : bool
        Fit the modal damping ratio too (default: keep the design model's).

    Returns
    -------
    Identification

    Raises
    ------
    InvalidArgument
        A run that does not start at t = 0, a sample time other than the controller's, fewer than 20
        samples, non-finite measurements.
    """
    run = _validate.instance("run", run, ClosedLoopRun)
    controller = _validate.instance("controller", controller, TrackingController)
    fit_damping = _validate.flag("fit_damping", fit_damping)
    if abs(run.t[0]) > 1e-12:
        raise InvalidArgument(f"run starts at t = {run.t[0]:g} s; allowed: a run from rest at t = 0")
    if np.any(run.x[:, 0] != 0.0):
        moving = [name for name, v in zip(run.state_names, run.x[:, 0]) if v != 0.0]
        raise InvalidArgument(f"run does not start from rest ({', '.join(moving)} nonzero at t = 0); allowed: a run "
                              f"from rest, which the fit assumes")
    if not math.isclose(run.sample_time, controller.sample_time, rel_tol=1e-12):
        raise InvalidArgument(f"run has sample time {run.sample_time!r} s, the controller {controller.sample_time!r} s;"
                              " allowed: the same")
    last = run.t[-1] if t_last is None else _validate.positive("t_last", t_last, unit="s")
    n = int(np.searchsorted(run.t, last + 1e-9 * run.sample_time, side="right"))
    if n < 20:
        raise InvalidArgument(f"t_last={last!r} s leaves {n} samples; allowed: at least 20")
    sensors = controller.sensors
    sigma = np.array(controller.noise_std)
    y = np.column_stack([run.measurements[s][:n] for s in sensors])
    u = run.torque[:n]
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(u))):
        raise InvalidArgument("the run's measurements or torques are not finite")
    design = controller.model
    params = design.params
    m_scale = max(params.tip_mass, 0.1 * params.arm_mass)
    # the unknowns: 1 + m_t / m_scale, the EI factor and (fit_damping) 1 + zeta / DAMPING_SCALE. scipy's
    # finite-difference step is relative (diff_step |x|), so the mass and the damping enter shifted by one: at 0 (a
    # design without payload or damping, or the bound) the step stays 1e-5 of their scale, where on m_t / m_scale
    # itself it shrank to nothing and the mass could not leave zero
    scale = np.array([m_scale, 1.0, DAMPING_SCALE][:3 if fit_damping else 2])

    def parameters_of(w: NDArray) -> ArmParameters:
        damping = (w[2] - 1.0) * DAMPING_SCALE if fit_damping else None
        return _payload(params, (w[0] - 1.0) * m_scale, w[1], damping)

    def residual(w: NDArray) -> NDArray:
        model = _model_like(design, parameters_of(w))
        return ((y - _linear_response(model, run.sample_time, u, sensors)) / sigma).ravel(order="F")

    start = np.array([1.0 + params.tip_mass / m_scale, 1.0, 1.0 + params.damping_ratio / DAMPING_SCALE])
    low, high = np.array([1.0, 0.2, 1.0]), np.array([np.inf, 5.0, 1.0 + 0.5 / DAMPING_SCALE])
    k = scale.size
    fit = scipy.optimize.least_squares(residual, start[:k], bounds=(low[:k], high[:k]), diff_step=1e-5,
                                       x_scale=np.ones(k))
    J = fit.jac
    try:
        std = np.sqrt(np.diag(np.linalg.inv(J.T @ J))) * scale
    except np.linalg.LinAlgError:
        std = np.full(k, math.inf)
    identified = parameters_of(fit.x)
    tip_mass, factor = identified.tip_mass, float(fit.x[1])
    rms = float(np.sqrt(np.mean(fit.fun ** 2)))
    # the data determine no parameter to within its own scale (a singular or nearly singular normal matrix: too
    # short or too quiet a window, or sensors that do not see the payload)
    undetermined = not np.all(np.isfinite(std)) or np.any(std > scale)
    status = "not_converged" if not fit.success else "not_identifiable" if undetermined else "success"
    damping_std = float(std[2]) if fit_damping else None
    damped = (f", damping ratio {identified.damping_ratio:.3g} (+- {damping_std:.2g}; design {params.damping_ratio:g})"
              if fit_damping else "")
    message = (f"tip mass {tip_mass:.5g} kg (+- {std[0]:.2g}; design {params.tip_mass:.5g}), EI x {factor:.5f} "
               f"(+- {std[1]:.2g}){damped} from {n} samples of {', '.join(sensors)} over [0, {run.t[n - 1]:g}] s; "
               f"residual rms {rms:.3g} noise std; {fit.message.rstrip('.')}")
    return Identification(parameters=identified, tip_mass=tip_mass, rigidity_factor=factor,
                          std=(float(std[0]), float(std[1])), damping_ratio=identified.damping_ratio,
                          damping_ratio_std=damping_std, rms=rms, window=(0.0, float(run.t[n - 1])),
                          evaluations=int(fit.nfev), status=status, message=message)
