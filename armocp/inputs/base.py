"""The torque input's interface: numpy evaluation, a CasADi expression, breakpoints and pieces."""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TorqueInput"]


class TorqueInput:
    """Base class. Subclasses define ``evaluate`` (numpy) and ``expression`` (CasADi)."""

    #: times [s] where the torque or one of its first derivatives jumps (sorted); the integrator restarts there
    breakpoints: NDArray[np.float64] = np.empty(0)

    def __call__(self, t: ArrayLike) -> NDArray[np.float64] | float:
        """Torque [N m] at time(s) t [s]; numpy-vectorised, a float for a scalar t.

        Parameters
        ----------
        t : float or array_like
            Time(s) [s], any shape.

        Returns
        -------
        float or ndarray
            Torque [N m]: a float for a scalar t, else an array of t's shape.
        """
        arr = np.asarray(t, dtype=float)
        out = self.evaluate(np.atleast_1d(arr))
        return float(out[0]) if arr.ndim == 0 else out.reshape(arr.shape)

    def evaluate(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """The torque at an array of times (what :meth:`__call__` calls; subclasses define it).

        Parameters
        ----------
        t : ndarray, shape (n,)
            Times [s].

        Returns
        -------
        ndarray, shape (n,)
            Torque [N m].
        """
        raise NotImplementedError

    def expression(self, t: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """The torque as a CasADi expression of time (for integrators and transcriptions).

        Parameters
        ----------
        t : SX or MX
            Time [s], a scalar symbol.

        Returns
        -------
        SX or MX
            Torque [N m].
        """
        raise NotImplementedError

    #: length of the parameter vector of :meth:`piece_expression` (0: the whole expression of time)
    n_piece_parameters: int = 0

    @property
    def piece_times(self) -> NDArray[np.float64]:
        """Times [s] where the piece parameters change (sorted; the breakpoints by default)."""
        return self.breakpoints

    def piece_expression(self, t: ca.SX | ca.MX, c: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """The torque [N m] on one stretch as an expression of time and the stretch's parameters.

        Parameters
        ----------
        t : SX or MX
            Time [s].
        c : SX or MX, shape (n_piece_parameters,)
            The stretch's parameters (see :meth:`piece_parameters`).

        Returns
        -------
        SX or MX
        """
        return self.expression(t)

    def piece_parameters(self, t0: float, t1: float) -> NDArray[np.float64]:
        """The parameters of :meth:`piece_expression` on [t0, t1], a stretch with no piece time inside.

        Parameters
        ----------
        t0, t1 : float
            Ends of the stretch [s].

        Returns
        -------
        ndarray, shape (n_piece_parameters,)
        """
        return np.empty(0)
