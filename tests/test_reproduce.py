"""``fishocp reproduce``: the registry is well formed, and a quick run of a subset confirms every expected verdict.

A regression in any reproduced (or pinned) number makes its item unconfirmed, and the
test of that item fails.  The subset leaves out the slowest items (the Fig. 5.13 OCP,
the tracking runs, the DSC design); ``fishocp reproduce --quick`` runs all of them.
"""
from __future__ import annotations

import dataclasses
import importlib
import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

import fishocp.reproduce as rep
from fishocp.cli.app import app
from fishocp.reproduce import ITEMS, Verdict
from fishocp.reproduce.spec import Call, Check, ProblemFile

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()

_SUBSET = {"sec_2_5_speed", "sec_2_5_turn", "fig_2_10", "fig_2_8", "eq_3_29", "eq_3_31", "eq_4_20", "sec_4_1_gains",
          "sec_4_2_4_gains", "fig_4_4", "fig_4_5", "fig_4_6", "table_4_1", "table_5_2", "fig_5_9", "fig_5_10", "fig_5_11", "fig_5_12", "fig_5_4",
          "fig_5_5", "fig_5_6", "fig_6_3", "fig_6_7"}
SUBSET = [it.id for it in ITEMS if it.id in _SUBSET]  # registry order


def test_ids_are_unique_and_name_the_seed():
    ids = [it.id for it in ITEMS]
    assert len(ids) == len(set(ids))
    assert all(it.seed_ref and it.title and it.explanation and it.command.startswith("fishocp ") for it in ITEMS)
    assert {it.chapter for it in ITEMS} == {2, 3, 4, 5, 6}


def test_every_computation_exists():
    for it in ITEMS:
        if isinstance(it.compute, ProblemFile):
            assert (ROOT / it.compute.path).is_file(), it.id
            assert set(it.compute.metrics) == {q.key for q in it.quantities}, it.id
        else:
            assert isinstance(it.compute, Call)
            module, _, name = it.compute.target.partition(":")
            assert callable(getattr(importlib.import_module(module), name)), it.id


def _wrong(value):
    """A value no honest tolerance accepts for ``value``."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, (int, float)):
        return 3 * value + math.copysign(10.0, value) if value else 10.0
    if isinstance(value, (list, tuple)):
        return [_wrong(v) for v in value]
    return value + "-not"


@pytest.mark.parametrize("item", ITEMS, ids=lambda it: it.id)
def test_every_tolerance_can_fail(item):
    """Each compared quantity has a check that rejects a clearly wrong value; verdicts that claim agreement compare."""
    for q in item.quantities:
        if q.compared:
            if q.check.kind == "decreasing":
                assert not q.check.holds([1.0, 2.0, 3.0], q.seed)
            elif q.check.kind == "at_most":
                assert not q.check.holds(_wrong(abs(q.seed)) if not isinstance(q.seed, bool) else q.seed, q.seed)
            else:
                assert not q.check.holds(_wrong(q.seed), q.seed), (item.id, q.key)
        if q.pinned:
            assert not q.expect_check.holds(_wrong(q.expect) if q.expect else 1.0, q.expect), (item.id, q.key)
    if item.expected is not Verdict.OPEN:
        assert any(q.compared for q in item.quantities), item.id


def test_every_item_has_a_verdict():
    """No item is left open: each is reproduced, explained or a documented discrepancy, with numbers pinned."""
    assert not [it.id for it in ITEMS if it.expected is Verdict.OPEN]
    fig_4_6 = next(it for it in ITEMS if it.id == "fig_4_6")
    assert fig_4_6.expected is Verdict.EXPLAINED and sum(q.pinned for q in fig_4_6.quantities) >= 2


@pytest.mark.parametrize("kind, value, ref, ok", [
    (Check("close", abs=0.1), 1.05, 1.0, True), (Check("close", rel=0.01), 1.02, 1.0, False),
    (Check("rounds_to", decimals=3), -2.76804, -2.768, True), (Check("rounds_to", decimals=2), 2.5449, 2.55, False),
    (Check("factor", rel=1.5), 0.07, 0.1, True), (Check("factor", rel=1.5), 0.06, 0.1, False),
    (Check("equal"), "bang-bang", "bang-bang", True), (Check("at_most"), 0.31, 0.3, False),
    (Check("close", abs=1.0), [1.0, 2.0], [1.5, 2.5], True), (Check("close", abs=1.0), [1.0], [1.0, 2.0], False),
    (Check("close", abs=1.0), float("nan"), 1.0, False), (Check("decreasing"), [3.0, 2.0, 1.0], None, True),
])
def test_checks(kind, value, ref, ok):
    assert kind.holds(value, ref) is ok


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    result = runner.invoke(app, ["reproduce", "--quick", "--out", str(out), "--only", ",".join(SUBSET), "--json"])
    return result, out


def test_quick_subset_exits_0_and_writes_the_report(quick_run):
    result, out = quick_run
    assert result.exit_code == 0, result.output[-3000:]
    report = json.loads(result.stdout)
    assert report["ok"] and report["quick"] and [i["id"] for i in report["items"]] == SUBSET
    html, md = (out / "index.html").read_text(), (out / "report.md").read_text()
    assert "total run time" in md and "total run time" in html
    for item in report["items"]:
        assert f"## {item['id']}" in md and item["command"] in md
        for fig in item["figures"]:
            assert (out / fig).is_file() and fig in html


@pytest.mark.parametrize("item_id", SUBSET)
def test_quick_verdict_matches_the_registry(quick_run, item_id):
    """Each item's verdict is its expected one, and each quantity is judged against the registry's tolerance."""
    result, _ = quick_run
    item = json.loads(result.stdout)["items"][SUBSET.index(item_id)]
    registered = rep.by_id(item_id)
    assert item["status"] == "ran", item["error"]
    if registered.expected is Verdict.OPEN:  # it runs and reports, nothing is judged
        assert item["verdict"] == Verdict.OPEN.value and all(q["holds_pin"] is None for q in item["quantities"])
        return
    assert item["verdict"] == registered.expected.value and item["confirmed"]
    for q, spec in zip(item["quantities"], registered.quantities):
        if spec.compared and registered.expected is Verdict.REPRODUCED:
            assert q["matches_seed"] is True, (spec.key, q["fishocp"], spec.seed)
        if spec.pinned:
            assert q["holds_pin"] is True, (spec.key, q["fishocp"], spec.expect)


def test_a_number_that_no_longer_reproduces_exits_1(monkeypatch, tmp_path):
    """Move the seed's yaw pole by 1e-3: the reproduced item is not confirmed and the command exits 1."""
    item = rep.by_id("eq_3_29")
    moved = dataclasses.replace(item.quantities[0], seed=item.quantities[0].seed + 1e-3)
    monkeypatch.setattr(rep, "ITEMS", (dataclasses.replace(item, quantities=(moved, *item.quantities[1:])),))
    result = runner.invoke(app, ["reproduce", "--quick", "--out", str(tmp_path)])
    assert result.exit_code == 1
    assert "expected reproduced" in result.stdout.replace("<- ", "")


def test_unknown_item_exits_2(tmp_path):
    result = runner.invoke(app, ["reproduce", "--only", "fig_9_9", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "fig_9_9" in result.output


def test_list():
    result = runner.invoke(app, ["reproduce", "--list", "--json"])
    assert result.exit_code == 0
    assert [i["id"] for i in json.loads(result.stdout)["items"]] == [it.id for it in ITEMS]
