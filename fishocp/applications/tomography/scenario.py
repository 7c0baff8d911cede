"""Declared data-collection scenarios: how a problem file generates its trajectories.

A problem file does not type in measured points; it declares the experiment that
produces them - the flow, the vehicle, where the vehicles start and where they
head - and the trajectories are simulated, reproducibly, when the problem is
built::

    [scenario]
    vehicle = "fish"             # "particle" (Eq. 6.2) or "fish" (Eq. 6.15)
    speed = 0.25                 # s_h, m/s
    ahc = true                   # fish only: active heading control (Eq. 6.18)
    heading_jitter = 0.0         # std of a random heading perturbation, rad
    seed = 0                     # of the numpy Generator drawing the jitter

    [scenario.flow.radial]       # the true field (Eq. 6.14), also the truth scored against
    h1 = 0.3
    h2 = 1.0
    center = [2.5, 1.5]

    [[scenario.fans]]            # K_fan vehicles from one start, aimed around a point
    start = [0.0, 0.0]
    toward = [2.5, 1.5]
    count = 6
    spread = 1.2                 # total angular width of the fan, rad

Optional tables: ``[scenario.fish]`` overrides :meth:`FlowFishParams.seed` and
``[scenario.ahc_gains]`` overrides :meth:`AHCGains.seed`.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import MAX_STEPS, require_finite, require_int, require_positive, require_size
from fishocp.models.flow_fish import AHCGains, FlowFishParams

from .fields import FlowSpec
from .grid import TomographyGrid
from .vehicle import FishVehicle, ParticleVehicle, Trajectory

__all__ = ["VehicleKind", "Fan", "Scenario"]


class VehicleKind(enum.StrEnum):
    """Which vehicle model collects the data."""

    PARTICLE = "particle"
    """First-order particle, Eq. 6.1-6.2."""
    FISH = "fish"
    """3-DOF rigid-body fish, Eq. 6.15-6.16 (with AHC, Eq. 6.18, when ``ahc``)."""


@dataclass(frozen=True)
class Fan:
    """``count`` vehicles leaving ``start``, headings spread evenly about the bearing to ``toward``.

    Parameters
    ----------
    start
        Start point, m; must lie in the sensing domain (its boundary included).
    toward
        Aim point, m; the fan is centred on the bearing ``start -> toward``.
    count
        Number of vehicles, >= 1.
    spread
        Total angular width, rad, in [0, pi): headings are
        ``bearing + linspace(-spread/2, spread/2, count)`` (the bearing alone when ``count = 1``).
    """

    start: tuple[float, float]
    toward: tuple[float, float]
    count: int = 1
    spread: float = 0.0

    def __post_init__(self) -> None:
        for name in ("start", "toward"):
            value = getattr(self, name)
            if len(value) != 2:
                raise ProblemError(f"`{name}` must be a point (X, Y) in m (got {value!r})")
            object.__setattr__(self, name, (require_finite(f"{name}[0]", value[0]), require_finite(f"{name}[1]", value[1])))
        require_int('count', self.count, minimum=1)
        spread = require_finite("spread", self.spread)
        if not 0.0 <= spread < math.pi:
            raise ProblemError(f"`spread` must be in [0, pi) rad (got {self.spread!r})")
        if self.start == self.toward:
            raise ProblemError(f"`toward` must differ from `start` (both {self.start!r}): no bearing to aim along")

    @property
    def headings(self) -> np.ndarray:
        """Headings of the fan's vehicles, rad, shape (count,)."""
        bearing = math.atan2(self.toward[1] - self.start[1], self.toward[0] - self.start[0])
        if self.count == 1:
            return np.array([bearing])
        return bearing + np.linspace(-self.spread / 2, self.spread / 2, self.count)


@dataclass(frozen=True)
class Scenario:
    """A simulated data-collection campaign (module docstring for the file form).

    Parameters
    ----------
    flow
        The true flow field.
    fans
        Where the vehicles start and head; K = sum of the counts.
    speed
        Vehicle speed through the water ``s_h``, m/s.
    vehicle
        ``particle`` (Eq. 6.2) or ``fish`` (Eq. 6.15).
    ahc
        Fish only: active heading control on (Eq. 6.18).
    heading_jitter
        Standard deviation of a normal perturbation added to every fan heading, rad.
    seed
        Seed of the ``numpy.random.Generator`` drawing the jitter.
    dt
        Integration and sampling step, s.
    max_time
        Longest pass, s.
    fish
        Fish parameters (default :meth:`FlowFishParams.seed`).
    ahc_gains
        AHC gains (default :meth:`AHCGains.seed`).
    """

    flow: FlowSpec
    fans: tuple[Fan, ...]
    speed: float
    vehicle: VehicleKind = VehicleKind.PARTICLE
    ahc: bool = True
    heading_jitter: float = 0.0
    seed: int = 0
    dt: float = 0.05
    max_time: float = 200.0
    fish: FlowFishParams = field(default_factory=FlowFishParams.seed)
    ahc_gains: AHCGains = field(default_factory=AHCGains.seed)

    def __post_init__(self) -> None:
        if not isinstance(self.flow, FlowSpec):
            object.__setattr__(self, "flow", FlowSpec.of(self.flow))
        object.__setattr__(self, "fans", tuple(self.fans))
        if not self.fans:
            raise ProblemError("`fans` must declare at least one fan of trajectories (got none)")
        if not all(isinstance(f, Fan) for f in self.fans):
            raise ProblemError(f"`fans` must be Fan objects (got {self.fans!r})")
        require_positive("speed", self.speed)
        require_positive("dt", self.dt)
        require_positive("max_time", self.max_time)
        require_size("`max_time` / `dt` x vehicles", self.max_time / self.dt * sum(f.count for f in self.fans), MAX_STEPS,
                     "vehicle steps")
        jitter = require_finite("heading_jitter", self.heading_jitter)
        if jitter < 0:
            raise ProblemError(f"`heading_jitter` must be >= 0 rad (got {self.heading_jitter!r})")
        require_int('seed', self.seed, minimum=0)
        object.__setattr__(self, "vehicle", VehicleKind(self.vehicle))

    @property
    def starts(self) -> np.ndarray:
        """Start points, m, shape (K, 2)."""
        return np.vstack([np.repeat([f.start], f.count, axis=0) for f in self.fans])

    @property
    def headings(self) -> np.ndarray:
        """Entry headings with the seeded jitter, rad, shape (K,)."""
        base = np.concatenate([f.headings for f in self.fans])
        if self.heading_jitter == 0.0:
            return base
        return base + np.random.default_rng(self.seed).normal(0.0, self.heading_jitter, base.size)

    def vehicle_model(self) -> ParticleVehicle | FishVehicle:
        """The vehicle that collects the data."""
        if self.vehicle is VehicleKind.PARTICLE:
            return ParticleVehicle(self.flow.field, self.speed, dt=self.dt, max_time=self.max_time)
        return FishVehicle(self.flow.field, self.speed, ahc=self.ahc, params=self.fish, gains=self.ahc_gains,
                           dt=self.dt, max_time=self.max_time)

    def simulate(self, grid: TomographyGrid) -> tuple[Trajectory, ...]:
        """Run the campaign in ``grid``'s domain: one trajectory per fan heading."""
        return self.vehicle_model().simulate(grid, self.starts, self.headings)
