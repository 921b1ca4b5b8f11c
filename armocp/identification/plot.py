"""The fit report's figure: each recorded output measured against fitted, and the residuals (matplotlib, imported
when drawn)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .recording import OUTPUT_UNITS

if TYPE_CHECKING:  # pragma: no cover
    from .fit import IdentificationResult

__all__ = ["plot_fit"]


def plot_fit(result: IdentificationResult, path: str | Path | None = None, *, title: str = "") -> Any:
    """Measured against fitted (left) and the residuals over the noise std (right), one row per output.

    Parameters
    ----------
    result : IdentificationResult
        From :func:`~armocp.identification.identify`.
    path : path, optional
        Write a PNG there (the figure then has a canvas of its own, outside pyplot).
    title : str
        Figure title (default: the fitted values).

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(result.residuals)
    size = (11, 2.4 * len(names) + 0.8)
    if path is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=size)
    else:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=size)
        FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(len(names), 2, sharex=True, squeeze=False))
    t = result.t
    for row, name in zip(axes, names):
        measured = result.fitted[name] + result.residuals[name]
        row[0].plot(t, measured, ".", ms=1.5, color="0.5", label="measured")
        row[0].plot(t, result.fitted[name], lw=1.0, color="C0", label="fitted")
        row[0].set_ylabel(f"{name} [{OUTPUT_UNITS[name]}]")
        sigma = result.noise[name]
        row[1].plot(t, result.residuals[name] / sigma, lw=0.6, color="C3")
        row[1].set_ylabel(f"residual / {sigma:.2g} {OUTPUT_UNITS[name]}")
        for ax in row:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    fitted = ", ".join(f"{n} {v:.5g} ± {1.96 * s:.2g}" for n, v, s in zip(result.names, result.values, result.std))
    fig.suptitle(title or f"{fitted} ({result.status})", fontsize=10)
    fig.subplots_adjust(left=0.09, right=0.985, bottom=0.07, top=0.93, wspace=0.25, hspace=0.12)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
