"""Brake pre-phase of the time-optimal jerk-limited profiles between arbitrary states.

A start outside the velocity or acceleration bounds, or one whose acceleration will carry the
velocity past a bound, first gets at most two arcs (jerk ``-J`` toward the bounds, then a hold
of the acceleration bound) that bring it back as fast as the jerk allows; the time-optimal
profile of :mod:`~fishocp.methods.jerk_chain` starts where they end.  Elementwise on arrays.
"""
from __future__ import annotations

import numpy as np

__all__ = ["brake", "after_brake"]


def _velocity_brake(v0, a0, vM, vm, am, J):
    """A velocity above ``vM`` (or heading above it): jerk ``-J``, then hold ``am`` if it is reached.

    The arc lasts until the velocity is back at ``vM`` on the way down, or until the
    acceleration reaches ``am``; the hold ends at ``vM`` or where ramping the acceleration
    back to 0 would land on ``vm``.  Returns ``(t0, t1)`` (jerks ``-J`` then 0).
    """
    t_am = (a0 - am) / J
    t_vM = a0 / J + np.sqrt(np.maximum(a0 * a0 + 2.0 * J * (v0 - vM), 0.0)) / J
    t_vm = a0 / J + np.sqrt(np.maximum(0.5 * a0 * a0 + J * (v0 - vm), 0.0)) / J
    t_v = np.minimum(t_vM, t_vm)
    hold = t_am < t_v
    v_am = v0 + t_am * (a0 - 0.5 * J * t_am)
    t1 = np.maximum(np.minimum((v_am - vM) / (-am), am / (2.0 * J) - (v_am - vm) / am), 0.0)
    return np.where(hold, np.maximum(t_am, 0.0), np.maximum(t_v, 0.0)), np.where(hold, t1, 0.0)


def _acceleration_brake(v0, a0, vM, vm, aM, am, J):
    """``a0 > aM``: jerk ``-J`` down to ``aM``, then as :func:`_velocity_brake` if the velocity would
    still pass ``vM``, or hold ``aM`` while the velocity is below ``vm``."""
    t_aM = (a0 - aM) / J
    v_aM = v0 + t_aM * (a0 - 0.5 * J * t_aM)
    vb0, vb1 = _velocity_brake(v0, a0, vM, vm, am, J)
    hold = np.maximum(np.minimum((vm - v_aM) / aM, (vM - v_aM) / aM - aM / (2.0 * J)), 0.0)
    over = v0 + a0 * a0 / (2.0 * J) > vM
    low = ~over & (v_aM < vm)
    return np.where(over, vb0, t_aM), np.where(over, vb1, np.where(low, hold, 0.0))


def brake(v0, a0, J, vmax, vmin, amax, amin):
    """Brake pre-phase ``(t0, t1, j0, j1)`` of every row (zeros where none is needed).

    Needed when the acceleration is outside its bounds, or the velocity is outside its bounds
    (and not already heading back fast enough), or the acceleration will carry the velocity
    past a bound (``v0 + a0^2/2J > v_max`` with ``a0 > 0``, and the mirror image).
    """
    z = np.zeros_like(v0)
    top = v0 + a0 * a0 / (2.0 * J)  # velocity once a decays to 0 under -J (a0 > 0)
    bot = v0 - a0 * a0 / (2.0 * J)
    acc_hi = a0 > amax
    acc_lo = ~acc_hi & (a0 < amin)
    vel_hi = ~acc_hi & ~acc_lo & (((v0 > vmax) & (bot > vmin)) | ((a0 > 0.0) & (top > vmax)))
    vel_lo = ~acc_hi & ~acc_lo & ~vel_hi & (((v0 < vmin) & (top < vmax)) | ((a0 < 0.0) & (bot < vmin)))
    need = acc_hi | acc_lo | vel_hi | vel_lo
    t0, t1, j0 = z.copy(), z.copy(), z.copy()
    if not need.any():
        return t0, t1, j0, z.copy()
    i = np.flatnonzero(need)
    v, a, jj, vM, vm, aM, am = (np.broadcast_to(x, v0.shape)[i] for x in (v0, a0, J, vmax, vmin, amax, amin))
    hi = acc_hi[i] | vel_hi[i]
    # "too high" rows as they are, "too low" rows mirrored
    s = np.where(hi, 1.0, -1.0)
    vv, aa = s * v, s * a
    vMs, vms = np.where(hi, vM, -vm), np.where(hi, vm, -vM)
    aMs, ams = np.where(hi, aM, -am), np.where(hi, am, -aM)
    acc = acc_hi[i] | acc_lo[i]
    ab0, ab1 = _acceleration_brake(vv, aa, vMs, vms, aMs, ams, jj)
    vb0, vb1 = _velocity_brake(vv, aa, vMs, vms, ams, jj)
    t0[i] = np.where(acc, ab0, vb0)
    t1[i] = np.where(acc, ab1, vb1)
    j0[i] = -s * jj
    return t0, t1, j0, z.copy()


def after_brake(v0, a0, t0, t1, j0):
    """Displacement, velocity and acceleration at the end of the brake."""
    p = t0 * (v0 + t0 * (0.5 * a0 + j0 * t0 / 6.0))
    v = v0 + t0 * (a0 + 0.5 * j0 * t0)
    a = a0 + j0 * t0
    return p + t1 * (v + 0.5 * a * t1), v + a * t1, a
