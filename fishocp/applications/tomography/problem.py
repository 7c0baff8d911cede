"""The motion-tomography problem (Sec. 6.1, Eq. 6.3-6.13) and its solution.

Given trajectories through a gridded domain, estimate the per-cell flow ``f_j``
that explains the motion-integration errors ``d_i`` (Eq. 6.3) through the
memory matrix ``L(f)`` (Eq. 6.11)::

    minimise  ||L(f) f_x - d_x||^2 + ||L(f) f_y - d_y||^2 + lambda (||D f_x||^2 + ||D f_y||^2)
    s.t.      -f_max <= f_x, f_y <= f_max                         (componentwise)

with the outer fixed point on ``L(f)`` (backend ``osqp``), or by the Kaczmarz
iteration Eq. 6.13 (backend ``kaczmarz``).  ``D`` takes differences between
cells sharing an edge.  Cells no trajectory visits are *unvisited*: their
estimate is masked (NaN) unless ``fill_unvisited`` asks the smoothing term to
fill them, which the solution then reports.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp

from fishocp.core.errors import NoSolution, ProblemError
from fishocp.core.problem import Problem
from fishocp.core.serialize import jsonable
from fishocp.core.solution import Solution
from fishocp.core.validation import require_positive, require_real

from .fields import FlowField, FlowSpec
from .grid import TomographyGrid
from .scenario import Scenario
from .vehicle import Trajectory, integration_error

__all__ = ["Tomography", "TomographySolution", "TomographyResiduals"]


@dataclass(frozen=True)
class Tomography(Problem):
    """Estimate a steady flow field from vehicle trajectories (motion tomography, Sec. 6.1).

    Give the data either as ``trajectories`` (measured) or as a ``scenario`` that
    simulates them (problem files do the latter); not both.

    Parameters
    ----------
    grid
        Cells ``D_j`` of the sensing domain.
    trajectories
        Measured passes; every point must lie in the (closed) domain - points
        outside are refused, not clipped.
    scenario
        A simulated campaign (:class:`~fishocp.applications.tomography.scenario.Scenario`); its
        flow is also the truth the estimate is scored against.
    truth
        True field for scoring measured data (optional; taken from ``scenario``).
    regularization
        Smoothing weight ``lambda`` >= 0 of ``||D f||^2``, s^2 (the data term is in
        m^2, flow differences in m/s).
    f_max
        Componentwise flow bound ``|f_x|, |f_y| <= f_max``, m/s (> 0; ``inf`` for none).
    fill_unvisited
        Estimate unvisited cells too, by the smoothing term alone (needs
        ``regularization > 0``); the solution marks them ``filled``.

    Examples
    --------
    >>> from fishocp.applications.tomography import TomographyGrid, UniformField, Scenario, Fan
    >>> grid = TomographyGrid((0.0, 4.0), (0.0, 4.0), 2, 2)
    >>> fans = (Fan((0.0, 0.5), (4.0, 0.5)), Fan((0.0, 3.5), (4.0, 3.5)),
    ...         Fan((0.5, 0.0), (0.5, 4.0)), Fan((3.5, 0.0), (3.5, 4.0)))
    >>> problem = Tomography(grid, scenario=Scenario(UniformField(0.1, 0.0), fans, speed=1.0))
    >>> sol = problem.solve("kaczmarz")
    >>> sol.status.value, sol.relative_error < 1e-6
    ('optimal', True)
    """

    kind: ClassVar[str] = "tomography"

    grid: TomographyGrid
    trajectories: tuple[Trajectory, ...] = ()
    scenario: Scenario | None = None
    truth: FlowSpec | None = None
    regularization: float = 0.0
    f_max: float = math.inf
    fill_unvisited: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.grid, TomographyGrid):
            raise ProblemError(f"`grid` must be a TomographyGrid (got {self.grid!r})")
        lam = require_real("regularization", self.regularization)
        if not (math.isfinite(lam) and lam >= 0):
            raise ProblemError(f"`regularization` (lambda) must be finite and >= 0 (got {self.regularization!r})")
        require_positive("f_max", self.f_max, allow_inf=True)
        if self.fill_unvisited and lam == 0:
            raise ProblemError("`fill_unvisited` = true needs `regularization` > 0: only the smoothing term "
                               f"reaches unvisited cells (got regularization = {self.regularization!r})")
        if self.truth is not None and not isinstance(self.truth, FlowSpec):
            object.__setattr__(self, "truth", FlowSpec.of(self.truth))
        trajectories = tuple(self.trajectories)
        if self.scenario is not None:
            if trajectories:
                raise ProblemError("give `trajectories` or `scenario`, not both")
            if self.truth is not None:
                raise ProblemError("`truth` comes from `scenario.flow` when a scenario is given; do not set both")
            trajectories = _simulate(self.scenario, self.grid)
        if not trajectories:
            raise ProblemError("`trajectories` must hold at least one trajectory (or give a `scenario`)")
        for i, tr in enumerate(trajectories):
            if not isinstance(tr, Trajectory):
                raise ProblemError(f"`trajectories[{i}]` must be a Trajectory (got {type(tr).__name__})")
            outside = ~self.grid.contains(tr.points)
            if outside.any():
                k = int(np.flatnonzero(outside)[0])
                raise ProblemError(
                    f"`trajectories[{i}].points[{k}]` = {tuple(tr.points[k])} lies outside the domain "
                    f"x in {self.grid.x_range}, y in {self.grid.y_range}; points outside are refused, not clipped")
        object.__setattr__(self, "trajectories", trajectories)
        empty = np.flatnonzero(np.asarray(self.lengths.sum(axis=1)).ravel() <= 0)
        if empty.size:
            raise ProblemError(f"`trajectories[{int(empty[0])}]` has zero length inside the grid: it carries no information")

    def replace(self, **changes: Any) -> Tomography:
        """A validated copy with some fields changed; a scenario's trajectories are regenerated (cached)."""
        import dataclasses

        if self.scenario is not None and "trajectories" not in changes:
            changes["trajectories"] = ()
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ data
    @property
    def true_field(self) -> FlowField | None:
        """The true field, if known (scenario flow or ``truth``)."""
        if self.scenario is not None:
            return self.scenario.flow.field
        return None if self.truth is None else self.truth.field

    @cached_property
    def lengths(self) -> sp.csr_matrix:
        """Traversal lengths ``L_(i,j)``, m, shape (K, P) (Eq. 6.8)."""
        return self.grid.length_matrix([t.points for t in self.trajectories])

    @cached_property
    def errors(self) -> np.ndarray:
        """Motion-integration errors ``d_i``, m, shape (K, 2) (Eq. 6.3)."""
        return np.vstack([integration_error(t) for t in self.trajectories])

    @cached_property
    def headings(self) -> np.ndarray:
        """Entry headings, rad, shape (K,)."""
        return np.array([t.heading for t in self.trajectories])

    @cached_property
    def speeds(self) -> np.ndarray:
        """Vehicle speeds ``s_h``, m/s, shape (K,)."""
        return np.array([t.speed for t in self.trajectories])

    @cached_property
    def visited(self) -> np.ndarray:
        """Whether any trajectory passes through each cell, shape (P,)."""
        return np.asarray(self.lengths.sum(axis=0)).ravel() > 0

    def memory_matrix(self, flow: np.ndarray) -> sp.csr_matrix:
        """``L(f)`` of Eq. 6.11 at per-cell flow ``flow`` (m/s, (P, 2)), s."""
        return self.grid.memory_matrix(self.lengths, self.headings, self.speeds, flow)

    @cached_property
    def true_cells(self) -> np.ndarray | None:
        """Cell means of the true field, m/s, (P, 2), or None."""
        f = self.true_field
        return None if f is None else f.cell_means(self.grid)

    # ------------------------------------------------------------------ problem API
    def report(self, solution: Any) -> dict[str, Any]:
        """Campaign facts for the CLI: vehicle, trajectories, heading deviation (fish)."""
        devs = [t.max_heading_deviation for t in self.trajectories]
        out: dict[str, Any] = {"n_trajectories": len(self.trajectories), "n_cells": self.grid.n_cells}
        if self.scenario is not None:
            out["vehicle"] = self.scenario.vehicle.value
            if self.scenario.vehicle.value == "fish":
                out["ahc"] = self.scenario.ahc
        if all(d is not None for d in devs):
            out["max_heading_deviation"] = max(devs)
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe description; with a scenario, the scenario (not the points it generates)."""
        import dataclasses

        out: dict[str, Any] = {"kind": self.kind, "grid": dataclasses.asdict(self.grid)}
        if self.scenario is not None:
            out["scenario"] = dataclasses.asdict(self.scenario)
        else:
            out["trajectories"] = [t.to_dict() for t in self.trajectories]
            if self.truth is not None:
                out["truth"] = {k: v for k, v in dataclasses.asdict(self.truth).items() if v is not None}
        out.update(regularization=self.regularization, f_max=self.f_max, fill_unvisited=self.fill_unvisited)
        return jsonable(out)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Tomography:
        """Inverse of :meth:`to_dict`."""
        body = dict(data)
        if body.get("f_max") == "inf":
            body["f_max"] = math.inf
        if isinstance(body.get("scenario"), dict):
            scen = dict(body["scenario"])
            scen["flow"] = {k: v for k, v in scen["flow"].items() if v is not None}
            body["scenario"] = scen
        return super().from_dict(body)


@functools.lru_cache(maxsize=16)
def _simulate(scenario: Scenario, grid: TomographyGrid) -> tuple[Trajectory, ...]:
    """Scenario trajectories, memoised: scenarios are frozen and seeded, so the same inputs give the same data."""
    return scenario.simulate(grid)


@dataclass(frozen=True, kw_only=True)
class TomographyResiduals:
    """Checks of an estimate that do not trust the solver.

    Attributes
    ----------
    data_residual
        ``||L(f) f - d||_F`` at the returned estimate, m (Eq. 6.12).
    relative_data_residual
        ``data_residual / ||d||_F``.
    bound_violation
        ``max(|f_x|, |f_y|) - f_max`` clipped at 0, m/s.
    """

    data_residual: float
    relative_data_residual: float
    bound_violation: float

    def to_dict(self) -> dict[str, float]:
        """JSON-safe dictionary."""
        return jsonable({"data_residual": self.data_residual, "relative_data_residual": self.relative_data_residual,
                         "bound_violation": self.bound_violation})


@dataclass(frozen=True, kw_only=True)
class TomographySolution(Solution):
    """A flow-field estimate.

    Attributes
    ----------
    flow
        Per-cell estimate, m/s, shape (P, 2); NaN in cells neither visited nor
        filled; None when the solve failed.
    visited
        Cells some trajectory passes through, shape (P,).
    filled
        Unvisited cells estimated by the smoothing term only, shape (P,).
    iterations
        Outer fixed-point iterations on ``L(f)`` (osqp) or Kaczmarz sweeps.
    """

    flow: np.ndarray | None = field(default=None, repr=False)
    visited: np.ndarray = field(default_factory=lambda: np.zeros(0, bool), repr=False)
    filled: np.ndarray = field(default_factory=lambda: np.zeros(0, bool), repr=False)
    iterations: int = 0

    @property
    def estimated(self) -> np.ndarray:
        """Cells with an estimate (visited or filled), shape (P,)."""
        return self.visited | self.filled

    @property
    def coverage(self) -> float:
        """Fraction of cells visited."""
        return float(self.visited.mean()) if self.visited.size else 0.0

    def _scored(self) -> tuple[np.ndarray, np.ndarray] | None:
        truth = self.problem.true_cells
        if truth is None or self.flow is None or not self.visited.any():
            return None
        return self.flow[self.visited], truth[self.visited]

    @property
    def rmse(self) -> float | None:
        """``sqrt(mean_j |f_j - f_j^true|^2)`` over visited cells, m/s (None without truth)."""
        s = self._scored()
        return None if s is None else float(np.sqrt(np.mean(np.sum((s[0] - s[1]) ** 2, axis=1))))

    @property
    def relative_error(self) -> float | None:
        """``||f - f^true||_F / ||f^true||_F`` over visited cells (None without truth)."""
        s = self._scored()
        if s is None:
            return None
        norm = float(np.linalg.norm(s[1]))
        return float(np.linalg.norm(s[0] - s[1]) / norm) if norm > 0 else float(np.linalg.norm(s[0]))

    def field(self) -> Any:
        """The estimate as a :class:`~fishocp.applications.tomography.fields.GriddedField` (masked cells as 0)."""
        from .fields import GriddedField

        if self.flow is None:
            raise NoSolution(f"no estimate: the solve ended with status {self.status.value}")
        return GriddedField.from_array(self.problem.grid, np.nan_to_num(self.flow))

    def residuals(self) -> TomographyResiduals:
        """``||L(f) f - d||`` and bound violation at the estimate (over estimated cells)."""
        prob = self.problem
        if self.flow is None:
            nan = math.nan
            return TomographyResiduals(data_residual=nan, relative_data_residual=nan, bound_violation=nan)
        f = np.where(self.estimated[:, None], np.nan_to_num(self.flow), 0.0)
        res = prob.memory_matrix(f) @ f - prob.errors
        norm_d = float(np.linalg.norm(prob.errors))
        viol = float(np.max(np.abs(f[self.estimated]), initial=0.0) - prob.f_max) if math.isfinite(prob.f_max) else 0.0
        return TomographyResiduals(data_residual=float(np.linalg.norm(res)),
                                   relative_data_residual=float(np.linalg.norm(res)) / norm_d if norm_d > 0 else 0.0,
                                   bound_violation=max(viol, 0.0))

    def plot(self, ax: Any = None) -> Any:
        """Quiver plot of true (red) vs estimated (blue) cell vectors and the trajectories; returns the axes."""
        from .plot import plot_tomography

        return plot_tomography(self, ax=ax)

    def unit_table(self) -> dict[str, str]:
        """Units of the report's keys (flows in m/s)."""
        return {**super().unit_table(), "rmse": "m/s", "relative_error": "-", "coverage": "-"}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary with ``rmse``, ``relative_error``, ``coverage``, ``iterations``."""
        out = super().to_dict()
        out.update(
            rmse=self.rmse, relative_error=self.relative_error, coverage=self.coverage, iterations=self.iterations,
            n_visited=int(self.visited.sum()), n_filled=int(self.filled.sum()),
            flow=None if self.flow is None else self.flow, visited=self.visited, filled=self.filled,
        )
        return jsonable(out)
