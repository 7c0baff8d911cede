"""The seed-identified discrete steering model of the robotic fish (Eq. 3.30 / Eq. 4.1).

Sign conventions
----------------
- Input ``u = δ``: the bias angle of the tail-flapping pattern, rad.
- Output ``y = ψ``: the heading (yaw) angle, rad, measured from the inertial X axis toward Y.
- Sample time 0.5 s (2 Hz): the rate at which the identification experiment of Sec. 3.4 sent
  the bias input and at which the controllers of Chapter 4 run.

The identified gain is negative at the first sample: ``C B = -0.0308`` (the leading numerator
coefficient of Eq. 3.30 is -0.03081), so a positive bias makes the heading *decrease* at first,
and a negative bias steers toward larger ψ.  This matches Sec. 4.1 / Fig. 4.1, where the OSFC
with ``K_d = -3.344 < 0`` answers a positive reference ψ_d = 1 rad with a bias that first turns
"fully to the left" (negative) while ψ rises.  The test suite checks this sign.

The state is the internal state of the realisation printed in Eq. 4.1 (a scaled controllable
companion form of Eq. 3.30); its components have no separate physical meaning.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import control

__all__ = [
    "STEERING_SAMPLE_TIME",
    "STEERING_A",
    "STEERING_B",
    "STEERING_C",
    "EQ_3_30_NUMERATOR",
    "EQ_3_30_DENOMINATOR",
    "steering_model",
]

STEERING_SAMPLE_TIME: float = 0.5
"""Sample time of the identified model, s (Sec. 3.4: bias sent every 0.5 s, 2 Hz)."""

STEERING_A: tuple[tuple[float, ...], ...] = (
    (2.832, -1.335, 0.8381),
    (2.0, 0.0, 0.0),
    (0.0, 0.5, 0.0),
)
"""State matrix A of Eq. 4.1 (dimensionless)."""

STEERING_B: tuple[tuple[float, ...], ...] = ((0.25,), (0.0,), (0.0,))
"""Input matrix B of Eq. 4.1 (state per rad of bias)."""

STEERING_C: tuple[tuple[float, ...], ...] = ((-0.1232, 0.05285, 0.0),)
"""Output matrix C of Eq. 4.1 (rad of heading per unit state)."""

EQ_3_30_NUMERATOR: tuple[float, ...] = (-0.03081, 0.02642, 0.0)
"""Numerator of ψ(z)/δ(z) as printed in Eq. 3.30 (descending powers of z)."""

EQ_3_30_DENOMINATOR: tuple[float, ...] = (1.0, -2.832, 2.67, -0.8381)
"""Denominator of ψ(z)/δ(z) as printed in Eq. 3.30 (descending powers of z)."""


def steering_model() -> control.StateSpace:
    """The identified steering model ``x(k+1) = A x(k) + B δ(k)``, ``ψ(k) = C x(k)`` (Eq. 4.1).

    Returns
    -------
    control.StateSpace
        Discrete-time, ``dt = 0.5`` s, one input ``delta`` (bias, rad), one output ``psi``
        (heading, rad), three states ``x1..x3``.

    Notes
    -----
    Provenance: Sec. 3.4 identified the transfer function Eq. 3.30 by MOESP from simulated
    data of the vectorised EBT model (Eq. 3.29); Sec. 4.1 prints the realisation (A, B, C)
    used here.  The transfer function of the printed (A, B, C) is

    .. math:: \\frac{-0.0308 z^2 + 0.026425 z}{z^3 - 2.832 z^2 + 2.67 z - 0.8381},

    which matches Eq. 3.30's denominator exactly and its numerator to the four digits printed
    for C (Eq. 3.30 prints -0.03081 and 0.02642: relative differences 3.2e-4 and 1.9e-4).
    The model is open-loop unstable: its poles are 1.0122 and 0.9099 ± 0.0090j.

    Examples
    --------
    >>> sys = steering_model()
    >>> sys.dt, sys.nstates
    (0.5, 3)
    """
    import control  # lazily: python-control is heavy to import

    return control.ss(
        np.array(STEERING_A), np.array(STEERING_B), np.array(STEERING_C), np.zeros((1, 1)),
        STEERING_SAMPLE_TIME,
        inputs=["delta"], outputs=["psi"], states=["x1", "x2", "x3"], name="steering_seed",
    )
