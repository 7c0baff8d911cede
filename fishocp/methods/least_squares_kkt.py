"""KKT residuals of a constrained linear least-squares point, computed without trusting the solver.

For ``min 1/2 ||W (A x - b)||^2 + 1/2 rho ||R x||^2`` s.t. ``l <= x <= u``, ``cl <= C x <= cu``
the gradient is ``g = A' W^2 (A x - b) + rho R' R x``.  Given ``x`` and the multipliers ``y`` of the
rows of ``C`` (from the backend; none without ``C``), the multipliers ``z`` of the bounds are
recovered from the gradient: ``z = -(g + C' y)``, kept only with a sign a bound can carry
(``z_i > 0`` needs a finite ``u_i``, ``z_i < 0`` a finite ``l_i``).  What cannot be absorbed stays
in the stationarity residual; a multiplier on a bound that ``x`` does not touch shows up in the
complementarity residual.  Multipliers ``y`` with a sign no row bound can carry are dropped the
same way before ``g + C' y`` is formed.

The residuals are relative: stationarity to the largest term of the gradient, primal
feasibility to the largest entry of ``x`` and ``C x``, complementarity to their product (each
scale is 1 when it is 0), so the test does not depend on the units of ``x`` or ``b``.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from fishocp.results.least_squares import KKTResiduals

__all__ = ["kkt_residuals", "gradient_terms"]


def gradient_terms(problem: Any, x: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """The gradient ``A' W^2 (A x - b) + rho R' R x`` at ``x`` and the sizes of its terms (infinity norms)."""
    w2 = problem.weights ** 2
    ax = np.asarray(problem.A @ x).ravel()
    data = np.asarray(problem.A.T @ (w2 * ax)).ravel()
    rhs = np.asarray(problem.A.T @ (w2 * problem.b)).ravel()
    g = data - rhs
    sizes = [_norm(data), _norm(rhs)]
    if problem.rho > 0:
        rx = problem.regularizer @ x
        reg = problem.rho * np.asarray(problem.regularizer.T @ rx).ravel()
        g = g + reg
        sizes.append(_norm(reg))
    return g, sizes


def _norm(v: np.ndarray) -> float:
    return float(np.max(np.abs(v), initial=0.0))


def _signed(mult: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``mult`` with the parts no bound can carry removed (> 0 needs a finite upper, < 0 a finite lower)."""
    low_ok, up_ok = np.isfinite(lower), np.isfinite(upper)
    return np.clip(mult, np.where(low_ok, -np.inf, 0.0), np.where(up_ok, np.inf, 0.0))


def _complementarity(mult: np.ndarray, value: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """``max_i |mult_i|`` times the distance of ``value_i`` to the bound the multiplier's sign points at."""
    up_gap = np.where(mult > 0, np.maximum(np.where(np.isfinite(upper), upper - value, 0.0), 0.0), 0.0)
    low_gap = np.where(mult < 0, np.maximum(np.where(np.isfinite(lower), value - lower, 0.0), 0.0), 0.0)
    return _norm(np.abs(mult) * (up_gap + low_gap))


def _violation(value: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    return max(_norm(np.maximum(lower - value, 0.0)), _norm(np.maximum(value - upper, 0.0)))


def kkt_residuals(problem: Any, x: np.ndarray, y: np.ndarray | None, tolerance: float
                  ) -> tuple[KKTResiduals, np.ndarray, np.ndarray]:
    """KKT residuals at ``x``, with the bound multipliers recovered from the gradient.

    Parameters
    ----------
    problem
        A :class:`~fishocp.problems.least_squares.LeastSquares`.
    x
        The point, (n,).
    y
        Multipliers of the rows of ``C`` (p,), or ``None`` (zeros).
    tolerance
        What the residuals are tested against (stored in the result).

    Returns
    -------
    residuals, z, y
        :class:`~fishocp.results.least_squares.KKTResiduals`, the bound multipliers ``z`` (n,) and the
        row multipliers ``y`` (p,) actually used (signs no bound can carry removed).
    """
    x = np.asarray(x, float)
    g, sizes = gradient_terms(problem, x)
    p = 0 if problem.C is None else problem.C.shape[0]
    if p:
        cx = np.asarray(problem.C @ x).ravel()
        y = _signed(np.zeros(p) if y is None else np.asarray(y, float), problem.constraint_lower,
                    problem.constraint_upper)
        cty = np.asarray(problem.C.T @ y).ravel()
        g = g + cty
        sizes.append(_norm(cty))
    else:
        cx, y = np.zeros(0), np.zeros(0)
    z = _signed(-g, problem.lower, problem.upper)
    sizes.append(_norm(z))
    scale_d = max(sizes) or 1.0             # relative to the largest term (1 when every term is 0)
    scale_p = max(_norm(x), _norm(cx)) or 1.0
    stat = _norm(g + z) / scale_d
    prim = max(_violation(x, problem.lower, problem.upper),
               _violation(cx, problem.constraint_lower, problem.constraint_upper) if p else 0.0) / scale_p
    comp = max(_complementarity(z, x, problem.lower, problem.upper),
               _complementarity(y, cx, problem.constraint_lower, problem.constraint_upper) if p else 0.0)
    comp /= scale_d * scale_p
    return KKTResiduals(stationarity=stat, primal_feasibility=prim, complementarity=comp,
                        tolerance=tolerance), z, y
