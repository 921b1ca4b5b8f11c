"""The baseline the tracking controller is compared with: a PD hub loop tuned the usual way, on the rigid hub."""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import _validate
from ..model import ArmModel
from .controller import SENSORS, _check_model, design_linear_model

__all__ = ["PDController", "pd_hub_controller"]


@dataclasses.dataclass(frozen=True)
class PDController:
    """The hub loop "tuned the usual way": T = K_p (theta_ref - theta) - K_d theta_dot on the hub encoder.

    The rigid hub and arm (inertia J = ``ArmParameters.rigid_inertia``) under this law have the
    characteristic polynomial J s^2 + K_d s + K_p: natural frequency ``bandwidth`` and damping
    ratio ``damping_ratio`` give K_p = J w^2, K_d = 2 zeta w J. theta_dot is the backward difference
    of the (noisy) encoder readings over one sample.

    Attributes
    ----------
    kp : float
        Proportional gain [N m/rad].
    kd : float
        Derivative gain [N m s/rad].
    bandwidth : float
        The rigid loop's natural frequency [rad/s].
    damping_ratio : float
        The rigid loop's damping ratio [-].
    sample_time : float
        Sample time [s].
    noise_std : float
        Encoder noise standard deviation [rad] (in the simulation, with ``noise=True``).
    """

    kp: float
    kd: float
    bandwidth: float
    damping_ratio: float
    sample_time: float
    noise_std: float


def pd_hub_controller(model: ArmModel, *, bandwidth: float | None = None, damping_ratio: float = 0.7,
                      sample_time: float = 0.005, noise_std: float = SENSORS["hub_angle"][1]) -> PDController:
    """The PD hub controller, tuned on the rigid hub below the first flexible frequency.

    Parameters
    ----------
    model : ArmModel
        The design model: its rigid inertia and its first flexible frequency (free hub, at rest).
    bandwidth : float, optional
        Natural frequency of the rigid loop [rad/s]; default a quarter of the first flexible frequency
        of the free-hub linearisation (18.7 rad/s for Table 1, 3 modes: 4.68 rad/s).
    damping_ratio : float
        Damping ratio of the rigid loop, in (0, 2].
    sample_time : float
        Sample time [s], > 0.
    noise_std : float
        Encoder noise standard deviation [rad], > 0.

    Returns
    -------
    PDController

    Raises
    ------
    InvalidArgument
        A bandwidth, sample time or noise that is not > 0, or a damping ratio outside (0, 2].
    InvalidType
        ``model`` is not an ArmModel.
    """
    model = _check_model("model", model)
    damping_ratio = _validate.real("damping_ratio", damping_ratio, low=0.0, high=2.0, low_open=True)
    Ts = _validate.positive("sample_time", sample_time, unit="s")
    noise_std = _validate.positive("noise_std", noise_std, unit="rad")
    if bandwidth is None:
        w = np.abs(np.linalg.eigvals(design_linear_model(model).A))
        bandwidth = 0.25 * float(w[w > 1e-6].min())
    w = _validate.positive("bandwidth", bandwidth, unit="rad/s")
    J = model.params.rigid_inertia
    return PDController(kp=J * w**2, kd=2.0 * damping_ratio * w * J, bandwidth=w, damping_ratio=damping_ratio,
                        sample_time=Ts, noise_std=noise_std)
