"""3-DOF rigid-body robotic fish in a non-uniform flow (Sec. 6.2, Eq. 6.15-6.18).

Conventions
-----------
Inertial frame X-Y (Z down); heading ``psi`` from X toward Y; body x forward,
body y to starboard (toward +Y when ``psi = 0``); yaw rate ``r = dpsi/dt``, so a
positive moment about Z turns X toward Y.  State
``x = [X, u, Y, v, psi, r]`` in the seed's row order of Eq. 6.15; input
``tau = [T_x, T_y, N_T]`` (N, N, N m), the actuation vector of Eq. 3.2.

Seed readings (where the text is ambiguous, the physically consistent reading)
--------------------------------------------------------------------------
* Eq. 6.15 is printed garbled (rows "u u", "v v", "I_y", "Tr"); it is read as
  the six rows ``Xdot, udot, Ydot, vdot, psidot = r, rdot``.
* Eq. 6.15 has no flow term in its translation rows, yet the flow must move the
  fish (Eq. 6.2).  ``u, v`` are read as velocities *relative to the water*, and the
  kinematic rows carry the flow at the centre of mass:
  ``Xdot = u cos psi - v sin psi + f_X(X, Y)``, ``Ydot = u sin psi + v cos psi +
  f_Y(X, Y)``.  With ``v = 0``, ``u = s_h`` and constant heading this is exactly
  the particle model Eq. 6.2.  Flow-acceleration (added-mass) terms are neglected,
  as in the seed's "simple" model.
* Eq. 6.16 writes the moment as ``<k f, l>``, "a cross product", i.e. ``f x l``.
  The moment of a force ``F`` applied at ``l`` about the centre of mass is
  ``l x F``; we use ``N_f = k [l1 x f(r + l1) + l2 x f(r + l2)]_z`` with
  ``l1 = -l2 = a (cos psi, sin psi)``.  A uniform flow gives ``N_f = 0``.
* The seed gives neither ``k`` nor the lever ``a``.  ``a = L/4``: the resultant
  of a load spread evenly over each body half acts at that half's centroid.  ``k``
  follows from the same two-point model in still water: a fish turning at rate
  ``r`` moves its head and tail sideways at ``a r`` through the water, which that
  model resists with ``2 k a^2 r``; equating it with the yaw drag ``N_|r| r`` of
  Eq. 3.7 (Table 3.1's ``c_r``) gives ``k = N_|r| / (2 a^2)``.  Then
  ``N_f ~ N_|r| [e x (e . grad) f]``: the fish, unsteered, turns at the rate the
  flow shear turns its body line, whatever ``a`` is.  (Taking ``k`` from the
  lateral drag ``rho (s_y/2) c_y V_c`` instead would make the flow moment 7.5 times
  larger than the yaw drag of Table 3.1 allows, and no bias angle could hold the
  heading - contradicting the experiment of Fig. 6.7.)
* Linearised damping (Eq. 3.7): ``X_|u| = rho s_x c_x u_bar``,
  ``Y_|v| = rho s_y c_y v_bar``, ``N_|r| = 2 c_r r_bar``, at ``u_bar = 0.25 m/s``
  (the swimming speed of Sec. 6.3), ``v_bar = V_c = 0.08 m/s`` (Table 3.1, the only
  lateral speed the seed states) and ``r_bar = 0.24 rad/s`` (the median of the
  turn-rate range 0..0.48 rad/s of Sec. 2.5).
* Steering: the AHC output ``u(t)`` of Eq. 6.18 is the tail bias angle ``delta``
  (rad), and ``N_T = -k_N delta``: the minus sign is the seed's "steering direction
  is opposite to the control direction" (and the negative gain of Eq. 3.30).
  ``k_N`` is calibrated so that the steady turn rate at ``delta = 0.5 rad`` is
  0.48 rad/s (Sec. 2.5): ``k_N = N_|r| 0.48 / 0.5``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_finite, require_positive

from .base import Model

__all__ = ["FlowFishParams", "AHCGains", "FlowFish", "wrap_angle"]


@dataclass(frozen=True)
class FlowFishParams:
    """Parameters of the 3-DOF fish of Eq. 6.15 (SI units); preset :meth:`seed`.

    Attributes
    ----------
    mass
        Mass ``m``, kg (Table 3.1; Sec. 6.3 "0.9 kilograms").
    inertia
        Yaw moment of inertia ``I``, kg m^2 (Table 3.1).
    length
        Body length, m (Sec. 6.3).
    rho
        Water density, kg/m^3 (Table 5.2).
    c_x, c_y, c_r
        Drag coefficients (Table 3.1); ``c_r`` in N m s^2.
    s_x, s_y
        Projected areas along body x and y, m^2 (Table 3.1).
    u_bar, v_bar, r_bar
        Linearisation points of Eq. 3.7: m/s, m/s, rad/s (module docstring).
    turn_rate_ref, bias_ref
        Steady turn rate (rad/s) reached at tail bias ``bias_ref`` (rad), Sec. 2.5;
        calibrates the steering gain ``k_N``.
    bias_max
        Largest tail bias ``|delta|``, rad (Sec. 2.5 tests bias up to 0.5 rad).
    """

    mass: float = 0.9
    inertia: float = 0.0047
    length: float = 0.3
    rho: float = 997.0
    c_x: float = 0.39
    c_y: float = 2.2
    c_r: float = 0.0055
    s_x: float = 0.0025
    s_y: float = 0.02
    u_bar: float = 0.25
    v_bar: float = 0.08
    r_bar: float = 0.24
    turn_rate_ref: float = 0.48
    bias_ref: float = 0.5
    bias_max: float = 0.5

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            require_positive(f.name, getattr(self, f.name))

    @classmethod
    def seed(cls) -> FlowFishParams:
        """Table 3.1 (m, I, drag), Sec. 6.3 (length 0.3 m, speed 0.25 m/s), Sec. 2.5 (steering)."""
        return cls()

    @property
    def x_u(self) -> float:
        """``X_|u| = rho s_x c_x u_bar``, N s/m (Eq. 3.7)."""
        return self.rho * self.s_x * self.c_x * self.u_bar

    @property
    def y_v(self) -> float:
        """``Y_|v| = rho s_y c_y v_bar``, N s/m (Eq. 3.7)."""
        return self.rho * self.s_y * self.c_y * self.v_bar

    @property
    def n_r(self) -> float:
        """``N_|r| = 2 c_r r_bar``, N m s (Eq. 3.7)."""
        return 2.0 * self.c_r * self.r_bar

    @property
    def arm(self) -> float:
        """Lever ``|l1| = |l2| = L/4`` of the head and tail flow forces, m (Eq. 6.16)."""
        return self.length / 4.0

    @property
    def flow_force_gain(self) -> float:
        """``k = N_|r| / (2 a^2)``: force per unit flow speed at head or tail, N s/m (Eq. 6.16; module docstring)."""
        return self.n_r / (2.0 * self.arm**2)

    @property
    def steer_gain(self) -> float:
        """``k_N``: thrust moment per rad of tail bias, N m/rad (``N_T = -k_N delta``)."""
        return self.n_r * self.turn_rate_ref / self.bias_ref

    def surge_thrust(self, speed: float) -> float:
        """Thrust ``T_x = X_|u| s_h`` that holds surge speed ``speed`` (m/s) in still water, N."""
        return self.x_u * require_positive("speed", speed)


@dataclass(frozen=True)
class AHCGains:
    """Active heading control, the discrete PI law of Eq. 6.18; preset :meth:`seed`.

    ``delta_k = kp e_k + ki sum_{i<=k} e_i`` with ``e = psi_entry - psi`` (wrapped to
    (-pi, pi]), held for ``sample_time``; ``|delta| <= bias_max`` of the fish.

    Attributes
    ----------
    kp
        Proportional gain, rad/rad (Sec. 6.3: -1.2).
    ki
        Integral gain per sample, rad/rad (Sec. 6.3: "-0,005", read -0.005).
    sample_time
        Control period, s: 0.5 s, the sample time of the identified steering model
        (Sec. 3.4) that the seed's heading controllers run at.
    """

    kp: float = -1.2
    ki: float = -0.005
    sample_time: float = 0.5

    def __post_init__(self) -> None:
        require_finite("kp", self.kp)
        require_finite("ki", self.ki)
        require_positive("sample_time", self.sample_time)

    @classmethod
    def seed(cls) -> AHCGains:
        """Sec. 6.3, Eq. 6.18: ``K_p = -1.2``, ``K_i = -0.005``."""
        return cls()


class FlowFish(Model):
    """The fish of Eq. 6.15 with the flow-induced moment of Eq. 6.16 in a steady flow.

    Parameters
    ----------
    flow
        Any object with ``symbolic(p) -> 2-vector`` (m/s) at position ``p`` (m),
        e.g. a :class:`fishocp.applications.tomography.fields.FlowField`; ``None`` is still water.
    params
        Physical parameters; default :meth:`FlowFishParams.seed`.

    Examples
    --------
    >>> fish = FlowFish()
    >>> x = [0.0, 0.25, 0.0, 0.0, 0.0, 0.0]
    >>> tau = [fish.params.surge_thrust(0.25), 0.0, 0.0]
    >>> [round(float(v), 12) + 0.0 for v in fish.rhs(x, tau)]   # steady straight swimming
    [0.25, 0.0, 0.0, 0.0, 0.0, 0.0]
    """

    state_names = ("X", "u", "Y", "v", "psi", "r")
    state_units = ("m", "m/s", "m", "m/s", "rad", "rad/s")
    input_names = ("T_x", "T_y", "N_T")
    input_units = ("N", "N", "N m")

    def __init__(self, flow: object | None = None, params: FlowFishParams | None = None) -> None:
        if flow is not None and not callable(getattr(flow, "symbolic", None)):
            raise ProblemError(f"`flow` must have a symbolic(p) method (got {flow!r})")
        self.flow = flow
        self.params = params if params is not None else FlowFishParams.seed()

    def __repr__(self) -> str:
        return f"FlowFish(flow={self.flow!r}, params={self.params!r})"

    def _flow(self, p: ca.SX) -> ca.SX:
        return ca.SX.zeros(2) if self.flow is None else self.flow.symbolic(p)

    def flow_moment(self, position: ca.SX, psi: ca.SX) -> ca.SX:
        """``N_f`` of Eq. 6.16, N m, at centre-of-mass ``position`` and heading ``psi``."""
        p = self.params
        lever = p.arm * ca.vertcat(ca.cos(psi), ca.sin(psi))
        moment = 0
        for l_vec in (lever, -lever):
            f = self._flow(position + l_vec)
            moment += l_vec[0] * f[1] - l_vec[1] * f[0]
        return p.flow_force_gain * moment

    def _rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        p = self.params
        big_x, su, big_y, sv, psi, r = (x[i] for i in range(6))
        t_x, t_y, n_t = u[0], u[1], u[2]
        pos = ca.vertcat(big_x, big_y)
        f = self._flow(pos)
        return ca.vertcat(
            su * ca.cos(psi) - sv * ca.sin(psi) + f[0],
            (t_x - p.x_u * su + p.mass * sv * r) / p.mass,
            su * ca.sin(psi) + sv * ca.cos(psi) + f[1],
            (t_y - p.y_v * sv - p.mass * su * r) / p.mass,
            r,
            (n_t + self.flow_moment(pos, psi) - p.n_r * r) / p.inertia,
        )

    def initial_state(self, position: tuple[float, float], heading: float, speed: float) -> np.ndarray:
        """Swimming steadily at ``speed`` (m/s, relative to the water) from ``position`` (m), ``heading`` (rad)."""
        return np.array([position[0], speed, position[1], 0.0, heading, 0.0], dtype=float)


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap to (-pi, pi], rad."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * math.pi)
