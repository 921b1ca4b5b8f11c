"""The rest-to-rest problem re-designed from a fit, held at rest over the fitted damping's uncertainty.

A torque designed to stop the arm at the fitted damping ratio alone is sensitive to it: the damping acts during the
whole manoeuvre, on the vibration the manoeuvre itself excites, so an error in it moves the state at the end by
about that error times omega T times that vibration (measured on the benchmark's payload of two arm masses, five
design modes, a true plant of eleven modes: designed at the true parameters 0.15 um after the manoeuvre, at a
damping ratio 0.2 % high 2.3 um, undamped 2 mm). :func:`redesign_problem` holds the torque at rest on two more models
too, at the fitted damping ratio -+ :data:`DAMPING_MARGIN` (or -+ three of its standard deviations, if wider):
the end state's first and second derivatives in the damping then vanish (:class:`~armocp.ocp.RestToRest`'s
``robust_models``, its worst-case measure).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from .. import _validate
from ..model import ArmModel
from .fit import IdentificationResult

if TYPE_CHECKING:
    from ..ocp import RestToRest

__all__ = ["redesign_problem", "robust_damping_ratios", "DAMPING_MARGIN", "DAMPING_STDS"]

#: the robust models' damping ratios: the fitted one times 1 -+ this (at least)
DAMPING_MARGIN = 0.02
#: ... or -+ this many of its standard deviations, if wider
DAMPING_STDS = 3.0


def redesign_problem(fit: IdentificationResult, angle: float, duration: float, *, modes: Sequence[int] | None = None,
                     robust: bool = True) -> RestToRest:
    """The rest-to-rest problem on the identified arm.

    Parameters
    ----------
    fit : IdentificationResult
        The fit (its ``parameters``; its damping ratio's standard deviation when it fitted ``damping_ratio``).
    angle : float
        The manoeuvre's hub angle [rad].
    duration : float
        Its duration [s], > 0.
    modes : sequence of int, optional
        The design model's modes (default the fit model's).
    robust : bool
        Hold the torque at rest at the fitted damping ratio -+ the margin too (when the arm is damped).

    Returns
    -------
    RestToRest
        On the identified arm (the fit model's formulation and basis rule), with ``robust_models`` at the damping
        ratios ``zeta (1 -+ max(DAMPING_MARGIN, DAMPING_STDS std / zeta))`` (the lower one clipped at 0).
    """
    from ..ocp import RestToRest

    fit = _validate.instance("fit", fit, IdentificationResult)
    m = fit.model
    modes = tuple(m.modes) if modes is None else tuple(modes)
    p = fit.parameters
    mk = lambda params: ArmModel(params, modes, m.formulation, basis=m.requested_basis)  # noqa: E731
    extra = tuple(mk(p.replace(damping_ratio=z)) for z in robust_damping_ratios(fit)) if robust else ()
    return RestToRest(mk(p), angle, duration, robust_models=extra)


def robust_damping_ratios(fit: IdentificationResult) -> tuple[float, ...]:
    """The damping ratios of :func:`redesign_problem`'s robust models (the identified problem file's ``[robust]
    damping_ratios``): ``zeta (1 -+ max(DAMPING_MARGIN, DAMPING_STDS std / zeta))``, the lower one clipped at 0;
    none for an undamped fit.

    Parameters
    ----------
    fit : IdentificationResult

    Returns
    -------
    tuple of float
        The lower and the upper ratio, or empty.
    """
    fit = _validate.instance("fit", fit, IdentificationResult)
    zeta = fit.parameters.damping_ratio
    if zeta <= 0.0:
        return ()
    half = DAMPING_MARGIN * zeta
    if "damping_ratio" in fit.names:
        half = max(half, DAMPING_STDS * float(fit.std[fit.names.index("damping_ratio")]))
    return (max(0.0, zeta - half), zeta + half)
