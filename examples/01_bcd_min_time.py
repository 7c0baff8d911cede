"""Fig. 5.11 and 5.12 of the seed: minimum-time dives of the BCD, virtual plan vs nonlinear optimum
================================================================================================

For each move (5 -> 5.05 m, bang-bang; 5 -> 6 m, bang-off-bang) the figure
overlays jerk, acceleration, velocity (with the bound x2max, dashed red) and
depth of

* the closed-form plan of the virtual triple integrator (Eq. 5.25-5.37),
* the same plan solved numerically (IPOPT + switching-time refinement),
* the minimum-time trajectory of the nonlinear BCD (Eq. 5.16) with ``|u| <= K_s u_max``,
* the fastest virtual plan the nonlinear BCD can follow within that input bound.

A second figure shows the gas rate each one asks of the device (inverse
dynamics, Eq. 5.16) against ``K_s u_max``.  PNGs go to ``examples/out/``.

Run: ``python examples/01_bcd_min_time.py``
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import fishocp  # noqa: E402
from fishocp.plot.trajectory import plot_kinematics

OUT = Path(__file__).resolve().parent / "out"

MOVES = {
    "fig_5_11": ("Fig. 5.11: dive 5 m -> 5.05 m", 5.0, 5.05),
    "fig_5_12": ("Fig. 5.12: dive 5 m -> 6 m", 5.0, 6.0),
}


def solve_move(start: float, target: float) -> dict[str, fishocp.TrajectorySolution]:
    """The four solutions of one move, keyed by a legend label."""
    problem = fishocp.BCDMinTimeDepthChange(start, target)
    return {
        "virtual plan, closed form": problem.virtual().solve("analytic"),
        "virtual plan, IPOPT + refinement": problem.virtual().solve("ipopt").raise_for_status(),
        "nonlinear BCD optimum, IPOPT": problem.solve("ipopt", intervals=200).raise_for_status(),
        "safe virtual plan, closed form": problem.safe_virtual().solve("analytic"),
    }


def gas_rate_figure(problem: fishocp.BCDMinTimeDepthChange, solutions: dict, title: str):
    fig, ax = plt.subplots(figsize=(7, 3), layout="constrained")
    for label, sol in solutions.items():
        report = problem.check_feasibility(sol)
        ax.plot(report.t, report.gas_rate / problem.params.u_max, label=f"{label} (peak {report.peak_input_ratio:.2f})")
    for sign in (1, -1):
        ax.axhline(sign * problem.input_safety, color="red", linestyle="--", linewidth=1)
    ax.set(xlabel="time [s]", ylabel="gas rate u / u_max", title=title + ": input the device needs")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small")
    return fig


def main() -> None:
    OUT.mkdir(exist_ok=True)
    for key, (title, start, target) in MOVES.items():
        problem = fishocp.BCDMinTimeDepthChange(start, target)
        solutions = solve_move(start, target)
        ax = plot_kinematics(list(solutions.values()), list(solutions), velocity_bound=problem.velocity_bound, title=title)
        ax[0].figure.savefig(OUT / f"{key}_kinematics.png", dpi=120)
        plt.close(ax[0].figure)
        fig = gas_rate_figure(problem, solutions, title)
        fig.savefig(OUT / f"{key}_gas_rate.png", dpi=120)
        plt.close(fig)
        print(title)
        for label, sol in solutions.items():
            switches = ", ".join(f"{t:.3f}" for t in np.atleast_1d(sol.switch_times))
            print(f"  {label:34s} T = {sol.final_time:9.4f} s  {sol.structure:15s} switches [{switches}]")
    print(f"figures written to {OUT}")


if __name__ == "__main__":
    main()
