"""Buoyancy control device (BCD) of the 3-D robotic fish, Sec. 5.2.1 (Eq. 5.11-5.24).

Conventions
-----------
Depth ``z`` is positive downward (Z axis down, surface at z = 0), so a dive has
``zdot > 0``.  The state is ``x = [z, zdot, V3]`` with ``V3`` the gas-volume
increment referred to atmospheric pressure (m^3); the input is ``u = dV3/dt``
(m^3/s), positive when the electrolyser generates gas.  More gas means more
buoyancy, hence upward (negative) acceleration: ``c1 < 0`` in Eq. 5.15.

Seed readings
-------------
* ``V0`` (neutral gas volume) is derived by Eq. 5.14, ``m/rho - V1 = 4.975e-4
  m^3``; Table 5.2 prints the rounded ``5e-4``, available as
  ``BCDParams.seed(rounded_v0=True)``.  Eq. 5.15 is exact only when Eq. 5.14
  holds, so the derived value is the default.
* The table's ``û_max = 1e-6 m^3/s`` is a volume rate, i.e. the ``u_max`` of
  Eq. 5.24 (not a jerk): it is :attr:`BCDParams.u_max`.
* The surface volume ``V_in`` is the one that makes the device neutral at
  :attr:`BCDParams.z_eq` (Eq. 5.17).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_positive, require_real

from .base import Model

__all__ = ["BCDParams", "BCD"]


@dataclass(frozen=True)
class BCDParams:
    """Physical parameters of the BCD (SI units).

    Attributes
    ----------
    p_atm
        Atmospheric pressure, Pa.
    g
        Gravitational acceleration, m/s^2.
    mass
        Mass of the device, kg.
    rho
        Water density, kg/m^3.
    drag
        Generalised drag coefficient ``C'_D`` of Eq. 5.11, kg/m.
    v1
        Rigid (incompressible) displaced volume, m^3.
    v0
        Neutral gas volume (Eq. 5.14), m^3; ``None`` derives ``mass/rho - v1``.
    u_max
        Largest gas generation rate |u|, m^3/s (Table 5.2 "û_max").
    k_s
        Safety coefficient ``K_s`` of Eq. 5.27.
    z_eq
        Depth at which the device is neutral with ``V3 = 0`` (sets ``V_in`` by Eq. 5.17), m.
    """

    p_atm: float = 101325.0
    g: float = 9.8
    mass: float = 0.5
    rho: float = 997.0
    drag: float = 0.25
    v1: float = 4e-6
    v0: float | None = None
    u_max: float = 1e-6
    k_s: float = 0.3
    z_eq: float = 5.0

    def __post_init__(self) -> None:
        for name in ("p_atm", "g", "mass", "rho", "drag", "v1", "u_max", "k_s"):
            require_positive(name, getattr(self, name))
        if self.v0 is not None:
            require_positive("v0", self.v0)
        z = require_real("z_eq", self.z_eq)
        if not (math.isfinite(z) and z >= 0):
            raise ProblemError(f"`z_eq` must be a finite depth >= 0 (at or below the surface; got {self.z_eq!r})")
        if self.neutral_volume <= 0:
            raise ProblemError(
                f"`v1` = {self.v1!r} m^3 leaves no neutral gas volume: mass/rho - v1 = {self.neutral_volume:.3g} must be > 0 (Eq. 5.14)"
            )

    @classmethod
    def seed(cls, *, rounded_v0: bool = False) -> BCDParams:
        """Table 5.2 (Sec. 5.2.2).

        Parameters
        ----------
        rounded_v0
            Use the table's printed ``V0 = 5e-4 m^3`` instead of Eq. 5.14's
            ``m/rho - V1 = 4.975e-4 m^3`` (default).
        """
        return cls(v0=5e-4 if rounded_v0 else None)

    def replace(self, **changes: float) -> BCDParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @property
    def neutral_volume(self) -> float:
        """``V0``, the gas volume at which the device is neutrally buoyant, m^3 (Eq. 5.14)."""
        return self.v0 if self.v0 is not None else self.mass / self.rho - self.v1

    @property
    def surface_volume(self) -> float:
        """``V_in``: surface gas volume that is neutral at :attr:`z_eq`, m^3 (Eq. 5.17)."""
        return neutral_surface_volume(self, self.z_eq)


def neutral_surface_volume(params: BCDParams, depth: float) -> float:
    """Surface gas volume ``V_eq`` that is neutral at ``depth`` (Eq. 5.17), m^3."""
    v0 = params.neutral_volume
    return v0 + v0 * params.rho * params.g / params.p_atm * depth


class BCD(Model):
    """The nonlinear BCD, Eq. 5.16.

    Parameters
    ----------
    params
        Physical parameters; default :meth:`BCDParams.seed`.

    Examples
    --------
    >>> bcd = BCD()
    >>> round(bcd.max_descent_velocity(), 4)   # Sec. 5.2.2: 0.0208 m/s
    0.0208
    """

    state_names = ("depth", "velocity", "gas_volume")
    state_units = ("m", "m/s", "m^3")
    input_names = ("gas_rate",)
    input_units = ("m^3/s",)

    def __init__(self, params: BCDParams | None = None) -> None:
        self.params = params if params is not None else BCDParams.seed()

    def __repr__(self) -> str:
        return f"BCD({self.params!r})"

    @property
    def coefficients(self) -> tuple[float, float, float]:
        """``(c1, c2, c3)`` of Eq. 5.15 (units: m^4/s^2/m^3... such that Eq. 5.15 is in m/s^2)."""
        p = self.params
        v0 = p.neutral_volume
        c1 = -p.p_atm * p.rho * p.g / p.mass
        c2 = v0 * p.rho**2 * p.g**2 / p.mass
        c3 = p.rho * p.g * p.p_atm * (v0 - p.surface_volume) / p.mass
        return c1, c2, c3

    def _rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        p = self.params
        c1, c2, c3 = self.coefficients
        depth, vel, gas = x[0], x[1], x[2]
        accel = (c1 * gas + c2 * depth + c3) / (p.p_atm + p.rho * p.g * depth) - p.drag / p.mass * vel * ca.fabs(vel)
        return ca.vertcat(vel, accel, u[0])

    # --- derived symbolic maps (all from f) -------------------------------------------------

    @cached_property
    def inverse_dynamics(self) -> ca.Function:
        """``(depth, velocity, acceleration, jerk) -> (gas_volume, gas_rate)`` along a planned path.

        Eq. 5.16 is affine in ``V3``; solving ``f_2 = acceleration`` for it and
        differentiating along the path gives the input the plant would need.
        """
        z, v, a, j = (ca.SX.sym(n) for n in ("z", "v", "a", "j"))
        gas = ca.SX.sym("gas")
        f2 = self.f(ca.vertcat(z, v, gas), 0)[1]
        alpha = ca.jacobian(f2, gas)
        beta = ca.substitute(f2, gas, 0)
        gas_needed = (a - beta) / alpha
        rate = ca.jtimes(gas_needed, ca.vertcat(z, v, a), ca.vertcat(v, a, j))
        return ca.Function("inverse_dynamics", [z, v, a, j], [gas_needed, rate],
                           ["depth", "velocity", "acceleration", "jerk"], ["gas_volume", "gas_rate"])

    def inverse_dynamics_many(self, depth: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray,
                              jerk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:attr:`inverse_dynamics` on many samples at once: gas volume (m^3) and rate (m^3/s), shape (n,).

        One explicit ``map`` of the scalar Function (CasADi's implicit map on vector
        arguments is rebuilt at every call and costs about 20x more).
        """
        cols = [np.atleast_1d(np.asarray(a, float)).ravel() for a in (depth, velocity, acceleration, jerk)]
        mapped = self.inverse_dynamics.map(cols[0].size, "serial")
        gas, rate = mapped(*(c[None, :] for c in cols))
        return np.asarray(gas).ravel(), np.asarray(rate).ravel()

    # --- analysis ---------------------------------------------------------------------------

    def neutral_surface_volume(self, depth: float) -> float:
        """Surface gas volume ``V_eq`` that is neutral at ``depth`` (Eq. 5.17), m^3."""
        return neutral_surface_volume(self.params, require_real("depth", depth))

    def equilibrium(self, depth: float) -> tuple[np.ndarray, np.ndarray]:
        """Neutral rest at ``depth``: state ``[depth, 0, V_eq(depth) - V_in]`` and zero input."""
        depth = require_real("depth", depth)
        if depth < 0:
            raise ProblemError(f"`depth` must be >= 0 (at or below the surface; got {depth!r})")
        gas = self.neutral_surface_volume(depth) - self.params.surface_volume
        return np.array([depth, 0.0, gas]), np.zeros(1)

    def max_descent_velocity(self, u_max: float | None = None) -> float:
        """``x2max``: largest dive speed the input can still arrest, m/s (Eq. 5.24).

        The smallest positive root of ``(rho g V0 / P_atm) x - (C'_D / P_atm) x^3
        = u_max``.  The left side peaks at ``x* = sqrt(rho g V0 / (3 C'_D))``; the
        root is bracketed in ``(0, x*]`` and found by Brent's method.  When
        ``u_max`` exceeds that peak no speed is unsafe and ``inf`` is returned.

        Parameters
        ----------
        u_max
            Gas generation bound, m^3/s; default :attr:`BCDParams.u_max`.
        """
        from scipy.optimize import brentq

        p = self.params
        u = p.u_max if u_max is None else require_positive("u_max", u_max)
        lin = p.rho * p.g * p.neutral_volume / p.p_atm
        cub = p.drag / p.p_atm
        x_peak = math.sqrt(lin / (3 * cub))
        if lin * x_peak - cub * x_peak**3 <= u:
            return math.inf
        return brentq(lambda x: lin * x - cub * x**3 - u, 0.0, x_peak, xtol=1e-300, rtol=4 * np.finfo(float).eps)

    def jerk_bound(self, depth: float, u_max: float | None = None, safety: float = 1.0) -> float:
        """Jerk bound of the virtual triple integrator, ``safety * |c1| u_max / (P_atm + rho g depth)``, m/s^3.

        Eq. 5.26 linearised at rest (the leading term), scaled as Eq. 5.27.

        Parameters
        ----------
        depth
            Depth ``x1(t0)`` at which the bound is taken, m.
        u_max
            Gas generation bound, m^3/s; default :attr:`BCDParams.u_max`.
        safety
            The factor ``K_s`` of Eq. 5.27 (1 for the bare bound).
        """
        p = self.params
        depth = require_real("depth", depth)
        u = p.u_max if u_max is None else require_positive("u_max", u_max)
        c1 = self.coefficients[0]
        return safety * abs(c1) * u / (p.p_atm + p.rho * p.g * depth)
