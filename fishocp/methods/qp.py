"""Convex QPs through OSQP: set up once, update, warm-start, solve; one status table.

``min 1/2 w' P w + q' w  s.t.  l <= A w <= u`` with ``P`` positive semidefinite.
:class:`QPSolver` keeps one OSQP workspace: MPC controllers update ``q``, ``l``
and ``u`` each step and solve from the previous solution; :func:`solve_qp`
solves one QP cold.  Every OSQP outcome is mapped through :data:`OSQP_STATUS`,
and a failure is a status, never an exception.
"""
from __future__ import annotations

import contextlib
import io
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.status import Status, map_status
from fishocp.core.validation import as_real_array

__all__ = ["OSQP_INFTY", "OSQP_STATUS", "QPResult", "QPSolver", "solve_qp"]

OSQP_INFTY = 1e30
"""OSQP's infinity (its ``OSQP_INFTY``): bounds beyond it are clamped to it."""

OSQP_STATUS: dict[str, Status] = {
    "OSQP_SOLVED": Status.OPTIMAL,
    "OSQP_SOLVED_INACCURATE": Status.OPTIMAL_INACCURATE,
    "OSQP_PRIMAL_INFEASIBLE": Status.INFEASIBLE,
    "OSQP_PRIMAL_INFEASIBLE_INACCURATE": Status.INFEASIBLE,
    "OSQP_DUAL_INFEASIBLE": Status.UNBOUNDED,
    "OSQP_DUAL_INFEASIBLE_INACCURATE": Status.UNBOUNDED,
    "OSQP_MAX_ITER_REACHED": Status.ITERATION_LIMIT,
    "OSQP_TIME_LIMIT_REACHED": Status.TIME_LIMIT,
    "OSQP_NON_CVX": Status.SOLVER_ERROR,
    "OSQP_SIGINT": Status.SOLVER_ERROR,
    "OSQP_UNSOLVED": Status.SOLVER_ERROR,
}
"""OSQP ``SolverStatus`` name -> Status; anything else is a solver error.

Dual infeasibility certifies an unbounded objective; a QP with a positive definite
Hessian (every MPC and regularised least-squares QP here) can only report it from a
numerical failure, which the ``unbounded`` status then names.
"""


@dataclass(frozen=True)
class QPResult:
    """Outcome of one QP solve.

    Attributes
    ----------
    x
        Primal solution (or last iterate) ``w``; ``None`` when OSQP returned none.
    y
        Multipliers of ``l <= A w <= u``.
    status
        Mapped status.
    native_status
        OSQP's own status name.
    iterations
        ADMM iterations.
    solve_time
        Wall time of the solve call, s.
    objective
        ``1/2 w' P w + q' w`` at ``x`` (``nan`` without a solution).
    """

    x: np.ndarray | None
    y: np.ndarray | None
    status: Status
    native_status: str
    iterations: int
    solve_time: float
    objective: float


_DEFAULTS: dict[str, Any] = {"verbose": False, "polishing": False, "warm_starting": True, "max_iter": 4000}

_SETUP_ERRORS = {
    1: "its data are invalid (OSQP error 1, data validation)",
    2: "a setting is invalid (OSQP error 2, settings validation)",
    3: "its linear-system solver could not be set up (OSQP error 3)",
    4: "the KKT factorization found P not positive semidefinite to float64 precision (OSQP error 4, non-convex): "
       "the cost weights may span too many orders of magnitude",
    5: "it ran out of memory (OSQP error 5)",
}
"""OSQP's setup error codes (``osqp.OSQPException.args[0]``) in words."""


class QPSolver:
    """One OSQP workspace for a QP whose matrices are fixed and whose vectors change.

    Parameters
    ----------
    P
        Hessian (only its upper triangle is used), (n, n).
    q
        Linear term, (n,).
    A
        Constraint matrix, (m, n).
    l, u
        Constraint bounds, (m,) (``-inf`` / ``inf`` where open).
    **settings
        OSQP settings (``eps_abs``, ``eps_rel``, ``max_iter``, ``polishing``,
        ``time_limit``, ...); defaults: quiet, warm starting, no polishing, 4000 iterations.

    Raises
    ------
    ProblemError
        ``P``, ``q``, ``A``, ``l``, ``u`` not real, not finite (``l``, ``u`` may be infinite), of
        sizes that do not match, or ``l > u``.
    ConfigError
        OSQP refused the data or a setting (its message is kept).
    """

    def __init__(self, P: Any, q: np.ndarray, A: Any, l: np.ndarray, u: np.ndarray, **settings: Any) -> None:
        import osqp

        q = as_real_array("q", q)
        if q.ndim != 1 or q.size == 0:
            raise ProblemError(f"`q` must be a non-empty vector (n,) (got shape {q.shape})")
        self.n = n = q.shape[0]
        P = _matrix("P", P, (n, n))
        A = _matrix("A", A, None, columns=n)
        m = A.shape[0]
        l, u = (as_real_array(name, v, finite=False) for name, v in (("l", l), ("u", u)))
        for name, v in (("l", l), ("u", u)):
            if v.shape != (m,):
                raise ProblemError(f"`{name}` must have one entry per row of `A`, ({m},) (got shape {v.shape})")
        if np.any(l > u):
            i = int(np.flatnonzero(l > u)[0])
            raise ProblemError(f"`l`[{i}] = {l[i]!r} exceeds `u`[{i}] = {u[i]!r}")
        self._P = sp.triu(P, format="csc")
        self._P_full = (self._P + self._P.T - sp.diags(self._P.diagonal())).tocsr()
        self._q = q.copy()
        self._solver = osqp.OSQP()
        printed = io.StringIO()
        try:
            with contextlib.redirect_stdout(printed):  # OSQP prints its setup errors through sys.stdout
                self._solver.setup(self._P, self._q, A, l, u, **{**_DEFAULTS, **settings})
        except (ValueError, TypeError, AssertionError, osqp.OSQPException) as exc:  # OSQPException: OSQP's code
            code = exc.args[0] if isinstance(exc, osqp.OSQPException) and exc.args else None
            said = " ".join(line.strip() for line in printed.getvalue().splitlines() if line.strip())
            raise ConfigError(f"OSQP refused the QP or its settings: {_SETUP_ERRORS.get(code, f'{type(exc).__name__} {exc}')}"
                              + (f" (OSQP: {said})" if said else "")) from exc
        self._names = {s.value: s.name for s in osqp.SolverStatus}

    def update(self, *, q: np.ndarray | None = None, l: np.ndarray | None = None, u: np.ndarray | None = None) -> None:
        """Replace the vectors of the QP in place (the matrices stay)."""
        changes = {k: np.asarray(v, float) for k, v in (("q", q), ("l", l), ("u", u)) if v is not None}
        # OSQP leaves its data unchanged when it refuses an update (and accepts a non-finite q), so the
        # next solve would answer the previous QP: refuse here, by name
        if "q" in changes and not np.isfinite(changes["q"]).all():
            raise ProblemError("`q` must be finite")
        for name in ("l", "u"):
            if name in changes and np.isnan(changes[name]).any():
                raise ProblemError(f"`{name}` must not contain NaN")
        if "l" in changes and "u" in changes:
            crossed = np.maximum(changes["l"], -OSQP_INFTY) > np.minimum(changes["u"], OSQP_INFTY)
            if crossed.any():
                i = int(np.flatnonzero(crossed)[0])
                raise ProblemError(f"`l`[{i}] = {float(changes['l'][i])!r} exceeds `u`[{i}] = {float(changes['u'][i])!r} (OSQP "
                                   f"clamps bounds to +-{OSQP_INFTY:g})")
        if "q" in changes:
            self._q = changes["q"].copy()
        self._solver.update(**changes)

    def update_bounds(self, l: np.ndarray, u: np.ndarray) -> None:
        """Replace ``l`` and ``u``: float arrays of the right size, without NaN and with ``l <= u``, which the
        caller guarantees (the per-step path of MPC; OSQP would keep its old bounds otherwise)."""
        self._solver.update(l=l, u=u)

    def warm_start(self, x: np.ndarray | None = None, y: np.ndarray | None = None) -> None:
        """Start the next solve from ``x`` (and multipliers ``y``)."""
        self._solver.warm_start(x=x, y=y)

    def solve(self) -> QPResult:
        """Solve the current QP; failures come back as a status."""
        start = time.perf_counter()
        res = self._solver.solve(raise_error=False)
        elapsed = time.perf_counter() - start
        native = self._names.get(res.info.status_val, "OSQP_UNSOLVED")
        status = map_status(OSQP_STATUS, native)
        x = None if res.x is None or not np.isfinite(res.x).all() else res.x
        # OSQP reports the objective of the returned (unscaled) iterate itself
        objective = float(res.info.obj_val) if x is not None else float("nan")
        if x is None and status.has_solution:
            status = Status.SOLVER_ERROR
        y = None if res.y is None else np.asarray(res.y, float)
        return QPResult(x, y, status, native, int(res.info.iter), elapsed, objective)


def _matrix(name: str, value: Any, shape: tuple[int, int] | None, *, columns: int | None = None) -> sp.csc_matrix:
    """A finite real matrix, dense or scipy-sparse, of ``shape`` (or with ``columns`` columns), as CSC."""
    if sp.issparse(value):
        if value.dtype.kind not in "fiu":
            raise ProblemError(f"`{name}` must be a real matrix (got a sparse matrix of dtype {value.dtype})")
        mat = sp.csc_matrix(value, dtype=float)
        if not np.isfinite(mat.data).all():
            raise ProblemError(f"`{name}` must have finite entries")
    else:
        arr = as_real_array(name, value)
        if arr.ndim != 2:
            raise ProblemError(f"`{name}` must be a matrix (got shape {arr.shape})")
        mat = sp.csc_matrix(arr)
    want = shape if shape is not None else (mat.shape[0], columns)
    if mat.shape != want:
        raise ProblemError(f"`{name}` must have shape {want}, {want[1]} columns like `q` (got {mat.shape})")
    return mat


def solve_qp(P: Any, q: np.ndarray, A: Any, l: np.ndarray, u: np.ndarray, *, x0: np.ndarray | None = None,
             **settings: Any) -> QPResult:
    """Solve one QP with a fresh OSQP workspace, optionally from ``x0``; see :class:`QPSolver`."""
    solver = QPSolver(P, q, A, l, u, **settings)
    if x0 is not None:
        solver.warm_start(x=np.asarray(x0, float))
    return solver.solve()
