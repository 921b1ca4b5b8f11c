"""The errors armocp raises on purpose: one base class, a few kinds.

Every error that armocp raises deliberately -- a value outside what is allowed, a problem file
that cannot be used, an integrator that stopped, an analysis without an answer -- is an
:class:`ArmocpError`. Anything else that escapes armocp is a bug. The command line turns an
``ArmocpError`` into a one-line message and exit code 2 and lets every other exception through
with its traceback (exit code 1).

The kinds also derive from the built-in exception that describes them (``ValueError``,
``TypeError``, ``RuntimeError``), so ``except ValueError`` keeps working for callers who wrote it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from .trajectory import Trajectory

__all__ = ["ArmocpError", "InvalidArgument", "InvalidType", "ProblemError", "IntegrationError", "AnalysisError"]


class ArmocpError(Exception):
    """Base class of every error armocp raises on purpose."""


class InvalidArgument(ArmocpError, ValueError):
    """A value outside what is allowed; the message names the argument, the value given and what is allowed."""


class InvalidType(ArmocpError, TypeError):
    """An argument of the wrong type; the message names the argument, the type given and the type expected."""


class ProblemError(InvalidArgument):
    """A problem file (or document) that cannot be used; the message names the file, the key, the value and
    what is allowed."""


class AnalysisError(ArmocpError, ValueError):
    """An analysis that has no answer for its input, e.g. no relative equilibrium beyond a divergence speed."""


class IntegrationError(ArmocpError, RuntimeError):
    """The integrator stopped before the end time.

    Parameters
    ----------
    message : str
        What happened, for a person: where the integrator stopped and why.
    t_reached : float
        Time [s] up to which the integration succeeded.
    partial : Trajectory or None
        The trajectory up to ``t_reached`` (None after pickling: it stays in the process that raised).
    cause : str
        What stopped the integrator, in words.

    Attributes
    ----------
    t_reached : float
        Time [s] up to which the integration succeeded.
    partial : Trajectory or None
        The trajectory up to ``t_reached``.
    cause : str
        What stopped the integrator, in words (e.g. "the torque returned nan at t = 0 s"), or the
        solver's own last message.
    status : str
        ``"integrator_failure"``.
    """

    def __init__(self, message: str, t_reached: float, partial: Trajectory | None, *, cause: str = "") -> None:
        super().__init__(message)
        self.t_reached = t_reached
        self.partial = partial
        self.cause = cause
        self.status = "integrator_failure"

    def __reduce__(self) -> tuple[Any, ...]:          # picklable, for process pools
        return (_rebuild_integration_error, (str(self), self.t_reached, self.cause))


def _rebuild_integration_error(message: str, t_reached: float, cause: str) -> IntegrationError:
    return IntegrationError(message, t_reached, None, cause=cause)
