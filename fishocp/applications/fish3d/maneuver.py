"""Open-loop manoeuvres of the 3-D fish (Sec. 5.1.4, Fig. 5.5-5.6): a timed schedule of tail and BCD inputs.

The fish starts at rest at ``start_depth`` (on the tank bottom when it equals
``bottom_depth``) and follows ``phases``, each holding a flapping frequency, a bias,
an electrolyser rate and a valve rate.  :meth:`Fish3DManeuver.simulate` integrates
:class:`~fishocp.models.fish3d.Fish3D` with RK4 at ``dt`` and reports, per phase and
for the whole run, the depth change, turn, speeds and the time to the surface.

Contact
-------
The model has no walls.  Here the tank bottom and the surface are inelastic
limits applied after every RK4 step (a projection): below the bottom the fish is
put back on it with no downward speed; above the surface, back at ``Z = 0`` with
no upward speed (it floats; the part of the hull leaving the water is not modelled).
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.problem import Scenario
from fishocp.core.serialize import jsonable
from fishocp.core.solution import SolveStats
from fishocp.core.validation import MAX_SAMPLES, require_finite, require_multiple, require_positive, require_size
from fishocp.models.fish3d import Fish3D, Fish3DParams
from fishocp.results.simulation import EntryOutcome, SimulationSolution, all_finite
from fishocp.sim.integrators import Method, step_function

__all__ = ["ManeuverPhase", "Fish3DManeuver"]

RESULT_UNITS = {"t_start": "s", "t_end": "s", "depth_start": "m", "depth_end": "m", "depth_change": "m", "min_depth": "m",
                "max_depth": "m", "turn_deg": "deg", "mean_speed": "m/s", "max_rise_rate": "m/s", "max_dive_rate": "m/s",
                "lift_off_time": "s", "time_to_surface": "s", "seed_time_to_surface": "s", "seed_turn_deg": "deg"}

REVERSAL_THRESHOLD = 0.01
"""Depth travel, m, that counts as a change of vertical direction (ignores sub-centimetre jitter)."""


@dataclass(frozen=True)
class ManeuverPhase:
    """One step of the open-loop schedule.

    Attributes
    ----------
    duration
        Length of the phase, s (> 0, a multiple of the problem's ``dt``).
    frequency
        Flapping frequency, Hz (> 0); ``None`` keeps the tail still at the bias angle.
    bias_deg
        Flapping bias, degrees (positive: tail to port, the fish turns to port).
    voltage
        Electrolyser voltage in [3, 5] V (rate by :meth:`Fish3DParams.gas_rate_at`); ``None``: see ``gas_rate``.
    gas_rate
        Electrolyser rate, m^3/s at atmospheric pressure (>= 0); give it or ``voltage``, not both.
    release_rate
        Valve release rate, m^3/s (>= 0; the open valve of Sec. 5.2 is ``Fish3DParams.release_rate``).
    name
        Label for the results table.
    """

    duration: float
    frequency: float | None = None
    bias_deg: float = 0.0
    voltage: float | None = None
    gas_rate: float = 0.0
    release_rate: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        require_positive("duration", self.duration)
        if self.frequency is not None:
            require_positive("frequency", self.frequency)
        if abs(require_finite("bias_deg", self.bias_deg)) >= 90:
            raise ProblemError(f"`bias_deg` must be in (-90, 90) degrees (got {self.bias_deg!r})")
        for name in ("gas_rate", "release_rate"):
            if require_finite(name, getattr(self, name)) < 0:
                raise ProblemError(f"`{name}` must be >= 0 m^3/s (a rate into or out of the chamber; got "
                                   f"{getattr(self, name)!r})")
        if self.voltage is not None and self.gas_rate != 0.0:
            raise ProblemError(f"give `voltage` ({self.voltage!r}) or `gas_rate` ({self.gas_rate!r}), not both")

    def inputs(self, params: Fish3DParams) -> np.ndarray:
        """Model input ``[frequency, bias, gas_rate, release_rate]`` (Hz, rad, m^3/s, m^3/s)."""
        rate = params.gas_rate_at(self.voltage) if self.voltage is not None else self.gas_rate
        return np.array([self.frequency or 0.0, math.radians(self.bias_deg), rate, self.release_rate])


@dataclass(frozen=True)
class Fish3DManeuver(Scenario):
    """An open-loop 3-D manoeuvre of :class:`~fishocp.models.fish3d.Fish3D` (Sec. 5.1.4).

    Parameters
    ----------
    phases
        The schedule, run in order.
    start_depth
        Initial depth, m (>= 0, <= ``bottom_depth``); the fish starts at rest, heading ``psi = 0``.
    bottom_depth
        Depth of the tank bottom, m (> 0; ``inf``: open water).
    start_deficit
        Gas missing to neutral buoyancy at the start, m^3 at atmospheric pressure
        (negative: a surplus).  The start gas must lie in ``[0, chamber capacity]``.
    stop_at_surface
        End the run when the fish reaches the surface (the spiral ascent).
    dt
        RK4 step, s (<= 0.05: at least 20 steps per stroke at 1 Hz).
    params
        Fish parameters; default :meth:`Fish3DParams.seed`.
    seed_time_to_surface, seed_turn_deg
        The seed's reported values, s and degrees, compared in the summary row (optional).
    """

    kind: ClassVar[str] = "fish3d_maneuver"

    phases: tuple[ManeuverPhase, ...]
    start_depth: float
    bottom_depth: float = math.inf
    start_deficit: float = 0.0
    stop_at_surface: bool = False
    dt: float = 0.01
    params: Fish3DParams = field(default_factory=Fish3DParams.seed)
    seed_time_to_surface: float | None = None
    seed_turn_deg: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.params, Fish3DParams):
            raise ProblemError(f"`params` must be a Fish3DParams (got {type(self.params).__name__})")
        if not self.phases or not all(isinstance(p, ManeuverPhase) for p in self.phases):
            raise ProblemError(f"`phases` must be a non-empty sequence of ManeuverPhase (got {self.phases!r})")
        object.__setattr__(self, "phases", tuple(self.phases))
        depth = require_finite("start_depth", self.start_depth)
        if depth < 0:
            raise ProblemError(f"`start_depth` must be >= 0 m (Z is positive down; {depth!r} is above the surface)")
        require_positive("bottom_depth", self.bottom_depth, allow_inf=True)
        if depth > self.bottom_depth:
            raise ProblemError(f"`start_depth` ({depth!r} m) must be <= `bottom_depth` ({self.bottom_depth!r} m)")
        dt = require_positive("dt", self.dt)
        if dt > 0.05:
            raise ProblemError(f"`dt` must be <= 0.05 s to resolve the tail stroke (got {dt!r})")
        require_size("`phases.duration` / `dt`", sum(require_positive("duration", ph.duration) for ph in self.phases) / dt,
                     MAX_SAMPLES, "RK4 steps")
        p = self.params
        for i, ph in enumerate(self.phases):
            where = f"phases[{i}]"
            require_multiple(f"{where}.duration", ph.duration, dt, "`dt`", rtol=1e-6)
            if ph.voltage is not None:
                try:
                    p.gas_rate_at(ph.voltage)
                except ProblemError as exc:
                    raise ProblemError(f"`{where}`: {exc} (the tested electrolyser range, Sec. 5.2)") from exc
            elif ph.gas_rate > p.gas_rate_5v:
                raise ProblemError(f"`{where}.gas_rate` must be <= {p.gas_rate_5v:g} m^3/s (5 V, Sec. 5.2; got {ph.gas_rate!r})")
            if ph.release_rate > p.release_rate:
                raise ProblemError(f"`{where}.release_rate` must be <= {p.release_rate:g} m^3/s (the open valve, "
                                   f"Sec. 5.2; got {ph.release_rate!r})")
        gas = self.start_gas
        capacity = Fish3D(p).chamber_capacity(depth)
        if not 0 <= gas <= capacity:
            raise ProblemError(f"`start_deficit` ({self.start_deficit!r} m^3) leaves {gas:.4g} m^3 of gas, outside the "
                               f"chamber's [0, {capacity:.4g}] m^3 at {depth:g} m")
        for name in ("seed_time_to_surface", "seed_turn_deg"):
            if getattr(self, name) is not None:
                require_finite(name, getattr(self, name))

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-safe description (``from_dict`` reads it back); unset optional values are left out."""
        out = super().to_dict()
        out["phases"] = [{k: v for k, v in jsonable(dataclasses.asdict(ph)).items() if v is not None} for ph in self.phases]
        return {k: v for k, v in out.items() if v is not None}

    @property
    def start_gas(self) -> float:
        """Initial stored gas, m^3 at atmospheric pressure (neutral gas minus ``start_deficit``)."""
        return Fish3D(self.params).neutral_gas(self.start_depth) - require_finite("start_deficit", self.start_deficit)

    @property
    def duration(self) -> float:
        """Length of the schedule, s."""
        return sum(ph.duration for ph in self.phases)

    def _step(self, model: Fish3D) -> ca.Function:
        """One RK4 step of the model followed by the bottom/surface projection (module docstring)."""
        step = step_function(model, self.dt, Method.RK4)
        x, u = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu)
        xn = step(x, u)
        z = ca.fmin(ca.fmax(xn[2], 0.0), self.bottom_depth)
        w = ca.if_else(z >= self.bottom_depth, ca.fmin(xn[6], 0.0), ca.if_else(z <= 0.0, ca.fmax(xn[6], 0.0), xn[6]))
        xn = ca.vertcat(xn[:2], z, xn[3:6], w, xn[7:])
        return ca.Function("contact_step", [x, u], [xn])

    def simulate(self, *, runs: int | None = None,
                 progress: Callable[[int, int], None] | None = None) -> SimulationSolution:
        """Run the schedule once (the scenario is deterministic).

        Parameters
        ----------
        runs
            ``None`` or 1 (there is nothing random to repeat).
        progress
            Called as ``progress(done, total)`` after each phase.

        Returns
        -------
        SimulationSolution
            ``results[0]`` is the whole run, then one entry per phase; ``traces``
            hold ``t`` (s), ``x`` (states), ``u`` (inputs), ``phase_starts`` (s).
        """
        if runs is not None and runs != 1:
            raise ProblemError(f"`runs` must be 1 for this deterministic scenario (got {runs!r})")
        started = time.perf_counter()
        model = Fish3D(self.params)
        step = self._step(model)
        x = model.rest_state(self.start_depth, self.start_gas)
        xs, us, starts = [x[None, :]], [], []
        for i, ph in enumerate(self.phases):
            n = int(round(ph.duration / self.dt))
            u = np.tile(ph.inputs(self.params), (n, 1))
            traj = np.asarray(step.mapaccum(n)(x, u.T)).T
            starts.append(self.dt * sum(len(v) for v in us))
            xs.append(traj)
            us.append(u)
            x = traj[-1]
            if progress is not None:
                progress(i + 1, len(self.phases))
            if self.stop_at_surface and np.any(traj[:, 2] <= 0.0):
                break
        states, inputs = np.vstack(xs), np.vstack(us)
        t = self.dt * np.arange(states.shape[0])
        surface_time = self._surface_time(t, states)
        if self.stop_at_surface and surface_time is not None:
            keep = int(np.searchsorted(t, surface_time)) + 1
            states, t, inputs = states[:keep], t[:keep], inputs[: keep - 1]
        finite = bool(np.isfinite(states).all())
        bounds = [*starts, t[-1]]
        rows = [self._row("total", t, states, 0, len(t) - 1, surface_time, seed=True)]
        for i, ph in enumerate(self.phases[: len(starts)]):
            k0 = int(round(bounds[i] / self.dt))
            k1 = min(int(round(bounds[i + 1] / self.dt)), len(t) - 1)
            rows.append(self._row(ph.name or f"phase {i + 1}", t, states, k0, k1, None, seed=False))
        message = self._message(rows[0])
        outcome = EntryOutcome(runs=1, nonfinite=int(not (finite and all_finite(
            [v for v in rows[0].values() if isinstance(v, float)]))))
        for row in rows:
            row.update(outcome.to_row())
        return SimulationSolution(
            problem=self, status=outcome.status, solver="rk4",
            message=message if finite else "the simulation produced non-finite states",
            result_units=RESULT_UNITS,
            stats=SolveStats(wall_time=time.perf_counter() - started, iterations=len(t) - 1),
            results=tuple(rows), runs=1,
            traces={"t": t, "x": states, "u": inputs, "phase_starts": np.asarray(starts)},
            plotter=_plot)

    def _surface_time(self, t: np.ndarray, x: np.ndarray) -> float | None:
        """First time the fish reaches ``Z = 0`` after leaving depth (interpolated with the speed), s."""
        if self.start_depth <= 0:
            return None
        hits = np.flatnonzero(x[:, 2] <= 0.0)
        if hits.size == 0:
            return None
        k = int(hits[0]) - 1
        rise = -x[k, 6]
        frac = min(x[k, 2] / (rise * self.dt), 1.0) if rise > 0 else 1.0
        return float(t[k] + frac * self.dt)

    def _row(self, name: str, t: np.ndarray, x: np.ndarray, k0: int, k1: int,
             surface_time: float | None, seed: bool) -> dict[str, Any]:
        depth, seg = x[k0:k1 + 1, 2], x[k0:k1 + 1]
        speed = np.hypot(seg[:, 4], seg[:, 5])
        turn = math.degrees(float(seg[-1, 3] - seg[0, 3]))
        row: dict[str, Any] = {
            "name": name, "t_start": float(t[k0]), "t_end": float(t[k1]),
            "depth_start": float(depth[0]), "depth_end": float(depth[-1]),
            "depth_change": float(depth[-1] - depth[0]), "min_depth": float(depth.min()),
            "max_depth": float(depth.max()), "turn_deg": turn, "mean_speed": float(speed.mean()),
            "max_rise_rate": float(max(-seg[:, 6].min(), 0.0)), "max_dive_rate": float(max(seg[:, 6].max(), 0.0)),
            "depth_reversals": _reversals(depth), "lift_off_time": _lift_off(t[k0:k1 + 1], depth, self.bottom_depth),
            "time_to_surface": surface_time,
            "seed_time_to_surface": self.seed_time_to_surface if seed else None,
            "seed_turn_deg": self.seed_turn_deg if seed else None,
        }
        return row

    def _message(self, total: Mapping[str, Any]) -> str:
        parts = [f"depth {total['depth_start']:.3g} -> {total['depth_end']:.3g} m, turn {total['turn_deg']:.0f} deg"]
        if total["time_to_surface"] is not None:
            parts.append(f"surface at {total['time_to_surface']:.1f} s")
        if self.seed_time_to_surface is not None:
            parts.append(f"seed: {self.seed_time_to_surface:g} s")
        if self.seed_turn_deg is not None:
            parts.append(f"seed turn: {self.seed_turn_deg:g} deg")
        return "; ".join(parts)


def _reversals(depth: np.ndarray) -> int:
    """Changes of vertical direction with at least :data:`REVERSAL_THRESHOLD` of travel each way."""
    count, direction, extreme = 0, 0, depth[0]
    for z in depth[1:]:
        if direction >= 0 and z < extreme - REVERSAL_THRESHOLD:
            count += direction > 0
            direction, extreme = -1, z
        elif direction <= 0 and z > extreme + REVERSAL_THRESHOLD:
            count += direction < 0
            direction, extreme = 1, z
        elif (direction > 0 and z > extreme) or (direction < 0 and z < extreme):
            extreme = z
    return int(count)


def _lift_off(t: np.ndarray, depth: np.ndarray, bottom: float) -> float | None:
    """First time the fish is off the bottom after resting on it, s (``None`` if it never rested there)."""
    if not math.isfinite(bottom) or depth[0] < bottom:
        return None
    off = np.flatnonzero(depth < bottom)
    return float(t[off[0] - 1]) if off.size else None


def _plot(solution: SimulationSolution, ax: Any = None) -> Any:
    """Depth vs time, the horizontal path and the stored gas (Fig. 5.5-5.6 style); returns the axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    tr = solution.traces
    t, x = tr["t"], tr["x"]
    ax[0].plot(t, x[:, 2])
    ax[0].invert_yaxis()
    ax[0].set(xlabel="t [s]", ylabel="depth Z [m] (down)", title="depth")
    for t0 in tr["phase_starts"][1:]:
        ax[0].axvline(t0, color="0.8", lw=0.8)
    ax[1].plot(x[:, 1], x[:, 0])
    ax[1].set(xlabel="Y [m]", ylabel="X [m]", title="path seen from above", aspect="equal")
    ax[2].plot(t, x[:, 9] * 1e6)
    ax[2].set(xlabel="t [s]", ylabel="stored gas [ml at 1 atm]", title="gas")
    ax[0].figure.tight_layout()
    return ax
