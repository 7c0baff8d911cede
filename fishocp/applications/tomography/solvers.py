"""Backends for :class:`~fishocp.applications.tomography.problem.Tomography`: ``kaczmarz`` and ``osqp``.

* ``kaczmarz`` - the row-action iteration of Eq. 6.13 (Kaczmarz's method, ref. [80] of
  the seed): for each trajectory ``i`` in turn, project the estimate onto
  ``{f : L_i(f^k) f = d_i}`` with the row re-evaluated at the current estimate, so
  the nonlinearity of ``L(f)`` is handled inside the sweep; optionally followed by a
  projection onto the bounds ``|f| <= f_max`` (POCS).  Without bounds it converges,
  for consistent data, to the solution nearest the start ``f = 0``; it does not use
  ``regularization``.
* ``osqp`` - the regularised, bounded least squares of :mod:`fishocp.applications.tomography.problem`
  as a :class:`fishocp.LeastSquares` per outer iteration (:func:`inner_least_squares`), solved by its
  ``osqp`` backend (a sparse QP through :mod:`fishocp.methods.qp`, KKT-checked), inside an outer
  fixed point on ``L(f)``:
  ``f^{k+1} = argmin ||L(f^k) f - d||^2 + lambda ||D f||^2`` s.t. bounds, each QP
  warm-started at the previous estimate, until ``max |f^{k+1} - f^k| <= outer_tol``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fishocp.core.errors import ProblemError
from fishocp.core.registry import kinds, register_backend
from fishocp.core.solution import SolveStats
from fishocp.core.status import Status, map_status
from fishocp.core.validation import require_in, require_int, require_nonnegative, require_positive
from fishocp.methods.least_squares import LeastSquaresOsqpOptions
from fishocp.methods.least_squares import solve_osqp as solve_least_squares
from fishocp.problems.least_squares import LeastSquares

from .problem import Tomography, TomographySolution

__all__ = ["KaczmarzOptions", "OsqpOptions", "solve_kaczmarz", "solve_osqp", "inner_least_squares", "KACZMARZ_STATUS"]

KACZMARZ_STATUS: dict[str, Status] = {
    "converged": Status.OPTIMAL,
    "discrepancy": Status.OPTIMAL,
    "max_sweeps": Status.ITERATION_LIMIT,
    "diverged": Status.SOLVER_ERROR,
}
"""Kaczmarz stop reason -> Status."""



@dataclass(frozen=True)
class KaczmarzOptions:
    """Options of the ``kaczmarz`` backend.

    Attributes
    ----------
    max_sweeps
        Largest number of passes over all trajectories.
    tol
        Stop when no cell changes by more than this over a sweep, m/s (the fixed point).
    residual_tol
        If > 0, also stop as soon as ``||L(f) f - d|| <= residual_tol ||d||``
        (Morozov's discrepancy principle): on ill-posed, underdetermined data Kaczmarz
        semi-converges, and stopping at the noise/model-error level regularises it.
    relaxation
        Step ``omega`` in (0, 2) of each projection (1 is the plain Eq. 6.13).
    project_bounds
        Project onto ``|f_x|, |f_y| <= f_max`` after each row (no effect with ``f_max = inf``).
    """

    max_sweeps: int = 5000
    tol: float = 1e-10
    residual_tol: float = 0.0
    relaxation: float = 1.0
    project_bounds: bool = True

    def __post_init__(self) -> None:
        require_int("max_sweeps", self.max_sweeps, minimum=1)
        require_positive("tol", self.tol)
        require_in("residual_tol", self.residual_tol, 0.0, 1.0, closed=(True, False))
        if not 0 < self.relaxation < 2:
            raise ProblemError(f"`relaxation` must be in (0, 2) (got {self.relaxation!r})")


@dataclass(frozen=True)
class OsqpOptions:
    """Options of the ``osqp`` backend (``eps_*``, ``max_iter``, ``polish`` go to the ``osqp`` backend of
    :class:`fishocp.LeastSquares` that solves each outer iteration's least squares).

    Attributes
    ----------
    max_outer
        Largest number of outer fixed-point iterations on ``L(f)``.
    outer_tol
        Stop when no cell changes by more than this between outer iterations, m/s.
    proximal
        Weight ``mu`` of a proximal term ``mu ||f - f^k||^2`` in each outer QP,
        relative to the largest diagonal entry of ``L^T L``.  It vanishes at the fixed
        point, so it does not change the answer; it makes each QP strictly convex
        when fewer independent passes than cells leave ``L`` rank deficient
        (Fig. 6.3: 24 passes, 36 cells), where OSQP would otherwise wander along the
        null space between outer iterations.  The iteration then selects the
        minimiser nearest the start ``f = 0``, as Kaczmarz does.  0 disables it.
    min_damping
        Floor of the outer step ``beta``: ``f^{k+1} = f^k + beta (QP(f^k) - f^k)``,
        ``beta`` starting at 1 and halving whenever the fixed-point residual
        ``max |QP(f^k) - f^k|`` grows.  Inconsistent data (a fish whose heading
        drifts, Sec. 6.2) can make the plain iteration 2-cycle between bound-active
        estimates; damping leaves the fixed point unchanged and breaks the cycle.
        1 disables damping.
    warm_start
        Start each QP at the previous estimate.
    eps_abs, eps_rel
        OSQP absolute and relative tolerances.
    max_iter
        OSQP iteration limit per QP.
    polish
        OSQP solution polishing (off by default, as before :class:`fishocp.LeastSquares` took
        the inner problems over: the iteration counts and numbers stay those of
        ``benchmarks/RESULTS.md``; OSQP's polish message is kept off stdout either way).
    eps_dual_inf
        OSQP dual-infeasibility tolerance.  A least-squares QP is never unbounded,
        but with a rank-deficient ``L`` (fewer independent passes than cells) and a
        warm start at the optimum, OSQP's default 1e-4 raises false
        "dual infeasible" certificates; hence the tiny default.
    """

    max_outer: int = 200
    outer_tol: float = 1e-8
    proximal: float = 1e-6
    min_damping: float = 0.05
    warm_start: bool = True
    eps_abs: float = 1e-10
    eps_rel: float = 1e-10
    max_iter: int = 200000
    polish: bool = False
    eps_dual_inf: float = 1e-14

    def __post_init__(self) -> None:
        require_int("max_outer", self.max_outer, minimum=1)
        require_int("max_iter", self.max_iter, minimum=1)
        for name in ("outer_tol", "eps_abs", "eps_rel", "eps_dual_inf"):
            require_positive(name, getattr(self, name))
        require_in("min_damping", self.min_damping, 0.0, 1.0)
        require_nonnegative("proximal", self.proximal)


def _fill(problem: Tomography, flow: np.ndarray) -> np.ndarray:
    """Harmonic fill of unvisited cells: ``min ||D f||^2`` with visited cells held (max principle keeps bounds)."""
    grid = problem.grid
    unvisited = np.flatnonzero(~problem.visited)
    if unvisited.size == 0:
        return flow
    d_all = grid.difference_operator().tocsc()
    d_u, d_v = d_all[:, unvisited], d_all[:, np.flatnonzero(problem.visited)]
    lhs = (d_u.T @ d_u).tocsc()
    out = flow.copy()
    out[unvisited] = spla.spsolve(lhs, -(d_u.T @ (d_v @ flow[problem.visited]))).reshape(-1, 2)
    return out


def _finish(problem: Tomography, flow: np.ndarray | None, estimated: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    filled = estimated & ~problem.visited
    if flow is not None:
        flow = np.where(estimated[:, None], flow, np.nan)
    return flow, filled


@register_backend("kaczmarz", supports=kinds("tomography"), options=KaczmarzOptions, priority=5)
def solve_kaczmarz(problem: Tomography, options: KaczmarzOptions) -> TomographySolution:
    """Eq. 6.13: cyclic row projections with ``L_i`` re-evaluated at the current estimate."""
    start = time.perf_counter()
    lengths = problem.lengths.tocsr()
    d = problem.errors
    n_cells = problem.grid.n_cells
    rows = [(lengths.indices[lengths.indptr[i]:lengths.indptr[i + 1]],
             lengths.data[lengths.indptr[i]:lengths.indptr[i + 1]]) for i in range(lengths.shape[0])]
    cos_h, sin_h = np.cos(problem.headings), np.sin(problem.headings)
    sh = problem.speeds
    bound = problem.f_max if (options.project_bounds and math.isfinite(problem.f_max)) else None
    fx, fy = np.zeros(n_cells), np.zeros(n_cells)
    omega = options.relaxation
    d_norm = float(np.linalg.norm(d))
    reason, sweeps, change, residual = "max_sweeps", 0, math.inf, math.nan
    for sweeps in range(1, options.max_sweeps + 1):
        px, py = fx.copy(), fy.copy()
        for i, (cols, length) in enumerate(rows):
            ax, ay = fx[cols], fy[cols]
            s_tr = np.maximum(np.sqrt((sh[i] * cos_h[i] + ax) ** 2 + (sh[i] * sin_h[i] + ay) ** 2), 1e-3 * sh[i])
            w = length / s_tr
            ww = w @ w
            ax = ax + (omega * (d[i, 0] - w @ ax) / ww) * w
            ay = ay + (omega * (d[i, 1] - w @ ay) / ww) * w
            if bound is not None:
                np.clip(ax, -bound, bound, out=ax)
                np.clip(ay, -bound, bound, out=ay)
            fx[cols], fy[cols] = ax, ay
        change = float(max(np.max(np.abs(fx - px)), np.max(np.abs(fy - py))))
        if not math.isfinite(change):
            reason = "diverged"
            break
        if change <= options.tol:
            reason = "converged"
            break
        if options.residual_tol > 0:
            f = np.column_stack([fx, fy])
            residual = float(np.linalg.norm(problem.memory_matrix(f) @ f - d)) / d_norm if d_norm > 0 else 0.0
            if residual <= options.residual_tol:
                reason = "discrepancy"
                break
    f = np.column_stack([fx, fy])
    status = map_status(KACZMARZ_STATUS, reason)
    estimated = problem.visited.copy()
    # at the sweep limit the last estimate is kept (status iteration_limit says it is not converged)
    keep = status.has_solution or (status is Status.ITERATION_LIMIT and bool(np.isfinite(f).all()))
    flow: np.ndarray | None = f if keep else None
    if flow is not None and problem.fill_unvisited:
        flow = _fill(problem, flow)
        estimated[:] = True
    flow, filled = _finish(problem, flow, estimated)
    message = f"{reason} after {sweeps} sweeps (last change {change:.3g} m/s)"
    if reason == "discrepancy":
        message += f", relative data residual {residual:.3g} <= {options.residual_tol:g}"
    if filled.any():
        message += f"; {int(filled.sum())} unvisited cells filled by smoothing"
    return TomographySolution(
        problem=problem, status=status, solver="kaczmarz", message=message,
        stats=SolveStats(wall_time=time.perf_counter() - start, iterations=sweeps, backend_status=reason,
                         extras={"last_change": change, "relative_residual": residual}),
        flow=flow, visited=problem.visited.copy(), filled=filled, iterations=sweeps)


def inner_least_squares(problem: Tomography, cells: np.ndarray, flow: np.ndarray, proximal: float,
                        smoothing: sp.spmatrix | None = None) -> LeastSquares:
    """The least squares of one outer iteration at ``L(f^k)``, in ``z = [f_x; f_y]`` on ``cells``.

    ``||L(f^k) f - d||^2 + lambda ||D f||^2 + mu ||f - f^k||^2`` s.t. ``|f| <= f_max`` is twice
    :class:`fishocp.LeastSquares` with ``A = diag(S, S)``, ``S = [L; sqrt(mu) I]``,
    ``b = [d_x; sqrt(mu) f^k_x; d_y; sqrt(mu) f^k_y]``, ``R = diag(D, D)``, ``rho = lambda`` and the
    bounds ``-f_max <= z <= f_max``; ``mu`` is ``proximal`` times the largest diagonal entry of
    ``L' L`` (see :class:`OsqpOptions`).  ``smoothing`` is ``diag(D, D)`` when the caller has it
    (it does not change between outer iterations); otherwise it is built here.
    """
    lm = problem.memory_matrix(flow).tocsc()[:, cells]
    n = cells.size
    mu = proximal * float(np.asarray(lm.multiply(lm).sum(axis=0)).max(initial=0.0))
    d = problem.errors
    fk = flow[cells]
    if mu > 0:
        root = math.sqrt(mu)
        block = sp.vstack([lm, root * sp.identity(n, format="csc")], format="csc")
        b = np.concatenate([d[:, 0], root * fk[:, 0], d[:, 1], root * fk[:, 1]])
    else:
        block, b = lm, np.concatenate([d[:, 0], d[:, 1]])
    if smoothing is None and problem.regularization > 0:
        smoothing = _smoothing(problem, cells)
    return LeastSquares(A=sp.block_diag([block, block], format="csr"), b=b, R=smoothing,
                        rho=problem.regularization if smoothing is not None else 0.0,
                        lower=-problem.f_max, upper=problem.f_max)


def _smoothing(problem: Tomography, cells: np.ndarray) -> sp.csr_matrix:
    """``diag(D, D)``: differences between neighbouring cells of both flow components."""
    dmat = problem.grid.difference_operator(cells).tocsc()
    return sp.block_diag([dmat, dmat], format="csr")


@register_backend("osqp", supports=kinds("tomography"), options=OsqpOptions, requires=("osqp",), priority=10)
def solve_osqp(problem: Tomography, options: OsqpOptions) -> TomographySolution:
    """Bounded, regularised least squares as OSQP QPs in an outer fixed point on ``L(f)``."""
    start = time.perf_counter()
    n_cells = problem.grid.n_cells
    estimated = np.ones(n_cells, bool) if problem.fill_unvisited else problem.visited.copy()
    cells = np.flatnonzero(estimated)
    n = cells.size
    inner = LeastSquaresOsqpOptions(eps_abs=options.eps_abs, eps_rel=options.eps_rel, max_iter=options.max_iter,
                                    polish=options.polish, eps_dual_inf=options.eps_dual_inf)
    smoothing = _smoothing(problem, cells) if problem.regularization > 0 else None
    f = np.zeros((n_cells, 2))
    z = np.zeros(2 * n)
    beta = 1.0
    worst, admm, outer, change, native, message = Status.OPTIMAL, 0, 0, math.inf, "", ""
    inner_failed = False
    for outer in range(1, options.max_outer + 1):
        result = solve_least_squares(inner_least_squares(problem, cells, f, options.proximal, smoothing), inner,
                                     x0=z if options.warm_start else None)
        native, status = result.stats.backend_status, result.status
        admm += result.stats.iterations or 0
        if not status.has_solution:
            worst, inner_failed = status, True
            message = f"outer iteration {outer}: OSQP status {native} ({result.message})"
            break
        if status.is_inaccurate:
            worst = Status.OPTIMAL_INACCURATE
        f_qp = np.zeros((n_cells, 2))
        f_qp[cells] = result.x.reshape(2, n).T
        previous, change = change, float(np.max(np.abs(f_qp - f)))
        if change <= options.outer_tol:
            f = f_qp
            break
        if change > previous:
            beta = max(0.5 * beta, options.min_damping)
        f = f + beta * (f_qp - f)
        z = np.concatenate([f[cells, 0], f[cells, 1]])
    else:
        if worst.has_solution:
            worst = Status.ITERATION_LIMIT
    if worst.has_solution:
        message = (f"fixed point on L(f) converged in {outer} outer iterations (residual {change:.3g} m/s, "
                   f"damping {beta:g}), {admm} OSQP iterations, last status {native}")
    elif worst is Status.ITERATION_LIMIT and not inner_failed:
        message = (f"outer fixed point not converged after {outer} iterations (last change {change:.3g} m/s); "
                   "the last estimate is kept")
    # the last estimate is kept at the outer iteration limit, not after a failed inner QP
    keep = worst.has_solution or (worst is Status.ITERATION_LIMIT and not inner_failed and bool(np.isfinite(f).all()))
    flow, filled = _finish(problem, f if keep else None, estimated)
    if filled.any():
        message += f"; {int(filled.sum())} unvisited cells filled by smoothing"
    return TomographySolution(
        problem=problem, status=worst, solver="osqp", message=message,
        stats=SolveStats(wall_time=time.perf_counter() - start, iterations=admm, backend_status=native,
                         extras={"outer_iterations": outer, "admm_iterations": admm, "last_change": change,
                                 "damping": beta}),
        flow=flow, visited=problem.visited.copy(), filled=filled, iterations=outer)
