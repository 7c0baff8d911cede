"""The ``analytic`` backend: closed-form minimum-time profiles for :class:`MinTimeJerk`."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..problems.min_time import MinTimeJerk
from ..solution import SolveStats
from ..status import Status
from ..trajectory import Arc, ArcKind, TrajectorySolution
from .jerk_profiles import solve_profile
from .registry import register_backend

__all__ = ["AnalyticOptions", "solve_analytic"]


@dataclass(frozen=True)
class AnalyticOptions:
    """The analytic backend has no options (a closed form does not iterate)."""


@register_backend("analytic", problems=(MinTimeJerk,), options=AnalyticOptions, priority=100)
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

    def flow(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        values = profile.evaluate(tt)
        return values[:, :3], values[:, 3:4]

    model = problem.model
    return TrajectorySolution(
        problem=problem, status=Status.OPTIMAL, solver="analytic",
        message=f"closed form ({profile.structure.value})",
        stats=SolveStats(wall_time=time.perf_counter() - start, iterations=0, backend_status="closed_form"),
        t=t, x=states, u=jerks, state_names=model.state_names, input_names=model.input_names,
        structure=profile.structure.value, switch_times=np.asarray(profile.switch_times), arcs=tuple(arcs), flow=flow)
