"""Position sensing and heading from positions, as in the seed's experiments (Sec. 2.5, 3.4).

The camera (or GPS in simulation) gives ``[X, Y]`` at a fixed rate with Gaussian
noise; the heading is estimated from successive positions, which avoids the
heading error of the lateral recoil (Sec. 2.5).  Randomness comes only from an
explicit :class:`numpy.random.Generator` or integer seed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.validation import (
    as_real_array,
    require_int,
    require_multiple,
    require_nonnegative,
    require_positive,
)

__all__ = ["PositionSensor", "heading_from_positions", "as_generator"]


def as_generator(rng: np.random.Generator | int) -> np.random.Generator:
    """An explicit Generator, or one seeded from an integer (no global state)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, bool) or not isinstance(rng, (int, np.integer)):
        raise ProblemError(f"`rng` must be a numpy Generator or an integer seed (got {rng!r})")
    return np.random.default_rng(int(rng))


@dataclass(frozen=True)
class PositionSensor:
    """Noisy position samples of ``X, Y`` (Sec. 3.4: 10 Hz, 1 cm Gaussian noise).

    Attributes
    ----------
    rate
        Sample rate, Hz.
    noise
        Standard deviation of the Gaussian noise on each coordinate, m.
    indices
        Positions of ``X`` and ``Y`` in the state vector (Eq. 3.29: 0 and 2).
    """

    rate: float = 10.0
    noise: float = 0.01
    indices: tuple[int, int] = (0, 2)

    def __post_init__(self) -> None:
        require_positive("rate", self.rate)
        require_nonnegative("noise", self.noise, 'm')

    def stride(self, dt: float) -> int:
        """Simulation steps per sensor sample; ``1 / rate`` must be a multiple of ``dt``."""
        return require_multiple("1/rate", 1.0 / self.rate, require_positive("dt", dt), "`dt`")

    def measure(self, t: ArrayLike, x: ArrayLike, dt: float, rng: np.random.Generator | int) -> tuple[np.ndarray, np.ndarray]:
        """Sample ``x`` (``(..., n_t, nx)`` on the grid ``t``) at :attr:`rate` and add noise.

        Returns
        -------
        t_s, xy
            Sample times ``(n_s,)`` and noisy positions ``(..., n_s, 2)``, m.
        """
        k = self.stride(dt)
        t = np.asarray(t, float)[::k]
        xy = np.asarray(x, float)[..., ::k, :][..., list(self.indices)]
        gen = as_generator(rng)
        return t, xy + self.noise * gen.standard_normal(xy.shape)


def heading_from_positions(xy: ArrayLike, lag: int = 1) -> np.ndarray:
    """Heading ``atan2(Y_k - Y_{k-lag}, X_k - X_{k-lag})``, unwrapped, rad (Sec. 2.5, 3.4).

    Parameters
    ----------
    xy
        Positions ``(..., n, 2)``, m.
    lag
        Samples between the two positions of each chord (>= 1).  A longer chord
        averages the position noise; it delays the estimate by about ``lag/2`` samples.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., n - lag)``: the heading at samples ``lag, ..., n-1``.
    """
    xy = as_real_array("xy", xy)
    require_int('lag', lag, minimum=1)
    if xy.ndim < 2 or xy.shape[-1] != 2 or xy.shape[-2] <= lag:
        raise ProblemError(f"`xy` must have shape (..., n > lag, 2) (got {xy.shape}, lag {lag})")
    d = xy[..., lag:, :] - xy[..., :-lag, :]
    return np.unwrap(np.arctan2(d[..., 1], d[..., 0]), axis=-1)
