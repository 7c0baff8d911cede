"""Identified steering model vs the simulator: step responses in bias (Fig. 3.8 style)
===================================================================================

Runs the seed's bank (Sec. 3.4: 20 models, 50 validations each), then drives the
planar-fish simulator and the chosen model (and the seed's Eq. 4.1) with bias steps
of -0.5 ... 0.5 rad.  Writes examples/out/05_steering_identification.png.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import control  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fishocp.applications.steering.identification import SteeringIdentification
from fishocp.models.steering import steering_model
from fishocp.sim import simulate_batch

OUT = Path(__file__).resolve().parent / "out"


def main() -> None:
    OUT.mkdir(exist_ok=True)
    problem = SteeringIdentification()
    solution = problem.solve().raise_for_status()
    fish, seed = problem.model, steering_model()
    biases = np.array([-0.5, -0.3, -0.1, 0.1, 0.3, 0.5])
    steps = int(10.0 / problem.step)
    x0 = np.zeros((biases.size, 6))
    x0[:, 1] = fish.steady_speed(problem.frequency)
    inputs = np.stack([np.full((biases.size, steps), problem.frequency), np.repeat(biases[:, None], steps, 1)], -1)
    sim = simulate_batch(fish, x0, inputs, problem.step)
    t_model = np.arange(0, 10.0 + 1e-9, problem.hold)
    fig, ax = plt.subplots(figsize=(8, 5))
    for k, b in enumerate(biases):
        line, = ax.plot(sim.t, sim.x[k, :, 4], label=f"simulator, bias {b:+.1f}")
        ident = control.forced_response(solution.system, T=t_model, U=np.full(t_model.size, b)).outputs
        ax.plot(t_model, np.ravel(ident), "--", color=line.get_color())
        ax.plot(t_model, np.ravel(control.forced_response(seed, T=t_model, U=np.full(t_model.size, b)).outputs),
                ":", color=line.get_color())
    ax.set(xlabel="t [s]", ylabel="heading [rad]",
           title="step responses: simulator (solid), identified (dashed), seed Eq. 4.1 (dotted)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(OUT / "05_steering_identification.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
