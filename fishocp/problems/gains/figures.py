"""Figures of gain solutions: pole maps (z- or s-plane) and closed-loop step responses."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from fishocp.core.errors import NoSolution
from fishocp.plot.poles import plot_pole_map, plot_step_response

if TYPE_CHECKING:
    from .solution import GainAnalysisSolution, GainSolution

__all__ = ["plot_solution", "plot_analysis", "step_horizon", "step_data"]


def step_horizon(poles: np.ndarray, dt: float) -> float:
    """A duration showing the step response settle: 6 time constants of the slowest stable pole, s.

    Unstable poles are left out (their growth is shown over the same span); at least 20 samples
    of a discrete loop, at most 1e5 s.
    """
    poles = np.asarray(poles, dtype=complex)
    if dt > 0:
        mags = np.abs(poles)
        rates = -np.log(mags[(mags < 1) & (mags > 0)]) / dt
    else:
        rates = -poles.real[poles.real < 0]
    slowest = float(rates.min()) if rates.size else 0.0
    horizon = 6.0 / slowest if slowest > 0 else (100 * dt if dt > 0 else 10.0)
    if dt > 0:
        horizon = max(horizon, 20 * dt)
    return float(min(horizon, 1e5))


def step_data(solution: GainSolution, horizon: float | None = None, sampled: bool = False
              ) -> tuple[np.ndarray, np.ndarray, list[str], str, float]:
    """Unit-step response of the closed loop on its first input: ``(t, outputs, output names, input, dt)``."""
    import control

    loop = solution.discretised.systems.closed_loop if sampled else solution.closed_loop(steady_state=True)
    dt = solution.discretised.dt if sampled else solution.model.dt
    if horizon is None:
        horizon = step_horizon(np.linalg.eigvals(np.asarray(loop.A)), dt)
    if dt > 0:
        t = np.arange(0.0, horizon + 0.5 * dt, dt)
    else:
        t = np.linspace(0.0, horizon, 600)
    response = control.step_response(loop, T=t, input=0)
    y = np.asarray(response.outputs).reshape(loop.noutputs, -1)
    return np.asarray(response.time), y, list(loop.output_labels), loop.input_labels[0], dt


def _poles(solution: GainSolution) -> dict[str, Any]:
    return {"requested": solution.requested_poles, "closed loop": solution.closed_loop_poles,
            "observer": solution.observer_poles}


def _title(solution: GainSolution) -> str:
    name = solution.name or "gains"
    if solution.continuous:
        return f"{name}: max Re s = {solution.spectral_abscissa:.4g} 1/s"
    return f"{name}: ρ = {solution.spectral_radius:.4f}"


def plot_solution(solution: GainSolution, ax: Any = None) -> Any:
    """Pole map only on ``ax``; else a figure with pole map(s) and step responses (array of axes)."""
    import matplotlib.pyplot as plt

    if solution.K is None:
        raise NoSolution(f"{solution.name or 'solution'}: no gains to draw ({solution.status.value}: {solution.message})")
    if ax is not None:
        return plot_pole_map(ax, _poles(solution), continuous=solution.continuous, title=_title(solution))
    t, y, names, step_input, dt = step_data(solution)
    disc = solution.discretised
    rows = max(len(names), 2)
    fig = plt.figure(figsize=(10.5, max(4.5, 1.9 * rows)), layout="constrained")
    grid = fig.add_gridspec(rows, 2)
    axes = []
    top = grid[: rows // 2, 0] if disc is not None else grid[:, 0]
    axes.append(plot_pole_map(fig.add_subplot(top), _poles(solution), continuous=solution.continuous,
                              title=_title(solution)))
    if disc is not None:
        sampled = {"exp(sT)": disc.mapped_poles, "sampled loop": disc.loop_poles}
        axes.append(plot_pole_map(fig.add_subplot(grid[rows // 2:, 0]), sampled, continuous=False,
                                  title=f"sampled at {disc.dt:g} s ({disc.method}): ρ = {disc.spectral_radius:.4f}"))
    response_axes = [fig.add_subplot(grid[i, 1]) for i in range(len(names))]
    for a in response_axes[1:]:
        a.sharex(response_axes[0])
    plot_step_response(response_axes, t, y, names, discrete=dt > 0, label="design", input_name=step_input)
    if disc is not None:
        ts, ys, _, _, dts = step_data(solution, horizon=float(t[-1]), sampled=True)
        plot_step_response(response_axes, ts, ys, names, discrete=True, label=f"sampled ({disc.method})")
        response_axes[0].legend(fontsize=7)
    return np.array(axes + response_axes, dtype=object)


def plot_analysis(solution: GainAnalysisSolution, ax: Any = None) -> Any:
    """One pole map per gain set (top row) and the step responses of all sets overlaid (bottom row)."""
    import matplotlib.pyplot as plt

    sets = [r for r in solution.results if r.K is not None]
    if not sets:
        raise NoSolution("no gain set has gains to draw")
    if ax is not None and len(sets) == 1:
        return sets[0].plot(ax=ax)
    data = [step_data(s) for s in sets]
    names = data[0][2]
    cols = max(len(sets), len(names))
    fig = plt.figure(figsize=(max(4.2 * cols, 8.0), 8.5), layout="constrained")
    grid = fig.add_gridspec(2, cols)
    pole_axes = [plot_pole_map(fig.add_subplot(grid[0, i]), _poles(s), continuous=s.continuous, title=_title(s))
                 for i, s in enumerate(sets)]
    span = max(float(d[0][-1]) for d in data if math.isfinite(d[0][-1]))
    response_axes = [fig.add_subplot(grid[1, j]) for j in range(len(names))]
    for s in sets:
        t, y, _, step_input, dt = step_data(s, horizon=span)
        plot_step_response(response_axes, t, y, names, discrete=dt > 0, label=s.name, input_name=step_input)
    response_axes[0].legend(fontsize=7)
    return np.array(pole_axes + response_axes, dtype=object)
