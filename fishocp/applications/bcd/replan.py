"""Re-planning the BCD's depth move from its measured, moving state when the target changes mid-dive.

The new plan is the virtual triple-integrator problem of Eq. 5.25-5.27 (the jerk bound of
Eq. 5.27 at the current depth, the velocity bound of Eq. 5.36) from the estimated depth,
velocity and acceleration to the new depth: a :class:`~fishocp.MinTimeJerk` with a moving
start, solved in closed form.  The reference tracked afterwards is the old plan up to the
re-planning instant and the new plan (sampled from that instant) after it.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.models.bcd import BCD
from fishocp.problems.min_time_jerk import MinTimeJerk
from fishocp.results.trajectory import Samples, TrajectorySolution

from .depth_change import BCDMinTimeDepthChange

__all__ = ["acceleration_of", "replanned_problem", "replan", "splice"]

REFERENCE_NAMES = ("position", "velocity", "acceleration", "jerk")


def acceleration_of(model: BCD) -> ca.Function:
    """``(depth, velocity, gas volume) -> acceleration`` of Eq. 5.16 (m/s^2; the input does not enter it)."""
    x = ca.SX.sym("x", model.nx)
    return ca.Function("acceleration", [x], [model.f(x, 0)[1]])


def replanned_problem(planning: BCDMinTimeDepthChange, plan: MinTimeJerk, state: np.ndarray, acceleration: float,
                      target: float) -> MinTimeJerk:
    """The plan's problem re-posed from ``state`` = ``(depth (m), velocity (m/s))`` and ``acceleration``
    (m/s^2) to ``target`` (m): the jerk bound of Eq. 5.27 at the current depth scaled as in ``plan``,
    ``plan``'s velocity bound.

    Raises
    ------
    ProblemError
        The new target is the current depth at rest, or no profile reaches it.
    """
    depth, velocity = float(state[0]), float(state[1])
    model = planning.model
    scale = plan.jerk_max / model.jerk_bound(planning.start, safety=planning.input_safety)
    jerk = scale * model.jerk_bound(max(depth, 0.0), safety=planning.input_safety)
    return dataclasses.replace(plan, start=depth, target=float(target), jerk_max=jerk, start_velocity=velocity,
                               start_acceleration=float(acceleration))


def replan(planning: BCDMinTimeDepthChange, plan: MinTimeJerk, state: np.ndarray, acceleration: float,
           target: float) -> TrajectorySolution:
    """The closed-form solution of :func:`replanned_problem` (a braked start is usable, status ``not_certified``)."""
    sol = replanned_problem(planning, plan, state, acceleration, target).solve("analytic")
    if not sol.status.has_solution:
        raise ProblemError(f"re-planning to {target!r} m from depth {state[0]!r} m, velocity {state[1]!r} m/s "
                           f"failed: {sol.message}")
    return sol


def splice(reference: Samples, k: int, new_plan: TrajectorySolution, steps: int, dt: float) -> Samples:
    """``reference`` up to sample ``k``, then ``new_plan`` sampled every ``dt`` s for ``steps`` samples."""
    new = new_plan.sample(np.arange(steps) * dt)
    t = np.arange(k + steps) * dt
    values = {name: np.concatenate((np.asarray(reference[name])[:k], np.asarray(new[name]))) for name in
              REFERENCE_NAMES}
    return Samples(t=t, values=values)


def reference_input(model: BCD, reference: Any) -> np.ndarray:
    """The gas rate the plant would need along ``reference`` (the inverse dynamics of Eq. 5.16)."""
    _, rate = model.inverse_dynamics_many(reference.position, reference.velocity, reference.acceleration,
                                          reference.jerk)
    return rate
