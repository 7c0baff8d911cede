"""Planar (3-DOF) robotic fish driven by the vectorised EBT thrust, Sec. 3.1-3.2 (Eq. 3.2-3.18, 3.29).

State ``xi = [X, u, Y, v, psi, r]`` (Eq. 3.29), inputs ``[frequency, bias]``
(flapping frequency of the DSC in Hz, servo bias angle ``delta`` in rad).

Sign conventions (and how the seed's equations are read)
--------------------------------------------------------
* Inertial ``X-Y`` with ``Z`` down; heading ``psi`` from ``X`` toward ``Y``; body
  ``x`` forward, body ``y`` to starboard, so ``r > 0`` turns from ``X`` toward ``Y``.
* The DSC frame of Eq. 3.11-3.18 points **tail-ward**: Eq. 3.12 puts the fin at
  ``x_d = l1 cos a1 + l2 cos a2 > 0`` behind the joint, and the relative flow of
  Eq. 3.13 runs along ``+x_d``.  A forward thrust is therefore a *negative*
  ``F_xd`` -- which is why the seed's simulated mean thrust is ``F_xd = -0.035 N``
  (Sec. 3.3).  Eq. 3.17/3.18 are read in the tail-ward frame (the body frame turned
  by pi about ``z``): the body-frame force is ``-(Eq. 3.17)`` and the moment of
  Eq. 3.18 is unchanged (a cross product is invariant under that turn).  Taken
  literally in the forward body frame, Eq. 3.17 would push the fish backwards.
* Positive bias turns the tail to port; its thrust then pushes the stern to
  starboard and the fish yaws to port: **positive bias -> negative yaw rate**, the
  sign of the seed's ``N_delta = k_F d0 F_xd < 0`` (Eq. 3.26) and of its identified
  gain (Eq. 3.30).  Exactly, ``N_T = k_F d0 F_xd sin(delta)``.
* Sway: Eq. 3.29 prints ``+ m2 u r`` in ``v'``; Eq. 3.8, Eq. 3.26 and the
  Coriolis matrices of Eq. 3.5 give ``- m2 u r``, the physically consistent sign
  used here (with ``+`` the Coriolis terms would inject energy).
* Yaw: Eq. 3.5 gives the Munk moment ``(X_udot - Y_vdot) u v`` (Eq. 3.8 prints
  ``v r``).  The seed drops it (Sec. 3.3, Eq. 3.25, 3.29); so does the default here,
  ``munk_moment=True`` includes it.  Eq. 3.29's ``Y_|r|`` is the ``N_|r|`` of Eq. 3.7.
* Damping: :attr:`Damping.QUADRATIC` uses ``1/2 rho s c |u| u`` (and ``c_r |r| r``)
  of Eq. 3.7; :attr:`Damping.LINEAR` uses the linearised coefficients of Eq. 3.7 at
  ``(u_bar, v_bar, r_bar)`` (the tangent at the median of each range), as the seed's
  simulator (Eq. 3.29) does; :meth:`Fish2DParams.seed_eq_3_29` is that simulator.
* ``eq_3_29_printed_signs`` reproduces Eq. 3.29 exactly as printed: ``+ k_F F_xd sin(delta)``
  and ``+ m2 u r`` in sway.  That is the physical model written for ``-v`` except in the
  kinematics, so the sideslip enters the positions mirrored and a turn feeds energy
  into the surge (it runs away when ``Y_|v| < m1 m2 r^2 / X_|u|``); only the heading read
  from positions sees the difference.  It is the only reading that reproduces the sign of
  the first Markov parameter of Eq. 3.30; it is a reproduction switch, not a model to control.
* Three-joint flapping (Eq. 2.8, Fig. 2.8): the servo oscillates,
  ``delta(t) = bias + B1 sin(omega t + phi_s)``, rotating the DSC about the servo joint;
  the fin point is ``R(B1 sin(omega t + phi_s)) [l0 + x_d, y_d]`` and its tangent angle
  ``a2 + B1 sin(...)`` in Eq. 3.13-3.16.  ``servo_amplitude = 0`` is the two-joint mode.

The lateral mean force ``F_yd`` vanishes identically: the half-period shift maps
``a_i -> -a_i`` and flips ``F_yd``.
"""
from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_bool, require_finite, require_in, require_nonnegative, require_positive

from .base import Model

__all__ = ["Damping", "Fish2DParams", "Fish2D", "ENVELOPE_FREQUENCY", "ENVELOPE_BIAS", "SEED_EQ_3_29_U_BAR",
           "SEED_EQ_3_29_AMPLITUDE", "SEED_EQ_3_29_R_BAR"]

ENVELOPE_FREQUENCY = 3.0
"""Top flapping frequency of the tested range, Hz (Sec. 2.5: 1.8-3 Hz)."""
ENVELOPE_BIAS = 0.5
"""Largest tested bias, rad (Sec. 2.5: -0.5 ... 0.5 rad)."""
PHASE_SAMPLES = 64
"""Phase samples for cycle averages (trapezoidal rule on a periodic integrand: spectral accuracy)."""


class Damping(enum.StrEnum):
    """Which form of the hydrodynamic damping of Eq. 3.7 the model uses."""

    QUADRATIC = "quadratic"
    """``1/2 rho_w s_x c_x |u| u``, ``1/2 rho_w s_y c_y |v| v``, ``c_r |r| r``."""
    LINEAR = "linear"
    """``X_|u| u``, ``Y_|v| v``, ``N_|r| r`` with the coefficients of Eq. 3.7 at ``(u_bar, v_bar, r_bar)``."""


@dataclass(frozen=True)
class Fish2DParams:
    """Parameters of the planar fish (SI units); :meth:`seed` is Table 3.1.

    Attributes
    ----------
    mass
        Rigid-body mass ``m``, kg.
    inertia
        Yaw moment of inertia ``I_z``, kg m^2.
    k11, k22, k55
        Added-mass coefficients (Eq. 3.4, Fig. 3.2), dimensionless, >= 0.
    d0
        Distance from the centre of mass to the servo joint, m (Eq. 3.18).
    l0, l1, l2
        Servo-to-DSC, first and second DSC segment lengths, m (Eq. 3.12, 3.18).
    fin_span, fin_depth
        ``L`` of Eq. 3.16 and ``d`` of ``m_i = pi rho d^2 / 4`` (Eq. 3.9), m.
    c_x, c_y, c_r, s_x, s_y
        Drag coefficients and projected areas (m^2) of Eq. 3.7; ``c_r`` in N m s^2.
    v_c
        Constant flow added at the quarter-chord point ``V_c``, m/s (Eq. 3.13).
    k_f
        Force coefficient ``k_F`` (Eq. 3.17).
    amplitude1, amplitude2
        Joint amplitudes ``A1, A2`` of Eq. 3.11, rad, in (0, 0.5] (Sec. 2.2).
    phase2
        Phase of the second joint (Eq. 3.11: 0.5 pi), rad.
    rho
        Water density, kg/m^3.
    damping
        Quadratic or linearised damping.
    munk_moment
        Include the added-mass yaw moment ``(X_udot - Y_vdot) u v`` of Eq. 3.5.
    u_bar, v_bar, r_bar
        Linearisation point of Eq. 3.7 (m/s, m/s, rad/s); ``None`` derives the
        median of each range over the tested envelope (:meth:`Fish2D.operating_point`).
    eq_3_29_printed_signs
        Use the signs Eq. 3.29 prints in sway (see the module docstring); default the
        physically consistent ones of Eq. 3.5/3.8.
    servo_amplitude
        ``B1`` of Eq. 2.8, rad, in ``[0, amplitude1]`` (Eq. 2.8: ``B1 < arcsin(r2/r1)``, the
        first joint's amplitude): the servo's flapping in three-joint mode; 0 is two-joint.
    servo_phase
        ``phi_s`` of the servo flapping relative to the first joint, rad.
    """

    mass: float = 0.9
    inertia: float = 0.0047
    k11: float = 0.095
    k22: float = 0.83
    k55: float = 0.55
    d0: float = 0.04
    l0: float = 0.042
    l1: float = 0.058
    l2: float = 0.022
    fin_span: float = 0.04
    fin_depth: float = 0.08
    c_x: float = 0.39
    c_y: float = 2.2
    c_r: float = 0.0055
    s_x: float = 0.0025
    s_y: float = 0.02
    v_c: float = 0.08
    k_f: float = 0.2
    amplitude1: float = 0.5
    amplitude2: float = 0.5
    phase2: float = 0.5 * math.pi
    rho: float = 997.0
    damping: Damping = Damping.QUADRATIC
    munk_moment: bool = False
    u_bar: float | None = None
    v_bar: float | None = None
    r_bar: float | None = None
    eq_3_29_printed_signs: bool = False
    servo_amplitude: float = 0.0
    servo_phase: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mass", "inertia", "d0", "l0", "l1", "l2", "fin_span", "fin_depth", "c_x", "c_y", "c_r",
                     "s_x", "s_y", "k_f", "rho"):
            require_positive(name, getattr(self, name))
        for name in ("k11", "k22", "k55", "v_c"):
            require_nonnegative(name, getattr(self, name))
        require_in("amplitude1", self.amplitude1, 0.0, 0.5)
        require_in("amplitude2", self.amplitude2, 0.0, 0.5)
        require_finite("phase2", self.phase2)
        if not isinstance(self.damping, Damping):
            raise ProblemError(f"`damping` must be one of {[d.value for d in Damping]} (got {self.damping!r})")
        for name in ("u_bar", "v_bar", "r_bar"):
            if getattr(self, name) is not None:
                require_positive(name, getattr(self, name))
        require_bool("eq_3_29_printed_signs", self.eq_3_29_printed_signs)
        require_in("servo_amplitude", self.servo_amplitude, 0.0, self.amplitude1, closed=(True, True))
        require_finite("servo_phase", self.servo_phase)

    @classmethod
    def seed(cls) -> Fish2DParams:
        """Table 3.1 (Sec. 3.4), with what the table leaves out.

        Table 3.1 gives no joint amplitudes: ``A1 = A2 = 0.5 rad`` is the bound of
        Sec. 2.2 (the largest amplitude the DSC is built for).  The water density
        ``997 kg/m^3`` is the seed's only stated one (Table 5.2).  With these the
        fish is faster than measured (0.49 m/s at 3 Hz); :meth:`seed_calibrated` is fitted.
        """
        return cls()

    @classmethod
    def seed_calibrated(cls) -> Fish2DParams:
        """Table 3.1 with ``k_F, A1, A2, c_x, c_y, c_r`` fitted to the measurements of Sec. 2.5.

        Computed once by :class:`fishocp.applications.steering.calibration.FishCalibration`
        with its defaults (top speed 0.35 m/s at 3 Hz; turn rate 0.48 rad/s and
        radius 0.37 m at 0.5 rad bias, 2.4 Hz): :data:`CALIBRATED`.
        ``tests/test_fish2d_calibration.py`` re-runs the fit and checks these digits.
        """
        return cls(**CALIBRATED)

    @classmethod
    def seed_eq_3_29(cls, *, printed_signs: bool = False) -> Fish2DParams:
        """The seed's simulator Eq. 3.29: Table 3.1 with the damping linearised as Eq. 3.7 says.

        * ``damping = linear``: the tangent of each damping term at the median of its range
          (the text after Eq. 3.7).
        * ``u_bar = 0.175 m/s``: the median of the forward-speed range ``[0, 0.35]`` m/s
          (the top speed, Sec. 2.5); ``X_|u| = rho s_x c_x u_bar = 0.170 N s/m``.
        * ``A1 = A2 = 0.349139 rad``: Table 3.1 gives no joint amplitudes; fitted so that the
          steady speed at 3 Hz is the measured 0.35 m/s (Sec. 2.5).
        * ``r_bar = 0.125037 rad/s``: the steady-turn radius without sideslip,
          ``N_|r| cos(delta) / (X_|u| d0 sin(delta))``, equals the measured 0.37 m at 0.5 rad
          (Sec. 2.5).  Its yaw pole ``exp(-0.5 N_|r| / m3) = 0.90992`` is, independently, the
          modulus of the identified pair of Eq. 3.30 (0.9099 +- 0.009j).
        * ``v_bar = 0.3 m/s``: no stated number fixes it.  The heading-control results of
          Ch. 4 change less than their run-to-run spread for ``v_bar`` in 0.1-1 m/s; with the
          printed signs ``v_bar = 0.068 m/s`` best fits the Markov parameters of Eq. 3.30.

        With these the 2.4-Hz steady turn at 0.5 rad is 0.531 rad/s (measured 0.48; the
        seed's 20-s test protocol gives 0.463) and the turn rate grows almost linearly with
        the bias (Fig. 2.10b, 3.6b); 6 s from rest at 3 Hz covers 0.79 m, not the "about
        2 m" of Sec. 2.5, which no reading of Eq. 3.29 reaches.
        """
        return cls(amplitude1=SEED_EQ_3_29_AMPLITUDE, amplitude2=SEED_EQ_3_29_AMPLITUDE, damping=Damping.LINEAR,
                   u_bar=SEED_EQ_3_29_U_BAR, v_bar=0.068 if printed_signs else 0.3, r_bar=SEED_EQ_3_29_R_BAR,
                   eq_3_29_printed_signs=printed_signs)

    def replace(self, **changes: object) -> Fish2DParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


    m1 = property(lambda self: self.mass * (1.0 + self.k22), doc="``m - Y_vdot = (1 + k22) m``, kg (Eq. 3.4, 3.26).")
    m2 = property(lambda self: self.mass * (1.0 + self.k11), doc="``m - X_udot = (1 + k11) m``, kg.")
    m3 = property(lambda self: self.inertia * (1.0 + self.k55), doc="``I_z - N_rdot = (1 + k55) I_z``, kg m^2.")

    tail_length = property(lambda self: self.l0 + self.l1 + self.l2, doc="``l = l0 + l1 + l2``, m (Eq. 3.23).")
    fin_added_mass = property(lambda self: math.pi * self.rho * self.fin_depth**2 / 4.0,
                              doc="``m_i = pi rho d^2 / 4``, kg/m (Eq. 3.9).")


SEED_EQ_3_29_U_BAR = 0.175
"""Median of the forward-speed range [0, 0.35] m/s (Sec. 2.5, Eq. 3.7), m/s."""
SEED_EQ_3_29_AMPLITUDE = 0.34913895322519767
"""``A1 = A2``, rad, with steady speed 0.35 m/s at 3 Hz under linear damping at ``u_bar`` (brentq, xtol 1e-15)."""
SEED_EQ_3_29_R_BAR = 0.1250374283082362
"""``r_bar`` with ``2 c_r r_bar = 0.37 m * d0 * tan(0.5 rad) * X_|u|`` (the 0.37-m radius at 0.5 rad), rad/s."""


CALIBRATED: dict[str, float] = {
    "k_f": 0.22554286732655426, "amplitude1": 0.5, "amplitude2": 0.5,
    "c_x": 0.8760261792148931, "c_y": 3.8657606467255197, "c_r": 0.007139960215003705,
}
"""``FishCalibration().solve()`` (fishocp 0.1.0, scipy least_squares, prior weight 1e-3), computed once.

Reproduces 0.35 m/s at 3 Hz and 0.48 rad/s, 0.37 m at 0.5 rad / 2.4 Hz to 4e-6
(relative); the amplitudes stay at the 0.5 rad bound.  See
:mod:`fishocp.applications.steering.calibration` for why the drag coefficients are fitted."""


class Fish2D(Model):
    """The 3-DOF fish of Eq. 3.2-3.8 and 3.29 driven by the vectorised EBT thrust (Eq. 3.11-3.18).

    Parameters
    ----------
    params
        Physical parameters; default :meth:`Fish2DParams.seed`.

    Notes
    -----
    The thrust is the cycle average of the reactive force of Eq. 3.16 (the
    ``F_xd_bar`` of Eq. 3.22), computed from :attr:`ebt_force`.  Every term of
    Eq. 3.16 is a quadratic form in ``(omega, V_c)``, so the average is exactly
    ``c2 omega^2 + c1 omega + c0`` (:attr:`thrust_coefficients`), which the
    dynamics use.  See the module docstring for the sign conventions.
    """

    state_names = ("X", "u", "Y", "v", "psi", "r")
    state_units = ("m", "m/s", "m", "m/s", "rad", "rad/s")
    input_names = ("frequency", "bias")
    input_units = ("Hz", "rad")

    def __init__(self, params: Fish2DParams | None = None) -> None:
        if params is not None and not isinstance(params, Fish2DParams):
            raise ProblemError(f"`params` must be a Fish2DParams (got {type(params).__name__})")
        self.params = params if params is not None else Fish2DParams.seed()

    def __repr__(self) -> str:
        return f"Fish2D({self.params!r})"
    # --- thrust (Eq. 3.11-3.16) ----------------------------------------------------------

    @cached_property
    def ebt_force(self) -> ca.Function:
        """``(phase, frequency) -> [F_xd, F_yd]``: instantaneous reactive force of Eq. 3.16, N.

        ``phase = omega t`` (rad) and ``frequency`` in Hz; tail-ward DSC frame.
        Time derivatives are CasADi's exact ones (``d/dt = omega d/dphase``).
        """
        p = self.params
        theta, freq = ca.SX.sym("phase"), ca.SX.sym("frequency")
        omega = 2 * math.pi * freq
        a1 = p.amplitude1 * ca.sin(theta)  # Eq. 3.11
        a2 = p.amplitude2 * ca.sin(theta + p.phase2)
        xd, yd = p.l1 * ca.cos(a1) + p.l2 * ca.cos(a2), p.l1 * ca.sin(a1) + p.l2 * ca.sin(a2)  # Eq. 3.12
        if p.servo_amplitude > 0:  # three-joint mode: the servo rotates the DSC about its joint (Eq. 2.8)
            servo = p.servo_amplitude * ca.sin(theta + p.servo_phase)
            xd = xd + p.l0
            pos = ca.vertcat(ca.cos(servo) * xd - ca.sin(servo) * yd, ca.sin(servo) * xd + ca.cos(servo) * yd)
            fin_angle = a2 + servo
        else:
            pos, fin_angle = ca.vertcat(xd, yd), a2
        vel = omega * ca.jacobian(pos, theta)
        m_hat = ca.vertcat(ca.cos(fin_angle), ca.sin(fin_angle))  # Eq. 3.15
        n_hat = ca.vertcat(-ca.sin(fin_angle), ca.cos(fin_angle))
        rel = vel - ca.vertcat(p.v_c, 0)  # Eq. 3.13
        vn, vm = ca.dot(rel, n_hat), ca.dot(rel, m_hat)  # Eq. 3.14
        vn_dot = omega * ca.jacobian(vn, theta)
        mi = p.fin_added_mass
        force = -0.5 * mi * vn**2 * m_hat + mi * vn * vm * n_hat - mi * p.fin_span * vn_dot * n_hat  # Eq. 3.16
        return ca.Function("ebt_force", [theta, freq], [force], ["phase", "frequency"], ["F"])

    def mean_force(self, frequency: float) -> np.ndarray:
        """Cycle-averaged ``[F_xd_bar, F_yd_bar]`` of Eq. 3.16 at ``frequency`` Hz, N (tail-ward frame).

        Negative ``F_xd_bar`` is forward thrust (the seed's ``-0.035 N``, Sec. 3.3).
        """
        frequency = require_finite("frequency", frequency)
        if frequency < 0:
            raise ProblemError(f"`frequency` must be >= 0 Hz (got {frequency!r})")
        phases = np.linspace(0.0, 2 * math.pi, PHASE_SAMPLES, endpoint=False)
        forces = np.asarray(self.ebt_force.map(PHASE_SAMPLES)(phases[None, :], frequency))
        return forces.mean(axis=1)

    @cached_property
    def thrust_coefficients(self) -> tuple[float, float, float]:
        """``(c2, c1, c0)`` with ``F_xd_bar = c2 omega^2 + c1 omega + c0`` (omega in rad/s), N.

        Exact, from three evaluations of :meth:`mean_force` (Eq. 3.16 is quadratic in ``omega``).
        """
        omegas = np.array([0.0, 10.0, 20.0])
        values = [self.mean_force(w / (2 * math.pi))[0] for w in omegas]
        c2, c1, c0 = np.linalg.solve(np.vander(omegas, 3), values)
        return float(c2), float(c1), float(c0)

    def thrust(self, frequency: ca.SX | float) -> ca.SX | float:
        """``F_xd_bar(frequency)`` from :attr:`thrust_coefficients` (symbolic or numeric), N."""
        c2, c1, c0 = self.thrust_coefficients
        omega = 2 * math.pi * frequency
        return c2 * omega**2 + c1 * omega + c0

    # --- dynamics (Eq. 3.8, 3.17, 3.18, 3.29) ---------------------------------------------

    def damping_coefficients(self) -> tuple[float, float, float]:
        """``(X_|u|, Y_|v|, N_|r|)`` of Eq. 3.7 at :meth:`operating_point`, N s/m, N s/m, N m s."""
        p = self.params
        u_bar, v_bar, r_bar = self.operating_point()
        return p.rho * p.s_x * p.c_x * u_bar, p.rho * p.s_y * p.c_y * v_bar, 2.0 * p.c_r * r_bar

    def operating_point(self) -> tuple[float, float, float]:
        """``(u_bar, v_bar, r_bar)``: the linearisation point of Eq. 3.7.

        Given values are used as they are; a ``None`` is "the median of the range"
        (Sec. 3.1) over the tested envelope: half the steady speed at
        :data:`ENVELOPE_FREQUENCY`, half the steady sway speed and turn rate at
        (:data:`ENVELOPE_FREQUENCY`, :data:`ENVELOPE_BIAS`), from the quadratic model.
        """
        p = self.params
        given = (p.u_bar, p.v_bar, p.r_bar)
        if all(g is not None for g in given):
            return given  # type: ignore[return-value]
        return tuple(g if g is not None else d for g, d in zip(given, self._envelope_medians))  # type: ignore[return-value]

    @cached_property
    def _envelope_medians(self) -> tuple[float, float, float]:
        quad = Fish2D(self.params.replace(damping=Damping.QUADRATIC))
        straight = steady_state(quad, ENVELOPE_FREQUENCY, 0.0)
        turn = steady_state(quad, ENVELOPE_FREQUENCY, ENVELOPE_BIAS)
        return 0.5 * abs(straight[0]), 0.5 * abs(turn[1]), 0.5 * abs(turn[2])

    def forces(self, frequency: ca.SX, bias: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        """Body-frame ``(T_x, T_y, N_T)`` of Eq. 3.17-3.18 (read in the tail-ward frame), N, N, N m."""
        p = self.params
        fx, fy = self.thrust(frequency), 0.0  # F_yd_bar = 0 (module docstring)
        tx_tail = p.k_f * (ca.cos(bias) * fx - ca.sin(bias) * fy)  # Eq. 3.17
        ty_tail = p.k_f * (ca.sin(bias) * fx + ca.cos(bias) * fy)
        l = p.tail_length
        moment = (p.d0 + l * ca.cos(bias)) * ty_tail - l * ca.sin(bias) * tx_tail  # Eq. 3.18
        return -tx_tail, -ty_tail, moment

    def _rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        p = self.params
        _, su, _, sv, psi, r = (x[i] for i in range(6))
        tx, ty, nt = self.forces(u[0], u[1])
        if p.damping is Damping.QUADRATIC:
            xd = 0.5 * p.rho * p.s_x * p.c_x * ca.fabs(su) * su
            yd = 0.5 * p.rho * p.s_y * p.c_y * ca.fabs(sv) * sv
            nd = p.c_r * ca.fabs(r) * r
        else:
            xu, yv, nr = self.damping_coefficients()
            xd, yd, nd = xu * su, yv * sv, nr * r
        munk = (p.m1 - p.m2) * su * sv if p.munk_moment else 0.0
        sway = (-ty - yd + p.m2 * su * r) if p.eq_3_29_printed_signs else (ty - yd - p.m2 * su * r)
        return ca.vertcat(
            su * ca.cos(psi) - sv * ca.sin(psi),
            (tx - xd + p.m1 * sv * r) / p.m2,
            su * ca.sin(psi) + sv * ca.cos(psi),
            sway / p.m1,
            r,
            (nt - nd - munk) / p.m3,
        )

    # --- steady motion ---------------------------------------------------------------------

    def steady_speed(self, frequency: float) -> float:
        """Steady straight-swimming surge speed at ``frequency`` Hz and zero bias, m/s (Fig. 3.5b)."""
        return float(steady_state(self, _frequency(frequency), 0.0)[0])

    def steady_turn(self, frequency: float, bias: float) -> tuple[float, float]:
        """Steady turn at ``frequency`` Hz and ``bias`` rad: ``(turn rate r [rad/s], radius [m])`` (Fig. 3.6).

        ``radius = sqrt(u^2 + v^2) / |r|`` (``inf`` at zero bias); the rate is signed
        (positive bias gives a negative rate, see the module docstring).
        """
        b = require_finite("bias", bias)
        su, sv, r = steady_state(self, _frequency(frequency), b)
        radius = math.hypot(su, sv) / abs(r) if r != 0 else math.inf
        return float(r), float(radius)


def _frequency(value: float) -> float:
    return require_positive("frequency", value)


def steady_state(model: Fish2D, frequency: float, bias: float) -> tuple[float, float, float]:
    """Body velocities ``(u, v, r)`` at which ``u' = v' = r' = 0`` under constant inputs.

    Newton's method (scipy ``root`` with CasADi's exact Jacobian of :attr:`Fish2D.f`),
    started from the decoupled solution: yaw balance for ``r``, sway for ``v``, surge for ``u``.

    Raises
    ------
    ProblemError
        No steady motion exists (e.g. the thrust is not forward) or Newton fails.
    """
    from scipy.optimize import root

    p = model.params
    z = ca.SX.sym("z", 3)
    state = ca.vertcat(0, z[0], 0, z[1], 0, z[2])
    rates = model.f(state, ca.vertcat(frequency, bias))[[1, 3, 5]]
    fun = ca.Function("steady", [z], [rates, ca.jacobian(rates, z)])
    tx, ty, nt = (float(v) for v in np.asarray(ca.evalf(ca.vertcat(*model.forces(frequency, bias)))).ravel())
    if tx <= 0:
        raise ProblemError(f"no steady forward motion at `frequency` = {frequency!r} Hz: the mean thrust {tx:.3g} N is not forward")
    quad = p.damping is Damping.QUADRATIC
    kx = 0.5 * p.rho * p.s_x * p.c_x if quad else model.damping_coefficients()[0]
    if bias == 0.0:
        return (math.sqrt(tx / kx) if quad else tx / kx), 0.0, 0.0
    ky = 0.5 * p.rho * p.s_y * p.c_y if quad else model.damping_coefficients()[1]
    nr = p.c_r if quad else model.damping_coefficients()[2]
    r0 = math.copysign(math.sqrt(abs(nt) / nr), nt) if quad else nt / nr
    u0 = math.sqrt(tx / kx) if quad else tx / kx
    side = ty - p.m2 * u0 * r0
    v0 = math.copysign(math.sqrt(abs(side) / ky), side) if quad else side / ky
    sol = root(lambda w: np.asarray(fun(w)[0]).ravel(), [u0, v0, r0],
               jac=lambda w: np.asarray(fun(w)[1]), method="hybr", options={"xtol": 1e-13})
    # the residual is the certificate: hybr reports "no progress" when it starts at the root
    if not np.all(np.isfinite(sol.fun)) or np.max(np.abs(sol.fun)) > 1e-9 or sol.x[0] <= 0:
        raise ProblemError(f"no steady turn found at `frequency` = {frequency!r} Hz, `bias` = {bias!r} rad ({sol.message})")
    return float(sol.x[0]), float(sol.x[1]), float(sol.x[2])
