"""Time-optimal jerk-limited profiles between arbitrary states, asymmetric bounds (generalises Eq. 5.25-5.37).

From ``(p0, v0, a0)`` to ``(pf, vf, af)`` with ``|j| <= J``, ``v_min <= v <= v_max`` and
``a_min <= a <= a_max`` (``v_min < 0 < v_max``, ``a_min < 0 < a_max``; velocity and
acceleration bounds may be infinite).  A start outside the bounds, or one that cannot avoid
leaving them (an acceleration that will push the velocity past a bound), first gets a *brake*
pre-phase of at most two arcs that brings it back as fast as the jerk allows; the rest is
the time-optimal profile of :mod:`~fishocp.methods.jerk_chain`.  Rest-to-rest rows with
symmetric bounds use the closed form of :mod:`~fishocp.methods.jerk_profiles` (identical
numbers).  This module validates the inputs and builds the results; the rows are solved by
:mod:`~fishocp.methods.jerk_rows` (compiled, or numpy).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError

from .jerk_arcs import Snap, knots, sample_arcs, sample_instants, sample_rows
from .jerk_range import _PLAIN, float_range_reason, out_of_float_range
from .jerk_rest import STRUCTURES, Structure
from .jerk_rows import _KIND_REST, _KIND_REST_TO_REST, solve_rows

try:  # one row through the compiled kernel (the numbers of solve_rows)
    from ._jerk_general_c import solve_one as _solve_one
except ImportError:  # pragma: no cover - a build without a C compiler
    _solve_one = None

__all__ = ["Profile", "GeneralBatch", "solve_general", "solve_general_batch", "solve_prepared", "FIELDS", "float_range_reason", "out_of_float_range",
           "target_reachable"]

FIELDS = ("p0", "v0", "a0", "pf", "vf", "af", "jerk_max", "v_max", "v_min", "a_max", "a_min")
"""Names of the inputs, as error messages name them (callers may map them to their own names)."""

"""Scalar types the one-row paths take as they are (anything else goes through numpy)."""
_FEW_INSTANTS = 16
"""Up to this many instants, :meth:`Profile.evaluate` samples on Python floats."""


def _fail(name: str, rule: str, arr: np.ndarray, bad: np.ndarray, scalar: bool, names: dict) -> None:
    i = int(np.flatnonzero(bad)[0])
    where = "" if scalar else f" (index {i})"
    raise ProblemError(f"`{names.get(name, name)}` must be {rule}{where}: got {float(arr[i])!r}")


def prepare(p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min, names: dict | None = None):
    """Broadcast, flatten and validate the inputs; returns ``(shape, [11 flat arrays])``.

    ``v_min``/``a_min`` of None mean ``-v_max``/``-a_max``.  ``names`` maps the field names of
    :data:`FIELDS` to the caller's for the messages.

    Raises
    ------
    ProblemError
        A value breaks its rule: names the field, the first bad index and the value.
    """
    names = names or {}
    raw = (p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min)
    arrays = []
    for k, (name, x) in enumerate(zip(FIELDS, raw)):
        if x is None and k in (8, 10):  # the symmetric lower bound: the mirror of the upper one
            arrays.append(-arrays[k - 1])
            continue
        try:
            arrays.append(np.asarray(x, dtype=float))
        except (TypeError, ValueError, OverflowError) as exc:
            raise ProblemError(f"`{names.get(name, name)}` must be a number or an array of numbers ({exc})") from exc
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError as exc:
        raise ProblemError(f"the inputs must broadcast to one shape (got {[a.shape for a in arrays]})") from exc
    n = math.prod(shape)
    if n == 0:
        raise ProblemError("the inputs are empty: give at least one instance")
    flat = [a.reshape(n) if a.shape == shape else np.broadcast_to(a, shape).reshape(n) for a in arrays]
    scalar = shape == ()
    fin = np.isfinite
    for name, arr in zip(FIELDS[:6], flat[:6]):
        good = fin(arr)
        if not good.all():
            _fail(name, "finite", arr, ~good, scalar, names)
    J, vmax, vmin, amax, amin = flat[6:]
    vf, af = flat[4], flat[5]
    for name, arr, rule, good in (
        ("jerk_max", J, "finite and > 0", fin(J) & (J > 0.0)),
        ("v_max", vmax, "> 0 (inf allowed)", vmax > 0.0),
        ("v_min", vmin, "< 0 (-inf allowed)", vmin < 0.0),
        ("a_max", amax, "> 0 (inf allowed)", amax > 0.0),
        ("a_min", amin, "< 0 (-inf allowed)", amin < 0.0),
        ("vf", vf, "within [v_min, v_max]", (vf <= vmax) & (vf >= vmin)),
        ("af", af, "within [a_min, a_max]", (af <= amax) & (af >= amin)),
    ):
        if not good.all():
            _fail(name, rule, arr, ~good, scalar, names)
    return shape, flat


def target_reachable(vf, af, J, vmax, vmin) -> np.ndarray | bool:
    """Whether ``(vf, af)`` can be arrived at from inside the velocity bounds (elementwise; a
    ``bool`` for five Python floats).

    Arriving with ``af > 0`` means the velocity was lower just before: at least
    ``vf - af^2/2J`` had to be passed; with ``af < 0`` at most ``vf + af^2/2J``.
    """
    if all(type(x) is float for x in (vf, af, J, vmax, vmin)):  # one problem: the same operations on floats
        e = af * af / (2.0 * J)
        tol = 1e-12 * (abs(vf) + e + (vmax if math.isfinite(vmax) else 0.0) - (vmin if math.isfinite(vmin) else 0.0))
        return not ((af > 0.0 and vf - e < vmin - tol) or (af < 0.0 and vf + e > vmax + tol))
    with np.errstate(invalid="ignore"):
        e = af * af / (2.0 * J)
        tol = 1e-12 * (np.abs(vf) + e + np.where(np.isfinite(vmax), vmax, 0.0) - np.where(np.isfinite(vmin), vmin, 0.0))
        return ~(((af > 0.0) & (vf - e < vmin - tol)) | ((af < 0.0) & (vf + e > vmax + tol)))


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class Profile:
    """A time-optimal profile between arbitrary states: optional brake arcs, then seven phases.

    Attributes
    ----------
    start, target : numpy.ndarray
        ``(3,)`` states ``[p (m), v (m/s), a (m/s^2)]`` at 0 and at ``final_time``.
    jerk_max, v_max, v_min, a_max, a_min : float
        Bounds (m/s^3, m/s, m/s^2).
    structure : Structure
        Family.
    durations, jerks : numpy.ndarray
        ``(7,)`` phases ``t1 .. t7`` (s; zero-length phases kept, so slot ``k`` is phase ``k``)
        and their jerks (m/s^3).
    brake_durations, brake_jerks : numpy.ndarray
        ``(2,)`` brake pre-phase (zeros when there is none).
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
    brake_durations: np.ndarray = field(default_factory=lambda: np.zeros(2))
    brake_jerks: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @classmethod
    def _of(cls, *values) -> Profile:
        """A profile of all twelve fields in order, without the dataclass's per-field frozen setattr
        (the one-row fast path; the fields are the kernel's, already checked)."""
        prof = object.__new__(cls)
        prof.__dict__.update(zip(_PROFILE_FIELDS, values))
        return prof

    @property
    def final_time(self) -> float:
        """Duration, s (brake included)."""
        return float(np.sum(self.brake_durations) + np.sum(self.durations))

    @property
    def brake_time(self) -> float:
        """Duration of the brake pre-phase, s."""
        return float(np.sum(self.brake_durations))

    def arcs(self) -> tuple[np.ndarray, np.ndarray]:
        """Non-empty arcs ``(durations (s), jerks (m/s^3))``, brake first, in time order."""
        d, j, _ = self._arcs_snapped()
        return d, j

    @property
    def switch_times(self) -> np.ndarray:
        """Interior switching instants, s."""
        return np.cumsum(self.arcs()[0])[:-1]

    def _arcs_snapped(self) -> tuple[np.ndarray, np.ndarray, list[Snap]]:
        """Non-empty arcs and the exact state each plateau or cruise starts from."""
        return self._arc_data[:3]

    @cached_property
    def _arc_data(self) -> tuple:
        """``(durations, jerks, snaps, times, states)`` of the non-empty arcs, computed once (the
        profile is immutable): sampling reuses the knots instead of propagating them again."""
        s = 1.0 if self.jerks[0] > 0 or (self.jerks[0] == 0 and self.jerks[2] < 0) else -1.0
        aM, am = (self.a_max, self.a_min) if s > 0 else (self.a_min, self.a_max)
        vM = self.v_max if s > 0 else self.v_min
        snaps: list[Snap] = [None] * 9
        if self.durations[1] > 0.0:
            snaps[3] = (aM, None)
        if self.durations[3] > 0.0:
            snaps[5] = (0.0, vM)
        if self.durations[5] > 0.0:
            snaps[7] = (am, None)
        d = np.concatenate((self.brake_durations, self.durations))
        j = np.concatenate((self.brake_jerks, self.jerks))
        keep = d > 0.0
        d, j, snaps = d[keep], j[keep], [sn for sn, k in zip(snaps, keep) if k]
        times, states = knots(d, j, self.start, snaps)
        return d, j, snaps, times, states

    @cached_property
    def _instant_data(self) -> tuple:
        """The knots as Python lists and the instant the target state holds from, for
        :func:`~fishocp.methods.jerk_arcs.sample_instants`."""
        d, j, _, times, states = self._arc_data
        t_end = min(float(times[-1]), float(np.sum(d))) if d.size else 0.0
        return (times.tolist(), states.tolist(), d.tolist(), j.tolist(), t_end, self.start.tolist(),
                self.target.tolist())

    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """Arc boundary instants (s) and exactly propagated states ``(n_arcs + 1, 3)``."""
        times, states = self._arc_data[3:]
        return times.copy(), states.copy()

    def evaluate(self, t: ArrayLike) -> np.ndarray:
        """``(n_t, 4)`` position, velocity, acceleration, jerk (see :func:`~fishocp.methods.jerk_arcs.sample_arcs`)."""
        d, j, snaps, times, states = self._arc_data
        if d.size:  # a few finite instants are sampled on Python floats (the same bits, faster)
            if type(t) in _PLAIN:
                instants = [float(t)] if math.isfinite(t) else None
            else:
                tt = np.asarray(t, dtype=float).ravel()
                instants = tt.tolist() if tt.size <= _FEW_INSTANTS and np.isfinite(tt).all() else None
            if instants is not None:
                return sample_instants(*self._instant_data, instants)
        return sample_arcs(d, j, self.start, self.target, t, snaps, at_knots=(times, states))

    sample = evaluate


_PROFILE_FIELDS = tuple(f.name for f in fields(Profile))


@dataclass(frozen=True, eq=False)
class GeneralBatch:
    """Profiles of many rows (see :func:`solve_general_batch`).

    Attributes
    ----------
    final_time : numpy.ndarray
        ``(n,)`` minimum times, s (NaN where ``ok`` is False).
    code : numpy.ndarray
        ``(n,)`` int8 index into ``list(Structure)``.
    durations, jerks : numpy.ndarray
        ``(n, 7)`` phases (s) and their jerks (m/s^3).
    brake_durations, brake_jerks : numpy.ndarray
        ``(n, 2)`` brake pre-phase.
    start, target : numpy.ndarray
        ``(n, 3)`` boundary states.
    limits : numpy.ndarray
        ``(n, 5)`` ``[J, v_max, v_min, a_max, a_min]``.
    ok : numpy.ndarray
        ``(n,)`` False on rows without a profile (only with ``on_error="mask"``).
    """

    final_time: np.ndarray
    code: np.ndarray
    durations: np.ndarray
    jerks: np.ndarray
    brake_durations: np.ndarray
    brake_jerks: np.ndarray
    start: np.ndarray
    target: np.ndarray
    limits: np.ndarray
    ok: np.ndarray

    @property
    def structure(self) -> np.ndarray:
        """``(n,)`` family names."""
        return np.array([s.value for s in STRUCTURES])[self.code]

    def __len__(self) -> int:
        return self.final_time.shape[0]

    def profile(self, i: int) -> Profile:
        """Row ``i`` as a :class:`Profile`."""
        if not self.ok[i]:
            raise ProblemError(f"row {i} has no profile (no profile reaches its target within the bounds)")
        return Profile(self.start[i].copy(), self.target[i].copy(), *map(float, self.limits[i]),
                       STRUCTURES[self.code[i]], self.durations[i].copy(), self.jerks[i].copy(),
                       self.brake_durations[i].copy(), self.brake_jerks[i].copy())

    def sample(self, t: ArrayLike) -> np.ndarray:
        """``(n, n_t, 4)`` states and jerk of every row at the times ``t`` (vectorised over rows)."""
        return sample_rows(np.concatenate((self.brake_durations, np.nan_to_num(self.durations)), axis=1),
                           np.concatenate((self.brake_jerks, self.jerks), axis=1), self.start, self.target, t)


def solve_general_batch(p0, v0, a0, pf, vf, af, jerk_max, v_max=math.inf, v_min=None, a_max=math.inf, a_min=None,
                        *, on_error: str = "raise", names: dict | None = None) -> GeneralBatch:
    """Time-optimal profiles of many rows from ``(p0, v0, a0)`` to ``(pf, vf, af)`` (inputs broadcast).

    Parameters
    ----------
    p0, v0, a0, pf, vf, af : array_like
        Start and target positions (m), velocities (m/s) and accelerations (m/s^2).
    jerk_max : array_like
        Jerk bound ``J``, m/s^3.
    v_max, v_min, a_max, a_min : array_like, optional
        Velocity (m/s) and acceleration (m/s^2) bounds; ``v_min``/``a_min`` default to
        ``-v_max``/``-a_max``; infinite allowed.
    on_error : {"raise", "mask"}
        What a row without a profile does: raise, or get ``ok`` False and NaN times.
    names : dict, optional
        Field names for the messages (e.g. ``{"vf": "target_velocity"}``).

    Raises
    ------
    ProblemError
        Invalid input (names the field, the index and the value), or a row without a profile.
    """
    if not isinstance(on_error, str) or on_error not in ("raise", "mask"):
        raise ProblemError(f"`on_error` must be 'raise' or 'mask' (got {on_error!r})")
    shape, (P0, V0, A0, PF, VF, AF, J, VMAX, VMIN, AMAX, AMIN) = prepare(
        p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min, names)
    final_time, code, durations, jerks, brake_durations, brake_jerks, ok = solve_prepared(
        shape, (P0, V0, A0, PF, VF, AF, J, VMAX, VMIN, AMAX, AMIN), on_error=on_error, names=names)
    return GeneralBatch(final_time, code, durations, jerks, brake_durations, brake_jerks,
                        np.stack((P0, V0, A0), axis=1), np.stack((PF, VF, AF), axis=1),
                        np.stack((J, VMAX, VMIN, AMAX, AMIN), axis=1), ok)


def solve_prepared(shape: tuple, cols, *, on_error: str = "raise", names: dict | None = None,
                   workers: int = 1) -> tuple[np.ndarray, ...]:
    """:func:`solve_general_batch` on the output ``(shape, cols)`` of :func:`prepare`, without the result object.

    ``workers`` threads share the rows of the compiled kernel (see :func:`~fishocp.methods.jerk_rows.solve_rows`).

    Returns
    -------
    tuple
        ``final_time`` (n,) s (NaN where ``ok`` is False), ``code`` (n,) int8, ``durations`` and
        ``jerks`` (n, 7), ``brake_durations`` and ``brake_jerks`` (n, 2), ``ok`` (n,) bool.

    Raises
    ------
    ProblemError
        With ``on_error="raise"``, a row without a profile (named as by :func:`solve_general_batch`).
    """
    if not isinstance(on_error, str) or on_error not in ("raise", "mask"):
        raise ProblemError(f"`on_error` must be 'raise' or 'mask' (got {on_error!r})")
    final_time, code, durations, jerks, brake_durations, brake_jerks, braked = solve_rows(cols, workers=workers)
    ok = np.isfinite(final_time)
    if not ok.all():
        if on_error == "raise":
            _no_profile(shape, int(np.flatnonzero(~ok)[0]), cols, braked, names or {})
        final_time[~ok] = np.nan
        durations[~ok] = np.nan
    return final_time, code, durations, jerks, brake_durations, brake_jerks, ok


def _no_profile(shape, i: int, cols, braked, names: dict) -> None:
    P0, V0, A0, PF, VF, AF, J, VMAX, VMIN, AMAX, AMIN = (float(c[i]) for c in cols)
    where = "" if shape == () else f" at index {i}"
    nm = lambda k: names.get(k, k)  # noqa: E731
    out_of_range = float_range_reason(P0, PF, J, VMAX, VMIN, names)
    if out_of_range:
        raise ProblemError(out_of_range + where)
    if not target_reachable(np.array(VF), np.array(AF), J, VMAX, VMIN):
        bound, sign = (VMIN, "-") if AF > 0 else (VMAX, "+")
        raise ProblemError(
            f"`{nm('af')}` = {AF!r} cannot be reached{where}: arriving at `{nm('vf')}` = {VF!r} with that acceleration "
            f"passes v = vf {sign} af^2/2J = {VF - AF * AF / (2 * J) if AF > 0 else VF + AF * AF / (2 * J)!r}, "
            f"beyond the velocity bound {bound!r}")
    raise ProblemError(
        f"no profile reaches the target within the bounds{where}: start (p0, v0, a0) = ({P0!r}, {V0!r}, {A0!r}), "
        f"target (pf, vf, af) = ({PF!r}, {VF!r}, {AF!r}), jerk_max={J!r}, v in [{VMIN!r}, {VMAX!r}], "
        f"a in [{AMIN!r}, {AMAX!r}]" + (" (after the brake pre-phase)" if braked[i] else ""))


def _scalar_inputs(raw: tuple) -> tuple[float, ...] | None:
    """The eleven inputs of one row as floats when they are ``float``, ``int`` or ``numpy.float64``
    and pass :func:`prepare`'s rules; None otherwise (the general path then takes the row and names
    what is wrong, with :func:`prepare`'s message)."""
    p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin = raw
    if vmin is None and type(vmax) in _PLAIN:
        vmin = -vmax
    if amin is None and type(amax) in _PLAIN:
        amin = -amax
    vals = (p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin)
    if not set(map(type, vals)) <= _PLAIN:
        return None
    try:
        vals = tuple(map(float, vals))  # plain floats in the Profile
    except OverflowError:  # an int beyond the float range
        return None
    p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin = vals
    ok = (all(map(math.isfinite, vals[:6])) and 0.0 < J < math.inf and vmax > 0.0 and vmin < 0.0
          and amax > 0.0 and amin < 0.0 and vmin <= vf <= vmax and amin <= af <= amax)
    return vals if ok else None


def _solve_one_compiled(vals: tuple[float, ...]) -> Profile | None:
    """The profile of one validated row through the compiled kernel; None where the row needs the
    general path (a rest-to-rest row, whose closed form lives in numpy, or a row without a profile,
    whose message it builds)."""
    x = np.empty(24)  # start, target, durations, jerks, brake durations and jerks: the fields are views of it
    kind, code, final_time = _solve_one(x, *vals)
    if kind & 3 == _KIND_REST_TO_REST or not math.isfinite(final_time):
        return None
    structure = Structure.REST if kind & 3 == _KIND_REST else STRUCTURES[code]
    return Profile._of(x[0:3], x[3:6], *vals[6:], structure, x[6:13], x[13:20], x[20:22], x[22:24])


def solve_general(p0: float, v0: float, a0: float, pf: float, vf: float, af: float, jerk_max: float,
                  v_max: float = math.inf, v_min: float | None = None, a_max: float = math.inf,
                  a_min: float | None = None, *, names: dict | None = None) -> Profile:
    """Time-optimal profile of one row (see :func:`solve_general_batch`).

    With plain floats and the compiled kernel built, the row goes straight to the kernel (a few
    microseconds, the numbers of the batch path); otherwise through :func:`solve_general_batch`.
    """
    if _solve_one is not None:
        vals = _scalar_inputs((p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min))
        if vals is not None:
            prof = _solve_one_compiled(vals)
            if prof is not None:
                return prof
    res = solve_general_batch(p0, v0, a0, pf, vf, af, jerk_max, v_max, v_min, a_max, a_min, names=names)
    if res.final_time.shape != (1,):
        raise ProblemError("solve_general() takes scalars; use solve_general_batch for arrays")
    return res.profile(0)
