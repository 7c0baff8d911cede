"""PD + acceleration-feedforward (PDA) tracking of a planned depth trajectory on the BCD.

The seed cites a PDA tracking law for the experiment of Fig. 5.13 without giving
it; this is the cascade a control engineer would write from Eq. 5.16:

1. desired acceleration ``a_cmd = a_ref + k_p (z_ref - z) + k_d (v_ref - v)``;
2. the gas volume that produces it, ``V3_cmd``, from the model's inverse dynamics
   (Eq. 5.16 is affine in ``V3``);
3. gas rate ``u = u_ref + k_g (V3_cmd - V3)``, saturated at the actuator limit.

``V3`` is the integral of the commanded rate, so the controller knows it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.models.bcd import BCD

__all__ = ["PDAGains", "PDATracker"]


@dataclass(frozen=True)
class PDAGains:
    """Gains of the PDA cascade.

    Attributes
    ----------
    natural_frequency
        Bandwidth of the depth loop, rad/s (``k_p = w^2``, ``k_d = 2 zeta w``).
    damping
        Damping ratio of the depth loop.
    gas_rate
        Bandwidth of the gas-volume loop ``k_g``, 1/s (faster than the depth loop).
    """

    natural_frequency: float = 0.3
    damping: float = 1.0
    gas_rate: float = 2.0

    def __post_init__(self) -> None:
        for name in ("natural_frequency", "damping", "gas_rate"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ProblemError(f"`{name}` must be finite and > 0 (got {value!r})")


class PDATracker:
    """PDA tracking law for the BCD (see module docstring)."""

    def __init__(self, model: BCD, gains: PDAGains, u_bound: float) -> None:
        self.model, self.gains, self.u_bound = model, gains, u_bound
        inverse = model.inverse_dynamics
        self._gas_for = lambda z, v, a: float(inverse(z, v, a, 0.0)[0])

    def step(self, z: float, v: float, gas: float, z_ref: float, v_ref: float, a_ref: float, u_ref: float) -> float:
        """Gas rate (m^3/s) for the measured depth/velocity, known gas volume and the plan's sample."""
        w, zeta = self.gains.natural_frequency, self.gains.damping
        a_cmd = a_ref + w**2 * (z_ref - z) + 2 * zeta * w * (v_ref - v)
        gas_cmd = self._gas_for(z, v, a_cmd)
        u = u_ref + self.gains.gas_rate * (gas_cmd - gas)
        return float(np.clip(u, -self.u_bound, self.u_bound))
