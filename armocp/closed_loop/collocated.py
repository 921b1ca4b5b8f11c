"""A fixed loop that cannot destabilise the arm in continuous time: collocated hub feedback and root-moment feedback.

The law, at each sample t_k, with e_k = theta_ref(t_k) - theta_k the hub-angle error (encoder) and
m_k = M_k - M_ref(t_k) the root-moment error (strain gauge), both against the design model's nominal run under
the feedforward::

    T_k = T_ff(t_k) + k_p e_k + k_d r_k - k_s s_k
    r_k = (e_{k-d} - e_{k-d-1}) / T_s                  (the error's rate: a difference, d samples old)
    s_k = b s_{k-1} + (1 - b) g_k                       (the root-moment error, shaped and low-passed)
    g_k = (m_k - sum_i y_{i,k}) / G,   y_{i,k} = c_{i0} m_k + c_{i1} m_{k-1} + a_{i1} y_{i,k-1} + a_{i2} y_{i,k-2}

The resonators y_i (poles r e^{+-j Omega_i}, r = exp(-w_band T_s), at the sampled frequency Omega_i of each compliant-base
mode the torque moves) take out of the moment path the work it does on the base (below); G = 1 - sum_i Y_i(1) keeps
its static gain 1, so k_s is still the inertia shaping's gain. Without base modes (a rigid base, or
``base_frequencies=()``) g_k = m_k.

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

**The compliant base.** The base's tangential mode (744 rad/s on Table 1 with modes 1-10, above the 5 ms loop's
Nyquist frequency, aliased near 513 rad/s) is one the hub hardly moves, and the gauge reads it with an arm mode's sign
on some plants and with the other sign on others (nominal Table 1 and payload 2 m_b with EI x 1.2: the other): which,
the design model cannot tell, because it is set by how the base mode mixes with the arm modes beside it. Through the
moment term, a base mode read with an arm mode's sign is damped, one read with the other sign pumped, and in both
cases by a term 8-40 times what the hub term gives it on those plants. So the moment path is shaped to do no work at
the base mode's sampled frequency: with C_M(z) = k_s H(z) its law from the root moment to -dT, the moment damping
function D_M(Omega) = -Im(C_M(e^{j Omega}) e^{-j Omega / 2}) (:meth:`CollocatedController.moment_damping_band`; > 0:
the moment term damps a mode read with an arm mode's sign) has a double zero at each Omega_i (D_M = D_M' = 0, which
fixes the resonators' numerators c_{i0}, c_{i1}), and stays >= 0 elsewhere (on the defaults; the tests check it): near
Omega_i it is the unshaped one times about x^2 / (1 + x^2), x = (omega - omega_i) / w_band. A base mode inside that
band is then left to the hub term, whose good band the rate's extra sample of delay (d = 1) puts there, whichever sign
the gauge reads it with; the arm modes aliased into the band keep the hub term and what is left of the moment term.
The base frequencies are the design parameters' (those of :func:`~armocp.closed_loop.spillover_plant` of the design
model, every arm mode the loop can move, where the base frequency has converged), and the band (``base_band``, 60
rad/s) is wide enough that over EI x 0.8-1.2 and payload 0-2 m_b the base mode stays within 9.2 rad/s of it (at most
2.3 % of the unshaped moment damping left; ``python benchmarks/closed_loop_collocated.py --stability`` prints it per
plant). A base much softer or stiffer than the design's (a base frequency outside the band) is not covered.
:meth:`CollocatedController.analysis` gives the poles on any plant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from .. import _validate
from ..errors import InvalidArgument
from ..model import ArmModel
from .controller import SENSORS, _check_model, _decoupled_states
from .sampled import SampledController

__all__ = ["CollocatedController", "collocated_controller", "COLLOCATED_DEFAULTS", "base_mode_frequencies"]

#: The default gains of :func:`collocated_controller`, at 5 ms: a weak hub loop (k_p, k_d) that holds the rigid body,
#: a root-moment term (k_s, b) that damps the arm, and the half-width [rad/s] of the band around each compliant-base
#: mode where the moment path is shaped to do no work (``base_band``). Picked on Table 1 and its payload and EI variants from the
#: largest closed-loop |z| on the undamped arm with modes 1-13 and the residual on the plants of
#: problems/closed_loop.toml and problems/closed_loop_adaptive.toml (``python benchmarks/closed_loop_collocated.py``
#: prints both for these gains); why the hub gains are small: :mod:`armocp.closed_loop.collocated`.
COLLOCATED_DEFAULTS: Mapping[str, float] = {"hub_gain": 0.1, "rate_gain": 1.0, "rate_delay": 1, "strain_gain": 0.85,
                                            "strain_filter": 0.9, "base_band": 60.0}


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
    base_frequencies : tuple of float
        omega_i [rad/s]: the compliant-base modes at whose sampled frequencies the moment path does no work (may be
        empty).
    base_band : float
        w_band [rad/s]: the resonators' half-width.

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
    base_frequencies : tuple of float
        omega_i [rad/s] (empty: no shaping, g_k = m_k).
    base_band : float
        w_band [rad/s].
    resonators : ndarray, shape (n_base, 4)
        Per base mode (a_1, a_2, c_0, c_1) of y_k = c_0 m_k + c_1 m_{k-1} + a_1 y_{k-1} + a_2 y_{k-2} [-].
    shaping_gain : float
        G = 1 - sum_i Y_i(1), the shaping's static-gain normaliser [-].
    first_mode_damping : float
        Damping ratio of the least damped closed-loop pole between 0.3 and 2 times the design model's first flexible
        frequency, on the design model's linearisation [-].
    """

    configuration = "collocated"
    sensors = ("hub_angle", "root_moment")
    estimate_names = ("hub_rate_error", "root_moment_error_filtered")

    def __init__(self, model: ArmModel, sample_time: float, noise_std: tuple[float, float], hub_gain: float,
                 rate_gain: float, rate_delay: int, strain_gain: float, strain_filter: float, *,
                 base_frequencies: Sequence[float] = (), base_band: float = COLLOCATED_DEFAULTS["base_band"]) -> None:
        self.model = model
        self.sample_time = sample_time
        self.noise_std = tuple(noise_std)
        self.hub_gain, self.rate_gain, self.rate_delay = hub_gain, rate_gain, rate_delay
        self.strain_gain, self.strain_filter = strain_gain, strain_filter
        self.base_frequencies = tuple(float(w) for w in base_frequencies)
        self.base_band = float(base_band)
        self.resonators, self.shaping_gain = _shaping(sample_time, strain_filter, self.base_frequencies, self.base_band)
        self.first_mode_damping = math.nan
        self._reset_memory()

    # the run -------------------------------------------------------------------------------------------------
    def _reset_memory(self) -> None:
        self._errors = [0.0] * (self.rate_delay + 2)     # e_k, e_{k-1}, ... (zero before the first sample)
        self._m = 0.0                                     # m_{k-1}
        self._y = np.zeros((len(self.resonators), 2))    # (y_{i,k-1}, y_{i,k-2}) per resonator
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
        g = m
        if len(self.resonators):
            a1, a2, c0, c1 = self.resonators.T
            y = c0 * m + c1 * self._m + a1 * self._y[:, 0] + a2 * self._y[:, 1]
            self._y = np.column_stack([y, self._y[:, 0]])
            g = (m - float(y.sum())) / self.shaping_gain
        self._m = m
        b = self.strain_filter
        self._s = b * self._s + (1.0 - b) * g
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
            states the past hub-angle errors (d + 1 of them), two per resonator and the filtered root moment.
        """
        d, Ts, b = self.rate_delay, self.sample_time, self.strain_filter
        n = d + 1                       # x = (dtheta_{k-1}, ..., dtheta_{k-d-1}, w_1, ..., s_{k-1}); dtheta = theta - theta_ref
        nr = len(self.resonators)
        nx = n + 2 * nr + 1
        A = np.zeros((nx, nx))
        B = np.zeros((nx, 2))
        C = np.zeros((1, nx))
        A[1:n, 0:n - 1] = np.eye(n - 1)
        B[0, 0] = 1.0
        # the moment path m -> g -> s_k = Cm x + Dm m, each resonator in transposed direct form II:
        # y = c0 m + w1, w1+ = a1 y + w2 + c1 m, w2+ = a2 y
        Cm = np.zeros(nx)
        G = self.shaping_gain
        Dm = 1.0 / G
        for i, (a1, a2, c0, c1) in enumerate(self.resonators):
            j = n + 2 * i
            A[j, j], A[j, j + 1], B[j, 1] = a1, 1.0, c1 + a1 * c0
            A[j + 1, j], B[j + 1, 1] = a2, a2 * c0
            Cm[j] -= 1.0 / G
            Dm -= c0 / G
        ns = nx - 1
        Cm = (1.0 - b) * Cm
        Cm[ns] += b
        Dm *= 1.0 - b
        A[ns] += Cm
        B[ns, 1] += Dm
        # dT = -k_p dtheta_k - k_d (dtheta_{k-d} - dtheta_{k-d-1}) / Ts - k_s s_k
        C[0] = -self.strain_gain * Cm
        D = np.array([[-self.hub_gain, -self.strain_gain * Dm]])
        g = self.rate_gain / Ts
        if d == 0:
            D[0, 0] -= g
            C[0, 0] += g
        else:
            C[0, d - 1] -= g
            C[0, d] += g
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

    def moment_response(self, frequencies: NDArray[np.float64]) -> NDArray[np.complex128]:
        """C_M(e^{j omega T_s}) = k_s H(e^{j omega T_s}): the law from the root moment to -dT (resonators and low-pass).

        Parameters
        ----------
        frequencies : ndarray, shape (n,)
            omega [rad/s].

        Returns
        -------
        ndarray, shape (n,), complex
            [N m per N m].
        """
        return self.strain_gain * _moment_shape(np.asarray(frequencies, dtype=float) * self.sample_time,
                                                self.strain_filter, self.resonators, self.shaping_gain)

    def moment_damping_band(self, frequencies: NDArray[np.float64]) -> NDArray[np.float64]:
        """D_M = -Im(C_M(e^{j Omega}) e^{-j Omega / 2}) of the root-moment law: > 0 where it damps a mode the gauge reads
        with an arm mode's sign (M = -rho theta, rho > 0), and pumps one read with the other sign.

        A mode with M = -rho theta per unit hub angle is damped by the whole law iff
        ``damping_band + rho * moment_damping_band > 0`` at its sampled frequency (first order in the gains). With base
        modes the band has a double zero at each of their sampled frequencies.

        Parameters
        ----------
        frequencies : ndarray, shape (n,)
            Continuous frequencies omega [rad/s]; Omega = omega T_s, a mode above the Nyquist frequency at its alias.

        Returns
        -------
        ndarray, shape (n,)
            [N m per N m].
        """
        omega = np.asarray(frequencies, dtype=float) * self.sample_time
        return -np.imag(self.moment_response(frequencies) * np.exp(-0.5j * omega))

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
                "strain_gain": self.strain_gain, "strain_filter": self.strain_filter,
                "base_frequencies": list(self.base_frequencies), "base_band": self.base_band}

    def __repr__(self) -> str:
        return (f"CollocatedController(k_p={self.hub_gain:g} N m/rad, k_d={self.rate_gain:g} N m s/rad, d={self.rate_delay}, "
                f"k_s={self.strain_gain:g}, b={self.strain_filter:g}, base {[round(w, 2) for w in self.base_frequencies]} "
                f"rad/s +- {self.base_band:g}, T_s={self.sample_time:g} s)")


def collocated_controller(model: ArmModel, *, sample_time: float = 0.005, noise_std: Mapping[str, float] | None = None,
                          hub_gain: float = COLLOCATED_DEFAULTS["hub_gain"],
                          rate_gain: float = COLLOCATED_DEFAULTS["rate_gain"],
                          rate_delay: int = int(COLLOCATED_DEFAULTS["rate_delay"]),
                          strain_gain: float = COLLOCATED_DEFAULTS["strain_gain"],
                          strain_filter: float = COLLOCATED_DEFAULTS["strain_filter"],
                          base_frequencies: Sequence[float] | None = None,
                          base_band: float = COLLOCATED_DEFAULTS["base_band"]) -> CollocatedController:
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
    base_frequencies : sequence of float, optional
        The compliant-base modes [rad/s, > 0] at whose sampled frequencies the moment path is shaped to do no work
        (the module's resonators). Default: the base modes the torque moves on the design parameters with every arm
        mode the loop can move (:func:`base_mode_frequencies`; 744.2 rad/s on Table 1 at 5 ms), but those the
        resonators cannot be placed at (below; on Table 1 at sample times near 4.2 ms and 8.4 ms); none on a rigid
        base. ``()``: no shaping.
    base_band : float
        w_band [rad/s], > 0 and at most half the Nyquist frequency, pi / (2 T_s): the half-width of the band around
        each base mode where the moment path's damping is taken out.

    Returns
    -------
    CollocatedController

    Raises
    ------
    InvalidType
        ``model`` is not an ArmModel.
    InvalidArgument
        A gain, delay, filter, sample time, band or noise level outside the ranges above, a noise level for a sensor
        the loop does not read, or base frequencies given whose sampled frequencies lie within ``base_band`` of each
        other or of 0 or pi / T_s (where the resonators cannot be placed).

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
    band = _validate.real("base_band", base_band, low=0.0, low_open=True, high=0.5 * math.pi / Ts, unit="rad/s")
    if base_frequencies is None:
        bases = _placeable(base_mode_frequencies(model, Ts), band, Ts, refuse=False)
    else:
        if isinstance(base_frequencies, np.ndarray) and base_frequencies.ndim == 1:
            base_frequencies = base_frequencies.tolist()
        if isinstance(base_frequencies, (str, bytes)) or not isinstance(base_frequencies, Sequence):
            raise InvalidArgument(f"base_frequencies={base_frequencies!r} is not a sequence of frequencies; allowed: "
                                  f"a tuple of numbers > 0 [rad/s], () or None")
        bases = tuple(_validate.positive(f"base_frequencies[{i}]", w, unit="rad/s")
                      for i, w in enumerate(base_frequencies))
        bases = _placeable(bases, band, Ts, refuse=True)
    ctrl = CollocatedController(model, Ts, sigma, kp, kd, d, ks, b, base_frequencies=bases, base_band=band)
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


def base_mode_frequencies(model: ArmModel, sample_time: float) -> tuple[float, ...]:
    """The compliant base's modes that the torque moves, on the model's parameters with every arm mode a loop sampled at
    ``sample_time`` can move.

    The oscillatory modes of the free-hub linearisation at rest of :func:`~armocp.closed_loop.spillover_plant`
    (``model``'s parameters, modes 1 ... n) that the torque or the sensors reach (the radial base mode at rest with
    Psi = 0 is not): per base coordinate X/l, Y/l they reach, the mode whose displacement (the position part of its
    eigenvector) has the largest share in the base coordinates.

    Parameters
    ----------
    model : ArmModel
        The design model.
    sample_time : float
        T_s [s], > 0.

    Returns
    -------
    tuple of float
        Their frequencies [rad/s], ascending; empty on a rigid base.

    Raises
    ------
    InvalidType
        ``model`` is not an ArmModel.
    InvalidArgument
        ``sample_time`` is not a positive finite number.

    Examples
    --------
    >>> import armocp
    >>> from armocp.closed_loop.collocated import base_mode_frequencies
    >>> [round(w) for w in base_mode_frequencies(armocp.ArmModel(armocp.ArmParameters.paper(), (1,)), 0.005)]
    [744]
    """
    from .margins import spillover_plant

    model = _check_model("model", model)
    Ts = _validate.positive("sample_time", sample_time, unit="s")
    if model.rigid_base:
        return ()
    plant = spillover_plant(model, Ts)
    return plant.cached("closed_loop.collocated.base_modes", lambda: _base_modes(plant))


def _base_modes(plant: ArmModel) -> tuple[float, ...]:
    from ..linear import linearize

    sys = plant.cached("closed_loop.plant_linearisation", lambda: linearize(plant, 0.0, hub="free"))
    labels = list(sys.output_labels)
    C = np.vstack([np.asarray(sys.C)[labels.index(s)] for s in CollocatedController.sensors])
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    keep = ~_decoupled_states(A, B, C)
    ng = A.shape[0] // 2
    n_base = int(np.count_nonzero(keep[plant.i_base]))
    s, V = np.linalg.eig(A[np.ix_(keep, keep)])
    full = np.zeros((A.shape[0], V.shape[1]), dtype=complex)
    full[keep] = V
    position = full[:ng]
    share = np.sum(np.abs(position[plant.i_base]) ** 2, axis=0) / np.sum(np.abs(position) ** 2, axis=0)
    share = np.where(s.imag > 1e-6, share, -1.0)         # one of each conjugate pair, oscillatory modes only
    pick = np.argsort(-share)[:n_base]
    return tuple(sorted(float(abs(s[i])) for i in pick if share[i] > 0.0))


def _placeable(bases: tuple[float, ...], band: float, Ts: float, *, refuse: bool) -> tuple[float, ...]:
    """The base frequencies the resonators can take apart: sampled frequencies more than the band from 0, from
    pi / T_s and from one kept before. The others are refused (``refuse``) or left out."""
    h = band * Ts
    kept: list[tuple[float, float]] = []
    for i, w in enumerate(bases):
        o = abs(math.remainder(w * Ts, 2.0 * math.pi))
        if o < h or o > math.pi - h:
            if refuse:
                raise InvalidArgument(f"base_frequencies[{i}]={w:g} rad/s is sampled at {o / Ts:.4g} rad/s, within "
                                      f"base_band={band:g} rad/s of 0 or of the Nyquist frequency {math.pi / Ts:.4g} "
                                      f"rad/s; allowed: sampled frequencies in ({band:g}, {math.pi / Ts - band:.4g}) "
                                      f"rad/s (another sample_time or a narrower base_band)")
            continue
        close = [x for x, ox in kept if abs(o - ox) < h]
        if close:
            if refuse:
                raise InvalidArgument(f"base_frequencies[{i}]={w:g} rad/s is sampled within base_band={band:g} rad/s "
                                      f"of {close[0]:g} rad/s's; allowed: one of them, or a narrower base_band")
            continue
        kept.append((float(w), o))
    return tuple(w for w, _ in kept)


def _moment_shape(Omega: NDArray[np.float64], b: float, resonators: NDArray[np.float64],
                  G: float) -> NDArray[np.complex128]:
    """H(e^{j Omega}) of the moment path m -> s (resonators, normaliser G, low-pass)."""
    z = np.exp(1j * np.asarray(Omega, dtype=float))
    shape = np.ones_like(z)
    for a1, a2, c0, c1 in resonators:
        shape = shape - (c0 + c1 / z) / (1.0 - a1 / z - a2 / z ** 2)
    return (1.0 - b) / (1.0 - b / z) * shape / G


def _shaping(Ts: float, b: float, bases: tuple[float, ...], band: float) -> tuple[NDArray[np.float64], float]:
    """The resonators (a_1, a_2, c_0, c_1) per base mode and the normaliser G: the moment path's damping function
    -Im(H e^{-j Omega/2}) and its derivative vanish at every base mode's sampled frequency (linear in the c's)."""
    n = len(bases)
    if n == 0:
        return np.zeros((0, 4)), 1.0
    r = math.exp(-band * Ts)
    Om = np.array([abs(math.remainder(w * Ts, 2.0 * math.pi)) for w in bases])
    a = np.array([[2.0 * r * math.cos(o), -r * r] for o in Om])

    def terms(o: float) -> tuple[complex, NDArray[np.complex128], complex, NDArray[np.complex128]]:
        # u0 = LP e^{-j Omega/2} and u_{i,k} = LP z^{-k} / den_i e^{-j Omega/2}, with their d/dOmega (log-derivatives)
        z = complex(math.cos(o), math.sin(o))
        lp = (1.0 - b) / (1.0 - b / z) * np.exp(-0.5j * o)
        dlp = -b / (z - b) - 0.5
        u, du = np.zeros(2 * n, dtype=complex), np.zeros(2 * n, dtype=complex)
        for i, (a1, a2) in enumerate(a):
            den = 1.0 - a1 / z - a2 / z ** 2
            dden = (a1 / z + 2.0 * a2 / z ** 2) / den
            for k in (0, 1):
                u[2 * i + k] = lp * z ** -k / den
                du[2 * i + k] = 1j * u[2 * i + k] * (dlp - k - dden)
        return lp, u, 1j * lp * dlp, du

    # damping function D(Omega) = -Im(u0) + Im(sum c u): D = D' = 0 at every Omega_i
    M = np.zeros((2 * n, 2 * n))
    rhs = np.zeros(2 * n)
    for i, o in enumerate(Om):
        lp, u, dlp, du = terms(float(o))
        M[2 * i], rhs[2 * i] = u.imag, lp.imag
        M[2 * i + 1], rhs[2 * i + 1] = du.imag, dlp.imag
    c = np.linalg.solve(M, rhs).reshape(n, 2)
    res = np.column_stack([a, c])
    G = 1.0 - float(np.sum(c.sum(axis=1) / (1.0 - a.sum(axis=1))))
    return res, G
