"""R closed-loop heading-control runs at once: :func:`~fishocp.applications.steering.loop.run_loop` on arrays.

Run ``r`` of :func:`run_loop_batch` equals ``run_loop(factory(), settings, windows, channel, gens[r])``
bit for bit (tested to 1e-12; observed 0.0): every floating-point operation of the per-run loop
is replayed on arrays of runs with the same IEEE operation on the same operands --

* plant: the step Function's own SX instruction list translated to numpy
  (:func:`fishocp.sim.kernel.compile_kernel`), so any :class:`~fishocp.models.fish2d.Fish2D`
  parameters (or any other SX model) batch without re-derivation;
* controllers: the batched twins of :mod:`fishocp.control.batch` and :mod:`fishocp.control.batch_mpc`;
* sensing: the noise law's own draws and scaling (:class:`~fishocp.sim.sensors.PositionNoise`),
  the chord heading with ``np.hypot`` / ``np.arctan2`` (equal to the numpy scalar path
  of :func:`~fishocp.sim.sensors.heading_from_positions`), the hold rule and the wrap at the
  first controller sample, and the exact unwrap :func:`~fishocp.sim.exact.ieee_remainder`;
* channel: :class:`~fishocp.sim.channels_batch.BatchChannel`;
* randomness: one generator per run, drawn in the per-run loop's order.  A run's stream is
  ``unit(2)`` (first camera sample; standard normals, or uniforms for the uniform law), then for
  each sample ``k``: the Gilbert-Elliott initial state when a sub-task starts at ``k``, the loss
  draws when a packet is sent at ``k``, and ``unit((per, 2))`` (camera noise).  Over a channel
  without random loss the stream is camera noise only and is drawn as one block per run
  (:func:`draw_noise_blocks`).

Sub-task windows, slots and delays depend only on time, so the time loop and its bookkeeping
are scalar; only the per-run state is held in arrays (controllers (R,) / (R, n); camera samples
and traces time-major, (n_samples, R), for contiguous row writes).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fishocp.control.batch import batch_controller
from fishocp.sim.channels import ChannelSpec
from fishocp.sim.channels_batch import BatchChannel
from fishocp.sim.exact import clip, ieee_remainder
from fishocp.sim.kernel import PlantKernel, compile_kernel
from fishocp.sim.sensors import NoiseLaw, PositionNoise

from .loop import HeadingHold, LoopSettings, RunTrace, SubTaskWindow

__all__ = ["BatchTrace", "run_loop_batch", "draw_noise_blocks", "plant_kernel"]

_TWO_PI = 2 * math.pi
_KERNELS: dict[Any, PlantKernel] = {}
_KERNELS_LIMIT = 64
"""Kernels kept at most (a sweep over many plants clears the cache rather than growing it)."""


def plant_kernel(settings: LoopSettings) -> PlantKernel:
    """The numpy kernel of ``settings``' camera-period step (RK2 sub-steps), cached.

    The cache key is what defines the step Function -- model class, the exact text (``repr``) of its
    parameters, camera period and sub-steps, as for :func:`~fishocp.applications.steering.loop.camera_step`
    -- so that every ``SteeringScenario.settings()`` call reuses it; a model without ``params`` is
    cached by its Function object.
    """
    model = settings.model
    step = settings._step
    try:
        key: Any = (type(model), repr(model.params), float(1.0 / settings.camera_rate).hex(), settings.substeps)
    except AttributeError:
        key = ("function", id(step), step)
    kernel = _KERNELS.get(key)
    if kernel is None:
        kernel = compile_kernel(step)
        if len(_KERNELS) >= _KERNELS_LIMIT:
            _KERNELS.clear()
        _KERNELS[key] = kernel
    return kernel


@dataclass
class BatchTrace:
    """:class:`~fishocp.applications.steering.loop.RunTrace` of R runs: per-run arrays lead with the run axis.

    ``t``, ``psi_d`` and ``subtask`` are common to all runs, (n,); ``psi``, ``psi_meas``,
    ``u_cmd``, ``u``, ``sent``, ``received`` and ``mirror_gap`` are (R, n); ``event`` is (R, n, 2);
    ``xy`` is (m, n per + 1, 2) for the first ``m`` runs recorded, or ``None``; ``extras`` holds
    per-run arrays of the controller's statistics (MPC: ``solver_failures``, ``median_solve_time``).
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
    xy: np.ndarray | None
    mirror_gap: np.ndarray
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def runs(self) -> int:
        """Number of runs R."""
        return self.psi.shape[0]

    def run(self, r: int) -> RunTrace:
        """Run ``r`` as the :class:`RunTrace` :func:`~fishocp.applications.steering.loop.run_loop` returns."""
        xy = self.xy[r].copy() if self.xy is not None and r < len(self.xy) else np.zeros((0, 2))
        extras = {k: (v[r].item() if isinstance(v, np.ndarray) else v) for k, v in self.extras.items()}
        return RunTrace(t=self.t.copy(), psi=self.psi[r].copy(), psi_meas=self.psi_meas[r].copy(),
                        psi_d=self.psi_d.copy(), u_cmd=self.u_cmd[r].copy(), u=self.u[r].copy(),
                        sent=self.sent[r].copy(), received=self.received[r].copy(), event=self.event[r].copy(),
                        subtask=self.subtask.copy(), xy=xy, mirror_gap=self.mirror_gap[r].copy(), extras=extras)


def _noise_draws(noise: PositionNoise, gens: Sequence[np.random.Generator]) -> list[Callable[..., Any]]:
    """Each run's ``noise.unit(g, out=...)`` as the generator's own bound method (the same draws, no wrapper call).

    At every camera period of a lossy channel the runs draw their noise one by one (their streams
    interleave it with the loss draws); the wrapper was about a quarter of that loop's cost.
    """
    if noise.law is NoiseLaw.UNIFORM:
        return [g.random for g in gens]
    return [g.standard_normal for g in gens]


def draw_noise_blocks(gens: Sequence[np.random.Generator], samples: int, per: int,
                      noise: PositionNoise | None = None) -> np.ndarray:
    """All camera noise of runs over a channel that draws nothing: (R, 2 + 2 samples per) unscaled draws.

    Equal to the per-run loop's ``unit(2)`` followed by ``samples`` calls of ``unit((per, 2))``
    (standard normals by default, or ``noise``'s law): the generator's values come out value by value.
    """
    blocks = np.empty((len(gens), 2 + 2 * samples * per))
    for r, g in enumerate(gens):
        if noise is None:
            g.standard_normal(out=blocks[r])
        else:
            noise.unit(g, out=blocks[r])
    return blocks


def run_loop_batch(factory: Callable[[], Any], settings: LoopSettings, windows: Sequence[SubTaskWindow],
                   channel: ChannelSpec, gens: Sequence[np.random.Generator | None], *, record_xy: bool | int = False,
                   noise_blocks: np.ndarray | None = None) -> BatchTrace:
    """Simulate ``len(gens)`` closed-loop runs at once; run ``r`` draws from ``gens[r]``.

    Parameters
    ----------
    factory
        Returns a fresh per-run controller (PETC, OSFC, PID, AHC, event-triggered MPC loop); called
        once, its parameters define the batched twin.
    settings, windows, channel
        As for :func:`~fishocp.applications.steering.loop.run_loop`.
    gens
        One generator per run, in the state ``run_loop`` would receive it (entries may be
        ``None`` when ``noise_blocks`` is given and the channel draws nothing).
    record_xy
        Keep the true camera-rate path ``xy``: ``True`` for every run (``16 (n per + 1) R`` bytes),
        an int ``m`` for runs ``0..m-1`` only.
    noise_blocks
        Precomputed :func:`draw_noise_blocks` of the runs (channels without random loss only).

    Returns
    -------
    BatchTrace
    """
    R = len(gens)
    ts, bmax = settings.sample_time, settings.bias_max
    n = int(round(windows[-1].end / ts))
    per = settings.camera_per_sample
    lag = settings.heading_lag
    noise = settings.noise
    hold, hold_always = settings.hold_length, settings.heading_hold is HeadingHold.ALWAYS
    kernel = plant_kernel(settings)
    ch = BatchChannel(channel, ts, R)
    proto = factory()
    if hasattr(proto, "use_channel"):
        proto.use_channel(channel, ts)
    ctl = batch_controller(proto, R, n)

    if ch.random:
        Z = None
        first = np.array([noise.unit(g, 2) for g in gens]).reshape(R, 2).T  # (2, R)
        draw = _noise_draws(noise, gens)
        noise_buf = np.empty((R, 2 * per))
        noise_rows = list(noise_buf)
        distinct = len({id(g) for g in gens}) == R
    else:
        Z = noise_blocks if noise_blocks is not None else draw_noise_blocks(gens, n, per, noise)
        first = Z[:, 0:2].T
    ncam = n * per + 1
    camX, camY = np.empty((ncam, R)), np.empty((ncam, R))
    camX[0] = 0.0 + noise.scale(first[0])
    camY[0] = 0.0 + noise.scale(first[1])

    rows = {name: np.zeros((n, R)) for name in ("psi", "psi_meas", "u_cmd", "u", "sent", "received", "mirror_gap")}
    event = np.full((n, R, 2), np.nan)
    t_arr, psi_d_arr, sub_arr = np.zeros(n), np.zeros(n), np.full(n, -1)
    nxy = R if record_xy is True else int(record_xy)
    if nxy:
        xyX, xyY = np.zeros((ncam, nxy)), np.zeros((ncam, nxy))
    starts = [int(round(w.start / ts)) for w in windows]
    ends = [int(round(w.end / ts)) for w in windows]
    arrive = np.zeros((n + 1, R), bool)        # arrive[k]: a packet sent at k - delay arrives at k
    x = [np.zeros(R) for _ in range(kernel.nx)]
    psi_meas = np.zeros(R)
    active = -1
    freq = np.full(R, float(settings.frequency))
    zeros = np.zeros(R)
    delivered = np.zeros(R, bool)
    fixed = np.zeros(R, bool)  # HeadingHold.START: a chord was accepted since the controller started
    for k in range(n):
        t = k * ts
        L = k * per
        if L + 1 > lag and (hold_always or k >= starts[0]):  # the chord heading, unwrapped (loop.py)
            dx = camX[L] - camX[L - lag]
            dy = camY[L] - camY[L - lag]
            ok = fixed | (np.hypot(dx, dy) > hold)
            if ok.any():
                h = np.arctan2(dy, dx)
                psi_meas = np.where(ok, psi_meas + ieee_remainder(h - psi_meas, _TWO_PI), psi_meas)
            if not hold_always:
                fixed = ok
        for i, (s, e) in enumerate(zip(starts, ends)):
            if s <= k < e:
                if active != i:
                    if active < 0:  # the first controller sample: undo 2-pi slips of the standstill
                        psi_meas = ieee_remainder(psi_meas, _TWO_PI)
                    active = i
                    ch.open(windows[i].rate, t, gens)
                    arrive[k:] = False
                    if hasattr(ctl, "set_reference"):
                        ctl.set_reference(windows[i].psi_d)
                    ctl.reset(k, psi_meas - windows[i].psi_d)
                break
        t_arr[k] = t
        rows["psi"][k] = x[4]
        rows["psi_meas"][k] = psi_meas
        uniforms = None
        attempt = None
        if active >= 0:
            w = windows[active]
            y = psi_meas - w.psi_d
            psi_d_arr[k], sub_arr[k] = w.psi_d, active
            want, ev = ctl.remote(k, y)
            event[k, :, 0], event[k, :, 1] = ev
            attempt = want & ch.can_send(t)
            rows["sent"][k] = attempt
            if hasattr(ctl, "on_sent"):
                ctl.on_sent(attempt, k)
            if ch.random:
                uniforms = np.zeros((R, ch.n_uniform))
            else:
                delivered = ch.send(attempt, t, None)
        if ch.random:
            # per run, in stream order: this sample's loss draws (when sending), then its camera noise
            if distinct:  # the runs' streams are apart: the senders' loss draws first, then everyone's noise
                if attempt is not None:
                    for r in np.flatnonzero(attempt).tolist():
                        gens[r].random(out=uniforms[r])  # ch.n_uniform draws
                for fill, row in zip(draw, noise_rows):
                    fill(out=row)
            else:
                for r, g in enumerate(gens):
                    if attempt is not None and attempt[r]:
                        uniforms[r] = g.random(ch.n_uniform)
                    noise.unit(g, out=noise_rows[r])
            noise_k = noise_buf.T
            if attempt is not None:
                delivered = ch.send(attempt, t, uniforms)
        else:
            noise_k = np.ascontiguousarray(Z[:, 2 + 2 * per * k: 2 + 2 * per * (k + 1)].T)
        if active >= 0:
            if k + ch.delay < n:
                arrive[k + ch.delay] |= delivered
            arrived = arrive[k]
            if arrived.any():
                ctl.deliver(arrived, k, k - ch.delay)
            rows["received"][k] = arrived
            u_cmd, um_cmd = ctl.robot_input(), ctl.mirror_input()
        else:
            u_cmd = um_cmd = zeros
        u = clip(u_cmd, bmax)
        um = clip(um_cmd, bmax)
        if active >= 0:
            ctl.advance(u, um, psi_meas - windows[active].psi_d)
            rows["mirror_gap"][k] = np.abs(u - um)
        rows["u_cmd"][k], rows["u"][k] = u_cmd, u
        traj = kernel.run(x, [freq, u], per)
        x = traj[-1]
        for j, state in enumerate(traj):
            c = L + 1 + j
            camX[c] = state[0] + noise.scale(noise_k[2 * j])
            camY[c] = state[2] + noise.scale(noise_k[2 * j + 1])
            if nxy:
                xyX[c], xyY[c] = state[0][:nxy], state[2][:nxy]
    trace = BatchTrace(t=t_arr, psi=rows["psi"].T.copy(), psi_meas=rows["psi_meas"].T.copy(), psi_d=psi_d_arr,
                       u_cmd=rows["u_cmd"].T.copy(), u=rows["u"].T.copy(), sent=rows["sent"].T.copy(),
                       received=rows["received"].T.copy(), event=event.transpose(1, 0, 2).copy(), subtask=sub_arr,
                       xy=(np.stack([xyX.T, xyY.T], axis=-1) if nxy else None),
                       mirror_gap=rows["mirror_gap"].T.copy())
    if hasattr(ctl, "stats"):
        trace.extras.update(ctl.stats())
    return trace
