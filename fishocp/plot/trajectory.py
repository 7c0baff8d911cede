"""Figures of solutions (matplotlib, headless-safe: callers choose the backend)."""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["plot_trajectory", "plot_kinematics"]


def plot_trajectory(solution: Any, ax: Any = None) -> Any:
    """One panel per state and input of a trajectory solution; returns the axes array."""
    import matplotlib.pyplot as plt

    names = solution.state_names + solution.input_names
    if ax is None:
        _, ax = plt.subplots(len(names), 1, sharex=True, figsize=(7, 1.8 * len(names)), layout="constrained")
    t = np.linspace(0.0, solution.final_time, 1001)
    s = solution.sample(t)
    for axis, name in zip(np.atleast_1d(ax), names):
        axis.plot(t, s[name], label=solution.solver)
        axis.set_ylabel(name)
        axis.grid(True, alpha=0.3)
    np.atleast_1d(ax)[-1].set_xlabel("time [s]")
    return ax


def plot_kinematics(solutions: Sequence[Any], labels: Sequence[str] | None = None, *,
                    velocity_bound: float | None = None, title: str = "", depth: bool = True, ax: Any = None) -> Any:
    """Jerk, acceleration, velocity and position of several solutions of one move, overlaid.

    The layout of the seed's Fig. 5.11/5.12.  Jerk is differentiated from the
    sampled acceleration for models whose input is not the jerk.

    Parameters
    ----------
    solutions
        Trajectory solutions (analytic plans, numerical optima).
    labels
        Legend entries; default the solver names.
    velocity_bound
        Draws ``±velocity_bound`` as dashed red lines on the velocity panel.
    title
        Figure title.
    depth
        The position is a depth (positive down): label it so and draw it downward.
    ax
        Four axes to draw on; default a new figure.

    Returns
    -------
    numpy.ndarray
        The four axes.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(4, 1, sharex=True, figsize=(7, 8), layout="constrained")
        if title:
            fig.suptitle(title)
    labels = list(labels) if labels is not None else [s.solver for s in solutions]
    horizon = max(s.final_time for s in solutions)
    t = np.linspace(0.0, horizon, 2001)
    for sol, label in zip(solutions, labels):
        k = sol.kinematics(t)
        samples = sol.sample(t)
        jerk = samples.jerk if "jerk" in samples.names else np.gradient(k[:, 2], t)
        ax[0].plot(t, jerk, label=label)
        ax[1].plot(t, k[:, 2], label=label)
        ax[2].plot(t, k[:, 1], label=label)
        ax[3].plot(t, k[:, 0], label=label)
    if velocity_bound is not None and np.isfinite(velocity_bound):
        for sign in (1, -1):
            ax[2].axhline(sign * velocity_bound, color="red", linestyle="--", linewidth=1)
    for axis, name in zip(ax, ("jerk [m/s³]", "acceleration [m/s²]", "velocity [m/s]",
                               "depth [m]" if depth else "position [m]")):
        axis.set_ylabel(name)
        axis.grid(True, alpha=0.3)
    if depth:
        ax[3].invert_yaxis()
    ax[3].set_xlabel("time [s]")
    ax[0].legend(loc="best", fontsize="small")
    return ax
