"""3-D robotic fish: swimming and turning (Fig. 5.4), spiral ascent (Fig. 5.5), vertical manoeuvres (Fig. 5.6)
===========================================================================================================

Writes examples/out/07_fish3d_swimming.png, 07_fish3d_spiral.png and 07_fish3d_vertical.png, and prints
the key numbers against the seed's (Sec. 5.1.4: 44 s to the surface with a 900 deg turn at 3 V, 1 Hz).
Model: Fish3D with Fish3DParams.seed() (Table 5.1); scenarios: problems/fish3d_spiral.toml, fish3d_vertical.toml.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

from fishocp.applications.fish3d.maneuver import Fish3DManeuver
from fishocp.io.problem_files import load
from fishocp.models.fish3d import Fish3D

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "out"
BIAS = math.radians(30.0)  # Fig. 5.4b: +-30 deg


def swimming_figure(fish: Fish3D, path: Path) -> None:
    """Fig. 5.4: (a) forward speed vs frequency at zero bias, (b) turn rate vs frequency at +-30 deg bias."""
    freqs = np.linspace(0.5, 3.0, 11)
    sim = np.array([fish.swimming_average(f) for f in freqs])
    avg = np.array([fish.steady_swimming(f) for f in freqs])
    turn = {s: np.array([fish.swimming_average(f, s * BIAS) for f in freqs]) for s in (1, -1)}
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.plot(freqs, sim[:, 0], "o-", label="simulated (stroke mean)")
    ax1.plot(freqs, avg[:, 0], "--", label="stroke-averaged forces")
    ax1.set(xlabel="flapping frequency [Hz]", ylabel="forward speed u [m/s]", title="Fig. 5.4a: zero bias")
    ax1.legend()
    for s, style in ((1, "o-"), (-1, "s-")):
        ax2.plot(freqs, np.degrees(turn[s][:, 2]), style, label=f"bias {s * 30:+d} deg")
    ax2.axhline(900.0 / 44.0, color="r", ls=":", label="Sec. 5.1.4 spiral mean (1 Hz)")
    ax2.set(xlabel="flapping frequency [Hz]", ylabel="turn rate r [deg/s]", title="Fig. 5.4b: +-30 deg bias")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"Fig. 5.4: u = {sim[2, 0]:.3f} m/s at {freqs[2]:g} Hz (stroke-averaged forces {avg[2, 0]:.3f});"
          f" r = {math.degrees(turn[-1][2, 2]):.1f} deg/s at -30 deg")


def spiral_figure(problem: Fish3DManeuver, path: Path) -> None:
    """Fig. 5.5: the spiral path in 3-D and depth/heading against time; the start depth that would give 44 s."""
    sol = problem.simulate()
    total = sol.results[0]
    x, t = sol.traces["x"], sol.traces["t"]
    fig = plt.figure(figsize=(11, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(x[:, 1], x[:, 0], -x[:, 2])
    ax.set(xlabel="Y [m]", ylabel="X [m]", zlabel="-Z [m] (up)", title="spiral ascent (Fig. 5.5)")
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(t, x[:, 2], label="depth Z [m]")
    ax2.invert_yaxis()
    ax3 = ax2.twinx()
    ax3.plot(t, np.degrees(x[:, 3]), "C1", label="heading [deg]")
    ax2.set(xlabel="t [s]", ylabel="depth [m]", title=f"surface at {total['time_to_surface']:.1f} s, "
            f"turn {total['turn_deg']:.0f} deg (seed: 44 s, 900 deg)")
    ax3.set_ylabel("heading psi [deg]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

    def rise_time(depth: float) -> float:
        return problem.replace(start_depth=depth, bottom_depth=depth).simulate().results[0]["time_to_surface"] - 44.0

    depth_44 = brentq(rise_time, 0.5, 5.0, xtol=1e-3)
    at_44 = problem.replace(start_depth=depth_44, bottom_depth=depth_44).simulate().results[0]
    print(f"spiral from {problem.start_depth:g} m: {total['time_to_surface']:.1f} s, {total['turn_deg']:.0f} deg;"
          f" 44 s needs a {depth_44:.2f} m start (turn then {at_44['turn_deg']:.0f} deg)")


def vertical_figure(problem: Fish3DManeuver, path: Path) -> None:
    """Fig. 5.6: open-loop depth changes with the electrolyser running and timed valve pulses."""
    sol = problem.simulate()
    axes = sol.plot()
    bottom = problem.bottom_depth
    for h in (0.15, 0.30):
        axes[0].axhline(bottom - h, color="r", ls=":", lw=0.8)
    axes[0].set_title(f"depth: {sol.results[0]['depth_reversals']} reversals (seed: six depth changes in 3 min)")
    axes[0].figure.savefig(path, dpi=110)
    plt.close(axes[0].figure)
    holds = [r for r in sol.results if r["name"].startswith("hold")]
    print("vertical: " + ", ".join(f"{r['name']} {bottom - r['max_depth']:.3f}-{bottom - r['min_depth']:.3f} m above bottom"
                                   for r in holds) + f", lift-off at {sol.results[0]['lift_off_time']:.1f} s")


def main() -> None:
    OUT.mkdir(exist_ok=True)
    swimming_figure(Fish3D(), OUT / "07_fish3d_swimming.png")
    spiral_figure(load(ROOT / "problems" / "fish3d_spiral.toml"), OUT / "07_fish3d_spiral.png")
    vertical_figure(load(ROOT / "problems" / "fish3d_vertical.toml"), OUT / "07_fish3d_vertical.png")


if __name__ == "__main__":
    main()
