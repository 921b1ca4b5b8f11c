"""What a closed-loop run leaves: residual vibration one second after the manoeuvre, settling, torque, angle;
and the comparison of the four configurations on one plant."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import _validate
from ..errors import InvalidArgument
from ..model import ArmModel
from .collocated import CollocatedController, collocated_controller
from .controller import SENSORS, TrackingController
from .loop import ClosedLoopRun, simulate_closed_loop
from .pd import PDController, pd_hub_controller

__all__ = ["RESIDUAL_AFTER_DEFINITION", "SETTLING_DEFINITION", "ClosedLoopMetrics", "closed_loop_metrics",
           "ClosedLoopComparison", "compare_closed_loop"]

#: The residual vibration of a closed-loop run (``delay`` 1 s and ``window`` 2 s by default).
RESIDUAL_AFTER_DEFINITION = ("largest |tip deflection| at the samples t_k in [t_end + delay, t_end + delay + window]: "
                             "the vibration left one second (delay) after the end of the manoeuvre")

#: The settling time of a closed-loop run.
SETTLING_DEFINITION = ("time after t_end of the last sample at which |tip deflection| exceeds the band, 1 % of the "
                       "run's peak |tip deflection| unless given; 0 if it never does after t_end, inf if it still does "
                       "at the last sample")


@dataclasses.dataclass(frozen=True)
class ClosedLoopMetrics:
    """The figures of one closed-loop run.

    Attributes
    ----------
    configuration : str
        The run's configuration (see :class:`~armocp.closed_loop.ClosedLoopRun`).
    residual_tip : float
        :data:`RESIDUAL_AFTER_DEFINITION` [m].
    settling_time : float
        :data:`SETTLING_DEFINITION` [s after t_end].
    settling_band : float
        The band [m].
    peak_torque : float
        max |motor torque| [N m].
    final_angle_error : float
        Hub angle at the last sample minus the target angle [rad].
    peak_tip : float
        max |tip deflection| over the run [m].
    saturated_samples : int
        Samples at which the torque bound clipped the command.
    t_end, delay, window : float
        End of the manoeuvre, and the residual's delay and window [s].
    """

    configuration: str
    residual_tip: float
    settling_time: float
    settling_band: float
    peak_torque: float
    final_angle_error: float
    peak_tip: float
    saturated_samples: int
    t_end: float
    delay: float
    window: float


def closed_loop_metrics(run: ClosedLoopRun, t_end: float, target_angle: float, *, delay: float = 1.0,
                        window: float = 2.0, band: float | None = None) -> ClosedLoopMetrics:
    """Measure a run: residual tip vibration after the manoeuvre, settling time, peak torque, final angle error.

    Parameters
    ----------
    run : ClosedLoopRun
        From :func:`~armocp.closed_loop.simulate_closed_loop`.
    t_end : float
        End of the manoeuvre [s].
    target_angle : float
        The hub angle the manoeuvre should reach [rad].
    delay : float
        Start of the residual's window after ``t_end`` [s], >= 0.
    window : float
        Length of the residual's window [s], > 0; the run must reach ``t_end + delay + window``.
    band : float, optional
        Settling band [m], > 0 (default 1 % of the run's peak |tip deflection|).

    Returns
    -------
    ClosedLoopMetrics

    Raises
    ------
    InvalidType
        ``run`` is not a :class:`~armocp.closed_loop.ClosedLoopRun`.
    InvalidArgument
        A bad ``t_end``, ``delay``, ``window`` or ``band``, a run that stops before the window ends, or a
        window that holds none of the run's sample times.
    """
    run = _validate.instance("run", run, ClosedLoopRun)
    t_end = _validate.positive("t_end", t_end, unit="s")
    target_angle = _validate.real("target_angle", target_angle, unit="rad")
    delay = _validate.real("delay", delay, low=0.0, unit="s")
    window = _validate.positive("window", window, unit="s")
    t, tip = run.t, np.abs(run.tip_deflection)
    stop = t_end + delay + window
    if t[-1] < stop - 1e-9 * max(1.0, stop):
        raise InvalidArgument(f"the run ends at {t[-1]:.6g} s, before the residual's window ends at "
                              f"t_end + delay + window = {stop:.6g} s; allowed: a run of at least {stop:.6g} s")
    sel = (t >= t_end + delay - 1e-9) & (t <= stop + 1e-9)
    if not sel.any():
        step = float(t[1] - t[0]) if t.size > 1 else math.nan
        raise InvalidArgument(f"window={window!r} s holds no sample time of the run in [{t_end + delay:.6g}, "
                              f"{stop:.6g}] s (sample time {step:.6g} s); allowed: window >= the sample time")
    peak = float(tip.max())
    band = 0.01 * peak if band is None else _validate.positive("band", band, unit="m")
    over = np.nonzero((tip > band) & (t >= t_end - 1e-9))[0]
    if over.size == 0:
        settling = 0.0
    elif over[-1] == t.size - 1:
        settling = math.inf
    else:
        settling = float(t[over[-1]] - t_end)
    return ClosedLoopMetrics(configuration=run.configuration, residual_tip=float(tip[sel].max()),
                             settling_time=settling, settling_band=band, peak_torque=float(np.abs(run.torque).max()),
                             final_angle_error=float(run.hub_angle[-1] - target_angle), peak_tip=peak,
                             saturated_samples=run.saturated_samples, t_end=t_end, delay=delay, window=window)


_LABELS = {"feedforward": "FF alone", "pd": "PD alone", "lqg": "FF + LQR/Kalman", "lqg_only": "LQR/Kalman alone",
           "collocated": "FF + collocated"}


@dataclasses.dataclass(frozen=True)
class ClosedLoopComparison:
    """The four configurations on one plant, with the same noise seed, disturbance and torque bound.

    Attributes
    ----------
    rows : tuple of ClosedLoopMetrics
        Feedforward alone, PD alone, feedforward + LQR/Kalman, feedforward + the collocated loop, in that order.
    runs : tuple of ClosedLoopRun
        The runs behind the rows.
    plant_modes : tuple of int
        The plant's modes.
    controller : TrackingController
        The LQR/Kalman design.
    pd : PDController
        The PD design.
    reference : ClosedLoopRun
        The design model's nominal run under the feedforward (y_ref, theta_ref of the loops).
    collocated : CollocatedController
        The collocated loop.
    """

    rows: tuple[ClosedLoopMetrics, ...]
    runs: tuple[ClosedLoopRun, ...]
    plant_modes: tuple[int, ...]
    controller: TrackingController
    pd: PDController
    reference: ClosedLoopRun
    collocated: CollocatedController

    @property
    def improvement(self) -> float:
        """Residual of feedforward alone over that of feedforward + LQR/Kalman [-]."""
        return self.rows[0].residual_tip / self.rows[2].residual_tip

    @property
    def collocated_improvement(self) -> float:
        """Residual of feedforward alone over that of feedforward + the collocated loop [-]."""
        return self.rows[0].residual_tip / self.rows[3].residual_tip

    def table(self) -> str:
        """The rows as a printable text table (residual :data:`RESIDUAL_AFTER_DEFINITION`).

        Returns
        -------
        str
        """
        r0 = self.rows[0]
        head = (f"{'':18s}{'residual tip':>14s}{'settling':>12s}{'peak torque':>13s}{'final angle err':>17s}"
                f"{'sat.':>6s}\n{'':18s}{f'[m] @+{r0.delay:g} s':>14s}{'[s]':>12s}{'[N m]':>13s}{'[rad]':>17s}"
                f"{'[-]':>6s}")
        lines = [head]
        for r in self.rows:
            lines.append(f"{_LABELS.get(r.configuration, r.configuration):18s}{r.residual_tip:14.3e}"
                         f"{r.settling_time:12.3f}{r.peak_torque:13.4f}{r.final_angle_error:17.3e}"
                         f"{r.saturated_samples:6d}")
        return "\n".join(lines)


def compare_closed_loop(controller: TrackingController, plant: ArmModel, feedforward: object, t_end: float,
                        target_angle: float, *, pd: PDController | None = None,
                        collocated: CollocatedController | None = None, torque_bound: float = math.inf,
                        disturbance: object | None = None, noise: bool = True, seed: int = 0, delay: float = 1.0,
                        window: float = 2.0) -> ClosedLoopComparison:
    """Run feedforward alone, PD alone, feedforward + LQR/Kalman and feedforward + collocated on one plant.

    The four runs share the plant, the seed (the same encoder noise), the disturbance and the torque
    bound; they run to the first sample at or after ``t_end + delay + window``. The reference (the design
    model's nominal run under the feedforward) is computed once: it gives the Kalman filter its y_ref and
    the PD loop its theta_ref.

    Parameters
    ----------
    controller : TrackingController
        The LQR/Kalman design (its model is the design model).
    plant : ArmModel
        The true plant.
    feedforward : TorqueInput or callable
        The feedforward torque T_ff(t) [N m], e.g. an :class:`~armocp.ocp.OcpResult`'s ``torque``.
    t_end : float
        End of the manoeuvre [s].
    target_angle : float
        The hub angle the manoeuvre should reach [rad].
    pd : PDController, optional
        Default :func:`~armocp.closed_loop.pd_hub_controller` of the design model at the controller's
        sample time and encoder noise.
    collocated : CollocatedController, optional
        Default :func:`~armocp.closed_loop.collocated_controller` of the design model at the controller's sample
        time and sensor noise.
    torque_bound : float
        Saturation of the motor torque [N m].
    disturbance : TorqueInput, callable, number or None
        External hub torque [N m].
    noise : bool
        Sensor noise on.
    seed : int
        Noise seed.
    delay, window : float
        Of the residual (:data:`RESIDUAL_AFTER_DEFINITION`) [s].

    Returns
    -------
    ClosedLoopComparison

    Raises
    ------
    InvalidType
        ``controller`` is not a :class:`~armocp.closed_loop.TrackingController`, ``plant`` not an
        :class:`~armocp.model.ArmModel` or ``collocated`` not a :class:`~armocp.closed_loop.CollocatedController`.
    InvalidArgument
        Bad times, bound or seed (as :func:`simulate_closed_loop`, :func:`closed_loop_metrics`).
    """
    controller = _validate.instance("controller", controller, TrackingController)
    plant = _validate.instance("plant", plant, ArmModel)
    t_end = _validate.positive("t_end", t_end, unit="s")
    delay = _validate.real("delay", delay, low=0.0, unit="s")
    window = _validate.positive("window", window, unit="s")
    Ts = controller.sample_time
    # the runs end on the first sample at or after the window's end (a loop has samples only at k T_s)
    t_final = Ts * math.ceil((t_end + delay + window) / Ts - 1e-9)
    if pd is None:
        encoder = dict(zip(controller.sensors, controller.noise_std)).get("hub_angle", SENSORS["hub_angle"][1])
        pd = pd_hub_controller(controller.model, sample_time=Ts, noise_std=encoder)
    if collocated is None:
        sigma = dict(zip(controller.sensors, controller.noise_std))
        collocated = collocated_controller(controller.model, sample_time=Ts,
                                           noise_std={s: sigma[s] for s in CollocatedController.sensors if s in sigma})
    collocated = _validate.instance("collocated", collocated, CollocatedController)
    if not math.isclose(collocated.sample_time, Ts, rel_tol=1e-12):
        raise InvalidArgument(f"collocated has sample time {collocated.sample_time!r} s; allowed: the controller's, "
                              f"{Ts!r} s")
    ref = simulate_closed_loop(controller.model, feedforward, t_final, sample_time=Ts, noise=False)
    common = dict(t_final=t_final, reference=ref, torque_bound=torque_bound, disturbance=disturbance, noise=noise,
                  seed=seed)
    ref_c = dict(common, reference=ref if collocated.model is controller.model else None)
    runs = (simulate_closed_loop(plant, feedforward, sample_time=Ts, **common),
            simulate_closed_loop(plant, None, controller=pd, **common),
            simulate_closed_loop(plant, feedforward, controller=controller, **common),
            simulate_closed_loop(plant, feedforward, controller=collocated, **ref_c))
    rows = tuple(closed_loop_metrics(r, t_end, target_angle, delay=delay, window=window) for r in runs)
    return ClosedLoopComparison(rows=rows, runs=runs, plant_modes=plant.modes, controller=controller, pd=pd,
                                reference=ref, collocated=collocated)
