"""Motion tomography of a flow field from vehicle trajectories (Chapter 6, Fig. 6.3, 6.5, 6.7b, 6.9)
=================================================================================================

Writes into examples/out/:

* ``fig_6_3_particles_36cells.png`` - 24 particle passes through the radial field of Eq. 6.14 and
  the estimates of the bounded, regularised QP (OSQP) and of the Kaczmarz iteration (Eq. 6.13);
* ``fig_6_5_ahc.png`` - the robotic fish of Eq. 6.15 crossing the jet with and without active
  heading control (Eq. 6.18), and its heading deviation against the +-0.3 rad band of Fig. 6.7b;
* ``fig_6_9_pool_60_240cells.png`` - the pool campaign (24 fish passes from the corners) on
  60 and 240 cells.

Run: ``python examples/03_motion_tomography.py``
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = HERE / "out"


def fig_6_3(plt) -> Path:
    import fishocp.applications.tomography  # noqa: F401  (registers the "tomography" kind)
    from fishocp.io.problem_files import load

    problem = load(ROOT / "problems/tomography_particles_36cells.toml")
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.5), layout="constrained")
    for ax, (solver, options) in zip(axes, [("osqp", {}), ("kaczmarz", {"residual_tol": 0.03})]):
        sol = problem.solve(solver, **options).raise_for_status()
        sol.plot(ax=ax)
        print(f"Fig. 6.3 {solver:8s}: coverage {sol.coverage:.2f}, relative error {sol.relative_error:.3f}, "
              f"rmse {sol.rmse:.4f} m/s, {sol.iterations} iterations")
    fig.suptitle("Fig. 6.3: motion tomography with 24 particle trajectories, 36 cells")
    path = OUT / "fig_6_3_particles_36cells.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def fig_6_5(plt) -> Path:
    from fishocp.applications.tomography import FishVehicle, RadialField, TomographyGrid
    from fishocp.applications.tomography.vehicle import integration_error

    grid = TomographyGrid((0.0, 5.0), (0.0, 3.0), 10, 6)
    jet = RadialField(0.3, 1.0, (2.5, 1.5))
    starts = np.array([[0.0, 0.0]] * 3)
    headings = np.arctan2(1.5, 2.5) + np.array([-0.35, -0.1, 0.25])
    fig, (ax_xy, ax_psi) = plt.subplots(1, 2, figsize=(13, 4.8), layout="constrained")
    for ahc, style in ((False, "--"), (True, "-")):
        runs = FishVehicle(jet, speed=0.25, ahc=ahc, max_time=120.0).simulate(grid, starts, headings)
        for k, tr in enumerate(runs):
            color = f"C{k}"
            ax_xy.plot(tr.points[:, 0], tr.points[:, 1], style, color=color,
                       label=f"psi0 = {tr.heading:.2f} rad, {'AHC' if ahc else 'no AHC'}")
            ax_psi.plot(tr.times, tr.heading_history - tr.heading, style, color=color)
            d = np.linalg.norm(integration_error(tr))
            print(f"Fig. 6.5 {'AHC   ' if ahc else 'no AHC'} psi0 {tr.heading:.3f}: max |psi - psi0| "
                  f"{tr.max_heading_deviation:.3f} rad, |d| {d:.3f} m")
    for band in (0.3, -0.3):
        ax_psi.axhline(band, color="0.4", lw=0.8, ls=":")
    ax_xy.plot(*jet.center, "k*", ms=12)
    ax_xy.set(xlim=grid.x_range, ylim=grid.y_range, aspect="equal", xlabel="X [m]", ylabel="Y [m]",
              title="Fig. 6.5: fish crossing the jet (dashed: no AHC)")
    ax_xy.legend(fontsize=7)
    ax_psi.set(xlabel="t [s]", ylabel="psi - psi0 [rad]", title="heading deviation, band +-0.3 rad (Fig. 6.7b)")
    path = OUT / "fig_6_5_ahc.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def fig_6_9(plt) -> Path:
    import fishocp.applications.tomography  # noqa: F401
    from fishocp.io.problem_files import load

    fig, axes = plt.subplots(1, 2, figsize=(14, 4.8), layout="constrained")
    for ax, n in zip(axes, (60, 240)):
        problem = load(ROOT / f"problems/tomography_pool_{n}cells.toml")
        sol = problem.solve("osqp").raise_for_status()
        sol.plot(ax=ax)
        dev = problem.report(sol)["max_heading_deviation"]
        print(f"Fig. 6.9 {n:3d} cells: coverage {sol.coverage:.2f}, relative error {sol.relative_error:.3f}, "
              f"max heading deviation {dev:.3f} rad")
    fig.suptitle("Fig. 6.9: robotic-fish motion tomography in the pool, 60 and 240 cells")
    path = OUT / "fig_6_9_pool_60_240cells.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    OUT.mkdir(parents=True, exist_ok=True)
    return [fig_6_3(plt), fig_6_5(plt), fig_6_9(plt)]


if __name__ == "__main__":
    for p in main():
        print(f"wrote {p}")
