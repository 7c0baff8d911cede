"""Figures of heading-control runs in the layout of Fig. 4.4-4.7: heading, bias with triggers, event."""
from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["plot_traces"]


def plot_traces(solution: Any, ax: Any = None) -> Any:
    """Heading (a), bias with received packets as circles (b) and the event of Eq. 4.19 (c).

    Parameters
    ----------
    solution
        A :class:`~fishocp.results.simulation.SimulationSolution` of a steering scenario.
    ax
        Three axes, or ``None`` for a new figure.

    Returns
    -------
    numpy.ndarray
        The three axes.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax = np.atleast_1d(ax)
    traces = solution.traces["runs"]
    sigma = solution.traces.get("sigma", {})
    for i, ((ctl, chan), tr) in enumerate(traces.items()):
        color = f"C{i}"
        label = f"{ctl} / {chan}"
        active = tr.subtask >= 0
        ax[0].plot(tr.t, tr.psi, color=color, label=label)
        ax[1].step(tr.t, tr.u, where="post", color=color)
        rec = tr.received > 0
        ax[1].plot(tr.t[rec], tr.u[rec], "o", mfc="none", color=color, ms=5)
        if ctl.startswith(("PETC", "MPC")):
            ax[2].plot(tr.t[active], tr.event[active, 0], color=color, label=f"{ctl}: ||z2 - x̄||")
            if ctl.startswith("PETC"):
                ax[2].plot(tr.t[active], tr.event[active, 1], "--", color=color, lw=0.8,
                           label=f"σ||x̄||, σ={sigma.get(ctl, 0):g}")
    first = next(iter(traces.values()))
    ax[0].step(first.t, np.where(first.subtask >= 0, first.psi_d, np.nan), "k--", where="post", label="ψd")
    bmax = solution.traces.get("bias_max", 0.5)
    for b in (-bmax, bmax):
        ax[1].axhline(b, color="grey", lw=0.6, ls=":")
    ax[0].set_ylabel("ψ (rad)")
    ax[1].set_ylabel("bias δ (rad)")
    ax[2].set_ylabel("event")
    ax[2].set_xlabel("t (s)")
    ax[0].legend(fontsize=7, loc="lower right")
    if ax[2].lines:
        ax[2].legend(fontsize=7, loc="upper right")
    ax[0].figure.tight_layout()
    return ax
