"""Time-optimal jerk-limited profiles between arbitrary states: the extremal chain (vectorised numpy).

Why a chain
-----------
Let ``[P_D(T), P_U(T)]`` be the end positions reachable at time ``T`` with the target
velocity and acceleration.  By Pontryagin's principle the profile reaching ``P_U(T)`` has
jerk ``+J, -J, +J`` (costate quadratic in t) with bound arcs inserted: it is a profile of the
``s = +1`` families of :mod:`~fishocp.methods.jerk_families`; ``P_D`` is reached by ``s = -1``.
In the canonical frame of a sign, these profiles form one curve ordered by ``T``: the trough
``a2`` falls from ``af`` (first ``none``, or ``acc0`` where ``a1`` would exceed ``aM``), then
with ``a2 = am`` held the crossing velocity ``w`` rises to ``vM`` (``acc1``, then ``acc01``),
then the cruise lengthens.  Along it ``T`` increases strictly.  The curve has a gap where
``a1 < a0`` would be needed (``a2^2 < a0^2 - J dc``): there no profile reaches ``(vf, af)``
at all, so the feasible durations form at most two *components*, each starting with a
single reachable position.

The minimum time is the first ``T`` at which the target enters ``[P_D, P_U]``.  At the start
of a component the interval is one point ``P_c``: if ``pd > P_c`` it is entered through
``P_U`` (sign +1), else through ``P_D`` (sign -1), and for that sign it is the first ``T`` on the
curve where ``P - pd`` reaches 0 from below.  The two frames need not list the same components:
when the target lies on the ``-J`` arc through the start (for example the same moving state
shifted in position) the isolated duration of that arc is a component of the ``+1`` frame
only, so its component 2 is the ``-1`` frame's component 1.  Components are therefore not
matched by number: every component of either frame whose start ``P_c`` lies on the side the
frame's curve rises towards (or level with ``pd`` to rounding) is searched, and the earliest
root wins.  A target on one arc from the start is settled before (:func:`_single_arc`): there
the component start depends on the square root of a rounding-size number.  ``P - pd`` is evaluated at checkpoints along the
curve -- the family boundaries and the local maxima of each family's position polynomial
(closed form: roots of quadratics) -- so between consecutive checkpoints it has no local
maximum; the first checkpoint where it is ``>= 0`` brackets a unique root, found by
Newton's method safeguarded by bisection (at most 100 steps; each bisection halves the
bracket).  The profile is then polished by two Newton steps on the exactly integrated end
position.  If the first component has no root the second is examined the same way.

Every step is elementwise on 1-D arrays; no candidate enumeration, no Python loop per row.
"""
from __future__ import annotations

import numpy as np

from .jerk_brackets import _solve_brackets
from .jerk_families import (
    ACC0,
    ACC01,
    ACC1,
    NONE,
    Frame,
    durations_cruise,
    endpos,
)
from .jerk_roots import _quad_roots

__all__ = ["time_optimal"]

try:  # the compiled twin of time_optimal, built by the package's install (equal numbers on every tested row)
    from ._jerk_general_c import time_optimal as _chain_kernel
except ImportError:  # pragma: no cover - a build without a C compiler
    _chain_kernel = None

_EPS = np.finfo(float).eps
_N_SLOTS = 12


class _Chain:
    """The extremal curve of each row of a frame: its components and the checkpoints' inputs."""

    def __init__(self, f: Frame) -> None:
        J, a0, af, aM, am, vM, vm, c0, cf, dc = f.J, f.a0, f.af, f.aM, f.am, f.vM, f.vm, f.c0, f.cf, f.dc
        tolv, tola = f.tolv, f.tola
        # a0 < 0 < a1 passes a = 0 at v = c0 (every profile of the frame has a1 >= 0)
        dead = (a0 < 0.0) & (c0 < vm - tolv)
        self.Rb = np.sqrt(np.maximum(aM * aM - J * dc, 0.0))  # acc0 where |a2| > Rb
        # a1 >= a0 fails for |a2| < rg.  A rounding-size a0^2 - J dc (start and target on one +J arc) is
        # no gap: its square root would move the component start by sqrt(eps) of the scale
        g = a0 * a0 - J * dc
        gap = (a0 > 0.0) & (g > 16.0 * _EPS * (a0 * a0 + J * (np.abs(f.v0) + np.abs(f.vf)) + af * af))
        rg = np.where(gap, np.sqrt(np.maximum(g, 0.0)), 0.0)
        S = np.sqrt(J * (vM - cf))  # a2 = -S: the crossing velocity w reaches vM
        # a2 < 0 passes a = 0 on the last arc at v = cf, and peaks at w >= c0 + a0^2/J when a0 > 0
        restrict = ((af > 0.0) & (cf < vm - tolv)) | ((a0 > 0.0) & (c0 + a0 * a0 / J > vM + tolv))
        a2_end = np.maximum(am, -S)
        a2_end = np.where(restrict, np.maximum(a2_end, 0.0), a2_end)
        dead |= af < a2_end - tola
        split = gap & (af >= rg)  # the gap lies inside [a2_end, af]: an upper component first
        up_lo = np.maximum(rg, a2_end)
        self.has_upper = split & (up_lo <= af + tola) & ~dead
        self.up_lo, self.up_hi = np.minimum(up_lo, af), af
        low_hi = np.where(split, -rg, np.where(gap, np.minimum(af, -rg), af))
        self.has_lower = (a2_end <= low_hi + tola) & ~dead
        self.low_lo, self.low_hi = np.minimum(a2_end, low_hi), low_hi
        self.w2 = np.maximum(cf + am * am / J, c0 + np.maximum(a0, 0.0) ** 2 / J)
        self.has_p2 = (am > -S) & ~restrict & ~dead & (self.w2 <= vM)
        self.has_cruise = np.isfinite(vM) & ~restrict & ~dead
        self.has_last = self.has_lower | self.has_p2 | self.has_cruise
        self.wsat = c0 + aM * aM / J

    def take(self, idx: np.ndarray) -> _Chain:
        out = object.__new__(_Chain)
        for k, v in self.__dict__.items():
            setattr(out, k, v[idx])
        return out

    def component(self, comp: int) -> tuple:
        """``(exists, has_interval, lo, hi, is_last)`` of component 1 or 2 of every row."""
        if comp == 1:
            up = self.has_upper
            has_iv = np.where(up, True, self.has_lower)
            lo = np.where(up, self.up_lo, self.low_lo)
            hi = np.where(up, self.up_hi, self.low_hi)
            return up | self.has_last, has_iv, lo, hi, ~up
        return self.has_upper & self.has_last, self.has_lower, self.low_lo, self.low_hi, self.has_upper


# ---------------------------------------------------------------------------- sign of P - pd at checkpoints
def _sign_phase1(f: Frame, ch: _Chain, a2: np.ndarray, polys: dict) -> np.ndarray:
    """A number with the sign of ``P - pd`` at trough ``a2`` (``+inf`` at ``a2 = -inf``)."""
    J = f.J
    qc, qd, qe = polys[NONE]
    a1 = np.sqrt(a2 * a2 + J * f.dc)
    tau = np.where(a2 > 0.0, f.dc / (a1 + a2), (a1 - a2) / J)
    r_none = (tau * tau + qc) * tau + qd + np.where(qe == 0.0, 0.0, qe / tau)
    b, c, d, e = polys[ACC0]
    r_acc0 = (((a2 + b) * a2 + c) * a2 + d) * a2 + e
    r = np.where(np.abs(a2) >= ch.Rb, r_acc0, r_none)
    return np.where(a2 == -np.inf, np.inf, r)


def _sign_phase2(f: Frame, ch: _Chain, w: np.ndarray, polys: dict) -> np.ndarray:
    """A number with the sign of ``P - pd`` at crossing velocity ``w`` with ``a2 = am`` (``+inf`` at ``inf``)."""
    x = np.sqrt(f.J * (w - f.c0))
    b, c, d, e = polys[ACC1]
    r_acc1 = (((x + b) * x + c) * x + d) * x + e
    c2, c1, c0 = polys[ACC01]
    r = np.where(w >= ch.wsat, (c2 * w + c1) * w + c0, r_acc1)
    return np.where(w == np.inf, np.inf, r)


def _checkpoints(f: Frame, ch: _Chain, comp: int, polys: dict):
    """Coordinates, validity and signs of the checkpoints of component ``comp``, in the order of the curve.

    Slots 0-6 are in phase 1 (coordinate ``a2``, falling), 7-9 in phase 2 (``w``, rising),
    10 is the start of the cruise (when it starts the component) and 11 the cruise itself.
    """
    exists, has_iv, lo, hi, last = ch.component(comp)
    J, aM, cf, dc, vM = f.J, f.aM, f.cf, f.dc, f.vM
    has_iv &= exists
    # local maximum of the acc0 polynomial along the curve: larger root of 2x^2 - aM x + 2 J cf
    _, xh = _quad_roots(-0.5 * aM, J * cf)
    # local maximum of the none polynomial: smaller root u of 3u^2 + qc u - qe (u = tau^2)
    qc, _, qe = polys[NONE]
    ulo, uhi = _quad_roots(qc / 3.0, -qe / 3.0)
    ulo = np.where(uhi > 0.0, (-qe / 3.0) / uhi, np.nan)  # the product form: no cancellation
    tc = np.sqrt(ulo)
    a2c = 0.5 * (dc / tc - J * tc)
    Rb = ch.Rb
    inside = lambda x: has_iv & (lo < x) & (x < hi)  # noqa: E731
    p1 = [(hi, has_iv), (xh, inside(xh) & (xh > Rb)), (Rb, inside(Rb)), (a2c, inside(a2c) & (np.abs(a2c) < Rb)),
          (-Rb, inside(-Rb)), (xh, inside(xh) & (xh < -Rb)), (lo, has_iv & (lo < hi))]
    p2 = last & exists & ch.has_p2
    w2 = ch.w2
    p2_ = [(w2, p2 & ~has_iv), (ch.wsat, p2 & (w2 < ch.wsat) & (ch.wsat < vM)), (vM, p2 & (w2 < vM))]
    cr = last & exists & ch.has_cruise
    coords = [c for c, _ in p1] + [c for c, _ in p2_] + [vM, vM]
    valid = [v for _, v in p1] + [v for _, v in p2_] + [cr & ~has_iv & ~p2, cr]
    signs = [_sign_phase1(f, ch, c, polys) for c, _ in p1] + [_sign_phase2(f, ch, c, polys) for c, _ in p2_]
    t = durations_cruise(f)
    start_cruise = endpos([*t[:3], np.zeros_like(t[3]), *t[4:]], f.v0, f.a0, J) - f.pd  # P - pd with t4 = 0
    signs += [start_cruise, np.full_like(start_cruise, np.inf)]
    return coords, valid, signs, exists


def _first_crossing(coords, valid, signs):
    """Index of the first valid checkpoint with ``sign >= 0``, of the valid one before it, and found flags."""
    n = coords[0].shape[0]
    valid = np.stack(valid, axis=1)
    hit = valid & (np.stack(signs, axis=1) >= 0.0)
    found = hit.any(axis=1)
    k = np.argmax(hit, axis=1)
    idx = np.where(valid, np.arange(_N_SLOTS), -1)
    prev_table = np.maximum.accumulate(idx, axis=1)
    rows = np.arange(n)
    prev = np.where(k > 0, prev_table[rows, np.maximum(k - 1, 0)], -1)
    return k, prev, found


# ---------------------------------------------------------------------------- driver
def _polys(f: Frame) -> dict:
    return {NONE: f.poly_none(), ACC0: f.poly_acc0(), ACC1: f.poly_acc1(), ACC01: f.poly_acc01()}


def _search(f: Frame, ch: _Chain, comp: int, rows: np.ndarray, out: tuple, cp=None) -> np.ndarray:
    """Solve component ``comp`` of the rows of frame ``f`` (global indices ``rows``) into ``out``; returns solved rows."""
    polys = _polys(f)
    coords, valid, signs, exists = cp if cp is not None else _checkpoints(f, ch, comp, polys)
    k, prev, found = _first_crossing(coords, valid, signs)
    found &= exists
    if not found.any():
        return rows[:0]
    i = np.flatnonzero(found)
    t, fam = _solve_brackets(f.take(i), ch.take(i), [c[i] for c in coords], k[i], prev[i],
                             {key: tuple(v[i] for v in vals) for key, vals in polys.items()})
    d = np.maximum(np.stack(t, axis=1), 0.0)
    rev = f.rev[i]
    d[rev] = d[rev, ::-1]
    T, sign, dur, family = out
    r = rows[i]
    Tn = d.sum(axis=1)
    better = Tn < T[r]  # another frame's component may already hold an earlier root
    rb = r[better]
    dur[rb] = d[better]
    T[rb] = Tn[better]
    sign[rb] = f.s
    family[rb] = fam[better]
    return r


def _start_residual(f: Frame, ch: _Chain, cp) -> tuple[np.ndarray, np.ndarray]:
    """``P_c - pd`` (m) at the first checkpoint of a component -- its single reachable position -- and
    the rounding tolerance of that difference (m)."""
    coords, valid, signs, exists = cp
    rows = np.arange(f.J.shape[0])
    first = np.argmax(np.stack(valid, axis=1), axis=1)
    r = np.stack(signs, axis=1)[rows, first]
    x = np.stack(coords, axis=1)[rows, first]
    J, aM, am = f.J, f.aM, np.abs(f.am)
    phase2 = first >= 7
    # the sign functions are P - pd times a family factor (see jerk_families)
    scale = np.select([first >= 10, phase2 & (x >= ch.wsat), phase2, np.abs(x) >= ch.Rb],
                      [1.0, 1.0 / (24.0 * J * J * aM * am), 1.0 / (2.0 * J * J * am), 1.0 / (2.0 * J * J * aM)],
                      0.25 * J)
    ts = (np.abs(f.a0) + np.abs(f.af)) / J + np.sqrt(np.abs(f.vf - f.v0) / J)
    tol = 1e-14 * (np.abs(f.pd) + (np.abs(f.v0) + np.abs(f.vf)) * ts + (f.a0 * f.a0 + f.af * f.af) * ts * ts / J
                   + J * ts * ts * ts)
    return r * scale, tol


def _single_arc(pd, v0, a0, vf, af, J, vmax, vmin, pscale) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows whose target lies on one arc of jerk ``+-J`` from the start (to ``1e-13`` of the scale;
    ``pscale`` (m) is the magnitude of the positions ``pd`` was taken between), inside the velocity
    bounds: ``(on_arc, sign, t)``.

    Such an arc is an extremal of the unconstrained problem (the switching function keeps its
    sign), hence time-optimal for it and -- as it stays inside the bounds -- for the bounded one.
    Near these targets the component start of the chain is ill-conditioned (a square root of a
    rounding-size number), so they are settled here.
    """
    s = np.where(af >= a0, 1.0, -1.0)
    j = s * J
    t = (af - a0) / j
    v = v0 + t * (a0 + 0.5 * j * t)
    p = t * (v0 + t * (0.5 * a0 + j * t / 6.0))
    vs = np.abs(v0) + np.abs(vf) + np.abs(a0) * t + J * t * t
    on = (t > 0.0) & (np.abs(v - vf) <= 1e-13 * vs) & (np.abs(p - pd) <= 1e-13 * (np.abs(pd) + pscale + vs * t))
    # the velocity extremum of the arc, where a passes 0 inside it
    vext = np.where(a0 * af < 0.0, v0 - a0 * a0 / (2.0 * j), v0)
    on &= (vext <= vmax) & (vext >= vmin)
    return on, s, t


def time_optimal(pd, v0, a0, vf, af, J, vmax, vmin, amax, amin, pscale=None, *, compiled: bool | None = None):
    """Time-optimal profiles of rows whose start needs no brake (1-D float arrays).

    ``pscale`` (m, optional) is the magnitude of the positions the displacements ``pd`` were
    taken between (``|p0| + |pf|``): a target that close to one arc from the start counts as on it.

    ``compiled``: ``None`` (default) runs the compiled twin of this function
    (``fishocp.methods._jerk_general_c``, built by the package's install) when it is built,
    ``False`` the numpy path below, ``True`` the twin (``ImportError`` when it is not built).
    The twin takes the same steps row by row; their numbers are equal on every tested row.

    Returns
    -------
    T : numpy.ndarray
        ``(n,)`` minimum times, s; ``inf`` where no profile reaches the target within the bounds.
    sign : numpy.ndarray
        ``(n,)`` the sign ``s`` of the jerk pattern.
    durations : numpy.ndarray
        ``(n, 7)`` phases ``t1 .. t7`` in time order, s (jerks ``s J UNIT_JERK``).
    family : numpy.ndarray
        ``(n,)`` int8 family id of the root (``NONE .. CRUISE``; -1 where none).
    """
    if compiled and _chain_kernel is None:
        raise ImportError("the compiled kernel fishocp.methods._jerk_general_c is not built")
    n = pd.shape[0]
    if _chain_kernel is not None and compiled is not False:
        out = (np.empty(n), np.empty(n), np.empty((n, 7)), np.empty(n, dtype=np.int8))
        cols = [np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (n,)))
                for x in (pd, v0, a0, vf, af, J, vmax, vmin, amax, amin, 0.0 if pscale is None else pscale)]
        _chain_kernel(*cols, *out)
        return out
    out = (np.full(n, np.inf), np.ones(n), np.zeros((n, 7)), np.full(n, -1, dtype=np.int8))
    args = (pd, v0, a0, vf, af, J, vmax, vmin, amax, amin)
    with np.errstate(all="ignore"):
        frames = [Frame.build(1.0, *args), Frame.build(-1.0, *args)]
        chains = [_Chain(f) for f in frames]
        on, s1, t1 = _single_arc(pd, v0, a0, vf, af, J, vmax, vmin, 0.0 if pscale is None else pscale)
        T, sign, dur, family = out
        T[on], sign[on], dur[on, 0], family[on] = t1[on], s1[on], t1[on], NONE
        solved = on
        for comp in (1, 2):
            todo = np.flatnonzero(~solved)
            found = np.zeros(n, dtype=bool)
            for side, (f, ch) in enumerate(zip(frames, chains)):
                rows = todo
                if comp == 1 and side == 1:
                    # a row whose root the +1 frame found needs the -1 frame only if that frame has an
                    # extra first component (a single reachable point the +1 frame lacks)
                    rows = todo[~found[todo] | ch.has_upper[todo]]
                if rows.size == 0:
                    continue
                fc, chc = (f, ch) if rows.size == n else (f.take(rows), ch.take(rows))
                cp = _checkpoints(fc, chc, comp, _polys(fc))
                # the frame's curve rises from the component's single reachable position P_c: it can
                # reach the target only if the target is not below P_c (in the frame)
                # (or level with it: rounding may put the same P_c on either side of pd in the two frames)
                r_start, tol = _start_residual(fc, chc, cp)
                eligible = np.flatnonzero(cp[3] & (r_start <= tol))
                if eligible.size == 0:
                    continue
                sub = tuple([x[eligible] for x in part] if isinstance(part, list) else part[eligible] for part in cp)
                r = _search(fc.take(eligible), chc.take(eligible), comp, rows[eligible], out, cp=sub)
                found[r] = True
            solved |= found
    return out
