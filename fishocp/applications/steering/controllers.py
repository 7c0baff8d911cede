"""The controller entries of a steering study (``[[controllers]]`` tables of a problem file).

:class:`ControllerKind` names the laws of Ch. 4 -- PETC (Eq. 4.14-4.19), the two OSFCs
(Eq. 4.21 and Eq. 4.3), PID (Sec. 4.2.4), AHC (Eq. 6.18) and the dropout-aware
event-triggered MPC -- and :class:`ControllerSpec` holds one entry's gains and trigger and
builds fresh loop controllers for :func:`~fishocp.applications.steering.loop.run_loop`.
"""
from __future__ import annotations

import enum
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from fishocp.control.mpc.loop import EventTriggeredMPCLoop
from fishocp.control.mpc.problem import EventTriggeredMPC
from fishocp.control.osfc import OSFC, OSFC43, OSFC43Gains
from fishocp.control.petc import PETC, PETCGains
from fishocp.control.pid import AHC, PID, PIDGains
from fishocp.control.triggers import TriggerKind, make_trigger
from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_bool, require_int, require_nonnegative
from fishocp.methods.lti.model import DiscreteLTI, as_model
from fishocp.models.flow_fish import AHCGains

__all__ = ["ControllerKind", "ControllerSpec"]


class ControllerKind(enum.StrEnum):
    """Which heading controller an entry runs."""

    PETC = "petc"
    """Eq. 4.14-4.19."""
    OSFC = "osfc"
    """Eq. 4.21 (zero-order hold)."""
    OSFC43 = "osfc43"
    """Sec. 4.1, Eq. 4.2-4.3: ``u = K x_bar + K_d psi_d`` on the absolute heading (Fig. 4.1), held."""
    PID = "pid"
    """Sec. 4.2.4."""
    AHC = "ahc"
    """Eq. 6.18."""
    MPC = "mpc"
    """Dropout-aware event-triggered MPC (:mod:`fishocp.control.mpc`)."""


_MODEL_KINDS = frozenset({ControllerKind.PETC, ControllerKind.OSFC})
"""The kinds whose observer and predictors run a configurable model (the others: Eq. 4.1 or their own)."""


@dataclass(frozen=True)
class ControllerSpec:
    """One controller entry (``[[controllers]]`` tables); fields unused by a kind keep their defaults.

    Attributes
    ----------
    kind
        :class:`ControllerKind`.
    name
        Label in results; default the kind in capitals (with sigma for PETC).
    sigma
        Trigger threshold of Eq. 4.19 (PETC, MPC state-error trigger), >= 0.
    K, L, H
        Gains of Eq. 4.20 (PETC, OSFC, MPC observer/fallback).
    kp, ki, kd
        PID gains (Sec. 4.2.4).
    ahc_kp, ahc_ki
        AHC gains (Eq. 6.18, Sec. 6.3).
    horizon, output_weight, input_weight, rate_max
        MPC horizon (samples), weights and optional rate bound (rad per sample).
    trigger, cost_threshold, cost_floor
        MPC trigger kind and cost-rise parameters.
    floor, p_deliver
        Input-gap trigger (``trigger = "input_gap"``): deadband, rad^2 (>= 0), and delivery
        probability in (0, 1]; ``p_deliver`` unset takes the channel's.
    delay_compensation
        MPC: over a channel with a fixed delay, plan from the state predicted at arrival.
    initial_send
        PETC: also send at the first sample of every sub-task (Sec. 4.2.1; counted as a trigger).
    osfc43
        Gains of the Sec. 4.1 OSFC (``K``, ``Kd``, ``L``; default the printed ones).
    model
        PETC, OSFC: the discrete single-input, single-output model their observer and predictors
        run (a :class:`~fishocp.methods.lti.model.DiscreteLTI`, a preset name or a table of
        ``A, B, C, D?, dt``); ``K`` and ``L`` need one entry per state and ``dt`` must be the
        scenario's sample time.  Unset: the seed's Eq. 4.1.
    """

    kind: ControllerKind
    name: str = ""
    sigma: float = 0.2
    K: tuple[float, ...] = PETCGains.K
    L: tuple[float, ...] = PETCGains.L
    H: float = PETCGains.H
    kp: float = PIDGains.kp
    ki: float = PIDGains.ki
    kd: float = PIDGains.kd
    ahc_kp: float = AHCGains.kp
    ahc_ki: float = AHCGains.ki
    horizon: int = 20
    output_weight: float = 1.0
    input_weight: float = 30.0
    rate_max: float | None = None
    trigger: TriggerKind = TriggerKind.STATE_ERROR
    cost_threshold: float = 0.5
    cost_floor: float = 0.05
    floor: float = 0.03
    p_deliver: float | None = None
    delay_compensation: bool = True
    initial_send: bool = False
    osfc43: OSFC43Gains = OSFC43Gains()
    model: DiscreteLTI | str | Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "kind", ControllerKind(self.kind))
        except ValueError as exc:
            raise ProblemError(f"`controllers.kind` must be one of {[k.value for k in ControllerKind]} (got {self.kind!r})") from exc
        require_nonnegative("controllers.sigma", self.sigma)
        require_int('controllers.horizon', self.horizon, minimum=1)
        PETCGains(self.K, self.L, self.H)
        PIDGains(self.kp, self.ki, self.kd)
        AHCGains(self.ahc_kp, self.ahc_ki)
        require_bool("controllers.initial_send", self.initial_send)
        require_bool("controllers.delay_compensation", self.delay_compensation)
        if not isinstance(self.osfc43, OSFC43Gains):
            raise ProblemError(f"`controllers.osfc43` must be a table of K, Kd, L (got {self.osfc43!r})")
        self._check_model()
        self._trigger()
        if self.kind is ControllerKind.MPC:
            self.mpc()
        if not self.name:
            label = self.kind.value.upper() + (f" σ={self.sigma:g}" if self.kind is ControllerKind.PETC else "")
            object.__setattr__(self, "name", label)

    def _check_model(self) -> None:
        if self.model is None:
            return
        if self.kind not in _MODEL_KINDS:
            raise ProblemError(f"`controllers.model` is read by {sorted(k.value for k in _MODEL_KINDS)} only; a "
                               f"{self.kind.value!r} entry runs its own model (got a model for it)")
        model = as_model(self.model, "controllers.model")
        if model.m != 1 or model.p != 1:
            raise ProblemError(f"`controllers.model` must have one input and one output (got {model.m} inputs, "
                               f"{model.p} outputs)")
        if len(self.K) != model.n or len(self.L) != model.n:
            raise ProblemError(f"`controllers.K` and `controllers.L` need one entry per state of `controllers.model` "
                               f"({model.n}; got {len(self.K)} and {len(self.L)})")
        object.__setattr__(self, "model", model)

    def gains(self) -> PETCGains:
        """The ``K, L, H`` of this entry."""
        return PETCGains(self.K, self.L, self.H)

    def _trigger(self) -> Any:
        return make_trigger(self.trigger, self.sigma, self.cost_threshold, self.cost_floor, gap_floor=self.floor,
                            p_deliver=self.p_deliver)

    def mpc(self) -> EventTriggeredMPC:
        """The MPC problem of an MPC entry."""
        return EventTriggeredMPC(horizon=self.horizon, output_weight=self.output_weight,
                                 input_weight=self.input_weight, rate_max=self.rate_max, trigger=self._trigger())

    def factory(self) -> Callable[[], Any]:
        """A function returning a fresh loop controller.

        An MPC compiles once, here; every controller it returns has its own OSQP workspace
        (:meth:`~fishocp.control.mpc.controller.MPCController.fresh`), so runs do not inherit each
        other's warm start.
        """
        k = self.kind
        if k is ControllerKind.PETC:
            return lambda: PETC(self.gains(), self.sigma, model=self.model, initial_send=self.initial_send)
        if k is ControllerKind.OSFC:
            return lambda: OSFC(self.gains(), model=self.model)
        if k is ControllerKind.OSFC43:
            return lambda: OSFC43(self.osfc43)
        if k is ControllerKind.PID:
            return lambda: PID(PIDGains(self.kp, self.ki, self.kd))
        if k is ControllerKind.AHC:
            return lambda: AHC(AHCGains(self.ahc_kp, self.ahc_ki))
        compiled = self.mpc().compile()
        return lambda: EventTriggeredMPCLoop(compiled.fresh(), self.gains(), delay_compensation=self.delay_compensation)


