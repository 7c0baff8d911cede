"""The root of one family per row in its bracket of the extremal chain (vectorised numpy).

:func:`~fishocp.methods.jerk_chain.time_optimal` finds, per row, two consecutive checkpoints of
the chain between which ``P - pd`` crosses zero; here the family of that stretch is chosen, its
position polynomial written in the family's own coordinate (``tau`` for ``none``, ``a2`` for
``acc0``, ``a1`` for ``acc1``, ``w`` for ``acc01``), its root found by the safeguarded Newton
iteration of :func:`~fishocp.methods.jerk_roots._bracketed_root` and turned into phase
durations, which two Newton steps on the exactly integrated end position then polish.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from .jerk_families import (
    ACC0,
    ACC01,
    ACC1,
    CRUISE,
    NONE,
    Frame,
    durations_acc0,
    durations_acc01,
    durations_acc1,
    durations_cruise,
    durations_none,
    endpos,
)
from .jerk_roots import _bracketed_root, _fujiwara

__all__ = ["ChainBounds"]


class ChainBounds(Protocol):
    """What the bracket solve reads of a frame's chain (:class:`fishocp.methods.jerk_chain._Chain`)."""

    Rb: np.ndarray
    """``|a2|`` above which ``a1`` is held at ``aM`` (acc0 instead of none), m/s^2."""
    w2: np.ndarray
    """Crossing velocity where phase 2 (``a2 = am`` held) starts, m/s."""
    wsat: np.ndarray
    """Crossing velocity above which ``a1 = aM`` is held too (acc01 instead of acc1), m/s."""


def _solve_brackets(f: Frame, ch: ChainBounds, coords, k, prev, polys) -> tuple[list[np.ndarray], np.ndarray]:
    """Phases of the root in the bracket ``(prev, k)`` of every row (``prev = -1``: the start itself)."""
    n = k.shape[0]
    rows = np.arange(n)
    C = np.stack(coords, axis=1)
    xk = C[rows, k]
    xp = np.where(prev >= 0, C[rows, np.maximum(prev, 0)], xk)
    phase2 = (k >= 7) & (k <= 9)
    xp = np.where(phase2 & (prev <= 6), ch.w2, xp)  # the phase-1 end a2 = am is the phase-2 start w2
    Rb = ch.Rb
    fam = np.where(k >= 10, CRUISE,
                   np.where(phase2, np.where(xp >= ch.wsat, ACC01, ACC1),
                            np.where((xk >= Rb) | (xp <= -Rb), ACC0, NONE)))
    J = f.J
    # bracket ends in the family's own coordinate
    to_tau = lambda a2: np.where(a2 > 0.0, f.dc / (np.sqrt(a2 * a2 + J * f.dc) + a2),  # noqa: E731
                                 (np.sqrt(a2 * a2 + J * f.dc) - a2) / J)
    to_a1 = lambda w: np.sqrt(J * (w - f.c0))  # noqa: E731
    one, zero = np.ones(n), np.zeros(n)
    qc, qd, qe = polys[NONE]
    b0, c0_, d0, e0 = polys[ACC0]
    b1, c1_, d1, e1 = polys[ACC1]
    q2, q1, q0 = polys[ACC01]
    is_none, is_acc0, is_acc1, is_acc01 = fam == NONE, fam == ACC0, fam == ACC1, fam == ACC01
    cubic = is_none & (qe == 0.0)  # dc = 0: tau divides out, tau^3 + qc tau + qd = 4 (P - pd) / J
    c4 = np.where(is_acc01 | cubic, 0.0, one)
    c3 = np.select([is_acc0, is_acc1, cubic], [b0, b1, one], zero)
    c2 = np.select([cubic, is_none, is_acc0, is_acc1, is_acc01], [zero, qc, c0_, c1_, q2], zero)
    c1 = np.select([cubic, is_none, is_acc0, is_acc1, is_acc01], [qc, qd, d0, d1, q1], zero)
    c0 = np.select([cubic, is_none, is_acc0, is_acc1, is_acc01], [qd, qe, e0, e1, q0], zero)
    ua = np.select([is_none, is_acc1], [to_tau(xp), to_a1(xp)], xp)  # chain-earlier end
    ub = np.select([is_none, is_acc1], [to_tau(xk), to_a1(xk)], xk)  # chain-later end
    # an infinite later end: replace by a bound on the roots (the polynomial is positive beyond it)
    inf_end = ~np.isfinite(ub) & (fam != CRUISE)
    if inf_end.any():
        bound = np.select([is_acc01, cubic],
                          [2.0 * np.maximum(np.abs(c1 / c2), np.sqrt(np.abs(c0 / c2))),
                           2.0 * np.maximum(np.sqrt(np.abs(c1)), np.cbrt(np.abs(0.5 * c0)))],
                          _fujiwara(c3, c2, c1, c0))
        ub = np.where(inf_end, np.where(is_acc0, -bound, bound), ub)
    pa = np.where(prev >= 0, (((c4 * ua + c3) * ua + c2) * ua + c1) * ua + c0, 0.0)
    pb = (((c4 * ub + c3) * ub + c2) * ub + c1) * ub + c0
    at_start = prev < 0
    pa = np.where(at_start, 0.0, pa)
    swap = ua > ub
    xa, xb = np.where(swap, ub, ua), np.where(swap, ua, ub)
    fa, fb = np.where(swap, pb, pa), np.where(swap, pa, pb)
    root = np.where(at_start, ua, 0.0)
    solve = ~at_start & (fam != CRUISE)
    if solve.any():
        i = np.flatnonzero(solve)
        root[i] = _bracketed_root(c4[i], c3[i], c2[i], c1[i], c0[i], xa[i].copy(), xb[i].copy(), fa[i], fb[i])
    # the root's phases (and, for the polish, dP/dx in position units)
    t = durations_cruise(f)
    t[3] = np.where(fam == CRUISE, np.maximum(t[3], 0.0), 0.0)
    for fid, fun in ((NONE, durations_none), (ACC0, durations_acc0), (ACC1, durations_acc1), (ACC01, durations_acc01)):
        sel = fam == fid
        if sel.any():
            tf = fun(f, root)
            t = [np.where(sel, a, b) for a, b in zip(tf, t)]
    polish = ~at_start & (fam != CRUISE)
    if polish.any():
        t = _polish(f, fam, root, t, polish, (c4, c3, c2, c1, c0))
    return t, fam


def _scale(f: Frame, fam: np.ndarray, x: np.ndarray, cubic: np.ndarray) -> np.ndarray:
    """``(P - pd) / polynomial`` of each family (at the root)."""
    J = f.J
    return np.select([cubic, fam == NONE, fam == ACC0, fam == ACC1, fam == ACC01],
                     [0.25 * J, 0.25 * J / x, 0.5 / (J * J * f.aM), 0.5 / (J * J * np.abs(f.am)),
                      1.0 / (24.0 * J * J * f.aM * np.abs(f.am))], 1.0)


def _polish(f: Frame, fam, x, t, sel, coef) -> list[np.ndarray]:
    """Two Newton steps on the exactly integrated end position; kept where the phases stay >= 0."""
    c4, c3, c2, c1, c0 = coef
    funs = {NONE: durations_none, ACC0: durations_acc0, ACC1: durations_acc1, ACC01: durations_acc01}
    i = np.flatnonzero(sel)
    fi = f.take(i)
    xi, famil = x[i], fam[i]
    d = ((4.0 * c4[i] * xi + 3.0 * c3[i]) * xi + 2.0 * c2[i]) * xi + c1[i]
    slope = d * _scale(fi, famil, xi, (famil == NONE) & (c4[i] == 0.0))
    ti = [tk[i] for tk in t]
    for _ in range(2):
        r = endpos(ti, fi.v0, fi.a0, fi.J) - fi.pd
        xn = xi - r / slope
        ok = np.isfinite(xn) & (slope != 0.0) & ((famil != NONE) | (xn > 0.0))
        xn = np.where(ok, xn, xi)
        tn = list(ti)
        for fid, fun in funs.items():
            s = famil == fid
            if s.any():
                tf = fun(fi, xn)
                tn = [np.where(s, a, b) for a, b in zip(tf, tn)]
        T = sum(tn)
        keep = ok & (np.minimum.reduce(tn) >= -1e-12 * T)
        xi = np.where(keep, xn, xi)
        ti = [np.where(keep, a, b) for a, b in zip(tn, ti)]
    out = [tk.copy() for tk in t]
    for k in range(7):
        out[k][i] = ti[k]
    return out
