"""The Solution objects every solve returns.

A Solution is frozen and keeps a reference to the problem it answers.  A failing
solve is a Solution with a failing :class:`~fishocp.core.status.Status` and no numbers
that look like an answer.
"""
from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self

import numpy as np

from .errors import ConfigError, NoSolution, SolveFailed
from .serialize import jsonable
from .status import Status

__all__ = ["SolveStats", "Solution", "load_solution", "strip_duals", "is_dual_key", "freeze_arrays", "SAVE_EXTENSIONS"]

SAVE_EXTENSIONS = ("npz",)
"""File types of :meth:`Solution.save`."""

_DUAL_KEY = re.compile(r"(^|_)(lam|lambda|mult|multipliers?|duals?)(_|$)", re.IGNORECASE)


def is_dual_key(key: str) -> bool:
    """Whether a ``stats.extras`` key holds solver multipliers (``lam_g``, ``grid_lam_g``, ``duals``, ...)."""
    return bool(_DUAL_KEY.search(key))


def strip_duals(report: Any) -> Any:
    """A copy of a JSON-safe report without the solvers' multipliers (in every ``stats.extras``)."""
    if isinstance(report, Mapping):
        out = {}
        for key, value in report.items():
            if key == "extras" and isinstance(value, Mapping):
                out[key] = {k: strip_duals(v) for k, v in value.items() if not is_dual_key(str(k))}
            else:
                out[key] = strip_duals(value)
        return out
    if isinstance(report, list):
        return [strip_duals(v) for v in report]
    return report


def freeze_arrays(obj: Any) -> None:
    """Make the numpy arrays held by the fields of ``obj`` read-only (also inside tuples, lists and dicts)."""
    seen: set[int] = set()

    def walk(value: Any, depth: int) -> None:
        if depth > 4 or id(value) in seen:
            return
        seen.add(id(value))
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
        elif isinstance(value, (tuple, list)):
            for v in value:
                walk(v, depth + 1)
        elif isinstance(value, dict):
            for v in value.values():
                walk(v, depth + 1)

    for f in dataclasses.fields(obj):
        if f.name != "problem":
            walk(getattr(obj, f.name, None), 0)


def load_solution(path: str | Path) -> Solution:
    """Read a solution written by :meth:`Solution.save` (same type, same numbers).

    Raises
    ------
    ConfigError
        Missing or unreadable file, or not a fishocp solution file.
    """
    from .persist import load_object

    obj = load_object(path)
    if not isinstance(obj, Solution):
        raise ConfigError(f"{path}: holds a {type(obj).__name__}, not a solution")
    return obj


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

    def to_dict(self, *, duals: bool = True) -> dict[str, Any]:
        """JSON-safe dictionary; ``duals=False`` leaves out the multipliers in ``extras``."""
        out = jsonable(dataclasses.asdict(self))
        if not duals:
            out["extras"] = {k: v for k, v in out["extras"].items() if not is_dual_key(k)}
        return out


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

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))
        freeze_arrays(self)

    def unit_table(self) -> dict[str, str]:
        """Units of the report's keys (``{"wall_time": "s", ...}``), as in ``to_dict()["units"]``."""
        return {"wall_time": "s"}

    def save(self, path: str | Path) -> Path:
        """Write this solution (problem, status, arrays, stats) to one ``.npz`` file.

        :func:`load_solution` reads it back as the same type with the same numbers.
        The file holds no pickled code.

        Raises
        ------
        ConfigError
            The path cannot be written, or the solution holds a value the format cannot store.
        """
        from .persist import save_object

        return save_object(self, path, summary=jsonable({"type": type(self).__qualname__, "status": self.status.value,
                                                         "solver": self.solver, "message": self.message}))

    def __reduce_ex__(self, protocol: Any) -> Any:
        """Pickle through the same description as :meth:`save` (so library objects without
        pickle support, such as python-control systems, travel too)."""
        from .persist import encode

        description, arrays = encode(self)
        return _rebuild, (description, arrays)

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
            "units": self.unit_table(),
        }


def _rebuild(description: Any, arrays: Mapping[str, Any]) -> Solution:
    """Unpickle a solution: the same types and values, no validation again, arrays read-only."""
    from .persist import decode

    return decode(description, arrays)
