"""Sweeps: keys and values, rows equal to the scenario's own runs, Parquet resume (also after SIGKILL), Dask processes, CLI."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import pytest
from hypothesis import given
from hypothesis import settings as hsettings
from hypothesis import strategies as st

import fishocp
from fishocp import ConfigError, ProblemError
from fishocp.applications.steering.scenario import ControllerSpec, SteeringScenario, SubTask
from fishocp.core.problem import Problem
from fishocp.core.registry import kinds, register_backend
from fishocp.core.solution import Solution, SolveStats
from fishocp.core.status import Status
from fishocp.sim.channels import ChannelSpec
from fishocp.sweep.runner import DEFAULT_CHUNK, MAX_DEFAULT_CHUNK, TARGET_TASKS, default_chunk, plan
from fishocp.sweep.spec import SweepSpec, apply_overrides, derived_seed, parse_set

ROOT = Path(__file__).resolve().parents[1]
SMALL = SteeringScenario(controllers=(ControllerSpec(kind="petc"),), channels=(ChannelSpec("CCR 2 Hz", rate=2.0),),
                         straight=2.0, schedule=(SubTask(math.pi / 4, 6.0),), steady_after=2.0,
                         allow_saturation=True)   # the PETC step saturates the servo, as in Fig. 4.4
OVER = {"controllers.0.sigma": [0.1, 0.4], "channels.0.loss": [0.0, 0.2]}
TIMING = ("wall_time",)


def _rows(frame):
    return frame.drop(columns=list(TIMING))


# --------------------------------------------------------------------------------------------
# keys and values


def test_product_and_zip():
    assert len(SweepSpec({"a": [1, 2, 3], "b": [4, 5]}).combinations()) == 6
    assert SweepSpec({"a": [1, 2], "b": [4, 5]}, mode="zip").combinations() == [{"a": 1, "b": 4}, {"a": 2, "b": 5}]
    with pytest.raises(ConfigError, match="one length"):
        SweepSpec({"a": [1, 2], "b": [4]}, mode="zip")
    with pytest.raises(ConfigError, match="`a`.*empty"):
        SweepSpec({"a": []})


def test_seeds_common_and_independent():
    common = SweepSpec({"a": [1, 2]}).points(7)
    assert [p.seed for p in common] == [7, 7]
    independent = SweepSpec({"a": [1, 2]}, seeds="independent").points(7)
    assert [p.seed for p in independent] == [derived_seed(7, 0), derived_seed(7, 1)]
    assert independent[0].seed != independent[1].seed and derived_seed(7, 1) == derived_seed(7, 1)


def test_dotted_paths_convert_and_validate():
    q = apply_overrides(SMALL, {"controllers.0.sigma": 1, "channels.0.burst.loss_bad": 0.5, "schedule.0.duration": 4})
    assert q.controllers[0].sigma == 1.0 and isinstance(q.controllers[0].sigma, float)
    assert q.controllers[0].name == "PETC σ=1"                    # the derived label follows the value
    assert q.channels[0].burst.loss_bad == 0.5 and q.schedule[0].duration == 4.0
    with pytest.raises(ConfigError, match="`controllers.0.sigmaa`.*no field 'sigmaa'"):
        apply_overrides(SMALL, {"controllers.0.sigmaa": 0.1})
    with pytest.raises(ConfigError, match="`controllers.5.sigma`"):
        apply_overrides(SMALL, {"controllers.5.sigma": 0.1})
    with pytest.raises(ProblemError, match=r"`controllers.0.sigma` = -1.*>= 0"):
        apply_overrides(SMALL, {"controllers.0.sigma": -1})
    with pytest.raises(ConfigError, match="`channels.0.loss` = 'x'"):
        apply_overrides(SMALL, {"channels.0.loss": "x"})


def test_parse_set():
    assert parse_set("controllers.0.sigma=0.1, 0.2,3") == ("controllers.0.sigma", [0.1, 0.2, 3])
    assert parse_set("params=seed,seed_calibrated") == ("params", ["seed", "seed_calibrated"])
    for bad in ("sigma", "=1,2", "a=", "a=1,,2"):
        with pytest.raises(ConfigError):
            parse_set(bad)


def test_bad_input_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(ProblemError, match="`frequency` = 0"):
        fishocp.sweep(SMALL, over={"frequency": [2.0, 0]}, out=tmp_path / "o")
    with pytest.raises(ConfigError, match="Monte Carlo runs apply to scenarios"):
        fishocp.sweep(fishocp.load(ROOT / "problems" / "min_time_jerk_seed_bbfbb.toml"), over={"target": [6.0]},
                      runs=3, out=tmp_path / "o")
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------------------------
# steering rows = the scenario's own runs


def test_steering_rows_equal_simulate(tmp_path):
    frame = fishocp.sweep(SMALL, over=OVER, runs=4, chunk=3, workers=1, out=tmp_path / "o")
    assert len(frame) == 4 * 4 and frame.groupby(["point", "run"]).size().max() == 1
    assert set(frame["status"]) <= {"completed", "completed_with_violations"} and (frame["seed"] == SMALL.seed).all()
    # a row is one run: its status is that run's simulation outcome (a tolerated saturation is a violation)
    assert ((frame["status"] == "completed_with_violations") == (frame["bias_violations"] > 0)).all()
    for (sigma, loss), rows in frame.groupby(["controllers.0.sigma", "channels.0.loss"]):
        point = apply_overrides(SMALL, {"controllers.0.sigma": sigma, "channels.0.loss": loss})
        result = point.simulate(runs=4, engine="loop").results[0]
        violated = int((rows["status"] == "completed_with_violations").sum())
        assert result["outcome"] == ("completed_with_violations" if violated else "completed")
        assert (f"servo bound violated in {violated}/4 runs" in result["violations"]) == bool(violated)
        assert rows["mse_total"].to_numpy().mean() == result["mse_total"]        # the same runs, bit for bit
        assert rows["triggers"].mean() == result["triggers"]
        assert rows["controller"].iloc[0] == f"PETC σ={sigma:g}"


def test_resume_skips_finished_and_redoes_partial(tmp_path):
    out = tmp_path / "o"
    first = fishocp.sweep(SMALL, over=OVER, runs=4, chunk=2, workers=1, out=out)
    parts = sorted((out / "rows").glob("part-*.parquet"))
    assert len(parts) == 8
    parts[3].unlink()                                                   # a task that never finished
    (out / "rows" / (parts[5].name + ".tmp-deadbeef")).write_bytes(b"half a file")   # one killed mid-write
    calls = []
    again = fishocp.sweep(SMALL, over=OVER, runs=4, chunk=2, workers=1, out=out, progress=lambda d, t: calls.append(d))
    assert calls[0] == 4 * 4 - 2 and calls[-1] == 16                     # resumed: 7 of 8 tasks were done
    assert not list((out / "rows").glob("*.tmp-*"))
    assert _rows(again).equals(_rows(first))
    with pytest.raises(ConfigError, match="another sweep"):
        fishocp.sweep(SMALL, over={"controllers.0.sigma": [0.3]}, out=out)


def test_resuming_with_another_chunk_names_the_one_to_give(tmp_path):
    fishocp.sweep(SMALL, over={"controllers.0.sigma": [0.1]}, runs=2, chunk=1, workers=1, out=tmp_path / "o")
    with pytest.raises(ConfigError, match="tasks of 1 runs: give chunk = 1"):
        fishocp.sweep(SMALL, over={"controllers.0.sigma": [0.1]}, runs=2, chunk=2, workers=1, out=tmp_path / "o")


@pytest.mark.parametrize(("points", "runs", "chunk"), [(20, 500, 1000), (4, 2000, 1000), (1, 64_000, 2000),
                                                       (1, 100_000, 3000), (20, 10_000, 5000), (1, 10**7, 5000)])
def test_default_chunk(points, runs, chunk):
    assert default_chunk(points, runs) == chunk


@hsettings(max_examples=200, deadline=None)
@given(points=st.integers(1, 10_000), runs=st.integers(1, 10**6))
def test_default_chunk_keeps_tasks_between_the_bounds_and_enough_of_them(points, runs):
    chunk = default_chunk(points, runs)
    assert DEFAULT_CHUNK <= chunk <= MAX_DEFAULT_CHUNK and chunk % 500 == 0
    tasks = points * -(-runs // chunk)
    assert tasks >= min(TARGET_TASKS, points * -(-runs // DEFAULT_CHUNK))   # as many as tasks of 1000, up to 32


def test_plan_without_chunk_uses_the_default_and_records_it():
    sweep_plan = plan(SMALL, SweepSpec({"controllers.0.sigma": [0.1]}, runs=64_000))
    assert [t.last_run - t.first_run for t in sweep_plan.tasks] == [2000] * 32
    assert sweep_plan.manifest["chunk"] == 2000 and sweep_plan.total_units == 64_000
    assert len(plan(SMALL, SweepSpec({"controllers.0.sigma": [0.1]}, runs=64_000), chunk=1000).tasks) == 64


def test_lazy_dataset(tmp_path):
    fishocp.sweep(SMALL, over={"controllers.0.sigma": [0.1, 0.2]}, runs=2, workers=1, out=tmp_path / "o")
    ds = fishocp.sweep(SMALL, over={"controllers.0.sigma": [0.1, 0.2]}, runs=2, workers=1, out=tmp_path / "o", lazy=True)
    assert ds.count_rows() == 4 and "mse_total" in ds.schema.names


# --------------------------------------------------------------------------------------------
# solved problems: groups, warm starts, failing points are rows


@dataclass(frozen=True, kw_only=True)
class _Toy(Problem):
    """A problem whose solve fails (a status) for x < 0 and raises for x > 10."""

    kind: ClassVar[str] = "sweep_test_toy"
    x: float = 1.0


@dataclass(frozen=True)
class _ToyOptions:
    warm_start: Solution | None = None


@register_backend("toy", supports=kinds("sweep_test_toy"), options=_ToyOptions)
def _solve_toy(problem: _Toy, options: _ToyOptions) -> Solution:
    if problem.x > 10:
        raise RuntimeError("the toy breaks above 10")
    status = Status.INFEASIBLE if problem.x < 0 else Status.OPTIMAL
    warm = -1.0 if options.warm_start is None else options.warm_start.problem.x
    return Solution(problem=problem, status=status, solver="toy", message=f"warm {warm}",
                        stats=SolveStats(wall_time=0.0, iterations=1))


def test_failing_points_are_rows_and_groups_warm_start(tmp_path):
    frame = fishocp.sweep(_Toy(), over={"x": [1.0, 2.0, -1.0, 3.0, 11.0, 4.0]}, group=3, workers=1, out=tmp_path / "o")
    assert list(frame["status"]) == ["optimal", "optimal", "infeasible", "optimal", "error", "optimal"]
    assert "the toy breaks above 10" in frame["message"].iloc[4]
    # group 1: x = 1 cold, 2 from 1, -1 from 2 (fails, retried cold); group 2: 3 cold, 11 raises, 4 from 3
    assert list(frame["message"].iloc[[0, 1, 2, 3, 5]]) == ["warm -1.0", "warm 1.0", "warm -1.0", "warm -1.0", "warm 3.0"]
    assert list(frame["warm_start"].iloc[[0, 1, 3, 5]]) == ["cold", "neighbour", "cold", "neighbour"]
    assert frame["warm_start"].iloc[2] == "cold_retry"                 # a failed warm start is retried cold
    cold = fishocp.sweep(_Toy(), over={"x": [1.0, 2.0]}, warm_start=False, workers=1)
    assert list(cold["warm_start"]) == ["cold", "cold"]


def test_min_time_jerk_grid(tmp_path):
    problem = fishocp.load(ROOT / "problems" / "min_time_jerk_seed_bbfbb.toml")
    frame = fishocp.sweep(problem, over={"start": [5.0, 5.5], "target": [6.0, 7.0]}, solver="analytic", workers=1)
    assert len(frame) == 4 and set(frame["status"]) == {"optimal"}
    direct = problem.replace(start=5.5, target=7.0).solve("analytic")
    assert frame["final_time"].iloc[3] == direct.final_time


# --------------------------------------------------------------------------------------------
# Dask: separate worker processes


@pytest.mark.slow
def test_local_cluster_of_processes_gives_the_same_rows(tmp_path):
    from dask.distributed import Client, LocalCluster

    reference = fishocp.sweep(SMALL, over=OVER, runs=3, chunk=2, workers=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        pids = set(client.run(os.getpid).values())
        frame = fishocp.sweep(SMALL, over=OVER, runs=3, chunk=2, client=client, out=tmp_path / "o")
    assert len(pids) == 2 and os.getpid() not in pids
    assert _rows(frame).equals(_rows(reference))


def test_the_same_job_twice_in_a_row_on_one_client():
    """Two runs of one job back to back: the first run's release of its scattered job must not cancel the second."""
    import importlib

    from dask.distributed import Client

    execute = importlib.import_module("fishocp.sweep.execute")
    from fishocp.sweep.runner import plan

    sweep_plan = plan(SMALL, SweepSpec({"controllers.0.sigma": [0.1, 0.2]}, runs=1))
    failed, done = [], []
    with execute.local_cluster(1) as cluster, Client(cluster) as client:
        workers = client.run(lambda dask_worker: sorted(dask_worker.periodic_callbacks))
        for _ in range(6):
            execute.run_all(client, sweep_plan.job, sweep_plan.tasks, lambda t, table: done.append(t.key),
                            lambda t, exc: failed.append(repr(exc)))
    assert not failed and len(done) == 12
    assert all("profile" not in names for names in workers.values())        # execute.QUIET reached the worker


# --------------------------------------------------------------------------------------------
# command line


def _sweep_file(tmp_path: Path, runs: int = 6, allow_saturation: bool = True) -> Path:
    f = tmp_path / "sweep.toml"
    f.write_text(f'''kind = "steering_scenario"
title = "small"
straight = 2.0
steady_after = 2.0
allow_saturation = {str(allow_saturation).lower()}
[[controllers]]
kind = "petc"
[[channels]]
name = "CCR 2 Hz"
rate = 2.0
[[schedule]]
psi_d = 0.7853981633974483
duration = 6.0
[sweep]
runs = {runs}
chunk = 2
[sweep.over]
"controllers.0.sigma" = [0.1, 0.2, 0.4]
"channels.0.loss" = [0.0, 0.2]
''')
    return f


def test_cli_json_plot_and_bad_input(tmp_path):
    from typer.testing import CliRunner

    from fishocp.cli import app

    f = _sweep_file(tmp_path, runs=2)
    runner = CliRunner()
    res = runner.invoke(app, ["sweep", str(f), "--out", str(tmp_path / "o"), "--workers", "1", "--json",
                              "--plot", str(tmp_path / "p.png")])
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout)                                     # exactly one JSON object
    assert report["rows"] == 12 and report["points"] == 6
    assert sum(report["status"].values()) == 12 and set(report["status"]) <= {"completed", "completed_with_violations"}
    assert sum(r["failed"] for r in report["summary"]) == 0                 # completed rows are good rows
    assert report["metric"] == "mse_total" and len(report["summary"]) == 6
    assert {"mean", "std", "q05", "q50", "q95"} <= set(report["summary"][0])
    assert (tmp_path / "p.png").stat().st_size > 1000
    for args, needle in ((["--set", "controllers.0.sigmaa=0.1"], "sigmaa"),
                         (["--set", "controllers.0.sigma=0.1,-2"], "= -2"),
                         (["--set", "channels.0.loss="], "channels.0.loss"),
                         (["--set", "controllers.0.sigma=0.1", "--zip", "--runs", "0"], "runs"),
                         (["--scheduler", "tcp://127.0.0.1:9"], "scheduler")):
        res = runner.invoke(app, ["sweep", str(f), "--out", str(tmp_path / "bad"), "--json", *args])
        assert res.exit_code == 2, (args, res.output)
        assert needle in json.loads(res.stdout)["error"]["message"]
    assert not (tmp_path / "bad").exists()


def test_cli_rows_that_failed_by_the_scenario_rule_exit_1(tmp_path):
    """Without ``allow_saturation`` a run that drives the servo past its bound fails: exit 1, left out of the summary."""
    from typer.testing import CliRunner

    from fishocp.cli import app

    f = _sweep_file(tmp_path, runs=2, allow_saturation=False)
    res = CliRunner().invoke(app, ["sweep", str(f), "--out", str(tmp_path / "o"), "--workers", "1", "--json",
                                   "--set", "controllers.0.sigma=0.2", "--set", "channels.0.loss=0.0"])
    report = json.loads(res.stdout)
    assert res.exit_code == 1 and report["status"] == {"failed": 2}, res.output
    assert report["summary"][0]["failed"] == 2 and report["summary"][0]["count"] == 0


@pytest.mark.cli
def test_sigkill_and_resume_gives_the_rows_of_an_uninterrupted_sweep(tmp_path):
    f = _sweep_file(tmp_path, runs=12)
    cmd = [sys.executable, "-m", "fishocp", "sweep", str(f), "--workers", "1", "--json"]
    out = tmp_path / "killed"
    proc = subprocess.Popen([*cmd, "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "rows").glob("part-*.parquet"))) < 3:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    done_at_kill = len(list((out / "rows").glob("part-*.parquet")))
    assert 3 <= done_at_kill < 36, done_at_kill                       # killed mid-sweep
    resumed = subprocess.run([*cmd, "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["tasks_skipped"] >= done_at_kill
    b = fishocp.sweep(f, workers=1, out=tmp_path / "whole")           # the same sweep, never interrupted
    a = fishocp.read_sweep(out)
    assert len(a) == 3 * 2 * 12 and not a.duplicated(["point", "entry", "run"]).any()
    assert _rows(a).equals(_rows(b))


@pytest.mark.cli
def test_import_fishocp_stays_free_of_dask_pyarrow_pandas():
    code = ("import sys, json, fishocp; fishocp.sweep; import fishocp.cli; "
            "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules "
            "if m.split('.')[0] in ('dask', 'distributed', 'pyarrow', 'pandas')})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert json.loads(out.stdout) == []


@pytest.mark.parametrize("path", sorted((ROOT / "problems" / "sweeps").glob("*.toml")), ids=lambda p: p.name)
def test_sweep_files_plan(path):
    """Every sweep file reads, and every point of its grid is a valid problem (nothing is run)."""
    from fishocp.sweep.files import read_sweep_file
    from fishocp.sweep.runner import plan

    f = read_sweep_file(path)
    spec = SweepSpec(f.sweep["over"], mode=f.sweep.get("mode", "product"), runs=f.sweep.get("runs", 1))
    p = plan(f.problem, spec, chunk=f.sweep.get("chunk"))
    assert p.tasks and len(p.points) == len(spec.combinations())


def test_warm_start_only_where_the_option_takes_a_solution():
    """IPOPT's warm_start takes a previous solution; the tomography QP's warm_start is an OSQP flag."""
    from fishocp.sweep.tasks import _takes_warm_start

    bcd = fishocp.load(ROOT / "problems" / "bcd_dive_5m_to_6m.toml")
    tomography = fishocp.load(ROOT / "problems" / "tomography_particles_36cells.toml")
    assert _takes_warm_start(bcd, "ipopt") and _takes_warm_start(_Toy(), None)
    assert not _takes_warm_start(tomography, None)


def test_fields_of_one_point_are_set_together():
    """start = 6 with the file's target 6 would be refused alone; with target = 6.45 the point is valid."""
    from fishocp.sweep.spec import apply_overrides

    base = fishocp.load(ROOT / "problems" / "bcd_dive_5m_to_6m.toml")
    moved = apply_overrides(base, {"start": 6.0, "target": 6.45})
    assert (moved.start, moved.target) == (6.0, 6.45)
    with pytest.raises(ProblemError, match="`start` = 6.0, `target` = 6.0"):
        apply_overrides(base, {"start": 6.0, "target": 6.0})
