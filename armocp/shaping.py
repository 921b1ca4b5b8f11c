"""Input shapers (ZV, ZVD, ZVDD, extra-insensitive) designed on the model's first flexible mode.

A shaper is a train of impulses (amplitudes A_i summing to 1 at times t_i); the shaped torque is
sum A_i T(t - t_i). Designed on the linearised free-hub first mode at rest (frequency omega,
damping ratio zeta), it cancels that mode's residual vibration for the linear model; the nonlinear
model, the other modes and the base are measured by simulation.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _validate
from .errors import InvalidArgument
from .inputs import TorqueInput
from .model import ArmModel

__all__ = ["first_mode", "zv", "zvd", "zvdd", "ei", "ShapedTorque", "shaped_torque"]


def first_mode(model: ArmModel) -> tuple[float, float]:
    """(omega [rad/s], zeta) of the lowest flexible mode of the free-hub model at rest.

    Parameters
    ----------
    model : ArmModel
        Linearised at rest with a free hub (:func:`armocp.linearize`).

    Returns
    -------
    omega : float
        Undamped natural frequency [rad/s].
    zeta : float
        Damping ratio (dimensionless), >= 0.
    """
    from .linear import state_matrices
    lam = np.linalg.eigvals(state_matrices(model, 0.0, hub="free")[0])
    osc = lam[lam.imag > 1e-9 * max(1.0, np.abs(lam).max())]
    k = int(np.argmin(np.abs(osc)))
    wn = float(abs(osc[k]))
    return wn, max(0.0, float(-osc[k].real / wn))


def _damped(omega: float, zeta: float) -> tuple[float, float]:
    omega = _validate.positive("omega", omega, unit="rad/s")
    zeta = _validate.real("zeta", zeta, low=0.0, high=1.0, high_open=True)
    wd = omega * math.sqrt(1 - zeta**2)
    return math.pi / wd, math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))


def zv(omega: float, zeta: float = 0.0) -> tuple[NDArray, NDArray]:
    """Zero-vibration shaper: amplitudes (1, K)/(1 + K) at times (0, pi/omega_d).

    Parameters
    ----------
    omega : float
        Natural frequency of the mode to cancel [rad/s], > 0.
    zeta : float
        Its damping ratio, in [0, 1).

    Returns
    -------
    amplitudes : ndarray, shape (2,)
        Impulse amplitudes (dimensionless), summing to 1.
    times : ndarray, shape (2,)
        Impulse times [s], the first at 0.

    Raises
    ------
    InvalidArgument
        ``omega`` not finite and > 0, or ``zeta`` not in [0, 1).
    """
    half, K = _damped(omega, zeta)
    A = np.array([1.0, K]) / (1.0 + K)
    return A, np.array([0.0, half])


def zvd(omega: float, zeta: float = 0.0) -> tuple[NDArray, NDArray]:
    """Zero-vibration-derivative shaper: (1, 2K, K^2)/(1 + K)^2 at (0, pi/omega_d, 2 pi/omega_d).

    Parameters
    ----------
    omega : float
        Natural frequency of the mode to cancel [rad/s], > 0.
    zeta : float
        Its damping ratio, in [0, 1).

    Returns
    -------
    amplitudes : ndarray, shape (3,)
        Impulse amplitudes (dimensionless), summing to 1.
    times : ndarray, shape (3,)
        Impulse times [s], the first at 0.

    Raises
    ------
    InvalidArgument
        ``omega`` not finite and > 0, or ``zeta`` not in [0, 1).
    """
    half, K = _damped(omega, zeta)
    A = np.array([1.0, 2 * K, K**2]) / (1.0 + K) ** 2
    return A, np.array([0.0, half, 2 * half])


def zvdd(omega: float, zeta: float = 0.0) -> tuple[NDArray, NDArray]:
    """Zero-vibration-derivative-derivative shaper: (1, 3K, 3K^2, K^3)/(1 + K)^3 at 0, 1, 2, 3 half damped periods.

    The residual and its first two derivatives with respect to the frequency vanish at ``omega``: flatter
    (more insensitive to the frequency) than ZVD, one half period longer.

    Parameters
    ----------
    omega : float
        Natural frequency of the mode to cancel [rad/s], > 0.
    zeta : float
        Its damping ratio, in [0, 1).

    Returns
    -------
    amplitudes : ndarray, shape (4,)
        Impulse amplitudes (dimensionless), summing to 1.
    times : ndarray, shape (4,)
        Impulse times [s], the first at 0.

    Raises
    ------
    InvalidArgument
        ``omega`` not finite and > 0, or ``zeta`` not in [0, 1).
    """
    half, K = _damped(omega, zeta)
    A = np.array([1.0, 3 * K, 3 * K**2, K**3]) / (1.0 + K) ** 3
    return A, half * np.arange(4.0)


def ei(omega: float, zeta: float = 0.0, V: float = 0.05) -> tuple[NDArray, NDArray]:
    """Extra-insensitive shaper (Singhose), tolerable residual V, undamped design with the damped period.

    Parameters
    ----------
    omega : float
        Natural frequency of the mode to cancel [rad/s], > 0.
    zeta : float
        Its damping ratio, in [0, 1).
    V : float
        Tolerable residual vibration, a fraction of the unshaped one, in (0, 1).

    Returns
    -------
    amplitudes : ndarray, shape (3,)
        Impulse amplitudes (dimensionless), summing to 1.
    times : ndarray, shape (3,)
        Impulse times [s], the first at 0.

    Raises
    ------
    InvalidArgument
        ``omega`` not finite and > 0, or ``zeta`` not in [0, 1), or ``V`` not in (0, 1).
    """
    V = _validate.real("V", V, low=0.0, high=1.0, low_open=True, high_open=True)
    half, _ = _damped(omega, zeta)
    A = np.array([(1 + V) / 4, (1 - V) / 2, (1 + V) / 4])
    return A, np.array([0.0, half, 2 * half])


class ShapedTorque(TorqueInput):
    """sum_i A_i T(t - t_i): a torque convolved with an impulse train (amplitudes summing to 1).

    Parameters
    ----------
    torque : TorqueInput
        The torque to shape [N m].
    amplitudes : array, shape (k,)
        Impulse amplitudes A_i (dimensionless).
    times : array, shape (k,)
        Impulse times t_i [s], >= 0.

    Raises
    ------
    InvalidArgument
        Amplitudes and times not finite, of different lengths, empty, or a time < 0.
    """

    def __init__(self, torque: TorqueInput, amplitudes: ArrayLike, times: ArrayLike) -> None:
        A = np.asarray(amplitudes, dtype=float).ravel()
        t = np.asarray(times, dtype=float).ravel()
        if A.shape != t.shape or A.size == 0 or not np.all(np.isfinite(A)) or not np.all(np.isfinite(t)) or np.any(t < 0):
            raise InvalidArgument("amplitudes and times must be finite, of equal length, times >= 0")
        self.base, self.amplitudes, self.times = torque, A, t
        self.breakpoints = np.unique(np.concatenate([torque.breakpoints + ti for ti in t]))

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return sum(a * self.base.evaluate(t - ti) for a, ti in zip(self.amplitudes, self.times))

    def expression(self, t):
        return sum(a * self.base.expression(t - ti) for a, ti in zip(self.amplitudes, self.times)) + 0 * t

    @property
    def piece_times(self) -> NDArray[np.float64]:
        return np.unique(np.concatenate([self.base.piece_times + ti for ti in self.times]))

    @property
    def n_piece_parameters(self) -> int:   # type: ignore[override]
        return self.amplitudes.size * self.base.n_piece_parameters

    def piece_expression(self, t, c):
        n = self.base.n_piece_parameters
        return sum(a * self.base.piece_expression(t - ti, c[i * n:(i + 1) * n])
                   for i, (a, ti) in enumerate(zip(self.amplitudes, self.times))) + 0 * t

    def piece_parameters(self, t0: float, t1: float) -> NDArray[np.float64]:
        return np.concatenate([self.base.piece_parameters(t0 - ti, t1 - ti) for ti in self.times])

    @property
    def duration(self) -> float:
        """End of the shaped torque [s]: the base torque's duration (or last breakpoint) plus the last impulse time."""
        return float(getattr(self.base, "duration", self.base.breakpoints.max()) + self.times.max())

    def __repr__(self) -> str:
        return f"ShapedTorque({self.base!r}, {self.amplitudes.size} impulses over {self.times.max():.4g} s)"


def shaped_torque(model: ArmModel, torque: TorqueInput, kind: str = "zv") -> ShapedTorque:
    """``torque`` shaped by a ZV, ZVD or EI shaper designed on the model's first flexible mode.

    Parameters
    ----------
    model : ArmModel
        The shaper is designed on its first flexible mode (:func:`first_mode`).
    torque : TorqueInput
        The torque to shape [N m].
    kind : {"zv", "zvd", "ei"}
        The shaper (:func:`zv`, :func:`zvd`, :func:`ei` with its default V; :func:`zvdd` by
        :class:`ShapedTorque` directly).

    Returns
    -------
    ShapedTorque
        Longer than ``torque`` by one (ZV) or two (ZVD, EI) half damped periods.

    Raises
    ------
    InvalidArgument
        An unknown ``kind``.
    """
    shapers = {"zv": zv, "zvd": zvd, "ei": ei}
    kind = _validate.choice("kind", kind, shapers)
    w, z = first_mode(model)
    A, t = shapers[kind](w, z)
    return ShapedTorque(torque, A, t)
