"""Identification from a recording: the arm's physical parameters fitted to a torque and what the sensors read.

:mod:`.recording` holds the recording (:class:`Recording`, :func:`read_recording`: the CSV and NPZ formats and
what is refused), :mod:`.fit` the fit on the nonlinear model (:func:`identify`, :class:`IdentificationResult`)
and :mod:`.plot` its report figure (:func:`plot_fit`); :mod:`.redesign` the rest-to-rest problem on the identified
arm, held over the fitted damping's uncertainty (:func:`redesign_problem`). The fit of a closed-loop run on the
linearisation at rest, as the adaptive loop uses it, is :func:`armocp.closed_loop.identify_arm`.
"""

from .fit import CONFIDENCE_FACTOR as CONFIDENCE_FACTOR
from .fit import IDENTIFIABLE as IDENTIFIABLE
from .fit import MIN_SAMPLES_PER_PARAMETER as MIN_SAMPLES_PER_PARAMETER
from .fit import MISFIT as MISFIT
from .fit import STEP_TOLERANCE as STEP_TOLERANCE
from .fit import TRUNCATION_MODES as TRUNCATION_MODES
from .fit import IdentificationResult as IdentificationResult
from .fit import identify as identify
from .plot import plot_fit as plot_fit
from .recording import OUTPUT_UNITS as OUTPUT_UNITS
from .recording import TORQUE_HOLD_TOLERANCE as TORQUE_HOLD_TOLERANCE
from .recording import Recording as Recording
from .recording import read_recording as read_recording
from .redesign import DAMPING_MARGIN as DAMPING_MARGIN
from .redesign import DAMPING_STDS as DAMPING_STDS
from .redesign import redesign_problem as redesign_problem
from .redesign import robust_damping_ratios as robust_damping_ratios

__all__ = ["Recording", "read_recording", "identify", "IdentificationResult", "plot_fit", "IDENTIFIABLE",
           "MIN_SAMPLES_PER_PARAMETER", "CONFIDENCE_FACTOR", "STEP_TOLERANCE", "MISFIT", "OUTPUT_UNITS",
           "TORQUE_HOLD_TOLERANCE", "TRUNCATION_MODES", "redesign_problem", "robust_damping_ratios", "DAMPING_MARGIN",
           "DAMPING_STDS"]
