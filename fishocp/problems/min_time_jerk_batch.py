"""Many minimum-time jerk problems at once: :meth:`MinTimeJerk.batch <fishocp.MinTimeJerk.batch>` (vectorised, no loop)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.parallel import resolve_workers
from fishocp.methods.jerk_families import UNIT_JERK
from fishocp.methods.jerk_general import float_range_reason, out_of_float_range, prepare, solve_prepared
from fishocp.methods.jerk_profiles import RANGE_FLAG, STRUCTURES, out_of_range, solve_batch

from .min_time_jerk_guess import QuinticGuess, RestGuess

__all__ = ["MinTimeBatch", "batch", "FIELD_NAMES", "RestGuess", "quintic_guess"]

FIELD_NAMES = {"p0": "start", "v0": "start_velocity", "a0": "start_acceleration", "pf": "target",
               "vf": "target_velocity", "af": "target_acceleration", "v_max": "velocity_max", "v_min": "velocity_min",
               "a_max": "acceleration_max", "a_min": "acceleration_min", "duration": "duration"}
"""The profile functions' field names -> :class:`~fishocp.MinTimeJerk`'s."""

_NAMES = np.array([s.value for s in STRUCTURES])


def quintic_guess(x0: np.ndarray, xf: np.ndarray, t_guess: float, jerk_max: float) -> QuinticGuess:
    """The guess of a move between moving states (see :class:`~fishocp.problems.min_time_jerk_guess.QuinticGuess`)."""
    return QuinticGuess(x0, xf, t_guess, jerk_max)


@dataclass(frozen=True, eq=False)
class MinTimeBatch:
    """Result of :meth:`MinTimeJerk.batch`.

    Attributes
    ----------
    final_time
        Minimum times, s, shape (n,) (NaN where ``ok`` is False).
    code
        Family index into :data:`~fishocp.methods.jerk_profiles.STRUCTURES`, shape (n,) int8;
        :attr:`structure` gives the names (built on access: an (n,) string array costs more to
        write than the profiles themselves).
    durations
        Phase durations ``[t1 .. t7]``, s, shape (n, 7); rest to rest ``[Tj, Ta, Tj, Tv, Tj, Ta, Tj]``.
    brake_durations
        The brake pre-phase before ``durations`` (jerk ``-+J``, then 0), s, shape (n, 2); zeros rest to rest.
    ok
        Whether the row has a profile, shape (n,) (all True unless ``on_error="mask"``).
    phase_jerks
        Jerk of each phase, m/s^3, shape (n, 7), or rest to rest the signed jerk bound, shape (n,)
        (see :attr:`jerks`).
    """

    final_time: np.ndarray
    code: np.ndarray
    durations: np.ndarray
    brake_durations: np.ndarray
    ok: np.ndarray
    phase_jerks: np.ndarray

    @property
    def structure(self) -> np.ndarray:
        """Profile names (``"bang-bang"``, ``"bang-off-bang"``, ``"brake, bang-bang-acc-end"``, ...), shape (n,)."""
        return _NAMES[self.code]

    @property
    def jerks(self) -> np.ndarray:
        """Jerk of each phase, m/s^3, shape (n, 7)."""
        if self.phase_jerks.ndim == 2:
            return self.phase_jerks
        return self.phase_jerks[:, None] * UNIT_JERK + 0.0

    def __len__(self) -> int:
        return int(self.final_time.size)


def _as_float(named: dict[str, Any]) -> list[np.ndarray]:
    arrays = []
    for name, value in named.items():
        try:
            arrays.append(np.asarray(value, dtype=float))
        except (TypeError, ValueError, OverflowError) as exc:
            raise ProblemError(f"`{name}` must be a number or an array of numbers ({exc})") from exc
    return arrays


def _check_rest(s: np.ndarray, g: np.ndarray, j: np.ndarray, v: np.ndarray, a: np.ndarray) -> None:
    """The rules of a rest-to-rest batch, in order; raises naming the field and the first offending index."""
    for name, arr, rule, bad in (
        ("start", s, "finite", ~np.isfinite(s)),
        ("target", g, "finite", ~np.isfinite(g)),
        ("jerk_max", j, "finite and > 0", ~(np.isfinite(j) & (j > 0))),
        ("velocity_max", v, "> 0 (inf allowed)", ~(v > 0)),
        ("acceleration_max", a, "> 0 (inf allowed)", ~(a > 0)),
        ("target", g, "different from start", g == s),
    ):
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ProblemError(f"`{name}` must be {rule} (index {i}: got {arr[i]!r})")


def _out_of_range(on_error: str, s: np.ndarray, g: np.ndarray, j: np.ndarray, v: np.ndarray, a: np.ndarray,
                  final_time: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """Rest-to-rest rows out of the float64 range (:func:`~fishocp.methods.jerk_profiles.out_of_range`): raises
    naming the first (``on_error="raise"``), else masks them (``ok`` False, NaN times).  Returns ``ok``."""
    ok = ~out_of_range(s, g, j, final_time)
    bad = np.flatnonzero(~ok)
    if bad.size == 0:  # the kernel's test is a little wider than the exact one
        return ok
    if on_error == "raise":
        i = int(bad[0])
        reason = float_range_reason(float(s[i]), float(g[i]), float(j[i]), float(v[i]), -float(v[i]), FIELD_NAMES)
        raise ProblemError(f"{reason or 'the closed form leaves the float64 range; rescale the units'} (index {i})")
    final_time[bad] = np.nan
    durations[bad] = np.nan
    return ok


def _broadcast(named: dict[str, Any]) -> list[np.ndarray]:
    """The inputs as flat float arrays of one length (copies); raises naming the shapes or the emptiness."""
    return [np.atleast_1d(x).ravel() for x in np.broadcast_arrays(*_broadcast_views(named))]


def _broadcast_views(named: dict[str, Any]) -> list[np.ndarray]:
    """The inputs as float arrays of at least one dimension that broadcast to one non-empty shape (no copies)."""
    given = _as_float(named)
    arrays = [np.atleast_1d(a) for a in given]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in zip(named, given))
        raise ProblemError(f"the inputs must broadcast to one shape (got {shapes})") from None
    if math.prod(shape) == 0:
        raise ProblemError("the inputs are empty: give at least one problem")
    return arrays


def batch(cls: type, start: ArrayLike, target: ArrayLike, jerk_max: ArrayLike, velocity_max: ArrayLike = math.inf,
          acceleration_max: ArrayLike = math.inf, *, start_velocity: ArrayLike = 0.0,
          start_acceleration: ArrayLike = 0.0, target_velocity: ArrayLike = 0.0, target_acceleration: ArrayLike = 0.0,
          velocity_min: ArrayLike | None = None, acceleration_min: ArrayLike | None = None,
          on_error: str = "raise", workers: int = 1) -> MinTimeBatch:
    """Closed-form final times and structures of many problems at once (vectorised, no loop per problem).

    The arguments are the fields of :class:`~fishocp.MinTimeJerk`, as arrays that broadcast
    against each other.  Validation is vectorised too and names the field and the first
    offending index.  Rest to rest with symmetric bounds (the defaults) this is the closed form
    of Eq. 5.33-5.37; otherwise the general solver of :mod:`fishocp.methods.jerk_general`.

    Parameters
    ----------
    on_error
        ``"raise"``: a problem without a profile raises; ``"mask"``: its row gets ``ok`` False.
    workers
        Threads that share the rows, ``-1`` for every available core (default 1).  The compiled
        kernels release the GIL and solve each row alone, so the result does not depend on
        ``workers``; batches of a few thousand rows or fewer run in one thread whatever is asked.
        Without the compiled kernels (an install without a C compiler) the numpy path runs in one
        thread.

    Returns
    -------
    MinTimeBatch
        ``final_time`` (n,), ``code`` (n,) and ``structure`` (n,) strings, ``durations`` (n, 7), ...

    Raises
    ------
    ProblemError
        Empty or mismatched inputs, a value breaking its rule (field and index named), a row
        whose start state equals its target state, a row without a profile.
    """
    if not isinstance(on_error, str) or on_error not in ("raise", "mask"):
        raise ProblemError(f"`on_error` must be 'raise' or 'mask' (got {on_error!r})")
    workers = resolve_workers(workers)
    moving = {"start_velocity": start_velocity, "start_acceleration": start_acceleration,
              "target_velocity": target_velocity, "target_acceleration": target_acceleration}
    simple = (velocity_min is None and acceleration_min is None
              and all(isinstance(v, (int, float)) and v == 0 for v in moving.values()))
    if simple:
        rest = {"start": start, "target": target, "jerk_max": jerk_max, "velocity_max": velocity_max,
                "acceleration_max": acceleration_max}
        s, g, j, v, a = arrays = _as_float(rest)
        try:
            n = math.prod(np.broadcast_shapes(*(x.shape for x in arrays)))
        except ValueError:
            n = 0
        if n == 0:
            _broadcast(rest)  # raises, naming the shapes or the emptiness
        # the solver checks the rules in its pass over the rows (broadcast scalars stay scalars); only a
        # batch that breaks one is checked again, rule by rule, to name the field and the first bad index
        final_time, code, durations, phase_jerk, flags = solve_batch(s, g, j, a, v, checks=True, workers=workers)
        if flags & ~RANGE_FLAG:
            _check_rest(*_broadcast(rest))
        ok = np.ones(n, dtype=bool)
        if flags & RANGE_FLAG:  # magnitudes whose closed form leaves float64 (Eq. 5.33: D / 2J under- or overflows)
            ok = _out_of_range(on_error, *_broadcast(rest), final_time, durations)
        return MinTimeBatch(final_time=final_time, code=code, durations=durations,
                            brake_durations=np.zeros((n, 2)), ok=ok, phase_jerks=phase_jerk)
    # a symmetric lower bound mirrors the upper one, checked first: a malformed bound is named as itself
    if velocity_min is None:
        velocity_min = -_broadcast_views({"velocity_max": velocity_max})[0]
    if acceleration_min is None:
        acceleration_min = -_broadcast_views({"acceleration_max": acceleration_max})[0]
    named = {"start": start, "start_velocity": start_velocity, "start_acceleration": start_acceleration,
             "target": target, "target_velocity": target_velocity, "target_acceleration": target_acceleration,
             "jerk_max": jerk_max, "velocity_max": velocity_max, "velocity_min": velocity_min,
             "acceleration_max": acceleration_max, "acceleration_min": acceleration_min}
    shape, flat = prepare(*_broadcast_views(named), names=FIELD_NAMES)
    out = out_of_float_range(flat[0], flat[3], flat[6], flat[7], flat[8])
    if out.any() and on_error == "raise":  # no profile can be written in float64 (named as MinTimeJerk names it)
        i = int(np.flatnonzero(out)[0])
        reason = float_range_reason(*(float(flat[k][i]) for k in (0, 3, 6, 7, 8)), FIELD_NAMES)
        raise ProblemError(f"{reason} (index {i})")
    same = (flat[0] == flat[3]) & (flat[1] == flat[4]) & (flat[2] == flat[5])
    if same.any():
        i = int(np.flatnonzero(same)[0])
        raise ProblemError(f"`target` must differ from `start` in position, velocity or acceleration (index {i}: "
                           f"both {flat[0][i]!r}, {flat[1][i]!r}, {flat[2][i]!r})")
    final_time, code, durations, jerks, brake_durations, _, ok = solve_prepared(shape, flat, on_error=on_error,
                                                                                names=FIELD_NAMES, workers=workers)
    if out.any():  # masked: their numbers are not those of a profile
        ok &= ~out
        final_time[out] = np.nan
        durations[out] = np.nan
    return MinTimeBatch(final_time=final_time, code=code, durations=durations, brake_durations=brake_durations,
                        ok=ok, phase_jerks=jerks)
