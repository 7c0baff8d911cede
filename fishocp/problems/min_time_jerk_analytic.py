"""The ``analytic`` backend of :class:`~fishocp.MinTimeJerk`, prescribed durations and synchronised axes.

Statuses say what the closed form certifies: ``optimal`` for the time-optimal profile of a
start inside the bounds; ``not_certified`` (a usable trajectory, not ok) when the start
violates a bound or cannot avoid violating one, so that a brake pre-phase brings it back
first (the rest is time-optimal from the braked state, but no bound-respecting profile of
the move exists at all); ``feasible`` for a prescribed duration longer than the minimum.
A ``minimum_duration`` longer than the minimum time gives the shortest move of at least that
duration (``optimal``: no shorter duration that long exists).  Position limits are checked,
not planned around: a profile leaving them raises :class:`~fishocp.ProblemError` naming the
limit (the numerical backends impose them as bounds instead).
"""
from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.registry import kinds, register_backend
from fishocp.core.solution import SolveStats
from fishocp.core.status import Status
from fishocp.methods.jerk_arcs import position_range
from fishocp.methods.jerk_profiles import JerkProfile, minimum_duration, synchronize
from fishocp.results.trajectory import Arc, ArcKind, ColumnFlow, TrajectorySolution

from .min_time_jerk import MinTimeJerk
from .min_time_jerk_batch import FIELD_NAMES

__all__ = ["AnalyticOptions", "solve_analytic", "solve_duration", "synchronize_axes", "SynchronizedPlan"]


@dataclass(frozen=True)
class AnalyticOptions:
    """The analytic backend has no options (a closed form does not iterate)."""


def _closed_form_applies(problem: Any) -> bool:
    """Exactly :class:`MinTimeJerk` (not a subclass that may change ``ocp()``), with bounds in the closed form's domain."""
    if not kinds("min_time_jerk")(problem):
        return False
    (vmin, vmax), (amin, amax) = problem.velocity_bounds, problem.acceleration_bounds
    return vmin < 0.0 < vmax and amin < 0.0 < amax and math.isfinite(problem.jerk_max) and problem.jerk_max > 0.0


def _merged(durations: np.ndarray, jerks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Adjacent arcs of equal jerk as one (the phase layout splits a ``-J`` arc where the acceleration crosses 0)."""
    d, j = [], []
    for dt, jj in zip(durations, jerks):
        if dt <= 0.0:
            continue
        if j and jj == j[-1]:
            d[-1] += dt
        else:
            d.append(float(dt))
            j.append(float(jj))
    return np.array(d), np.array(j)


def solution_from_profile(problem: MinTimeJerk, profile: Any, status: Status, message: str, started: float,
                          structure: str | None = None) -> TrajectorySolution:
    """A :class:`TrajectorySolution` of ``problem`` from a closed-form profile: arcs, exact nodes and sampling."""
    if isinstance(profile, JerkProfile):  # rest to rest: the nodes as they always were
        t, states = profile.knots()
        durations, jerks = profile.durations, profile.jerks
    else:
        durations, jerks = _merged(*profile.arcs())
        t = np.concatenate(([0.0], np.cumsum(durations)))
        states = profile.evaluate(t)[:, :3]
    if not (np.isfinite(t).all() and np.isfinite(states).all()):  # magnitudes whose arcs leave float64
        raise ProblemError(f"the closed-form profile of this move leaves the float64 range (final time {float(t[-1])!r} s, "
                           f"jerk_max = {problem.jerk_max!r} m/s^3): its states cannot be evaluated; rescale the units")
    u = np.append(jerks, jerks[-1] if jerks.size else 0.0)[:, None]
    J = problem.jerk_max
    arcs, t0 = [], 0.0
    for duration, jerk in zip(durations, jerks):
        kind = (ArcKind.BOUNDARY if jerk == 0 else ArcKind.UPPER if jerk == J else ArcKind.LOWER if jerk == -J
                else ArcKind.FREE)
        arcs.append(Arc(kind, t0, float(duration)))
        t0 += float(duration)
    model = problem.model
    name = structure or profile.structure.value
    return TrajectorySolution(
        problem=problem, status=status, solver="analytic", message=message,
        stats=SolveStats(wall_time=time.perf_counter() - started, iterations=0, backend_status="closed_form"),
        t=t, x=states, u=u, state_names=model.state_names, input_names=model.input_names, structure=name,
        switch_times=t[1:-1].copy(), arcs=tuple(arcs),
        flow=ColumnFlow(profile.evaluate, 3))  # a class, not a closure: the solution pickles and saves


def _brake_note(profile: Any) -> str:
    tb = float(np.sum(getattr(profile, "brake_durations", 0.0)))
    return (f"; the start violates a bound or cannot avoid violating one: a brake pre-phase of {tb:.6g} s brings it "
            "back (within the bounds from then on, time-optimal after it); no profile of this move respects the "
            "bounds throughout, so the minimum time is not certified")


def check_position_limits(problem: MinTimeJerk, sol: TrajectorySolution) -> TrajectorySolution:
    """``sol`` itself when its positions stay within ``problem``'s position limits (exact extrema).

    Raises
    ------
    ProblemError
        The profile leaves a position limit (names ``position_min`` or ``position_max``).
    """
    pmin, pmax = problem.position_bounds
    if math.isinf(pmin) and math.isinf(pmax):
        return sol
    lo, hi = position_range(sol.t, sol.x, sol.u[:-1, 0])
    for name, bad, value, limit in (("position_max", hi > pmax, hi, pmax), ("position_min", lo < pmin, lo, pmin)):
        if bad:
            raise ProblemError(f"`{name}` = {limit!r} m is exceeded: the closed-form profile reaches {value!r} m "
                               "(position limits are checked, not planned around, by the analytic backend; "
                               "solve with solver='ipopt' to impose them)")
    return sol


@register_backend("analytic", supports=_closed_form_applies, options=AnalyticOptions, priority=100)
def solve_analytic(problem: MinTimeJerk, options: AnalyticOptions) -> TrajectorySolution:
    """Closed-form solution: arcs of constant jerk, exact piecewise-polynomial sampling."""
    started = time.perf_counter()
    profile = problem.profile()
    if problem.minimum_duration > profile.final_time:
        return check_position_limits(problem, _at_least(problem, profile, started))
    braked = float(np.sum(getattr(profile, "brake_durations", 0.0))) > 0.0
    message = f"closed form ({profile.structure.value})" + (_brake_note(profile) if braked else "")
    return check_position_limits(problem, solution_from_profile(
        problem, profile, Status.NOT_CERTIFIED if braked else Status.OPTIMAL, message, started))


def _at_least(problem: MinTimeJerk, fastest: Any, started: float) -> TrajectorySolution:
    """The shortest move of at least ``problem.minimum_duration``: that duration unless it is blocked,
    else the end of the blocked interval (the smallest feasible duration after it)."""
    sync = synchronize([(*problem.start_state, *problem.target_state, *problem.limits)],
                       min_duration=problem.minimum_duration)
    prof = sync.profiles[0]
    braked = prof.structure.value.startswith("brake")
    message = (f"closed form, minimum duration {problem.minimum_duration:.6g} s -> {sync.duration:.6g} s "
               f"({prof.structure.value}; minimum time {fastest.final_time:.6g} s)")
    return solution_from_profile(problem, prof, Status.NOT_CERTIFIED if braked else Status.OPTIMAL,
                                 message + (_brake_note(fastest) if braked else ""), started)


def solve_duration(problem: MinTimeJerk, duration: float) -> TrajectorySolution:
    """The move of ``problem`` taking exactly ``duration`` s.

    At the minimum time it is the time-optimal profile (status as :func:`solve_analytic`);
    longer, a resting target is reached by the time-optimal move and then held, a moving one
    by the blend of the two extremal profiles of that duration (``blend``: jerk between
    ``-J`` and ``J``), status ``feasible``.

    Raises
    ------
    ProblemError
        ``duration`` is shorter than the minimum time or lies in a blocked interval (no profile of
        that length reaches the target within the bounds).
    """
    started = time.perf_counter()
    prof = minimum_duration(*problem.start_state, *problem.target_state, *problem.limits, duration=duration,
                            names=FIELD_NAMES)
    braked = prof.structure.value.startswith("brake")
    tmin = problem.profile().final_time
    exact = prof.final_time <= tmin * (1 + 1e-12)
    status = Status.NOT_CERTIFIED if braked else (Status.OPTIMAL if exact else Status.FEASIBLE)
    message = (f"closed form, prescribed duration {float(duration):.6g} s ({prof.structure.value}; minimum time "
               f"{tmin:.6g} s)") + (_brake_note(problem.profile()) if braked else "")
    return check_position_limits(problem, solution_from_profile(problem, prof, status, message, started))


@dataclass(frozen=True)
class SynchronizedPlan:
    """Several axes finishing together (:meth:`MinTimeJerk.synchronized`).

    Attributes
    ----------
    duration
        The common duration, s.
    mode
        ``"time"`` or ``"phase"``: the synchronisation used.
    message
        Why phase synchronisation fell back to time synchronisation (empty otherwise).
    solutions
        One :class:`TrajectorySolution` per axis, in the given order, each lasting ``duration``.
    """

    duration: float
    mode: str
    message: str
    solutions: tuple[TrajectorySolution, ...]

    def sample(self, t: Any) -> np.ndarray:
        """``(n_axes, n_t, 3)`` position, velocity and acceleration of every axis at the times ``t``, s."""
        return np.stack([s.sample(t).states for s in self.solutions])


def synchronize_axes(axes: Sequence[MinTimeJerk], mode: str = "time") -> SynchronizedPlan:
    """Time- or phase-synchronised profiles of several :class:`MinTimeJerk` axes.

    ``"time"``: every axis ends at the smallest common duration (at least every axis's
    ``minimum_duration``) that none has blocked, on the profile of that duration
    (:func:`solve_duration`).  ``"phase"``: when the boundary data of
    all axes are collinear, one profile scaled per axis (straight-line motion in the axes'
    space); otherwise time synchronisation, with the reason in ``message``.

    Raises
    ------
    ProblemError
        An axis is not a :class:`MinTimeJerk`, ``mode`` is unknown, no axis is given, or an
        axis's profile leaves its position limits.
    """
    started = time.perf_counter()
    if isinstance(axes, (str, bytes, MinTimeJerk)) or not isinstance(axes, Iterable):
        raise ProblemError(f"`axes` must be a sequence of MinTimeJerk problems (got {type(axes).__name__}: {axes!r})")
    axes = list(axes)
    if not isinstance(mode, str) or mode not in ("time", "phase"):
        raise ProblemError(f"`mode` must be 'time' or 'phase' (got {mode!r})")
    if not axes:
        raise ProblemError("`axes` must hold at least one MinTimeJerk problem")
    for i, ax in enumerate(axes):
        if not isinstance(ax, MinTimeJerk):
            raise ProblemError(f"axis {i} must be a MinTimeJerk (got {type(ax).__name__})")
    sync = synchronize([(*ax.start_state, *ax.target_state, *ax.limits) for ax in axes], mode=mode,
                       min_duration=max(ax.minimum_duration for ax in axes))
    solutions = []
    for ax, prof in zip(axes, sync.profiles):
        braked = prof.structure.value.startswith("brake")
        status = Status.NOT_CERTIFIED if braked else Status.FEASIBLE
        msg = f"closed form, {sync.mode}-synchronised to {sync.duration:.6g} s ({prof.structure.value})"
        solutions.append(check_position_limits(ax, solution_from_profile(ax, prof, status, msg, started)))
    return SynchronizedPlan(sync.duration, sync.mode, sync.message, tuple(solutions))
