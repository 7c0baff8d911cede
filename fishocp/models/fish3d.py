"""Four-DOF 3-D robotic fish with a caudal fin and a buoyancy control device, Sec. 5.1.2 (Eq. 5.1-5.12).

State ``x = [X, Y, Z, psi, u, v, w, r, phase, gas]`` and inputs ``[frequency,
bias, gas_rate, release_rate]`` (Hz, rad, m^3/s, m^3/s).  ``phase`` is the tail
phase ``theta`` of ``alpha = bias + A sin(theta)`` (so the model is autonomous);
``gas`` is the stored gas referred to atmospheric pressure, ``V_in + V3`` of
Eq. 5.12 (m^3, 0 = empty chamber).

Sign conventions
----------------
* Inertial ``X-Y-Z`` with ``Z`` **down** (depth positive, surface ``Z = 0``);
  heading ``psi`` from ``X`` toward ``Y``; body ``x`` forward, ``y`` starboard,
  ``z`` down, so ``r > 0`` turns from ``X`` toward ``Y`` -- clockwise seen from
  above.  ``w = Zdot > 0`` is a dive.
* The tail kinematics of Eq. 5.4-5.7 are written in the **tail-ward frame** (the
  body frame turned by pi about ``z``, as in :mod:`fishocp.models.fish2d`):
  ``x1 = l0 + l1 cos(alpha) > 0`` behind the centre of mass, ``y1`` to port, and
  the relative flow ``U_m = u`` runs along ``+x1``.  Positive ``alpha`` (bias)
  puts the tail to port.  The body-frame force is minus the tail-ward one.
* **Positive bias turns to port: negative yaw rate** (the sign of Fish2D and of
  the seed's identified steering gain, Eq. 3.30).  The clockwise spiral of
  Sec. 5.1.4 therefore uses a negative bias.

Readings of the seed's equations
--------------------------------
* Eq. 5.5-5.7 (signs): with the fluid velocity relative to the fin ``W = (U_m -
  x1dot, -y1dot)``, the fin chord ``m = (cos a, sin a)`` and normal ``n = (-sin a,
  cos a)``, ``U^2 sin(gamma) cos(gamma) = (W.n)(W.m)`` and ``U sin(gamma) = W.n``.
  The fin-normal force ``f_l cos(gamma) + f_v`` of Eq. 5.7 is
  ``pi rho L C (W.n)(W.m) + 0.5 pi rho L C^2 d(W.n)/dt`` along ``n``: the lift
  pushes the fin the way the flow crosses it, the added-mass force opposes the
  fin's normal acceleration.  Eq. 5.7's resolution ``(sin a, cos a)`` is that
  force in the body frame with ``y`` to port; with ``y`` to starboard it is
  ``(sin a, -cos a)`` (literally, ``(sin a, cos a)`` is no normal of the fin).
  The printed ``gamma = a + arctan(y1dot / (x1dot - U_m))`` is not used: for a
  still fin held at ``a`` in the stream it gives ``gamma = a`` and a forward pull
  ``pi rho L C U_m^2 sin^2(a) cos(a)`` (a thrust from nothing); the consistent
  incidence is ``arctan(...) - a``, which makes that force a drag.  With it the
  quasi-steady lift of a purely pitching fin is a drag on average, and the
  thrust is the added-mass term, proportional to ``frequency^2``.
* The chordwise lift component ``f_l sin(gamma)`` is dropped, as in Eq. 5.7;
  ``U_m`` is held constant over a stroke in ``d/dt`` (quasi-steady, Eq. 5.5).
* Eq. 5.9 is read as the ``z`` component of ``r x f`` with the consistent force,
  ``N = (l0 cos a + l1) f_n`` (the printed pairing gives ``l0 cos a + l1 cos 2a``).
* Eq. 5.8 prints squared speeds; drag opposes motion: ``-1/2 rho C_D A u|u|``.
* Eq. 5.2 has no yaw damping, so a constant bias would spin the fish up without
  bound.  The lateral drag of Eq. 5.8 spread evenly over the body length ``l_b``
  (0.32 m, Sec. 5.1.1) gives the strip-theory moment ``-1/2 rho C_Dy A_y
  (l_b^3 / 32) r|r|``, used here (no new coefficient).
* Table 5.1 prints ``I`` in "kg/m^2": it is kg m^2.  Table 5.1's ``Q_in = Q_out =
  1e-7 m^3/s`` disagree with the measured rates of Sec. 5.2 (2e-8 m^3/s at 3 V to
  7e-8 at 5 V, release 3.5e-6 m^3/s); the measured ones bound the inputs.
* Vertical motion (Eq. 5.10-5.12) is the BCD model of :mod:`fishocp.models.bcd`
  with the fish's mass, ``V1`` and ``C'_D = 1/2 rho A_z C_Dz``: its Eq. 5.15 is
  Eq. 5.10 with Eq. 5.12 when ``V0 = m/rho - V1`` (Eq. 5.14).  The chamber holds
  at most ``V_chamber`` of gas at the local pressure: gas beyond that vents, and
  the valve cannot release from an empty chamber.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_finite, require_in, require_int, require_positive

from .base import Model, rk4_step
from .bcd import BCD, BCDParams, neutral_surface_volume

__all__ = ["Fish3DParams", "Fish3D"]

PHASE_SAMPLES = 64
"""Phase samples for stroke averages (trapezoidal rule on a periodic integrand)."""


@dataclass(frozen=True)
class Fish3DParams:
    """Parameters of the 3-D fish (SI units); :meth:`seed` is Table 5.1 with Sec. 5.1.1, 5.2.

    Attributes
    ----------
    l0, l1
        Centre of mass to tail joint, and joint to fin centre, m (Eq. 5.4).
    fin_span, fin_chord
        ``L`` and ``C`` of Eq. 5.6, m.
    v1
        Incompressible displaced volume ``V1``, m^3 (Eq. 5.10).
    v_chamber
        Gas chamber volume, m^3 (Sec. 5.1.1).
    a_x, a_y, a_z
        Projected body areas, m^2 (Eq. 5.8, 5.10).
    c_dx, c_dy, c_dz
        Body drag coefficients (Eq. 5.8, 5.10).
    inertia
        Yaw moment of inertia ``I``, kg m^2 (Eq. 5.2).
    mass
        Mass ``m``, kg.
    body_length
        Total length, m (Sec. 5.1.1), for the yaw drag moment (module docstring).
    amplitude
        Flapping amplitude ``A`` of ``alpha = bias + A sin(theta)``, rad (Sec. 5.1.1: 30 deg).
    rho, g, p_atm
        Water density kg/m^3, gravity m/s^2, atmospheric pressure Pa (Table 5.2).
    gas_rate_3v, gas_rate_5v
        Electrolyser generation rate at 3 V and 5 V, m^3/s at atmospheric pressure (Sec. 5.2).
    release_rate
        Valve release rate when open, m^3/s (Sec. 5.2).
    """

    l0: float = 0.05
    l1: float = 0.04
    fin_span: float = 0.09
    fin_chord: float = 0.05
    v1: float = 7.96e-4
    v_chamber: float = 9e-6
    a_x: float = 0.01
    a_y: float = 0.03
    a_z: float = 0.015
    c_dx: float = 0.4
    c_dy: float = 2.2
    c_dz: float = 0.2
    inertia: float = 0.025
    mass: float = 0.8
    body_length: float = 0.32
    amplitude: float = math.pi / 6
    rho: float = 997.0
    g: float = 9.8
    p_atm: float = 101325.0
    gas_rate_3v: float = 2e-8
    gas_rate_5v: float = 7e-8
    release_rate: float = 3.5e-6

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            require_positive(f.name, getattr(self, f.name))
        require_in("amplitude", self.amplitude, 0.0, math.pi / 2)
        if self.gas_rate_5v < self.gas_rate_3v:
            raise ProblemError(f"`gas_rate_5v` ({self.gas_rate_5v!r}) must be >= `gas_rate_3v` ({self.gas_rate_3v!r}):"
                               " the generation rate grows with voltage (Sec. 5.2)")
        v0 = self.mass / self.rho - self.v1
        if not 0 < v0 <= self.v_chamber:
            raise ProblemError(f"`v1` = {self.v1!r} m^3 gives the neutral gas volume mass/rho - v1 = {v0:.4g} m^3 (Eq. 5.14); it must be in "
                               f"(0, v_chamber = {self.v_chamber!r}]: the fish could never be neutrally buoyant")

    @classmethod
    def seed(cls) -> Fish3DParams:
        """Table 5.1, the 0.32 m length and 30 deg amplitude of Sec. 5.1.1, rates of Sec. 5.2, Table 5.2's
        ``rho, g, P_atm`` (the only ones the seed states)."""
        return cls()

    def replace(self, **changes: float) -> Fish3DParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def gas_rate_at(self, voltage: float) -> float:
        """Generation rate at ``voltage`` in [3, 5] V, linear between the measured ends (Sec. 5.2), m^3/s."""
        v = require_in("voltage", voltage, 3.0, 5.0, closed=(True, True))
        return self.gas_rate_3v + (self.gas_rate_5v - self.gas_rate_3v) * (v - 3.0) / 2.0

    @property
    def bcd_params(self) -> BCDParams:
        """The vertical dynamics as a BCD (Eq. 5.10 = Eq. 5.11 with ``C'_D = rho A_z C_Dz / 2``), neutral
        with ``V3 = 0`` at the surface (``V_in = V0``, Eq. 5.17 at ``z_eq = 0``)."""
        return BCDParams(p_atm=self.p_atm, g=self.g, mass=self.mass, rho=self.rho,
                         drag=0.5 * self.rho * self.a_z * self.c_dz, v1=self.v1, u_max=self.gas_rate_5v, z_eq=0.0)

    @property
    def fin_added_mass(self) -> float:
        """``0.5 pi rho L C^2`` of Eq. 5.6, kg."""
        return 0.5 * math.pi * self.rho * self.fin_span * self.fin_chord**2

    @property
    def yaw_drag(self) -> float:
        """Strip-theory yaw drag coefficient ``1/2 rho C_Dy A_y l_b^3 / 32``, N m s^2 (module docstring)."""
        return 0.5 * self.rho * self.c_dy * self.a_y * self.body_length**3 / 32.0


class Fish3D(Model):
    """The 4-DOF fish of Eq. 5.1-5.10 with the BCD gas dynamics (Eq. 5.12, 5.16).

    Parameters
    ----------
    params
        Physical parameters; default :meth:`Fish3DParams.seed`.

    Notes
    -----
    ``Xdot, Ydot, Zdot, psidot`` by Eq. 5.1; ``m(udot - v r) = f_x + D_x``,
    ``m(vdot + u r) = f_y + D_y``, ``I rdot = N + N_D`` (Eq. 5.2-5.3, 5.8-5.9);
    ``wdot`` is the BCD acceleration of Eq. 5.15 (= Eq. 5.10); ``phasedot = 2 pi
    frequency``; ``gasdot = gas_rate - release_rate`` within the chamber limits.
    See the module docstring for signs and readings.

    Examples
    --------
    >>> fish = Fish3D()
    >>> z = 0.5
    >>> x = fish.rest_state(z)
    >>> bool(abs(fish.rhs(x, [1.0, 0.0, 0.0, 0.0])[6]) < 1e-12)   # neutral: no vertical acceleration
    True
    >>> u, v, r = fish.steady_swimming(1.0, 0.5)   # positive bias: tail to port
    >>> r < 0                                       # turns to port
    True
    """

    state_names = ("X", "Y", "Z", "psi", "u", "v", "w", "r", "phase", "gas")
    state_units = ("m", "m", "m", "rad", "m/s", "m/s", "m/s", "rad/s", "rad", "m^3")
    input_names = ("frequency", "bias", "gas_rate", "release_rate")
    input_units = ("Hz", "rad", "m^3/s", "m^3/s")

    def __init__(self, params: Fish3DParams | None = None) -> None:
        if params is not None and not isinstance(params, Fish3DParams):
            raise ProblemError(f"`params` must be a Fish3DParams (got {type(params).__name__})")
        self.params = params if params is not None else Fish3DParams.seed()
        self.bcd = BCD(self.params.bcd_params)

    def __repr__(self) -> str:
        return f"Fish3D({self.params!r})"

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` of ``[frequency, bias, gas_rate, release_rate]`` (Hz, rad, m^3/s, m^3/s).

        The rates are Sec. 5.2's: generation up to 7e-8 m^3/s (5 V), release up
        to 3.5e-6 m^3/s (the open valve); neither can be negative.  The seed states
        no frequency limit for this fish (``inf``); ``|bias| < 90 deg`` keeps the fin behind the body.
        """
        p = self.params
        return (np.array([0.0, -math.pi / 2, 0.0, 0.0]),
                np.array([math.inf, math.pi / 2, p.gas_rate_5v, p.release_rate]))

    # --- tail (Eq. 5.4-5.7, 5.9) ----------------------------------------------------------

    @cached_property
    def fin_force(self) -> ca.Function:
        """``(phase, frequency, bias, U_m) -> [f_x, f_y, N]``: body-frame fin force (N) and moment (N m).

        Eq. 5.4-5.7 and 5.9 in the consistent reading of the module docstring;
        ``d/dt = omega d/dphase`` with ``U_m`` and bias constant over the stroke.
        """
        p = self.params
        theta, freq, bias, um = (ca.SX.sym(n) for n in ("phase", "frequency", "bias", "U_m"))
        omega = 2 * math.pi * freq
        alpha = bias + p.amplitude * ca.sin(theta)
        pos = ca.vertcat(p.l0 + p.l1 * ca.cos(alpha), p.l1 * ca.sin(alpha))  # Eq. 5.4, tail-ward frame
        vel = omega * ca.jacobian(pos, theta)
        chord = ca.vertcat(ca.cos(alpha), ca.sin(alpha))
        normal = ca.vertcat(-ca.sin(alpha), ca.cos(alpha))
        flow = ca.vertcat(um, 0) - vel  # fluid relative to the fin (Eq. 5.5)
        wn, wm = ca.dot(flow, normal), ca.dot(flow, chord)  # U sin(gamma), U cos(gamma)
        lift_n = math.pi * p.rho * p.fin_span * p.fin_chord * wn * wm  # f_l cos(gamma), Eq. 5.6
        added = p.fin_added_mass * omega * ca.jacobian(wn, theta)  # f_v, Eq. 5.6
        f_n = lift_n + added
        fx, fy = f_n * ca.sin(alpha), -f_n * ca.cos(alpha)  # Eq. 5.7, body frame (y starboard)
        moment = (p.l0 * ca.cos(alpha) + p.l1) * f_n  # Eq. 5.9
        return ca.Function("fin_force", [theta, freq, bias, um], [ca.vertcat(fx, fy, moment)],
                           ["phase", "frequency", "bias", "U_m"], ["force"])

    # --- dynamics ---------------------------------------------------------------------------

    def chamber_capacity(self, depth: ca.SX | float) -> ca.SX | float:
        """Most gas the chamber holds at ``depth``, referred to atmospheric pressure, m^3 (Eq. 5.12 inverted)."""
        return neutral_surface_volume(self.params.bcd_params.replace(v0=self.params.v_chamber), depth)

    def neutral_gas(self, depth: float) -> float:
        """Stored gas (at atmospheric pressure) that makes the fish neutral at ``depth``, m^3 (Eq. 5.14, 5.17)."""
        d = require_finite("depth", depth)
        if d < 0:
            raise ProblemError(f"`depth` must be >= 0 (Z is positive down from the surface; got {depth!r})")
        return neutral_surface_volume(self.params.bcd_params, d)

    def rest_state(self, depth: float, gas: float | None = None) -> np.ndarray:
        """At rest at ``depth`` (m) with ``gas`` (m^3 at atmospheric pressure; default :meth:`neutral_gas`)."""
        g = self.neutral_gas(depth)  # validates the depth
        g = g if gas is None else require_finite("gas", gas)
        if g < 0:
            raise ProblemError(f"`gas` must be >= 0 m^3 (a volume; got {gas!r})")
        return np.array([0.0, 0.0, depth, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, g])

    def _rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        p = self.params
        _, _, z, psi, su, sv, sw, r, theta, gas = (x[i] for i in range(10))
        freq, bias, q_in, q_out = u[0], u[1], u[2], u[3]
        fin = self.fin_force(theta, freq, bias, su)
        d_x = -0.5 * p.c_dx * p.rho * p.a_x * su * ca.fabs(su)  # Eq. 5.8
        d_y = -0.5 * p.c_dy * p.rho * p.a_y * sv * ca.fabs(sv)
        n_d = -p.yaw_drag * r * ca.fabs(r)
        cap = self.chamber_capacity(z)
        stored = ca.fmin(ca.fmax(gas, 0.0), cap)
        accel = self.bcd.f(ca.vertcat(z, sw, stored - p.bcd_params.surface_volume), 0.0)[1]  # Eq. 5.10-5.15
        net = q_in - q_out
        cap_rate = p.v_chamber * p.rho * p.g / p.p_atm * sw
        gas_rate = ca.if_else(gas >= cap, ca.fmin(net, cap_rate), ca.if_else(gas <= 0, ca.fmax(net, 0.0), net))
        return ca.vertcat(
            su * ca.cos(psi) - sv * ca.sin(psi),  # Eq. 5.1
            su * ca.sin(psi) + sv * ca.cos(psi),
            sw,
            r,
            (fin[0] + d_x) / p.mass + sv * r,  # Eq. 5.2-5.3
            (fin[1] + d_y) / p.mass - su * r,
            accel,
            (fin[2] + n_d) / p.inertia,
            2 * math.pi * freq,
            gas_rate,
        )

    # --- steady swimming (Fig. 5.4) ---------------------------------------------------------

    @cached_property
    def _stroke_average(self) -> ca.Function:
        """``(u, v, r, frequency, bias) -> mean (udot, vdot, rdot)`` over a stroke, from :attr:`f`."""
        z = ca.SX.sym("z", 3)
        freq, bias = ca.SX.sym("frequency"), ca.SX.sym("bias")
        theta = ca.SX.sym("phase")
        state = ca.vertcat(0, 0, 0, 0, z[0], z[1], 0, z[2], theta, 0)
        rates = self.f(state, ca.vertcat(freq, bias, 0, 0))[[4, 5, 7]]
        one = ca.Function("one", [theta, z, freq, bias], [rates])
        phases = np.linspace(0.0, 2 * math.pi, PHASE_SAMPLES, endpoint=False)
        mean = sum(one(float(th), z, freq, bias) for th in phases) / PHASE_SAMPLES
        return ca.Function("stroke_average", [z, freq, bias], [mean, ca.jacobian(mean, z)])

    def steady_swimming(self, frequency: float, bias: float = 0.0) -> tuple[float, float, float]:
        """Stroke-averaged steady ``(u, v, r)`` at ``frequency`` (Hz, > 0) and ``bias`` (rad) (Fig. 5.4).

        Newton's method (scipy ``root``, CasADi's exact Jacobian) on the stroke
        average of :attr:`f` at frozen ``u, v, r``; the speed is m/s, the turn
        rate rad/s (negative for positive bias, module docstring).  A fast
        estimate: it ignores the within-stroke oscillation of ``u, v, r``, and
        overestimates the turn rate of :meth:`swimming_average` by about 19 %
        (the straight speed by about 3 %).

        Raises
        ------
        ProblemError
            Non-positive frequency, or no steady forward motion is found.
        """
        from scipy.optimize import brentq, root

        freq = require_positive("frequency", frequency)
        b = require_in("bias", bias, -math.pi / 2, math.pi / 2, closed=(False, False))
        fun = self._stroke_average
        p = self.params
        thrust = float(fun([0.0, 0.0, 0.0], freq, b)[0][0]) * p.mass
        guess_u = math.sqrt(max(thrust, 1e-12) / (0.5 * p.rho * p.c_dx * p.a_x))
        if b == 0.0:  # symmetric stroke: v = r = 0; the |v|v, |r|r Jacobian is singular there
            u_hi = 2 * guess_u + 1.0
            if float(fun([u_hi, 0.0, 0.0], freq, b)[0][0]) >= 0 or thrust <= 0:
                raise ProblemError(f"no steady forward swimming at `frequency` = {frequency!r} Hz (thrust {thrust:.3g} N)")
            return brentq(lambda s: float(fun([s, 0.0, 0.0], freq, b)[0][0]), 0.0, u_hi, xtol=1e-15), 0.0, 0.0
        moment = float(fun([guess_u, 0.0, 0.0], freq, b)[0][2]) * p.inertia
        guess_r = math.copysign(math.sqrt(abs(moment) / p.yaw_drag), moment)
        sol = root(lambda z: np.asarray(fun(z, freq, b)[0]).ravel(), [guess_u, 0.0, guess_r],
                   jac=lambda z: np.asarray(fun(z, freq, b)[1]), method="hybr", options={"xtol": 1e-13})
        if not sol.success or sol.x[0] <= 0 or np.max(np.abs(sol.fun)) > 1e-9:
            raise ProblemError(f"no steady forward swimming at `frequency` = {frequency!r} Hz, `bias` = {bias!r} rad"
                               f" ({sol.message})")
        return float(sol.x[0]), float(sol.x[1]), float(sol.x[2])

    def swimming_average(self, frequency: float, bias: float = 0.0, settle_strokes: int = 30,
                         average_strokes: int = 10, steps_per_stroke: int = 100) -> tuple[float, float, float]:
        """Mean ``(u, v, r)`` of the simulated periodic swimming at ``frequency`` (Hz) and ``bias`` (rad).

        Unlike :meth:`steady_swimming` (forces averaged over a stroke at frozen
        ``u, v, r``) this keeps the within-stroke oscillation of ``u, v, r``,
        which raises the mean yaw drag: the turn rate comes out lower.  RK4 from
        rest (neutral at 1 m, tail phase 0), averaged over whole strokes after
        ``settle_strokes``; m/s, m/s, rad/s.
        """
        freq = require_positive("frequency", frequency)
        b = require_in("bias", bias, -math.pi / 2, math.pi / 2, closed=(False, False))
        for name, value in (("settle_strokes", settle_strokes), ("average_strokes", average_strokes),
                            ("steps_per_stroke", steps_per_stroke)):
            require_int(name, value, minimum=1)
        n_avg = average_strokes * steps_per_stroke
        n = settle_strokes * steps_per_stroke + n_avg
        x, u = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu)
        step = ca.Function("rk4_step", [x, u], [rk4_step(self.f, x, u, 1.0 / (freq * steps_per_stroke))])
        x0 = self.rest_state(1.0)
        states = np.vstack([x0, np.asarray(step.mapaccum(n)(x0, np.tile([freq, b, 0.0, 0.0], (n, 1)).T)).T])
        late = states[-n_avg - 1:-1]
        return float(late[:, 4].mean()), float(late[:, 5].mean()), float(late[:, 7].mean())
