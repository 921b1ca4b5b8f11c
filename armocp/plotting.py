"""Time-history plots in the layout of the paper's Figs. 4-21 (SI units, labelled axes)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .simulate import Trajectory

__all__ = ["plot_trajectory", "plot_tip"]


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - a GUI backend that is already running
            pass
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, path: str | Path | None):
    """Write the figure as a PNG and close it when ``path`` is given; return it."""
    if path is not None:
        fig.savefig(path, dpi=120)
        _plt().close(fig)
    return fig


def plot_trajectory(traj: Trajectory, path: str | Path | None = None, *, title: str = "", labels: Sequence[str] = ()):
    """Hub angle, hub speed, base X and Y, tip deflection and torque against time.

    ``traj`` may be one Trajectory or a sequence of them (overlaid, named by ``labels``).
    Returns the matplotlib Figure; writes a PNG when ``path`` is given.
    """
    plt = _plt()
    trajs = [traj] if isinstance(traj, Trajectory) else list(traj)
    labels = list(labels) or [None] * len(trajs)
    panels = [("hub_angle", "hub angle θ [deg]", 180 / math.pi), ("hub_speed", "hub speed θ' [rad/s]", 1.0),
              ("base_X", "base X [µm]", 1e6), ("base_Y", "base Y [µm]", 1e6),
              ("tip_deflection", "tip deflection [mm]", 1e3), ("torque", "hub torque T [N m]", 1.0)]
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True, constrained_layout=True)
    for ax, (key, label, scale) in zip(axes.ravel(), panels):
        for tr, lab in zip(trajs, labels):
            y = tr.u if key == "torque" else tr.outputs[key]
            ax.plot(tr.t, scale * np.asarray(y), lw=1.0, label=lab)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    if any(labels):
        axes[0, 0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return _finish(fig, path)


def plot_tip(trajs: Sequence[Trajectory], labels: Sequence[str], path: str | Path | None = None, *, title: str = ""):
    """Tip deflection [mm] of several trajectories against time (the paper's Figs. 8-21)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    for tr, lab in zip(trajs, labels):
        ax.plot(tr.t, 1e3 * tr.tip_deflection, lw=1.0, label=lab)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("tip deflection [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return _finish(fig, path)
