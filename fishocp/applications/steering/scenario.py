"""Heading control of the nonlinear fish under unreliable communication (Sec. 4.2.2-4.2.4).

:class:`SteeringScenario` is declarative: plant (Fish2D at constant flapping
frequency, servo limit), sensing (camera positions with noise, heading from
positions), a list of controllers, a list of channels and a schedule of sub-tasks
(task divider, Sec. 4.2.2).  :meth:`SteeringScenario.simulate` runs every
(controller, channel) entry ``runs`` times (Monte Carlo over seeds) and returns a
:class:`~fishocp.results.simulation.SimulationSolution`.

Run ``r`` of channel ``c`` uses ``numpy.random.default_rng([seed, c, r])`` for every
controller: common random numbers, so controllers are compared on the same noise.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.problem import Scenario
from fishocp.core.schema import from_mapping
from fishocp.core.solution import SolveStats
from fishocp.core.validation import (
    MAX_SAMPLES,
    MAX_STEPS,
    require_bool,
    require_finite,
    require_int,
    require_nonnegative,
    require_size,
)
from fishocp.models.fish2d import Fish2D
from fishocp.results.simulation import EntryOutcome, SimulationSolution, all_finite, overall_status, summary_message
from fishocp.sim.channels import ChannelSpec
from fishocp.sim.sensors import PositionNoise, as_noise

from .controllers import ControllerKind, ControllerSpec
from .loop import HeadingHold, LoopSettings, RunTrace, SubTaskWindow, run_loop
from .metrics import run_metrics
from .plant import PlantParams, SteeringPlant

__all__ = ["SteeringScenario", "SubTask", "ControllerSpec", "ControllerKind", "PlantParams", "SteeringPlant",
           "MAX_HEADING", "SEED_POSITION_NOISE"]

SEED_POSITION_NOISE = PositionNoise(bound=0.02, sigmas=3.0)
"""Sec. 4.2.3's "Gaussian noise with +-0.02 m magnitude", the bound read as 3 sigma (sigma = 0.00667 m)."""

MAX_HEADING = 1000.0
"""Largest desired heading accepted, rad (about 160 turns; larger values lose all precision in the heading error)."""

RESULT_UNITS = {"triggers": "packets", "triggers_subtasks": "packets", "triggers_std": "packets",
                "transmissions": "packets", "mse_total": "rad^2", "mse_subtasks": "rad^2", "mse_total_std": "rad^2",
                "mse_subtasks_std": "rad^2", "settling_time": "s", "overshoot": "rad", "max_abs_bias": "rad",
                "bias_violations": "samples"}


def _positive(name: str, value: float) -> float:
    if require_finite(name, value) <= 0:
        raise ProblemError(f"`{name}` must be > 0 (got {value!r})")
    return value


@dataclass(frozen=True)
class SubTask:
    """One sub-task of the task divider (Sec. 4.2.2).

    Attributes
    ----------
    psi_d
        Desired heading, rad.
    duration
        Length, s (> 0).
    rate
        Channel rate during this sub-task, Hz; ``None`` keeps the channel's.
    """

    psi_d: float
    duration: float
    rate: float | None = None

    def __post_init__(self) -> None:
        if abs(require_finite("schedule.psi_d", self.psi_d)) > MAX_HEADING:
            raise ProblemError(f"`schedule.psi_d` must be within ±{MAX_HEADING:g} rad (got {self.psi_d!r})")
        _positive("schedule.duration", self.duration)
        if self.rate is not None:
            _positive("schedule.rate", self.rate)


@dataclass(frozen=True, kw_only=True)
class SteeringScenario(Scenario):
    """Closed-loop heading control of the nonlinear fish over a channel (Sec. 4.2.3-4.2.4).

    Parameters
    ----------
    controllers
        Controller entries (>= 1).
    channels
        Channel entries (>= 1); every controller runs over every channel.
    schedule
        Sub-tasks (>= 1), run one after another after the straight swim.
    frequency
        Flapping frequency, Hz (Sec. 4.2.3: 2 Hz).
    bias_max
        Servo limit, rad (0.5 rad).
    straight
        Straight swimming before the controller starts, s (Sec. 4.2.3: 3 s).
    sample_time
        Controller sample time, s (the steering model's 0.5 s).
    camera_rate
        Camera rate, Hz (a multiple of ``1 / sample_time``).
    position_noise
        Camera position noise: a :class:`~fishocp.sim.sensors.PositionNoise` (in a file a table,
        ``{ law = "gaussian", bound = 0.02, sigmas = 3 }``, ``{ law = "uniform", bound = 0.02 }``
        or ``{ sigma = 0.01 }``) or a Gaussian standard deviation, m.  Default Sec. 4.2.3's
        "+-0.02 m" read as a 3-sigma bound (sigma = 0.00667 m, :data:`SEED_POSITION_NOISE`).
    heading_lag
        Camera samples spanned by the heading chord (>= 1): 5 = 0.5 s at 10 Hz (default).  The
        seed derives the heading "from a series of positions" without saying how many: 20
        samples (2 s) bring the PETC's trigger counts to the seed's (Fig. 4.4, Table 4.1).
    heading_hold_sigmas, heading_hold
        The hold rule of the measured heading (:mod:`~fishocp.applications.steering.loop`): chords
        shorter than ``heading_hold_sigmas`` noise sigmas (default 2) carry no heading, at every
        sample (``"always"``) or only until the first accepted chord after the straight swim
        (``"start"``).
    plant
        :class:`~fishocp.applications.steering.plant.SteeringPlant` (``plant = { preset =
        "seed_eq_3_29", damping = "linear" }``); default the seed's simulator Eq. 3.29.
    params
        Shorthand for ``plant = { preset = ... }`` (a preset name), kept for older files; give
        one of ``params`` and ``plant``.
    runs
        Monte Carlo runs per entry (>= 1).
    seed
        Base seed.
    steady_after
        Start of the steady-state window within each sub-task, s (>= 0).
    settle_band
        Settling band, rad (> 0).
    allow_saturation
        Whether commands beyond ``bias_max`` (which the servo saturates) are part of the
        design.  ``False``: an entry whose every run commands beyond the servo bound has
        failed (exit 1).  ``True``: such runs are counted and reported
        (``completed_with_violations``) without failing -- for studies of controllers that
        saturate by design, as the seed's Fig. 4.4.
    """

    kind: ClassVar[str] = "steering_scenario"

    controllers: tuple[ControllerSpec, ...]
    channels: tuple[ChannelSpec, ...] = (ChannelSpec(name="CCR 2 Hz", rate=2.0),)
    schedule: tuple[SubTask, ...] = (SubTask(psi_d=math.pi / 4, duration=22.0),)
    frequency: float = 2.0
    bias_max: float = 0.5
    straight: float = 3.0
    sample_time: float = 0.5
    camera_rate: float = 10.0
    position_noise: float | PositionNoise = SEED_POSITION_NOISE
    heading_lag: int = 5
    heading_hold_sigmas: float = 2.0
    heading_hold: HeadingHold = HeadingHold.ALWAYS
    plant: SteeringPlant = SteeringPlant()
    params: PlantParams | None = None
    runs: int = 1
    seed: int = 0
    steady_after: float = 10.0
    settle_band: float = 0.15
    allow_saturation: bool = False

    def __post_init__(self) -> None:
        for name, cls in (("controllers", ControllerSpec), ("channels", ChannelSpec), ("schedule", SubTask)):
            items = getattr(self, name)
            if isinstance(items, cls):
                items = (items,)
            items = tuple(items)
            if not items:
                raise ProblemError(f"`{name}` must hold at least one entry (got none)")
            if not all(isinstance(i, cls) for i in items):
                raise ProblemError(f"`{name}` entries must be {cls.__name__} (got {items!r})")
            object.__setattr__(self, name, items)
        for name in ("frequency", "bias_max", "sample_time", "camera_rate", "settle_band"):
            _positive(name, getattr(self, name))
        for c in self.controllers:
            if c.model is not None and abs(c.model.dt - self.sample_time) > 1e-12 * self.sample_time:
                raise ProblemError(f"`controllers.model` of {c.name!r} is sampled every {c.model.dt:g} s; the "
                                   f"controllers run every `sample_time` = {self.sample_time:g} s")
        for name in ("straight", "steady_after", "heading_hold_sigmas"):
            require_nonnegative(name, getattr(self, name))
        noise = self.position_noise
        if isinstance(noise, dict):
            noise = from_mapping(PositionNoise, noise, "`position_noise`")
        object.__setattr__(self, "position_noise", noise if isinstance(noise, PositionNoise) else as_noise(noise))
        try:
            object.__setattr__(self, "heading_hold", HeadingHold(self.heading_hold))
        except ValueError as exc:
            raise ProblemError(f"`heading_hold` must be one of {[h.value for h in HeadingHold]} "
                               f"(got {self.heading_hold!r})") from exc
        if not isinstance(self.plant, SteeringPlant):
            raise ProblemError(f"`plant` must be a table with `preset` and overrides (got {self.plant!r})")
        if self.params is not None:
            try:
                object.__setattr__(self, "params", PlantParams(self.params))
            except ValueError as exc:
                raise ProblemError(f"`params` must be one of {[p.value for p in PlantParams]} "
                                   f"(got {self.params!r})") from exc
            if self.plant != SteeringPlant() and self.plant.preset is not self.params:
                raise ProblemError(f"give the plant either as `params` = {self.params.value!r} or as `plant` = "
                                   f"{{ preset = {self.plant.preset.value!r}, ... }}, not both")
        per = self.sample_time * self.camera_rate
        total_time = self.straight + sum(t.duration for t in self.schedule)
        camera_samples = total_time * self.camera_rate
        require_size("`straight` + `schedule.duration` at `camera_rate`", camera_samples, MAX_SAMPLES, "camera samples per run")
        require_size("`runs` x entries x camera samples", camera_samples * self.runs * len(self.controllers)
                     * len(self.channels), MAX_STEPS, "camera samples")
        if abs(per - round(per)) > 1e-9 or round(per) < 1:
            raise ProblemError(f"`camera_rate` * `sample_time` must be a whole number >= 1 (got {per:g})")
        for name in ("heading_lag", "runs"):
            v = getattr(self, name)
            require_int(name, v, minimum=1)
        require_int('seed', self.seed, minimum=0)
        require_bool("allow_saturation", self.allow_saturation)
        for c in self.channels:
            if c.delay > 0:
                c.channel().session(np.random.default_rng(0), self.sample_time)  # delay multiple of the sample time
        for s in (self.straight, *(t.duration for t in self.schedule)):
            if abs(s / self.sample_time - round(s / self.sample_time)) > 1e-9:
                raise ProblemError(f"`straight` and `schedule.duration` must be multiples of `sample_time` = "
                                   f"{self.sample_time:g} s (got {s:g})")
        for t in self.schedule:  # a sub-task shorter than one sample would have no samples at all
            if round(t.duration / self.sample_time) < 1:
                raise ProblemError(f"`schedule.duration` must be at least one `sample_time` = {self.sample_time:g} s "
                                   f"(got {t.duration:g})")

    def windows(self) -> list[SubTaskWindow]:
        """The sub-tasks in absolute time."""
        out, t = [], self.straight
        for s in self.schedule:
            out.append(SubTaskWindow(t, t + s.duration, s.psi_d, s.rate))
            t += s.duration
        return out

    @property
    def fish_plant(self) -> SteeringPlant:
        """The plant the runs simulate (``plant``, or ``params`` as its preset)."""
        if self.params is not None and self.plant == SteeringPlant():
            return SteeringPlant(preset=self.params)
        return self.plant

    def settings(self) -> LoopSettings:
        """Plant and sensing of the runs."""
        return LoopSettings(model=Fish2D(self.fish_plant.params()), frequency=self.frequency, bias_max=self.bias_max,
                            sample_time=self.sample_time, camera_rate=self.camera_rate,
                            position_noise=self.position_noise, heading_lag=self.heading_lag,
                            heading_hold_sigmas=self.heading_hold_sigmas, heading_hold=self.heading_hold)

    def run(self, controller: int = 0, channel: int = 0, run: int = 0, settings: LoopSettings | None = None,
            on_step: Callable[[Any, int], None] | None = None) -> RunTrace:
        """One run of entry (``controller``, ``channel``) with seed ``[seed, channel, run]``."""
        settings = settings or self.settings()
        ctl = self.controllers[controller].factory()()
        rng = np.random.default_rng([self.seed, channel, run])
        return run_loop(ctl, settings, self.windows(), self.channels[channel], rng, on_step=on_step)

    def simulate(self, *, runs: int | None = None, progress: Callable[[int, int], None] | None = None,
                 engine: str = "batch") -> SimulationSolution:
        """Monte Carlo over seeds for every (controller, channel) entry.

        Parameters
        ----------
        runs
            Overrides :attr:`runs` (>= 1).
        progress
            ``progress(done, total)`` after each run (``"loop"``) or batch of runs (``"batch"``).
        engine
            ``"batch"`` (default): all runs of an entry at once as arrays
            (:mod:`~fishocp.applications.steering.batch_loop`); ``"loop"``: one
            :func:`~fishocp.applications.steering.loop.run_loop` per run, the reference.  Both give
            the same numbers, bit for bit.

        Returns
        -------
        SimulationSolution
            ``results``: one entry per (controller, channel) with ``controller``, ``channel``,
            ``runs``, ``triggers`` (mean), ``triggers_subtasks``, ``transmissions``,
            ``mse_total``, ``mse_subtasks``, ``settling_time``, ``overshoot``,
            ``max_abs_bias``, ``bias_violations`` (mean per run), ``solver_failures``.
        """
        runs = self.runs if runs is None else runs
        require_int('runs', runs, minimum=1)
        if engine not in ("batch", "loop"):
            raise ProblemError(f"`engine` must be 'batch' or 'loop' (got {engine!r})")
        total_time = self.straight + sum(t.duration for t in self.schedule)
        require_size("`runs` x entries x camera samples", total_time * self.camera_rate * runs * len(self.controllers)
                     * len(self.channels), MAX_STEPS, "camera samples")
        t0 = time.perf_counter()
        settings = self.settings()
        windows = self.windows()
        total, done = len(self.controllers) * len(self.channels) * runs, 0
        results, traces, outcomes = [], {}, []
        for ci, cspec in enumerate(self.controllers):
            make = cspec.factory()
            for hi, chan in enumerate(self.channels):
                ms, failures, nonfinite, violating = [], 0, 0, 0
                if engine == "batch":
                    ms, failures, traces[(cspec.name, chan.name)] = _batched_runs(self, ci, hi, runs, make, settings,
                                                                                 windows, done, total, progress)
                    # a non-finite heading or command makes the run's metrics non-finite too
                    nonfinite = sum(not all_finite(m.mse_total, m.mse, m.max_abs_bias) for m in ms)
                    violating = sum(m.bias_violations > 0 for m in ms)
                    done += runs
                for r in range(runs if engine == "loop" else 0):
                    tr = run_loop(make(), settings, windows, chan, np.random.default_rng([self.seed, hi, r]))
                    m = run_metrics(tr, len(windows), self.sample_time, self.bias_max, self.steady_after,
                                    self.settle_band)
                    ms.append(m)
                    failures += int(tr.extras.get("solver_failures", 0))
                    nonfinite += not (all_finite(m.mse_total, m.mse, m.max_abs_bias) and all_finite(tr.psi, tr.u_cmd))
                    violating += m.bias_violations > 0
                    if r == 0:
                        traces[(cspec.name, chan.name)] = tr
                    done += 1
                    if progress is not None:
                        progress(done, total)
                results.append({
                    "controller": cspec.name, "channel": chan.name, "runs": runs,
                    "triggers": float(np.mean([sum(m.triggers) for m in ms])),
                    "triggers_subtasks": np.mean([m.triggers for m in ms], axis=0).tolist(),
                    "triggers_std": float(np.std([sum(m.triggers) for m in ms])),
                    "transmissions": float(np.mean([m.transmissions for m in ms])),
                    "mse_total": float(np.mean([m.mse_total for m in ms])),
                    "mse_subtasks": np.mean([m.mse for m in ms], axis=0).tolist(),
                    "mse_total_std": float(np.std([m.mse_total for m in ms])),
                    "mse_subtasks_std": np.std([m.mse for m in ms], axis=0).tolist(),
                    "settling_time": _nanmean([m.settling for m in ms]),
                    "overshoot": np.mean([m.overshoot for m in ms], axis=0).tolist(),
                    "max_abs_bias": float(max(m.max_abs_bias for m in ms)),
                    "bias_violations": float(np.mean([m.bias_violations for m in ms])),
                    "solver_failures": failures,
                })
                outcome = EntryOutcome(runs=runs, nonfinite=nonfinite, failed_steps=failures,
                                       violations={"servo bound": violating},
                                       tolerated=frozenset({"servo bound"} if self.allow_saturation else ()))
                outcomes.append(outcome)
                results[-1].update(outcome.to_row())
        from .plot import plot_traces

        problems = summary_message(outcomes, [f"{r['controller']} / {r['channel']}" for r in results])
        if len(self.schedule) > 1:  # Table 4.1's layout: triggers and MSE per sub-task, then the totals
            columns = ("controller", "channel", "runs", "triggers_subtasks", "triggers", "mse_subtasks", "mse_total",
                       "transmissions", "max_abs_bias", "bias_violations", "outcome", "violations")
        else:
            columns = ("controller", "channel", "runs", "triggers", "mse_total", "settling_time", "overshoot",
                       "transmissions", "max_abs_bias", "bias_violations", "outcome", "violations")
        return SimulationSolution(
            problem=self, status=overall_status(outcomes), solver="fish2d-rk2",
            message=f"{len(results)} entries x {runs} runs" + (f"; {problems}" if problems else ""),
            stats=SolveStats(wall_time=time.perf_counter() - t0), results=tuple(results), runs=runs,
            result_units=RESULT_UNITS, columns=columns,
            traces={"runs": traces, "windows": windows, "sigma": {c.name: c.sigma for c in self.controllers},
                    "bias_max": self.bias_max}, plotter=plot_traces)


def _batched_runs(problem: SteeringScenario, ci: int, hi: int, runs: int, make: Callable[[], Any],
                  settings: LoopSettings, windows: list[SubTaskWindow], done: int, total: int,
                  progress: Callable[[int, int], None] | None) -> tuple[list[Any], int, RunTrace]:
    """Runs ``0..runs-1`` of entry (``ci``, ``hi``) batched: per-run metrics, solver failures, run 0's trace."""
    from .batch_metrics import metrics_of_run
    from .batch_runs import simulate_entry

    count = [done]

    def step(n: int) -> None:
        count[0] += n
        if progress is not None:
            progress(count[0], total)

    out = simulate_entry(problem, ci, hi, range(runs), make=make, settings=settings, windows=windows, keep_first=True,
                         progress=step)
    ms = [metrics_of_run(out.metrics, r) for r in range(runs)]
    return ms, int(np.sum(out.metrics["solver_failures"])), out.first


def _nanmean(rows: list[tuple[float, ...]]) -> list[float | None]:
    arr = np.array(rows, dtype=float)
    out = []
    for col in arr.T:
        ok = col[np.isfinite(col)]
        out.append(float(ok.mean()) if ok.size else None)
    return out
