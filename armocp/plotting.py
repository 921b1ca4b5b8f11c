"""Plots: time histories in the layout of the paper's Figs. 4-21, Floquet growth rates, sweeps (SI units, labelled axes)."""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .errors import InvalidArgument
from .trajectory import Trajectory

__all__ = ["plot_trajectory", "plot_tip", "plot_growth_rates", "plot_sweep", "plot_range_check"]


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - a GUI backend that is already running
            pass
    import matplotlib.pyplot as plt

    return plt


def _figure(path: str | Path | None, **kwargs):
    """A new figure: with a canvas of its own (Agg, outside pyplot: any thread may draw it, and pyplot is not
    imported) when it is only written to ``path``; pyplot's when it is to be shown (a notebook, a window)."""
    if path is None:
        return _plt().figure(**kwargs)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _finish(fig, path: str | Path | None):
    """Write the figure as a PNG when ``path`` is given; return it."""
    if path is not None:
        fig.savefig(path, dpi=120, pil_kwargs={"compress_level": 1})    # a fifth faster than the default 6, 17 % larger
    return fig


#: the six panels of :func:`plot_trajectory`: (output, axis label, scale from its SI unit)
_PANELS = [("hub_angle", "hub angle θ [deg]", 180 / math.pi), ("hub_speed", "hub speed θ' [rad/s]", 1.0),
           ("base_X", "base X [µm]", 1e6), ("base_Y", "base Y [µm]", 1e6),
           ("tip_deflection", "tip deflection [mm]", 1e3), ("torque", "hub torque T [N m]", 1.0)]

#: figures of :func:`write_trajectory_plot` written and emptied, by whether they have a title: their panels and ticks
#: are drawn on again (making them is about half of a figure's cost)
_spare: dict[bool, list] = {}
_spare_lock = threading.Lock()


def plot_trajectory(traj: Trajectory, path: str | Path | None = None, *, title: str = "", labels: Sequence[str] = ()):
    """Hub angle, hub speed, base X and Y, tip deflection and torque against time.

    ``traj`` may be one Trajectory or a sequence of them (overlaid, named by ``labels``).
    Returns the matplotlib Figure; writes a PNG when ``path`` is given.

    Parameters
    ----------
    traj : Trajectory or sequence of Trajectory
        The time histories to draw (overlaid); time in s, angles drawn in deg, base in µm, tip in mm.
    path : path, optional
        Write a PNG there (and close the figure).
    title : str
        Figure title.
    labels : sequence of str
        Legend entry of each trajectory (no legend when empty).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _trajectory_figure(_figure(path, figsize=(11, 8)), bool(title))
    _draw_trajectories(fig, traj, title, labels)
    return _finish(fig, path)


def _trajectory_figure(fig, titled: bool):
    """``fig`` with the six empty panels of :func:`plot_trajectory` (room for a title if ``titled``)."""
    # fixed margins, not a layout engine: constrained layout measures every label in an extra draw and
    # doubled the cost of the figure (the main job draws two)
    axes = fig.subplots(3, 2, sharex=True)
    fig.subplots_adjust(left=0.08, right=0.985, bottom=0.065, top=0.93 if titled else 0.975, wspace=0.2, hspace=0.08)
    for ax, (_, label, _) in zip(axes.ravel(), _PANELS):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    return fig


def _draw_trajectories(fig, traj, title: str, labels: Sequence[str]) -> None:
    """The time histories of :func:`plot_trajectory` on the empty panels of :func:`_trajectory_figure`."""
    trajs = [traj] if isinstance(traj, Trajectory) else list(traj)
    labels = list(labels) or [None] * len(trajs)
    axes = fig.axes
    for ax, (key, _, scale) in zip(axes, _PANELS):
        for tr, lab in zip(trajs, labels):
            y = tr.u if key == "torque" else tr.outputs[key]
            ax.plot(tr.t, scale * np.asarray(y), lw=1.0, label=lab)
    if any(labels):
        axes[0].legend(fontsize=8)
    if title:
        fig.suptitle(title)


def write_trajectory_plot(traj: Trajectory | Sequence[Trajectory], path: str | Path, *, title: str = "",
                      labels: Sequence[str] = ()) -> None:
    """:func:`plot_trajectory` written to ``path`` (the same file, byte for byte), on the panels of an earlier
    call's figure where there is one (emptied): the tasks' plots. Returns nothing: the figure is drawn on again.

    Parameters
    ----------
    traj : Trajectory or sequence of Trajectory
        As :func:`plot_trajectory`'s.
    path : path
        The PNG to write.
    title : str
        Figure title.
    labels : sequence of str
        Legend entry of each trajectory (no legend when empty).
    """
    key = bool(title)
    with _spare_lock:
        spare = _spare.get(key)
        fig = spare.pop() if spare else None
    if fig is None:
        fig = _trajectory_figure(_figure(path, figsize=(11, 8)), key)
    _draw_trajectories(fig, traj, title, labels)      # (a figure that fails here is not kept: half drawn)
    _finish(fig, path)
    for ax in fig.axes:                         # emptied as a new figure is: no lines, no legend, limits unset
        for line in list(ax.lines):
            line.remove()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        ax.set_prop_cycle(None)
        ax.relim()
        ax.set_autoscale_on(True)
    with _spare_lock:
        _spare.setdefault(key, []).append(fig)


def plot_tip(trajs: Sequence[Trajectory], labels: Sequence[str], path: str | Path | None = None, *, title: str = ""):
    """Tip deflection [mm] of several trajectories against time (the paper's Figs. 8-21).

    Parameters
    ----------
    trajs : sequence of Trajectory
        The time histories to overlay.
    labels : sequence of str
        Legend entry of each trajectory, in the same order.
    path : path, optional
        Write a PNG there (and close the figure).
    title : str
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure(path, figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    for tr, lab in zip(trajs, labels):
        ax.plot(tr.t, 1e3 * tr.tip_deflection, lw=1.0, label=lab)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("tip deflection [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return _finish(fig, path)


def plot_growth_rates(hub_speeds: ArrayLike, growth: ArrayLike, path: str | Path | None = None, *, title: str = ""):
    """Floquet growth rate ln|mu| / T [1/s] against hub speed [rad/s]; speeds without a periodic orbit dotted.

    Parameters
    ----------
    hub_speeds : array, shape (n,)
        Hub speeds [rad/s].
    growth : array, shape (n,)
        Growth rate of the largest multiplier [1/s] (> 0: unstable); nan where no periodic orbit
        was found (drawn as a dotted red vertical line).
    path : path, optional
        Write a PNG there (and close the figure).
    title : str
        Title; " (dotted: no periodic orbit found)" is added when there are such speeds.

    Returns
    -------
    matplotlib.figure.Figure
    """
    speeds, growth = np.asarray(hub_speeds, dtype=float), np.asarray(growth, dtype=float)
    fig = _figure(path, figsize=(7, 3.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(speeds, growth, "o-", label="growth rate")
    ax.axhline(0.0, color="0.5", lw=0.8)
    no_orbit = speeds[np.isnan(growth)]
    for k, w in enumerate(no_orbit):
        ax.axvline(w, color="r", ls=":", lw=0.8, label="no periodic orbit found" if k == 0 else None)
    ax.set_xlabel("hub speed Ω [rad/s]")
    ax.set_ylabel("growth rate ln|μ|/T [1/s]")
    ax.set_title(title + (" (dotted: no periodic orbit found)" if no_orbit.size else ""))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(fig, path)


def plot_sweep(values: Sequence[float], columns: Mapping[str, Sequence[float]], path: str | Path | None = None, *,
               parameter: str = "", title: str = ""):
    """One panel per result of a sweep against the swept parameter.

    Parameters
    ----------
    values : sequence of float
        The swept parameter's values (the x axis).
    columns : mapping of str to sequence of float
        Each result's values, one per parameter value; the key (e.g. a dotted summary key whose
        last part names the unit, ``..._m``) labels the panel.
    path : path, optional
        Write a PNG there (and close the figure).
    parameter : str
        Name of the swept parameter (the x label).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InvalidArgument
        ``columns`` is empty.
    """
    if not columns:
        raise InvalidArgument("plot_sweep needs at least one column of results")
    fig = _figure(path, figsize=(7, 2.4 * len(columns)), layout="constrained")
    axes = fig.subplots(len(columns), 1, sharex=True, squeeze=False)
    for ax, (name, ys) in zip(axes[:, 0], columns.items()):
        ax.plot(values, ys, "o-")
        ax.set_ylabel(name.split(".")[-1], fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel(parameter)
    if title:
        fig.suptitle(title)
    return _finish(fig, path)


#: the axis label of each range parameter (:data:`armocp.ocp.RANGE_KEYS`), in its unit
_RANGE_LABELS = {"rigidity": "EI factor", "tip_mass": "tip mass [kg]", "base_stiffness": "base stiffness factor",
                "setting_angle": "setting angle Ψ [rad]", "damping": "damping ratio ζ"}


def plot_range_check(check, path: str | Path | None = None, *, title: str = "",
                     labels: Sequence[str] = ("design model", "richer model")):
    """The residual of a range design over its range: against the parameter, or a heat map for two.

    One parameter: the residual tip amplitude (log scale) on the design model and on the richer
    model against the parameter, the bar (``check.tolerance``) as a dashed line, the points the
    design was solved on as markers on it, the worst point ringed. Two: one heat map per model of
    log10 of the residual over the grid (from three decades below the bar), the bar's contour as a
    white line, the design points as white crosses (their legend below the maps).
    Three or more: per parameter, the worst residual over the others against it.

    Parameters
    ----------
    check : RangeCheck
        ``OcpResult.range_check`` (:class:`armocp.ocp.RangeCheck`): the grid, the residuals [m] on it, the bar [m]
        and the design points.
    path : path, optional
        Write a PNG there (and close the figure).
    title : str
        Figure title (default: whether the bar is met, the worst residual and the bar).
    labels : (str, str)
        The names of the design model and of the richer model (e.g. with their modes).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InvalidArgument
        A check without parameters or points.
    """
    names = tuple(check.parameters)
    points = np.asarray(check.points, dtype=float).reshape(-1, len(names)) if names else np.empty((0, 0))
    if not names or points.shape[0] == 0:
        raise InvalidArgument(f"plot_range_check needs a RangeCheck with parameters and points, got parameters={names!r}"
                              f" and {points.shape[0]} points")
    design = np.asarray(check.residual, dtype=float)
    richer = np.asarray(check.residual_richer, dtype=float)
    has_richer = bool(np.isfinite(richer).any())
    dpoints = np.asarray(check.design_points, dtype=float).reshape(-1, len(names))
    label = [_RANGE_LABELS.get(n, n) for n in names]
    if len(names) == 2:
        return _range_heat_map(check, names, label, points, design, richer if has_richer else None, dpoints, path,
                               title, tuple(labels))
    fig = _figure(path, figsize=(7, 3.6) if len(names) == 1 else (7, 2.6 * len(names)), layout="constrained")
    axes = fig.subplots(len(names), 1, squeeze=False)[:, 0]
    floor = 1e-12                       # a residual of zero on a log axis
    for k, ax in enumerate(axes):
        x = points[:, k]
        xs = np.unique(x)

        def worst_at(r: np.ndarray, x: np.ndarray = x, xs: np.ndarray = xs) -> np.ndarray:
            return np.array([np.nanmax(np.where(x == v, r, np.nan)) for v in xs])       # the worst over the others
        ax.semilogy(xs, np.maximum(worst_at(design), floor), "o-", ms=3, lw=1.2, label=labels[0])
        if has_richer:
            with np.errstate(invalid="ignore"):
                rich = worst_at(np.where(np.isfinite(richer), richer, -np.inf))
            ok = np.isfinite(rich)
            ax.semilogy(xs[ok], np.maximum(rich[ok], floor), "s--", ms=3, lw=1.0, label=labels[1])
        ax.axhline(check.tolerance, color="k", ls=":", lw=1.0, label=f"bar {check.tolerance:.3g} m")
        if dpoints.size:
            ax.plot(dpoints[:, k], np.full(len(dpoints), check.tolerance), "v", color="C3", ms=7, ls="none",
                    label="design points")
        ax.plot([check.worst_point[names[k]]], [max(check.worst, floor)], "o", mfc="none", mec="C3", ms=11,
                label=f"worst {check.worst:.3g} m")
        ax.set_xlabel(label[k])
        ax.set_ylabel("residual tip amplitude [m]" if len(names) == 1 else "worst residual [m]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(title or f"{'met' if check.met else 'NOT met'}: worst residual {check.worst:.3g} m, bar "
                          f"{check.tolerance:.3g} m")
    return _finish(fig, path)


def _range_heat_map(check, names, label, points, design, richer, dpoints, path, title, labels):
    """plot_range_check of two parameters: log10 residual over the grid, one panel per model."""
    from matplotlib.colors import Normalize

    xs, ys = np.unique(points[:, 0]), np.unique(points[:, 1])
    panels = [(labels[0], design)] + ([(labels[1], richer)] if richer is not None else [])
    grids = []
    for _, r in panels:
        z = np.full((len(ys), len(xs)), np.nan)
        z[np.searchsorted(ys, points[:, 1]), np.searchsorted(xs, points[:, 0])] = r
        grids.append(np.log10(np.maximum(z, 1e-12)))
    bar = math.log10(check.tolerance)
    finite = np.concatenate([g[np.isfinite(g)] for g in grids] + [np.array([bar])])
    # from three decades below the bar (a residual that vanishes at the nominal point would take the scale)
    norm = Normalize(vmin=max(float(finite.min()), bar - 3.0), vmax=max(float(finite.max()), bar + 0.5))
    fig = _figure(path, figsize=(5.2 * len(panels), 4.2), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (name, _), z in zip(axes, panels, grids):
        mesh = ax.pcolormesh(xs, ys, z, shading="nearest", cmap="viridis", norm=norm)
        if len(xs) > 1 and len(ys) > 1 and np.nanmin(z) < bar < np.nanmax(z):
            ax.contour(xs, ys, z, levels=[bar], colors="w", linewidths=1.2, linestyles="solid")
        if dpoints.size:
            ax.plot(dpoints[:, 0], dpoints[:, 1], "X", mfc="w", mec="k", ms=9, mew=0.8, ls="none", label="design points")
        ax.plot([check.worst_point[names[0]]], [check.worst_point[names[1]]], "o", mfc="none", mec="r", ms=12, mew=1.5,
                ls="none", label="worst (either model)")
        ax.set_xlabel(label[0])
        ax.set_ylabel(label[1])
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)   # below: off the map
    fig.colorbar(mesh, ax=list(axes), label="log10 residual tip amplitude [m]", extend="min")
    fig.suptitle(title or f"{'met' if check.met else 'NOT met'}: worst residual {check.worst:.3g} m, bar "
                          f"{check.tolerance:.3g} m (white line)")
    return _finish(fig, path)
