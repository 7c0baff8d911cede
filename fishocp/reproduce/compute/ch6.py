"""Chapter 6 of the seed: motion tomography (Fig. 6.3, 6.7b, 6.9) from the project's tomography problem files."""
from __future__ import annotations

import numpy as np

from fishocp.reproduce.measured import Measured
from fishocp.reproduce.paths import problem_path

__all__ = ["fig_6_3", "fig_6_7", "fig_6_9"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _load(name: str):
    import fishocp.applications.tomography  # noqa: F401  (registers the "tomography" kind)
    from fishocp.io.problem_files import read_problem_file

    return read_problem_file(problem_path(name))


def fig_6_3(quick: bool) -> Measured:
    """24 particle passes through the radial field of Eq. 6.14 on 36 cells, estimated by the bounded QP (OSQP)."""
    spec = _load("tomography_particles_36cells.toml")
    sol = spec.problem.solve("osqp").raise_for_status()
    centre = [14, 15, 20, 21]
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 6), layout="constrained")
    sol.plot(ax=ax)
    return Measured({"centre_unvisited": not bool(np.asarray(sol.visited)[centre].any()), "coverage": sol.coverage,
                     "relative_error": sol.relative_error}, {"estimate": fig})


def fig_6_7(quick: bool) -> Measured:
    """The fish of Eq. 6.15 crossing a jet with and without active heading control (Eq. 6.18)."""
    from fishocp.applications.tomography import FishVehicle, RadialField, TomographyGrid

    grid = TomographyGrid((0.0, 5.0), (0.0, 3.0), 10, 6)
    jet = RadialField(0.3, 1.0, (2.5, 1.5))
    starts = np.array([[0.0, 0.0]] * 3)
    headings = np.arctan2(1.5, 2.5) + np.array([-0.35, -0.1, 0.25])
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    deviation = {}
    for ahc, style in ((False, "--"), (True, "-")):
        runs = FishVehicle(jet, speed=0.25, ahc=ahc, max_time=120.0).simulate(grid, starts, headings)
        deviation[ahc] = max(tr.max_heading_deviation for tr in runs)
        for k, tr in enumerate(runs):
            ax.plot(tr.times, tr.heading_history - tr.heading, style, color=f"C{k}")
    for band in (0.3, -0.3):
        ax.axhline(band, color="0.4", lw=0.8, ls=":")
    ax.set(xlabel="t [s]", ylabel="psi - psi0 [rad]", title="Fig. 6.7b: heading deviation (dashed: no AHC)")
    return Measured({"max_deviation_ahc": deviation[True], "max_deviation_no_ahc": deviation[False]}, {"heading": fig})


def fig_6_9(quick: bool) -> Measured:
    """The pool campaign (24 fish passes with AHC) on 60 and 240 cells."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
    values = {}
    for ax, n in zip(axes, (60, 240)):
        spec = _load(f"tomography_pool_{n}cells.toml")
        sol = spec.problem.solve(spec.solver, **spec.options).raise_for_status()
        sol.plot(ax=ax)
        values[f"coverage_{n}"] = sol.coverage
        values[f"relative_error_{n}"] = sol.relative_error
    values["centre_blank"] = values["coverage_60"] < 1.0 and values["coverage_240"] < 1.0
    return Measured(values, {"estimates": fig})
