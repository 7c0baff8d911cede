"""Communication channels between a remote controller and the robot (Sec. 4.2, Fig. 4.2).

A channel decides, for each packet the remote side wants to send at a control
instant, whether it can be sent (a rate limit opens *slots*), whether it is lost,
and how many control samples later it arrives.  The seed's cases are a constant
communication rate (CCR, 2 Hz, Sec. 4.2.3) and reduced rates (RCR, 0.5 Hz in
Fig. 4.6, 0.3 Hz in the experiment of Sec. 4.2.4); Bernoulli and bursty
(Gilbert-Elliott) loss and a fixed delay are the usual extensions.

Channel descriptions are frozen dataclasses; :meth:`Channel.session` starts a
stateful run of one with an explicit :class:`numpy.random.Generator`, so every run
is reproducible from its seed.  Channels compose with :class:`Composite` (a packet
must pass every part; delays add).

Acknowledgement
---------------
The remote side learns at once whether a packet was delivered (Wi-Fi/acoustic
link-layer acknowledgement).  This is what lets its mirrored predictors
(Predictor-2, Integrator-2 of Sec. 4.2.2) stay identical to the robot's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_finite, require_multiple, require_nonnegative

__all__ = ["Channel", "Session", "Perfect", "ConstantRate", "BernoulliLoss", "GilbertElliott", "FixedDelay",
           "Composite", "ChannelSpec"]

MAX_RATE = 1e9
"""Largest channel rate, Hz: slots are counted as integers over the run, and a channel faster than
the control loop's sampling is available at every sample anyway (any rate above it acts the same)."""

_SLOT_TOL = 1e-9


def _probability(name: str, value: float) -> float:
    value = require_finite(name, value)
    if not 0.0 <= value <= 1.0:
        raise ProblemError(f"`{name}` must be a probability in [0, 1] (got {value!r})")
    return value


class Session:
    """One stateful run of a channel.

    Methods
    -------
    can_send(t)
        Whether a slot is open at time ``t`` (s); does not consume it.
    send(t)
        Consume the slot and transmit: the delay in control samples, or ``None`` if lost.
    """

    def can_send(self, t: float) -> bool:  # pragma: no cover - overridden
        """Whether a packet may be sent at ``t`` seconds."""
        return True

    def send(self, t: float) -> int | None:  # pragma: no cover - overridden
        """Transmit at ``t`` seconds; samples until arrival, or ``None`` when lost."""
        return 0


class Channel:
    """Base of the channel descriptions; :meth:`session` starts a run."""

    def session(self, rng: np.random.Generator, sample_time: float) -> Session:  # pragma: no cover
        """Start a run with generator ``rng`` for a controller sampled every ``sample_time`` s."""
        raise NotImplementedError


@dataclass(frozen=True)
class Perfect(Channel):
    """Every packet is delivered at once (the state-feedback limit)."""

    def session(self, rng: np.random.Generator, sample_time: float) -> Session:
        """A session that always delivers with zero delay."""
        return Session()


class _RateSession(Session):
    def __init__(self, rate: float, start: float) -> None:
        self.rate, self.start, self.last_slot = rate, start, -1

    def _slot(self, t: float) -> int:
        return math.floor((t - self.start) * self.rate + _SLOT_TOL)

    def can_send(self, t: float) -> bool:
        return self._slot(t) > self.last_slot

    def send(self, t: float) -> int | None:
        if not self.can_send(t):
            return None
        self.last_slot = self._slot(t)
        return 0


@dataclass(frozen=True)
class ConstantRate(Channel):
    """At most one packet per period ``1 / rate`` (CCR / RCR of Sec. 4.2.3-4.2.4).

    The slots open at ``start + n / rate``; a packet may use the first control
    instant at or after an unused slot, so a 0.3 Hz link under a 2 Hz controller
    sends at 0, 3.5, 7.0, 10.0, ... s.

    Attributes
    ----------
    rate
        Communication rate, Hz (> 0).
    start
        Time of the first slot, s.
    """

    rate: float = 2.0
    start: float = 0.0

    def __post_init__(self) -> None:
        if not 0 < require_finite("rate", self.rate) <= MAX_RATE:
            raise ProblemError(f"`rate` must be > 0 Hz and <= {MAX_RATE:g} Hz (got {self.rate!r})")
        require_finite("start", self.start)

    def session(self, rng: np.random.Generator, sample_time: float) -> Session:
        """A slot-counting session."""
        return _RateSession(self.rate, self.start)


class _BernoulliSession(Session):
    def __init__(self, p: float, rng: np.random.Generator) -> None:
        self.p, self.rng = p, rng

    def send(self, t: float) -> int | None:
        return None if self.rng.random() < self.p else 0


@dataclass(frozen=True)
class BernoulliLoss(Channel):
    """Each packet is lost independently with probability ``loss``.

    Attributes
    ----------
    loss
        Loss probability in [0, 1].
    """

    loss: float = 0.1

    def __post_init__(self) -> None:
        _probability("loss", self.loss)

    def session(self, rng: np.random.Generator, sample_time: float) -> Session:
        """An i.i.d. loss session."""
        return _BernoulliSession(self.loss, rng)


class _GESession(Session):
    def __init__(self, spec: GilbertElliott, rng: np.random.Generator) -> None:
        self.spec, self.rng = spec, rng
        stationary_bad = spec.p_good_bad / (spec.p_good_bad + spec.p_bad_good) if spec.p_good_bad + spec.p_bad_good > 0 else 0.0
        self.bad = bool(rng.random() < stationary_bad)

    def send(self, t: float) -> int | None:
        s = self.spec
        lost = self.rng.random() < (s.loss_bad if self.bad else s.loss_good)
        flip = self.rng.random() < (s.p_bad_good if self.bad else s.p_good_bad)
        self.bad = self.bad != flip
        return None if lost else 0


@dataclass(frozen=True)
class GilbertElliott(Channel):
    """Bursty loss: a two-state Markov chain (good/bad) advanced once per transmission.

    The chain starts in its stationary distribution; the mean burst length in the
    bad state is ``1 / p_bad_good`` transmissions.

    Attributes
    ----------
    p_good_bad, p_bad_good
        Transition probabilities per transmission, in [0, 1].
    loss_good, loss_bad
        Loss probabilities in the good and bad states, in [0, 1].
    """

    p_good_bad: float = 0.05
    p_bad_good: float = 0.3
    loss_good: float = 0.0
    loss_bad: float = 0.9

    def __post_init__(self) -> None:
        for name in ("p_good_bad", "p_bad_good", "loss_good", "loss_bad"):
            _probability(name, getattr(self, name))

    @property
    def mean_loss(self) -> float:
        """Stationary loss probability."""
        total = self.p_good_bad + self.p_bad_good
        bad = self.p_good_bad / total if total > 0 else 0.0
        return bad * self.loss_bad + (1 - bad) * self.loss_good

    def session(self, rng: np.random.Generator, sample_time: float) -> Session:
        """A Markov-chain loss session."""
        return _GESession(self, rng)


class _DelaySession(Session):
    def __init__(self, steps: int) -> None:
        self.steps = steps

    def send(self, t: float) -> int | None:
        return self.steps


@dataclass(frozen=True)
class FixedDelay(Channel):
    """Every packet arrives ``delay`` seconds after it was sent.

    Attributes
    ----------
    delay
        Transport delay, s (>= 0); must be a whole number of control samples.
    """

    delay: float = 0.5

    def __post_init__(self) -> None:
        require_nonnegative("delay", self.delay, 's')

    def steps(self, sample_time: float) -> int:
        """The delay in control samples."""
        return require_multiple("delay", self.delay, sample_time, "the sample time", minimum=0)

    def session(self, rng: np.random.Generator, sample_time: float) -> Session:
        """A constant-delay session."""
        return _DelaySession(self.steps(sample_time))


class _CompositeSession(Session):
    def __init__(self, parts: list[Session]) -> None:
        self.parts = parts

    def can_send(self, t: float) -> bool:
        return all(p.can_send(t) for p in self.parts)

    def send(self, t: float) -> int | None:
        if not self.can_send(t):
            return None
        total, lost = 0, False
        for p in self.parts:  # every part sees the packet: draws stay aligned run to run
            d = p.send(t)
            if d is None:
                lost = True
            else:
                total += d
        return None if lost else total


@dataclass(frozen=True)
class Composite(Channel):
    """A packet must pass every part; the delays add.

    Attributes
    ----------
    parts
        The channels, applied in order.
    """

    parts: tuple[Channel, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.parts, (list, tuple)):
            raise ProblemError(f"`parts` must be a sequence of channels (got {self.parts!r})")
        object.__setattr__(self, "parts", tuple(self.parts))
        for p in self.parts:
            if not isinstance(p, Channel):
                raise ProblemError(f"`parts` must hold channels (got {p!r})")

    def session(self, rng: np.random.Generator, sample_time: float) -> Session:
        """Sessions of every part on the same generator."""
        return _CompositeSession([p.session(rng, sample_time) for p in self.parts])


@dataclass(frozen=True)
class ChannelSpec:
    """A channel as written in a problem file: ``[[channels]]`` tables.

    Attributes
    ----------
    name
        Label in results (e.g. ``"CCR 2 Hz"``).
    rate
        Communication rate, Hz; ``None`` means one slot per control sample.
    loss
        Bernoulli loss probability in [0, 1].
    burst
        Optional Gilbert-Elliott bursty loss on top.
    delay
        Fixed transport delay, s (multiple of the sample time).
    """

    name: str = "perfect"
    rate: float | None = None
    loss: float = 0.0
    burst: GilbertElliott | None = None
    delay: float = 0.0
    parts: tuple[Channel, ...] = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ProblemError(f"`channels.name` must be a non-empty string (got {self.name!r})")
        parts: list[Channel] = []
        if self.rate is not None:
            if not 0 < require_finite("channels.rate", self.rate) <= MAX_RATE:
                raise ProblemError(f"`channels.rate` must be > 0 Hz and <= {MAX_RATE:g} Hz (got {self.rate!r})")
        _probability("channels.loss", self.loss)
        if self.loss > 0:
            parts.append(BernoulliLoss(self.loss))
        if self.burst is not None:
            if not isinstance(self.burst, GilbertElliott):
                raise ProblemError(f"`channels.burst` must be a GilbertElliott table (got {self.burst!r})")
            parts.append(self.burst)
        require_nonnegative("channels.delay", self.delay, 's')
        if self.delay > 0:
            parts.append(FixedDelay(self.delay))
        object.__setattr__(self, "parts", tuple(parts))

    def delivery_probability(self) -> float:
        """Probability that a packet sent gets through: ``(1 - loss) (1 - burst.mean_loss)`` (stationary)."""
        p = 1.0 - self.loss
        if self.burst is not None:
            p *= 1.0 - self.burst.mean_loss
        return p

    def delay_steps(self, sample_time: float) -> int:
        """The fixed transport delay in control samples of ``sample_time`` s."""
        return FixedDelay(self.delay).steps(sample_time) if self.delay > 0 else 0

    def channel(self, rate: float | None = None, start: float = 0.0) -> Channel:
        """The composed channel; ``rate`` (Hz) overrides :attr:`rate` (a sub-task's own rate)."""
        rate = self.rate if rate is None else rate
        parts = ((ConstantRate(rate, start),) if rate is not None else ()) + self.parts
        return Composite(parts) if parts else Perfect()
