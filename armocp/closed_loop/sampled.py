"""The interface a discrete controller implements for :func:`armocp.closed_loop.simulate_closed_loop` to run it.

The LQR/Kalman loop (:class:`~armocp.closed_loop.TrackingController`) and the PD hub loop
(:class:`~armocp.closed_loop.PDController`) are built into the loop; any other controller (a predictive
controller, a collocated loop, one a user writes) subclasses :class:`SampledController`: the loop calls
:meth:`~SampledController.reset` once, then at each sample :meth:`~SampledController.command` with what the
sensors read and :meth:`~SampledController.applied` with the torque the saturation let through.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["SampledController"]


class SampledController(abc.ABC):
    """A controller that :func:`~armocp.closed_loop.simulate_closed_loop` runs at its sample time.

    A subclass sets the attributes below (as class or instance attributes) and implements :meth:`reset` and
    :meth:`command`; :meth:`applied`, :meth:`estimate` and :meth:`stats` have defaults.

    Attributes
    ----------
    configuration : str
        The name the run carries in :attr:`~armocp.closed_loop.ClosedLoopRun.configuration`, e.g. ``"mpc"``.
    sample_time : float
        [s], > 0.
    sensors : tuple of str
        The measurements it reads, names of :data:`~armocp.closed_loop.SENSORS`.
    noise_std : tuple of float
        Each sensor's noise standard deviation in its unit (what the loop adds with ``noise=True``).
    model : ArmModel or None
        The design model: the loop's reference run (the nominal run under the feedforward, without feedback) is
        simulated on it when none is given; None: on the plant.
    needs_reference : bool
        Whether :meth:`reset` needs the reference run (default True).
    estimate_names : tuple of str
        Names of the rows :meth:`estimate` returns (default none).
    """

    configuration: str = "sampled"
    sample_time: float
    sensors: tuple[str, ...]
    noise_std: tuple[float, ...]
    model: Any = None
    needs_reference: bool = True
    estimate_names: tuple[str, ...] = ()

    @abc.abstractmethod
    def reset(self, t: NDArray[np.float64], feedforward: NDArray[np.float64], reference: Any,
              torque_bound: float) -> None:
        """Start a run; called once before the first sample (a controller keeps no memory from an earlier run).

        Parameters
        ----------
        t : ndarray, shape (n,)
            The run's sample times t_k [s].
        feedforward : ndarray, shape (n,)
            The feedforward T_ff(t_k) [N m] (zeros without one).
        reference : ClosedLoopRun or None
            The design model's nominal run under the feedforward from t_0, without feedback; None when
            ``needs_reference`` is False.
        torque_bound : float
            The saturation [N m] (inf: none).
        """

    @abc.abstractmethod
    def command(self, k: int, measured: Mapping[str, float]) -> float:
        """The torque command at sample k, before saturation.

        Parameters
        ----------
        k : int
            The sample's index (t_k = t[k] of :meth:`reset`).
        measured : mapping of str to float
            What each of :attr:`sensors` reads at t_k, noise included, in its unit.

        Returns
        -------
        float
            The command [N m]; a value that is not finite stops the run (status ``"controller_failure"``).
        """

    def applied(self, k: int, torque: float) -> None:
        """Take note of the torque held from sample k on, after saturation (an observer updates with it).

        Parameters
        ----------
        k : int
            The sample's index.
        torque : float
            The applied torque [N m]. The default does nothing.
        """
        return None

    def estimate(self) -> NDArray[np.float64]:
        """The state estimate after the last :meth:`command`.

        Returns
        -------
        ndarray, shape (len(estimate_names),)
            Default: empty.
        """
        return np.zeros(len(self.estimate_names))

    def stats(self) -> dict[str, Any]:
        """Figures of the run, stored as ``ClosedLoopRun.stats["controller"]``.

        Returns
        -------
        dict
            E.g. each step's solve time; default empty.
        """
        return {}
