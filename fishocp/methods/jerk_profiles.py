"""Closed-form minimum-time jerk-limited profiles; the entry point for every profile of Eq. 5.25-5.37.

Rest to rest (this module): the plant is ``p' = v, v' = a, a' = j`` with ``|j| <= J``,
``|a| <= A`` and ``|v| <= V`` (``A`` and ``V`` may be ``inf``), moved from ``p0`` at rest to
``p1`` at rest (dissertation Eqs. 5.25 and 5.33-5.37).  The optimal profile is symmetric and
is described by three phase lengths: the jerk phase ``Tj``, the constant-acceleration
plateau ``Ta >= 0`` and the cruise ``Tv >= 0``, laid out as ``[Tj, Ta, Tj, Tv, Tj, Ta, Tj]``
with jerks ``[+J, 0, -J, 0, -J, 0, +J]`` (signs flipped when ``p1 < p0``).  Every formula is
explicit: no iteration and no root-finding loop.

General boundary states and asymmetric bounds (:func:`solve_general`,
:func:`solve_general_batch`), prescribed durations (:func:`minimum_duration`) and several
synchronised axes (:func:`synchronize`) live in :mod:`~fishocp.methods.jerk_general`,
:mod:`~fishocp.methods.jerk_chain` and :mod:`~fishocp.methods.jerk_sync` and are re-exported
here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.parallel import run_ranges

from .jerk_arcs import knots, sample_arcs
from .jerk_arcs import propagate as _propagate  # noqa: F401  (the former name of the step)
from .jerk_range import out_of_float_range
from .jerk_rest import _SLOT_JERK, _STRUCTURES, _TOUCH, STRUCTURES, Structure, _phase_times

__all__ = ["Structure", "STRUCTURES", "JerkProfile", "solve_profile", "solve_batch",
           "Profile", "GeneralBatch", "solve_general", "solve_general_batch",
           "ArcProfile", "Synchronized", "minimum_duration", "synchronize"]


@dataclass(frozen=True, eq=False)
class JerkProfile:
    """One rest-to-rest profile: arcs of constant jerk.

    Attributes
    ----------
    start, target : float
        Initial and final position, m (both at rest).
    jerk_max, acceleration_max, velocity_max : float
        Bounds ``J`` (m/s^3), ``A`` (m/s^2) and ``V`` (m/s); ``A`` and ``V`` may be ``inf``.
    structure : Structure
        Switching structure.
    durations : numpy.ndarray
        ``(n_arcs,)`` arc durations, s, all ``> 0`` (read-only).
    jerks : numpy.ndarray
        ``(n_arcs,)`` signed jerk on each arc, m/s^3 (read-only).
    """

    start: float
    target: float
    jerk_max: float
    acceleration_max: float
    velocity_max: float
    structure: Structure
    durations: np.ndarray
    jerks: np.ndarray

    @property
    def final_time(self) -> float:
        """Minimum transfer time ``T``, s (sum of the arc durations)."""
        return float(np.sum(self.durations))

    @property
    def switch_times(self) -> np.ndarray:
        """Interior switching instants, s, shape ``(n_arcs - 1,)``."""
        return np.cumsum(self.durations)[:-1]

    @property
    def _direction(self) -> float:
        return 1.0 if self.target > self.start else -1.0

    @property
    def peak_acceleration(self) -> float:
        """Signed acceleration on the first plateau (or at the first switch), m/s^2."""
        return self._direction * self.jerk_max * float(self.durations[0])

    @property
    def peak_velocity(self) -> float:
        """Signed velocity at mid-manoeuvre, ``J Tj (Tj + Ta)``, m/s."""
        tj = float(self.durations[0])
        ta = float(self.durations[1]) if self.structure in _HAS_PLATEAU else 0.0
        return self._direction * self.jerk_max * tj * (tj + ta)

    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """States at the arc boundaries, propagated exactly arc by arc.

        Returns
        -------
        times : numpy.ndarray
            ``(n_arcs + 1,)`` boundary instants, s, from 0 to ``final_time``.
        states : numpy.ndarray
            ``(n_arcs + 1, 3)`` columns position (m), velocity (m/s), acceleration (m/s^2).
        """
        return knots(self.durations, self.jerks, (self.start, 0.0, 0.0))

    def evaluate(self, t: ArrayLike) -> np.ndarray:
        """Exact piecewise-polynomial trajectory.

        Parameters
        ----------
        t : array_like
            Times, s (any shape; flattened).  Before 0 the robot is at ``start``
            at rest; from ``final_time`` on exactly at ``target`` at rest (the jerk is 0
            outside ``[0, final_time)``).  A switch instant belongs to the arc that
            starts there; the time inside an arc is clamped to the arc.

        Returns
        -------
        numpy.ndarray
            ``(n_t, 4)`` columns position (m), velocity (m/s), acceleration (m/s^2), jerk (m/s^3).
        """
        return sample_arcs(self.durations, self.jerks, (self.start, 0.0, 0.0), (self.target, 0.0, 0.0), t)

    sample = evaluate


_HAS_PLATEAU = (Structure.BANG_BANG_ACC, Structure.BANG_OFF_BANG_ACC)


def _check_bound(name: str, value: float, *, allow_inf: bool) -> float:
    v = float(value)
    if not v > 0.0 or (math.isinf(v) and not allow_inf):  # ``not >`` also rejects NaN
        kind = "> 0" if allow_inf else "finite and > 0"
        raise ProblemError(f"`{name}` must be {kind} (got {value!r})")
    return v


def solve_profile(
    start: float,
    target: float,
    jerk_max: float,
    acceleration_max: float = math.inf,
    velocity_max: float = math.inf,
) -> JerkProfile:
    """Minimum-time rest-to-rest profile from ``start`` to ``target``.

    Parameters
    ----------
    start, target : float
        Initial and final position, m; finite and different.
    jerk_max : float
        Jerk bound ``J``, m/s^3; finite, ``> 0``.
    acceleration_max : float, optional
        Acceleration bound ``A``, m/s^2; ``> 0``, ``inf`` (default) for none.
    velocity_max : float, optional
        Velocity bound ``V``, m/s; ``> 0``, ``inf`` (default) for none.

    Returns
    -------
    JerkProfile
        The profile; the two middle ``-J`` arcs are merged when no cruise separates them.

    Raises
    ------
    ProblemError
        If ``start == target``, a position is not finite, or a bound is NaN or ``<= 0``.
    """
    p0, p1 = float(start), float(target)
    if not (math.isfinite(p0) and math.isfinite(p1)):
        raise ProblemError(f"`start` and `target` must be finite (got {start!r}, {target!r})")
    if p0 == p1:
        raise ProblemError(f"`target` must differ from `start` (both {start!r})")
    jm = _check_bound("jerk_max", jerk_max, allow_inf=False)
    am = _check_bound("acceleration_max", acceleration_max, allow_inf=True)
    vm = _check_bound("velocity_max", velocity_max, allow_inf=True)

    tj, ta, tv = (float(x) for x in _phase_times(*(np.float64(x) for x in (abs(p1 - p0), jm, am, vm))))
    structure = _STRUCTURES[int(tv > 0.0) + 2 * int(ta > 0.0)]
    if tv > 0.0:
        slots, unit = np.array([tj, ta, tj, tv, tj, ta, tj]), _SLOT_JERK
    else:  # no cruise: the two middle -J arcs form one arc of 2 Tj
        slots, unit = np.array([tj, ta, 2.0 * tj, ta, tj]), np.array([1.0, 0.0, -1.0, 0.0, 1.0])
    keep = (unit != 0.0) | (slots > 0.0)  # drop the empty plateaus
    sign = 1.0 if p1 > p0 else -1.0
    durations = slots[keep]
    jerks = sign * jm * unit[keep] + 0.0  # + 0.0 turns -0.0 into 0.0
    durations.setflags(write=False)
    jerks.setflags(write=False)
    return JerkProfile(p0, p1, jm, am, vm, structure, durations, jerks)


# Rows per block of :func:`solve_batch`.  A block's slices of the inputs and outputs and
# its work arrays (~1.2 MB together) stay in a core's L2 cache, so the ~25 elementwise
# passes over it run at cache speed instead of streaming every temporary through main
# memory; the Python-level loop costs ~2 ms per 10^6 rows.
_BLOCK = 8192

try:  # the compiled kernel, built by the package's install; the numpy path below gives the same numbers
    from ._jerk_rest_c import cbrt_arg as _cbrt_arg
    from ._jerk_rest_c import rest_batch as _rest_kernel
except ImportError:  # pragma: no cover - a build without a C compiler
    _rest_kernel = _cbrt_arg = None

KERNEL_FLAGS = ("start/target not finite", "jerk_max not finite and > 0", "acceleration_max not > 0",
                "velocity_max not > 0", "target == start", "out of the float64 range (see out_of_range)")
"""Meaning of the bits of the ``flags`` :func:`solve_batch` returns with ``checks=True``."""


def solve_batch(
    start: ArrayLike,
    target: ArrayLike,
    jerk_max: ArrayLike,
    acceleration_max: ArrayLike = math.inf,
    velocity_max: ArrayLike = math.inf,
    *,
    checks: bool = False,
    compiled: bool | None = None,
    workers: int = 1,
) -> tuple[np.ndarray, ...]:
    """Vectorised :func:`solve_profile` for many instances (no Python loop per instance).

    The inputs are broadcast together and flattened to ``n`` instances.  Nothing is
    validated: callers check the bounds (finite ``J > 0``, ``A, V > 0``) first.  A
    row with ``start == target`` gets ``final_time`` 0, code 0 and zero durations.

    The rows are processed in blocks of a few thousand.  With the compiled kernel
    (``fishocp.methods._jerk_rest_c``, built by the package's install) each block is one pass
    in C after numpy's cube root; without it, numpy with preallocated work arrays: a block
    whose acceleration bounds are all ``inf`` (the buoyancy device has none) skips the
    plateau formulas, which cannot apply there, and any other block is evaluated by the same
    expressions as :func:`solve_profile`.  Every path gives bit for bit the numbers of
    evaluating those expressions on the whole batch.

    Parameters
    ----------
    start, target : array_like
        Initial and final positions, m.
    jerk_max : array_like
        Jerk bounds ``J``, m/s^3.
    acceleration_max, velocity_max : array_like, optional
        Bounds ``A`` (m/s^2) and ``V`` (m/s); ``inf`` (default) for none.
    checks : bool, optional
        Also return the signed jerks and the rule flags (see Returns).
    compiled : bool or None, optional
        ``None`` (default): the compiled kernel when it is built; ``False``: the numpy path;
        ``True``: the kernel (``ImportError`` when it is not built).
    workers : int, optional
        Threads sharing the compiled kernel's blocks (it releases the GIL; the numbers do not
        depend on the split).  The numpy path runs in one thread.

    Returns
    -------
    final_time : numpy.ndarray
        ``(n,)`` minimum transfer times, s.
    structure_code : numpy.ndarray
        ``(n,)`` int8 index into ``list(Structure)``.
    durations : numpy.ndarray
        ``(n, 7)`` slot lengths ``[Tj, Ta, Tj, Tv, Tj, Ta, Tj]``, s; the slot jerks are
        ``[+J, 0, -J, 0, -J, 0, +J]`` times ``sign(target - start)``.
    phase_jerk : numpy.ndarray
        Only with ``checks``: ``(n,)`` ``copysign(J, target - start)``, m/s^3.
    flags : int
        Only with ``checks``: bit ``k`` set when some row breaks the rule
        :data:`KERNEL_FLAGS` ``[k]`` (0: every row is valid and moves).
    """
    if compiled and _rest_kernel is None:
        raise ImportError("the compiled kernel fishocp.methods._jerk_rest_c is not built")
    arrays = [np.asarray(x, dtype=float) for x in (start, target, jerk_max, acceleration_max, velocity_max)]
    shape = np.broadcast_shapes(*(a.shape for a in arrays))
    n = math.prod(shape)
    final_time = np.empty(n)
    code = np.empty(n, dtype=np.int8)
    durations = np.empty((n, 7))
    if _rest_kernel is not None and compiled is not False and n > 0:
        phase_jerk = np.empty(n)
        flags = _kernel_batch(arrays, shape, n, final_time, code, durations, phase_jerk, workers)
        return (final_time, code, durations, phase_jerk, flags) if checks else (final_time, code, durations)
    # Broadcast views, not copies: a scalar bound stays a stride-0 array.
    p0, p1, jm, am, vm = (np.broadcast_to(a, shape).reshape(n) for a in arrays)
    size = min(_BLOCK, n)
    work = [np.empty(size) for _ in range(5)]
    mask = np.empty(size, dtype=bool)
    # An infinite bound gives inf/nan in intermediate values that are never selected.
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for lo in range(0, n, _BLOCK):
            hi = min(lo + _BLOCK, n)
            if hi - lo != size:  # the last, shorter block
                size = hi - lo
                work, mask = [w[:size] for w in work], mask[:size]
            rows = slice(lo, hi)
            _solve_block(p0[rows], p1[rows], jm[rows], am[rows], vm[rows],
                         final_time[rows], code[rows], durations[rows], work, mask)
    if not checks:
        return final_time, code, durations
    phase_jerk = np.copysign(np.broadcast_to(arrays[2], shape).reshape(n), p1 - p0)
    return final_time, code, durations, phase_jerk, _flags(p0, p1, jm, am, vm, final_time)


RANGE_FLAG = 1 << 5
"""The bit of :data:`KERNEL_FLAGS` set when some row may be out of the float64 range (:func:`out_of_range`)."""


def out_of_range(start: np.ndarray, target: np.ndarray, jerk_max: np.ndarray, final_time: np.ndarray) -> np.ndarray:
    """Moving rows whose closed form leaves the float64 range: a final time not in ``(0, inf)``, or a
    move :func:`~fishocp.methods.jerk_range.out_of_float_range` refuses (no velocity bound counted: the
    kernel's own final time shows an overflowing cruise).  Boolean, the broadcast shape of the inputs."""
    with np.errstate(all="ignore"):
        moving = np.abs(target - start) > 0.0
        return moving & (~((final_time > 0.0) & (final_time < math.inf))
                         | out_of_float_range(start, target, jerk_max, math.inf, -math.inf))


def _flags(p0, p1, jm, am, vm, final_time) -> int:
    """The rule flags of :func:`solve_batch` (numpy path)."""
    with np.errstate(invalid="ignore"):
        bad = (not (np.isfinite(p0).all() and np.isfinite(p1).all()), not (np.isfinite(jm) & (jm > 0.0)).all(),
               not (am > 0.0).all(), not (vm > 0.0).all(), bool((p1 == p0).any()),
               bool(out_of_range(p0, p1, jm, final_time).any()))
    return sum(int(b) << k for k, b in enumerate(bad))


def _kernel_batch(arrays, shape, n, final_time, code, durations, phase_jerk, workers: int = 1) -> int:
    """:func:`solve_batch` through the compiled kernel, block by block (the blocks shared by
    ``workers`` threads); returns the rule flags."""
    flat = []
    for a in arrays:
        if a.size == 1:  # a scalar: the kernel broadcasts it
            flat.append(np.ascontiguousarray(a).reshape(1))
        elif a.shape == shape:
            flat.append(np.ascontiguousarray(a).reshape(n))
        else:  # a partial broadcast: materialised
            flat.append(np.ascontiguousarray(np.broadcast_to(a, shape)).reshape(n))
    p0, p1, jm, am, vm = flat
    part = lambda x, rows: x if x.size == 1 else x[rows]  # noqa: E731

    def blocks(first: int, last: int) -> int:
        size = min(_BLOCK, last - first)
        tj = np.empty(size)
        flags = 0
        for lo in range(first, last, _BLOCK):
            hi = min(lo + _BLOCK, last)
            if hi - lo != size:
                size = hi - lo
                tj = tj[:size]
            rows = slice(lo, hi)
            a0, a1, aj = part(p0, rows), part(p1, rows), part(jm, rows)
            # tj_free = cbrt(D / 2J) by numpy's own cube root (it may be a SIMD one that differs from
            # the C library's in the last bits), so that the kernel's numbers are the numpy path's
            _cbrt_arg(a0, a1, aj, tj)
            np.cbrt(tj, out=tj)
            flags |= _rest_kernel(a0, a1, aj, part(am, rows), part(vm, rows), tj, final_time[rows], code[rows],
                                  durations[rows], phase_jerk[rows])
        return flags

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # ranges of whole blocks, so that a split changes no block boundary the numbers could depend on
        per = -(-n // _BLOCK)
        parts = run_ranges(lambda b0, b1: blocks(b0 * _BLOCK, min(b1 * _BLOCK, n)), per, workers, min_rows=4)
    out = 0
    for flags in parts:
        out |= flags
    return out


def _solve_block(
    p0: np.ndarray, p1: np.ndarray, jm: np.ndarray, am: np.ndarray, vm: np.ndarray,
    final_time: np.ndarray, code: np.ndarray, durations: np.ndarray,
    work: list[np.ndarray], mask: np.ndarray,
) -> None:
    """One block of :func:`solve_batch`, written into the output slices."""
    dist, tj, tj_vel, d_vel, tmp = work
    np.subtract(p1, p0, out=dist)
    np.abs(dist, out=dist)
    if np.less(am, np.inf, out=mask).any():
        # Some acceleration bound is finite: every formula of _phase_times is needed.
        tj_, ta, tv = _phase_times(dist, jm, am, vm)
        np.multiply(tj_, 4.0, out=final_time)
        final_time += 2.0 * ta
        final_time += tv
        code[...] = (tv > 0.0) + 2 * (ta > 0.0)
        np.stack((tj_, ta, tj_, tv, tj_, ta, tj_), axis=1, out=durations)
        return
    # A = inf (or NaN) throughout: in _phase_times the plateau branch is never taken
    # (d_acc = inf) and reaching V never needs a plateau, so Ta = 0 and the cruise test
    # uses tj_vel = sqrt(V / J).  The operations below are those of _phase_times for
    # this case, in the same order, hence the same roundings (the test suite checks
    # equality with _phase_times on the whole batch).
    cruise = mask
    np.divide(vm, jm, out=tj_vel)
    np.sqrt(tj_vel, out=tj_vel)
    np.multiply(tj_vel, 2.0, out=d_vel)
    np.multiply(vm, d_vel, out=d_vel)  # d_vel = V (2 tj_vel + 0)
    np.multiply(d_vel, _TOUCH, out=tmp)
    np.greater(dist, tmp, out=cruise)
    np.multiply(jm, 2.0, out=tj)
    np.divide(dist, tj, out=tj)
    np.cbrt(tj, out=tj)  # tj_free = (D / 2J)^(1/3)
    np.putmask(tj, cruise, tj_vel)
    # Tv = (D - d_vel) / V on cruising rows, else +0.0, without np.where.  On cruising
    # rows the quotient is > 0 and passes unchanged.  Off them it is tiny (within the
    # touch margin), <= 0, or NaN (V = inf), never +inf (that needs D = inf, which
    # cruises): fmax makes it finite, the mask product makes it +-0.0, and + 0.0 gives +0.0.
    tv = tmp
    np.subtract(dist, d_vel, out=tv)
    np.divide(tv, vm, out=tv)
    np.fmax(tv, 0.0, out=tv)
    np.multiply(tv, cruise, out=tv)
    tv += 0.0
    np.multiply(tj, 4.0, out=final_time)  # 4 Tj + 2 Ta + Tv with Ta = 0
    final_time += tv
    np.greater(tv, 0.0, out=code.view(np.bool_))
    durations[:, 0] = tj
    durations[:, 1] = 0.0
    durations[:, 2] = tj
    durations[:, 3] = tv
    durations[:, 4] = tj
    durations[:, 5] = 0.0
    durations[:, 6] = tj


# General states, prescribed durations and synchronisation (imported last: they build on the closed form above).
from .jerk_general import GeneralBatch, Profile, solve_general, solve_general_batch  # noqa: E402
from .jerk_sync import ArcProfile, Synchronized, minimum_duration, synchronize  # noqa: E402
