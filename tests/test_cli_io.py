"""Problem files, solver profiles and the command line, on the real files."""
from __future__ import annotations

import importlib
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

import fishocp
from fishocp.cli.app import app
from fishocp.core.registry import Profile, parse_options, resolve
from fishocp.io.problem_files import read_problem_file

ROOT = Path(__file__).resolve().parents[1]
PROBLEM_FILES = sorted((ROOT / "problems").glob("*.toml"))
PROFILE_FILES = sorted((ROOT / "solvers").glob("*.toml"))
MIN_TIME_FILES = [p for p in PROBLEM_FILES
                  if tomllib.loads(p.read_text())["kind"] in {"min_time_jerk", "bcd_min_time_depth_change"}]


def run_cli(*args: str) -> subprocess.CompletedProcess:
    """The real console entry point in a subprocess (what a user types)."""
    return subprocess.run([sys.executable, "-m", "fishocp.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=300)


def run_in_process(*args: str) -> subprocess.CompletedProcess:
    """The same CLI through typer's test runner (no interpreter start-up; for the many bad-input cases)."""
    result = CliRunner().invoke(app, list(args), catch_exceptions=False)
    return subprocess.CompletedProcess(args, result.exit_code, result.stdout, result.stderr)


@pytest.mark.parametrize("path", PROBLEM_FILES, ids=lambda p: p.name)
def test_every_problem_file_loads(path):
    spec = read_problem_file(path)
    assert spec.problem.kind
    for item in spec.compare:
        spec.problem.derived(item.problem)


@pytest.mark.parametrize("path", PROFILE_FILES, ids=lambda p: p.name)
def test_every_solver_profile_loads_and_its_options_are_valid(path):
    profile = Profile.load(path)
    problem = fishocp.MinTimeJerk(0.0, 1.0, jerk_max=1.0)
    backend, options = resolve(problem, profile)
    parse_options(backend.options, options)


@pytest.mark.parametrize("path", MIN_TIME_FILES, ids=lambda p: p.name)
def test_cli_json_on_the_real_files(path, solved_file):
    """The report ``fishocp solve FILE --json`` prints, for every minimum-time file (solved once per run)."""
    report = json.loads(json.dumps(solved_file(path)[0]))  # what --json prints
    for key in ("kind", "status", "solver", "final_time", "structure", "switch_times", "wall_time", "compare"):
        assert key in report
    assert report["status"] == "optimal"
    assert len(report["compare"]) == len(read_problem_file(path).compare)
    for entry in report["compare"]:
        assert entry["status"] == "optimal" and "comparison" in entry


@pytest.mark.cli
def test_cli_json_subprocess_prints_exactly_one_object():
    """The real console entry point in its own interpreter: one JSON object on stdout, exit 0."""
    out = run_cli("solve", "problems/min_time_jerk_seed_bbfbb.toml", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["status"] == "optimal" and report["structure"] == "bang-off-bang"


@pytest.mark.cli
def test_cli_table_and_plot(tmp_path):
    png = tmp_path / "fig.png"
    out = run_cli("solve", "problems/min_time_jerk_seed_bbfbb.toml", "--plot", str(png))
    assert out.returncode == 0, out.stderr
    assert "bang-off-bang" in out.stdout and "switch times [s]" in out.stdout
    assert png.stat().st_size > 10_000


@pytest.mark.cli
def test_cli_solver_override_with_a_profile():
    out = run_cli("solve", "problems/min_time_jerk_seed_bbfbb.toml", "--solver", "solvers/ipopt_grid.toml", "--json")
    report = json.loads(out.stdout)
    assert out.returncode == 0 and report["solver"] == "ipopt"
    assert report["stats"]["extras"]["refined"] is False


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "p.toml"
    path.write_text(text)
    return path


GOOD = 'kind = "min_time_jerk"\nstart = 0.0\ntarget = 1.0\njerk_max = 1.0\n'


@pytest.mark.parametrize("text, needle", [
    (GOOD + "jerk_maxx = 2.0\n", "jerk_maxx"),                          # unknown key
    (GOOD.replace("1.0\n", "-1.0\n", 1).replace("target = -1.0", "target = 1.0"), ""),  # placeholder, replaced below
    ('kind = "min_time_jerk"\nstart = 0.0\ntarget = 0.0\njerk_max = 1.0\n', "target"),  # start == target
    ('kind = "nonsense"\n', "kind"),
    ("kind = \n", "malformed"),
    (GOOD + '[solve]\nsolver = "snopt"\n', "snopt"),
    (GOOD + '[solve]\nsolver = "ipopt"\noptions = { intervalls = 3 }\n', "intervalls"),
    ('kind = "bcd_min_time_depth_change"\nstart = -1.0\ntarget = 1.0\n', "start"),
    ('kind = "bcd_min_time_depth_change"\nstart = 1.0\ntarget = 2.0\n[params]\nmass = 0.0\n', "mass"),
    ('kind = "bcd_min_time_depth_change"\nstart = 1.0\ntarget = 2.0\n[params]\ncolour = 1\n', "colour"),
])
def test_bad_files_exit_2_naming_the_problem(tmp_path, text, needle):
    if not needle:
        text, needle = GOOD.replace("jerk_max = 1.0", "jerk_max = -1.0"), "jerk_max"
    out = run_in_process("solve", str(write(tmp_path, text)), "--json")
    assert out.returncode == 2, out.stdout + out.stderr
    error = json.loads(out.stdout)["error"]
    assert needle in error["message"]
    assert error["type"] in {"ConfigError", "ProblemError", "SolverNotFound"}


def test_missing_file_exit_2():
    out = run_in_process("solve", str(ROOT / "problems" / "does_not_exist.toml"))
    assert out.returncode == 2 and "no such file" in out.stderr


def test_missing_file_with_a_long_path_is_one_unwrapped_line(tmp_path):
    """The error line carries the whole path, however long: errors are not wrapped to the terminal width."""
    deep = tmp_path / ("a_rather_long_folder_name_" * 6) / ("and_another_one_" * 5) / "does_not_exist.toml"
    out = run_in_process("solve", str(deep))
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and str(deep) in out.stderr and "no such file" in out.stderr


@pytest.mark.cli
def test_failing_solver_exits_1_and_reports_the_status(tmp_path):
    path = write(tmp_path, GOOD + '[solve]\nsolver = "ipopt"\noptions = { max_iter = 1 }\n')
    out = run_cli("solve", str(path), "--json")
    assert out.returncode == 1
    report = json.loads(out.stdout)
    assert report["status"] == "iteration_limit" and report["final_time"] is None


def test_load_and_from_file():
    problem = fishocp.load(ROOT / "problems" / "bcd_dive_5m_to_6m.toml")
    assert isinstance(problem, fishocp.BCDMinTimeDepthChange) and problem.target == 6.0
    with pytest.raises(fishocp.ConfigError, match="is not"):
        fishocp.MinTimeJerk.from_file(ROOT / "problems" / "bcd_dive_5m_to_6m.toml")


def test_nested_table_overrides_the_fields_own_default(tmp_path):
    """A [params] table starts from the field's default preset (here seed_eq_3_29), not from seed()."""
    from fishocp.models import Fish2DParams

    text = (ROOT / "problems" / "steering_identification.toml").read_text()
    text = "\n".join(line for line in text.splitlines() if not line.startswith("plant ="))  # params or plant
    path = tmp_path / "ident.toml"
    path.write_text(text.split("[solve]")[0] + "\n[params]\nmass = 1.0\n")
    problem = fishocp.load(path)
    default = Fish2DParams.seed_eq_3_29()
    assert problem.params.mass == 1.0
    assert problem.params.amplitude1 == default.amplitude1 != Fish2DParams.seed().amplitude1
    assert problem.params.damping is default.damping


def test_cli_runs_without_click(monkeypatch, tmp_path):
    """``pip install -e .`` alone need not bring click (typer >= 0.2x carries its own): the command
    line must report bad input as exit 2, not crash importing it."""
    cli_app = importlib.import_module("fishocp.cli.app")  # the module (fishocp.cli.app is also the Typer app)
    monkeypatch.setitem(sys.modules, "click", None)  # import click -> ImportError
    kinds = cli_app._passthrough()
    assert {cli_app.typer.Exit, cli_app.typer.Abort} <= set(kinds)
    with pytest.raises(cli_app.typer.Exit) as exit_info:
        with cli_app.guard(False):
            raise fishocp.ProblemError("`horizon` must be an integer >= 1 (got 0)")
    assert exit_info.value.exit_code == 2
