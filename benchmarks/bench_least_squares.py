"""fishocp.LeastSquares against scipy.optimize.lsq_linear on bounded least squares, dense and sparse.

For each size: a random bounded problem ``min 1/2 ||A x - b||^2`` s.t. ``lower <= x <= upper`` with
about a third of the bounds active at the optimum (``b`` is made from an ``x`` that leaves the box
in a third of its entries, plus noise).  Timed, interleaved, ``--repeats`` times (medians):

* ``osqp``       - ``problem.solve("osqp")``: the QP assembly, OSQP with polish, fishocp's KKT check;
* ``lsq_linear`` - ``problem.solve("lsq_linear")``: fishocp's wrapper of the peer, with the KKT check;
* ``scipy``      - ``scipy.optimize.lsq_linear`` called directly (``bvls`` dense, ``trf`` sparse),
  the peer alone.

Printed per size: the three medians, the ratios osqp / scipy and lsq_linear / scipy, the statuses,
and the objective difference ``(f_osqp - f_scipy) / f_scipy`` (negative: fishocp's point is better).

Run: ``python benchmarks/bench_least_squares.py --repeats 5``
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import scipy.sparse as sp
from scipy.optimize import lsq_linear

import fishocp

SIZES = (("dense", 200, 20, None), ("dense", 1000, 100, None), ("dense", 2000, 400, None),
         ("sparse", 5000, 500, 0.01), ("sparse", 20000, 2000, 0.001))


def make(kind: str, m: int, n: int, density: float | None, seed: int = 0) -> fishocp.LeastSquares:
    rng = np.random.default_rng(seed)
    if kind == "dense":
        A = rng.normal(size=(m, n))
    else:
        A = sp.random(m, n, density=density, random_state=seed, format="csr") + sp.eye(m, n, format="csr")
    x_true = rng.uniform(-1.5, 1.5, n)           # |x| > 1 for a third of the entries: those bounds bind
    b = A @ x_true + 0.05 * rng.normal(size=m)
    return fishocp.LeastSquares(A=A, b=b, lower=-1.0, upper=1.0)


def objective(problem: fishocp.LeastSquares, x: np.ndarray) -> float:
    r = problem.A @ x - problem.b
    return 0.5 * float(r @ r)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"bounded least squares, |x| <= 1; median of {args.repeats} interleaved repetitions")
    header = (f"{'A':6s} {'m':>6s} {'n':>5s} {'active':>6s} {'osqp [s]':>9s} {'lsq_lin [s]':>11s} {'scipy [s]':>9s} "
              f"{'osqp/scipy':>10s} {'lsq_lin/scipy':>13s} {'status osqp / lsq_lin':>24s} {'Δf/f osqp':>10s} "
              f"{'Δf/f lsq_lin':>12s}")
    print(header)
    warm = make("dense", 20, 5, None)
    warm.solve("osqp"), warm.solve("lsq_linear")     # imports (osqp, scipy.optimize) before any timing
    for kind, m, n, density in SIZES:
        problem = make(kind, m, n, density)
        method = "bvls" if kind == "dense" else "trf"
        times: dict[str, list[float]] = {"osqp": [], "lsq_linear": [], "scipy": []}
        out: dict[str, object] = {}
        for _ in range(args.repeats):
            for name in times:
                t0 = time.perf_counter()
                if name == "scipy":
                    out[name] = lsq_linear(problem.A, problem.b, bounds=(-1.0, 1.0), method=method, tol=1e-12,
                                           max_iter=10 * n + 100 if method == "bvls" else None)
                else:
                    out[name] = problem.solve(name)
                times[name].append(time.perf_counter() - t0)
        med = {k: statistics.median(v) for k, v in times.items()}
        f_ref = objective(problem, out["scipy"].x)
        diff = {k: (out[k].objective - f_ref) / f_ref for k in ("osqp", "lsq_linear")}
        active = int(np.count_nonzero(out["osqp"].active_bounds))
        statuses = f"{out['osqp'].status.value} / {out['lsq_linear'].status.value}"
        print(f"{kind:6s} {m:6d} {n:5d} {active:6d} {med['osqp']:9.4f} {med['lsq_linear']:11.4f} {med['scipy']:9.4f} "
              f"{med['osqp'] / med['scipy']:9.2f}x {med['lsq_linear'] / med['scipy']:12.2f}x {statuses:>24s} "
              f"{diff['osqp']:+10.1e} {diff['lsq_linear']:+12.1e}")


if __name__ == "__main__":
    main()
