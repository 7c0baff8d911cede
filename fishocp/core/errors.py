"""The exception hierarchy of fishocp.

Every error raised on purpose by fishocp derives from :class:`FishocpError`
and from the builtin that describes it, so ``except ValueError`` keeps working
for callers that do not know fishocp.
"""
from __future__ import annotations

from typing import Any

__all__ = [
    "FishocpError",
    "ProblemError",
    "ConfigError",
    "SolverNotFound",
    "BackendUnavailable",
    "SolveFailed",
    "NoSolution",
    "FishocpWarning",
]


class FishocpError(Exception):
    """Root of all fishocp errors."""


class ProblemError(FishocpError, ValueError):
    """A problem, model or option was given a value that breaks a rule.

    The message names the field, the value given and the rule broken.
    """


class ConfigError(FishocpError, ValueError):
    """A problem file, solver profile or option set is malformed or has unknown keys."""


class SolverNotFound(ConfigError, LookupError):
    """No backend of that name is registered, or none supports the problem.

    A ConfigError too: an unknown solver name is a configuration mistake.
    """


class BackendUnavailable(FishocpError, ImportError):
    """The backend is registered but the library it needs is not installed."""


class SolveFailed(FishocpError, RuntimeError):
    """Raised by ``Solution.raise_for_status()`` when the solve did not succeed.

    Attributes
    ----------
    solution
        The failing solution, for inspection.
    """

    def __init__(self, message: str, solution: Any = None) -> None:
        super().__init__(message)
        self.solution = solution


class NoSolution(FishocpError, RuntimeError):
    """A result was asked for something it does not have: the trajectory of a failed solve,
    the figure of a result without traces, the arrays of a run that did not happen.

    The message names what is missing and the status that explains why.
    """


class FishocpWarning(UserWarning):
    """A warning issued by fishocp (conditioning, inaccurate solves)."""
