"""Channels of fishocp.sim.channels: rates, loss, bursts, delay; seeded and composable."""
import numpy as np
import pytest

from fishocp import ProblemError
from fishocp.sim.channels import BernoulliLoss, ChannelSpec, Composite, ConstantRate, FixedDelay, GilbertElliott


def _slots(rate, n=60, dt=0.5):
    s = ConstantRate(rate).session(np.random.default_rng(0), dt)
    return [k for k in range(n) if s.can_send(k * dt) and s.send(k * dt) == 0]


def test_constant_rate_slots_sec_4_2_3():
    assert _slots(2.0, 10) == list(range(10))            # CCR 2 Hz: every 0.5-s sample
    assert _slots(0.5, 16) == [0, 4, 8, 12]               # RCR 0.5 Hz (Fig. 4.6)
    assert _slots(0.3, 31) == [0, 7, 14, 20, 27]          # 0.3 Hz (Sec. 4.2.4): 0, 3.5, 7, 10, 13.5 s


def test_bernoulli_rate_and_seed_reproducible():
    a = [BernoulliLoss(0.3).session(np.random.default_rng(5), 0.5).send(0) for _ in range(1)]
    s1 = BernoulliLoss(0.3).session(np.random.default_rng(5), 0.5)
    s2 = BernoulliLoss(0.3).session(np.random.default_rng(5), 0.5)
    r1 = [s1.send(0) for _ in range(4000)]
    assert r1 == [s2.send(0) for _ in range(4000)] and a[0] == r1[0]
    assert abs(sum(v is None for v in r1) / 4000 - 0.3) < 0.03


def test_gilbert_elliott_bursts_longer_than_bernoulli():
    ge = GilbertElliott(0.05, 0.2, 0.0, 1.0)
    s = ge.session(np.random.default_rng(1), 0.5)
    lost = np.array([s.send(0) is None for _ in range(20000)])
    assert abs(lost.mean() - ge.mean_loss) < 0.03
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0])))[::2]
    assert runs.mean() > 3.0                              # mean burst 1/p_bad_good = 5


def test_delay_and_composite():
    c = Composite((ConstantRate(1.0), FixedDelay(1.0)))
    s = c.session(np.random.default_rng(0), 0.5)
    assert [s.send(k * 0.5) for k in range(4)] == [2, None, 2, None]
    assert ChannelSpec(rate=0.5, delay=0.5).channel().session(np.random.default_rng(0), 0.5).send(0.0) == 1


@pytest.mark.parametrize("make", [lambda: ConstantRate(-1.0), lambda: BernoulliLoss(1.5), lambda: FixedDelay(-0.1),
                                  lambda: GilbertElliott(p_good_bad=-0.1), lambda: ChannelSpec(rate=0.0),
                                  lambda: ChannelSpec(loss=2.0)])
def test_bad_channels_raise(make):
    with pytest.raises(ProblemError):
        make()


def test_delay_not_multiple_of_sample_time():
    with pytest.raises(ProblemError, match="multiple"):
        FixedDelay(0.3).session(np.random.default_rng(0), 0.5)
