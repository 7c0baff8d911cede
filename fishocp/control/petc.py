"""Periodic event-triggered control with predictors (PETC), Sec. 4.2.1-4.2.2, Eq. 4.14-4.19.

Coordinates (Eq. 4.4): ``y = psi - psi_d`` (rad), ``u = delta - delta_ss`` (rad) with
``delta_ss = 0``: straight swimming at the reference needs no bias, the equilibrium
``Delta r = 0, Delta delta = 0`` of the task divider (Sec. 4.2.2).  The identified
model (Eq. 4.1) has no exact integrator, so it would ask for a small steady bias; the
integrator ``q`` (Eq. 4.5) and the observer absorb that model error, which is the
physically consistent reading.

One control sample ``k`` (sample time 0.5 s) runs, in order:

1. remote: ``y(k)`` from the camera; the trigger rule Eq. 4.19 compares Predictor-2
   ``z_2(k)`` with the observer ``x_bar(k)``; on an event (and an open channel slot)
   the packet ``(x_bar(k), q_3(k), y(k))`` is sent;
2. robot: a packet that arrives replaces ``z_1, q_1`` (Eq. 4.15-4.16, triggered); the
   input is Eq. 4.18, ``u = -K z_1 + H q_1`` (= ``-K x_bar + H q_3`` when the packet
   is fresh);
3. both sides: ``z_i(k+1) = A z_i + B u``, ``q_i(k+1) = q_i + C z_i`` (or ``q_3(k+1)``
   when triggered); remote: observer Eq. 4.14 and Integrator-3 Eq. 4.17.

The remote side holds Predictor-2/Integrator-2 as a *mirror* :class:`PredictorSide`
fed with the same packet arrivals (known through the channel's acknowledgement), so
the two copies are identical by construction.  A packet delayed by ``d``
samples is propagated over those samples with the inputs the robot applied.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.exporters import CExport
from fishocp.core.validation import require_bool, require_finite, require_instance, require_nonnegative
from fishocp.methods.lti.model import DiscreteLTI, seed_steering_model

__all__ = ["PETCGains", "Packet", "PredictorSide", "Observer", "PETC", "straight_state", "siso_matrices"]


@dataclass(frozen=True)
class PETCGains:
    """Gains of ``u = -K x + H q`` (Eq. 4.7, 4.18) and the observer gain ``L`` (Eq. 4.14).

    Attributes
    ----------
    K
        State-feedback gain, one entry per state (rad of bias per unit state).
    L
        Observer gain, one entry per state.
    H
        Integral gain (rad of bias per rad-sample of integrated heading error).

    The defaults are Eq. 4.20, for the three states of the steering model Eq. 4.1.
    """

    K: tuple[float, ...] = (3.45, -3.04, 2.67)
    L: tuple[float, ...] = (-36.23, -76.05, -40.04)
    H: float = 0.05

    def __post_init__(self) -> None:
        for name in ("K", "L"):
            try:
                arr = np.asarray(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                arr = np.empty(0)
            if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
                raise ProblemError(f"`{name}` must be a non-empty list of finite numbers (got {getattr(self, name)!r})")
            object.__setattr__(self, name, tuple(float(v) for v in arr))
        if len(self.K) != len(self.L):
            raise ProblemError(f"`K` and `L` must have one entry per state (got {len(self.K)} and {len(self.L)})")
        require_finite("H", self.H)

    def check_model(self, model: DiscreteLTI) -> None:
        """Refuse a model whose state count differs from the gains'.

        Raises
        ------
        ProblemError
            ``len(K) != model.n``.
        """
        if len(self.K) != model.n:
            raise ProblemError(f"`K` has {len(self.K)} entries but the model {model.name or ''} has {model.n} states")

    @classmethod
    def seed(cls) -> PETCGains:
        """Eq. 4.20 (Sec. 4.2.3): ``L = [-36.23, -76.05, -40.04]``, ``K = [3.45, -3.04, 2.67]``, ``H = 0.05``."""
        return cls()

    @classmethod
    def experiment(cls) -> PETCGains:
        """Sec. 4.2.4: ``K = [3.7, -3.33, 2.93]`` with the ``L, H`` of Eq. 4.20.

        On the identified model this loop is *not* stable (spectral radius 1.016,
        :func:`fishocp.analyse_gains`); the seed retuned it for the real robot.
        """
        return cls(K=(3.7, -3.33, 2.93))


def siso_matrices(model: DiscreteLTI) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A (n, n), b (n,), c (n,))`` of a single-input, single-output model.

    Raises
    ------
    ProblemError
        The model has more than one input or output.
    """
    if model.m != 1 or model.p != 1:
        raise ProblemError(f"the controller needs a single-input, single-output model (got {model.m} inputs, "
                           f"{model.p} outputs)")
    A, B, C, _ = model.matrices()
    return A, B[:, 0], C[0]


def straight_state(y: float, model: DiscreteLTI | None = None) -> np.ndarray:
    """State of the model (default Eq. 4.1) for straight swimming with heading error ``y`` (rad).

    The eigenvector of ``A`` for its eigenvalue nearest 1 (the heading mode: ``psi``
    constant at zero bias), scaled so that ``C x = y``.  The task divider (Sec. 4.2.2)
    resets the observer and predictors here: ``Delta r = 0, Delta delta = 0`` but the
    new reference leaves a heading error.  (Resetting to ``x = 0`` would tell the
    observer the error is zero, and its slow poles would take seconds to notice.)
    """
    A, _, C = siso_matrices(model or seed_steering_model())
    w, v = np.linalg.eig(A)
    i = int(np.argmin(np.abs(w - 1.0)))
    vec = np.real(v[:, i])
    return vec * (y / float(C @ vec))


@dataclass(frozen=True)
class Packet:
    """What the remote controller sends (Sec. 4.2.2).

    Attributes
    ----------
    k
        Control sample at which it was sent.
    xbar, q3, y
        Observer state, Integrator-3 and the measured output error at ``k``.
    u
        Held input (OSFC, PID, AHC; Eq. 4.21), rad.
    plan
        Planned input sequence from ``k`` (event-triggered MPC), rad.
    """

    k: int
    xbar: np.ndarray | None = None
    q3: float = 0.0
    y: float = 0.0
    u: float = 0.0
    plan: tuple[float, ...] = ()


class PredictorSide:
    """Predictor-i with Integrator-i (Eq. 4.15-4.16) and the input law Eq. 4.18.

    Runs in the robot (``i = 1``) and, mirrored, in the remote controller (``i = 2``).
    """

    def __init__(self, gains: PETCGains, model: DiscreteLTI | None = None) -> None:
        model = model or seed_steering_model()
        gains.check_model(model)
        self.A, self.B, self.C = siso_matrices(model)
        self.K, self.H = np.array(gains.K), gains.H
        self.z, self.q = np.zeros(model.n), 0.0
        self.pending_y: float | None = None
        self.history: dict[int, float] = {}
        self.k = 0

    def reset(self, k: int, z: np.ndarray, q: float = 0.0) -> None:
        """Task divider (Sec. 4.2.2): restart the predictor at ``z`` and integrator at ``q``."""
        self.k, self.z, self.q, self.pending_y = k, np.array(z, float), float(q), None

    def receive(self, packet: Packet, k: int) -> None:
        """Triggered mode: replace ``z, q`` by the packet's ``x_bar, q_3`` (Eq. 4.15-4.16).

        A packet sent at ``packet.k < k`` is propagated to ``k`` with the inputs applied since.
        """
        z, q = np.array(packet.xbar, float), packet.q3
        for j in range(packet.k, k):
            q = q + (packet.y if j == packet.k else float(self.C @ z))
            z = self.A @ z + self.B * self.history[j]
        self.z, self.q = z, q
        self.pending_y = packet.y if packet.k == k else None

    def control(self) -> float:
        """Eq. 4.18: ``u = -K z + H q`` (rad)."""
        return float(-self.K @ self.z + self.H * self.q)

    def advance(self, u: float) -> None:
        """``z(k+1) = A z + B u``; ``q(k+1) = q + C z`` or ``q_3(k+1) = q_3 + y`` when just triggered."""
        self.history[self.k] = u
        self.history.pop(self.k - 64, None)
        self.q = self.q + (self.pending_y if self.pending_y is not None else float(self.C @ self.z))
        self.z = self.A @ self.z + self.B * u
        self.pending_y = None
        self.k += 1


class Observer:
    """Remote observer Eq. 4.14 and Integrator-3 Eq. 4.17."""

    def __init__(self, gains: PETCGains, model: DiscreteLTI | None = None) -> None:
        model = model or seed_steering_model()
        gains.check_model(model)
        self.A, self.B, self.C = siso_matrices(model)
        self.L = np.array(gains.L)
        self.xbar, self.q3 = np.zeros(model.n), 0.0

    def reset(self, xbar: np.ndarray) -> None:
        """Task divider: restart at ``xbar`` with ``q_3 = 0``."""
        self.xbar, self.q3 = np.array(xbar, float), 0.0

    def update(self, u: float, y: float) -> None:
        """``x_bar(k+1) = A x_bar + B u + L (y - C x_bar)``; ``q_3(k+1) = q_3 + y``."""
        self.xbar = self.A @ self.xbar + self.B * u + self.L * (y - float(self.C @ self.xbar))
        self.q3 += y


class MirroredRemote:
    """The robot/remote split of Fig. 4.2 shared by PETC and the event-triggered MPC.

    The robot side (``robot``) and the remote clone of it (``mirror``) receive the same
    packets (delivery is acknowledged) and are stepped with the inputs each applied; the
    remote observer is driven by the mirror's clone of the robot's input.  Subclasses set
    ``observer``, ``robot`` and ``mirror`` (objects with ``receive``, ``control`` and ``advance``).
    """

    observer: Observer

    def deliver(self, packet: Packet, k: int) -> None:
        """A packet arrives at the robot (and, by acknowledgement, at the mirror)."""
        self.robot.receive(packet, k)
        self.mirror.receive(packet, k)

    def robot_input(self) -> float:
        """The robot's input before the servo limit, rad."""
        return self.robot.control()

    def mirror_input(self) -> float:
        """The remote clone of the robot's input (Sec. 4.2.2), rad."""
        return self.mirror.control()

    def advance(self, u_robot: float, u_mirror: float, y: float) -> None:
        """Step robot and mirror with their applied inputs; the observer uses the mirror's clone (rad)."""
        self.robot.advance(u_robot)
        self.mirror.advance(u_mirror)
        self.observer.update(u_mirror, y)


class PETC(MirroredRemote, CExport):
    """The PETC of Fig. 4.2: remote observer, trigger rule and mirror; robot predictor.

    Parameters
    ----------
    gains
        ``K, L, H`` (default Eq. 4.20).
    sigma
        Threshold of Eq. 4.19, >= 0 (Fig. 4.4: 0.2).
    model
        The discrete single-input, single-output model the observer and predictors run
        (default: the steering model Eq. 4.1).
    initial_send
        Also send at the first sample of every sub-task, whatever Eq. 4.19 says (Sec. 4.2.1:
        "the state variables are sent at time k = 0").  The robot already starts from the same
        straight-swimming state as the remote side, so the packet only hands it the measured
        ``y``; it counts as a trigger, as the seed's counts do (Table 4.1's 3 = the initial
        send and two events), and over a slow channel it spends the sub-task's first slot.

    Notes
    -----
    ``sigma = 0`` triggers whenever ``z_2 != x_bar``; over a perfect channel the
    loop is then the observed-state feedback ``u = -K x_bar + H q_3``.
    """

    name = "PETC"

    def __init__(self, gains: PETCGains | None = None, sigma: float = 0.2, model: DiscreteLTI | None = None,
                 initial_send: bool = False) -> None:
        self.gains = require_instance("gains", gains, PETCGains) if gains is not None else PETCGains.seed()
        self.model = require_instance("model", model, DiscreteLTI) if model is not None else seed_steering_model()
        self.sigma = require_nonnegative("sigma", sigma)
        self.initial_send = require_bool("initial_send", initial_send)
        self.observer = Observer(self.gains, self.model)
        self.mirror = PredictorSide(self.gains, self.model)
        self.robot = PredictorSide(self.gains, self.model)
        self.event = (0.0, 0.0)
        self._fresh = False

    def reset(self, k: int, y: float) -> None:
        """Task divider: observer and predictors restart at the straight-swimming state for ``y``."""
        x0 = straight_state(y, self.model)
        self.observer.reset(x0)
        self.mirror.reset(k, x0)
        self.robot.reset(k, x0)
        self._fresh = self.initial_send

    def remote_packet(self, k: int, y: float) -> Packet | None:
        """Eq. 4.19: a packet when ``||z_2 - x_bar|| > sigma ||x_bar||`` (or at a sub-task's first sample with
        ``initial_send``), else ``None``."""
        xbar = self.observer.xbar
        err = float(np.linalg.norm(self.mirror.z - xbar))
        bound = self.sigma * float(np.linalg.norm(xbar))
        self.event = (err, bound)
        fresh, self._fresh = self._fresh, False
        if err > bound or fresh:
            return Packet(k=k, xbar=xbar.copy(), q3=self.observer.q3, y=y)
        return None

