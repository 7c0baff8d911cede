"""The virtual triple integrator of Eq. 5.25: position, velocity, acceleration driven by jerk."""
from __future__ import annotations

import casadi as ca

from .base import Model

__all__ = ["TripleIntegrator"]


class TripleIntegrator(Model):
    """``p' = v, v' = a, a' = j`` (Eq. 5.25), the virtual model of the BCD's vertical motion."""

    state_names = ("position", "velocity", "acceleration")
    state_units = ("m", "m/s", "m/s^2")
    input_names = ("jerk",)
    input_units = ("m/s^3",)

    def _rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[1], x[2], u[0])

    def __repr__(self) -> str:
        return "TripleIntegrator()"
