"""Heading control under unreliable communication: Fig. 4.4, 4.5, 4.6 and Table 4.1 (Sec. 4.2.3-4.2.4)
===================================================================================================

Loads the steering problem files and simulates them on the nonlinear fish
(:class:`~fishocp.applications.steering.scenario.SteeringScenario`):

* ``problems/steering_petc_step.toml``: PETC (Eq. 4.14-4.20, sigma = 0.2) steps the
  heading to pi/4 over CCR 2 Hz (Fig. 4.4: heading, bias with the received packets,
  the event ``||z_2 - x_bar||`` against ``sigma ||x_bar||`` of Eq. 4.19);
* ``problems/steering_sigma_sweep.toml``: sigma = 0.1 ... 0.5 (Fig. 4.5: fewer triggers
  for larger sigma), 5 Monte Carlo runs per sigma;
* ``problems/steering_rcr_0p5hz.toml``: OSFC (Eq. 4.21) vs PETC at a reduced rate of
  0.5 Hz (Fig. 4.6);
* ``problems/steering_table_4_1.toml``: two sub-tasks (pi/4 at 2 Hz, then pi/2 at 0.3 Hz)
  for PETC, OSFC, PID and the event-triggered MPC (Table 4.1 as bar charts of the
  steady-state MSE and the trigger count, 5 runs; the median is plotted with the
  min-max range, since a run that loses the heading dominates a mean).

Writes ``examples/out/06_fig_4_4_petc_step.png``, ``06_fig_4_5_sigma_sweep.png``,
``06_fig_4_6_osfc_vs_petc.png`` and ``06_table_4_1.png``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from fishocp.applications.steering.loop import run_loop
from fishocp.applications.steering.metrics import RunMetrics, run_metrics
from fishocp.applications.steering.scenario import SteeringScenario
from fishocp.io.problem_files import load

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
OUT = Path(__file__).resolve().parent / "out"


def _scenario(name: str) -> SteeringScenario:
    """Load ``problems/<name>.toml`` as a :class:`SteeringScenario`."""
    problem = load(PROBLEMS / f"{name}.toml")
    if not isinstance(problem, SteeringScenario):
        raise TypeError(f"{name}.toml is not a steering scenario")
    return problem


def _metrics(problem: SteeringScenario, runs: int) -> dict[str, list[RunMetrics]]:
    """Per-run metrics of every controller over the first channel (common random numbers)."""
    settings, windows = problem.settings(), problem.windows()
    out: dict[str, list[RunMetrics]] = {}
    for spec in problem.controllers:
        make = spec.factory()
        out[spec.name] = [
            run_metrics(run_loop(make(), settings, windows, problem.channels[0],
                                 np.random.default_rng([problem.seed, 0, r])),
                        len(windows), problem.sample_time, problem.bias_max, problem.steady_after,
                        problem.settle_band)
            for r in range(runs)]
    return out


def fig_4_4() -> Path:
    """Fig. 4.4: PETC step (sigma 0.2, CCR 2 Hz): heading, bias with triggers, event of Eq. 4.19."""
    solution = _scenario("steering_petc_step").simulate()
    ax = solution.plot()
    r = solution.results[0]
    ax[0].set_title(f"Fig. 4.4: PETC σ=0.2, CCR 2 Hz — {r['triggers']:.0f} triggers, "
                    f"steady MSE {r['mse_total']:.4f} rad²")
    path = OUT / "06_fig_4_4_petc_step.png"
    ax[0].figure.savefig(path, dpi=120)
    plt.close(ax[0].figure)
    return path


def fig_4_5(runs: int = 5) -> Path:
    """Fig. 4.5: heading for each sigma (run 0) and triggers vs sigma (mean and range over runs)."""
    problem = _scenario("steering_sigma_sweep")
    solution = problem.simulate(runs=runs)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    for i, ((ctl, _), tr) in enumerate(solution.traces["runs"].items()):
        a.plot(tr.t, tr.psi, color=f"C{i}", label=ctl)
    first = next(iter(solution.traces["runs"].values()))
    a.step(first.t, np.where(first.subtask >= 0, first.psi_d, np.nan), "k--", where="post", label="ψd")
    a.set(xlabel="t (s)", ylabel="ψ (rad)", title="Fig. 4.5: PETC step for several σ")
    a.legend(fontsize=8)
    metrics = _metrics(problem, runs)
    sigmas = np.array([c.sigma for c in problem.controllers])
    trig = np.array([[sum(m.triggers) for m in metrics[c.name]] for c in problem.controllers], float)
    b.errorbar(sigmas, trig.mean(1), yerr=[trig.mean(1) - trig.min(1), trig.max(1) - trig.mean(1)], fmt="o-",
               capsize=4)
    b.axhline(round(problem.schedule[0].duration / problem.sample_time), color="grey", ls=":",
              label="one packet per sample")
    b.set(xlabel="σ (Eq. 4.19)", ylabel="triggers in 22 s", title=f"triggers vs σ ({runs} runs)")
    b.legend(fontsize=8)
    fig.tight_layout()
    path = OUT / "06_fig_4_5_sigma_sweep.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def fig_4_6() -> Path:
    """Fig. 4.6: OSFC (zero-order hold, Eq. 4.21) vs PETC at RCR 0.5 Hz."""
    solution = _scenario("steering_rcr_0p5hz").simulate()
    ax = solution.plot()
    text = ", ".join(f"{r['controller']}: MSE {r['mse_total']:.3f}" for r in solution.results)
    ax[0].set_title(f"Fig. 4.6: OSFC vs PETC at 0.5 Hz — {text}")
    path = OUT / "06_fig_4_6_osfc_vs_petc.png"
    ax[0].figure.savefig(path, dpi=120)
    plt.close(ax[0].figure)
    return path


def table_4_1() -> tuple[Path, dict[str, Any]]:
    """Table 4.1 as bars: steady-state MSE (log scale) and triggers per controller and sub-task."""
    problem = _scenario("steering_table_4_1")
    metrics = _metrics(problem, problem.runs)
    names = list(metrics)
    mse = np.array([[m.mse_total for m in metrics[n]] for n in names])
    sub = np.array([[m.triggers for m in metrics[n]] for n in names], float)   # (controllers, runs, subtasks)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(names))
    med = np.median(mse, axis=1)
    a.bar(x, med, color=[f"C{i}" for i in x])
    a.errorbar(x, med, yerr=[med - mse.min(1), mse.max(1) - med], fmt="none", ecolor="k", capsize=4)
    a.set_yscale("log")
    a.set_xticks(x, names)
    a.set(ylabel="steady-state MSE (rad²)", title=f"Table 4.1: MSE, median and range of {problem.runs} runs")
    width = 0.38
    rates = [s.rate for s in problem.schedule]
    for j in range(sub.shape[2]):
        b.bar(x + (j - 0.5) * width, sub[:, :, j].mean(1), width, label=f"sub-task {j + 1} ({rates[j]:g} Hz)")
    b.set_xticks(x, names)
    b.set(ylabel="triggers (mean)", title="Table 4.1: triggers per sub-task")
    b.legend(fontsize=8)
    fig.tight_layout()
    path = OUT / "06_table_4_1.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    summary = {n: {"mse_median": float(np.median(mse[i])), "triggers": sub[i].mean(0).tolist()}
               for i, n in enumerate(names)}
    return path, summary


def main() -> None:
    """Write the four figures and print the Table 4.1 summary."""
    OUT.mkdir(exist_ok=True)
    for path in (fig_4_4(), fig_4_5(), fig_4_6()):
        print(f"wrote {path}")
    path, summary = table_4_1()
    print(f"wrote {path}")
    for name, row in summary.items():
        print(f"  {name:12s} median MSE {row['mse_median']:.4f} rad²  triggers/sub-task {row['triggers']}")


if __name__ == "__main__":
    main()
