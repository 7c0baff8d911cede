"""Remote controllers whose input the robot holds between packets: OSFC (Eq. 4.21 and Eq. 4.3).

:class:`HeldInput` is the robot side shared by the OSFCs, the PID (Sec. 4.2.4) and the
AHC (Eq. 6.18): the remote side computes the bias and sends it at every channel slot;
the robot applies the last bias it received (zero-order hold, Eq. 4.9 / 4.21).  The
held value survives a new sub-task (the servo keeps its position); the remote side
resets its own state there (task divider, Sec. 4.2.2).

Two OSFCs: :class:`OSFC` is the error-coordinate one of Sec. 4.2.3 (Eq. 4.21: Eq. 4.14's
observer on ``y = psi - psi_d`` with the integrator, the gains of Eq. 4.20);
:class:`OSFC43` is the first controller of Sec. 4.1 (Eq. 4.2-4.3, Fig. 4.1): an observer of
the absolute heading and ``u = K x_bar + K_d psi_d``, without integral action.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.exporters import CExport
from fishocp.core.validation import require_finite, require_instance
from fishocp.methods.lti.model import DiscreteLTI, seed_steering_model

from .petc import Observer, Packet, PETCGains, straight_state

__all__ = ["HeldInput", "OSFC", "OSFC43", "OSFC43Gains"]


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


class OSFC(HeldInput, CExport):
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
        self.gains = require_instance("gains", gains, PETCGains) if gains is not None else PETCGains.seed()
        self.model = require_instance("model", model, DiscreteLTI) if model is not None else seed_steering_model()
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


@dataclass(frozen=True)
class OSFC43Gains:
    """Gains of Eq. 4.2-4.3 (Sec. 4.1): ``u = K x_bar + K_d psi_d``, observer gain ``L``.

    Attributes
    ----------
    K
        State-feedback gain (added, not subtracted: Eq. 4.3's sign), one entry per state.
    Kd
        Reference gain, rad of bias per rad of desired heading.
    L
        Observer gain of Eq. 4.2, one entry per state.

    The defaults are the printed ones of Sec. 4.1: ``K = [-4.173, 3.614, -3.115]``,
    ``K_d = -3.344``, ``L = [-36.238, -76.058, -40.044]``.
    """

    K: tuple[float, ...] = (-4.173, 3.614, -3.115)
    Kd: float = -3.344
    L: tuple[float, ...] = (-36.238, -76.058, -40.044)

    def __post_init__(self) -> None:
        require_finite("osfc43.Kd", self.Kd)
        try:
            PETCGains(self.K, self.L, 0.0)
        except ProblemError as exc:
            raise ProblemError(f"`osfc43`: {exc}") from exc
        object.__setattr__(self, "K", tuple(float(v) for v in self.K))
        object.__setattr__(self, "L", tuple(float(v) for v in self.L))

    def observer_gains(self) -> PETCGains:
        """``L`` in the form :class:`~fishocp.control.petc.Observer` takes (``K`` only fixes the state count)."""
        return PETCGains(self.K, self.L, 0.0)


class OSFC43(HeldInput):
    """Observed-state feedback of Sec. 4.1 (Eq. 4.2-4.3), sent at every slot and held.

    The observer (Eq. 4.2) runs on the absolute measured heading ``psi``; the remote side
    sends ``u = K x_bar + K_d psi_d`` (Eq. 4.3).  It starts at the straight-swimming state of
    the measured heading (the fish swims straight before the controller starts; Fig. 4.1
    starts from rest at ``psi = 0``, i.e. ``x_bar = 0``) and keeps its state across sub-tasks:
    only the reference changes (the loop calls :meth:`set_reference`).  Without integral
    action the steady heading is ``psi_d`` times the loop's DC gain: on Eq. 4.1 the printed
    gains give a slow approach (the observer poles 0.926 +- 0.015j, 0.535).

    Parameters
    ----------
    gains
        :class:`OSFC43Gains` (default Sec. 4.1).
    model
        The discrete single-input, single-output model of the observer (default Eq. 4.1).
    """

    name = "OSFC-4.3"

    def __init__(self, gains: OSFC43Gains | None = None, model: DiscreteLTI | None = None) -> None:
        super().__init__()
        self.gains = require_instance("gains", gains, OSFC43Gains) if gains is not None else OSFC43Gains()
        self.model = require_instance("model", model, DiscreteLTI) if model is not None else seed_steering_model()
        self.observer = Observer(self.gains.observer_gains(), self.model)
        self.K = np.array(self.gains.K)
        self.psi_d = 0.0
        self.started = False

    def set_reference(self, psi_d: float) -> None:
        """The desired heading of the sub-task that starts, rad."""
        self.psi_d = float(psi_d)

    def reset(self, k: int, y: float) -> None:
        """First sub-task: the observer starts at the straight-swimming state of ``psi = y + psi_d``."""
        if not self.started:
            self.observer.reset(straight_state(y + self.psi_d, self.model))
            self.started = True

    def remote_packet(self, k: int, y: float) -> Packet:
        """Every slot: ``u = K x_bar(k) + K_d psi_d`` (Eq. 4.3)."""
        return Packet(k=k, u=float(self.K @ self.observer.xbar) + self.gains.Kd * self.psi_d)

    def advance(self, u_robot: float, u_mirror: float, y: float) -> None:
        """Eq. 4.2 with the input the remote knows was applied and ``psi = y + psi_d``."""
        self.observer.update(u_mirror, y + self.psi_d)
