"""Heading PID (Sec. 4.2.4) and active heading control (Eq. 6.18), both remote with held input.

Sign reading
------------
Positive bias yaws the fish toward *smaller* ``psi`` (Eq. 3.30, ``fishocp.models.fish2d``).
The seed's PID has positive gains ``K_p = 0.6, K_i = 0.005, K_d = 0.4``; it steers the
right way only on the output error of Eq. 4.4, ``e = y = psi - psi_d``.  The AHC of
Eq. 6.18 acts on ``psi_ref - psi`` with negative gains (Sec. 6.3: "the steering
direction is opposite to the control direction"): the same sign of loop.  Both are
written in the discrete form the seed uses ("reorganized into discrete-time form"):
per-sample sums and differences at the controller sample time.
"""
from __future__ import annotations

from dataclasses import dataclass

from fishocp.core.exporters import CExport
from fishocp.core.validation import require_finite, require_instance
from fishocp.models.flow_fish import AHCGains

from .osfc import HeldInput
from .petc import Packet

__all__ = ["PIDGains", "PID", "AHC"]


@dataclass(frozen=True)
class PIDGains:
    """``u = K_p e + K_i sum(e) + K_d (e_k - e_{k-1})`` on ``e = psi - psi_d`` (rad of bias per rad).

    Attributes
    ----------
    kp, ki, kd
        Proportional, per-sample integral and per-sample difference gains (Sec. 4.2.4).
    """

    kp: float = 0.6
    ki: float = 0.005
    kd: float = 0.4

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            require_finite(name, getattr(self, name))

    @classmethod
    def seed(cls) -> PIDGains:
        """Sec. 4.2.4: ``K_p = 0.6, K_i = 0.005, K_d = 0.4``."""
        return cls()


class _ErrorFeedback(HeldInput, CExport):
    """Discrete PID on ``e = sign * (psi - psi_d)``; integral and difference reset per sub-task."""

    def __init__(self, kp: float, ki: float, kd: float, sign: float) -> None:
        super().__init__()
        self.kp, self.ki, self.kd, self.sign = kp, ki, kd, sign
        self.integral, self.previous = 0.0, None

    def reset(self, k: int, y: float) -> None:
        """Task divider: integral and previous error restart."""
        self.integral, self.previous = 0.0, None

    def _law(self, y: float) -> float:
        e = self.sign * y
        de = 0.0 if self.previous is None else e - self.previous
        return self.kp * e + self.ki * (self.integral + e) + self.kd * de

    def remote_packet(self, k: int, y: float) -> Packet:
        """The bias for this sample, sent at every slot."""
        return Packet(k=k, u=self._law(y))

    def advance(self, u_robot: float, u_mirror: float, y: float) -> None:
        """The remote integral and previous error advance at every sample (the camera runs on)."""
        e = self.sign * y
        self.integral += e
        self.previous = e


class PID(_ErrorFeedback):
    """The PID of Sec. 4.2.4 on ``e = psi - psi_d``.

    Parameters
    ----------
    gains
        Default :meth:`PIDGains.seed`.
    """

    name = "PID"

    def __init__(self, gains: PIDGains | None = None) -> None:
        g = require_instance("gains", gains, PIDGains) if gains is not None else PIDGains.seed()
        super().__init__(g.kp, g.ki, g.kd, sign=1.0)


class AHC(_ErrorFeedback):
    """Active heading control, Eq. 6.18: ``u = K_p (psi_ref - psi) + K_i sum(psi_ref - psi)``.

    ``psi_ref`` is the sub-task's heading (Sec. 6.2 uses the heading at entry to the
    sensing area, which the task divider's reference plays here).

    Parameters
    ----------
    gains
        Default :meth:`fishocp.models.flow_fish.AHCGains.seed` (``-1.2, -0.005``).
    """

    name = "AHC"

    def __init__(self, gains: AHCGains | None = None) -> None:
        g = require_instance("gains", gains, AHCGains) if gains is not None else AHCGains.seed()
        super().__init__(g.kp, g.ki, 0.0, sign=-1.0)
