"""Event triggers of the dropout-aware MPC: when the remote side sends a new plan.

Each trigger is a small frozen object with ``should_update(x, x_pred, t, ...)``
: ``x`` is the observed (augmented) state, ``x_pred`` the state the
robot's buffer/predictor assumes, both known to the remote side through its mirror.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_nonnegative

__all__ = ["TriggerKind", "StateErrorTrigger", "CostRiseTrigger", "PeriodicTrigger", "make_trigger"]


class TriggerKind(enum.StrEnum):
    """Which rule decides that a new plan is sent."""

    STATE_ERROR = "state_error"
    """``||x_pred - x|| > sigma ||x||``: the PETC rule Eq. 4.19 on the plan's prediction."""
    COST_RISE = "cost_rise"
    """The buffered plan's cost-to-go exceeds the optimal one by more than a threshold."""
    PERIODIC = "periodic"
    """Send at every slot (the time-triggered MPC)."""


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
                      optimal_cost: float | None = None) -> bool:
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
                      optimal_cost: float | None = None) -> bool:
        """Whether the buffered plan has become too expensive."""
        if plan_cost is None or optimal_cost is None:
            return StateErrorTrigger(self.sigma).should_update(x, x_pred, t)
        return plan_cost - optimal_cost > self.threshold * optimal_cost + self.floor


@dataclass(frozen=True)
class PeriodicTrigger:
    """Always send (time-triggered MPC)."""

    def should_update(self, x: np.ndarray, x_pred: np.ndarray, t: float, *, plan_cost: float | None = None,
                      optimal_cost: float | None = None) -> bool:
        """Always ``True``."""
        return True


def make_trigger(kind: TriggerKind | str, sigma: float = 0.2, threshold: float = 0.5,
                 floor: float = 0.05) -> StateErrorTrigger | CostRiseTrigger | PeriodicTrigger:
    """Build a trigger from its kind and parameters (problem files)."""
    try:
        kind = TriggerKind(kind)
    except ValueError as exc:
        raise ProblemError(f"`trigger` must be one of {[k.value for k in TriggerKind]} (got {kind!r})") from exc
    if kind is TriggerKind.STATE_ERROR:
        return StateErrorTrigger(sigma)
    if kind is TriggerKind.COST_RISE:
        return CostRiseTrigger(threshold, floor, sigma)
    return PeriodicTrigger()
