"""Figures of motion-tomography estimates (Fig. 6.3b, 6.8, 6.9): matplotlib, headless-safe."""
from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["plot_tomography", "plot_trajectories"]


def plot_trajectories(problem: Any, ax: Any = None, *, color: str = "0.25") -> Any:
    """The grid, the trajectories and their start points (Fig. 6.3a, 6.8); returns the axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 7 * _aspect(problem.grid)), layout="constrained")
    g = problem.grid
    for x in g.x_edges:
        ax.plot([x, x], g.y_range, color="0.85", lw=0.8, zorder=0)
    for y in g.y_edges:
        ax.plot(g.x_range, [y, y], color="0.85", lw=0.8, zorder=0)
    for i, t in enumerate(problem.trajectories):
        ax.plot(t.points[:, 0], t.points[:, 1], color=color, lw=0.9, label="trajectories" if i == 0 else None)
        ax.plot(*t.points[0], "o", color=color, ms=3)
    ax.set_xlim(*g.x_range)
    ax.set_ylim(*g.y_range)
    ax.set_aspect("equal")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    return ax


def plot_tomography(solution: Any, ax: Any = None) -> Any:
    """True (red) and estimated (blue) cell vectors from the cell centres, trajectories, unvisited cells shaded.

    Filled cells (smoothing) are drawn in light blue; returns the axes.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    problem = solution.problem
    g = problem.grid
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 7 * _aspect(g)), layout="constrained")
    plot_trajectories(problem, ax, color="0.55")
    for j in np.flatnonzero(~solution.visited):
        c = g.centers[j]
        ax.add_patch(Rectangle((c[0] - g.dx / 2, c[1] - g.dy / 2), g.dx, g.dy, color="0.92", zorder=0))
    vectors = [v for v in (problem.true_cells, solution.flow) if v is not None]
    peak = max((float(np.nanmax(np.hypot(v[:, 0], v[:, 1]))) for v in vectors), default=0.0)
    scale = peak / (0.9 * min(g.dx, g.dy)) if peak > 0 else 1.0
    kw = dict(angles="xy", scale_units="xy", scale=scale, width=0.004, zorder=3)
    c = g.centers
    if problem.true_cells is not None:
        t = problem.true_cells
        ax.quiver(c[:, 0], c[:, 1], t[:, 0], t[:, 1], color="tab:red", label="true (cell mean)", **kw)
    if solution.flow is not None:
        f = solution.flow
        vis = solution.visited
        ax.quiver(c[vis, 0], c[vis, 1], f[vis, 0], f[vis, 1], color="tab:blue", label="estimate", **kw)
        fil = solution.filled
        if fil.any():
            ax.quiver(c[fil, 0], c[fil, 1], f[fil, 0], f[fil, 1], color="lightskyblue", label="filled (smoothing)", **kw)
    err = solution.relative_error
    title = f"{solution.solver}: coverage {solution.coverage:.0%}"
    if err is not None:
        title += f", relative error {err:.3f}"
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    return ax


def _aspect(grid: Any) -> float:
    return min(1.2, max(0.4, (grid.y_range[1] - grid.y_range[0]) / (grid.x_range[1] - grid.x_range[0])))
