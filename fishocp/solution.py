"""The Solution objects every solve returns (DESIGN.md, "The three objects").

A Solution is frozen and keeps a reference to the problem it answers.  A failing
solve is a Solution with a failing :class:`~fishocp.status.Status` and no numbers
that look like an answer.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Self

import numpy as np

from .errors import SolveFailed
from .status import Status

__all__ = ["SolveStats", "Solution", "jsonable"]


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
        """Raise :class:`~fishocp.errors.SolveFailed` unless the solve succeeded.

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


def jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays, enums, tuples and non-finite floats to JSON-safe values.

    Non-finite floats become ``None`` except ``inf``, which becomes the string
    ``"inf"`` (``"-inf"``) so bounds survive a round trip.
    """
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(value, complex):
        return [value.real, value.imag]
    if hasattr(value, "value") and isinstance(getattr(value, "value"), str):  # enums
        return value.value
    return value
