"""The event-triggered MPC in the robot/remote split of Fig. 4.2 (for :func:`~fishocp.applications.steering.loop.run_loop`).

The remote side observes (Eq. 4.14, 4.17), solves the MPC each sample and sends the
whole plan when the trigger fires; the robot plays the buffered plan and falls back to
the PETC predictor law Eq. 4.18 (clipped to the servo bound) when it runs out.
"""
from __future__ import annotations

import numpy as np

from fishocp.control.petc import MirroredRemote, Observer, Packet, PETCGains, PredictorSide, straight_state
from fishocp.methods.lti.model import DiscreteLTI

from .controller import MPCController

__all__ = ["EventTriggeredMPCLoop"]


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
    """

    name = "MPC"

    def __init__(self, controller: MPCController, gains: PETCGains | None = None) -> None:
        self.ctrl = controller
        self.gains = gains or controller.problem.gains
        self.model = controller.problem.model
        self.observer = Observer(self.gains, self.model)
        bmax = controller.problem.bias_max
        self.robot, self.mirror = _PlanRobot(self.gains, bmax, self.model), _PlanRobot(self.gains, bmax, self.model)
        self.event = (0.0, 0.0)
        self.failures, self.solve_times = 0, []

    def reset(self, k: int, y: float) -> None:
        """Task divider: observer, predictors and buffers restart (Sec. 4.2.2)."""
        x0 = straight_state(y, self.model)
        self.observer.reset(x0)
        for side in (self.robot, self.mirror):
            side.pred.reset(k, x0)
            side.buffer = []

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
        x_pred = np.append(self.mirror.pred.z, self.mirror.pred.q)
        buffered = np.array(self.mirror.buffer) if self.mirror.buffer else None
        res = self.ctrl.step(x, self.mirror.last_u, k * self.model.dt, x_pred=x_pred, buffered=buffered)
        sigma = float(getattr(self.ctrl.problem.trigger, "sigma", np.nan))
        self.event = (float(np.linalg.norm(x_pred[:-1] - xbar)), sigma * float(np.linalg.norm(xbar)))
        if res.solution is None:
            self.failures += 1
            return None
        self.solve_times.append(res.solution.time)
        if not res.triggered:
            return None
        return Packet(k=k, xbar=xbar.copy(), q3=q3, y=y, plan=tuple(res.solution.inputs))

    def stats(self) -> dict[str, float]:
        """Solver failures and the median solve time of the run."""
        return {"solver_failures": self.failures,
                "median_solve_time": float(np.median(self.solve_times)) if self.solve_times else float("nan")}
