"""Nomoto-type reduction of the planar fish: bias -> yaw, Sec. 3.3 (Eq. 3.19-3.28).

Perturbing straight swimming at ``u0`` (Eq. 3.19-3.25) with linearised damping
(Eq. 3.7) gives the second-order steering model of Eq. 3.26 and the transfer
functions ``r/delta`` (Eq. 3.27) and ``psi/delta`` (Eq. 3.28).

Readings of the seed
--------------------
* ``r`` does not depend on ``v`` in Eq. 3.26 (its (2,1) entry is 0), so the
  numerator ``a1 s + a2 = a1 (s + Y_|v|/m1)`` cancels the pole ``-Y_|v|/m1`` of
  Eq. 3.27 exactly: ``r/delta = a1 / (s + N_|r|/m3)``.  Eq. 3.27 is kept as
  printed; the cancelled factor is the pole ``-Y_|v|/m1`` of :attr:`NomotoModel.poles`.
* In the body frame of :mod:`fishocp.models.fish2d`, ``Y_delta = -k_F F_xd_bar``
  (a positive bias pushes the stern to starboard); the seed's ``Y_delta = k_F
  F_xd_bar`` is the same force in the tail-ward DSC frame.  ``N_delta = k_F d0
  F_xd_bar < 0`` in both, so positive bias gives negative yaw rate.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fishocp.core.validation import require_finite, require_positive

from .fish2d import Fish2D

if TYPE_CHECKING:
    import control

__all__ = ["EQ_3_31_MEAN_FORCE", "EQ_3_31_OPERATING_POINT", "NomotoModel", "EQ_3_31_NUM", "EQ_3_31_DEN", "compare_with_eq_3_31"]

EQ_3_31_NUM = (-0.0046, -0.0004, 0.004)
"""Numerator of the seed's discretised analytical ``psi/delta`` (Eq. 3.31), powers of z."""
EQ_3_31_DEN = (1.0, -2.768, 2.55, -0.781)
"""Denominator of Eq. 3.31 (sample time 0.5 s)."""
EQ_3_31_MEAN_FORCE = -0.035
"""``F_xd_bar`` of Eq. 3.31, N: "obtained through simulation" (Sec. 3.3)."""
EQ_3_31_OPERATING_POINT = (0.175, 0.00993, 0.1515)
"""``(u_bar, v_bar, r_bar)`` (m/s, m/s, rad/s) at which Eq. 3.26-3.28 discretise to the printed Eq. 3.31.

``u_bar`` does not enter; ``v_bar, r_bar`` are fitted: every point of the thin band
``v_bar`` in [0.0093, 0.0106] m/s, ``r_bar`` in [0.140, 0.164] rad/s prints Eq. 3.31, and this
one is closest to its numerator."""
EQ_3_31_DT = 0.5
"""Sample time of Eq. 3.30/3.31, s (Sec. 3.4: bias sent every 0.5 s)."""


@dataclass(frozen=True)
class NomotoModel:
    """The steering model of Eq. 3.26 and its coefficients.

    Attributes
    ----------
    m1, m2, m3
        ``m - Y_vdot``, ``m - X_udot`` (kg), ``I_z - N_rdot`` (kg m^2).
    y_v, n_r
        Linearised damping ``Y_|v|`` (N s/m) and ``N_|r|`` (N m s), Eq. 3.7.
    y_delta, n_delta
        Input gains ``Y_delta`` (N/rad) and ``N_delta`` (N m/rad), Eq. 3.26.
    u0
        Forward speed of the straight swimming that is perturbed, m/s.
    mean_force
        ``F_xd_bar`` used, N (negative: forward thrust).
    v_bar, r_bar
        Operating point of the linearised damping (Eq. 3.7), m/s and rad/s.
    """

    m1: float
    m2: float
    m3: float
    y_v: float
    n_r: float
    y_delta: float
    n_delta: float
    u0: float
    mean_force: float
    v_bar: float
    r_bar: float

    @classmethod
    def from_fish(cls, fish: Fish2D, frequency: float, *, mean_force: float | None = None,
                  operating_point: tuple[float, float, float] | None = None) -> NomotoModel:
        """Reduce ``fish`` about straight swimming at ``frequency`` Hz (Eq. 3.19-3.26).

        Parameters
        ----------
        fish
            The planar model (its parameters and :meth:`~Fish2D.thrust`).
        frequency
            Flapping frequency, Hz; sets ``F_xd_bar`` and ``u0 = steady_speed(frequency)``.
        mean_force
            Override ``F_xd_bar`` (N), e.g. the seed's ``-0.035 N`` (Sec. 3.3).
        operating_point
            ``(u_bar, v_bar, r_bar)`` of Eq. 3.7; default :meth:`Fish2D.operating_point`.
        """
        p = fish.params
        frequency = require_positive("frequency", frequency)
        f_bar = float(fish.thrust(frequency)) if mean_force is None else require_finite("mean_force", mean_force)
        if operating_point is None:
            _, v_bar, r_bar = fish.operating_point()
        else:
            _, v_bar, r_bar = (require_positive(n, v) for n, v in zip(("u_bar", "v_bar", "r_bar"), operating_point))
        y_v = p.rho * p.s_y * p.c_y * v_bar
        n_r = 2.0 * p.c_r * r_bar
        return cls(m1=p.m1, m2=p.m2, m3=p.m3, y_v=y_v, n_r=n_r, y_delta=-p.k_f * f_bar,
                   n_delta=p.k_f * p.d0 * f_bar, u0=fish.steady_speed(frequency), mean_force=f_bar,
                   v_bar=v_bar, r_bar=r_bar)

    @classmethod
    def eq_3_31(cls, fish: Fish2D | None = None) -> NomotoModel:
        """The reduction whose ZOH discretisation prints as Eq. 3.31 (every coefficient to its printed digits).

        ``F_xd_bar = -0.035 N`` is the seed's (Sec. 3.3); the frequency and ``u0`` do not enter
        ``psi/delta`` (Eq. 3.26 is upper triangular), so the operating point reduces to
        ``(v_bar, r_bar)`` of Eq. 3.7, which the seed does not state: :data:`EQ_3_31_OPERATING_POINT`
        is fitted (2 numbers to 6 printed coefficients).  Its ``v_bar = 0.0099 m/s`` is the
        median of the sideslip range of the seed's identification runs, far below the sway
        damping point of the simulator (:meth:`Fish2DParams.seed_eq_3_29`): the Nomoto model
        of Eq. 3.31 and the simulator of Eq. 3.29 are linearised at different points, and the
        thrust of -0.035 N is about a quarter of the simulator's at 2 Hz.

        Parameters
        ----------
        fish
            The planar fish whose Table 3.1 parameters enter (default ``Fish2D()``: Table 3.1).
        """
        fish = fish if fish is not None else Fish2D()
        return cls.from_fish(fish, 2.0, mean_force=EQ_3_31_MEAN_FORCE, operating_point=EQ_3_31_OPERATING_POINT)

    @property
    def coefficients(self) -> tuple[float, float, float, float]:
        """``(a1, a2, a3, a4)`` of Eq. 3.27."""
        a1 = self.n_delta / self.m3
        a2 = self.y_v * self.n_delta / (self.m1 * self.m3)
        a3 = (self.m3 * self.y_v + self.m1 * self.n_r) / (self.m1 * self.m3)
        a4 = self.y_v * self.n_r / (self.m1 * self.m3)
        return a1, a2, a3, a4

    @property
    def poles(self) -> np.ndarray:
        """``{-Y_|v|/m1, -N_|r|/m3}``, rad/s (Sec. 3.3)."""
        return np.array([-self.y_v / self.m1, -self.n_r / self.m3])

    def state_space(self) -> control.StateSpace:
        """Eq. 3.26: states ``[v, r]``, input ``delta``, outputs ``[v, r]`` (continuous time)."""
        a = np.array([[-self.y_v / self.m1, -self.m2 * self.u0 / self.m1], [0.0, -self.n_r / self.m3]])
        b = np.array([[self.y_delta / self.m1], [self.n_delta / self.m3]])
        import control

        return control.ss(a, b, np.eye(2), np.zeros((2, 1)), states=["v", "r"], inputs=["bias"], outputs=["v", "r"])

    def yaw_rate_tf(self) -> control.TransferFunction:
        """``r(s)/delta(s) = (a1 s + a2) / (s^2 + a3 s + a4)`` (Eq. 3.27), rad/s per rad."""
        a1, a2, a3, a4 = self.coefficients
        import control

        return control.tf([a1, a2], [1.0, a3, a4], inputs="bias", outputs="r")

    def heading_tf(self) -> control.TransferFunction:
        """``psi(s)/delta(s) = r(s)/delta(s) / s`` (Eq. 3.28), rad per rad."""
        a1, a2, a3, a4 = self.coefficients
        import control

        return control.tf([a1, a2], [1.0, a3, a4, 0.0], inputs="bias", outputs="psi")

    def discrete_heading_tf(self, dt: float = EQ_3_31_DT) -> control.TransferFunction:
        """Eq. 3.28 discretised with a zero-order hold at ``dt`` s (the form of Eq. 3.31)."""
        import control

        return control.sample_system(self.heading_tf(), require_positive("dt", dt), method="zoh")


def heading_rate_after_step(tf: control.TransferFunction, t_end: float = 10.0) -> float:
    """Mean ``d psi/dt`` over the last second up to ``t_end`` of the unit-bias step response, rad/s per rad.

    A gain that exists for the seed's printed coefficients too (their rounding moves
    the integrator of Eq. 3.28 off ``z = 1``, so a DC gain is meaningless there).
    """
    import control

    dt = tf.dt if tf.isdtime(strict=True) else 0.01
    t = np.arange(0.0, t_end + dt / 2, dt)
    y = np.ravel(control.step_response(tf, T=t).outputs)
    k = max(1, int(round(1.0 / dt)))
    return float((y[-1] - y[-1 - k]) / (t[-1] - t[-1 - k]))


def _coefficients(tf: control.TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    num, den = tf.num_array[0, 0], tf.den_array[0, 0]
    return np.ravel(num).astype(float), np.ravel(den).astype(float)


def compare_with_eq_3_31(model: NomotoModel, dt: float = EQ_3_31_DT) -> dict[str, object]:
    """Differences between ``model``'s ZOH-discretised ``psi/delta`` (Eq. 3.28) and the seed's Eq. 3.31.

    Returns
    -------
    dict
        Both coefficient sets (numerator padded to 3 terms) and their differences,
        the z-plane poles of each (complex as ``[re, im]``), and the heading rate
        after a unit bias step (:func:`heading_rate_after_step`) of each.
    """
    import control

    ours = model.discrete_heading_tf(dt)
    num, den = _coefficients(ours)
    num = np.concatenate([np.zeros(3 - num.size), num])
    seed = control.tf(list(EQ_3_31_NUM), list(EQ_3_31_DEN), EQ_3_31_DT)
    return {
        "numerator": num.tolist(), "denominator": den.tolist(),
        "eq_3_31_numerator": list(EQ_3_31_NUM), "eq_3_31_denominator": list(EQ_3_31_DEN),
        "numerator_difference": (num - np.asarray(EQ_3_31_NUM)).tolist(),
        "denominator_difference": (den - np.asarray(EQ_3_31_DEN)).tolist(),
        "poles_z": _complex_list(np.roots(den)), "eq_3_31_poles_z": _complex_list(np.roots(EQ_3_31_DEN)),
        "heading_rate_per_bias": heading_rate_after_step(ours),
        "eq_3_31_heading_rate_per_bias": heading_rate_after_step(seed),
    }


def _complex_list(values: np.ndarray) -> list[list[float]]:
    values = sorted(np.asarray(values, complex), key=lambda z: (-abs(z), z.imag))
    return [[float(z.real), float(z.imag)] for z in values]
