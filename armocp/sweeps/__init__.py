"""Parameter sweeps: :func:`sweep` runs a function over a grid of cases (in-process, in a process pool, on any
executor or a Dask cluster); :class:`SweepResult` is its table (one row per case, CSV in and out)."""

from .result import SweepResult as SweepResult
from .runner import sweep as sweep

__all__ = ["SweepResult", "sweep"]
