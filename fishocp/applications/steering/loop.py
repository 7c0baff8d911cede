"""One closed-loop run: nonlinear fish, camera, remote controller, channel, robot (Fig. 4.2).

The plant is :class:`~fishocp.models.fish2d.Fish2D` integrated with the seed's RK2
(Sec. 4.2.3) at constant flapping frequency; the servo limits the bias to
``|delta| <= bias_max`` (the only saturation: commands beyond it are counted as
bound violations by :mod:`fishocp.applications.steering.metrics`).  The camera samples positions
with noise (:class:`~fishocp.sim.sensors.PositionNoise`: Gaussian, or uniform within a bound).
The controller runs every ``sample_time`` (0.5 s, the model's) from the end of the straight swim.

Heading from positions
----------------------
The measured heading is the angle of the chord between two camera samples ``heading_lag``
apart (:func:`fishocp.sim.sensors.heading_from_positions`; 5 samples = 0.5 s at 10 Hz), unwrapped
sample to sample.  Two rules keep it meaningful while the fish is slow:

* **hold**: a chord shorter than ``heading_hold_sigmas`` noise standard deviations carries no
  heading and the last one is kept (:class:`HeadingHold` ``"always"``), or (``"start"``) chords
  are ignored during the straight swim -- the fish starts at heading 0 -- and held from the
  controller start only until the first one long enough, then always used.  A hold that never
  releases freezes the heading: with 0.02 m noise, four sigmas (0.08 m) are longer than the
  0.5-s chord of the seed's plant at 2 Hz (0.078 m).
* **wrap at the start**: at the first controller sample the unwrapped heading is brought back
  to ``(-pi, pi]`` (the fish swam straight from heading 0).  At standstill the chords are pure
  noise and the unwrapping random-walks by multiples of 2 pi; without this a few runs in a
  hundred start the controller with an error of about 2 pi (and command the full bias to turn
  the fish round).  A run without such a slip is unchanged (the IEEE remainder of a value
  within ``(-pi, pi]`` is the value itself).
"""
from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import casadi as ca
import numpy as np

from fishocp.control.petc import Packet
from fishocp.models.fish2d import Fish2D
from fishocp.sim.channels import ChannelSpec
from fishocp.sim.integrators import Method, step_function
from fishocp.sim.sensors import PositionNoise, as_noise, heading_from_positions

__all__ = ["LoopController", "LoopSettings", "camera_step", "SubTaskWindow", "RunTrace", "run_loop", "HeadingHold"]


class HeadingHold(enum.StrEnum):
    """When a chord too short to carry a heading is skipped (see the module docstring)."""

    ALWAYS = "always"
    """At every sample: chords shorter than ``heading_hold_sigmas`` noise sigmas keep the last heading."""
    START = "start"
    """Heading 0 during the straight swim; from the controller start the hold applies until the first
    chord long enough, then every chord is used."""


class LoopController(Protocol):
    """What :func:`run_loop` needs from a controller (remote side + robot side + mirror)."""

    name: str
    event: tuple[float, float]

    def reset(self, k: int, y: float) -> None: ...
    def remote_packet(self, k: int, y: float) -> Packet | None: ...
    def deliver(self, packet: Packet, k: int) -> None: ...
    def robot_input(self) -> float: ...
    def mirror_input(self) -> float: ...
    def advance(self, u_robot: float, u_mirror: float, y: float) -> None: ...


@dataclass(frozen=True)
class SubTaskWindow:
    """A sub-task in absolute time: ``[start, end)`` s, heading ``psi_d`` rad, channel rate Hz or None."""

    start: float
    end: float
    psi_d: float
    rate: float | None = None


_STEPS: dict[tuple[str, str, int], ca.Function] = {}
"""RK2 camera-period steps of :class:`Fish2D` plants, by the exact text of (parameters, period, sub-steps)."""
_STEPS_LIMIT = 64
"""Steps kept at most (a sweep over many plants clears the cache rather than growing it)."""


def camera_step(model: Any, camera_period: float, substeps: int) -> ca.Function:
    """The RK2 step of ``model`` over one camera period (Sec. 4.2.3), built once per plant.

    Building it costs about 9 ms (CasADi expressions of Eq. 3.8/3.29 and the thrust coefficients
    of Eq. 3.16 from the EBT force), once per ``SteeringScenario.settings()`` call before; the
    Function is immutable and depends only on the parameters of a :class:`Fish2D`, the period
    (s) and the sub-steps, so a :class:`Fish2D` plant (exactly that class) is cached on their
    ``repr`` -- exact: it tells ``0.1`` from ``0.1 + 1e-17``, ``-0.0`` from ``0.0`` and ``2`` from
    ``2.0``.  Any other model gets a new step at every call.
    """
    if type(model) is not Fish2D:
        return step_function(model, camera_period, Method.RK2, substeps)
    key = (repr(model.params), float(camera_period).hex(), int(substeps))
    step = _STEPS.get(key)
    if step is None:
        step = step_function(model, camera_period, Method.RK2, substeps)
        if len(_STEPS) >= _STEPS_LIMIT:
            _STEPS.clear()
        _STEPS[key] = step
    return step


@dataclass(frozen=True)
class LoopSettings:
    """Plant, sensing and timing of a run (validated by the scenario problem).

    Attributes
    ----------
    model
        The plant.
    frequency
        Flapping frequency, Hz.
    bias_max
        Servo limit, rad.
    sample_time
        Controller sample time, s.
    camera_rate
        Camera rate, Hz.
    position_noise
        Camera position noise: a :class:`~fishocp.sim.sensors.PositionNoise`, or the standard
        deviation of a Gaussian, m.
    heading_lag
        Camera samples spanned by the heading chord.
    substeps
        RK2 steps per camera sample.
    heading_hold_sigmas
        A chord shorter than this many noise standard deviations carries no heading (>= 0).
    heading_hold
        :class:`HeadingHold`: when that rule applies.
    """

    model: Fish2D
    frequency: float = 2.0
    bias_max: float = 0.5
    sample_time: float = 0.5
    camera_rate: float = 10.0
    position_noise: float | PositionNoise = 0.02
    heading_lag: int = 5
    substeps: int = 2
    heading_hold_sigmas: float = 2.0
    heading_hold: HeadingHold = HeadingHold.ALWAYS
    _step: ca.Function | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "heading_hold", HeadingHold(self.heading_hold))
        as_noise(self.position_noise)
        object.__setattr__(self, "_step", camera_step(self.model, 1.0 / self.camera_rate, self.substeps))

    @property
    def noise(self) -> PositionNoise:
        """The position noise law."""
        return as_noise(self.position_noise)

    @property
    def hold_length(self) -> float:
        """Chords up to this length (m) carry no heading: ``heading_hold_sigmas`` noise standard deviations."""
        return self.heading_hold_sigmas * self.noise.std

    @property
    def camera_per_sample(self) -> int:
        """Camera samples per controller sample."""
        return round(self.sample_time * self.camera_rate)

    def plant_step(self) -> ca.Function:
        """The RK2 step over one camera period, accumulated over one controller sample."""
        return self._step.mapaccum(self.camera_per_sample)  # type: ignore[union-attr]


@dataclass
class RunTrace:
    """Samples of one run at the controller instants (arrays filled by :func:`run_loop`).

    ``t`` (s), true heading ``psi`` and measured ``psi_meas`` (rad), reference ``psi_d``,
    commanded ``u_cmd`` and applied ``u`` bias (rad), ``sent``/``received`` flags,
    ``event`` = ``(||z_2 - x_bar||, sigma ||x_bar||)`` where defined, the sub-task index
    (-1 before the controller starts), and the camera-rate path ``xy`` (m).
    """

    t: np.ndarray
    psi: np.ndarray
    psi_meas: np.ndarray
    psi_d: np.ndarray
    u_cmd: np.ndarray
    u: np.ndarray
    sent: np.ndarray
    received: np.ndarray
    event: np.ndarray
    subtask: np.ndarray
    xy: np.ndarray
    mirror_gap: np.ndarray
    extras: dict[str, Any] = field(default_factory=dict)


def run_loop(controller: LoopController, settings: LoopSettings, windows: Sequence[SubTaskWindow],
             channel: ChannelSpec, rng: np.random.Generator,
             on_step: Callable[[LoopController, int], None] | None = None) -> RunTrace:
    """Simulate one closed-loop run.

    Parameters
    ----------
    controller
        A fresh controller (PETC, OSFC, PID, AHC, event-triggered MPC).
    settings
        Plant and sensing.
    windows
        Sub-tasks in absolute time; the controller is idle (bias 0) before the first.
    channel
        Remote -> robot channel; a sub-task's ``rate`` overrides the channel's.
    rng
        The run's generator (camera noise first, then channel draws, in time order).
    on_step
        Called after each controller sample (tests inspect the predictor copies).

    A controller may also have ``set_reference(psi_d)`` (called with the new sub-task's
    heading before ``reset``), ``use_channel(channel, sample_time)`` (called once, before
    the first sample, so that it can size its plan to the channel's known loss and delay)
    and ``on_sent(packet, k)`` (called when its packet is put on the channel: the slot was
    open; whether it arrives is learnt from the acknowledgement, ``deliver``).

    Returns
    -------
    RunTrace
    """
    ts, bmax = settings.sample_time, settings.bias_max
    n = int(round(windows[-1].end / ts))
    per = settings.camera_per_sample
    step = settings.plant_step()
    lag = settings.heading_lag
    x = np.zeros(6)  # standstill at the origin, heading 0 (Sec. 4.2.3)
    noise = settings.noise
    hold, hold_always = settings.hold_length, settings.heading_hold is HeadingHold.ALWAYS
    fixed = False  # HeadingHold.START: a chord was accepted since the controller started
    cam = [np.zeros(2) + noise.scale(noise.unit(rng, 2))]
    tr = RunTrace(*(np.zeros(n) for _ in range(8)), event=np.full((n, 2), np.nan), subtask=np.full(n, -1),
                  xy=np.zeros((n * per + 1, 2)), mirror_gap=np.zeros(n))
    tr.xy[0] = x[[0, 2]]
    starts = [int(round(w.start / ts)) for w in windows]
    ends = [int(round(w.end / ts)) for w in windows]
    inbox: dict[int, list[Packet]] = {}
    session = None
    psi_meas = 0.0
    active = -1
    if hasattr(controller, "use_channel"):
        controller.use_channel(channel, ts)
    for k in range(n):
        t = k * ts
        # camera: heading from the chord of two noisy positions, unwrapped; a chord too short to
        # carry a heading (the fish at standstill) is skipped (module docstring)
        if len(cam) > lag and (hold_always or k >= starts[0]):
            if fixed or np.hypot(*(cam[-1] - cam[-1 - lag])) > hold:
                h = float(heading_from_positions(np.array([cam[-1 - lag], cam[-1]]))[0])
                psi_meas = psi_meas + math.remainder(h - psi_meas, 2 * math.pi)
                fixed = not hold_always
        for i, (s, e) in enumerate(zip(starts, ends)):
            if s <= k < e:
                if active != i:
                    if active < 0:  # the first controller sample: undo 2-pi slips of the standstill
                        psi_meas = math.remainder(psi_meas, 2 * math.pi)
                    active = i
                    session = channel.channel(windows[i].rate, start=t).session(rng, ts)
                    inbox.clear()
                    if hasattr(controller, "set_reference"):  # controllers of the absolute heading (Eq. 4.3)
                        controller.set_reference(windows[i].psi_d)
                    controller.reset(k, psi_meas - windows[i].psi_d)
                break
        tr.t[k], tr.psi[k], tr.psi_meas[k] = t, x[4], psi_meas
        if active < 0:
            u_cmd = u_mirror = 0.0
        else:
            w = windows[active]
            y = psi_meas - w.psi_d
            tr.psi_d[k], tr.subtask[k] = w.psi_d, active
            packet = controller.remote_packet(k, y)
            tr.event[k] = getattr(controller, "event", (np.nan, np.nan))
            if packet is not None and session is not None and session.can_send(t):
                tr.sent[k] = 1.0
                delay = session.send(t)
                if delay is not None:
                    inbox.setdefault(k + delay, []).append(packet)
                if hasattr(controller, "on_sent"):  # the remote side knows what it put on the channel
                    controller.on_sent(packet, k)
            for arrived in inbox.pop(k, []):
                controller.deliver(arrived, k)
                tr.received[k] = 1.0
            u_cmd, u_mirror = controller.robot_input(), controller.mirror_input()
        u = min(max(u_cmd, -bmax), bmax)
        um = min(max(u_mirror, -bmax), bmax)
        if active >= 0:
            controller.advance(u, um, psi_meas - windows[active].psi_d)
            tr.mirror_gap[k] = abs(u - um)
        tr.u_cmd[k], tr.u[k] = u_cmd, u
        if on_step is not None:
            on_step(controller, k)
        traj = np.asarray(step(x, np.array([settings.frequency, u])))  # (6, per)
        x = traj[:, -1].copy()
        tr.xy[k * per + 1:(k + 1) * per + 1] = traj[[0, 2], :].T
        noisy = traj[[0, 2], :].T + noise.scale(noise.unit(rng, (per, 2)))
        cam.extend(noisy)
        if len(cam) > 4 * lag + per:
            del cam[: len(cam) - (lag + 1)]
    if hasattr(controller, "stats"):
        tr.extras.update(controller.stats())
    return tr
