"""Feedback around the optimal trajectory: design, closed-loop simulation, metrics and comparison.

The package keeps the jobs apart: :mod:`.controller` holds the controller's type and the linear model it is
designed on; :mod:`.design` designs the LQR + Kalman filter on the tracking error, on armocp's linearisation;
:mod:`.pd` the PD hub loop it is compared with; :mod:`.collocated` the collocated hub and root-moment loop (passive in
continuous time whatever the modes); :mod:`.margins` closes a controller's loop on a plant's
linearisation (poles, margins), :mod:`.loop` runs the sample-and-hold loop on the nonlinear CasADi model,
:mod:`.metrics` measures a run and compares the four configurations (feedforward alone, PD alone,
feedforward + LQR/Kalman, feedforward + collocated) on one plant;
:mod:`.sampled` is the interface any other discrete controller implements for the loop to run it;
:mod:`.mpc` the predictive controller, which re-solves a QP over a receding horizon each sample;
:mod:`.identify` fits the payload and EI to a run's measurements, :mod:`.replan` re-plans the rest of a
manoeuvre from a state, and :mod:`.adaptive` does both in flight.
"""

from .adaptive import SECOND_PHASE_LIGHT as SECOND_PHASE_LIGHT
from .adaptive import AdaptiveRun as AdaptiveRun
from .adaptive import simulate_adaptive_loop as simulate_adaptive_loop
from .collocated import COLLOCATED_DEFAULTS as COLLOCATED_DEFAULTS
from .collocated import CollocatedController as CollocatedController
from .collocated import base_mode_frequencies as base_mode_frequencies
from .collocated import collocated_controller as collocated_controller
from .controller import SENSORS as SENSORS
from .controller import TrackingController as TrackingController
from .controller import design_linear_model as design_linear_model
from .design import DAMPING_FIRST as DAMPING_FIRST
from .design import design_tracking_controller as design_tracking_controller
from .identify import Identification as Identification
from .identify import identify_arm as identify_arm
from .loop import NOISE_ORDER as NOISE_ORDER
from .loop import ClosedLoopRun as ClosedLoopRun
from .loop import simulate_closed_loop as simulate_closed_loop
from .loop import torque_pulse as torque_pulse
from .margins import STABILITY_TOLERANCE as STABILITY_TOLERANCE
from .margins import LoopAnalysis as LoopAnalysis
from .margins import loop_analysis as loop_analysis
from .margins import spillover_plant as spillover_plant
from .metrics import RESIDUAL_AFTER_DEFINITION as RESIDUAL_AFTER_DEFINITION
from .metrics import SETTLING_DEFINITION as SETTLING_DEFINITION
from .metrics import ClosedLoopComparison as ClosedLoopComparison
from .metrics import ClosedLoopMetrics as ClosedLoopMetrics
from .metrics import closed_loop_metrics as closed_loop_metrics
from .metrics import compare_closed_loop as compare_closed_loop
from .mpc import QP_SOLVERS as QP_SOLVERS
from .mpc import PredictiveController as PredictiveController
from .mpc import design_mpc as design_mpc
from .mpc import tip_force_input as tip_force_input
from .pd import PDController as PDController
from .pd import pd_hub_controller as pd_hub_controller
from .replan import Replan as Replan
from .replan import replan_feedforward as replan_feedforward
from .sampled import SampledController as SampledController

__all__ = ["SENSORS", "DAMPING_FIRST", "TrackingController", "design_tracking_controller", "design_linear_model", "PDController",
           "pd_hub_controller", "LoopAnalysis", "loop_analysis", "spillover_plant", "STABILITY_TOLERANCE", "ClosedLoopRun",
           "simulate_closed_loop", "torque_pulse", "NOISE_ORDER", "ClosedLoopMetrics", "closed_loop_metrics",
           "ClosedLoopComparison", "compare_closed_loop", "RESIDUAL_AFTER_DEFINITION", "SETTLING_DEFINITION",
           "AdaptiveRun", "SECOND_PHASE_LIGHT", "Identification", "Replan", "identify_arm", "replan_feedforward",
           "simulate_adaptive_loop", "SampledController", "CollocatedController", "collocated_controller",
           "COLLOCATED_DEFAULTS", "base_mode_frequencies", "PredictiveController", "design_mpc", "QP_SOLVERS", "tip_force_input"]
