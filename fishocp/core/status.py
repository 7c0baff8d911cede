"""Solver-independent solve status.

Each backend maps its native return codes to :class:`Status` through one
explicit table; unknown codes map to :attr:`Status.SOLVER_ERROR`.
"""
from __future__ import annotations

import enum
from collections.abc import Mapping

__all__ = ["Status", "map_status"]


class Status(enum.StrEnum):
    """Outcome of a solve.

    Members are strings, so they print and serialise as themselves.
    """

    OPTIMAL = "optimal"
    """Converged to the requested tolerance."""
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    """Converged only to a looser, acceptable tolerance."""
    FEASIBLE = "feasible"
    """A feasible point without an optimality certificate."""
    INFEASIBLE = "infeasible"
    """The solver reports the problem (locally) infeasible."""
    UNBOUNDED = "unbounded"
    """The solver certifies an unbounded objective (a dual infeasibility certificate)."""
    ITERATION_LIMIT = "iteration_limit"
    """Stopped at the iteration limit."""
    TIME_LIMIT = "time_limit"
    """Stopped at the wall-time limit."""
    SOLVER_ERROR = "solver_error"
    """The solver failed (numerical trouble, invalid options, unknown code)."""
    NOT_CERTIFIED = "not_certified"
    """A result exists but the certificate its method claims does not hold (an LQR gain whose
    closed loop is unstable, a model identified from data that do not excite it or that does not
    predict its validation data, a least-squares fit short of a stationary point or with a
    rank-deficient Jacobian, a closed-loop MPC simulation some of whose controller steps returned
    an input without their solver's certificate).  Not ok."""

    # outcomes of simulations (scenarios), which have no optimality to claim
    COMPLETED = "completed"
    """A simulation ran to its end and every entry met the scenario's criteria (a closed-loop MPC:
    every controller step certified)."""
    COMPLETED_WITH_VIOLATIONS = "completed_with_violations"
    """A simulation ran to its end; some runs violated a bound (counted per entry in the results).
    Still ok: the scenario's own success criterion holds."""
    FAILED = "failed"
    """A simulation whose success criterion failed: the device was lost, metrics are not finite,
    solver steps failed (returned no input), or a bound was violated in every run.  Not ok."""

    @property
    def has_solution(self) -> bool:
        """Whether a solution that can be used exists (possibly inaccurate)."""
        return self in (Status.OPTIMAL, Status.OPTIMAL_INACCURATE, Status.FEASIBLE, Status.NOT_CERTIFIED,
                        Status.COMPLETED, Status.COMPLETED_WITH_VIOLATIONS)

    @property
    def is_inaccurate(self) -> bool:
        """Whether the solution is usable but not at the requested accuracy (or not certified)."""
        return self in (Status.OPTIMAL_INACCURATE, Status.FEASIBLE, Status.NOT_CERTIFIED)

    @property
    def ok(self) -> bool:
        """Whether this is a success: optimal, or a completed simulation."""
        return self.has_solution and not self.is_inaccurate


def map_status(table: Mapping[str, Status], code: str) -> Status:
    """Look up a native return code; unknown codes are solver errors.

    Parameters
    ----------
    table
        The backend's explicit code table.
    code
        The backend's native return code.
    """
    return table.get(code, Status.SOLVER_ERROR)
