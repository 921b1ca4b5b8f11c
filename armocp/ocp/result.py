"""What a solve returns: the result and its verification."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..inputs import PiecewiseQuadraticTorque
from ..simulate import Trajectory


@dataclasses.dataclass(frozen=True)
class Verification:
    """The optimal torque re-simulated by CVODES (rtol 1e-10) over the manoeuvre and a coast.

    residual_tip_amplitude [m]: largest |tip deflection| over the coast (the amplitude about the
    rest state; :func:`armocp.manoeuvre_summary` reports the largest |tip - mean|, which differs by
    the coast's mean offset, ~1 % here), residual_base_amplitude [m] likewise, final_angle_error
    [rad] at the end of the manoeuvre, state_mismatch: largest |x_collocation - x_simulated| at the
    mesh points, each state scaled by its largest magnitude along the manoeuvre (dimensionless).
    """

    residual_tip_amplitude: float
    residual_base_amplitude: float
    final_angle_error: float
    state_mismatch: float
    coast: float
    trajectory: Trajectory


@dataclasses.dataclass(frozen=True)
class OcpResult:
    """Result of :func:`solve_rest_to_rest`: status, cost, statistics, the torque and its verification.

    ``cost`` is the NLP's objective [s]: time integrals of dimensionless ratios, each normalised by the manoeuvre's own
    magnitudes (T_n = 2 pi I angle / duration^2, T'_n = 2 pi T_n / duration, T''_n = 2 pi T'_n /
    duration), e.g. int (T'' / T''_n)^2 dt for the jerk objective.

    ``robust`` holds the verification of each robust model (same torque), in the order given.
    """

    status: str                    # "solved", "infeasible", "iteration_limit", "time_limit", "failed", "not_converged"
    message: str
    cost: float
    torque: PiecewiseQuadraticTorque
    t: NDArray[np.float64]          # mesh times (n_intervals + 1,)
    x: NDArray[np.float64]          # model states at the mesh times (n_states, n_intervals + 1)
    stats: dict[str, Any]
    verification: Verification | None
    robust: tuple[Verification, ...] = ()

    @property
    def success(self) -> bool:
        return self.status == "solved"

    @property
    def final_time(self) -> float:
        return float(self.t[-1])
