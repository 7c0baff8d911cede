"""Steering rows of a sweep: the columns are the direct batches' values bit for bit, in a fixed schema.

A steering task builds one Arrow table from the metric arrays of its batches; these tests check it
against :func:`~fishocp.applications.steering.batch_runs.simulate_entry` called directly (every
metric column, every run, compared bit for bit, nan included), the schema a reader of the part
files sees, and the blocks of a point whose entry raised (a row with nulls, never a crash).
"""
from __future__ import annotations

import math

import numpy as np
import pyarrow as pa
import pytest

import fishocp.applications.steering.batch_runs as batch_runs
from fishocp.applications.steering.scenario import ControllerSpec, SteeringScenario, SubTask
from fishocp.sim.channels import ChannelSpec
from fishocp.sweep.runner import plan
from fishocp.sweep.spec import SweepSpec, apply_overrides
from fishocp.sweep.tasks import Job, run_task, task_rows

TWO = SteeringScenario(controllers=(ControllerSpec(kind="petc"), ControllerSpec(kind="pid")),
                       channels=(ChannelSpec("CCR 2 Hz", rate=2.0), ChannelSpec("lossy", rate=2.0, loss=0.2)),
                       straight=2.0, schedule=(SubTask(math.pi / 4, 4.0), SubTask(math.pi / 2, 3.0)),
                       steady_after=1.0)
METRICS = ("triggers", "transmissions", "mse_total", "max_abs_bias", "bias_violations", "solver_failures",
           "triggers.0", "triggers.1", "mse.0", "mse.1", "settling.0", "settling.1", "overshoot.0", "overshoot.1")


def _bits(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).view(np.int64)


def test_rows_are_the_direct_batches_bit_for_bit():
    sweep_plan = plan(TWO, SweepSpec({"controllers.0.sigma": [0.1, 0.4], "channels.1.loss": [0.0, 0.3]}, runs=5),
                      chunk=3)
    task = sweep_plan.tasks[3]                                     # point 1, runs 3..4
    table = run_task(sweep_plan.job, task)
    (point,) = task.points
    problem = apply_overrides(TWO, point.values, point.seed)
    runs = range(task.first_run, task.last_run)
    assert table.num_rows == 4 * len(runs)
    for entry, (ci, hi) in enumerate([(0, 0), (0, 1), (1, 0), (1, 1)]):
        rows = table.filter(pa.compute.equal(table["entry"], entry))
        m = batch_runs.simulate_entry(problem, ci, hi, runs).metrics
        assert rows["run"].to_pylist() == list(runs)
        assert rows["controller"].to_pylist() == [problem.controllers[ci].name] * len(runs)
        assert rows["channel"].to_pylist() == [problem.channels[hi].name] * len(runs)
        direct = {"triggers": m["triggers"].sum(axis=1), **{k: m[k] for k in METRICS[1:6]},
                  **{f"{k}.{i}": m[k][:, i] for k in ("triggers", "mse", "settling", "overshoot") for i in (0, 1)}}
        for name in METRICS:
            assert np.array_equal(_bits(rows[name].to_numpy()), _bits(direct[name])), name


def test_schema_of_the_part_files():
    sweep_plan = plan(TWO, SweepSpec({"controllers.0.sigma": [0.1], "straight": [2]}, runs=2))
    table = run_task(sweep_plan.job, sweep_plan.tasks[0])
    head = [("point", pa.int64()), ("entry", pa.int64()), ("run", pa.int64()),
            ("controllers.0.sigma", pa.float64()), ("straight", pa.float64()), ("seed", pa.int64()),
            ("controller", pa.string()), ("channel", pa.string()), ("status", pa.string()), ("message", pa.string())]
    tail = [("wall_time", pa.float64()), ("fishocp_version", pa.string())]
    assert table.schema == pa.schema(head + [(k, pa.float64()) for k in METRICS] + tail)
    assert table["straight"].to_pylist() == [2.0] * 8
    # TWO does not tolerate saturation: a run past the servo bound is failed, by the scenario's own rule
    violated = [v > 0 for v in table["bias_violations"].to_pylist()]
    assert table["status"].to_pylist() == ["failed" if v else "completed" for v in violated]
    assert table["message"].to_pylist() == ["servo bound violated in 1/1 runs" if v else "" for v in violated]
    mixed = Job(problem=TWO, keys=("controllers.0.sigma",), runs=2, version="v",
                text_keys=frozenset({"controllers.0.sigma"}))                 # values of mixed kinds: text
    assert run_task(mixed, sweep_plan.tasks[0])["controllers.0.sigma"].to_pylist() == ["0.1"] * 8
    rows = task_rows(sweep_plan.job, sweep_plan.tasks[0])
    assert list(rows) == table.column_names and rows["run"] == [0, 1] * 4


def test_an_entry_that_raises_is_rows_with_null_metrics(monkeypatch):
    real = batch_runs.simulate_entry

    def first_fails(problem, controller, channel, runs, **kw):
        if controller == 0 and channel == 0:
            raise RuntimeError("boom")
        return real(problem, controller, channel, runs, **kw)

    monkeypatch.setattr(batch_runs, "simulate_entry", first_fails)
    sweep_plan = plan(TWO, SweepSpec({"controllers.0.sigma": [0.1]}, runs=2))
    table = run_task(sweep_plan.job, sweep_plan.tasks[0])
    assert table["status"].to_pylist()[:2] == ["error"] * 2
    assert set(table["status"].to_pylist()[2:]) <= {"completed", "failed"}
    assert "boom" in table["message"][0].as_py()
    assert table["mse_total"].null_count == 2 and table.schema.field("mse_total").type == pa.float64()
    assert table.column_names.index("mse_total") > table.column_names.index("fishocp_version")  # first seen later

    monkeypatch.setattr(batch_runs, "simulate_entry", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("all")))
    table = run_task(sweep_plan.job, sweep_plan.tasks[0])
    assert table.num_rows == 8 and "mse_total" not in table.column_names


@pytest.mark.parametrize("runs", [1, 3])
def test_rows_of_a_one_entry_point(runs):
    one = SteeringScenario(controllers=(ControllerSpec(kind="petc"),), channels=(ChannelSpec("CCR 2 Hz", rate=2.0),),
                           straight=2.0, schedule=(SubTask(math.pi / 4, 4.0),), steady_after=1.0)
    sweep_plan = plan(one, SweepSpec({"controllers.0.sigma": [0.2]}, runs=runs))
    table = run_task(sweep_plan.job, sweep_plan.tasks[0])
    m = batch_runs.simulate_entry(apply_overrides(one, {"controllers.0.sigma": 0.2}), 0, 0, range(runs)).metrics
    assert np.array_equal(_bits(table["mse_total"].to_numpy()), _bits(m["mse_total"]))
    assert table["entry"].to_pylist() == [0] * runs and table["seed"].to_pylist() == [one.seed] * runs


def test_run_statuses_follow_the_scenario_rule():
    """Each steering row carries its run's outcome: non-finite metrics and failed solves fail, a tolerated
    saturation is a violation (still ok), an untolerated one fails."""
    from fishocp.sweep.tasks import _run_statuses

    m = {"mse_total": np.array([0.1, np.nan, 0.1, 0.1, 0.1]), "mse": np.array([[0.1], [0.1], [np.inf], [0.1], [0.1]]),
         "max_abs_bias": np.full(5, 0.3), "solver_failures": np.array([0, 0, 0, 2, 0]),
         "bias_violations": np.array([0.0, 0.0, 0.0, 0.0, 3.0])}
    status, message = _run_statuses(m, tolerated=True)
    assert status.to_pylist() == ["completed", "failed", "failed", "failed", "completed_with_violations"]
    assert "non-finite" in message[1].as_py() and "2 failed solver steps" in message[3].as_py()
    assert _run_statuses(m, tolerated=False)[0].to_pylist()[4] == "failed"


def test_good_rows_are_counted_by_status_ok():
    """One rule for the summary and the CLI's exit code: ``Status(...).ok``; ``"error"`` and unknown names fail."""
    import pandas as pd

    from fishocp.core.status import Status
    from fishocp.sweep.summary import good_status, summarise

    names = ["optimal", "completed", "completed_with_violations", "optimal_inaccurate", "feasible", "not_certified",
             "failed", "error"]
    frame = pd.DataFrame({"point": [0] * len(names), "x": [1.0] * len(names), "status": names,
                          "metric": np.arange(len(names), dtype=float)})
    (record,) = summarise(frame, ["x"], "metric")
    assert record["rows"] == 8 and record["failed"] == 5 and record["count"] == 3 and record["mean"] == 1.0
    assert [good_status(n) for n in names] == [True] * 3 + [False] * 5
    assert all(good_status(s.value) == s.ok for s in Status) and not good_status("nonsense")


def test_scenario_entry_rows_carry_their_own_outcome():
    """A scenario whose entries have their own outcome (EntryOutcome rows): each row has its entry's status,
    not the worst of the scenario; entries without one take the scenario's status."""
    import dataclasses

    from fishocp.core.status import Status
    from fishocp.results.simulation import SimulationSolution
    from fishocp.sweep.spec import SweepPoint
    from fishocp.sweep.tasks import Task

    @dataclasses.dataclass(frozen=True)
    class Two:
        x: float = 1.0

        def simulate(self):
            return SimulationSolution(problem=self, status=Status.FAILED, solver="-", message="b: device lost",
                                      results=({"name": "a", "outcome": "completed", "v": 1.0},
                                               {"name": "b", "outcome": "failed", "v": 2.0}, {"name": "c", "v": 3.0}))

    job = Job(problem=Two(), keys=("x",), runs=1, version="v")
    rows = task_rows(job, Task(key="t", kind="scenario", points=(SweepPoint(0, {"x": 2.0}),)))
    assert rows["status"] == ["completed", "failed", "failed"] and rows["entry"] == [0, 1, 2]
