"""Remote controllers whose input the robot holds between packets: OSFC (Eq. 4.21).

:class:`HeldInput` is the robot side shared by the OSFC, the PID (Sec. 4.2.4) and the
AHC (Eq. 6.18): the remote side computes the bias and sends it at every channel slot;
the robot applies the last bias it received (zero-order hold, Eq. 4.9 / 4.21).  The
held value survives a new sub-task (the servo keeps its position); the remote side
resets its own state there (task divider, Sec. 4.2.2).
"""
from __future__ import annotations

import numpy as np

from fishocp.methods.lti.model import DiscreteLTI, seed_steering_model

from .petc import Observer, Packet, PETCGains, straight_state

__all__ = ["HeldInput", "OSFC"]


class HeldInput:
    """Robot side of a held-input controller; also the remote mirror of it."""

    def __init__(self) -> None:
        self.robot_u = 0.0
        self.mirror_u = 0.0
        self.event = (0.0, 0.0)

    def deliver(self, packet: Packet, k: int) -> None:
        """A packet arrives: the robot (and, by acknowledgement, the mirror) holds its ``u``."""
        self.robot_u = packet.u
        self.mirror_u = packet.u

    def robot_input(self) -> float:
        """The held bias, rad."""
        return self.robot_u

    def mirror_input(self) -> float:
        """The remote copy of the held bias, rad."""
        return self.mirror_u


class OSFC(HeldInput):
    """Observed-state feedback with zero-order hold between packets (Eq. 4.21).

    ``u(k) = -K x_bar(k) + H q_3(k)`` when a packet arrives, else the last such value;
    the observer is Eq. 4.14 and Integrator-3 is Eq. 4.17, on the gains of Eq. 4.20.

    Parameters
    ----------
    gains
        ``K, L, H`` (default Eq. 4.20).
    model
        The discrete single-input, single-output model of the observer (default Eq. 4.1).
    """

    name = "OSFC"

    def __init__(self, gains: PETCGains | None = None, model: DiscreteLTI | None = None) -> None:
        super().__init__()
        self.gains = gains or PETCGains.seed()
        self.model = model or seed_steering_model()
        self.observer = Observer(self.gains, self.model)

    def reset(self, k: int, y: float) -> None:
        """Task divider: the observer restarts at the straight-swimming state for ``y``."""
        self.observer.reset(straight_state(y, self.model))

    def remote_packet(self, k: int, y: float) -> Packet:
        """Every slot: ``u = -K x_bar(k) + H q_3(k)`` (Eq. 4.21, triggered)."""
        u = -np.array(self.gains.K) @ self.observer.xbar + self.gains.H * self.observer.q3
        return Packet(k=k, u=float(u))

    def advance(self, u_robot: float, u_mirror: float, y: float) -> None:
        """Observer and Integrator-3 step with the input the remote knows was applied."""
        self.observer.update(u_mirror, y)
