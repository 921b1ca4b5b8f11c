"""The shooting methods: the model integrated whole, the torque on its own grid.

:mod:`.single` is single shooting (:func:`solve_single_shooting`: Newton iterations whose steps are the
linearised model's, :mod:`.linear_step`), the default method for a fixed-time problem; :mod:`.multiple` is
multiple shooting with CVODES on every interval and IPOPT (:func:`solve_multiple_shooting`), the cross-check.
"""

from .linear_step import default_intervals as default_intervals
from .linear_step import linear_feasible as linear_feasible
from .linear_step import torque_knots as torque_knots
from .multiple import solve_multiple_shooting as solve_multiple_shooting
from .single import solve_single_shooting as solve_single_shooting

__all__ = ["solve_single_shooting", "solve_multiple_shooting", "linear_feasible", "torque_knots", "default_intervals"]
