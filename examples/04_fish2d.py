"""Planar fish: forward speed (Fig. 3.5), turning vs bias (Fig. 2.10 / 3.6), DSC joint angles (Fig. 2.4)
=====================================================================================================

Writes examples/out/04_fish2d_speed.png, 04_fish2d_turning.png, 04_dsc_angles.png.
Model: Fish2DParams.seed_calibrated() (Table 3.1 fitted to Sec. 2.5's measurements).
"""
from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fishocp.models.dsc import design_dsc
from fishocp.models.fish2d import Fish2D, Fish2DParams
from fishocp.sim import Method, simulate

# sphinx-gallery (the docs) runs the script without ``__file__``, with ``sys.argv[0]`` set to it
HERE = Path(globals().get("__file__", sys.argv[0])).resolve().parent
OUT = HERE / "out"


def speed_figure(fish: Fish2D, path: Path) -> None:
    """Fig. 3.5: time response from rest at 2 and 3 Hz; steady speed 1.8-3 Hz (0.35 m/s at 3 Hz measured)."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for f_hz in (2.0, 3.0):
        sim = simulate(fish, np.zeros(6), np.tile([f_hz, 0.0], (300, 1)), 0.05, Method.RK4)
        ax1.plot(sim.t, sim.x[:, 1], label=f"{f_hz:g} Hz")
    ax1.set(xlabel="t [s]", ylabel="u [m/s]", title="forward speed from rest")
    ax1.legend()
    freqs = np.linspace(1.8, 3.0, 13)
    ax2.plot(freqs, [fish.steady_speed(f) for f in freqs], "o-", label="model")
    ax2.plot([3.0], [0.35], "r*", ms=12, label="Sec. 2.5: 0.35 m/s")
    ax2.set(xlabel="frequency [Hz]", ylabel="steady u [m/s]", title="steady speed")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def turning_figure(fish: Fish2D, path: Path) -> None:
    """Fig. 2.10 / 3.6: turning radius and rate against bias at 1.8, 2.1 and 2.4 Hz."""
    biases = np.linspace(0.1, 0.5, 9)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for f_hz in (1.8, 2.1, 2.4):
        turns = np.array([fish.steady_turn(f_hz, b) for b in biases])
        ax1.plot(biases, turns[:, 1], "o-", label=f"{f_hz:g} Hz")
        ax2.plot(biases, np.abs(turns[:, 0]), "o-", label=f"{f_hz:g} Hz")
    ax1.plot([0.5], [0.37], "r*", ms=12, label="Sec. 2.5")
    ax2.plot([0.5], [0.48], "r*", ms=12, label="Sec. 2.5")
    ax1.set(xlabel="bias [rad]", ylabel="radius [m]", title="turning radius")
    ax2.set(xlabel="bias [rad]", ylabel="|r| [rad/s]", title="turning rate (positive bias turns to port)")
    ax1.legend()
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def dsc_figure(path: Path) -> None:
    """Fig. 2.4: DSC joint angles, exact (Eq. 2.6) and sinusoidal (Eq. 2.7), for a 0.5 pi joint phase shift."""
    design = design_dsc(0.25, 0.5)
    th = np.linspace(0, 4 * np.pi, 400)
    exact, approx = design.dsc.angles(th), design.dsc.approximate_angles(th)
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, name in enumerate(("beta1", "beta2")):
        line, = ax.plot(th, exact[k], label=f"{name} Eq. 2.6")
        ax.plot(th, approx[k], "--", color=line.get_color(), label=f"{name} Eq. 2.7")
    ax.set(xlabel="crank angle [rad]", ylabel="angle [rad]",
           title=f"DSC, phi = {design.dsc.phi:.3f} rad, joint phase shift {design.phase_shift / np.pi:.3f} pi")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    OUT.mkdir(exist_ok=True)
    fish = Fish2D(Fish2DParams.seed_calibrated())
    speed_figure(fish, OUT / "04_fish2d_speed.png")
    turning_figure(fish, OUT / "04_fish2d_turning.png")
    dsc_figure(OUT / "04_dsc_angles.png")


if __name__ == "__main__":
    main()
