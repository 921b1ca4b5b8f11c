"""The loop closed on a linear plant: discrete poles, their continuous equivalents, margins at the plant input."""

from __future__ import annotations

import dataclasses
import math
import warnings

import control
import numpy as np
from numpy.typing import NDArray

from .. import _validate
from ..errors import InvalidType
from ..model import ArmModel
from .controller import TrackingController, _decoupled_states, design_linear_model
from .sampled import SampledController

__all__ = ["LoopAnalysis", "loop_analysis", "spillover_plant", "STABILITY_TOLERANCE", "MARGIN_LOWEST_FREQUENCY",
           "SAME_MODE_TOLERANCE", "SPILLOVER_NYQUIST_MULTIPLE", "SPILLOVER_MAX_MODE"]

#: A closed-loop pole is stable when |z| < 1 - STABILITY_TOLERANCE.
STABILITY_TOLERANCE = 1e-9

#: The margins are read from the loop's frequency response on 4000 log-spaced frequencies from this value
#: [rad/s] to 0.999 times the Nyquist frequency pi / T_s (below it the rigid-body double integrator keeps
#: |L| >> 1). ``control.stability_margins`` of the state-space loop itself goes through a transfer function,
#: whose polynomial coefficients at order ~20 put spurious crossings everywhere.
MARGIN_LOWEST_FREQUENCY = 0.1

#: An open-loop mode of the plant counts as one the design model has when the design model has a mode within
#: this relative distance of its frequency.
SAME_MODE_TOLERANCE = 0.05

#: :func:`spillover_plant` keeps the arm modes up to the first whose clamped-free frequency beta p_n^2 is above this
#: multiple of the loop's Nyquist frequency pi / T_s (a payload only lowers them) ...
SPILLOVER_NYQUIST_MULTIPLE = 2.0
#: ... and at most this many.
SPILLOVER_MAX_MODE = 30


@dataclasses.dataclass(frozen=True)
class LoopAnalysis:
    """The tracking controller around a plant's linearisation (free hub, at rest), in discrete time.

    Attributes
    ----------
    plant_modes : tuple of int
        The plant model's modes.
    poles : ndarray, shape (n_cl,), complex
        Closed-loop poles z (discrete, sample time ``sample_time``), sorted by ``frequencies``.
    frequencies : ndarray, shape (n_cl,)
        Their continuous equivalents' natural frequencies |ln z| / T_s [rad/s].
    damping_ratios : ndarray, shape (n_cl,)
        Their continuous equivalents' damping ratios -Re(ln z) / |ln z| [-] (1 for a pole at z = 0).
    largest_pole_magnitude : float
        max |z| [-].
    largest_pole_open_loop_frequency : float
        Frequency [rad/s] of the plant's open-loop mode nearest to that pole (nearest in z, so a mode above
        the Nyquist frequency is named at its own frequency, not at its alias): which mode the loop moved there.
    largest_pole_in_design_model : bool
        Whether the design model has that mode (one within :data:`SAME_MODE_TOLERANCE` of its frequency); False:
        spillover into a mode the design leaves out (a higher arm mode, or a compliant base's, which the design
        model residualises).
    stable : bool
        Every pole has |z| < 1 - :data:`STABILITY_TOLERANCE`.
    gain_margin_db : float
        Gain margin [dB] of the loop broken at the torque input (inf when the phase never crosses -180 deg):
        ``control.stability_margins`` of the loop's frequency response (:data:`MARGIN_LOWEST_FREQUENCY`).
    phase_margin_deg : float
        Phase margin [deg] (inf when the gain never crosses 1).
    phase_crossover : float
        Frequency [rad/s] of the gain margin (nan without one).
    gain_crossover : float
        Frequency [rad/s] of the phase margin (nan without one).
    decoupled_states : tuple of str
        Plant states the loop can neither move nor see (left out: their poles are the open loop's).
    sample_time : float
        Sample time [s].
    loop : control.StateSpace
        The loop transfer function at the plant input, controller x plant (negative-feedback convention).
    closed_loop : control.StateSpace
        ``control.feedback(plant, controller)``: from a torque added at the plant input [N m] to the sensors.
    message : str
        A sentence on stability and margins.
    """

    plant_modes: tuple[int, ...]
    poles: NDArray[np.complex128]
    frequencies: NDArray[np.float64]
    damping_ratios: NDArray[np.float64]
    largest_pole_magnitude: float
    largest_pole_open_loop_frequency: float
    largest_pole_in_design_model: bool
    stable: bool
    gain_margin_db: float
    phase_margin_deg: float
    phase_crossover: float
    gain_crossover: float
    decoupled_states: tuple[str, ...]
    sample_time: float
    loop: control.StateSpace
    closed_loop: control.StateSpace
    message: str

    def table(self) -> str:
        """The closed-loop poles as text: |z|, frequency [rad/s], damping ratio, one line per pole pair.

        Returns
        -------
        str
        """
        lines = ["      |z|   freq [rad/s]   damping [-]"]
        for z, w, zeta in zip(self.poles, self.frequencies, self.damping_ratios):
            if z.imag < -1e-12:
                continue
            lines.append(f"  {abs(z):8.6f}   {w:12.4f}   {zeta:11.5f}")
        return "\n".join(lines)


def spillover_plant(plant: ArmModel, sample_time: float) -> ArmModel:
    """The plant with every arm mode a loop sampled at ``sample_time`` can still move: the check that a loop
    designed and simulated on a truncated plant does not only work because the truncation hides a mode.

    The modes below the Nyquist frequency are moved by the held torque, those above it through their aliases,
    and the model gives none of them damping unless ``damping_ratio`` is set: a loop that is stable on the
    plant's modes can grow in the next ones (docs/guide/closed_loop.md, "Spillover on the converged plant"). The plant's
    parameters, with modes 1 ... n: n the first mode whose clamped-free frequency beta p_n^2 exceeds
    :data:`SPILLOVER_NYQUIST_MULTIPLE` pi / T_s, at least two more than the plant's highest, at most
    :data:`SPILLOVER_MAX_MODE` (or the plant's highest, if that is higher); the plant's basis.

    Parameters
    ----------
    plant : ArmModel
        The true plant.
    sample_time : float
        The loop's sample time T_s [s], > 0.

    Returns
    -------
    ArmModel
        Cached on ``plant``.

    Raises
    ------
    InvalidType, InvalidArgument
        ``plant`` is not an ArmModel; ``sample_time`` is not a positive finite number.
    """
    from ..modes import cantilever_root

    plant = _validate.instance("plant", plant, ArmModel)
    Ts = _validate.positive("sample_time", sample_time, unit="s")
    top = max(plant.modes)
    n = top + 2
    bound = SPILLOVER_NYQUIST_MULTIPLE * math.pi / Ts
    while n < SPILLOVER_MAX_MODE and plant.params.beta * cantilever_root(n) ** 2 <= bound:
        n += 1
    n = max(min(n, SPILLOVER_MAX_MODE), top)
    return plant.cached(f"closed_loop.spillover_plant.{n}", lambda: ArmModel(plant.params, tuple(range(1, n + 1)),
                                                                            basis=plant.requested_basis))


def _plant_system(model: ArmModel, sensors: tuple[str, ...],
                  Ts: float) -> tuple[control.StateSpace, tuple[str, ...], NDArray]:
    from ..linear import linearize

    sys = model.cached("closed_loop.plant_linearisation", lambda: linearize(model, 0.0, hub="free"))
    labels = list(sys.output_labels)
    C = np.vstack([sys.C[labels.index(s)] for s in sensors])
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    out = _decoupled_states(A, B, C)
    keep = ~out
    names = tuple(np.asarray(sys.state_labels)[out])
    plant = control.ss(A[np.ix_(keep, keep)], B[keep], C[:, keep], np.zeros((len(sensors), 1)))
    return control.c2d(plant, Ts, "zoh"), names, np.linalg.eigvals(A[np.ix_(keep, keep)])


def _nearest_open_loop_mode(pole: complex, open_loop: NDArray, Ts: float, design_model: ArmModel) -> tuple[float, bool]:
    """(frequency [rad/s] of the plant's open-loop mode whose exp(lambda T_s) is nearest to ``pole``, whether the
    design model has a mode within SAME_MODE_TOLERANCE of it)."""

    w_open = float(np.abs(open_loop[int(np.argmin(np.abs(np.exp(open_loop * Ts) - pole)))]))
    w_design = np.abs(np.linalg.eigvals(np.asarray(design_linear_model(design_model).A)))
    return w_open, bool(np.any(np.abs(w_design - w_open) <= SAME_MODE_TOLERANCE * max(w_open, 1e-9)))


def loop_analysis(controller: TrackingController | SampledController, plant: ArmModel) -> LoopAnalysis:
    """Close the controller's loop on a plant model's linearisation (free hub, at rest) and analyse it.

    The plant may differ from the design model (other modes, EI, base); only the sensors' signals and
    the torque pass between them, as in :func:`armocp.closed_loop.simulate_closed_loop`.

    Parameters
    ----------
    controller : TrackingController or SampledController
        From :func:`armocp.closed_loop.design_tracking_controller`, or a SampledController with a linear model of
        its own, ``controller_system()`` (y -> dT, discrete at its sample time) and a design ``model``: the
        collocated loop (:func:`armocp.closed_loop.collocated_controller`) and the predictive controller
        (:func:`armocp.closed_loop.design_mpc`, its unconstrained law).
    plant : ArmModel
        The plant whose linearisation the loop is closed on.

    Returns
    -------
    LoopAnalysis

    Raises
    ------
    InvalidType
        ``controller`` is not a TrackingController or a SampledController with ``controller_system()`` (a PD
        controller has no linear model here) or ``plant`` not an ArmModel.
    """
    linear = isinstance(controller, SampledController) and callable(getattr(controller, "controller_system", None)) \
        and isinstance(getattr(controller, "model", None), ArmModel)
    if not linear and not isinstance(controller, TrackingController):
        raise InvalidType(f"controller must be a TrackingController or a SampledController with controller_system() "
                          f"and a design model, got {type(controller).__name__}")
    plant = _validate.instance("plant", plant, ArmModel)
    Ts = controller.sample_time
    Pd, decoupled, open_loop = _plant_system(plant, controller.sensors, Ts)
    Cs = controller.controller_system()
    Cneg = control.ss(Cs.A, Cs.B, -Cs.C, -Cs.D, Ts)          # y -> -dT: the negative-feedback convention
    Pd = control.ss(Pd.A, Pd.B, Pd.C, Pd.D, Ts)
    loop = control.series(Pd, Cneg)                           # dT -> y -> -dT
    closed = control.feedback(Pd, Cneg)
    z = np.asarray(control.poles(closed), dtype=complex)
    s = np.log(np.where(z == 0, 1e-300, z)) / Ts
    w = np.abs(s)
    zeta = np.where(w > 0, -s.real / np.where(w > 0, w, 1.0), 1.0)
    order = np.lexsort((-z.imag, w))
    z, w, zeta = z[order], w[order], zeta[order]
    rho = float(np.abs(z).max())
    stable = rho < 1.0 - STABILITY_TOLERANCE
    omega = np.logspace(math.log10(MARGIN_LOWEST_FREQUENCY), math.log10(0.999 * math.pi / Ts), 4000)
    response = np.asarray(loop.frequency_response(omega).complex).ravel()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, wpc, wgc, _ = control.stability_margins(control.FRD(response, omega, smooth=True))
    gm_db = 20.0 * math.log10(gm) if gm is not None and np.isfinite(gm) and gm > 0 else math.inf
    pm = float(pm) if pm is not None and np.isfinite(pm) else math.inf
    wpc = float(wpc) if wpc is not None and np.isfinite(wpc) else math.nan
    wgc = float(wgc) if wgc is not None and np.isfinite(wgc) else math.nan
    worst = int(np.argmax(np.abs(z)))
    w_open, in_design = _nearest_open_loop_mode(complex(z[worst]), open_loop, Ts, controller.model)
    verdict = ("stable" if stable else
               f"UNSTABLE: a pole at |z| = {abs(z[worst]):.6f} ({w[worst]:.4g} rad/s, damping {zeta[worst]:.3g}; "
               f"the plant's open-loop mode at {w_open:.4g} rad/s"
               f"{'' if in_design else ', which the design model does not have'})")
    message = (f"{verdict}; max |z| = {rho:.6f}; gain margin {gm_db:.3g} dB at {wpc:.4g} rad/s, phase margin "
               f"{pm:.3g} deg at {wgc:.4g} rad/s (loop broken at the torque input)")
    return LoopAnalysis(plant_modes=plant.modes, poles=z, frequencies=w, damping_ratios=zeta,
                        largest_pole_magnitude=rho, largest_pole_open_loop_frequency=w_open,
                        largest_pole_in_design_model=in_design, stable=bool(stable),
                        gain_margin_db=gm_db, phase_margin_deg=pm,
                        phase_crossover=wpc, gain_crossover=wgc, decoupled_states=decoupled, sample_time=Ts,
                        loop=loop, closed_loop=closed, message=message)
