"""Solver settings of an OCP solve, as one frozen object."""

from __future__ import annotations

import ctypes
import dataclasses
import functools
from typing import Any

from .. import _validate
from ..errors import InvalidArgument

__all__ = ["SolverOptions", "LINEAR_SOLVERS", "NLP_SOLVERS"]

#: linear solvers of IPOPT that CasADi's bundled build has
LINEAR_SOLVERS = ("mumps", "ma27", "ma57", "ma86", "ma97")
#: the NLP solvers direct collocation can hand its NLP to (single shooting has its own Newton iterations)
NLP_SOLVERS = ("ipopt", "fatrop")
#: the shared libraries IPOPT loads the HSL solvers (ma27 ... ma97) from
HSL_LIBRARIES = ("libhsl.so", "libcoinhsl.so")


@functools.cache
def _hsl_available() -> bool:
    """Whether the dynamic loader finds one of :data:`HSL_LIBRARIES` (as IPOPT will look for it)."""
    for name in HSL_LIBRARIES:
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


#: the share of ``SolverOptions.max_time`` that IPOPT's own wall-time limit gets (the transcription and the
#: verifications of a time-limited solve took 5 % of it on five modes: benchmarks/ocp_constrained_matrix.py)
IPOPT_TIME_SHARE = 0.85


@dataclasses.dataclass(frozen=True)
class SolverOptions:
    """IPOPT's settings for one NLP solve.

    Parameters
    ----------
    tol : float
        Convergence tolerance of IPOPT (``tol`` and ``constr_viol_tol``), on the scaled NLP.
    max_iter : int
        Iteration limit; reaching it gives ``Status.ITERATION_LIMIT``.
    max_time : float
        Wall-clock limit of a solve [s]; reaching it gives ``Status.TIME_LIMIT``. IPOPT gets
        :data:`IPOPT_TIME_SHARE` of it, the rest being for the transcription and the verification, so that a
        call through :func:`armocp.ocp.solve_rest_to_rest` ends within it.
    linear_solver : {"mumps", "ma27", "ma57", "ma86", "ma97"}
        IPOPT's linear solver (the HSL ones need the HSL library).
    verbose : bool
        Print the iteration log live: IPOPT's (collocation, multiple shooting), one line per Newton iteration
        on stderr (single shooting).
    solver : {"ipopt", "fatrop"}
        Direct collocation's NLP solver: IPOPT (sparse LDL^T of the whole KKT matrix, by ``linear_solver``) or
        fatrop (CasADi's bundled structure-exploiting interior point: a Riccati recursion over the mesh
        intervals; a fixed final time only, and no wall-time limit of its own, so ``max_time`` does not bound
        it). Single shooting ignores it.

    Raises
    ------
    InvalidArgument
        A value outside what is allowed, or an HSL solver without the HSL library on this machine.

    Examples
    --------
    >>> SolverOptions(max_time=30.0).max_iter
    500
    """

    tol: float = 1e-9
    max_iter: int = 500
    max_time: float = 120.0
    linear_solver: str = "mumps"
    verbose: bool = False
    solver: str = "ipopt"

    def __post_init__(self) -> None:
        object.__setattr__(self, "tol", _validate.positive("tol", self.tol))
        object.__setattr__(self, "max_iter", _validate.integer("max_iter", self.max_iter, low=1))
        object.__setattr__(self, "max_time", _validate.positive("max_time", self.max_time, unit="s"))
        _validate.choice("linear_solver", self.linear_solver, LINEAR_SOLVERS)
        if self.linear_solver != "mumps" and not _hsl_available():
            raise InvalidArgument(f"linear_solver={self.linear_solver!r} needs the HSL library ({', '.join(HSL_LIBRARIES)}), "
                                  "which this machine's loader does not find; allowed: 'mumps' on this machine (or install "
                                  "HSL and put it on LD_LIBRARY_PATH)")
        _validate.flag("verbose", self.verbose)
        _validate.choice("solver", self.solver, NLP_SOLVERS)

    def ipopt(self) -> dict[str, Any]:
        """The options dict for ``casadi.nlpsol(..., "ipopt", ...)``.

        Returns
        -------
        dict
        """
        return {"ipopt.max_iter": self.max_iter, "ipopt.tol": self.tol, "ipopt.constr_viol_tol": self.tol,
                "ipopt.mu_strategy": "adaptive", "ipopt.max_wall_time": IPOPT_TIME_SHARE * self.max_time,
                "ipopt.max_cpu_time": 1e6, "ipopt.print_level": 5 if self.verbose else 0, "ipopt.sb": "yes",
                "print_time": False, "ipopt.linear_solver": self.linear_solver, "ipopt.hessian_approximation": "exact"}

    def fatrop(self) -> dict[str, Any]:
        """The options dict for ``casadi.nlpsol(..., "fatrop", ...)`` (tolerance, iteration limit, verbosity).

        Returns
        -------
        dict
        """
        return {"fatrop": {"tol": self.tol, "constr_viol_tol": self.tol, "max_iter": self.max_iter,
                           "print_level": 5 if self.verbose else 0}, "print_time": False}
