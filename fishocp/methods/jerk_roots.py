"""Bounded root solves of the extremal chain's family polynomials (:mod:`~fishocp.methods.jerk_chain`).

Roots of quadratics without cancellation, a bound on the roots of a quartic, and the
bracketed Newton/bisection solve: every step stays inside a bracket that at least halves on
a bisection, so a root of a double is found in at most ``_MAX_STEPS`` steps (no open-ended
iteration).  Elementwise on 1-D arrays.
"""
from __future__ import annotations

import numpy as np

__all__: list[str] = []

_EPS = np.finfo(float).eps
_MAX_STEPS = 100  # Newton/bisection steps of one root (bisection alone needs ~64 to exhaust a double)


def _quad_roots(b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roots ``x_lo <= x_hi`` of ``x^2 + b x + c`` (NaN when complex), without cancellation."""
    disc = b * b - 4.0 * c
    q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
    r1, r2 = q, c / q
    return np.minimum(r1, r2), np.maximum(r1, r2)


def _fujiwara(c3, c2, c1, c0) -> np.ndarray:
    """Bound on the magnitude of the roots of the monic quartic ``x^4 + c3 x^3 + c2 x^2 + c1 x + c0``."""
    return 2.0 * np.maximum.reduce([np.abs(c3), np.sqrt(np.abs(c2)), np.cbrt(np.abs(c1)),
                                    np.sqrt(np.sqrt(np.abs(0.5 * c0))), np.full_like(c0, 1e-300)])


def _bracketed_root(c4, c3, c2, c1, c0, xa, xb, pa, pb) -> np.ndarray:
    """Root of ``c4 x^4 + ... + c0`` in ``[xa, xb]`` where the signs ``pa``, ``pb`` differ (or one is 0).

    Newton steps that stay inside the shrinking bracket, bisection otherwise; the loop ends
    when every row has converged (step or bracket below 4 ulp) or after ``_MAX_STEPS``.
    """
    x = np.where(pa == 0.0, xa, np.where(pb == 0.0, xb, 0.5 * (xa + xb)))
    secant = xa - pa * (xb - xa) / (pb - pa)
    x = np.where((pa != 0.0) & (pb != 0.0) & (secant > xa) & (secant < xb), secant, x)
    active = np.flatnonzero((pa != 0.0) & (pb != 0.0))
    neg_a = pa < 0.0
    for _ in range(_MAX_STEPS):
        if active.size == 0:
            break
        xs, lo, hi, na = x[active], xa[active], xb[active], neg_a[active]
        d4, d3, d2, d1, d0 = c4[active], c3[active], c2[active], c1[active], c0[active]
        p = (((d4 * xs + d3) * xs + d2) * xs + d1) * xs + d0
        dp = ((4.0 * d4 * xs + 3.0 * d3) * xs + 2.0 * d2) * xs + d1
        left = (p < 0.0) == na  # the root is to the right of xs
        lo = np.where(left, xs, lo)
        hi = np.where(left, hi, xs)
        step = p / dp
        xn = xs - step
        inside = (xn >= lo) & (xn <= hi)
        tiny = 4.0 * _EPS * np.maximum(np.abs(lo), np.abs(hi))
        # a tiny Newton step counts as converged only if it stays in the bracket: next to a zero of the
        # linearisation outside it (a root of rounding size at 0 when dc ~ 0) Newton stalls at the bracket end
        done = (p == 0.0) | (inside & (np.abs(step) <= tiny)) | (hi - lo <= tiny)
        x[active] = np.where(done, np.where(inside & (p != 0.0), xn, xs),
                             np.where(inside & (xn > lo) & (xn < hi), xn, 0.5 * (lo + hi)))
        xa[active], xb[active] = lo, hi
        active = active[~done]
    return x
