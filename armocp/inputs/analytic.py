"""Torques given by a formula: the sinusoid (and the paper's cycloidal positioning torque), a constant."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .. import _validate
from ..errors import InvalidType
from .base import TorqueInput

__all__ = ["SinusoidalTorque", "cycloidal_torque", "ConstantTorque"]


class SinusoidalTorque(TorqueInput):
    """T(t) = amplitude sin(2 pi t / duration) for 0 <= t < duration, 0 otherwise.

    Parameters
    ----------
    amplitude : float
        Peak torque [N m].
    duration : float
        Length of the manoeuvre [s], > 0.

    Raises
    ------
    InvalidArgument
        ``amplitude`` not finite, or ``duration`` not finite and > 0.
    """

    def __init__(self, amplitude: float, duration: float) -> None:
        self.amplitude = _validate.real("amplitude", amplitude, unit="N m")
        self.duration = _validate.positive("duration", duration, unit="s")
        self.breakpoints = np.array([0.0, self.duration])

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        on = (t >= 0.0) & (t < self.duration)
        return np.where(on, self.amplitude * np.sin(2.0 * np.pi * t / self.duration), 0.0)

    def expression(self, t: ca.SX | ca.MX) -> ca.SX | ca.MX:
        on = ca.logic_and(t >= 0.0, t < self.duration)
        return ca.if_else(on, self.amplitude * ca.sin(2.0 * math.pi / self.duration * t), 0.0)

    n_piece_parameters = 1   # on (1) or off (0)

    def piece_expression(self, t: ca.SX | ca.MX, c: ca.SX | ca.MX) -> ca.SX | ca.MX:
        return c[0] * self.amplitude * ca.sin(2.0 * math.pi / self.duration * t)

    def piece_parameters(self, t0: float, t1: float) -> NDArray[np.float64]:
        mid = 0.5 * (t0 + t1)
        return np.array([1.0 if 0.0 <= mid < self.duration else 0.0])

    def __repr__(self) -> str:
        return f"SinusoidalTorque(amplitude={self.amplitude:.6g} N m, duration={self.duration:g} s)"


def cycloidal_torque(model: object, angle: float, duration: float) -> SinusoidalTorque:
    """The paper's inverse-dynamics positioning torque for the rigid-body inertia.

    theta follows the cycloidal profile theta(t) = angle (t/tau - sin(2 pi t/tau)/(2 pi)), which
    starts and ends at rest; T = J theta'' with J the polar inertia of hub and straight arm
    (``params.rigid_inertia``), so T = J angle (2 pi / tau^2) sin(2 pi t / tau), zero after tau.

    Parameters
    ----------
    model : ArmModel or ArmParameters
        Its ``rigid_inertia`` J [kg m^2] scales the torque.
    angle : float
        Rotation [rad].
    duration : float
        Manoeuvre time tau [s].

    Returns
    -------
    SinusoidalTorque
        Amplitude J angle 2 pi / tau^2 [N m], on [0, tau).

    Raises
    ------
    InvalidType
        ``model`` is neither an ArmModel nor ArmParameters.
    InvalidArgument
        ``angle`` not finite, or ``duration`` not finite and > 0.
    """
    params = getattr(model, "params", model)
    inertia = getattr(params, "rigid_inertia", None)
    if inertia is None:
        raise InvalidType(f"model must be an ArmModel or ArmParameters, got {type(model).__name__}")
    angle = _validate.real("angle", angle, unit="rad")
    duration = _validate.positive("duration", duration, unit="s")
    return SinusoidalTorque(inertia * angle * 2.0 * math.pi / duration**2, duration)


class ConstantTorque(TorqueInput):
    """T(t) = value for all t [N m].

    Parameters
    ----------
    value : float
        The torque [N m], finite.

    Raises
    ------
    InvalidArgument
        ``value`` is not finite.
    """

    def __init__(self, value: float) -> None:
        self.value = _validate.real("value", value, unit="N m")

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.full(t.shape, self.value)

    def expression(self, t: ca.SX | ca.MX) -> ca.SX | ca.MX:
        return self.value + 0 * t

    def __repr__(self) -> str:
        return f"ConstantTorque({self.value:g} N m)"
