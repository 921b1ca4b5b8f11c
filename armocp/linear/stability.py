"""Stability maps: the largest growth rate over hub speed and a parameter."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .campbell_diagram import campbell
from .frame import Hub


@dataclasses.dataclass(frozen=True)
class StabilityMap:
    """Largest real part of the eigenvalues [1/s] over a grid of hub speed and a parameter.

    Parameters
    ----------
    hub_speeds : ndarray, shape (n_speeds,)
        Hub speeds Omega [rad/s] of the grid.
    parameter : str
        Name of the parameter varied (a label for the plot, e.g. "Psi" or "S").
    values : ndarray, shape (n_values,)
        Values of the parameter, each passed to the model factory (in the parameter's own units).
    max_real : ndarray, shape (n_values, n_speeds)
        Largest real part of the eigenvalues [1/s] of each model at each speed (> ``tol``: unstable).
    first_unstable_speed : ndarray, shape (n_values,)
        Lowest grid speed [rad/s] at which each model is unstable; nan when stable over the grid.
    hub : str
        ``"prescribed"`` or ``"free"``, as passed to :func:`stability_map`.
    """

    hub_speeds: NDArray[np.float64]
    parameter: str
    values: NDArray[np.float64]
    max_real: NDArray[np.float64]          # (n_values, n_speeds)
    first_unstable_speed: NDArray[np.float64]   # (n_values,), nan when stable over the grid
    hub: str

    def plot(self, path=None, *, title: str = ""):
        """The map: the largest growth rate (clipped at 0: stable) over hub speed and parameter value,
        with the first unstable speed of each value marked.

        Parameters
        ----------
        path : path, optional
            Write a PNG there (the figure is then closed).
        title : str
            Title (default: "stability map (<hub> hub)").

        Returns
        -------
        matplotlib Figure
        """
        import matplotlib
        if path is not None:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
        im = ax.pcolormesh(self.hub_speeds, self.values, np.maximum(self.max_real, 0.0), shading="auto", cmap="magma_r")
        fig.colorbar(im, ax=ax, label="largest Re(λ) [1/s] (0: stable)")
        ax.plot(self.first_unstable_speed, self.values, "c.", ms=4, label="first unstable speed")
        ax.set_xlabel("hub speed Ω [rad/s]")
        ax.set_ylabel(self.parameter)
        ax.set_title(title or f"stability map ({self.hub} hub)")
        if path is not None:
            fig.savefig(path, dpi=120)
            plt.close(fig)
        return fig


def stability_map(model_factory, hub_speeds: ArrayLike, parameter: str, values: Sequence[float],
                  hub: Hub = "prescribed", *, tol: float = 1e-8) -> StabilityMap:
    """Largest Re(lambda) over (Omega, value) for models ``model_factory(value)`` (e.g. Psi or S).

    ``tol`` [1/s] is the growth rate counted as unstable (round-off gives ~1e-12).

    Parameters
    ----------
    model_factory : callable
        ``model_factory(value) -> ArmModel``: the model at one value of the parameter (a rigid or
        isotropic base; see :func:`campbell`).
    hub_speeds : array, shape (n_speeds,)
        Hub speeds Omega [rad/s].
    parameter : str
        Name of the parameter varied, recorded in the result (a label; ``model_factory`` applies it).
    values : sequence of float, shape (n_values,)
        Values of the parameter passed to ``model_factory`` (in the parameter's own units).
    hub : {"prescribed", "free"}
        Ideal drive or torque-free hub.
    tol : float
        Growth rate [1/s] above which a speed counts as unstable.

    Returns
    -------
    StabilityMap
        ``max_real`` of shape (n_values, n_speeds) and the first unstable speed of each value.

    Raises
    ------
    InvalidArgument
        From :func:`campbell`: ``hub_speeds`` is empty or not finite, ``hub`` is neither
        "prescribed" nor "free", or a model's base is anisotropic (S1 != S2) and a speed is
        nonzero.
    AnalysisError
        From :func:`campbell`: no relative equilibrium found for a model at one of the speeds.
    """
    speeds = np.asarray(hub_speeds, dtype=float).ravel()
    vals = np.asarray(values, dtype=float).ravel()
    out = np.empty((vals.size, speeds.size))
    first = np.full(vals.size, np.nan)
    for i, v in enumerate(vals):
        res = campbell(model_factory(v), speeds, hub)
        out[i] = np.nanmax(res.growth, axis=1)
        unstable = np.flatnonzero(out[i] > tol)
        if unstable.size:
            first[i] = speeds[unstable].min()               # the lowest, in whatever order the grid came
    return StabilityMap(hub_speeds=speeds, parameter=parameter, values=vals, max_real=out,
                        first_unstable_speed=first, hub=hub)
