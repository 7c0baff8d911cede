"""Event triggers of the dropout-aware MPC: when the remote side sends a new plan.

Each trigger is a small frozen object with ``should_update(x, x_pred, t, ...)``
: ``x`` is the observed (augmented) state, ``x_pred`` the state the
robot's buffer/predictor assumes, both known to the remote side through its mirror.
The keywords carry what the loop knows beyond the states: the cost of the robot's
buffered plan and of the fresh optimum (:class:`CostRiseTrigger`), and the inputs the
robot will apply if no packet arrives together with the fresh plan and the channel's
delivery probability (:class:`InputGapTrigger`).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_in, require_nonnegative

__all__ = ["TriggerKind", "StateErrorTrigger", "CostRiseTrigger", "PeriodicTrigger", "InputGapTrigger",
           "make_trigger"]


class TriggerKind(enum.StrEnum):
    """Which rule decides that a new plan is sent."""

    STATE_ERROR = "state_error"
    """``||x_pred - x|| > sigma ||x||``: the PETC rule Eq. 4.19 on the plan's prediction."""
    COST_RISE = "cost_rise"
    """The buffered plan's cost-to-go exceeds the optimal one by more than a threshold."""
    PERIODIC = "periodic"
    """Send at every slot (the time-triggered MPC)."""
    INPUT_GAP = "input_gap"
    """The robot's next inputs without a packet deviate from the fresh plan by more than a floor,
    over a window sized by the channel's delivery probability."""


@dataclass(frozen=True)
class StateErrorTrigger:
    """Eq. 4.19 applied to the predicted state: trigger when ``||x_pred - x|| > sigma ||x||``.

    Attributes
    ----------
    sigma
        Relative threshold, >= 0.
    """

    sigma: float = 0.2

    def __post_init__(self) -> None:
        require_nonnegative("sigma", self.sigma)

    def should_update(self, x: np.ndarray, x_pred: np.ndarray, t: float, *, plan_cost: float | None = None,
                      optimal_cost: float | None = None, robot_inputs: np.ndarray | None = None,
                      plan_inputs: np.ndarray | None = None, p_deliver: float = 1.0) -> bool:
        """Whether the prediction error breaks Eq. 4.19."""
        return float(np.linalg.norm(x_pred - x)) > self.sigma * float(np.linalg.norm(x))


@dataclass(frozen=True)
class CostRiseTrigger:
    """Trigger when ``J_plan(x) - J*(x) > threshold * J*(x) + floor``.

    ``J_plan`` is the cost-to-go of playing the robot's remaining buffer from the
    observed state (then the terminal cost), ``J*`` the fresh MPC optimum; an empty
    buffer has no plan cost and falls back to the state-error rule with ``sigma``.

    Attributes
    ----------
    threshold
        Relative suboptimality allowed, >= 0.
    floor
        Absolute allowance (cost units), >= 0, so that noise near the target does not trigger.
    sigma
        Threshold of the state-error rule used when the buffer is empty, >= 0.
    """

    threshold: float = 0.5
    floor: float = 0.05
    sigma: float = 0.2

    def __post_init__(self) -> None:
        for name in ("threshold", "floor", "sigma"):
            require_nonnegative(name, getattr(self, name))

    def should_update(self, x: np.ndarray, x_pred: np.ndarray, t: float, *, plan_cost: float | None = None,
                      optimal_cost: float | None = None, robot_inputs: np.ndarray | None = None,
                      plan_inputs: np.ndarray | None = None, p_deliver: float = 1.0) -> bool:
        """Whether the buffered plan has become too expensive."""
        if plan_cost is None or optimal_cost is None:
            return StateErrorTrigger(self.sigma).should_update(x, x_pred, t)
        return plan_cost - optimal_cost > self.threshold * optimal_cost + self.floor


@dataclass(frozen=True)
class PeriodicTrigger:
    """Always send (time-triggered MPC)."""

    def should_update(self, x: np.ndarray, x_pred: np.ndarray, t: float, *, plan_cost: float | None = None,
                      optimal_cost: float | None = None, robot_inputs: np.ndarray | None = None,
                      plan_inputs: np.ndarray | None = None, p_deliver: float = 1.0) -> bool:
        """Always ``True``."""
        return True


@dataclass(frozen=True)
class InputGapTrigger:
    """Send when what the robot will do without a packet strays from the fresh optimum.

    The remote side rolls its mirror of the robot forward -- the buffered plan, then the
    clipped PETC law Eq. 4.18 on the robot's predictor -- and compares the next ``M`` of those
    inputs with the fresh MPC plan:

    .. math::  D_M = \\sum_{j < M} (u_{robot,j} - u^*_j)^2 > floor, \\qquad M = \\lceil 1 / p \\rceil + 1,

    with ``p`` the probability that a packet gets through: ``1 / p`` is the expected number of
    attempts until one does, so a lossy link makes waiting more expensive and the trigger
    fires earlier.  The floor is an absolute deadband in input space (rad^2): unlike the
    relative rule of Eq. 4.19, whose threshold ``sigma ||x_bar||`` shrinks to zero at the
    target, heading noise near the target does not trigger.

    Attributes
    ----------
    floor
        Deadband, rad^2 (>= 0).
    p_deliver
        Delivery probability in (0, 1]; ``None`` takes the channel's (``1 -`` Bernoulli loss
        times ``1 -`` the Gilbert-Elliott stationary loss), which the loop passes in.
    """

    floor: float = 0.03
    p_deliver: float | None = None

    def __post_init__(self) -> None:
        require_nonnegative("floor", self.floor)
        if self.p_deliver is not None:
            require_in("p_deliver", self.p_deliver, 0.0, 1.0)

    def window(self, p_deliver: float = 1.0) -> int:
        """``M = ceil(1 / p) + 1`` samples, ``p`` this trigger's :attr:`p_deliver` or else the given one."""
        p = self.p_deliver if self.p_deliver is not None else p_deliver
        return int(math.ceil(1.0 / max(float(p), 1e-3) - 1e-12)) + 1

    def gap(self, robot_inputs: np.ndarray, plan_inputs: np.ndarray, p_deliver: float = 1.0) -> float:
        """``D_M`` of the robot's next inputs against the plan, rad^2."""
        m = self.window(p_deliver)
        r, u = np.asarray(robot_inputs, float)[:m], np.asarray(plan_inputs, float)[:m]
        m = min(r.size, u.size)
        return float(np.sum((r[:m] - u[:m]) ** 2))

    def should_update(self, x: np.ndarray, x_pred: np.ndarray, t: float, *, plan_cost: float | None = None,
                      optimal_cost: float | None = None, robot_inputs: np.ndarray | None = None,
                      plan_inputs: np.ndarray | None = None, p_deliver: float = 1.0) -> bool:
        """Whether ``D_M > floor`` (always ``True`` when the robot's inputs are not given)."""
        if robot_inputs is None or plan_inputs is None:
            return True
        return self.gap(robot_inputs, plan_inputs, p_deliver) > self.floor


Trigger = StateErrorTrigger | CostRiseTrigger | PeriodicTrigger | InputGapTrigger


def make_trigger(kind: TriggerKind | str, sigma: float = 0.2, threshold: float = 0.5,
                 floor: float = 0.05, *, gap_floor: float = 0.03, p_deliver: float | None = None) -> Trigger:
    """Build a trigger from its kind and parameters (problem files).

    ``floor`` is the cost-rise trigger's allowance, ``gap_floor`` and ``p_deliver`` the input-gap
    trigger's deadband (rad^2) and delivery probability.
    """
    try:
        kind = TriggerKind(kind)
    except ValueError as exc:
        raise ProblemError(f"`trigger` must be one of {[k.value for k in TriggerKind]} (got {kind!r})") from exc
    if kind is TriggerKind.STATE_ERROR:
        return StateErrorTrigger(sigma)
    if kind is TriggerKind.COST_RISE:
        return CostRiseTrigger(threshold, floor, sigma)
    if kind is TriggerKind.INPUT_GAP:
        return InputGapTrigger(gap_floor, p_deliver)
    return PeriodicTrigger()
