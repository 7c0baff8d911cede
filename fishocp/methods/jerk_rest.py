"""Structures of jerk-limited profiles and the rest-to-rest closed form (Eq. 5.33-5.37).

The rest-to-rest move of ``p' = v, v' = a, a' = j`` with ``|j| <= J``, ``|a| <= A``,
``|v| <= V`` is symmetric: a jerk phase ``Tj``, a plateau ``Ta >= 0`` and a cruise
``Tv >= 0``, laid out as ``[Tj, Ta, Tj, Tv, Tj, Ta, Tj]`` with jerks ``[+J, 0, -J, 0, -J, 0, +J]``.
"""
from __future__ import annotations

import enum

import numpy as np

__all__ = ["Structure", "STRUCTURES"]


class Structure(enum.StrEnum):
    """Family of a profile: which plateaus and cruise its phases use, and a brake pre-phase.

    The first four (codes 0-3) are the rest-to-rest structures (jerk signs for ``p1 > p0``).
    """

    BANG_BANG = "bang-bang"  # +J, -J, +J
    BANG_OFF_BANG = "bang-off-bang"  # +J, -J, 0, -J, +J (velocity bound reached, Eq. 5.37)
    BANG_BANG_ACC = "bang-bang-acc"  # +J, 0, -J, 0, +J (acceleration plateau, no cruise)
    BANG_OFF_BANG_ACC = "bang-off-bang-acc"  # +J, 0, -J, 0, -J, 0, +J (plateau and cruise)
    BANG_BANG_ACC_START = "bang-bang-acc-start"  # plateau in the first half only
    BANG_OFF_BANG_ACC_START = "bang-off-bang-acc-start"
    BANG_BANG_ACC_END = "bang-bang-acc-end"  # plateau in the second half only
    BANG_OFF_BANG_ACC_END = "bang-off-bang-acc-end"
    BRAKE_BANG_BANG = "brake, bang-bang"  # codes 8-15: a brake pre-phase, then the family of code - 8
    BRAKE_BANG_OFF_BANG = "brake, bang-off-bang"
    BRAKE_BANG_BANG_ACC = "brake, bang-bang-acc"
    BRAKE_BANG_OFF_BANG_ACC = "brake, bang-off-bang-acc"
    BRAKE_BANG_BANG_ACC_START = "brake, bang-bang-acc-start"
    BRAKE_BANG_OFF_BANG_ACC_START = "brake, bang-off-bang-acc-start"
    BRAKE_BANG_BANG_ACC_END = "brake, bang-bang-acc-end"
    BRAKE_BANG_OFF_BANG_ACC_END = "brake, bang-off-bang-acc-end"
    # profiles of a prescribed duration (minimum_duration) that are not time-optimal shapes
    BLEND = "blend"  # convex combination of two profiles of the same duration
    BRAKE_BLEND = "brake, blend"
    HOLD = "hold"  # the time-optimal move, then rest at the (resting) target
    BRAKE_HOLD = "brake, hold"
    REST = "rest"  # the start state is the target state: nothing to do


STRUCTURES = list(Structure)
"""``list(Structure)``: structure codes index it."""
_STRUCTURES = STRUCTURES
# Unit jerk pattern of the 7-slot layout [Tj, Ta, Tj, Tv, Tj, Ta, Tj].
_SLOT_JERK = np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])
# A bound that is touched to within this relative margin counts as touched, not exceeded:
# the simpler structure is used, instead of a plateau or cruise made of rounding error
# (~1e-16 T).  The bound is then overshot by at most ~1e-15 relative.
_TOUCH = 1.0 + 16.0 * np.finfo(float).eps


def _phase_times(
    dist: np.ndarray, jerk: np.ndarray, acc: np.ndarray, vel: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phase lengths ``(Tj, Ta, Tv)`` in s for distances ``dist >= 0`` (elementwise).

    Both branches of every ``np.where`` are evaluated; an infinite bound can give
    ``inf``/``nan`` in the branch that is not selected, hence the ``errstate``.
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # --- No cruise (Tv = 0): the velocity peak follows from the distance. ---
        tj_acc = acc / jerk  # jerk phase when the acceleration bound is reached
        d_acc = 2.0 * acc * tj_acc**2  # distance that exactly touches |a| = A (2 A^3 / J^2)
        acc_active = dist > d_acc * _TOUCH
        # A inactive: D = 2 J Tj^3 (cube-root case, vp = (D sqrt(J) / 2)^(2/3)).
        tj_free = np.cbrt(dist / (2.0 * jerk))
        # A active: vp^2 / A + vp A / J = D.  With s = sqrt(Tj^2 + 4 D / A) the
        # plateau is Ta = (s - 3 Tj) / 2, written without cancellation as below.
        s = np.sqrt(tj_acc**2 + 4.0 * dist / acc)
        ta_free = 2.0 * (dist - d_acc) / (acc * (s + 3.0 * tj_acc))
        tj = np.where(acc_active, tj_acc, tj_free)
        ta = np.where(acc_active, ta_free, 0.0)

        # --- Velocity bound: vp = V, cruise when the distance allows it. ---
        vj = vel * jerk
        acc_at_vel = vj > acc * acc * _TOUCH  # reaching V needs an acceleration plateau (V > A^2 / J)
        tj_vel = np.where(acc_at_vel, tj_acc, np.sqrt(vel / jerk))
        ta_vel = np.where(acc_at_vel, (vj - acc * acc) / (acc * jerk), 0.0)
        d_vel = vel * (2.0 * tj_vel + ta_vel)  # distance that exactly touches |v| = V
        cruise = dist > d_vel * _TOUCH
        tv = np.where(cruise, (dist - d_vel) / vel, 0.0)
        tj = np.where(cruise, tj_vel, tj)
        ta = np.where(cruise, ta_vel, ta)
    return tj, ta, tv
