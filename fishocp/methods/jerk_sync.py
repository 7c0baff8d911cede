"""Jerk-limited profiles of a prescribed duration, and several axes that finish together.

Prescribed duration
-------------------
The end positions reachable at exactly ``T`` with the target velocity and acceleration
form an interval ``[P_D(T), P_U(T)]``, reached by the extremal profiles ``D`` and ``U`` of
duration ``T`` (:mod:`~fishocp.methods.jerk_lens`).  If ``pf`` lies in the interval, the convex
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
from .jerk_families import UNIT_JERK
from .jerk_general import Profile, solve_general
from .jerk_lens import candidate_durations, extremal_lens, feasible_duration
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
    lens = extremal_lens((*prof.start, *prof.target, *lim), T)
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
    if not isinstance(mode, str) or mode not in ("time", "phase"):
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
