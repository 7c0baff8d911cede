"""Chapters 2-3 of the seed: the DSC (Fig. 2.4), the measurements of Sec. 2.5 on the seed's simulator (Eq. 3.29),
turning against bias (Fig. 2.10b / 3.6b), the three-joint mode (Eq. 2.8, Fig. 2.8) and Eq. 3.31.

The planar fish is :meth:`Fish2DParams.seed_eq_3_29 <fishocp.models.Fish2DParams.seed_eq_3_29>` throughout
(Table 3.1 with the damping linearised as Eq. 3.7 says).
"""
from __future__ import annotations

import math

import numpy as np

from fishocp.reproduce.measured import Measured

__all__ = ["fig_2_4", "sec_2_5_speed", "sec_2_5_turn", "fig_2_10", "fig_2_8", "eq_3_29", "eq_3_31"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _seed_fish():
    from fishocp.models import Fish2D, Fish2DParams

    return Fish2D(Fish2DParams.seed_eq_3_29())


def fig_2_4(quick: bool) -> Measured:
    """Exact DSC joint angles (Eq. 2.6) against the sinusoids of Eq. 2.7 for a 0.5 pi joint phase shift."""
    from fishocp.models.dsc import distortion_table

    rows = distortion_table((0.1, 0.5) if quick else (0.1, 0.2, 0.3, 0.4, 0.5))  # the ratio needs the two ends
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4), layout="constrained")
    ax.plot([r["amplitude2"] for r in rows], [r["distortion_beta2"] for r in rows], "o-", label="beta2")
    ax.plot([r["amplitude2"] for r in rows], [r["distortion_beta1"] for r in rows], "s-", label="beta1")
    ax.set(xlabel="amplitude of beta2 [rad]", ylabel="largest |Eq. 2.6 - Eq. 2.7| [rad]", yscale="log",
           title="Fig. 2.4: DSC joint angles, exact vs sinusoidal")
    ax.legend()
    return Measured({"phase_shift": rows[0]["phase_shift"], "distortion_small": rows[0]["distortion_beta2"],
                     "distortion_ratio": rows[-1]["distortion_beta2"] / rows[0]["distortion_beta2"]},
                    {"distortion": fig})


def sec_2_5_speed(quick: bool) -> Measured:
    """Top speed at 3 Hz and the distance covered in 6 s from rest at 3 Hz (Sec. 2.5, Fig. 2.9)."""
    from fishocp.sim import Method, simulate

    fish = _seed_fish()
    dt = 0.05
    sim = simulate(fish, np.zeros(6), np.tile([3.0, 0.0], (int(round(6.0 / dt)), 1)), dt, Method.RK4)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4), layout="constrained")
    ax.plot(sim.t, sim.x[:, 0], label="X, seed_eq_3_29")
    ax.axhline(2.0, color="r", ls=":", label="Sec. 2.5: about 2 m in 6 s")
    ax.set(xlabel="t [s]", ylabel="distance [m]", title="3 Hz from rest")
    ax.legend()
    return Measured({"top_speed": fish.steady_speed(3.0), "distance_6s": float(sim.x[-1, 0])}, {"from_rest": fig})


def sec_2_5_turn(quick: bool) -> Measured:
    """Steady turn rate and radius at 0.5 rad bias, 2.4 Hz (Sec. 2.5)."""
    rate, radius = _seed_fish().steady_turn(2.4, 0.5)
    return Measured({"turn_rate": abs(rate), "turn_radius": radius})


def fig_2_10(quick: bool) -> Measured:
    """Steady 2.4-Hz turn rate against bias 0.05-0.5 rad: power-law exponent and R^2 of a line (Fig. 2.10b / 3.6b)."""
    from fishocp.models import Fish2D, Fish2DParams

    biases = np.linspace(0.05, 0.5, 10)
    seed, quadratic = _seed_fish(), Fish2D(Fish2DParams.seed_calibrated())
    rates = np.array([abs(seed.steady_turn(2.4, b)[0]) for b in biases])
    q_rates = np.array([abs(quadratic.steady_turn(2.4, b)[0]) for b in biases])
    slope = rates @ biases / (biases @ biases)
    r2 = 1 - np.sum((rates - slope * biases) ** 2) / np.sum((rates - rates.mean()) ** 2)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4), layout="constrained")
    ax.plot(biases, rates, "o-", label="seed_eq_3_29 (linear damping)")
    ax.plot(biases, q_rates, "s--", label="seed_calibrated (quadratic damping)")
    ax.set(xlabel="bias [rad]", ylabel="|turn rate| [rad/s]", title="Fig. 2.10b / 3.6b at 2.4 Hz")
    ax.legend()
    return Measured({"exponent": float(np.polyfit(np.log(biases), np.log(rates), 1)[0]), "r2": float(r2),
                     "exponent_quadratic": float(np.polyfit(np.log(biases), np.log(q_rates), 1)[0])},
                    {"turn_rate": fig})


def fig_2_8(quick: bool) -> Measured:
    """Three-joint flapping (Eq. 2.8): speed gain at 0.5-1 Hz with a 0.034-rad servo amplitude at its best phase."""
    from fishocp.models import Fish2D, Fish2DParams

    base = Fish2DParams.seed_eq_3_29()
    phases = np.linspace(-math.pi, math.pi, 13 if quick else 37)
    freqs = (0.5, 0.75, 1.0)
    gains = []
    for f in freqs:
        two = Fish2D(base).steady_speed(f)
        best = max(Fish2D(base.replace(servo_amplitude=0.034, servo_phase=float(ph))).steady_speed(f) for ph in phases)
        gains.append(best / two)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4), layout="constrained")
    ax.bar([f"{f:g} Hz" for f in freqs], gains)
    ax.axhline(1.5, color="r", ls=":", label="Fig. 2.8: about 50 % faster")
    ax.set(ylabel="three-joint / two-joint speed", title="Fig. 2.8: servo amplitude 0.034 rad")
    ax.legend()
    return Measured({"mean_gain": float(np.mean(gains)), "gain_spread": float(np.ptp(gains))}, {"speed_gain": fig},
                    (f"{len(phases)} servo phases searched per frequency",))


def eq_3_29(quick: bool) -> Measured:
    """The seed's simulator: its yaw pole at 0.5 s against Eq. 3.30's identified pair, and its mean thrust."""
    fish = _seed_fish()
    _, _, n_r = fish.damping_coefficients()
    eq_3_30 = np.roots([1.0, -2.832, 2.67, -0.8381])
    pair = float(abs(eq_3_30[np.argmax(np.abs(eq_3_30.imag))]))
    return Measured({"yaw_pole": math.exp(-0.5 * n_r / fish.params.m3), "eq_3_30_pair_modulus": pair,
                     "mean_force_1hz": float(fish.mean_force(1.0)[0])})


def eq_3_31(quick: bool) -> Measured:
    """Eq. 3.26-3.28 sampled with a zero-order hold at 0.5 s (``NomotoModel.eq_3_31()``)."""
    from fishocp.models.nomoto import NomotoModel, compare_with_eq_3_31

    out = compare_with_eq_3_31(NomotoModel.eq_3_31())
    num, den = out["numerator"], out["denominator"]
    return Measured({"num_1": num[0], "num_2": num[1], "num_3": num[2], "den_1": den[1], "den_2": den[2],
                     "den_3": den[3]})
