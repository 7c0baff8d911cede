"""The event-triggered MPC in the robot/remote split of Fig. 4.2 (for :func:`~fishocp.applications.steering.loop.run_loop`).

The remote side observes (Eq. 4.14, 4.17), solves the MPC each sample and sends the
whole plan when the trigger fires; the robot plays the buffered plan and falls back to
the PETC predictor law Eq. 4.18 (clipped to the servo bound) when it runs out.

What the remote side knows of the channel
-----------------------------------------
Deliveries are acknowledged (:mod:`fishocp.sim.channels`), so the remote side's *mirror* of
the robot -- its buffer and predictor -- is exact, and it can roll the mirror forward: the
inputs the robot will apply if no packet arrives (:func:`rollout_inputs`).  The input-gap
trigger (:class:`~fishocp.control.triggers.InputGapTrigger`) compares them with the fresh
plan.  The loop tells the controller the channel before a run (:meth:`EventTriggeredMPCLoop.use_channel`):

* its delivery probability sizes the input-gap window;
* a known transport delay of ``d`` samples is compensated: the plan is computed from the
  state predicted at the packet's arrival (the observer state propagated on Eq. 4.6 with the
  robot's own next ``d`` inputs, which the mirror knows) and padded in front with those
  inputs, so that the robot's shift on arrival lines the plan up with the arrival sample.
  Packets sent and not yet arrived are taken into the roll-out as if they will arrive (a
  lost one is known at its arrival sample, when the acknowledgement does not come).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fishocp.control.petc import MirroredRemote, Observer, Packet, PETCGains, PredictorSide, straight_state
from fishocp.control.triggers import InputGapTrigger
from fishocp.methods.lti.model import DiscreteLTI

from .controller import MPCController, StepResult

__all__ = ["EventTriggeredMPCLoop", "rollout_inputs", "remote_plan"]


class _PlanRobot:
    """Robot side (and its remote mirror): buffered plan, PETC predictor fallback clipped to the servo."""

    def __init__(self, gains: PETCGains, bias_max: float, model: DiscreteLTI) -> None:
        self.pred = PredictorSide(gains, model)
        self.bias_max = bias_max
        self.buffer: list[float] = []
        self.last_u = 0.0

    def receive(self, packet: Packet, k: int) -> None:
        self.pred.receive(packet, k)
        self.buffer = list(packet.plan[k - packet.k:])

    def control(self) -> float:
        if self.buffer:
            return self.buffer[0]
        return min(max(self.pred.control(), -self.bias_max), self.bias_max)

    def advance(self, u: float) -> None:
        self.pred.advance(u)
        self.last_u = u
        if self.buffer:
            self.buffer.pop(0)


def rollout_inputs(buffer: Sequence[float], z: np.ndarray, q: float, pending: float | None, A: np.ndarray,
                   B: np.ndarray, C: np.ndarray, K: np.ndarray, H: float, bias_max: float, steps: int, k: int = 0,
                   inflight: Sequence[tuple[int, Sequence[float]]] = (), delay: int = 0) -> np.ndarray:
    """The robot's next ``steps`` inputs (rad) if no new packet arrives.

    It plays ``buffer``, then Eq. 4.18 on its predictor ``(z, q)`` clipped to ``bias_max``,
    the predictor stepping as :class:`~fishocp.control.petc.PredictorSide` does (``pending``: a
    measured ``y`` the integrator takes instead of ``C z`` at the first step).  ``inflight``
    holds ``(k_sent, plan)`` of packets sent and not yet arrived: the one arriving at sample
    ``k_sent + delay`` replaces the buffer by ``plan[k_arrival - k_sent:]`` (the predictor it
    would also replace only matters after that plan, 10 s long, runs out, and is kept).
    """
    buf = list(buffer)
    out = np.empty(steps)
    for j in range(steps):
        for ks, plan in inflight:
            if ks + delay == k + j:
                buf = list(plan[k + j - ks:])
        u = buf.pop(0) if buf else min(max(float(-K @ z + H * q), -bias_max), bias_max)
        out[j] = u
        q = q + (pending if (j == 0 and pending is not None) else float(C @ z))
        z = A @ z + B * u
    return out


def remote_plan(ctrl: MPCController, k: int, x: np.ndarray, x_pred: np.ndarray, last_u: float,
                buffer: Sequence[float], pred: tuple[np.ndarray, float, float | None], side: tuple, *,
                inflight: Sequence[tuple[int, Sequence[float]]] = (), delay: int = 0, compensate: int = 0,
                p_deliver: float = 1.0) -> tuple[StepResult, np.ndarray | None, float]:
    """One remote MPC step of one run: solve, ask the trigger; shared by the per-run and the batched loop.

    Parameters
    ----------
    ctrl
        The run's compiled MPC.
    k
        Control sample.
    x, x_pred
        Observed and mirrored augmented states ``[x; q]``, (n+1,).
    last_u
        The robot's last applied input, rad.
    buffer, pred
        The mirror's plan buffer and predictor ``(z, q, pending_y)``.
    side
        ``(A, B, C, K, H, bias_max)`` of the mirror's predictor law.
    inflight, delay
        Packets ``(k_sent, plan)`` on their way and the channel's delay in samples.
    compensate
        Delay (samples) to plan ahead for: 0, or ``delay`` with delay compensation.
    p_deliver
        The channel's delivery probability.

    Returns
    -------
    result, robot, gap
        The MPC step (with the trigger's decision), the roll-out of the robot's inputs (``None``
        when neither the trigger nor the delay compensation needs it; else ``compensate +
        horizon`` entries from ``k``) and the input gap ``D_M`` (``nan`` for other triggers).
    """
    trigger = ctrl.problem.trigger
    gap_trigger = isinstance(trigger, InputGapTrigger)
    robot = None
    if gap_trigger or compensate:
        z, q, pending = pred
        steps = compensate + (ctrl.N if gap_trigger else 0)
        robot = rollout_inputs(buffer, z, q, pending, *side, steps, k, inflight, delay)
    x0, u_prev = x, last_u
    for j in range(compensate):  # the state at the packet's arrival, with the inputs the robot will apply
        x0 = ctrl.Aa @ x0 + ctrl.Ba[:, 0] * robot[j]  # type: ignore[index]
    if compensate:
        u_prev = float(robot[compensate - 1])  # type: ignore[index]
    rest = list(buffer)[compensate:]
    res = ctrl.step(x0, u_prev, k * ctrl.problem.model.dt, x_pred=x_pred, x_now=x,
                    buffered=np.array(rest) if rest else None,
                    robot_inputs=robot[compensate:] if gap_trigger else None, p_deliver=p_deliver)  # type: ignore[index]
    gap = float("nan")
    if gap_trigger and res.solution is not None:
        gap = trigger.gap(robot[compensate:], res.solution.inputs, p_deliver)  # type: ignore[index]
    return res, robot, gap


class EventTriggeredMPCLoop(MirroredRemote):
    """Remote observer + MPC + trigger, and the robot's plan buffer, for :func:`~fishocp.applications.steering.loop.run_loop`.

    The robot plays the buffered plan, or Eq. 4.18 on its predictor (clipped to
    ``bias_max``) when the buffer is empty.

    Parameters
    ----------
    controller
        A compiled :class:`MPCController`.
    gains
        Observer gain ``L`` and the fallback ``K, H`` (default: the MPC problem's, Eq. 4.20).
    delay_compensation
        Plan from the state predicted at arrival over a channel with a known fixed delay
        (module docstring).
    """

    name = "MPC"

    def __init__(self, controller: MPCController, gains: PETCGains | None = None,
                 delay_compensation: bool = True) -> None:
        self.ctrl = controller
        self.gains = gains or controller.problem.gains
        self.model = controller.problem.model
        self.observer = Observer(self.gains, self.model)
        bmax = controller.problem.bias_max
        self.robot, self.mirror = _PlanRobot(self.gains, bmax, self.model), _PlanRobot(self.gains, bmax, self.model)
        self.event = (0.0, 0.0)
        self.failures, self.solve_times = 0, []
        self.delay_compensation = bool(delay_compensation)
        self.delay, self.p_deliver = 0, 1.0
        self.inflight: list[tuple[int, tuple[float, ...]]] = []

    @property
    def compensate(self) -> int:
        """Samples of delay the plan is computed ahead for."""
        return self.delay if self.delay_compensation else 0

    def use_channel(self, channel, sample_time: float) -> None:  # noqa: ANN001 - a ChannelSpec
        """Before a run: the channel's fixed delay (samples) and delivery probability."""
        self.delay = channel.delay_steps(sample_time)
        self.p_deliver = channel.delivery_probability()

    def reset(self, k: int, y: float) -> None:
        """Task divider: observer, predictors and buffers restart (Sec. 4.2.2)."""
        x0 = straight_state(y, self.model)
        self.observer.reset(x0)
        for side in (self.robot, self.mirror):
            side.pred.reset(k, x0)
            side.buffer = []
        self.inflight = []

    def on_sent(self, packet: Packet, k: int) -> None:
        """The loop put ``packet`` on the channel at sample ``k`` (it arrives ``delay`` samples later, if not lost)."""
        if self.delay:
            self.inflight.append((k, packet.plan))

    def remote_packet(self, k: int, y: float) -> Packet | None:
        """Solve the MPC; send the plan when the trigger fires.

        Like the PETC, a new sub-task does *not* force a first packet: the robot and the
        mirror restart at the same straight-swimming state and play Eq. 4.18 on their
        predictors, which is what an unconstrained plan would say anyway.  (Forcing it
        spends the only slot of a 0.3 Hz channel on information the robot already has;
        in Table 4.1's scenario that raised the MPC's MSE by about 25 %.)
        """
        xbar, q3 = self.observer.xbar, self.observer.q3
        x = np.append(xbar, q3)
        side = self.mirror
        x_pred = np.append(side.pred.z, side.pred.q)
        self.inflight = [(ks, plan) for ks, plan in self.inflight if ks + self.delay >= k]
        p = side.pred
        res, robot, gap = remote_plan(self.ctrl, k, x, x_pred, side.last_u, side.buffer, (p.z, p.q, p.pending_y),
                                      (p.A, p.B, p.C, p.K, p.H, side.bias_max), inflight=self.inflight,
                                      delay=self.delay, compensate=self.compensate, p_deliver=self.p_deliver)
        trigger = self.ctrl.problem.trigger
        if isinstance(trigger, InputGapTrigger):
            self.event = (gap, trigger.floor)
        else:
            sigma = float(getattr(trigger, "sigma", np.nan))
            self.event = (float(np.linalg.norm(x_pred[:-1] - xbar)), sigma * float(np.linalg.norm(xbar)))
        if res.solution is None:
            self.failures += 1
            return None
        self.solve_times.append(res.solution.time)
        if not res.triggered:
            return None
        d = self.compensate
        plan = tuple(float(v) for v in robot[:d]) + tuple(res.solution.inputs) if d else tuple(res.solution.inputs)
        return Packet(k=k, xbar=xbar.copy(), q3=q3, y=y, plan=plan)

    def stats(self) -> dict[str, float]:
        """Solver failures and the median solve time of the run."""
        return {"solver_failures": self.failures,
                "median_solve_time": float(np.median(self.solve_times)) if self.solve_times else float("nan")}
