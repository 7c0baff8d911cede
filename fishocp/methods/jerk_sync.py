"""Jerk-limited profiles of a prescribed duration, and several axes that finish together.

Prescribed duration
-------------------
The end positions reachable at exactly ``T`` with the target velocity and acceleration
form an interval ``[P_D(T), P_U(T)]`` (the dynamics are linear and the bounds convex).  Its
ends are reached by the extremal profiles ``D`` and ``U`` of duration ``T``; along each
family the duration is monotone in the family parameter, so the parameter of a given ``T``
follows from a linear or quadratic equation.  If ``pf`` lies in the interval, the convex
blend ``theta U + (1 - theta) D`` lands on it exactly and respects every bound (the bounds
are convex); its jerk is ``theta j_U + (1 - theta) j_D`` on the merged switch grid, within
``[-J, J]``.  Durations for which ``pf`` is outside the interval are *blocked*; a resting
target is never blocked (the time-optimal move, then a hold, reaches it at any ``T``), and that
is the fallback where the blend is unavailable, but the blend comes first so that
time-synchronised axes move until the common end instead of arriving early.

Synchronisation
---------------
Time synchronisation gives every axis the smallest common duration that none has blocked;
the candidates are the largest minimum time and the ends of the blocked intervals (the
other durations at which an extremal profile ends exactly on the target: the roots of each
family's position polynomial on the extremal chain of :mod:`~fishocp.methods.jerk_chain`).
Phase synchronisation applies when every axis's boundary data ``(pf - p0, v0, a0, vf, af)``
is proportional to one direction: one scalar profile with the limits intersected along
that direction is scaled per axis, so all axes move along a straight line.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError

from .jerk_arcs import knots, sample_arcs
from .jerk_brake import after_brake, brake
from .jerk_chain import _Chain
from .jerk_families import (
    UNIT_JERK,
    Frame,
    durations_acc0,
    durations_acc01,
    durations_acc1,
    durations_cruise,
    durations_none,
    endpos,
)
from .jerk_general import Profile, solve_general
from .jerk_rest import Structure

__all__ = ["ArcProfile", "Synchronized", "minimum_duration", "synchronize", "feasible_duration", "candidate_durations"]


@dataclass(frozen=True, eq=False)
class ArcProfile:
    """A profile given by its arcs (any number; the jerk is constant on each, ``|j| <= jerk_max``).

    Returned by :func:`minimum_duration` and :func:`synchronize`; samples like
    :class:`~fishocp.methods.jerk_general.Profile`.

    Attributes
    ----------
    start, target : numpy.ndarray
        ``(3,)`` boundary states ``[p (m), v (m/s), a (m/s^2)]``.
    jerk_max, v_max, v_min, a_max, a_min : float
        Bounds.
    structure : Structure
        Family (``blend``, ``hold``, or the time-optimal family when the duration is the minimum).
    durations, jerks : numpy.ndarray
        Arc durations (s, all > 0) and jerks (m/s^3).
    blend : float
        Weight ``theta`` of the extremal ``U`` in a blended profile (1 otherwise).
    """

    start: np.ndarray
    target: np.ndarray
    jerk_max: float
    v_max: float
    v_min: float
    a_max: float
    a_min: float
    structure: Structure
    durations: np.ndarray
    jerks: np.ndarray
    blend: float = 1.0

    @property
    def final_time(self) -> float:
        """Duration, s."""
        return float(np.sum(self.durations))

    @property
    def switch_times(self) -> np.ndarray:
        """Interior switching instants, s."""
        return np.cumsum(self.durations)[:-1]

    def arcs(self) -> tuple[np.ndarray, np.ndarray]:
        """Arcs ``(durations, jerks)``."""
        return self.durations, self.jerks

    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """Arc boundary instants (s) and exactly propagated states ``(n_arcs + 1, 3)``."""
        return knots(self.durations, self.jerks, self.start)

    def evaluate(self, t: ArrayLike) -> np.ndarray:
        """``(n_t, 4)`` position, velocity, acceleration, jerk; the target state from ``final_time`` on."""
        return sample_arcs(self.durations, self.jerks, self.start, self.target, t)

    sample = evaluate


@dataclass(frozen=True, eq=False)
class Synchronized:
    """Result of :func:`synchronize`: one profile per axis, all lasting ``duration`` s.

    Attributes
    ----------
    duration : float
        The common duration, s.
    mode : str
        ``"time"`` or ``"phase"`` (the one used).
    profiles : tuple[ArcProfile, ...]
        One per axis, in the given order.
    message : str
        Why phase synchronisation fell back to time synchronisation (empty otherwise).
    """

    duration: float
    mode: str
    profiles: tuple[ArcProfile, ...]
    message: str = ""


# ---------------------------------------------------------------------------- extremal profiles of a given duration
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


def _lens(axis: Sequence[float], T: float):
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
    lens = _lens(axis, T)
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


# ---------------------------------------------------------------------------- prescribed duration
def _merge_blend(tu, ju, td, jd, theta):
    """Arcs of ``theta * U + (1 - theta) * D`` (same total duration) on the merged switch grid."""
    su = np.concatenate(([0.0], np.cumsum(tu)))
    sd = np.concatenate(([0.0], np.cumsum(td)))
    T = max(su[-1], sd[-1])
    grid = np.unique(np.concatenate((su, sd)))
    grid = grid[grid <= T]
    grid[-1] = T
    mids = 0.5 * (grid[:-1] + grid[1:])
    ku = np.clip(np.searchsorted(su, mids, side="right") - 1, 0, tu.size - 1)
    kd = np.clip(np.searchsorted(sd, mids, side="right") - 1, 0, td.size - 1)
    dur = np.diff(grid)
    jer = theta * ju[ku] + (1.0 - theta) * jd[kd]
    keep = dur > 0.0
    return dur[keep], jer[keep]


def _axis(p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min) -> tuple[float, ...]:
    v_min = -v_max if v_min is None else v_min
    a_min = -a_max if a_min is None else a_min
    return tuple(float(x) for x in (p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min))


def minimum_duration(p0: float, v0: float, a0: float, pf: float, vf: float, af: float, jerk_max: float,
                     v_max: float = math.inf, v_min: float | None = None, a_max: float = math.inf,
                     a_min: float | None = None, *, duration: float, names: dict | None = None) -> ArcProfile:
    """A profile from ``(p0, v0, a0)`` to ``(pf, vf, af)`` lasting exactly ``duration`` s.

    The time-optimal profile when ``duration`` is the minimum time; otherwise the blend of the
    two extremal profiles of that duration (``blend``, see the module docstring), which moves
    until ``duration``; for a resting target where no blend exists, the time-optimal move
    followed by a hold (``hold``).  A brake pre-phase, if
    the start needs one, comes first.

    Raises
    ------
    ProblemError
        Invalid input, ``duration`` shorter than the minimum time, or inside a blocked interval.
    """
    names = names or {}
    prof = solve_general(p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min, names=names)
    T = float(duration)
    dname = names.get("duration", "duration")
    if not math.isfinite(T):
        raise ProblemError(f"`{dname}` must be finite: got {duration!r}")
    tmin = prof.final_time
    if T < tmin * (1.0 - 1e-12):
        raise ProblemError(f"`{dname}` must be >= the minimum time {tmin!r} s: got {duration!r}")
    lim = (prof.jerk_max, prof.v_max, prof.v_min, prof.a_max, prof.a_min)
    base = dict(start=prof.start, target=prof.target, jerk_max=lim[0], v_max=lim[1], v_min=lim[2], a_max=lim[3],
                a_min=lim[4])
    braked = prof.brake_time > 0.0
    d, j = prof.arcs()
    if T <= tmin * (1.0 + 1e-12):
        return ArcProfile(**base, structure=prof.structure, durations=d, jerks=j)
    lens = _lens((*prof.start, *prof.target, *lim), T)
    if lens is not None:
        pd, tu, pu, td, pdn = lens
        scale = abs(pd) + abs(pu) + abs(pdn) + 1e-300
    if lens is None or not (pdn - 1e-9 * scale <= pd <= pu + 1e-9 * scale):
        if prof.target[1] == 0.0 and prof.target[2] == 0.0:  # a resting target is reached early and held
            return ArcProfile(**base, structure=Structure.BRAKE_HOLD if braked else Structure.HOLD,
                              durations=np.concatenate((d, [T - tmin])), jerks=np.concatenate((j, [0.0])))
        raise ProblemError(f"`{dname}` = {duration!r} s lies in a blocked interval of this axis: no profile of "
                           "that length reaches the target within the bounds")
    theta = 1.0 if pu == pdn else min(1.0, max(0.0, (pd - pdn) / (pu - pdn)))
    J = lim[0]
    dm, jm = _merge_blend(tu, J * UNIT_JERK, td, -J * UNIT_JERK, theta)
    nb = int(np.count_nonzero(prof.brake_durations > 0.0))
    return ArcProfile(**base, structure=Structure.BRAKE_BLEND if braked else Structure.BLEND,
                      durations=np.concatenate((d[:nb], dm)), jerks=np.concatenate((j[:nb], jm)), blend=theta)


# ---------------------------------------------------------------------------- synchronisation
def synchronize(axes: Sequence[Sequence[float | None]], mode: str = "time", min_duration: float = 0.0) -> Synchronized:
    """Profiles of several axes that all finish at the same time.

    Parameters
    ----------
    axes
        One ``(p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min)`` per axis
        (``v_min``/``a_min`` may be None: ``-v_max``/``-a_max``).
    mode
        ``"time"``: the common duration is the smallest one ``>=`` every axis's minimum time
        that no axis has blocked; each axis gets :func:`minimum_duration` of it.  ``"phase"``:
        when the boundary data of all axes are collinear, one scaled profile (straight-line
        motion); otherwise, or when that is slower, time synchronisation, and ``message`` says why.
    min_duration
        Lower bound of the common duration, s (Ruckig's ``minimum_duration``): the result is
        the smallest duration ``>= min_duration`` that every axis can realise.  A single axis
        with it is the shortest move of at least that duration.

    Raises
    ------
    ProblemError
        Invalid input or mode, or an axis without a profile.
    """
    if mode not in ("time", "phase"):
        raise ProblemError(f"`mode` must be 'time' or 'phase' (got {mode!r})")
    norm = []
    for i, ax in enumerate(axes):
        ax = list(ax)
        if len(ax) != 11:
            raise ProblemError(f"axis {i} needs 11 values (p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, "
                               f"a_min): got {len(ax)}")
        norm.append(_axis(*ax))
    if not norm:
        raise ProblemError("`axes` must hold at least one axis")
    tmins = []
    for i, ax in enumerate(norm):
        try:
            tmins.append(solve_general(*ax).final_time)
        except ProblemError as exc:
            raise ProblemError(f"axis {i}: {exc}") from exc
    t_lo = max(max(tmins), float(min_duration))
    cands = sorted({t_lo} | {float(t) for ax in norm for t in candidate_durations(ax) if t >= t_lo})
    common = next((t for t in cands if all(abs(t - tm) <= 1e-12 * t or feasible_duration(ax, t)
                                           for ax, tm in zip(norm, tmins))), None)
    if common is None:  # beyond the last candidate every axis is feasible: only rounding can get here
        raise ProblemError("no common duration found for the axes (a blocked interval could not be left)")
    message = ""
    if mode == "phase":
        ph = _phase_sync(norm)
        if ph is not None and ph.duration <= common * (1.0 + 1e-12) and ph.duration >= min_duration:
            return ph
        message = ("boundary states are not collinear: time synchronisation used" if ph is None else
                   f"phase synchronisation would take {ph.duration!r} s, shorter than the minimum duration "
                   f"{float(min_duration)!r} s: time synchronisation used" if ph.duration < min_duration else
                   f"phase synchronisation would take {ph.duration!r} s > {common!r} s: time synchronisation used")
    profiles = tuple(minimum_duration(*ax, duration=common) for ax in norm)
    return Synchronized(common, "time", profiles, message)


def _phase_sync(axes: list[tuple[float, ...]]) -> Synchronized | None:
    states = np.array([[ax[3] - ax[0], ax[1], ax[2], ax[4], ax[5]] for ax in axes])
    k = int(np.argmax(np.abs(states[:, 0]) + np.abs(states).sum(axis=1) * 1e-3))
    ref = states[k]
    rn = float(np.linalg.norm(ref))
    if rn == 0.0:
        return None
    d = states @ ref / (rn * rn)  # scale of each axis along the reference
    if np.max(np.abs(states - d[:, None] * ref[None, :])) > 1e-12 * np.max(np.abs(states)):
        return None
    # the scalar problem s: axis i moves d_i s; limits intersected along the direction
    Js, vhi, vlo, ahi, alo = math.inf, math.inf, -math.inf, math.inf, -math.inf
    for ax, di in zip(axes, d):
        if di == 0.0:
            continue
        J, vmax, vmin, amax, amin = ax[6:]
        Js = min(Js, J / abs(di))
        lo_v, hi_v = (vmin / di, vmax / di) if di > 0 else (vmax / di, vmin / di)
        lo_a, hi_a = (amin / di, amax / di) if di > 0 else (amax / di, amin / di)
        vhi, vlo, ahi, alo = min(vhi, hi_v), max(vlo, lo_v), min(ahi, hi_a), max(alo, lo_a)
    s: Profile = solve_general(0.0, ref[1], ref[2], ref[0], ref[3], ref[4], Js, vhi, vlo, ahi, alo)
    sd, sj = s.arcs()
    profiles = tuple(ArcProfile(np.array(ax[:3]), np.array(ax[3:6]), *ax[6:], structure=s.structure,
                                durations=sd.copy(), jerks=di * sj + 0.0) for ax, di in zip(axes, d))
    return Synchronized(s.final_time, "phase", profiles, "")
