"""Side-by-side comparison of two trajectory solutions of the same move."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.serialize import jsonable

from .trajectory import TrajectorySolution

__all__ = ["Comparison", "compare"]


@dataclass(frozen=True)
class Comparison:
    """How two solutions of one move differ.

    Attributes
    ----------
    solvers
        ``(solver of a, solver of b)``.
    final_times
        ``(T_a, T_b)``, s.
    final_time_difference
        ``T_b - T_a``, s.
    relative_final_time_difference
        ``(T_b - T_a) / T_a``.
    max_deviation
        Largest ``|a - b|`` of position (m), velocity (m/s) and acceleration
        (m/s^2) on a common grid over ``[0, max(T_a, T_b)]`` (a finished move
        rests at its target).
    structures
        ``(structure of a, structure of b)``.
    switch_times_matched
        Whether both have the same number of switching instants.
    max_switch_time_difference
        Largest ``|t_a,i - t_b,i|`` over matched switching instants, s (``None`` if unmatched).
    """

    solvers: tuple[str, str]
    final_times: tuple[float, float]
    final_time_difference: float
    relative_final_time_difference: float
    max_deviation: dict[str, float]
    structures: tuple[str | None, str | None]
    switch_times: tuple[np.ndarray, np.ndarray]
    switch_times_matched: bool
    max_switch_time_difference: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary."""
        return jsonable({
            "solvers": self.solvers, "final_times": self.final_times,
            "final_time_difference": self.final_time_difference,
            "relative_final_time_difference": self.relative_final_time_difference,
            "max_deviation": self.max_deviation, "structures": self.structures,
            "switch_times": self.switch_times, "switch_times_matched": self.switch_times_matched,
            "max_switch_time_difference": self.max_switch_time_difference,
        })

    def __str__(self) -> str:
        a, b = self.solvers
        lines = [
            f"{'':28s}{a:>18s}{b:>18s}",
            f"{'final time [s]':28s}{self.final_times[0]:18.9g}{self.final_times[1]:18.9g}",
            f"{'structure':28s}{self.structures[0] or '-':>18s}{self.structures[1] or '-':>18s}",
            f"relative final-time difference {self.relative_final_time_difference:.3e}",
            "max deviation: " + ", ".join(f"{k} {v:.3e}" for k, v in self.max_deviation.items()),
        ]
        if self.max_switch_time_difference is not None:
            lines.append(f"switching times matched, max difference {self.max_switch_time_difference:.3e} s")
        else:
            lines.append("switching times not matched (different numbers of switches)")
        return "\n".join(lines)


def compare(sol_a: TrajectorySolution, sol_b: TrajectorySolution, samples: int = 2001) -> Comparison:
    """Compare two solved trajectories of the same move.

    Parameters
    ----------
    sol_a, sol_b
        Trajectory solutions with usable status (e.g. the analytic plan and a
        numerical optimum, or the virtual plan and the nonlinear BCD optimum).
    samples
        Points of the common time grid.

    Raises
    ------
    ProblemError
        A solution has no trajectory, or the moves start/end at different places.
    """
    for name, sol in (("sol_a", sol_a), ("sol_b", sol_b)):
        if not isinstance(sol, TrajectorySolution) or sol.flow is None:
            status = getattr(getattr(sol, "status", None), "value", type(sol).__name__)
            raise ProblemError(f"`{name}` has no trajectory to compare (status {status})")
    horizon = max(sol_a.final_time, sol_b.final_time)
    t = np.linspace(0.0, horizon, samples)
    ka, kb = sol_a.kinematics(t), sol_b.kinematics(t)
    for end in (0, -1):
        if abs(ka[end, 0] - kb[end, 0]) > 1e-6 * max(1.0, abs(ka[end, 0])):
            raise ProblemError(f"the solutions describe different moves (positions {ka[end, 0]!r} vs {kb[end, 0]!r})")
    dev = np.max(np.abs(ka - kb), axis=0)
    ta, tb = sol_a.final_time, sol_b.final_time
    sa = np.asarray(sol_a.switch_times if sol_a.switch_times is not None else [])
    sb = np.asarray(sol_b.switch_times if sol_b.switch_times is not None else [])
    matched = sa.shape == sb.shape
    return Comparison(
        solvers=(sol_a.solver, sol_b.solver),
        final_times=(ta, tb),
        final_time_difference=tb - ta,
        relative_final_time_difference=(tb - ta) / ta,
        max_deviation={"position": float(dev[0]), "velocity": float(dev[1]), "acceleration": float(dev[2])},
        structures=(sol_a.structure, sol_b.structure),
        switch_times=(sa, sb),
        switch_times_matched=matched,
        max_switch_time_difference=float(np.max(np.abs(sa - sb))) if matched and sa.size else (0.0 if matched else None),
    )
