"""Motion tomography on the 240-cell pool problem: OSQP QP vs Kaczmarz vs dense scipy ``lsq_linear``.

Three ways to the estimate, on the same data (problems/tomography_pool_240cells.toml:
24 robotic-fish passes with AHC, 204 visited cells, lambda = 1 s^2, |f| <= 0.17 m/s):

* ``osqp``      - fishocp's backend: sparse QP per outer fixed-point iteration on L(f), warm-started;
* ``lsq_dense`` - the same outer fixed point, each inner problem solved by
  ``scipy.optimize.lsq_linear`` (dense, bounds, method "bvls") on the stacked system
  ``[L; sqrt(lambda) D] f = [d; 0]`` - the textbook peer for bounded least squares;
* ``kaczmarz``  - fishocp's Eq. 6.13 iteration, stopped by the discrepancy principle (3 %).

Also timed: one inner QP at a fixed L (OSQP cold, OSQP warm, lsq_linear), which isolates the
linear-algebra cost from the outer iteration.  Wall times are medians of REPEAT runs; the
machine is shared, so read the ratios.

Run: ``python benchmarks/bench_tomography.py``
"""
from __future__ import annotations

import statistics
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.optimize import lsq_linear

REPEAT = 7
ROOT = Path(__file__).resolve().parents[1]


def _median_time(fn, repeat: int = REPEAT):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _stacked(problem, cells, flow):
    """Dense ``A z = b`` with ``z = [f_x; f_y]`` on ``cells``: ``||A z - b||^2`` is the QP objective."""
    lm = problem.memory_matrix(flow).toarray()[:, cells]
    dm = problem.grid.difference_operator(cells).toarray() * np.sqrt(problem.regularization)
    block = np.vstack([lm, dm])
    a = np.block([[block, np.zeros_like(block)], [np.zeros_like(block), block]])
    zeros = np.zeros(dm.shape[0])
    b = np.concatenate([problem.errors[:, 0], zeros, problem.errors[:, 1], zeros])
    return a, b


def lsq_fixed_point(problem, outer_tol: float = 1e-8, max_outer: int = 200) -> tuple[np.ndarray, int]:
    """The osqp backend's outer iteration (undamped; it converges here) with ``lsq_linear`` inside."""
    cells = np.flatnonzero(problem.visited)
    n = cells.size
    f = np.zeros((problem.grid.n_cells, 2))
    for k in range(1, max_outer + 1):
        a, b = _stacked(problem, cells, f)
        z = lsq_linear(a, b, bounds=(-problem.f_max, problem.f_max), method="bvls", tol=1e-12).x
        new = np.zeros_like(f)
        new[cells] = z.reshape(2, n).T
        change = np.max(np.abs(new - f))
        f = new
        if change <= outer_tol:
            return f, k
    return f, max_outer


def main() -> None:
    import qpsolvers

    import fishocp.applications.tomography  # noqa: F401
    from fishocp.applications.tomography.solvers import inner_least_squares
    from fishocp.io.problem_files import load
    from fishocp.methods.least_squares import qp_form

    problem = load(ROOT / "problems/tomography_pool_240cells.toml")
    truth = problem.true_cells
    vis = problem.visited

    def rel(f: np.ndarray) -> float:
        return float(np.linalg.norm(f[vis] - truth[vis]) / np.linalg.norm(truth[vis]))

    print(f"240-cell pool problem: {len(problem.trajectories)} passes, {int(vis.sum())} visited cells, "
          f"{2 * int(vis.sum())} unknowns, lambda = {problem.regularization}, f_max = {problem.f_max} m/s; "
          f"median of {REPEAT}")

    # -- full solves (outer fixed point) ------------------------------------------------------
    t_osqp, sol = _median_time(lambda: problem.solve("osqp"))
    t_kz, kz = _median_time(lambda: problem.solve("kaczmarz", residual_tol=0.03))
    t_lsq, (f_lsq, k_lsq) = _median_time(lambda: lsq_fixed_point(problem), repeat=5)
    f_osqp = np.nan_to_num(sol.flow)
    print("\nfull estimate (fixed point on L(f))")
    print(f"{'method':12s} {'wall [s]':>10s} {'iters':>6s} {'rel. error':>11s} {'max |f|-f_max':>14s}")
    for name, t, it, f in (("osqp", t_osqp, sol.iterations, f_osqp), ("lsq_dense", t_lsq, k_lsq, f_lsq),
                           ("kaczmarz", t_kz, kz.iterations, np.nan_to_num(kz.flow))):
        print(f"{name:12s} {t:10.4f} {it:6d} {rel(f):11.4f} {np.max(np.abs(f)) - problem.f_max:14.2e}")
    print(f"max |f_osqp - f_lsq| = {np.max(np.abs(f_osqp[vis] - f_lsq[vis])):.2e} m/s (same optimum)")
    print(f"ratios: lsq_dense / osqp = {t_lsq / t_osqp:.1f}x, kaczmarz / osqp = {t_kz / t_osqp:.2f}x")

    # -- one inner problem at the converged L ---------------------------------------------------
    cells = np.flatnonzero(vis)
    hessian, gradient, _, _, _ = qp_form(inner_least_squares(problem, cells, f_osqp, 0.0))
    bound = np.full(gradient.size, problem.f_max)
    z0 = np.concatenate([f_osqp[cells, 0], f_osqp[cells, 1]])

    def osqp_once(init):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return qpsolvers.solve_qp(sp.csc_matrix(hessian), gradient, lb=-bound, ub=bound, solver="osqp",
                                      initvals=init, eps_abs=1e-10, eps_rel=1e-10, polish=False, max_iter=200000)

    a, b = _stacked(problem, cells, f_osqp)
    t_cold, z_cold = _median_time(lambda: osqp_once(None))
    t_warm, _ = _median_time(lambda: osqp_once(z0))
    t_one_lsq, r_lsq = _median_time(lambda: lsq_linear(a, b, bounds=(-problem.f_max, problem.f_max), method="bvls", tol=1e-12))
    obj = lambda z: float(np.sum((a @ z - b) ** 2))  # noqa: E731
    print(f"\none inner QP at fixed L ({a.shape[0]} x {a.shape[1]} stacked system, "
          f"Hessian nnz {hessian.nnz} of {hessian.shape[0] ** 2})")
    print(f"osqp cold {t_cold * 1e3:8.2f} ms  osqp warm {t_warm * 1e3:8.2f} ms  lsq_linear {t_one_lsq * 1e3:8.2f} ms")
    print(f"objective: osqp {obj(z_cold):.10e}  lsq_linear {obj(r_lsq.x):.10e}  "
          f"rel. diff {abs(obj(z_cold) - obj(r_lsq.x)) / obj(r_lsq.x):.1e}")
    print(f"ratios: lsq_linear / osqp cold = {t_one_lsq / t_cold:.1f}x, osqp cold / warm = {t_cold / t_warm:.1f}x")


if __name__ == "__main__":
    main()
