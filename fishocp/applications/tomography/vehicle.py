"""Vehicles that sample a flow field, and the data they return (Eq. 6.1-6.3, 6.15-6.18).

* :class:`ParticleVehicle` - the first-order particle of Eq. 6.2,
  ``rdot = s_h (cos psi, sin psi) + f(r)`` at constant heading.
* :class:`FishVehicle` - the rigid-body fish of Eq. 6.15 (:class:`~fishocp.models.flow_fish.FlowFish`)
  with or without the active heading control of Eq. 6.18.

Both start at a point of the (closed) sensing domain and record until they leave
it; the exit point is interpolated onto the boundary, so every recorded point
lies in the domain.  Integration is classical RK4 with a fixed step, all vehicles
at once.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.validation import as_real_array, require_finite, require_multiple, require_positive
from fishocp.models.base import rk4_step
from fishocp.models.flow_fish import AHCGains, FlowFish, FlowFishParams, wrap_angle

from .fields import FlowField
from .grid import TomographyGrid, _clip

__all__ = ["Trajectory", "integration_error", "ParticleVehicle", "FishVehicle"]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One recorded pass through the sensing area (the data of Eq. 6.3-6.11).

    Parameters
    ----------
    points
        Measured positions ``r(t_k)``, m, shape (n, 2), n >= 2.
    times
        Sample times, s, shape (n,), strictly increasing.
    speed
        Vehicle speed through the water ``s_h``, m/s (Eq. 6.1).
    heading
        Heading at entry ``psi_1^0``, rad: the predicted trajectory Eq. 6.1 and the
        speeds Eq. 6.7 assume it is held.
    heading_history
        Measured heading at each sample, rad, shape (n,), or None (not recorded).
    """

    points: np.ndarray
    times: np.ndarray
    speed: float
    heading: float
    heading_history: np.ndarray | None = None

    def __post_init__(self) -> None:
        pts = as_real_array("points", self.points)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ProblemError(f"`points` must have shape (n, 2) (got {pts.shape})")
        if pts.shape[0] < 2:
            raise ProblemError(f"a trajectory needs at least two points (got {pts.shape[0]})")
        t = as_real_array("times", self.times).ravel()
        if t.size != pts.shape[0]:
            raise ProblemError(f"`times` must have one entry per point ({pts.shape[0]}) (got {t.size})")
        steps = np.diff(t)
        if (steps <= 0).any():
            k = int(np.flatnonzero(steps <= 0)[0])
            raise ProblemError(f"`times` must be strictly increasing (times[{k}] = {t[k]!r}, times[{k + 1}] = {t[k + 1]!r})")
        require_positive("speed", self.speed)
        require_finite("heading", self.heading)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "speed", float(self.speed))
        object.__setattr__(self, "heading", float(self.heading))
        if self.heading_history is not None:
            h = as_real_array("heading_history", self.heading_history).ravel()
            if h.size != t.size:
                raise ProblemError(f"`heading_history` must have one entry per point ({t.size}) (got {h.size})")
            object.__setattr__(self, "heading_history", h)

    @property
    def duration(self) -> float:
        """``t^f - t^0``, s."""
        return float(self.times[-1] - self.times[0])

    @property
    def max_heading_deviation(self) -> float | None:
        """``max |psi(t) - psi_1^0|`` over the pass, rad; None without a heading history."""
        if self.heading_history is None:
            return None
        return float(np.max(np.abs(wrap_angle(self.heading_history - self.heading))))

    def to_dict(self) -> dict[str, object]:
        """JSON-safe form (``from_dict``-compatible keys)."""
        out: dict[str, object] = {"points": self.points.tolist(), "times": self.times.tolist(),
                                  "speed": self.speed, "heading": self.heading}
        if self.heading_history is not None:
            out["heading_history"] = self.heading_history.tolist()
        return out


def integration_error(trajectory: Trajectory) -> np.ndarray:
    """Motion-integration error ``d`` of one trajectory, m, shape (2,) (Eq. 6.3).

    ``d = r(t^f) - r(t^0) - s_h (t^f - t^0) (cos psi, sin psi)``: the actual
    displacement minus the predicted straight run of Eq. 6.1 at the entry heading.
    """
    e = np.array([np.cos(trajectory.heading), np.sin(trajectory.heading)])
    return trajectory.points[-1] - trajectory.points[0] - trajectory.speed * trajectory.duration * e


def _record(grid: TomographyGrid, step, x0: np.ndarray, pos: tuple[int, int], dt: float, max_time: float,
            heading_index: int | None, on_sample=None) -> list[tuple[np.ndarray, np.ndarray, np.ndarray | None]]:
    """Step all vehicles until each leaves ``grid``'s domain or ``max_time``; clip the exit to the boundary."""
    k = x0.shape[0]
    x = x0.copy()
    active = np.ones(k, dtype=bool)
    pts = [[x0[i, list(pos)].copy()] for i in range(k)]
    times = [[0.0] for _ in range(k)]
    heads = [[x0[i, heading_index]] if heading_index is not None else None for i in range(k)]
    n_steps = int(np.ceil(max_time / dt - 1e-9))
    cols = list(pos)
    for n in range(n_steps):
        if on_sample is not None:
            on_sample(n, x, active)
        x_new = step(x)
        t_new = (n + 1) * dt
        p_all = x_new[:, cols]
        inside_all = grid.contains(p_all) & np.isfinite(p_all).all(axis=1)
        for i in np.flatnonzero(active).tolist():
            p_old, p_new = pts[i][-1], p_all[i]
            if inside_all[i]:
                frac = 1.0
            elif not np.isfinite(p_new).all():
                active[i] = False
                continue
            else:
                d = p_new - p_old
                _, frac = _clip(p_old[0], p_old[1], d[0], d[1], grid.x_range, grid.y_range)
                frac = max(frac, 0.0)
                p_new = _snap(grid, p_old + frac * d)
                active[i] = False
            if frac > 0.0:
                pts[i].append(p_new.copy())
                times[i].append(t_new - (1.0 - frac) * dt)
                if heads[i] is not None:
                    psi = x[i, heading_index] + frac * (x_new[i, heading_index] - x[i, heading_index])
                    heads[i].append(psi)
        x = x_new
        if not active.any():
            break
    return [(np.asarray(p), np.asarray(t), None if h is None else np.asarray(h)) for p, t, h in zip(pts, times, heads)]


def _snap(grid: TomographyGrid, p: np.ndarray) -> np.ndarray:
    """Put an interpolated exit point exactly into the closed domain (it is on the boundary up to rounding)."""
    return np.array([min(max(p[0], grid.x_range[0]), grid.x_range[1]),
                     min(max(p[1], grid.y_range[0]), grid.y_range[1])])


def _check_starts(grid: TomographyGrid, starts: np.ndarray) -> None:
    outside = ~grid.contains(starts)
    if outside.any():
        i = int(np.flatnonzero(outside)[0])
        raise ProblemError(f"start {i} = {tuple(starts[i])} must lie in the sensing domain "
                           f"x in {grid.x_range}, y in {grid.y_range}")


def _trajectories(raw, speed: float, headings: np.ndarray) -> tuple[Trajectory, ...]:
    out = []
    for i, (p, t, h) in enumerate(raw):
        if p.shape[0] < 2:
            raise ProblemError(f"trajectory {i} (heading {headings[i]:.4g} rad) leaves the sensing domain at its "
                               "start: it records fewer than two points; aim it into the domain")
        out.append(Trajectory(p, t, speed, float(headings[i]), h))
    return tuple(out)


@dataclass(frozen=True)
class ParticleVehicle:
    """The first-order particle of Eq. 6.1-6.2 in a steady flow.

    Parameters
    ----------
    flow
        The flow field ``f(r)``.
    speed
        Speed through the water ``s_h``, m/s.
    dt
        Integration and sampling step, s.
    max_time
        Longest pass recorded, s.
    """

    flow: FlowField
    speed: float
    dt: float = 0.05
    max_time: float = 200.0

    def __post_init__(self) -> None:
        require_positive("speed", self.speed)
        require_positive("dt", self.dt)
        require_positive("max_time", self.max_time)

    @cached_property
    def _step(self) -> ca.Function:
        p = ca.SX.sym("p", 2)
        e = ca.SX.sym("e", 2)
        rhs = ca.Function("particle", [p, e], [self.speed * e + self.flow.symbolic(p)])
        return ca.Function("particle_step", [p, e], [rk4_step(rhs, p, e, self.dt)])

    def simulate(self, grid: TomographyGrid, starts: ArrayLike, headings: ArrayLike) -> tuple[Trajectory, ...]:
        """Passes from ``starts`` (m, shape (K, 2)) at ``headings`` (rad, shape (K,)) until each leaves ``grid``."""
        s = np.atleast_2d(as_real_array("starts", starts))
        psi = np.atleast_1d(as_real_array("headings", headings)).ravel()
        _check_starts(grid, s)
        e = np.vstack([np.cos(psi), np.sin(psi)])
        step_map = self._step.map(s.shape[0])
        raw = _record(grid, lambda x: np.asarray(step_map(x.T, e)).T, s, (0, 1), self.dt, self.max_time, None)
        return _trajectories(raw, self.speed, psi)


@dataclass(frozen=True)
class FishVehicle:
    """The robotic fish of Eq. 6.15-6.16 swimming at ``speed``, optionally under AHC (Eq. 6.18).

    Parameters
    ----------
    flow
        The flow field.
    speed
        Surge speed through still water ``s_h``, m/s (Sec. 6.3: 0.25); sets ``T_x = X_|u| s_h``.
    ahc
        Whether the active heading control holds the entry heading.
    params
        Fish parameters (default :meth:`FlowFishParams.seed`).
    gains
        AHC gains and period (default :meth:`AHCGains.seed`).
    dt
        Integration and sampling step, s; ``gains.sample_time`` must be a multiple of it.
    max_time
        Longest pass recorded, s.
    """

    flow: FlowField
    speed: float = 0.25
    ahc: bool = True
    params: FlowFishParams = field(default_factory=FlowFishParams.seed)
    gains: AHCGains = field(default_factory=AHCGains.seed)
    dt: float = 0.05
    max_time: float = 200.0

    def __post_init__(self) -> None:
        require_positive("speed", self.speed)
        require_positive("dt", self.dt)
        require_positive("max_time", self.max_time)
        require_multiple("gains.sample_time", self.gains.sample_time, self.dt, "`dt`")

    @cached_property
    def model(self) -> FlowFish:
        """The CasADi model of Eq. 6.15 in this flow."""
        return FlowFish(self.flow, self.params)

    @cached_property
    def _step(self) -> ca.Function:
        x = ca.SX.sym("x", 6)
        u = ca.SX.sym("u", 3)
        return ca.Function("fish_step", [x, u], [rk4_step(self.model.f, x, u, self.dt)])

    def simulate(self, grid: TomographyGrid, starts: ArrayLike, headings: ArrayLike) -> tuple[Trajectory, ...]:
        """Passes from ``starts`` (m, (K, 2)) at entry ``headings`` (rad, (K,)); heading histories recorded."""
        s = np.atleast_2d(as_real_array("starts", starts))
        psi0 = np.atleast_1d(as_real_array("headings", headings)).ravel()
        _check_starts(grid, s)
        k = s.shape[0]
        x0 = np.vstack([self.model.initial_state(tuple(s[i]), psi0[i], self.speed) for i in range(k)])
        p = self.params
        tau = np.zeros((3, k))
        tau[0] = p.surge_thrust(self.speed)
        integral = np.zeros(k)
        per_sample = require_multiple("gains.sample_time", self.gains.sample_time, self.dt, "`dt`")
        step_map = self._step.map(k)

        def control(n: int, x: np.ndarray, active: np.ndarray) -> None:
            if not self.ahc or n % per_sample:
                return
            err = wrap_angle(psi0 - x[:, 4])
            integral[:] += err
            delta = np.clip(self.gains.kp * err + self.gains.ki * integral, -p.bias_max, p.bias_max)
            tau[2] = -p.steer_gain * delta

        raw = _record(grid, lambda x: np.asarray(step_map(x.T, tau)).T, x0, (0, 2), self.dt, self.max_time, 4, control)
        return _trajectories(raw, self.speed, psi0)
