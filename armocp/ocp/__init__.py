"""Rest-to-rest optimal control: declare a problem, transcribe it, solve it, verify the torque.

    problem = RestToRest(model, angle, duration, torque_bound=..., objective={"jerk": 1.0})
    result = solve_rest_to_rest(problem, Collocation(intervals=60, degree=5, scheme="radau"))
    result.torque(t); result.verification

The package keeps the jobs apart: :mod:`.problem` declares (``RestToRest``, and the methods ``Collocation``
and ``SingleShooting``), :mod:`.options` holds the solver's settings, :mod:`.solve` is the front door that
checks and dispatches, each method owns its solve (:mod:`.collocation`: the transcription, its derivatives,
the warm start, which model the NLP carries; :mod:`.shooting`: single shooting, its linear step, and
multiple shooting, the cross-check), :mod:`.verification` re-simulates, :mod:`.result` holds the answer, and
:mod:`.drivers` builds mesh refinement, the mode ladder and minimum time on top of the front door.

The torque is a state: T and T' are states and the jerk T'' is piecewise constant on the mesh, so
T is a C1 piecewise quadratic that :class:`~armocp.inputs.PiecewiseQuadraticTorque` replays
*exactly* in :func:`armocp.simulate` (which restarts at every knot). The dynamics are collocated in
the implicit form M(g) a = f(g, g') + B T with the accelerations a as algebraic unknowns at the
collocation points (no symbolic inverse of M), the per-interval constraints built once and applied
with CasADi ``map`` so the NLP grows linearly with the number of intervals. Every result is
verified by re-simulating the replayed torque with CVODES at rtol 1e-10 over the manoeuvre and a coast.
"""

from ..inputs import PiecewiseQuadraticTorque as PiecewiseQuadraticTorque
from .collocation import BASES as BASES
from .collocation import UNRESOLVED_OMEGA_H as UNRESOLVED_OMEGA_H
from .collocation import resolving_intervals as resolving_intervals
from .collocation.derivatives import _structured_derivatives as _structured_derivatives
from .collocation.transcription import _build_nlp as _build_nlp
from .constraints import CONSTRAINT_TOLERANCE as CONSTRAINT_TOLERANCE
from .constraints import OUTPUTS as OUTPUTS
from .constraints import PathConstraint as PathConstraint
from .drivers import minimum_time as minimum_time
from .drivers import solve_converged as solve_converged
from .drivers import solve_refined as solve_refined
from .options import SolverOptions as SolverOptions
from .problem import OBJECTIVES as OBJECTIVES
from .problem import RANGE_KEYS as RANGE_KEYS
from .problem import Collocation as Collocation
from .problem import RestToRest as RestToRest
from .problem import SingleShooting as SingleShooting
from .problem import cycloid_duration as cycloid_duration
from .problem import start_state as start_state
from .ranges import check_range as check_range
from .result import STATS_KEYS as STATS_KEYS
from .result import ConstraintCheck as ConstraintCheck
from .result import OcpResult as OcpResult
from .result import RangeCheck as RangeCheck
from .result import Status as Status
from .result import Verification as Verification
from .shooting import solve_multiple_shooting as solve_multiple_shooting
from .solve import default_method as default_method
from .solve import default_method_for as default_method_for
from .solve import solve_rest_to_rest as solve_rest_to_rest
from .verification import richer_model as richer_model
from .verification import verify as verify

__all__ = ["RestToRest", "Collocation", "OcpResult", "Verification", "PiecewiseQuadraticTorque", "minimum_time",
           "solve_refined", "solve_multiple_shooting", "solve_rest_to_rest", "verify", "resolving_intervals",
           "cycloid_duration", "OBJECTIVES", "UNRESOLVED_OMEGA_H", "BASES", "SolverOptions", "Status", "STATS_KEYS",
           "SingleShooting", "default_method", "richer_model", "solve_converged",
           "default_method_for", "PathConstraint", "ConstraintCheck", "OUTPUTS", "CONSTRAINT_TOLERANCE",
           "start_state", "RangeCheck", "RANGE_KEYS", "check_range"]
