"""Extremal jerk-limited profiles of a prescribed duration: the reachable-position lens.

The end positions reachable at exactly ``T`` with the target velocity and acceleration form an
interval ``[P_D(T), P_U(T)]`` (the dynamics are linear and the bounds convex).  Its ends are
reached by the extremal profiles ``D`` (sign -1) and ``U`` (sign +1) of duration ``T``: along each
family of :mod:`~fishocp.methods.jerk_families` the duration is monotone in the family
parameter, so the parameter of a given ``T`` follows from a linear or quadratic equation.  The
durations at which an extremal profile ends exactly on the target are the roots of each family's
position polynomial along the extremal chain of :mod:`~fishocp.methods.jerk_chain`; between
them the target is inside the lens (reachable at that duration) or outside (blocked).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .jerk_brake import after_brake, brake
from .jerk_chain import _Chain
from .jerk_families import (
    Frame,
    durations_acc0,
    durations_acc01,
    durations_acc1,
    durations_cruise,
    durations_none,
    endpos,
)

__all__ = ["extremal_lens", "feasible_duration", "candidate_durations"]


def _valid(f: Frame, t: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Phases ``>= 0`` (rounding-size negatives allowed) and every bound respected; returns ``(ok, T)``."""
    J = f.J
    T = sum(t)
    tol = 1e-12 * np.abs(T) + 1e-300
    ok = np.isfinite(T)
    for tk in t:
        ok &= tk >= -tol
    a1 = f.a0 + J * t[0]
    a2 = a1 - J * (t[2] + t[4])
    w = f.c0 + a1 * a1 / J + a1 * t[1]
    ok &= (a1 <= f.aM + f.tola) & (a2 >= f.am - f.tola) & (a1 >= a2 - f.tola)
    ok &= ~((f.a0 < 0.0) & (a1 > 0.0)) | (f.c0 >= f.vm - f.tolv)
    ok &= ~((a1 > 0.0) & (a2 < 0.0)) | (w <= f.vM + f.tolv)
    ok &= ~((a2 < 0.0) & (f.af > 0.0)) | (f.cf >= f.vm - f.tolv)
    return ok, T


def _roots2(b: np.ndarray, c: np.ndarray) -> list[np.ndarray]:
    """Real roots of ``x^2 + b x + c`` (NaN when complex)."""
    disc = b * b - 4.0 * c
    q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
    return [q, np.where(q != 0.0, c / q, -q)]


def _extremal(f: Frame, T: float) -> tuple[np.ndarray, float] | None:
    """The profile of frame ``f`` (one row) lasting exactly ``T`` s that ends farthest in its direction.

    Returns the seven phases in the frame's time order and the end position, or None.
    """
    J, aM, am, a0, af, c0, cf = f.J, f.aM, f.am, f.a0, f.af, f.c0, f.cf
    Ta = np.full(1, T)
    with np.errstate(all="ignore"):
        cands = [durations_none(f, 0.5 * (Ta - (af - a0) / J))]
        K0 = (aM - a0) / J + (cf - c0 - aM * aM / J) / aM + (aM + af) / J
        cands += [durations_acc0(f, x) for x in _roots2(-2.0 * aM, J * aM * (K0 - Ta))]
        K1 = (af - a0 - 2.0 * am) / J + (c0 - cf - am * am / J) / (-am)
        cands += [durations_acc1(f, x) for x in _roots2(-2.0 * am, -J * am * (K1 - Ta))]
        K2 = (aM - a0) / J - (c0 + aM * aM / J) / aM + (aM - am) / J + (cf + am * am / J) / am + (af - am) / J
        cands.append(durations_acc01(f, (Ta - K2) / (1.0 / aM - 1.0 / am)))
        t = durations_cruise(f)
        t[3] = Ta - (t[0] + t[1] + t[2] + t[4] + t[5] + t[6])
        cands.append(t)
        best = None
        for t in cands:
            ok, Tc = _valid(f, t)
            if not (ok[0] and abs(Tc[0] - T) <= 1e-9 * abs(T) + 1e-300):
                continue
            tc = [np.maximum(x, 0.0) for x in t]
            p = float(endpos(tc, f.v0, f.a0, J)[0])
            if best is None or p > best[1]:  # the farthest of the valid ones (there is one but for rounding)
                best = (np.array([float(x[0]) for x in tc]), p)
    if best is None:
        return None
    d = best[0][::-1] if bool(f.rev[0]) else best[0]
    return d, best[1]


def _frames(pd: float, v: float, a: float, vf: float, af: float, lim: Sequence[float]) -> tuple[Frame, Frame]:
    arr = lambda x: np.full(1, float(x))  # noqa: E731
    args = (arr(pd), arr(v), arr(a), arr(vf), arr(af), *map(arr, lim))
    return Frame.build(1.0, *args), Frame.build(-1.0, *args)


def _main_part(axis: Sequence[float]):
    """Brake of an axis and the boundary data of the rest: ``(brake (t0, t1, j0, j1), pd, v, a)``."""
    p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin = axis
    arr = lambda x: np.full(1, float(x))  # noqa: E731
    with np.errstate(all="ignore"):
        tb = brake(arr(v0), arr(a0), arr(J), arr(vmax), arr(vmin), arr(amax), arr(amin))
        pb, vb, ab = after_brake(arr(v0), arr(a0), tb[0], tb[1], tb[2])
    return tuple(float(x[0]) for x in tb), float(pf - p0 - pb[0]), float(vb[0]), float(ab[0])


def extremal_lens(axis: Sequence[float], T: float):
    """Extremal profiles ``U``, ``D`` of the main part lasting ``T - brake`` s and their end positions, or None."""
    (tb0, tb1, _, _), pd, v, a = _main_part(axis)
    Tm = T - tb0 - tb1
    if Tm < 0.0:
        return None
    up, down = _frames(pd, v, a, axis[4], axis[5], axis[6:])
    u = _extremal(up, Tm)
    d = _extremal(down, Tm)
    if u is None or d is None:
        return None
    return pd, u[0], u[1], d[0], -d[1]


def feasible_duration(axis: Sequence[float], T: float) -> bool:
    """Whether a profile of exactly ``T`` s takes this axis to its target within the bounds.

    ``axis`` is ``(p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min)``.
    """
    lens = extremal_lens(axis, T)
    if lens is None:
        return False
    pd, _, pu, _, pdn = lens
    scale = abs(pd) + abs(pu) + abs(pdn) + 1e-300
    return pdn - 1e-9 * scale <= pd <= pu + 1e-9 * scale


def candidate_durations(axis: Sequence[float]) -> np.ndarray:
    """Durations (s, sorted, brake included) at which an extremal profile of the axis ends on its target.

    The feasible durations are ``[T_min, inf)`` minus blocked intervals whose ends are among them.
    """
    (tb0, tb1, _, _), pd, v, a = _main_part(axis)
    out = []
    for f in _frames(pd, v, a, axis[4], axis[5], axis[6:]):
        out += _chain_roots(f)
    return np.sort(np.array(out)) + tb0 + tb1


def _chain_roots(f: Frame) -> list[float]:
    """Durations of every profile on the extremal chain of frame ``f`` (one row) that ends at ``pd``."""
    with np.errstate(all="ignore"):
        ch = _Chain(f)
        J, dc, Rb = float(f.J[0]), float(f.dc[0]), float(ch.Rb[0])
        ivs = [(float(ch.up_lo[0]), float(ch.up_hi[0]))] if ch.has_upper[0] else []
        if ch.has_lower[0]:
            ivs.append((float(ch.low_lo[0]), float(ch.low_hi[0])))
        inside = lambda x, fam: any(lo - 1e-12 * (abs(lo) + 1) <= x <= hi + 1e-12 * (abs(hi) + 1)  # noqa: E731
                                    for lo, hi in ivs) and ((abs(x) < Rb) if fam == "none" else (abs(x) >= Rb))
        cands = []
        qc, qd, qe = (float(c[0]) for c in f.poly_none())
        for tau in np.roots([1.0, 0.0, qc, qd, qe]):
            tau = tau.real if abs(tau.imag) <= 1e-9 * abs(tau) else None
            if tau is not None and tau > 0.0:
                a2 = 0.5 * (dc / tau - J * tau)
                if inside(a2, "none"):
                    cands.append(durations_none(f, np.full(1, tau)))
        if np.isfinite(f.aM[0]):
            for x in np.roots([1.0, *(float(c[0]) for c in f.poly_acc0())]):
                if abs(x.imag) <= 1e-9 * abs(x) and inside(x.real, "acc0"):
                    cands.append(durations_acc0(f, np.full(1, x.real)))
        if ch.has_p2[0]:
            w2, wsat, vM, c0 = float(ch.w2[0]), float(ch.wsat[0]), float(f.vM[0]), float(f.c0[0])
            for x in np.roots([1.0, *(float(c[0]) for c in f.poly_acc1())]):
                w = c0 + x.real ** 2 / J
                if abs(x.imag) <= 1e-9 * abs(x) and x.real >= 0.0 and w2 <= w <= min(wsat, vM):
                    cands.append(durations_acc1(f, np.full(1, x.real)))
            q2, q1, q0 = (float(c[0]) for c in f.poly_acc01())
            for w in np.roots([q2, q1, q0]):
                if abs(w.imag) <= 1e-9 * abs(w) and max(w2, wsat) <= w.real <= vM:
                    cands.append(durations_acc01(f, np.full(1, w.real)))
        if ch.has_cruise[0]:
            t = durations_cruise(f)
            if t[3][0] >= 0.0:
                cands.append(t)
        out = []
        for t in cands:
            ok, T = _valid(f, t)
            scale = abs(float(f.pd[0])) + float(T[0]) * (abs(float(f.v0[0])) + abs(float(f.vf[0])) + abs(float(f.c0[0])) +
                                                        abs(float(f.cf[0]))) + J * float(T[0]) ** 3 + 1e-300
            if ok[0] and abs(float(endpos([np.maximum(x, 0.0) for x in t], f.v0, f.a0, f.J)[0] - f.pd[0])) <= 1e-7 * scale:
                out.append(float(T[0]))
    return out
