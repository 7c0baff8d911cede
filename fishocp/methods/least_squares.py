"""Backends of :class:`~fishocp.problems.least_squares.LeastSquares`: ``osqp`` and ``lsq_linear``.

* ``osqp`` - the problem as the QP of :func:`qp_form` through :func:`fishocp.methods.qp.solve_qp`
  (whose one table :data:`~fishocp.methods.qp.OSQP_STATUS` maps OSQP's codes), polished by default.
  It takes every problem, general constraints ``C`` included, and reports ``infeasible`` from
  OSQP's primal infeasibility certificate.
* ``lsq_linear`` - :func:`scipy.optimize.lsq_linear` on the stacked system ``[W A; sqrt(rho) R] x ~
  [W b; 0]`` (``bvls`` for dense ``A``, ``trf`` for sparse); bounds only.  Unknowns with
  ``lower == upper`` are eliminated first (``lsq_linear`` wants ``lower < upper``).

Both end the same way: fishocp computes the KKT residuals of the returned point itself
(:mod:`fishocp.methods.least_squares_kkt`) and the status is ``optimal`` only when they are within
``kkt_tol``; a point that fails is ``not_certified``, with the residual named in the message.
"""
from __future__ import annotations

import contextlib
import dataclasses
import io
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from fishocp.core.errors import ConfigError
from fishocp.core.registry import kinds, register_backend
from fishocp.core.solution import SolveStats
from fishocp.core.status import Status, map_status
from fishocp.core.validation import require_bool, require_choice, require_int, require_positive
from fishocp.results.least_squares import LeastSquaresSolution

from .least_squares_kkt import kkt_residuals

__all__ = ["LeastSquaresOsqpOptions", "LsqLinearOptions", "LSQ_LINEAR_STATUS", "qp_form", "solve_osqp",
           "solve_lsq_linear", "certified"]

LSQ_LINEAR_STATUS: dict[str, Status] = {
    "1": Status.OPTIMAL,    # first-order optimality within tol
    "2": Status.OPTIMAL,    # relative change of the cost below tol
    "3": Status.OPTIMAL,    # relative change of x below tol
    "0": Status.ITERATION_LIMIT,
    "-1": Status.SOLVER_ERROR,  # the algorithm could not progress (lsmr failure)
}
"""``scipy.optimize.lsq_linear`` ``status`` -> Status (before fishocp's own KKT check)."""


@dataclass(frozen=True)
class LeastSquaresOsqpOptions:
    """Options of the ``osqp`` backend of :class:`~fishocp.problems.least_squares.LeastSquares`.

    Attributes
    ----------
    eps_abs, eps_rel
        OSQP's absolute and relative tolerances.
    max_iter
        OSQP's iteration limit.
    polish
        OSQP's active-set polish after the ADMM iterations (its message is kept off stdout).
    eps_prim_inf
        OSQP's primal-infeasibility tolerance (the ``infeasible`` certificate).
    eps_dual_inf
        OSQP's dual-infeasibility tolerance.  A least-squares objective is bounded below by 0, so a
        dual infeasibility ("unbounded") is only ever numerical; the small default keeps OSQP from
        claiming one on rank-deficient ``A``.
    kkt_tol
        Tolerance of fishocp's own KKT check (relative residuals, see
        :class:`~fishocp.results.least_squares.KKTResiduals`); ``optimal`` only within it.
    scaling
        Solve in unknowns of unit size (columns of ``[W A; sqrt(rho) R]`` of norm 1, gradient of norm 1,
        see :func:`_precondition`), so that OSQP's tolerances are relative to each unknown's own
        scale; the answer is mapped back.  Off: the QP of :func:`qp_form` as it is.
    """

    eps_abs: float = 1e-9
    eps_rel: float = 1e-9
    max_iter: int = 20000
    polish: bool = True
    eps_prim_inf: float = 1e-6
    eps_dual_inf: float = 1e-12
    kkt_tol: float = 1e-6
    scaling: bool = True

    def __post_init__(self) -> None:
        for name in ("eps_abs", "eps_rel", "eps_prim_inf", "eps_dual_inf", "kkt_tol"):
            require_positive(name, getattr(self, name))
        require_int("max_iter", self.max_iter, minimum=1)
        require_bool("polish", self.polish)
        require_bool("scaling", self.scaling)


@dataclass(frozen=True)
class LsqLinearOptions:
    """Options of the ``lsq_linear`` backend (:func:`scipy.optimize.lsq_linear`).

    Attributes
    ----------
    method
        ``"auto"`` (``bvls`` for dense ``A``, ``trf`` for sparse), ``"bvls"`` (dense only) or ``"trf"``.
    tol
        ``lsq_linear``'s ``tol``.
    lsq_solver
        ``trf``'s inner solver: ``"auto"``, ``"exact"`` (dense) or ``"lsmr"``.
    lsmr_tol
        Tolerance of ``lsmr`` (0: scipy's default).
    max_iter
        Iteration limit (0: scipy's default for ``trf``, ``10 n + 100`` for ``bvls``, whose scipy default
        ``n`` can stop it before its last optimality test on small problems).
    kkt_tol
        Tolerance of fishocp's own KKT check; ``optimal`` only within it.
    """

    method: str = "auto"
    tol: float = 1e-12
    lsq_solver: str = "auto"
    lsmr_tol: float = 0.0
    max_iter: int = 0
    kkt_tol: float = 1e-6

    def __post_init__(self) -> None:
        require_choice("method", self.method, ("auto", "bvls", "trf"))
        require_choice("lsq_solver", self.lsq_solver, ("auto", "exact", "lsmr"))
        require_positive("tol", self.tol)
        require_positive("kkt_tol", self.kkt_tol)
        if self.lsmr_tol != 0:
            require_positive("lsmr_tol", self.lsmr_tol)
        require_int("max_iter", self.max_iter, minimum=0)


def qp_form(problem: Any) -> tuple[sp.csc_matrix, np.ndarray, sp.csc_matrix, np.ndarray, np.ndarray]:
    """The QP ``min 1/2 x' P x + q' x  s.t.  l <= G x <= u`` of a least-squares problem.

    ``P = A' W^2 A + rho R' R``, ``q = -A' W^2 b``, ``G = [I; C]``, ``l = [lower; constraint_lower]``,
    ``u = [upper; constraint_upper]`` (its objective differs from the least squares' by the constant
    ``1/2 ||W b||^2``).

    Returns
    -------
    P, q, G, l, u
    """
    w = problem.weights
    wa = _scale_rows(problem.A, w)
    P = sp.csc_matrix(wa.T @ wa)
    if problem.rho > 0:
        reg = sp.csc_matrix(problem.regularizer)
        P = (P + problem.rho * (reg.T @ reg)).tocsc()
    q = -np.asarray(wa.T @ (w * problem.b)).ravel()
    rows = [sp.identity(problem.n, format="csc")]
    low, up = [problem.lower], [problem.upper]
    if problem.C is not None:
        rows.append(sp.csc_matrix(problem.C))
        low.append(problem.constraint_lower)
        up.append(problem.constraint_upper)
    G = sp.vstack(rows, format="csc")
    return P, q, G, np.concatenate(low), np.concatenate(up)


def _precondition(P: sp.csc_matrix, q: np.ndarray, G: sp.csc_matrix, low: np.ndarray, up: np.ndarray, n: int
                  ) -> tuple[sp.csc_matrix, np.ndarray, sp.csc_matrix, np.ndarray, np.ndarray, np.ndarray, float]:
    """The QP in unknowns ``x = s d * x^`` of unit size: ``d`` gives ``P`` a unit diagonal (columns of
    ``[W A; sqrt(rho) R]`` of norm 1) and ``s = ||d q||_inf`` gives the gradient ``q^`` a unit norm.

    The problem is homogeneous in ``(b, bounds)``, so this changes nothing but the units in which
    OSQP tests its (absolute and relative) residuals: they become relative to each unknown's own
    scale, and a fit whose unknowns and data span decades (a drag coefficient beside a force
    offset of micronewtons) is solved as accurately in each of them.  Multipliers of the rows of
    ``C`` come back multiplied by ``s``.

    Returns
    -------
    P^, q^, G^, l^, u^, s d, s
    """
    diag = P.diagonal()
    d = np.where(diag > 0, 1.0 / np.sqrt(np.where(diag > 0, diag, 1.0)), 1.0)
    dq = d * q
    s = float(np.max(np.abs(dq), initial=0.0)) or 1.0
    G = sp.csc_matrix(G, copy=True)           # the bound rows stay I: their bounds are scaled instead
    rows_c = G.indices >= n
    G.data[rows_c] *= d[np.repeat(np.arange(n), np.diff(G.indptr))][rows_c]
    x_scale = s * d
    bl, bu = low / s, up / s
    bl[:n], bu[:n] = low[:n] / x_scale, up[:n] / x_scale
    return _scale_symmetric(P, d), dq / s, G, bl, bu, x_scale, s


def _scale_symmetric(P: sp.csc_matrix, d: np.ndarray) -> sp.csc_matrix:
    """``diag(d) P diag(d)`` for a CSC matrix, entry by entry."""
    out = sp.csc_matrix(P, copy=True)
    out.data *= d[out.indices] * d[np.repeat(np.arange(out.shape[1]), np.diff(out.indptr))]
    return out


def _scale_rows(A: Any, w: np.ndarray) -> Any:
    """``diag(w) A`` (sparse stays sparse); exact when every weight is 1."""
    if np.all(w == 1.0):
        return sp.csr_matrix(A) if sp.issparse(A) else A
    return sp.diags(w) @ sp.csr_matrix(A) if sp.issparse(A) else w[:, None] * A


def certified(problem: Any, solver: str, native: str, status: Status, x: np.ndarray | None, y: np.ndarray | None,
              *, kkt_tol: float, started: float, iterations: int | None, message: str,
              extras: dict[str, Any] | None = None) -> LeastSquaresSolution:
    """The solution of a backend run, its status decided by fishocp's KKT check of ``x``.

    ``status`` is the backend's mapped status; with a point, ``optimal`` stays only when the KKT
    residuals hold, and any other usable status becomes ``optimal`` when they do (the certificate is
    what ``optimal`` claims) or ``not_certified`` when they do not.  A point returned at an
    iteration or time limit is ``optimal`` when it carries the certificate; otherwise the limit
    status stands and the point is not kept.
    """
    extras = dict(extras or {})
    limited = status in (Status.ITERATION_LIMIT, Status.TIME_LIMIT)
    if x is not None and limited and np.isfinite(x).all():
        kkt, z, y = kkt_residuals(problem, np.asarray(x, float), y, kkt_tol)
        if kkt.holds:   # stopped by its limit, but at a point that carries the certificate
            status, message = Status.OPTIMAL, f"{message} (at the limit, yet the point satisfies the KKT conditions)"
        else:
            message = f"{message}; last point: {kkt.worst[0]} residual {kkt.worst[1]:.3g} > kkt_tol {kkt_tol:g}"
    if x is None or not status.has_solution:
        return LeastSquaresSolution(problem=problem, status=status, solver=solver, message=message,
                                    stats=SolveStats(wall_time=time.perf_counter() - started, iterations=iterations,
                                                     backend_status=native, extras=extras))
    x = np.asarray(x, float).copy()
    kkt, z, y = kkt_residuals(problem, x, y, kkt_tol)
    if kkt.holds:
        final = Status.OPTIMAL
        note = f"KKT residuals within {kkt_tol:g} (worst: {kkt.worst[0]} {kkt.worst[1]:.2e})"
    else:
        final = Status.NOT_CERTIFIED
        note = (f"not certified: {kkt.worst[0]} residual {kkt.worst[1]:.3g} > kkt_tol {kkt_tol:g} "
                f"({solver} reported {native})")
    r = problem.weights * (np.asarray(problem.A @ x).ravel() - problem.b)
    objective = 0.5 * float(r @ r)
    if problem.rho > 0:
        rx = np.asarray(problem.regularizer @ x).ravel()
        objective += 0.5 * problem.rho * float(rx @ rx)
    return LeastSquaresSolution(
        problem=problem, status=final, solver=solver, message=f"{message}; {note}",
        stats=SolveStats(wall_time=time.perf_counter() - started, iterations=iterations, backend_status=native,
                         extras=extras),
        solution=x, bound_multipliers=z, constraint_multipliers=y, kkt=kkt, objective=objective,
        residual_norm=float(np.linalg.norm(r)), active_tolerance=kkt_tol)


def solve_osqp(problem: Any, options: LeastSquaresOsqpOptions, *, x0: np.ndarray | None = None
               ) -> LeastSquaresSolution:
    """Solve through OSQP (:func:`qp_form`, :func:`~fishocp.methods.qp.solve_qp`), optionally warm-started at ``x0``.

    Returns
    -------
    LeastSquaresSolution
        ``infeasible`` with OSQP's primal infeasibility certificate; otherwise certified by
        :func:`certified`.
    """
    from .qp import solve_qp

    started = time.perf_counter()
    P, q, G, low, up = qp_form(problem)
    x_scale, y_scale = np.ones(problem.n), 1.0
    if options.scaling:
        P, q, G, low, up, x_scale, y_scale = _precondition(P, q, G, low, up, problem.n)
    with contextlib.redirect_stdout(io.StringIO()):   # OSQP's polish prints through sys.stdout
        result = solve_qp(P, q, G, low, up, x0=None if x0 is None else np.asarray(x0, float) / x_scale,
                          eps_abs=options.eps_abs, eps_rel=options.eps_rel, max_iter=options.max_iter,
                          polishing=options.polish, eps_prim_inf=options.eps_prim_inf, eps_dual_inf=options.eps_dual_inf)
    if options.scaling and result.x is not None:
        result = dataclasses.replace(result, x=x_scale * result.x,
                                     y=None if result.y is None else result.y * y_scale)
    n = problem.n
    y = None if result.y is None else result.y[n:]
    message = f"OSQP {result.native_status} after {result.iterations} iterations"
    if result.status is Status.INFEASIBLE:
        message = f"OSQP certifies the constraints infeasible ({result.native_status})"
    elif result.status is Status.UNBOUNDED:
        message = (f"OSQP reported {result.native_status}; a least-squares objective is bounded below, so this is "
                   "a numerical failure (try a smaller eps_dual_inf or a regularisation rho > 0)")
    return certified(problem, "osqp", result.native_status, result.status, result.x, y, kkt_tol=options.kkt_tol,
                     started=started, iterations=result.iterations, message=message,
                     extras={"osqp_solve_time": result.solve_time})


@register_backend("osqp", supports=kinds("least_squares"), options=LeastSquaresOsqpOptions, requires=("osqp",),
                  priority=10)
def _osqp_backend(problem: Any, options: LeastSquaresOsqpOptions) -> LeastSquaresSolution:
    """Backend ``osqp`` (see :func:`solve_osqp`)."""
    return solve_osqp(problem, options)


@register_backend("lsq_linear", supports=kinds("least_squares"), options=LsqLinearOptions, requires=("scipy",),
                  priority=5)
def solve_lsq_linear(problem: Any, options: LsqLinearOptions) -> LeastSquaresSolution:
    """Solve with :func:`scipy.optimize.lsq_linear` (bounds only).

    Raises
    ------
    ConfigError
        The problem has general constraints ``C`` (use ``solver="osqp"``), or ``method="bvls"``
        was asked for a sparse ``A``.
    """
    if problem.C is not None:
        raise ConfigError(f"solver 'lsq_linear' takes bounds only; this problem has general constraints `C` "
                          f"({problem.C.shape[0]} rows): use solver 'osqp'")
    from scipy.optimize import lsq_linear

    started = time.perf_counter()
    A, b = problem.stacked()
    sparse = sp.issparse(A)
    method = options.method if options.method != "auto" else ("trf" if sparse else "bvls")
    if method == "bvls" and sparse:
        raise ConfigError("lsq_linear: method 'bvls' needs a dense `A`; use method 'trf' (or 'auto')")
    fixed = problem.lower == problem.upper
    x = np.where(fixed, problem.lower, 0.0)
    free = np.flatnonzero(~fixed)
    native, nit = "1", 0
    if free.size:
        Af = A[:, free] if not sparse else sp.csc_matrix(A)[:, free]
        bf = b - np.asarray(A @ x).ravel() if fixed.any() else b
        kwargs: dict[str, Any] = {"method": method, "tol": options.tol}
        if method == "trf":
            kwargs["lsq_solver"] = None if options.lsq_solver == "auto" else options.lsq_solver
            if options.lsmr_tol:
                kwargs["lsmr_tol"] = options.lsmr_tol
        if options.max_iter:
            kwargs["max_iter"] = options.max_iter
        elif method == "bvls":   # scipy's default (n) stops bvls one check short of its optimality test
            kwargs["max_iter"] = 10 * free.size + 100
        try:
            res = lsq_linear(Af, bf, bounds=(problem.lower[free], problem.upper[free]), **kwargs)
        except (ValueError, np.linalg.LinAlgError) as exc:
            return certified(problem, "lsq_linear", "error", Status.SOLVER_ERROR, None, None, kkt_tol=options.kkt_tol,
                             started=started, iterations=None, message=f"lsq_linear failed: {exc}")
        x[free] = res.x
        native, nit = str(int(res.status)), int(res.nit)
        message = f"lsq_linear ({method}) status {native}: {res.message}"
    else:
        message = "every unknown is fixed by lower == upper"
    status = map_status(LSQ_LINEAR_STATUS, native)
    if not np.isfinite(x).all():
        status = Status.SOLVER_ERROR
    return certified(problem, "lsq_linear", native, status, x if status is not Status.SOLVER_ERROR else None, None,
                     kkt_tol=options.kkt_tol, started=started, iterations=nit, message=message,
                     extras={"method": method, "n_fixed": int(fixed.sum())})

