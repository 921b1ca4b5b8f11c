"""A fixed loop that cannot destabilise the arm in continuous time: collocated hub feedback and root-moment feedback.

The law, at each sample t_k, with e_k = theta_ref(t_k) - theta_k the hub-angle error (encoder) and
m_k = M_k - M_ref(t_k) the root-moment error (strain gauge), both against the design model's nominal run under
the feedforward::

    T_k = T_ff(t_k) + k_p e_k + k_d r_k - k_s s_k
    r_k = (e_{k-d} - e_{k-d-1}) / T_s                  (the error's rate: a difference, d samples old)
    s_k = b s_{k-1} + (1 - b) m_k                       (the root-moment error, low-passed)

**Why it cannot destabilise the arm in continuous time.** The model's energy obeys dE/dt = T theta_dot whatever its
modes, payload, EI or base (armocp's energy invariant). With T = -k_p theta - k_d theta_dot (the error form around a
reference is the same for the linearisation), V = E + k_p theta^2 / 2 has dV/dt = -k_d theta_dot^2 <= 0: the hub loop is
passive and damps every mode the hub moves. The root-moment term is an inertia shaping: the hub obeys
J_h theta_ddot = T - tau with tau the arm's reaction on the hub, and the strain gauge reads the root bending moment, the
part of tau that the beam's curvature carries (the rest is the root shear times the hub radius). Fed back as
T = u + k_s tau the hub becomes one of inertia J_h / (1 - k_s) driven by u / (1 - k_s); the same energy argument
holds for 0 <= k_s < 1, V = E_arm + J_h theta_dot^2 / (2 (1 - k_s)) + k_p theta^2 / (2 (1 - k_s)). With the gauge's
moment in place of tau the argument holds to the shear term (the model's ratio of root moment to hub acceleration
falls from 1.4 J_h in the first mode to 0.3 J_h in the thirteenth on Table 1).

**What the 5 ms sample and hold takes away.** The held torque lags by half a sample, a backward difference by
another half: a rate feedback of phase pi/2 becomes pi/2 - omega T_s and damps a mode only below pi / (2 T_s)
(314 rad/s at 5 ms); above it, and in every mode aliased there, it pumps energy in. For the sampled loop the
exact statement is on the discrete law C(z) from the hub angle to the torque: a mode at the sampled frequency
Omega = omega T_s (folded into (0, pi)) is damped iff Im(C(e^{j Omega}) e^{-j Omega / 2}) > 0
(:meth:`CollocatedController.damping_band`). No causal law satisfies it at every Omega: C(z) / (z - 1) would have to be
positive real and vanish at infinity. The root-moment term is what covers the high band: per mode the strain gauge
reads -rho_i omega_i^2 times the hub angle (rho_i > 0 for every arm mode), so a proportional moment feedback, which
in continuous time only shapes the inertia, is turned by the hold's half-sample lag into damping of every arm mode
at every sampled frequency, proportional to omega_i^2: the high modes and their aliases, where the hub rate fails.
The difference's extra sample of delay (d = 1) moves the hub term's good band onto the compliant base's tangential
mode aliased near 513 rad/s, which the root moment reads with the wrong sign.

Why the hub gains are small. The hub term's damping band depends on the sampled frequency only, the root-moment
term's on the mode too (through rho_i omega_i^2), so with hub gains comparable to the moment term two modes aliased
onto one sampled frequency (arm mode 3 and mode 13 at 5 ms on Table 1) get first-order shifts of different phase, and
one torque cannot move both inwards: the pair grows. With k_p and k_d small, every arm mode's shift has the moment
term's phase, whatever the mode, and such pairs stay inside the unit circle. The small position gain is also what
keeps the loop from doing harm where the design model is wrong: a hub loop that pulls the arm onto the nominal
reference (k_p = 3 N m/rad) corrects the angle the feedforward misses on a heavier arm slowly, after the manoeuvre,
and the hub's acceleration bends the arm quasi-statically in the residual's window (docs/guide/closed_loop.md,
"Collocated feedback").

What is left: on the undamped plant with modes 1-13 the compliant base's tangential mode, which the hub hardly moves
and which the strain gauge reads with the sign opposite to an arm mode's on some plants (nominal Table 1; payload 2
m_b with EI x 1.2), is pumped by the moment term: the loop is within 2e-6 of |z| = 1 there.
:meth:`CollocatedController.analysis` gives the poles on any plant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from .. import _validate
from ..errors import InvalidArgument
from ..model import ArmModel
from .controller import SENSORS, _check_model
from .sampled import SampledController

__all__ = ["CollocatedController", "collocated_controller", "COLLOCATED_DEFAULTS"]

#: The default gains of :func:`collocated_controller`, at 5 ms: a weak hub loop (k_p, k_d) that holds the rigid body
#: and a root-moment term (k_s, b) that damps the arm. Picked on Table 1 and its payload and EI variants from the
#: largest closed-loop |z| on the undamped arm with modes 1-13 and the residual on the plants of
#: problems/closed_loop.toml and problems/closed_loop_adaptive.toml (``python benchmarks/closed_loop_collocated.py``
#: prints both for these gains); why the hub gains are small: :mod:`armocp.closed_loop.collocated`.
COLLOCATED_DEFAULTS: Mapping[str, float] = {"hub_gain": 0.1, "rate_gain": 1.0, "rate_delay": 1, "strain_gain": 0.85,
                                            "strain_filter": 0.9}


class CollocatedController(SampledController):
    """The collocated hub loop with root-moment feedback, run by :func:`~armocp.closed_loop.simulate_closed_loop`.

    Made by :func:`collocated_controller` (which validates the arguments and computes ``first_mode_damping``); the
    law and why it is passive are in :mod:`armocp.closed_loop.collocated`.

    Parameters
    ----------
    model : ArmModel
        The design model.
    sample_time : float
        T_s [s].
    noise_std : tuple of float
        (encoder [rad], strain gauge [N m]) noise standard deviations.
    hub_gain, rate_gain : float
        k_p [N m/rad], k_d [N m s/rad].
    rate_delay : int
        d [samples].
    strain_gain, strain_filter : float
        k_s and b [-].

    Attributes
    ----------
    configuration : str
        ``"collocated"``.
    model : ArmModel
        The design model: the reference run (theta_ref, M_ref) is simulated on it.
    sample_time : float
        T_s [s].
    sensors : tuple of str
        ``("hub_angle", "root_moment")``.
    noise_std : tuple of float
        The encoder's [rad] and the strain gauge's [N m] noise standard deviations.
    hub_gain : float
        k_p [N m/rad].
    rate_gain : float
        k_d [N m s/rad].
    rate_delay : int
        d: the rate is the difference of the errors d and d + 1 samples old.
    strain_gain : float
        k_s [N m per N m], in [0, 1).
    strain_filter : float
        b, the root-moment low-pass's discrete pole, in [0, 1).
    first_mode_damping : float
        Damping ratio of the least damped closed-loop pole between 0.3 and 2 times the design model's first flexible
        frequency, on the design model's linearisation [-].
    """

    configuration = "collocated"
    sensors = ("hub_angle", "root_moment")
    estimate_names = ("hub_rate_error", "root_moment_error_filtered")

    def __init__(self, model: ArmModel, sample_time: float, noise_std: tuple[float, float], hub_gain: float,
                 rate_gain: float, rate_delay: int, strain_gain: float, strain_filter: float) -> None:
        self.model = model
        self.sample_time = sample_time
        self.noise_std = tuple(noise_std)
        self.hub_gain, self.rate_gain, self.rate_delay = hub_gain, rate_gain, rate_delay
        self.strain_gain, self.strain_filter = strain_gain, strain_filter
        self.first_mode_damping = math.nan
        self._reset_memory()

    # the run -------------------------------------------------------------------------------------------------
    def _reset_memory(self) -> None:
        self._errors = [0.0] * (self.rate_delay + 2)     # e_k, e_{k-1}, ... (zero before the first sample)
        self._s = 0.0
        self._r = 0.0
        self._ff = np.zeros(0)
        self._theta_ref = np.zeros(0)
        self._moment_ref = np.zeros(0)

    def reset(self, t: NDArray[np.float64], feedforward: NDArray[np.float64], reference: Any,
              torque_bound: float) -> None:
        """Start a run: keep the feedforward and the reference's hub angle and root moment at the samples.

        Parameters
        ----------
        t : ndarray, shape (n,)
            Sample times [s].
        feedforward : ndarray, shape (n,)
            T_ff(t_k) [N m].
        reference : ClosedLoopRun
            The design model's nominal run under the feedforward.
        torque_bound : float
            Unused (the law has no integrator to wind up).
        """
        self._reset_memory()
        self._ff = np.asarray(feedforward, dtype=float)
        self._theta_ref = np.asarray(reference.measurements["hub_angle"], dtype=float)
        self._moment_ref = np.asarray(reference.measurements["root_moment"], dtype=float)

    def command(self, k: int, measured: Mapping[str, float]) -> float:
        """T_k = T_ff(t_k) + k_p e_k + k_d r_k - k_s s_k (the module's law).

        Parameters
        ----------
        k : int
            The sample.
        measured : mapping
            ``hub_angle`` [rad] and ``root_moment`` [N m] as read.

        Returns
        -------
        float
            The command [N m].
        """
        e = float(self._theta_ref[k] - measured["hub_angle"])
        self._errors = [e] + self._errors[:-1]
        d = self.rate_delay
        self._r = (self._errors[d] - self._errors[d + 1]) / self.sample_time
        m = float(measured["root_moment"] - self._moment_ref[k])
        b = self.strain_filter
        self._s = b * self._s + (1.0 - b) * m
        return float(self._ff[k] + self.hub_gain * e + self.rate_gain * self._r - self.strain_gain * self._s)

    def estimate(self) -> NDArray[np.float64]:
        """(r_k [rad/s], s_k [N m]) after the last command.

        Returns
        -------
        ndarray, shape (2,)
        """
        return np.array([self._r, self._s])

    # the linear law -------------------------------------------------------------------------------------------
    def controller_system(self) -> control.StateSpace:
        """The law as a discrete state-space system from the measured errors (y - y_ref) to the feedback torque dT.

        The convention of :meth:`~armocp.closed_loop.TrackingController.controller_system`, so that
        :func:`~armocp.closed_loop.loop_analysis` closes it on any plant.

        Returns
        -------
        control.StateSpace
            Discrete (dt = ``sample_time``); inputs ``hub_angle`` [rad], ``root_moment`` [N m]; output dT [N m];
            states the past hub-angle errors (d + 1 of them) and the filtered root moment.
        """
        d, Ts, b = self.rate_delay, self.sample_time, self.strain_filter
        n = d + 1                       # x = (dtheta_{k-1}, ..., dtheta_{k-d-1}, s_{k-1}); dtheta = theta - theta_ref
        A = np.zeros((n + 1, n + 1))
        B = np.zeros((n + 1, 2))
        A[1:n, 0:n - 1] = np.eye(n - 1)
        B[0, 0] = 1.0
        A[n, n], B[n, 1] = b, 1.0 - b
        # dT = -k_p dtheta_k - k_d (dtheta_{k-d} - dtheta_{k-d-1}) / Ts - k_s (b s_{k-1} + (1 - b) dM_k)
        C = np.zeros((1, n + 1))
        D = np.array([[-self.hub_gain, -self.strain_gain * (1.0 - b)]])
        g = self.rate_gain / Ts
        if d == 0:
            D[0, 0] -= g
            C[0, 0] += g
        else:
            C[0, d - 1] -= g
            C[0, d] += g
        C[0, n] = -self.strain_gain * b
        return control.ss(A, B, C, D, Ts, inputs=list(self.sensors), outputs=["dT"], name="collocated_controller")

    def damping_band(self, frequencies: NDArray[np.float64]) -> NDArray[np.float64]:
        """Im(C(e^{j Omega}) e^{-j Omega / 2}) of the hub-angle law C(z) (theta -> -dT): > 0 where it damps a mode.

        Parameters
        ----------
        frequencies : ndarray, shape (n,)
            Continuous frequencies omega [rad/s]; Omega = omega T_s, a mode above the Nyquist frequency at its alias.

        Returns
        -------
        ndarray, shape (n,)
            [N m/rad]; positive: the hub term damps a mode at that sampled frequency, negative: it pumps energy in.
        """
        omega = np.asarray(frequencies, dtype=float) * self.sample_time
        z = np.exp(1j * omega)
        d = self.rate_delay
        C = self.hub_gain + self.rate_gain * (z ** -d) * (1.0 - 1.0 / z) / self.sample_time
        return np.imag(C * np.exp(-0.5j * omega))

    def analysis(self, plant: ArmModel) -> Any:
        """The loop closed on a plant's linearisation (free hub, at rest): :func:`~armocp.closed_loop.loop_analysis`.

        Parameters
        ----------
        plant : ArmModel
            Any plant (modes, payload, EI, base, damping).

        Returns
        -------
        LoopAnalysis
        """
        from .margins import loop_analysis

        return loop_analysis(self, plant)

    def stats(self) -> dict[str, Any]:
        """The gains the run used.

        Returns
        -------
        dict
        """
        return {"hub_gain": self.hub_gain, "rate_gain": self.rate_gain, "rate_delay": self.rate_delay,
                "strain_gain": self.strain_gain, "strain_filter": self.strain_filter}

    def __repr__(self) -> str:
        return (f"CollocatedController(k_p={self.hub_gain:g} N m/rad, k_d={self.rate_gain:g} N m s/rad, d={self.rate_delay}, "
                f"k_s={self.strain_gain:g}, b={self.strain_filter:g}, T_s={self.sample_time:g} s)")


def collocated_controller(model: ArmModel, *, sample_time: float = 0.005, noise_std: Mapping[str, float] | None = None,
                          hub_gain: float = COLLOCATED_DEFAULTS["hub_gain"],
                          rate_gain: float = COLLOCATED_DEFAULTS["rate_gain"],
                          rate_delay: int = int(COLLOCATED_DEFAULTS["rate_delay"]),
                          strain_gain: float = COLLOCATED_DEFAULTS["strain_gain"],
                          strain_filter: float = COLLOCATED_DEFAULTS["strain_filter"]) -> CollocatedController:
    """The collocated loop (hub angle and root moment around the feedforward), with the damping it gives.

    Parameters
    ----------
    model : ArmModel
        The design model: its nominal run is the loop's reference, and its linearisation gives
        ``first_mode_damping``.
    sample_time : float
        T_s [s], > 0 (the defaults are picked at 0.005 s; at another sample time check them with ``analysis``).
    noise_std : mapping, optional
        ``hub_angle`` [rad] and ``root_moment`` [N m] noise standard deviations (default those of
        :data:`~armocp.closed_loop.SENSORS`).
    hub_gain : float
        k_p [N m/rad], >= 0.
    rate_gain : float
        k_d [N m s/rad], > 0.
    rate_delay : int
        d in {0, 1, 2}: samples of delay on the rate's difference.
    strain_gain : float
        k_s, in [0, 1) (the inertia shaping's bound).
    strain_filter : float
        b, in [0, 1).

    Returns
    -------
    CollocatedController

    Raises
    ------
    InvalidType
        ``model`` is not an ArmModel.
    InvalidArgument
        A gain, delay, filter, sample time or noise level outside the ranges above, or a noise level for a sensor
        the loop does not read.

    Examples
    --------
    >>> import armocp
    >>> from armocp.closed_loop import collocated_controller
    >>> ctrl = collocated_controller(armocp.ArmModel(armocp.ArmParameters.paper(), (1, 2, 3)))
    >>> round(ctrl.first_mode_damping, 2) > 0.1
    True
    """
    model = _check_model("model", model)
    Ts = _validate.positive("sample_time", sample_time, unit="s")
    kp = _validate.real("hub_gain", hub_gain, low=0.0, unit="N m/rad")
    kd = _validate.positive("rate_gain", rate_gain, unit="N m s/rad")
    d = _validate.integer("rate_delay", rate_delay, low=0, high=2)
    ks = _validate.real("strain_gain", strain_gain, low=0.0, high=1.0, high_open=True)
    b = _validate.real("strain_filter", strain_filter, low=0.0, high=1.0, high_open=True)
    noise = dict(noise_std or {})
    for key in noise:
        if key not in SENSORS:
            raise InvalidArgument(f"noise_std has {key!r}, which the collocated loop does not read; allowed: "
                                  f"{', '.join(CollocatedController.sensors)}")
    sigma = tuple(_validate.positive(f"noise_std[{s!r}]", noise.get(s, SENSORS[s][1]), unit=SENSORS[s][0])
                  for s in CollocatedController.sensors)
    ctrl = CollocatedController(model, Ts, sigma, kp, kd, d, ks, b)
    ctrl.first_mode_damping = _first_mode_damping(ctrl, model)
    return ctrl


def _first_mode_damping(ctrl: CollocatedController, model: ArmModel) -> float:
    from .controller import design_linear_model
    from .margins import loop_analysis

    w = np.abs(np.linalg.eigvals(np.asarray(design_linear_model(model).A)))
    w1 = float(w[w > 1e-6].min()) if np.any(w > 1e-6) else math.nan
    a = loop_analysis(ctrl, model)
    sel = (a.frequencies > 0.3 * w1) & (a.frequencies < 2.0 * w1)
    return float(a.damping_ratios[sel].min()) if np.any(sel) else math.nan
