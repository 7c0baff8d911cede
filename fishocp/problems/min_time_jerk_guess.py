"""Initial guesses of the numerical minimum-time jerk problem (independent of the closed form).

Classes rather than closures so that the OCP built from a problem can be pickled.
"""
from __future__ import annotations

import numpy as np

__all__ = ["RestGuess", "QuinticGuess"]


class RestGuess:
    """Quintic rest-to-rest blend from ``start`` over ``d`` m in ``t_guess`` s; jerk clipped to ``+-jerk_max``."""

    def __init__(self, start: float, d: float, t_guess: float, jerk_max: float) -> None:
        self.start, self.d, self.t_guess, self.jerk_max = start, d, t_guess, jerk_max

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d, tg = self.d, self.t_guess
        s = np.clip(t / tg, 0.0, 1.0)
        p = self.start + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
        v = d / tg * (30 * s**2 - 60 * s**3 + 30 * s**4)
        a = d / tg**2 * (60 * s - 180 * s**2 + 120 * s**3)
        j = np.clip(d / tg**3 * (60 - 360 * s + 360 * s**2), -self.jerk_max, self.jerk_max)
        return np.column_stack([p, v, a]), j[:, None]


class QuinticGuess:
    """The quintic matching ``[p, v, a]`` at both ends over ``t_guess`` s; jerk clipped to ``+-jerk_max``."""

    def __init__(self, x0: np.ndarray, xf: np.ndarray, t_guess: float, jerk_max: float) -> None:
        T = t_guess
        p0, v0, a0 = (float(x) for x in x0)
        p1, v1, a1 = (float(x) for x in xf)
        # p(t) = c0 + c1 t + ... + c5 t^5 with the six end conditions
        A = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]])
        b = np.array([p1 - (p0 + v0 * T + 0.5 * a0 * T * T), v1 - (v0 + a0 * T), a1 - a0])
        self.c = np.concatenate(([p0, v0, 0.5 * a0], np.linalg.solve(A, b)))
        self.T, self.jerk_max = T, jerk_max

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tt = np.clip(t, 0.0, self.T)
        c = self.c
        p = np.polynomial.polynomial.polyval(tt, c)
        v = np.polynomial.polynomial.polyval(tt, c[1:] * np.arange(1, 6))
        a = np.polynomial.polynomial.polyval(tt, c[2:] * np.array([2.0, 6.0, 12.0, 20.0]))
        j = np.polynomial.polynomial.polyval(tt, c[3:] * np.array([6.0, 24.0, 60.0]))
        return np.column_stack([p, v, a]), np.clip(j, -self.jerk_max, self.jerk_max)[:, None]
