"""Exact states of arcs of constant jerk: knots and piecewise-polynomial sampling (Eq. 5.25 integrated).

Shared by every jerk-limited profile (rest to rest, general states, prescribed duration).
The state is propagated arc by arc from the displacement ``0`` (the start position is added
at the end, so a small move far from the origin stays exact).  An arc may declare the exact
acceleration (and velocity) it starts from -- a plateau starts at its acceleration bound, a
cruise at zero acceleration and its velocity bound -- so a long cruise does not integrate
the rounding of the acceleration (``da t^2 / 2``).  From the final time on the state is the
target state itself, not an extrapolation.
"""
from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["propagate", "knots", "sample_arcs", "sample_instants", "sample_rows", "position_range"]

Snap = tuple[float, float | None] | None
"""Exact ``(acceleration, velocity or None)`` an arc starts from, or None."""


def propagate(x: np.ndarray, j: ArrayLike, dt: ArrayLike) -> np.ndarray:
    """State(s) ``[p, v, a]`` (last axis) after time ``dt`` (s) under constant jerk ``j`` (m/s^3).

    Powers of ``dt`` are products (not ``pow``, whose last bit depends on the math library numpy
    was built with), so every caller -- array or scalar (:func:`knots`) -- gets the same bits.
    """
    x = np.asarray(x, dtype=float)
    j = np.asarray(j, dtype=float)
    dt = np.asarray(dt, dtype=float)
    p, v, a = x[..., 0], x[..., 1], x[..., 2]
    dt2 = dt * dt
    return np.stack((p + v * dt + a * dt2 / 2.0 + j * (dt2 * dt) / 6.0, v + a * dt + j * dt2 / 2.0, a + j * dt),
                    axis=-1)


def knots(durations: np.ndarray, jerks: np.ndarray, x0: ArrayLike,
          snaps: Sequence[Snap] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Arc boundary instants (s) and states ``(n_arcs + 1, 3)`` ``[p (m), v (m/s), a (m/s^2)]``.

    The arcs are few and sequential, so the states are propagated on Python floats: the
    operations of :func:`propagate` in its order (equal bits), without numpy's per-call cost.
    """
    x0 = np.asarray(x0, dtype=float)
    durations, jerks = np.asarray(durations, dtype=float), np.asarray(jerks, dtype=float)
    times = np.concatenate(([0.0], np.cumsum(durations)))
    p, v, a = 0.0, float(x0[1]), float(x0[2])
    rows = [[p, v, a]]
    for k, (dt, j) in enumerate(zip(durations.tolist(), jerks.tolist())):
        snap = snaps[k] if snaps is not None else None
        if snap is not None:
            a = float(snap[0])
            if snap[1] is not None:
                v = float(snap[1])
            rows[k] = [p, v, a]
        dt2 = dt * dt
        p, v, a = p + v * dt + a * dt2 / 2.0 + j * (dt2 * dt) / 6.0, v + a * dt + j * dt2 / 2.0, a + j * dt
        rows.append([p, v, a])
    states = np.array(rows).reshape(len(rows), 3)
    states[:, 0] += x0[0]
    return times, states


def sample_arcs(durations: np.ndarray, jerks: np.ndarray, x0: ArrayLike, x_end: ArrayLike, t: ArrayLike,
                snaps: Sequence[Snap] | None = None,
                at_knots: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Exact samples ``(n_t, 4)``: position (m), velocity (m/s), acceleration (m/s^2), jerk (m/s^3).

    Before 0 the state is ``x0``; from the final time on it is exactly ``x_end`` (jerk 0
    outside ``[0, T)``).  A switch instant belongs to the arc that starts there, and the time
    inside an arc is clamped to the arc, so rounding never extrapolates an arc past its end.
    ``at_knots``: the output of :func:`knots` for these arcs, if the caller has it already.
    """
    x0 = np.asarray(x0, dtype=float)
    x_end = np.asarray(x_end, dtype=float)
    tt = np.asarray(t, dtype=float).ravel()
    out = np.empty((tt.size, 4))
    if durations.size == 0:
        out[:, :3] = np.where((tt < 0.0)[:, None], x0[None, :], x_end[None, :])
        out[:, 3] = 0.0
        return out
    times, states = knots(durations, jerks, x0, snaps) if at_knots is None else at_knots
    k = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, durations.size - 1)
    dt = np.clip(tt - times[k], 0.0, durations[k])
    out[:, :3] = propagate(states[k], jerks[k], dt)
    out[:, 3] = jerks[k]
    out[tt < 0.0] = (*x0, 0.0)
    out[tt >= min(times[-1], float(np.sum(durations)))] = (*x_end, 0.0)  # the final time however it is summed
    return out


def sample_instants(times: Sequence[float], states: Sequence[Sequence[float]], durations: Sequence[float],
                    jerks: Sequence[float], t_end: float, x0: Sequence[float], x_end: Sequence[float],
                    instants: Sequence[float]) -> np.ndarray:
    """:func:`sample_arcs` at a few finite instants, on Python floats (equal bits, without numpy's
    per-call cost): knots ``times``/``states`` as :func:`knots` returns them (as lists), ``t_end``
    the instant from which the state is ``x_end`` (``min(times[-1], sum(durations))``)."""
    rows = []
    last = len(durations) - 1
    for t in instants:
        if t < 0.0:
            rows.append((*x0, 0.0))
            continue
        if t >= t_end:
            rows.append((*x_end, 0.0))
            continue
        k = min(max(bisect_right(times, t) - 1, 0), last)
        dt = min(max(t - times[k], 0.0), durations[k])
        p, v, a = states[k]
        j = jerks[k]
        dt2 = dt * dt
        rows.append((p + v * dt + a * dt2 / 2.0 + j * (dt2 * dt) / 6.0, v + a * dt + j * dt2 / 2.0, a + j * dt, j))
    return np.array(rows, dtype=float).reshape(len(rows), 4)


def sample_rows(durations: np.ndarray, jerks: np.ndarray, x0: np.ndarray, x_end: np.ndarray, t: ArrayLike) -> np.ndarray:
    """:func:`sample_arcs` for ``n`` rows at once: arcs ``(n, m)``, states ``(n, 3)``; returns ``(n, n_t, 4)``."""
    n, m = durations.shape
    tt = np.asarray(t, dtype=float).ravel()
    times = np.zeros((n, m + 1))
    np.cumsum(durations, axis=1, out=times[:, 1:])
    states = np.zeros((n, m + 1, 3))
    x = np.stack((np.zeros(n), x0[:, 1], x0[:, 2]), axis=1)
    states[:, 0] = x
    for k in range(m):
        x = propagate(x, jerks[:, k], durations[:, k])
        states[:, k + 1] = x
    states[:, :, 0] += x0[:, :1]
    k = (tt[None, :, None] >= times[:, None, 1:-1]).sum(axis=2)  # (n, n_t) arc index
    rows = np.arange(n)[:, None]
    dt = np.clip(tt[None, :] - times[rows, k], 0.0, durations[rows, k])
    out = np.empty((n, tt.size, 4))
    out[..., :3] = propagate(states[rows, k], jerks[rows, k], dt)
    out[..., 3] = jerks[rows, k]
    before = np.broadcast_to(tt[None, :] < 0.0, (n, tt.size))
    after = tt[None, :] >= times[:, -1:]
    out[..., :3] = np.where(before[..., None], x0[:, None, :], out[..., :3])
    out[..., :3] = np.where(after[..., None], x_end[:, None, :], out[..., :3])
    out[..., 3] = np.where(before | after, 0.0, out[..., 3])
    return out


def position_range(times: np.ndarray, states: np.ndarray, jerks: np.ndarray) -> tuple[float, float]:
    """Smallest and largest position (m) of arcs given by their knots: at the knots and where the
    velocity ``v + a t + j t^2 / 2`` of an arc crosses zero inside it (exact, no sampling).

    Parameters
    ----------
    times
        Knot instants, s, shape (m + 1,).
    states
        ``[p, v, a]`` at the knots, shape (m + 1, 3).
    jerks
        Jerk of each arc, m/s^3, shape (m,).
    """
    lo, hi = float(np.min(states[:, 0])), float(np.max(states[:, 0]))
    for k, j in enumerate(np.asarray(jerks, dtype=float)[: len(times) - 1]):
        dt = float(times[k + 1] - times[k])
        p, v, a = (float(x) for x in states[k])
        if j == 0.0:
            roots = [-v / a] if a != 0.0 else []
        else:
            disc = a * a - 2.0 * j * v
            roots = [] if disc < 0.0 else [(-a + sgn * disc**0.5) / j for sgn in (1.0, -1.0)]
        for r in roots:
            if 0.0 < r < dt:
                pr = float(propagate(states[k], j, r)[0])
                lo, hi = min(lo, pr), max(hi, pr)
    return lo, hi
