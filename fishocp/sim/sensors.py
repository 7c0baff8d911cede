"""Position sensing and heading from positions, as in the seed's experiments (Sec. 2.5, 3.4).

The camera (or GPS in simulation) gives ``[X, Y]`` at a fixed rate with noise
(:class:`PositionNoise`); the heading is estimated from successive positions, which
avoids the heading error of the lateral recoil (Sec. 2.5).  Randomness comes only from
an explicit :class:`numpy.random.Generator` or integer seed.

The noise law
-------------
The seed writes "a Gaussian noise with +-0.02 m magnitude" (Sec. 4.2.3) and "1 cm
Gaussian noise" / "+-1 cm" (Sec. 3.4).  :class:`PositionNoise` takes any of the readings:
a Gaussian with a given standard deviation (``sigma``), a Gaussian whose stated ``+-a``
is a ``k``-sigma bound (``bound = a, sigmas = k``: ``sigma = a / k``), or a uniform law
within ``+-a`` (``sigma = a / sqrt 3``).  The seed's problem files use the 3-sigma
reading of the bound (Sec. 4.2.3: 0.00667 m; Sec. 3.4: 0.00333 m): a "+-" magnitude of a
Gaussian is a bound, and it is the reading under which the Sec. 3.4 identification
returns the clean yaw pole of Eq. 3.30 and the heading of the Sec. 4.2.3 fish does not
slip by 2 pi.  A plain number is a Gaussian standard deviation, m.
"""
from __future__ import annotations

import enum
import math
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

__all__ = ["PositionSensor", "PositionNoise", "NoiseLaw", "as_noise", "heading_from_positions", "as_generator"]


def as_generator(rng: np.random.Generator | int) -> np.random.Generator:
    """An explicit Generator, or one seeded from an integer (no global state)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (bool, np.bool_)) or not isinstance(rng, (int, np.integer)) or rng < 0:
        raise ProblemError(f"`rng` must be a numpy Generator or an integer seed >= 0 (got {rng!r})")
    return np.random.default_rng(int(rng))


class NoiseLaw(enum.StrEnum):
    """Distribution of the camera's position noise on each coordinate."""

    GAUSSIAN = "gaussian"
    """Normal, zero mean."""
    UNIFORM = "uniform"
    """Uniform within ``+-bound``."""


@dataclass(frozen=True)
class PositionNoise:
    """Noise on each camera coordinate, m: ``PositionNoise(sigma=0.01)``, ``PositionNoise(bound=0.02, sigmas=3)``
    or ``PositionNoise("uniform", bound=0.02)``.

    Attributes
    ----------
    law
        :class:`NoiseLaw`.
    sigma
        Standard deviation of a Gaussian, m (>= 0); give it or ``bound``.
    bound
        The stated ``+-a``, m (>= 0): for a Gaussian the ``sigmas``-sigma bound, for the
        uniform law its half-width.
    sigmas
        How many standard deviations ``bound`` is (Gaussian only, > 0; default 3).

    Notes
    -----
    Draws: a Gaussian scales ``Generator.standard_normal`` by :attr:`std` (the same numbers
    as a plain ``sigma * standard_normal``); the uniform law maps ``Generator.random``
    (``u`` in [0, 1)) to ``bound * (2 u - 1)``.  :meth:`unit` and :meth:`scale` split the
    two steps so that a batch of runs drawn as one block gives the per-run numbers.
    """

    law: NoiseLaw = NoiseLaw.GAUSSIAN
    sigma: float | None = None
    bound: float | None = None
    sigmas: float = 3.0

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "law", NoiseLaw(self.law))
        except ValueError as exc:
            raise ProblemError(f"`position_noise.law` must be one of {[k.value for k in NoiseLaw]} "
                               f"(got {self.law!r})") from exc
        if self.sigma is not None:
            require_nonnegative("position_noise.sigma", self.sigma, "m")
        if self.bound is not None:
            require_nonnegative("position_noise.bound", self.bound, "m")
        require_positive("position_noise.sigmas", self.sigmas)
        if self.law is NoiseLaw.UNIFORM:
            if self.bound is None or self.sigma is not None:
                raise ProblemError("`position_noise` of law 'uniform' takes `bound` (its half-width, m) and no "
                                   f"`sigma` (got sigma={self.sigma!r}, bound={self.bound!r})")
        elif (self.sigma is None) == (self.bound is None):
            raise ProblemError("`position_noise` of law 'gaussian' takes either `sigma` or `bound` (with `sigmas`), "
                               f"not {'both' if self.sigma is not None else 'neither'} (got sigma={self.sigma!r}, "
                               f"bound={self.bound!r})")

    @property
    def std(self) -> float:
        """Standard deviation of each coordinate's noise, m."""
        if self.law is NoiseLaw.UNIFORM:
            return float(self.bound) / math.sqrt(3.0)  # type: ignore[arg-type]
        if self.sigma is not None:
            return float(self.sigma)
        return float(self.bound) / self.sigmas  # type: ignore[arg-type]

    def unit(self, rng: np.random.Generator, shape: int | tuple[int, ...] | None = None,
             out: np.ndarray | None = None) -> np.ndarray:
        """Unscaled draws: standard normals (Gaussian) or uniforms in [0, 1) (uniform law)."""
        if self.law is NoiseLaw.UNIFORM:
            return rng.random(shape, out=out) if out is not None else rng.random(shape)
        return rng.standard_normal(shape, out=out) if out is not None else rng.standard_normal(shape)

    def scale(self, unit: np.ndarray | float) -> np.ndarray | float:
        """Noise from :meth:`unit` draws, m."""
        if self.law is NoiseLaw.UNIFORM:
            return float(self.bound) * (2.0 * unit - 1.0)  # type: ignore[arg-type]
        return self.std * unit

    def sample(self, rng: np.random.Generator, shape: int | tuple[int, ...] | None = None) -> np.ndarray:
        """Noise of ``shape``, m."""
        return self.scale(self.unit(rng, shape))  # type: ignore[return-value]

    def describe(self) -> str:
        """The reading in words (for reports)."""
        if self.law is NoiseLaw.UNIFORM:
            return f"uniform within +-{self.bound:g} m (sigma {self.std:.4g} m)"
        if self.sigma is not None:
            return f"Gaussian, sigma {self.sigma:g} m"
        return f"Gaussian, +-{self.bound:g} m as a {self.sigmas:g}-sigma bound (sigma {self.std:.4g} m)"


def as_noise(value: PositionNoise | float, name: str = "position_noise") -> PositionNoise:
    """A :class:`PositionNoise` from itself or from a Gaussian standard deviation (m)."""
    if isinstance(value, PositionNoise):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ProblemError(f"`{name}` must be a standard deviation in m or a noise law table (got {value!r})")
    return PositionNoise(sigma=require_nonnegative(name, float(value), "m"))


@dataclass(frozen=True)
class PositionSensor:
    """Noisy position samples of ``X, Y`` (Sec. 3.4: 10 Hz, 1 cm Gaussian noise).

    Attributes
    ----------
    rate
        Sample rate, Hz.
    noise
        Standard deviation of the Gaussian noise on each coordinate, m, or a :class:`PositionNoise`.
    indices
        Positions of ``X`` and ``Y`` in the state vector (Eq. 3.29: 0 and 2).
    """

    rate: float = 10.0
    noise: float | PositionNoise = 0.01
    indices: tuple[int, int] = (0, 2)

    def __post_init__(self) -> None:
        require_positive("rate", self.rate)
        as_noise(self.noise, "noise")
        if not isinstance(self.indices, (tuple, list)) or len(self.indices) != 2:
            raise ProblemError(f"`indices` must be the two state positions of X and Y (got {self.indices!r})")
        object.__setattr__(self, "indices", tuple(require_int(f"indices[{i}]", v, minimum=0)
                                                  for i, v in enumerate(self.indices)))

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
        t, x = as_real_array("t", t), as_real_array("x", x)
        if t.ndim != 1 or x.ndim < 2 or x.shape[-2] != t.shape[0] or x.shape[-1] <= max(self.indices):
            raise ProblemError(f"`x` must have shape (..., len(t), nx) with nx > {max(self.indices)} (the `indices`) "
                               f"for `t` of shape (n_t,) (got x {x.shape}, t {t.shape})")
        t = t[::k]
        xy = x[..., ::k, :][..., list(self.indices)]
        gen = as_generator(rng)
        if not isinstance(self.noise, PositionNoise):  # a plain standard deviation: sigma * standard normals
            return t, xy + self.noise * gen.standard_normal(xy.shape)
        return t, xy + self.noise.sample(gen, xy.shape)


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
