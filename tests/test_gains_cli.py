"""``fishocp gains`` on the real problem files: JSON, YAML, C header, exit codes."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fishocp.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
GAIN_FILES = sorted(PROBLEMS.glob("gains_*.toml"))
runner = CliRunner()
UNSTABLE_FILES = {"gains_analyse_seed"}
"""Files holding a gain set whose loop is unstable (the experimental gains of Sec. 4.2.4): not certified, exit 1."""


def test_there_are_gain_files():
    assert {p.name for p in GAIN_FILES} >= {"gains_osfc_seed.toml", "gains_petc_seed.toml", "gains_analyse_seed.toml"}


@pytest.mark.parametrize("path", GAIN_FILES, ids=lambda p: p.stem)
def test_json_report(path):
    result = runner.invoke(app, ["gains", str(path), "--json"])
    unstable = path.stem in UNSTABLE_FILES
    assert result.exit_code == (1 if unstable else 0), result.output
    report = json.loads(result.stdout)
    sets = report["gain_sets"] if "gain_sets" in report else [report]
    for s in sets:
        for key in ("K", "L", "H", "Kd", "closed_loop_poles", "observer_poles", "spectral_radius", "stable", "P",
                    "sigma_bound"):
            assert key in s
    assert report["status"] == ("not_certified" if unstable else "optimal")
    assert [s["status"] == "optimal" for s in sets] == [s["stable"] for s in sets]


def test_table_flags_instability_and_exits_1():
    """An unstable given gain set is printed with its numbers, named in the status line, and exits 1
    (with or without --require-stable)."""
    path = str(PROBLEMS / "gains_analyse_seed.toml")
    table = runner.invoke(app, ["gains", path])
    assert table.exit_code == 1
    assert "warning: UNSTABLE (petc_experiment)" in table.stdout
    assert "[3.7, -3.33, 2.93]" in table.stdout                     # the gains are still printed
    status = [line for line in table.stdout.splitlines() if line.startswith("solver control:")]
    assert status and "not_certified" in status[0] and "petc_experiment" in status[0] and "|z| = 1.01569" in status[0]
    assert runner.invoke(app, ["gains", path, "--require-stable"]).exit_code == 1
    stable = runner.invoke(app, ["gains", str(PROBLEMS / "gains_osfc_seed.toml"), "--require-stable"])
    assert stable.exit_code == 0 and "NO" not in stable.stdout


def test_yaml_matches_json():
    """The hand-written YAML carries the same scalars as the JSON (checked line by line on flat keys)."""
    path = str(PROBLEMS / "gains_petc_seed.toml")
    report = json.loads(runner.invoke(app, ["gains", path, "--json"]).stdout)
    text = runner.invoke(app, ["gains", path, "--format", "yaml"]).stdout
    lines = set(text.splitlines())
    assert "stable: true" in lines and "kind: gain_synthesis" in lines and 'convention: "u=-Kx"' in lines
    assert f"spectral_radius: {report['spectral_radius']!r}" in lines
    assert f"K: {json.dumps(report['K'])}" in lines and "Kd: null" in lines
    try:
        import yaml
    except ImportError:
        return
    loaded = yaml.safe_load(text)  # pragma: no cover - only where PyYAML happens to be installed
    assert loaded["K"] == report["K"] and loaded["stable"] is True


@pytest.mark.cli
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
@pytest.mark.parametrize("name", ["gains_osfc_seed", "gains_analyse_seed"])
def test_c_header_compiles(name, tmp_path):
    """The firmware header compiles (cc -fsyntax-only, C99, pedantic) and a control step using it too."""
    header = tmp_path / f"{name}.h"
    result = runner.invoke(app, ["gains", str(PROBLEMS / f"{name}.toml"), "--format", "c-header", "-o", str(header)])
    assert result.exit_code == (1 if name in UNSTABLE_FILES else 0), result.output  # written either way
    text = header.read_text()
    assert "static const double" in text and "_dt = 0.5" in text
    prefix = "osfc"
    model = "osfc" if name == "gains_osfc_seed" else name
    source = tmp_path / "step.c"
    source.write_text(
        f'#include "{header.name}"\n'
        "double control_step(const double x[3], double r) {\n"
        f"    double u = {prefix}_Kd[0][0] * r;\n"
        f"    for (int i = 0; i < {model.upper()}_N_STATES; ++i) u += {prefix}_K_sign * {prefix}_K[0][i] * x[i];\n"
        f"    return u + 0.0 * {model}_dt * {model}_A[0][0];\n"
        "}\n")
    done = subprocess.run(["cc", "-std=c99", "-pedantic", "-Wall", "-Werror", "-Wno-unused-const-variable",
                           "-Wno-unused-variable", "-fsyntax-only", str(source)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_bad_file_exits_2_with_json_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('kind = "gain_synthesis"\nmodel = "steering_seed"\n[feedback]\nmethod = "poles"\npoles = [1.5, 0.2, 0.1]\n')
    result = runner.invoke(app, ["gains", str(bad), "--json"])
    assert result.exit_code == 2
    error = json.loads(result.stdout)["error"]
    assert error["type"] == "ProblemError" and "outside the unit circle" in error["message"]
    unknown = tmp_path / "unknown.toml"
    unknown.write_text('kind = "gain_analysis"\nmodel = "steering_seed"\n[[gain_sets]]\nname = "a"\nK = [1, 2, 3]\nKk = 1\n')
    assert runner.invoke(app, ["gains", str(unknown)]).exit_code == 2
    other = runner.invoke(app, ["gains", str(PROBLEMS / "min_time_jerk_seed_bbfbb.toml"), "--json"])
    assert other.exit_code == 2 and "not a gain problem" in other.stdout


def test_failed_design_exits_1(tmp_path):
    """No stabilising Riccati solution (an unobservable integrator) is a failing status and exit 1;
    repeated poles beyond rank(B) are bad input (exit 2)."""
    path = tmp_path / "undetectable.toml"
    path.write_text('kind = "gain_synthesis"\nmodel = { A = [[0.0]], B = [[1.0]], C = [[1.0]], dt = 0.0 }\n'
                    '[feedback]\nmethod = "lqr"\nQ = 0.0\nR = 1.0\n')
    result = runner.invoke(app, ["gains", str(path), "--json"])
    assert result.exit_code == 1
    report = json.loads(result.stdout)
    assert report["status"] == "not_certified" and "leaves the closed loop unstable" in report["message"]
    assert runner.invoke(app, ["gains", str(path), "--solver", "control"]).exit_code == 1
    repeated = tmp_path / "repeated.toml"
    repeated.write_text('kind = "gain_synthesis"\nmodel = "steering_seed"\n[feedback]\nmethod = "poles"\n'
                        'poles = [0.5, 0.5, 0.2]\n[solve]\nsolver = "control"\noptions = { pole_method = "place" }\n')
    result = runner.invoke(app, ["gains", str(repeated), "--json"])
    assert result.exit_code == 2 and "`feedback.poles` repeats 0.5" in json.loads(result.stdout)["error"]["message"]


@pytest.mark.cli
@pytest.mark.parametrize("path", GAIN_FILES, ids=lambda p: p.stem)
def test_console_script_on_real_files(path):
    """The real entry point (``python -m fishocp.cli gains FILE --json --require-stable``), as CI runs it.

    One interpreter per file (about 3 s, nearly all of it importing the package); the analysis
    file holds the unstable experimental gains of Sec. 4.2.4, so it is not certified and exits 1.
    """
    done = subprocess.run([sys.executable, "-m", "fishocp.cli", "gains", str(path), "--json", "--require-stable"],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    report = json.loads(done.stdout)
    unstable = path.stem in UNSTABLE_FILES
    assert report["status"] == ("not_certified" if unstable else "optimal")
    assert done.returncode == (1 if unstable else 0), done.stderr
    assert report["stable"] is not unstable


@pytest.mark.parametrize("path", GAIN_FILES, ids=lambda p: p.stem)
def test_plot_every_gain_file(path, tmp_path):
    """`--plot` writes the pole maps and step responses of every gains file."""
    figure = tmp_path / f"{path.stem}.png"
    result = runner.invoke(app, ["gains", str(path), "--json", "--plot", str(figure)])
    assert result.exit_code == (1 if path.stem in UNSTABLE_FILES else 0), result.output
    assert figure.stat().st_size > 10_000
