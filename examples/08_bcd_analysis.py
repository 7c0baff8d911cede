"""Fig. 5.9-5.10 and the tracking study of Sec. 5.2: BCD instability, velocity boundary, plan tracking
===================================================================================================

* Fig. 5.9c: phase portrait of Eq. 5.18 at 5 m, with the sign of Vdot for V = x1' x2 (Eq. 5.19);
* Fig. 5.10: dives started at x2max and x2max +- 5 mm/s under full gas generation;
* tracking the 5 -> 5.05 m plan on the nonlinear BCD (NMPC and PDA, 1 mm depth noise).

PNGs go to ``examples/out/``.  Run: ``python examples/08_bcd_analysis.py``
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import fishocp  # noqa: E402
from fishocp.applications.bcd.analysis import (
    instability_certificate,
    phase_portrait,
    plot_boundary_runs,
    plot_phase_portrait,
    velocity_boundary_runs,
)
from fishocp.models import BCD

OUT = Path(__file__).resolve().parent / "out"
ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    OUT.mkdir(exist_ok=True)
    bcd = BCD()
    cert = instability_certificate(bcd, 5.0)
    print(f"Eq. 5.18 at 5 m: eigenvalues {np.round(cert.eigenvalues.real, 4)}, "
          f"min Vdot/|x|^2 on the ball = {cert.min_vdot_ratio:.3f} -> unstable: {cert.unstable}")

    fig, ax = plt.subplots(1, 2, figsize=(10, 4.2), layout="constrained")
    plot_phase_portrait(bcd, 5.0, ax=ax[0])
    dz, v, dz_dot, v_dot = phase_portrait(bcd, 5.0, depth_span=0.3, velocity_span=0.3, samples=101)
    vdot = dz_dot * v + dz * v_dot
    mesh = ax[1].contourf(dz, v, vdot, levels=21, cmap="RdBu_r")
    fig.colorbar(mesh, ax=ax[1], label="dV/dt, V = x1' x2")
    ax[1].set(xlabel="x1' [m]", ylabel="x2 [m/s]", title="Eq. 5.19: dV/dt > 0 around the origin")
    fig.savefig(OUT / "fig_5_9_phase_portrait.png", dpi=120)
    plt.close(fig)

    runs = velocity_boundary_runs(bcd, 5.0)
    for run in runs:
        print(f"x2(0) = {run.initial_velocity:.4f} m/s: {'recovers' if run.recovers else 'sinks'} "
              f"(run ends at {run.t[-1]:.1f} s, depth {run.depth[-1]:.3f} m)")
    ax = plot_boundary_runs(runs)
    ax.figure.savefig(OUT / "fig_5_10_velocity_boundary.png", dpi=120)
    plt.close(ax.figure)

    tracking = fishocp.BCDTracking.from_file(ROOT / "problems" / "bcd_track_5m_to_5p05m.toml").simulate()
    for entry in tracking.results:
        print(f"tracking {entry['plan']:12s} {entry['controller']:5s} rmse {entry['tracking_rmse']:.4f} m, "
              f"peak |u|/u_max {entry['peak_input_ratio']:.2f}, peak |zdot|/x2max {entry['peak_velocity_ratio']:.2f}")
    ax = tracking.plot()
    ax[0].figure.savefig(OUT / "bcd_tracking_5m_to_5p05m.png", dpi=120)
    plt.close(ax[0].figure)
    print(f"figures written to {OUT}")


if __name__ == "__main__":
    main()
