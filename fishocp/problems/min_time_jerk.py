"""Rest-to-rest minimum-time motion of the jerk-limited triple integrator (Eq. 5.25, 5.28-5.37).

Solved by the ``analytic`` backend (the closed form of :mod:`fishocp.methods.jerk_profiles`,
for this exact problem class only) or numerically (``ipopt``, ``fatrop``: any problem that
describes itself by ``ocp()``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.problem import Problem
from fishocp.core.registry import kinds, register_backend
from fishocp.core.solution import SolveStats
from fishocp.core.status import Status
from fishocp.core.validation import require_finite, require_positive
from fishocp.methods.jerk_profiles import Structure, solve_batch, solve_profile
from fishocp.methods.min_time_ocp import MinTimeOCP
from fishocp.models.triple_integrator import TripleIntegrator
from fishocp.results.trajectory import Arc, ArcKind, ColumnFlow, TrajectorySolution

from . import ocp_backend  # noqa: F401  (registers the numerical backends)
from .ocp import OCP

__all__ = ["MinTimeJerk", "MinTimeBatch", "AnalyticOptions", "solve_analytic"]


@dataclass(frozen=True)
class MinTimeJerk(Problem):
    """Minimum-time rest-to-rest move of ``p''' = j`` with ``|j| <= J``, ``|p'| <= V``, ``|p''| <= A``.

    The virtual model of the BCD (Eq. 5.25); the seed's bang-bang (Eq. 5.34)
    and bang-off-bang-bang (Eq. 5.37) profiles are its solutions when the
    acceleration bound is inactive.

    Parameters
    ----------
    start, target
        Initial and final positions, m (depth for the BCD).  Either order.
    jerk_max
        Jerk bound ``J``, m/s^3 (the ``û_max K_s`` of Eq. 5.27).
    velocity_max
        Velocity bound ``V``, m/s (the ``x2max K_s`` of Eq. 5.36); ``inf`` for none.
    acceleration_max
        Acceleration bound ``A``, m/s^2; ``inf`` for none.

    Examples
    --------
    >>> sol = MinTimeJerk(5.0, 5.05, jerk_max=3.955e-3, velocity_max=0.0208).solve()
    >>> sol.structure, round(sol.final_time, 3)
    ('bang-bang', 7.393)
    """

    kind: ClassVar[str] = "min_time_jerk"

    start: float
    target: float
    jerk_max: float
    velocity_max: float = math.inf
    acceleration_max: float = math.inf

    def __post_init__(self) -> None:
        require_finite("start", self.start)
        require_finite("target", self.target)
        require_positive("jerk_max", self.jerk_max)
        require_positive("velocity_max", self.velocity_max, allow_inf=True)
        require_positive("acceleration_max", self.acceleration_max, allow_inf=True)
        if self.start == self.target:
            raise ProblemError(f"`target` must differ from `start` (both {self.start!r}): there is no move to plan")

    @property
    def model(self) -> TripleIntegrator:
        """The triple integrator of Eq. 5.25."""
        return TripleIntegrator()

    @property
    def distance(self) -> float:
        """``|target - start|``, m."""
        return abs(self.target - self.start)

    def ocp(self) -> MinTimeOCP:
        """The problem as a generic minimum-time OCP, for numerical backends.

        The initial guess is a quintic rest-to-rest blend over 1.5 times a
        lower bound of the final time; it does not use the closed form.
        """
        d = self.target - self.start
        v_peak = min(self.velocity_max, (self.distance * math.sqrt(self.jerk_max) / 2) ** (2 / 3))
        a_peak = min(self.acceleration_max, math.sqrt(v_peak * self.jerk_max))
        t_lower = 4 * (self.distance / (2 * self.jerk_max)) ** (1 / 3)
        t_guess = 1.5 * max(t_lower, self.distance / v_peak)
        big = np.inf

        def guess(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            s = np.clip(t / t_guess, 0.0, 1.0)
            p = self.start + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
            v = d / t_guess * (30 * s**2 - 60 * s**3 + 30 * s**4)
            a = d / t_guess**2 * (60 * s - 180 * s**2 + 120 * s**3)
            j = np.clip(d / t_guess**3 * (60 - 360 * s + 360 * s**2), -self.jerk_max, self.jerk_max)
            return np.column_stack([p, v, a]), j[:, None]

        return MinTimeOCP(
            model=self.model,
            x0=np.array([self.start, 0.0, 0.0]),
            xf=np.array([self.target, 0.0, 0.0]),
            u_lb=np.array([-self.jerk_max]),
            u_ub=np.array([self.jerk_max]),
            x_lb=np.array([-big, -self.velocity_max, -self.acceleration_max]),
            x_ub=np.array([big, self.velocity_max, self.acceleration_max]),
            x_scale=np.array([self.distance, v_peak, a_peak]),
            x_offset=np.array([self.start, 0.0, 0.0]),  # positions relative to the start: a small move far out stays exact
            u_scale=np.array([self.jerk_max]),
            time_guess=t_guess,
            guess=guess,
        )

    def to_ocp(self, intervals: int = 100) -> OCP:
        """The same move as a general :class:`fishocp.OCP` (what the numerical backends solve)."""
        return OCP.from_min_time(self.ocp(), intervals=intervals)

    def kinematics(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Position, velocity, acceleration: the states themselves, (n, 3)."""
        return np.asarray(x)[:, :3]

    def derived_quantities(self, x: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """Nothing beyond states and jerk."""
        return {}

    @classmethod
    def batch(cls, start: ArrayLike, target: ArrayLike, jerk_max: ArrayLike,
              velocity_max: ArrayLike = math.inf, acceleration_max: ArrayLike = math.inf) -> MinTimeBatch:
        """Closed-form final times and structures of many problems at once (vectorised, no loop).

        Inputs broadcast against each other; validation is vectorised too and
        names the first offending index.

        Returns
        -------
        MinTimeBatch
            ``final_time`` (n,), ``structure`` (n,) strings, ``durations`` (n, 7).
        """
        arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (start, target, jerk_max, velocity_max, acceleration_max)))
        s, g, j, v, a = (np.atleast_1d(x) for x in arrays)
        for name, arr, rule, bad in (
            ("start", s, "finite", ~np.isfinite(s)),
            ("target", g, "finite", ~np.isfinite(g)),
            ("jerk_max", j, "finite and > 0", ~(np.isfinite(j) & (j > 0))),
            ("velocity_max", v, "> 0 (inf allowed)", ~(v > 0)),
            ("acceleration_max", a, "> 0 (inf allowed)", ~(a > 0)),
            ("target", g, "different from start", g == s),
        ):
            if bad.any():
                i = int(np.flatnonzero(bad.ravel())[0])
                raise ProblemError(f"`{name}` must be {rule} (index {i}: got {arr.ravel()[i]!r})")
        final_time, code, durations = solve_batch(s, g, j, a, v)
        names = np.array([m.value for m in Structure])
        return MinTimeBatch(final_time=final_time, structure=names[code], durations=durations)


@dataclass(frozen=True)
class MinTimeBatch:
    """Result of :meth:`MinTimeJerk.batch`.

    Attributes
    ----------
    final_time
        Minimum times, s, shape (n,).
    structure
        Profile names (``"bang-bang"``, ``"bang-off-bang"``, ...), shape (n,).
    durations
        Phase durations ``[Tj, Ta, Tj, Tv, Tj, Ta, Tj]``, s, shape (n, 7).
    """

    final_time: np.ndarray
    structure: np.ndarray
    durations: np.ndarray


@dataclass(frozen=True)
class AnalyticOptions:
    """The analytic backend has no options (a closed form does not iterate)."""


@register_backend("analytic", supports=kinds("min_time_jerk"), options=AnalyticOptions, priority=100)
def solve_analytic(problem: MinTimeJerk, options: AnalyticOptions) -> TrajectorySolution:
    """Closed-form solution: arcs of constant jerk, exact piecewise-polynomial sampling."""
    start = time.perf_counter()
    profile = solve_profile(problem.start, problem.target, problem.jerk_max,
                            problem.acceleration_max, problem.velocity_max)
    t, states = profile.knots()
    jerks = np.append(profile.jerks, profile.jerks[-1])[:, None]
    arcs, t0 = [], 0.0
    for duration, jerk in zip(profile.durations, profile.jerks):
        kind = ArcKind.BOUNDARY if jerk == 0 else (ArcKind.UPPER if jerk > 0 else ArcKind.LOWER)
        arcs.append(Arc(kind, t0, float(duration)))
        t0 += float(duration)

    flow = ColumnFlow(profile.evaluate, 3)  # a class, not a closure: the solution pickles and saves
    model = problem.model
    return TrajectorySolution(
        problem=problem, status=Status.OPTIMAL, solver="analytic",
        message=f"closed form ({profile.structure.value})",
        stats=SolveStats(wall_time=time.perf_counter() - start, iterations=0, backend_status="closed_form"),
        t=t, x=states, u=jerks, state_names=model.state_names, input_names=model.input_names,
        structure=profile.structure.value, switch_times=np.asarray(profile.switch_times), arcs=tuple(arcs), flow=flow)
