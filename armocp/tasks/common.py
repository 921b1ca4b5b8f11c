"""What every task's summary and output share: the summary's header, the trajectory files, plots drawn beside the work."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

from ..model import ArmModel
from ..parameters import UNITS as PARAMETER_UNITS
from ..problems import PARAMETER_FIELDS, Problem
from ..trajectory import Trajectory

__all__: list[str] = []


def header(problem: Problem, model: ArmModel) -> dict[str, Any]:
    return {
        "problem": problem.name, "description": problem.description, "source": problem.source,
        "task": problem.task, "modes": list(problem.modes), "formulation": problem.formulation,
        "basis": model.basis,
        "parameters": {k: getattr(problem.params, k) for k in PARAMETER_FIELDS},
        "parameter_units": dict(PARAMETER_UNITS),
        "linear_clamped_frequencies_rad_s": [float(w) for w in model.natural_frequencies],
    }


def save_trajectory(problem: Problem, traj: Trajectory, out: Path, title: str, *, draw: Drawing | None = None) -> None:
    """``trajectory.csv``, ``.npz`` and ``.png`` as the problem's ``[output]`` asks; the plot by ``draw`` if given."""
    if problem.outputs["csv"]:
        traj.save(out / "trajectory.csv")
    if problem.outputs["npz"]:
        traj.save(out / "trajectory.npz")
    if problem.outputs["plots"]:
        from ..plotting import write_trajectory_plot
        (draw.submit if draw is not None else _now)(write_trajectory_plot, traj, out / "trajectory.png", title=title)


def _now(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
    fn(*args, **kwargs)


def _import_matplotlib() -> None:
    import matplotlib.backends.backend_agg  # noqa: F401  (what armocp.plotting draws a written figure with)
    import matplotlib.figure  # noqa: F401


class Drawing:
    """Plots drawn in one background thread, in the order submitted, beside the task's computation.

    matplotlib is imported in that thread at once (about half a second, most of it while the computation runs in
    CasADi, which lets go of Python's lock); :mod:`armocp.plotting` draws a figure that it writes to a file on a
    canvas of its own, outside pyplot, so another thread may draw it. Made by :func:`drawing`, which waits for
    every plot at the end of its block.
    """

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="armocp-plots")
        self._jobs: list[Future[Any]] = [self._pool.submit(_import_matplotlib)]

    def submit(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        """Call ``fn(*args, **kwargs)`` in the drawing thread, after the plots submitted before."""
        self._jobs.append(self._pool.submit(fn, *args, **kwargs))

    def close(self, *, cancel: bool = False) -> None:
        """Wait for the plots (``cancel``: drop those not started) and raise the first one's error, if any."""
        self._pool.shutdown(wait=True, cancel_futures=cancel)
        for job in self._jobs:
            if not job.cancelled():
                job.result()


@contextlib.contextmanager
def drawing(enabled: bool) -> Iterator[Drawing | None]:
    """A :class:`Drawing` for the block (None if ``enabled`` is false: no plots); every plot is written when the
    block ends. A block that raises drops the plots not started and raises its own error, not a plot's."""
    if not enabled:
        yield None
        return
    draw = Drawing()
    try:
        yield draw
    except BaseException:
        with contextlib.suppress(Exception):
            draw.close(cancel=True)
        raise
    draw.close()
