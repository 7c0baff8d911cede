"""Chapter 5 of the seed: the buoyancy control device (Table 5.2, Fig. 5.9-5.13) and the 3-D fish (Fig. 5.4-5.6).

Each function takes ``quick`` (coarser grids, fewer searches; the compared values are
the same to their tolerance) and returns a :class:`~fishocp.reproduce.measured.Measured`.
"""
from __future__ import annotations

import math

import numpy as np

from fishocp.reproduce.measured import Measured
from fishocp.reproduce.paths import problem_path

__all__ = ["table_5_2", "fig_5_9", "fig_5_10", "fig_5_11", "fig_5_12", "fig_5_13", "fig_5_4", "fig_5_5", "fig_5_6"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def table_5_2(quick: bool) -> Measured:
    """``x2max`` (Eq. 5.24) and ``V0`` (Eq. 5.14) from Table 5.2, with the derived and the printed ``V0``."""
    from fishocp.models import BCD, BCDParams

    derived, rounded = BCDParams.seed(), BCDParams.seed(rounded_v0=True)
    return Measured({"x2max": BCD(derived).max_descent_velocity(), "x2max_rounded_v0": BCD(rounded).max_descent_velocity(),
                     "v0": derived.neutral_volume, "v0_rounded": rounded.neutral_volume})


def fig_5_9(quick: bool) -> Measured:
    """Instability of the neutral equilibrium at 5 m: eigenvalues of Eq. 5.18 and the sign of Vdot (Eq. 5.19)."""
    from fishocp.applications.bcd.analysis import instability_certificate, plot_phase_portrait
    from fishocp.models import BCD

    bcd = BCD()
    cert = instability_certificate(bcd, 5.0, radius=0.5, samples=61 if quick else 201)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.5), layout="constrained")
    plot_phase_portrait(bcd, 5.0, ax=ax)
    return Measured({"unstable": cert.unstable, "largest_eigenvalue": float(np.max(cert.eigenvalues.real)),
                     "min_vdot_ratio": cert.min_vdot_ratio}, {"phase_portrait": fig})


def fig_5_10(quick: bool) -> Measured:
    """Dives from ``x2max`` and ``x2max +- 5 mm/s`` under full gas generation (Sec. 5.2.2)."""
    from fishocp.applications.bcd.analysis import plot_boundary_runs, velocity_boundary_runs
    from fishocp.models import BCD

    bcd = BCD()
    runs = velocity_boundary_runs(bcd, 5.0, offsets=(-0.005, 0.005), duration=60.0 if quick else 120.0)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.5), layout="constrained")
    plot_boundary_runs(runs, ax=ax)
    return Measured({"below_recovers": runs[0].recovers, "above_recovers": runs[1].recovers}, {"boundary_runs": fig})


def _dive(name: str, quick: bool, title: str) -> Measured:
    """The nonlinear optimum, the closed-form virtual plan and what the plan asks of the device."""
    from fishocp.io.problem_files import read_problem_file
    from fishocp.plot.trajectory import plot_kinematics

    spec = read_problem_file(problem_path(f"{name}.toml"))
    problem = spec.problem
    plan = problem.virtual().solve().raise_for_status()
    report = problem.check_feasibility(plan)
    options = dict(spec.options)
    if quick:
        options["intervals"] = 60
    optimum = problem.solve(spec.solver, **options).raise_for_status()
    samples = plan.sample(np.linspace(0.0, plan.final_time, 4001))
    peak = float(np.max(np.abs(samples.states[:, 1])))
    axes = plot_kinematics([plan, optimum], ["virtual plan (closed form)", "nonlinear BCD optimum"],
                           velocity_bound=problem.velocity_bound, title=title)
    fig = np.ravel(axes)[0].figure
    return Measured({"plan_structure": plan.structure, "plan_time": plan.final_time,
                     "plan_peak_velocity": peak, "velocity_bound": problem.velocity_bound,
                     "plan_peak_input_ratio": report.peak_input_ratio, "optimum_time": optimum.final_time,
                     "optimum_structure": optimum.structure}, {"kinematics": fig},
                    (f"nonlinear optimum on {options.get('intervals')} intervals with switching-time refinement",))


def fig_5_11(quick: bool) -> Measured:
    """5 m -> 5.05 m (Fig. 5.11)."""
    return _dive("bcd_dive_5m_to_5p05m", quick, "Fig. 5.11: 5 m -> 5.05 m")


def fig_5_12(quick: bool) -> Measured:
    """5 m -> 6 m (Fig. 5.12)."""
    return _dive("bcd_dive_5m_to_6m", quick, "Fig. 5.12: 5 m -> 6 m")


def fig_5_13(quick: bool) -> Measured:
    """The experiment's rise 0.74 m -> 0.3 m with u_max = 1.2e-7 m^3/s (Fig. 5.13)."""
    return _dive("bcd_rise_0p74m_to_0p3m", quick, "Fig. 5.13: 0.74 m -> 0.3 m, u_max = 1.2e-7 m^3/s")


def fig_5_4(quick: bool) -> Measured:
    """Turn rate of the 3-D fish at 1 Hz and -30 deg bias (Fig. 5.4b), against the spiral's mean rate."""
    from fishocp.models.fish3d import Fish3D

    fish = Fish3D()
    freqs = np.linspace(0.5, 3.0, 6 if quick else 11)
    rates = np.array([math.degrees(fish.swimming_average(f, -math.radians(30.0))[2]) for f in freqs])
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4), layout="constrained")
    ax.plot(freqs, rates, "o-", label="simulated stroke mean, bias -30 deg")
    ax.axhline(900.0 / 44.0, color="r", ls=":", label="Sec. 5.1.4: 900 deg in 44 s")
    ax.set(xlabel="flapping frequency [Hz]", ylabel="turn rate [deg/s]", title="Fig. 5.4b")
    ax.legend()
    rate_1hz = math.degrees(fish.swimming_average(1.0, -math.radians(30.0))[2])
    return Measured({"turn_rate_1hz": rate_1hz}, {"turn_rate": fig})


def fig_5_5(quick: bool) -> Measured:
    """The spiral ascent of ``problems/fish3d_spiral.toml`` (Sec. 5.1.4, Fig. 5.5); full: the start depth for 44 s."""
    from fishocp.io.problem_files import load

    problem = load(problem_path("fish3d_spiral.toml"))
    sol = problem.simulate()
    total = sol.results[0]
    values = {"time_to_surface": total["time_to_surface"], "turn_deg": total["turn_deg"]}
    notes: tuple[str, ...] = ()
    if not quick:
        from scipy.optimize import brentq

        def rise(depth: float) -> float:
            return problem.replace(start_depth=depth, bottom_depth=depth).simulate().results[0]["time_to_surface"] - 44.0

        depth_44 = brentq(rise, 0.5, 5.0, xtol=1e-3)
        at_44 = problem.replace(start_depth=depth_44, bottom_depth=depth_44).simulate().results[0]
        notes = (f"44 s to the surface needs a {depth_44:.2f} m start; the turn is then {at_44['turn_deg']:.0f} deg",)
    axes = sol.plot()
    fig = np.ravel(axes)[0].figure
    return Measured(values, {"spiral": fig}, notes)


def fig_5_6(quick: bool) -> Measured:
    """Open-loop vertical manoeuvres of ``problems/fish3d_vertical.toml`` (Fig. 5.6)."""
    from fishocp.io.problem_files import load

    sol = load(problem_path("fish3d_vertical.toml")).simulate()
    axes = sol.plot()
    return Measured({"depth_reversals": sol.results[0]["depth_reversals"]}, {"vertical": np.ravel(axes)[0].figure})

