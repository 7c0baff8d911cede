"""The Solution objects every solve returns.

A Solution is frozen and keeps a reference to the problem it answers.  A failing
solve is a Solution with a failing :class:`~fishocp.core.status.Status` and no numbers
that look like an answer.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Self

from .errors import NoSolution, SolveFailed
from .serialize import jsonable
from .status import Status

__all__ = ["SolveStats", "Solution"]


@dataclass(frozen=True, kw_only=True)
class SolveStats:
    """How a solve went.

    Attributes
    ----------
    wall_time
        Wall-clock time of the solve, s.
    iterations
        Iterations of the underlying solver (summed over stages), or None.
    backend_status
        The backend's native return code, as a string.
    extras
        Backend-specific numbers (e.g. refinement stage times), JSON-safe.
    """

    wall_time: float
    iterations: int | None = None
    backend_status: str = ""
    extras: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary."""
        return jsonable(dataclasses.asdict(self))


@dataclass(frozen=True, kw_only=True)
class Solution:
    """Base class of all solutions.

    Attributes
    ----------
    problem
        The problem this solution answers (never mutated by the solve).
    status
        Solver-independent status.
    solver
        Name of the backend that produced it.
    message
        The backend's own words about the outcome.
    stats
        Timing, iterations and native status.
    """

    problem: Any = field(repr=False)
    status: Status
    solver: str
    message: str = ""
    stats: SolveStats = field(default_factory=lambda: SolveStats(wall_time=0.0))

    @property
    def ok(self) -> bool:
        """True when the status is optimal (not inaccurate, not failed)."""
        return self.status.has_solution and not self.status.is_inaccurate

    def raise_for_status(self, allow_inaccurate: bool = False) -> Self:
        """Raise :class:`~fishocp.core.errors.SolveFailed` unless the solve succeeded.

        Parameters
        ----------
        allow_inaccurate
            Accept ``optimal_inaccurate`` and ``feasible`` as success.

        Returns
        -------
        Solution
            ``self``, so calls chain: ``problem.solve().raise_for_status().final_time``.
        """
        good = self.status.has_solution and (allow_inaccurate or not self.status.is_inaccurate)
        if not good:
            raise SolveFailed(
                f"{self.solver} returned status {self.status.value!s}: {self.message}", self
            )
        return self

    def plot(self, ax: Any = None) -> Any:
        """Draw the solution; families that have a figure override this.

        Raises
        ------
        NoSolution
            This kind of solution has no figure.
        """
        raise NoSolution(f"no figure for a {type(self).__name__}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary shared by all solutions (subclasses extend it)."""
        return {
            "kind": getattr(self.problem, "kind", type(self.problem).__name__),
            "status": self.status.value,
            "ok": self.ok,
            "solver": self.solver,
            "message": self.message,
            "wall_time": self.stats.wall_time,
            "stats": self.stats.to_dict(),
        }
