"""Profile families of the jerk-limited triple integrator in a canonical frame (Eq. 5.25, 5.28-5.37, generalised).

The plant is ``p' = v, v' = a, a' = j`` with ``|j| <= J``, ``v_min <= v <= v_max`` and
``a_min <= a <= a_max``, moved from ``(0, v0, a0)`` to ``(pd, vf, af)``.  A time-optimal
profile has seven phases ``[t1 .. t7]`` with jerks ``s J [+1, 0, -1, 0, -1, 0, +1]`` (the
seed's bang-bang and bang-off-bang profiles, Eq. 5.34 and 5.37, are the rest-to-rest
cases): ``t2`` and ``t6`` hold the acceleration at a bound, ``t4`` cruises at a velocity
bound.  ``a1`` is the acceleration at the end of ``t1`` (the peak) and ``a2`` at the start
of ``t7`` (the trough).

Canonical frame
---------------
For a sign ``s`` the problem is mirrored (``p, v, a -> s p, s v, s a``; bounds swapped when
``s = -1``) so that the profile starts with ``+J``; ``vM, vm, aM, am`` are then the bounds in
the direction of the first arc and the opposite ones.  On a ``+J`` arc ``v - a^2/2J`` is
constant, so ``c0 = v0 - a0^2/2J`` and ``cf = vf - af^2/2J`` are the invariants of the
first and last arcs.  When ``cf < c0`` the problem is also reversed in time
(``p(t) -> pd - p(T - t)``: start and target swap as ``(v, a) -> (v, -a)``, the acceleration
bounds as ``(aM, am) -> (-am, -aM)``, the jerk pattern is unchanged and the phases come in
reverse order), so that ``dc = cf - c0 >= 0`` in the frame.

Families, by which bounds are held (all in the frame):

``none``
    ``a1^2 - a2^2 = J dc``; parameter ``tau = (a1 - a2)/J`` (the middle arc).
``acc0``
    ``a1 = aM`` with a plateau ``t2``; parameter ``a2``.
``acc1``
    ``a2 = am`` with a plateau ``t6``; parameter ``a1``.
``acc01``
    Both plateaus; parameter ``w``, the velocity where the middle arc crosses ``a = 0``.
``cruise``
    ``w = vM``, ``t4 >= 0``: closed form.

The end position of each family is a polynomial in its parameter (exact integration of the
phases): a quartic for ``none``, ``acc0`` and ``acc1``, a quadratic for ``acc01``.  The
polynomials below are scaled so that their sign is that of ``P - pd``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["Frame", "endpos", "durations_none", "durations_acc0", "durations_acc1", "durations_acc01",
           "durations_cruise", "UNIT_JERK", "TOUCH"]

UNIT_JERK = np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])
"""Jerk of the seven phases in units of ``s J``."""

TOUCH = 1.0 + 16.0 * np.finfo(float).eps
"""A bound reached to within this factor counts as touched (no plateau or cruise of rounding size)."""

NONE, ACC0, ACC1, ACC01, CRUISE = range(5)
"""Family ids."""


_EPS = np.finfo(float).eps


def _fin(x: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(x), np.abs(x), 0.0)


class Frame:
    """Boundary data of rows in the canonical frame of one sign (1-D arrays of equal length).

    Attributes: ``pd, v0, a0, vf, af, J, vM, vm, aM, am, c0, cf, dc``, ``rev`` (reversed in
    time), ``s`` (the sign, a float), the tolerances ``tolv`` (m/s) and ``tola`` (m/s^2) of the
    bound checks, and the coefficients of the family polynomials.
    """

    _ARRAYS = ("pd", "v0", "a0", "vf", "af", "J", "vM", "vm", "aM", "am", "c0", "cf", "dc", "rev", "tolv", "tola")

    def __init__(self, s: float, **arrays: np.ndarray) -> None:
        self.s = s
        for k in self._ARRAYS:
            setattr(self, k, arrays[k])

    @classmethod
    def build(cls, s: float, pd, v0, a0, vf, af, J, vmax, vmin, amax, amin) -> Frame:
        """The frame of sign ``s`` (+1.0 or -1.0) for boundary data in the physical frame."""
        if s < 0:
            pd, v0, a0, vf, af = -pd, -v0, -a0, -vf, -af
            vM, vm, aM, am = -vmin, -vmax, -amin, -amax
        else:
            vM, vm, aM, am = vmax, vmin, amax, amin
        c0 = v0 - a0 * a0 / (2.0 * J)
        cf = vf - af * af / (2.0 * J)
        # start and target on one +J arc up to rounding: dc = 0 exactly (the chain's profiles depend on
        # sqrt(J dc), which would turn a rounding-size dc into a sqrt(eps)-size error)
        cf = np.where(np.abs(cf - c0) <= 16.0 * _EPS * (np.abs(v0) + np.abs(vf) + (a0 * a0 + af * af) / (2.0 * J)),
                      c0, cf)
        rev = cf < c0
        if rev.any():
            v0, a0, vf, af = np.where(rev, vf, v0), np.where(rev, -af, a0), np.where(rev, v0, vf), np.where(rev, -a0, af)
            aM, am = np.where(rev, -am, aM), np.where(rev, -aM, am)
            c0, cf = np.where(rev, cf, c0), np.where(rev, c0, cf)
        tolv = 1e-12 * (np.abs(v0) + np.abs(vf) + _fin(vM) + _fin(vm)) + 1e-300
        tola = 1e-12 * (np.abs(a0) + np.abs(af) + _fin(aM) + _fin(am)) + 1e-300
        return cls(s, pd=pd, v0=v0, a0=a0, vf=vf, af=af, J=J, vM=vM, vm=vm, aM=aM, am=am, c0=c0, cf=cf,
                   dc=cf - c0, rev=rev, tolv=tolv, tola=tola)

    def take(self, idx: np.ndarray) -> Frame:
        """The rows ``idx``."""
        return Frame(self.s, **{k: getattr(self, k)[idx] for k in self._ARRAYS})

    # ------------------------------------------------------------------ family polynomials (sign of P - pd)
    def poly_none(self) -> tuple:
        """``tau^4 + qc tau^2 + qd tau + qe = tau * 4 (P - pd) / J`` (coefficients ``1, 0, qc, qd, qe``)."""
        J, a0, af, v0, vf = self.J, self.a0, self.af, self.v0, self.vf
        K = 3.0 * J * J * self.pd + 3.0 * J * (a0 * v0 - af * vf) - a0 * a0 * a0 + af * af * af
        return 4.0 * (self.c0 + self.cf) / J, -4.0 * K / (3.0 * J * J * J), -(self.dc / J) ** 2

    def poly_acc0(self) -> tuple:
        """Monic quartic in ``a2`` equal to ``2 J^2 aM (P - pd)`` (coefficients ``b, c, d, e``)."""
        J, aM, a0, af, v0, vf, pd = self.J, self.aM, self.a0, self.af, self.v0, self.vf, self.pd
        a02, af2 = a0 * a0, af * af
        C0 = (-24.0 * J * J * aM * pd - 12.0 * J * J * (v0 * v0 - vf * vf)
              + 12.0 * J * (a02 * v0 - 2.0 * a0 * aM * v0 + aM * aM * (v0 + vf) + 2.0 * aM * af * vf - af2 * vf)
              - 3.0 * a02 * a02 + 8.0 * a02 * a0 * aM - 6.0 * a02 * aM * aM - 6.0 * aM * aM * af2
              - 8.0 * aM * af2 * af + 3.0 * af2 * af2)
        return -2.0 * aM, 2.0 * J * self.cf + aM * aM, -4.0 * aM * J * self.cf, C0 / 12.0

    def poly_acc1(self) -> tuple:
        """Monic quartic in ``a1`` equal to ``2 J^2 |am| (P - pd)`` (coefficients ``b, c, d, e``)."""
        J, am, a0, af, v0, vf, pd = self.J, self.am, self.a0, self.af, self.v0, self.vf, self.pd
        a02, af2 = a0 * a0, af * af
        C1 = (-24.0 * J * J * am * pd - 12.0 * J * J * (v0 * v0 - vf * vf)
              + 12.0 * J * (a02 * v0 - 2.0 * a0 * am * v0 - af2 * vf + 2.0 * af * am * vf - am * am * (v0 + vf))
              - 3.0 * a02 * a02 + 8.0 * a02 * a0 * am + 6.0 * a02 * am * am + 3.0 * af2 * af2
              - 8.0 * af2 * af * am + 6.0 * af2 * am * am)
        return -2.0 * am, 2.0 * J * self.c0 + am * am, -4.0 * am * J * self.c0, -C1 / 12.0

    def poly_acc01(self) -> tuple:
        """Quadratic ``c2 w^2 + c1 w + c0`` in ``w`` equal to ``24 J^2 aM |am| (P - pd)``."""
        J, aM, am, a0, af, v0, vf, pd = self.J, self.aM, self.am, self.a0, self.af, self.v0, self.vf, self.pd
        a02, af2 = a0 * a0, af * af
        A = -12.0 * J * J * (aM - am)
        B = 12.0 * J * aM * am * (aM - am)
        C = (-24.0 * J * J * aM * am * pd + 12.0 * J * J * (aM * vf * vf - am * v0 * v0)
             + 12.0 * J * (a02 * am * v0 - 2.0 * a0 * aM * am * v0 + aM * aM * am * v0
                           - aM * af2 * vf + 2.0 * aM * af * am * vf - aM * am * am * vf)
             - 3.0 * a02 * a02 * am + 8.0 * a02 * a0 * aM * am - 6.0 * a02 * aM * aM * am
             + 3.0 * aM * af2 * af2 - 8.0 * aM * af2 * af * am + 6.0 * aM * af2 * am * am)
        return -A, -B, -C


# ---------------------------------------------------------------------------- phase lengths of each family
def durations_none(f: Frame, tau: np.ndarray) -> list[np.ndarray]:
    """Phases of the ``none`` family at middle-arc length ``tau > 0`` (s)."""
    J = f.J
    s = np.where(f.dc == 0.0, 0.0, f.dc / tau)
    # tau = 0 (then dc = 0): a1 = a2 anywhere between a0 and af, one +J arc; take a1 = a2 = af
    flat = tau == 0.0
    a1 = np.where(flat, f.af, 0.5 * (s + J * tau))
    a2 = np.where(flat, f.af, 0.5 * (s - J * tau))
    cross = (a1 > 0.0) & (a2 < 0.0)
    z = np.zeros_like(tau)
    return [(a1 - f.a0) / J, z, np.where(cross, a1 / J, tau), z, np.where(cross, -a2 / J, 0.0), z, (f.af - a2) / J]


def durations_acc0(f: Frame, x: np.ndarray) -> list[np.ndarray]:
    """Phases of the ``acc0`` family at trough ``a2 = x`` (m/s^2)."""
    J, aM = f.J, f.aM
    w = f.cf + x * x / J
    cross = x < 0.0
    z = np.zeros_like(x)
    return [(aM - f.a0) / J + z, (w - f.c0 - aM * aM / J) / aM, np.where(cross, aM / J, (aM - x) / J), z,
            np.where(cross, -x / J, 0.0), z, (f.af - x) / J]


def durations_acc1(f: Frame, x: np.ndarray) -> list[np.ndarray]:
    """Phases of the ``acc1`` family at peak ``a1 = x`` (m/s^2)."""
    J, am = f.J, f.am
    w = f.c0 + x * x / J
    cross = x > 0.0
    z = np.zeros_like(x)
    return [(x - f.a0) / J, z, np.where(cross, x / J, (x - am) / J), z, np.where(cross, -am / J, 0.0),
            (w - f.cf - am * am / J) / (-am), (f.af - am) / J + z]


def durations_acc01(f: Frame, w: np.ndarray) -> list[np.ndarray]:
    """Phases of the ``acc01`` family at crossing velocity ``w`` (m/s)."""
    J, aM, am = f.J, f.aM, f.am
    z = np.zeros_like(w)
    return [(aM - f.a0) / J + z, (w - f.c0 - aM * aM / J) / aM, aM / J + z, z, -am / J + z,
            (w - f.cf - am * am / J) / (-am), (f.af - am) / J + z]


def durations_cruise(f: Frame) -> list[np.ndarray]:
    """Phases of the profile that reaches ``(vM, 0)`` and leaves it in minimum time, ``t4`` from the position."""
    J, aM, am, vM = f.J, f.aM, f.am, f.vM
    a1n = np.sqrt(J * (vM - f.c0))
    acc0 = a1n > aM * TOUCH
    a1 = np.where(acc0, aM, a1n)
    t2 = np.where(acc0, (vM - f.c0 - aM * aM / J) / aM, 0.0)
    a2n = -np.sqrt(J * (vM - f.cf))
    acc1 = a2n < am * TOUCH
    a2 = np.where(acc1, am, a2n)
    t6 = np.where(acc1, (vM - f.cf - am * am / J) / (-am), 0.0)
    t = [(a1 - f.a0) / J, t2, a1 / J, np.zeros_like(a1), -a2 / J, t6, (f.af - a2) / J]
    p = endpos(t, f.v0, f.a0, J)
    t[3] = (f.pd - p) / vM
    return t


def endpos(t: list[np.ndarray], v0: np.ndarray, a0: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Position after the seven phases (jerks ``J UNIT_JERK``) from ``(0, v0, a0)``, exact integration."""
    t1, t2, t3, t4, t5, t6, t7 = t
    p = t1 * (v0 + t1 * (0.5 * a0 + J * t1 / 6.0))
    v = v0 + t1 * (a0 + 0.5 * J * t1)
    a = a0 + J * t1
    p = p + t2 * (v + 0.5 * a * t2)
    v = v + a * t2
    p = p + t3 * (v + t3 * (0.5 * a - J * t3 / 6.0))
    v = v + t3 * (a - 0.5 * J * t3)
    a = a - J * t3
    p = p + t4 * (v + 0.5 * a * t4)
    v = v + a * t4
    p = p + t5 * (v + t5 * (0.5 * a - J * t5 / 6.0))
    v = v + t5 * (a - 0.5 * J * t5)
    a = a - J * t5
    p = p + t6 * (v + 0.5 * a * t6)
    v = v + a * t6
    return p + t7 * (v + t7 * (0.5 * a + J * t7 / 6.0))
