"""A channel session for R runs at once: :meth:`ChannelSpec.channel(rate, start).session(rng, ts) <fishocp.sim.channels.ChannelSpec.channel>` replayed on arrays.

The per-run session of a :class:`~fishocp.sim.channels.ChannelSpec` is a composite of, in this
order, a rate limit (slots ``floor((t - start) rate + 1e-9)``), Bernoulli loss, Gilbert-Elliott
bursts and a fixed delay.  Two properties of :class:`~fishocp.sim.channels.Composite` make the
draws of a run predictable, and :class:`BatchChannel` relies on both:

* every part sees every packet that passes the rate limit (a packet lost by one part is still
  offered to the next), so a send always draws ``n_uniform = [loss > 0] + 2 [burst]`` uniforms
  -- Bernoulli: one; Gilbert-Elliott: loss then state flip;
* a Gilbert-Elliott session draws its initial state (stationary law) when it opens, i.e. at
  the start of every sub-task.

The caller draws the uniforms from each run's generator in the run's stream order and passes
them to :meth:`BatchChannel.send`; the channel only keeps the per-run state (last slot used,
Gilbert-Elliott state).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .channels import _SLOT_TOL, ChannelSpec, GilbertElliott

__all__ = ["BatchChannel"]


class BatchChannel:
    """The sessions of one channel for R runs.

    Parameters
    ----------
    spec
        The channel.
    sample_time
        Controller sample time, s (the delay is counted in samples).
    runs
        Number of runs R.
    """

    def __init__(self, spec: ChannelSpec, sample_time: float, runs: int) -> None:
        self.spec, self.R = spec, runs
        self.loss = spec.loss
        self.burst: GilbertElliott | None = spec.burst
        self.delay = spec.parts[-1].steps(sample_time) if spec.delay > 0 else 0
        self.n_uniform = (1 if spec.loss > 0 else 0) + (2 if spec.burst is not None else 0)
        self.rate: float | None = None
        self.start = 0.0
        self.last_slot = np.full(runs, -1)
        self.bad = np.zeros(runs, bool)

    @property
    def random(self) -> bool:
        """Whether a send draws from the runs' generators."""
        return self.n_uniform > 0

    def open(self, rate: float | None, start: float, gens: Sequence[np.random.Generator] | None) -> None:
        """A new session at ``start`` s (a sub-task start): slot counter reset, Gilbert-Elliott state drawn.

        ``rate`` (Hz) overrides the channel's rate, as :meth:`ChannelSpec.channel` does.
        """
        self.rate = self.spec.rate if rate is None else rate
        self.start = start
        self.last_slot = np.full(self.R, -1)
        if self.burst is not None:
            s = self.burst
            total = s.p_good_bad + s.p_bad_good
            stationary_bad = s.p_good_bad / total if total > 0 else 0.0
            self.bad = np.array([bool(g.random() < stationary_bad) for g in gens])

    def _slot(self, t: float) -> int:
        return math.floor((t - self.start) * self.rate + _SLOT_TOL)

    def can_send(self, t: float) -> np.ndarray:
        """Which runs have an open slot at ``t`` s, (R,) bool (does not consume it)."""
        if self.rate is None:
            return np.ones(self.R, bool)
        return np.full(self.R, self._slot(t)) > self.last_slot

    def send(self, attempt: np.ndarray, t: float, uniforms: np.ndarray | None) -> np.ndarray:
        """Runs in ``attempt`` transmit at ``t`` s; which are delivered (after :attr:`delay` samples).

        ``uniforms`` (R, :attr:`n_uniform`) holds each sending run's draws, in the order of the
        composite's parts; rows of runs that do not send are ignored.
        """
        if self.rate is not None:
            self.last_slot = np.where(attempt, self._slot(t), self.last_slot)
        lost = np.zeros(self.R, bool)
        i = 0
        if self.loss > 0:
            lost |= uniforms[:, i] < self.loss
            i += 1
        if self.burst is not None:
            s = self.burst
            lost |= uniforms[:, i] < np.where(self.bad, s.loss_bad, s.loss_good)
            flip = uniforms[:, i + 1] < np.where(self.bad, s.p_bad_good, s.p_good_bad)
            self.bad = np.where(attempt, self.bad != flip, self.bad)
        return attempt & ~lost
