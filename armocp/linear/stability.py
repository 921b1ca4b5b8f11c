"""Stability maps: the largest growth rate over hub speed and a parameter."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .campbell import campbell
from .frame import Hub


@dataclasses.dataclass(frozen=True)
class StabilityMap:
    """Largest real part of the eigenvalues [1/s] over a grid of hub speed and a parameter."""

    hub_speeds: NDArray[np.float64]
    parameter: str
    values: NDArray[np.float64]
    max_real: NDArray[np.float64]          # (n_values, n_speeds)
    first_unstable_speed: NDArray[np.float64]   # (n_values,), nan when stable over the grid
    hub: str

    def plot(self, path=None, *, title: str = ""):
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
            first[i] = speeds[unstable[0]]
    return StabilityMap(hub_speeds=speeds, parameter=parameter, values=vals, max_real=out,
                        first_unstable_speed=first, hub=hub)
