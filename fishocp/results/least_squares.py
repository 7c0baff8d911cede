"""The answer to a constrained linear least-squares problem, with the KKT residuals that certify it.

For ``min 1/2 ||W (A x - b)||^2 + 1/2 rho ||R x||^2`` s.t. ``lower <= x <= upper`` and
``constraint_lower <= C x <= constraint_upper`` (:class:`fishocp.problems.least_squares.LeastSquares`)
a point ``x`` with multipliers ``z`` (bounds) and ``y`` (rows of ``C``) is optimal when

* stationarity: ``A' W^2 (A x - b) + rho R' R x + C' y + z = 0``;
* primal feasibility: ``lower <= x <= upper``, ``constraint_lower <= C x <= constraint_upper``;
* complementarity: ``z_i > 0`` only where ``x_i = upper_i``, ``z_i < 0`` only where ``x_i = lower_i``
  (the same for ``y`` and the rows of ``C``).

The problem is convex, so these conditions are also sufficient.  :class:`KKTResiduals` holds
the three residuals, each divided by the size of the terms it balances, and the tolerance
they were tested against; a :class:`LeastSquaresSolution` is ``optimal`` only when all three
are within it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fishocp.core.errors import NoSolution
from fishocp.core.serialize import jsonable
from fishocp.core.solution import Solution

__all__ = ["KKTResiduals", "LeastSquaresSolution", "ACTIVE_LOWER", "ACTIVE_UPPER", "ACTIVE_EQUAL", "FREE"]

FREE, ACTIVE_LOWER, ACTIVE_UPPER, ACTIVE_EQUAL = 0, -1, 1, 2
"""Codes of :attr:`LeastSquaresSolution.active_bounds` / ``active_constraints``: free, at the lower
bound, at the upper bound, an equality (``lower == upper``)."""

_RESIDUALS = ("stationarity", "primal_feasibility", "complementarity")


@dataclass(frozen=True, kw_only=True)
class KKTResiduals:
    """KKT residuals of a least-squares point, each relative to the size of the terms it balances.

    Attributes
    ----------
    stationarity
        ``||A' W^2 (A x - b) + rho R' R x + C' y + z||_inf / s_d``, where ``s_d`` is the largest
        of the infinity norms of the terms (``A' W^2 A x``, ``A' W^2 b``, ``rho R' R x``, ``C' y``, ``z``;
        1 when they are all 0).
        Multipliers of the wrong sign, or on a side without a bound, are not counted as multipliers:
        they stay in this residual.
    primal_feasibility
        Largest violation of the bounds and of the rows of ``C``, divided by
        ``s_p = max(||x||_inf, ||C x||_inf)`` (1 when it is 0).
    complementarity
        ``max_i |z_i| * (distance of x_i to the bound z_i acts on)`` (and the same for ``y`` and
        ``C x``), divided by ``s_d s_p``.
    tolerance
        The tolerance all three were tested against.
    """

    stationarity: float
    primal_feasibility: float
    complementarity: float
    tolerance: float

    @property
    def worst(self) -> tuple[str, float]:
        """Name and value of the largest residual."""
        name = max(_RESIDUALS, key=lambda k: _finite_or_inf(getattr(self, k)))
        return name, getattr(self, name)

    @property
    def holds(self) -> bool:
        """Whether every residual is within :attr:`tolerance` (NaN fails)."""
        return all(getattr(self, k) <= self.tolerance for k in _RESIDUALS)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary of the three residuals and the tolerance."""
        return jsonable({k: getattr(self, k) for k in (*_RESIDUALS, "tolerance")})


def _finite_or_inf(v: float) -> float:
    return math.inf if math.isnan(v) else v


@dataclass(frozen=True, kw_only=True)
class LeastSquaresSolution(Solution):
    """A solution of :class:`~fishocp.problems.least_squares.LeastSquares`.

    Numbers that a failed solve does not have (``x``, the multipliers, the active sets) raise
    :class:`~fishocp.core.errors.NoSolution` when asked for; ``objective`` and ``residual_norm``
    are then ``nan``.

    Attributes
    ----------
    solution
        The minimiser ``x`` (units of the problem's unknowns), (n,); ``None`` without a solution.
    bound_multipliers
        ``z`` of ``lower <= x <= upper`` (> 0 at an upper bound, < 0 at a lower one), in the units of
        the gradient of the objective, (n,).
    constraint_multipliers
        ``y`` of ``constraint_lower <= C x <= constraint_upper`` (same sign convention), (p,).
    kkt
        The KKT residuals of the returned point (:class:`KKTResiduals`), computed by fishocp, not
        taken from the backend; ``None`` without a point.
    objective
        ``1/2 ||W (A x - b)||^2 + 1/2 rho ||R x||^2`` at ``x`` (units of ``b`` squared).
    residual_norm
        ``||W (A x - b)||_2`` at ``x``.
    active_tolerance
        A bound (row of ``C``) counts as active when ``x`` is within this distance of it,
        relative to ``1 + |bound|``.
    """

    solution: np.ndarray | None = field(default=None, repr=False)
    bound_multipliers: np.ndarray | None = field(default=None, repr=False)
    constraint_multipliers: np.ndarray | None = field(default=None, repr=False)
    kkt: KKTResiduals | None = None
    objective: float = math.nan
    residual_norm: float = math.nan
    active_tolerance: float = 1e-7

    def _need(self, value: Any, what: str) -> Any:
        if value is None:
            raise NoSolution(f"no {what}: the least-squares solve ended with status {self.status.value} "
                             f"({self.message})")
        return value

    @property
    def x(self) -> np.ndarray:
        """The minimiser ``x``, (n,).

        Raises
        ------
        NoSolution
            The solve has no point.
        """
        return self._need(self.solution, "solution x")

    @property
    def multipliers(self) -> tuple[np.ndarray, np.ndarray]:
        """``(z, y)``: multipliers of the bounds (n,) and of the rows of ``C`` (p,)."""
        return (self._need(self.bound_multipliers, "multipliers"),
                self._need(self.constraint_multipliers, "multipliers"))

    @property
    def residuals_vector(self) -> np.ndarray:
        """Weighted residuals ``W (A x - b)``, in units of ``b`` times the weights, (m,)."""
        p = self.problem
        return p.weights * (p.A @ self.x - p.b)

    def _active(self, value: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        tol_lo = self.active_tolerance * (1.0 + np.abs(np.where(np.isfinite(lower), lower, 0.0)))
        tol_up = self.active_tolerance * (1.0 + np.abs(np.where(np.isfinite(upper), upper, 0.0)))
        code = np.zeros(value.shape, np.int8)
        code[value - lower <= tol_lo] = ACTIVE_LOWER
        code[upper - value <= tol_up] = ACTIVE_UPPER
        code[lower == upper] = ACTIVE_EQUAL
        return code

    @property
    def active_bounds(self) -> np.ndarray:
        """Per unknown: 0 free, -1 at ``lower``, +1 at ``upper``, 2 fixed (``lower == upper``), (n,) int8."""
        p = self.problem
        return self._active(self.x, p.lower, p.upper)

    @property
    def active_constraints(self) -> np.ndarray:
        """Per row of ``C``: 0 free, -1 at ``constraint_lower``, +1 at ``constraint_upper``, 2 an equality."""
        p = self.problem
        if p.C is None:
            return np.zeros(0, np.int8)
        return self._active(np.asarray(p.C @ self.x).ravel(), p.constraint_lower, p.constraint_upper)

    def residuals(self) -> KKTResiduals:
        """The KKT residuals of the returned point (what the CLI prints as ``residuals``).

        Raises
        ------
        NoSolution
            The solve has no point.
        """
        return self._need(self.kkt, "KKT residuals")

    def unit_table(self) -> dict[str, str]:
        """Units of the report's keys (``objective``, ``residual_norm``: those of the weighted data)."""
        return {**super().unit_table(), "stationarity": "-", "primal_feasibility": "-", "complementarity": "-"}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary: ``x``, ``objective``, ``residual_norm``, the active sets, multipliers and KKT residuals."""
        out = super().to_dict()
        has = self.solution is not None
        names = list(self.problem.names) if getattr(self.problem, "names", ()) else None
        out.update(
            objective=self.objective, residual_norm=self.residual_norm,
            n_unknowns=int(self.problem.n), n_rows=int(self.problem.m),
            n_active_bounds=int(np.count_nonzero(self.active_bounds)) if has else None,
            n_active_constraints=int(np.count_nonzero(self.active_constraints)) if has else None,
            names=names, x=self.solution if has else None,
            active_bounds=self.active_bounds if has else None,
            active_constraints=self.active_constraints if has else None,
            bound_multipliers=self.bound_multipliers, constraint_multipliers=self.constraint_multipliers,
            kkt=None if self.kkt is None else self.kkt.to_dict(),
        )
        return jsonable(out)

    def plot(self, ax: Any = None) -> Any:
        """Two panels: the weighted residuals ``W (A x - b)`` per row, and ``x`` against its bounds
        (each unknown divided by the largest of ``|x_j|`` and its finite bounds, as units may differ).

        Returns
        -------
        numpy.ndarray
            The two axes (a new figure unless ``ax`` is a pair of axes).

        Raises
        ------
        NoSolution
            The solve has no point.
        """
        import matplotlib.pyplot as plt

        x = self.x
        p = self.problem
        if ax is None:
            fig, ax = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
        res_ax, x_ax = ax[0], ax[1]
        r = self.residuals_vector
        res_ax.bar(np.arange(r.size), r, color="tab:blue")
        res_ax.axhline(0.0, color="k", lw=0.6)
        res_ax.set(xlabel="row i", ylabel="w_i (A x - b)_i", title=f"weighted residuals, ||.|| = {self.residual_norm:.3g}")
        idx = np.arange(x.size)
        lo, up = np.where(np.isfinite(p.lower), p.lower, np.nan), np.where(np.isfinite(p.upper), p.upper, np.nan)
        # unknowns may have different units: each is drawn over its own scale (largest of |x|, |bounds|),
        # an active one at its bound (not at its last digits' noise around it)
        code = self.active_bounds
        shown = np.where(code == ACTIVE_LOWER, p.lower, np.where(code == ACTIVE_UPPER, p.upper, x))
        shown = np.where(code == ACTIVE_EQUAL, p.lower, shown)
        scale = np.nanmax(np.abs(np.vstack([shown, lo, up])), axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        x_ax.plot(idx, shown / scale, "o", color="tab:blue", label="x")
        x_ax.plot(idx, lo / scale, "^", color="tab:red", ms=5, label="lower")
        x_ax.plot(idx, up / scale, "v", color="tab:red", ms=5, label="upper")
        active = code != FREE
        if active.any():
            x_ax.plot(idx[active], shown[active] / scale[active], "o", mfc="none", mec="k", ms=11, label="active")
        if p.names:
            x_ax.set_xticks(idx, list(p.names), rotation=30, ha="right")
        x_ax.set(xlabel="unknown", ylabel="x_j / max(|x_j|, |bounds_j|)", title=f"x and its bounds ({self.status.value})")
        x_ax.legend(fontsize="small")
        return ax
