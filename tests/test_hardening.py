"""Hostile input to the command line and the API: exit 2 and one line naming the file, key or value,
never a traceback; honest statuses; results saved, reloaded and pickled exactly."""
from __future__ import annotations

import json
import os
import pickle
import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import fishocp
from fishocp.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
GOOD = 'kind = "min_time_jerk"\nstart = 0.0\ntarget = 1.0\njerk_max = 1.0\n'


def cli(*args: str):
    result = CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=False)
    return result.exit_code, result.stdout, result.stderr


def write(tmp_path: Path, text: str | bytes, name: str = "p.toml") -> Path:
    path = tmp_path / name
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    return path


def one_error_object(stdout: str) -> dict:
    lines = [ln for ln in stdout.splitlines() if ln.strip()]
    assert len(lines) == 1, stdout
    return json.loads(lines[0])["error"]


def assert_bad_input(tmp_path: Path, args: list[str], needle: str) -> None:
    """Exit 2 with one error line on stderr, and one JSON error object with --json; both name ``needle``."""
    code, out, err = cli(*args)
    assert code == 2, out + err
    assert "Traceback" not in out + err and err.count("\n") == 1 and needle in err, err
    code, out, err = cli(*args, "--json")
    assert code == 2
    error = one_error_object(out)
    assert needle in error["message"] and error["exit_code"] == 2


# ---------------------------------------------------------------- files that are not problem files
def test_a_directory_as_the_problem_file(tmp_path):
    assert_bad_input(tmp_path, ["solve", str(tmp_path)], "is a directory")


def test_a_directory_as_the_solver_profile(tmp_path):
    profile = tmp_path / "profile.toml"
    profile.mkdir()
    assert_bad_input(tmp_path, ["solve", str(write(tmp_path, GOOD)), "--solver", str(profile)], "is a directory")


def test_non_utf8_and_binary_files(tmp_path):
    assert_bad_input(tmp_path, ["solve", str(write(tmp_path, b'kind = "\xff\xfe"\n', "latin.toml"))], "not UTF-8")
    assert_bad_input(tmp_path, ["solve", str(write(tmp_path, b"\x00\x01\x02binary", "bin.toml"))], "binary")


def test_a_symlink_loop(tmp_path):
    loop = tmp_path / "loop.toml"
    os.symlink(loop, loop)
    assert_bad_input(tmp_path, ["solve", str(loop)], str(loop))


def test_kind_given_as_a_table(tmp_path):
    assert_bad_input(tmp_path, ["solve", str(write(tmp_path, "[kind]\nx = 1\n"))], "'kind' must be a string")


def test_toml_nested_3000_levels(tmp_path):
    text = "kind = " + "[" * 3000 + "]" * 3000 + "\n"
    assert_bad_input(tmp_path, ["solve", str(write(tmp_path, text))], "nested too deeply")


@pytest.mark.parametrize("table", [
    '[solve]\nsolver = "ipopt"\noptions = "intervals=3"\n',
    '[solve]\nsolver = "ipopt"\noptions = [1, 2]\n',
    '[solve]\nsolver = "analytic"\n[[solve.compare]]\nsolver = "ipopt"\noptions = "x"\n',
    '[solve]\nsolver = "ipopt"\noptions = { solver_options = "x" }\n',
    '[solve]\nsolver = "ipopt"\noptions = { solver_options = [1] }\n',
    '[solve]\nsolver = 3\n',
    '[solve]\ncompare = "x"\n',
    'solve = 3\n',
])
def test_options_that_are_not_tables(tmp_path, table):
    assert_bad_input(tmp_path, ["solve", str(write(tmp_path, GOOD + table))], "p.toml")


def test_markup_in_paths_titles_and_kinds_is_printed_as_text(tmp_path):
    folder = tmp_path / "[red]x[" / "x]"  # the path reads ".../[red]x[/x]/..."
    folder.mkdir(parents=True)
    assert "[/x]" in str(folder)
    path = write(folder, GOOD + 'title = "[/x] a [bold]title"\n')
    code, out, err = cli("solve", str(path))
    assert code == 0, err
    assert "[/x] a [bold]title" in out
    assert_bad_input(tmp_path, ["solve", str(write(folder, 'kind = "[/x]"\n', "k.toml"))], "[/x]")
    assert_bad_input(tmp_path, ["solve", str(folder / "missing[b].toml")], "[red]x[/x]/missing[b].toml")


def test_a_scenario_file_given_to_solve_says_use_simulate():
    code, out, err = cli("solve", PROBLEMS / "fish3d_vertical.toml")
    assert code == 2 and "fishocp simulate" in err


# ---------------------------------------------------------------- output files
@pytest.mark.parametrize("target, needle", [
    ("missing_dir/fig.png", "does not exist"),
    ("fig", "no extension"),
    ("fig.xyz", "'.xyz'"),
    (".", "is a directory"),
])
def test_plot_paths_refused_before_solving(tmp_path, target, needle):
    path = str(tmp_path / target) if target != "." else str(tmp_path) + "/"
    assert_bad_input(tmp_path, ["solve", str(write(tmp_path, GOOD)), "--plot", path], needle)


def test_plot_to_a_directory_or_a_device_is_refused(tmp_path):
    folder = tmp_path / "figs.png"
    folder.mkdir()
    assert_bad_input(tmp_path, ["solve", str(write(tmp_path, GOOD)), "--plot", str(folder)], "is a directory")
    assert not (tmp_path / "figs.png.png").exists()
    if Path("/dev/full").exists():
        assert_bad_input(tmp_path, ["solve", str(write(tmp_path, GOOD)), "--plot", "/dev/full"], "not a regular file")


def test_a_figure_that_cannot_be_written_still_prints_the_result(tmp_path, monkeypatch):
    """Writing fails after the solve (here: the folder becomes read-only): the report is printed, exit 2."""
    from fishocp.core import files

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(files.tempfile, "mkstemp", refuse)
    code, out, err = cli("solve", write(tmp_path, GOOD), "--plot", tmp_path / "fig.png", "--json")
    assert code == 2
    report = json.loads(out)
    assert report["status"] == "optimal" and report["final_time"] > 0
    assert report["outputs"]["figure"]["written"] is False and "Permission denied" in err
    assert "no figure written" in err and not list(tmp_path.glob(".fig.png.*"))


def test_plot_is_written_exactly_at_the_path_in_the_format_its_extension_names(tmp_path):
    pdf = tmp_path / "fig.pdf"
    code, out, err = cli("solve", write(tmp_path, GOOD), "--plot", pdf)
    assert code == 0, err
    assert pdf.read_bytes().startswith(b"%PDF") and not (tmp_path / "fig.pdf.png").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary file left


def test_a_failed_solve_says_no_figure_written_and_keeps_the_old_one(tmp_path):
    png = tmp_path / "fig.png"
    png.write_bytes(b"old")
    path = write(tmp_path, GOOD + '[solve]\nsolver = "ipopt"\noptions = { max_iter = 1 }\n')
    code, out, err = cli("solve", path, "--plot", png)
    assert code == 1 and "no figure written" in err and png.read_bytes() == b"old"


def test_gains_conflicting_flags_and_exact_output(tmp_path):
    path = PROBLEMS / "gains_osfc_seed.toml"
    header = tmp_path / "x.h"
    code, out, err = cli("gains", path, "--json", "--format", "c-header", "-o", header)
    assert code == 2 and "conflicts" in one_error_object(out)["message"] and not header.exists()
    code, out, err = cli("gains", path, "-o", header)
    assert code == 2 and "--format" in err
    code, out, err = cli("gains", path, "--format", "c-header", "-o", header)
    assert code == 0, err
    assert header.read_text().startswith("/* Generated by fishocp") and out == ""


def test_gains_plot(tmp_path):
    png = tmp_path / "poles.png"
    code, out, err = cli("gains", PROBLEMS / "gains_osfc_seed.toml", "--plot", png)
    assert code == 0, err
    assert png.stat().st_size > 5_000
    svg = tmp_path / "sets.svg"
    code, out, err = cli("gains", PROBLEMS / "gains_analyse_seed.toml", "--plot", svg)
    # the experimental set of Sec. 4.2.4 is unstable: not certified, exit 1, the figure still written
    assert code == 1 and svg.read_text().lstrip().startswith("<?xml")


def test_trajectory_export_csv_npz_and_parquet(tmp_path):
    path = write(tmp_path, GOOD)
    csv, npz = tmp_path / "t.csv", tmp_path / "t.npz"
    assert cli("solve", path, "--trajectory", csv)[0] == 0
    assert cli("solve", path, "--trajectory", npz)[0] == 0
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:2] == ["t", "position"]
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    with np.load(npz) as arc:
        np.testing.assert_array_equal(arc["t"], data[:, 0])
        np.testing.assert_array_equal(arc["position"], data[:, 1])
    assert data[-1, 1] == pytest.approx(1.0)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        assert_bad_input(tmp_path, ["solve", str(path), "--trajectory", str(tmp_path / "t.parquet")], "pyarrow")


def test_json_has_units_and_no_duals_by_default(tmp_path):
    path = write(tmp_path, GOOD + '[solve]\nsolver = "ipopt"\noptions = { intervals = 20, refine = false }\n')
    code, out, _ = cli("solve", path, "--json")
    report = json.loads(out)
    assert code == 0 and report["units"]["final_time"] == "s" and report["units"]["wall_time"] == "s"
    assert not [k for k in report["stats"]["extras"] if "lam" in k]
    for key in ("status", "final_time", "wall_time", "structure", "switch_times", "kind", "solver"):
        assert key in report
    code, out, _ = cli("solve", path, "--json", "--duals")
    assert "grid_lam_g" in json.loads(out)["stats"]["extras"]


# ---------------------------------------------------------------- sizes
@pytest.mark.parametrize("file, key, value", [
    ("steering_petc_step.toml", "duration", "1e12"),
    ("steering_petc_step.toml", "camera_rate", "2e9"),
    ("fish3d_vertical.toml", "dt", "1e-9"),
    ("bcd_track_5m_to_5p05m.toml", "dt", "1e-9"),
])
def test_sizes_that_would_overflow_memory_are_refused_before_running(tmp_path, file, key, value):
    import re

    text = (PROBLEMS / file).read_text()
    if re.search(rf"^{key} = ", text, re.M):
        text = re.sub(rf"^{key} = [^\n]+", f"{key} = {value}", text, count=1, flags=re.M)
    else:
        text = re.sub(r"^(kind = [^\n]+\n)", rf"\1{key} = {value}\n", text, count=1, flags=re.M)
    code, out, err = cli("simulate", write(tmp_path, text), "--json")
    assert code == 2, out + err
    assert "at most" in one_error_object(out)["message"]


def test_a_move_too_slow_to_discretise_is_refused_before_transcribing(tmp_path):
    """u_max = 1e-15 makes the 1-m dive take ~1.8e11 s: billions of RK4 sub-steps, refused, exit 2."""
    text = 'kind = "bcd_min_time_depth_change"\nstart = 5.0\ntarget = 6.0\n[params]\nu_max = 1e-15\n'
    assert_bad_input(tmp_path, ["solve", write(tmp_path, text)], "RK4 sub-steps")


def test_absurd_heading_is_refused(tmp_path):
    text = (PROBLEMS / "steering_petc_step.toml").read_text()
    import re

    text = re.sub(r"^psi_d = [^\n]+", "psi_d = 1e300", text, count=1, flags=re.M)
    code, out, _ = cli("simulate", write(tmp_path, text), "--json")
    assert code == 2 and "psi_d" in one_error_object(out)["message"]


# ---------------------------------------------------------------- honest statuses
LQR = 'kind = "gain_synthesis"\nmodel = "steering_seed"\nname = "lqr"\n[feedback]\nmethod = "lqr"\nQ = 1.0\nR = {R}\n'


def test_lqr_with_an_unstable_closed_loop_is_not_optimal(tmp_path):
    code, out, _ = cli("gains", write(tmp_path, LQR.format(R="1e16")), "--json")
    report = json.loads(out)
    assert code == 1 and report["status"] == "not_certified" and report["stable"] is False
    assert "unstable" in report["message"]
    code, out, _ = cli("gains", write(tmp_path, LQR.format(R="1.0")), "--json")
    assert code == 0 and json.loads(out)["status"] == "optimal"


def test_gain_table_with_an_infinite_condition_number():
    from fishocp.cli.gains import _fmt_rank, _print_gain_table

    assert _fmt_rank({"rank": 2, "size": 3, "condition": "inf"}) == "2/3 (cond inf)"
    report = json.loads(CliRunner().invoke(app, ["gains", str(PROBLEMS / "gains_osfc_seed.toml"), "--json"]).stdout)
    report["controllability"]["condition"] = "inf"
    report["closed_loop_poles"][0] = ["inf", 0.0]
    _print_gain_table("t", [report])  # no exception


def test_moesp_refuses_an_unexciting_input_and_warns_on_an_unstable_fit():
    rng = np.random.default_rng(0)
    with pytest.raises(fishocp.ProblemError, match="does not excite"):
        fishocp.moesp(np.zeros(400), rng.standard_normal(400), 3, 0.5)
    with pytest.raises(fishocp.ProblemError, match="does not excite"):
        fishocp.moesp(np.ones(400), rng.standard_normal(400), 3, 0.5)
    # an unstable plant (pole 1.03): the fit is unstable, and says so
    u = rng.standard_normal(200)
    y = np.zeros(200)
    for k in range(1, 200):
        y[k] = 1.03 * y[k - 1] + u[k - 1]
    with pytest.warns(fishocp.FishocpWarning, match="not stable"):
        fishocp.moesp(u, y, 1, 0.5)


def test_moesp_centring_and_feedthrough():
    import control

    from fishocp.methods.subspace import moesp_fit

    sys_ = control.ss([[0.9]], [[1.0]], [[1.0]], [[0.5]], 1.0)
    rng = np.random.default_rng(1)
    u = rng.standard_normal(600)
    y = np.ravel(control.forced_response(sys_, U=u).outputs)
    fit = moesp_fit(u + 3.0, y + 2.0 + 0.5 * 3.0, 1, 1.0, feedthrough=True, center=True)
    assert fit.u_mean[0] == pytest.approx(3.0 + u.mean()) and fit.stable
    assert np.asarray(fit.system.D).item() == pytest.approx(0.5, abs=1e-2)
    assert abs(np.linalg.eigvals(np.asarray(fit.system.A))[0] - 0.9) < 1e-2


def test_moesp_default_horizon_is_chosen_from_the_data():
    """A slow plant (pole 0.995): the fit with the default choice simulates the record no worse than 2n+2 rows."""
    import control

    from fishocp.methods.subspace import default_horizon, moesp_fit

    sys_ = control.ss([[0.995, 0.0], [0.0, 0.7]], [[1.0], [1.0]], [[0.02, 1.0]], [[0.0]], 1.0)
    rng = np.random.default_rng(3)
    u = rng.standard_normal(1500)
    y = np.ravel(control.forced_response(sys_, U=u).outputs) + 0.05 * rng.standard_normal(1500)
    chosen = moesp_fit(u, y, 2, 1.0, warn=False)
    fixed = moesp_fit(u, y, 2, 1.0, horizon=default_horizon(2), warn=False)
    assert chosen.stable and chosen.fit_mse <= fixed.fit_mse


def test_tomography_keeps_the_last_estimate_at_the_iteration_limit():
    problem = fishocp.load(PROBLEMS / "tomography_pool_60cells.toml")
    sol = problem.solve("kaczmarz", max_sweeps=2)
    assert sol.status is fishocp.Status.ITERATION_LIMIT and not sol.ok and sol.flow is not None
    qp = problem.solve("osqp", max_iter=1, max_outer=1)
    assert not qp.ok and "OSQP status" in qp.message


def test_the_particles_file_ends_well_with_kaczmarz():
    code, out, err = cli("solve", PROBLEMS / "tomography_particles_36cells.toml", "--json")
    report = json.loads(out)
    assert code == 0, err
    assert [(e["solver"], e["status"]) for e in report["compare"]] == [("kaczmarz", "optimal")]


def test_simulation_outcomes():
    from fishocp.results.simulation import EntryOutcome, overall_status

    S = fishocp.Status
    assert EntryOutcome(runs=3).status is S.COMPLETED
    assert EntryOutcome(runs=3, violations={"servo bound": 2}).status is S.COMPLETED_WITH_VIOLATIONS
    assert EntryOutcome(runs=3, violations={"servo bound": 3}).status is S.FAILED
    assert EntryOutcome(runs=3, violations={"servo bound": 3}, tolerated=frozenset({"servo bound"})).status \
        is S.COMPLETED_WITH_VIOLATIONS
    assert EntryOutcome(runs=3, lost=1).status is S.FAILED
    assert EntryOutcome(runs=3, nonfinite=1).status is S.FAILED
    assert EntryOutcome(runs=3, failed_steps=1).status is S.FAILED
    assert overall_status([EntryOutcome(runs=1), EntryOutcome(runs=1, lost=1)]) is S.FAILED
    assert S.COMPLETED.ok and S.COMPLETED_WITH_VIOLATIONS.ok and not S.FAILED.ok and not S.NOT_CERTIFIED.ok


def test_steering_scenario_without_allowed_saturation_fails_and_says_why(tmp_path):
    text = (PROBLEMS / "steering_petc_step.toml").read_text().replace("allow_saturation = true", "allow_saturation = false")
    code, out, err = cli("simulate", write(tmp_path, text), "--json", "--runs", "1")
    report = json.loads(out)
    assert code == 1 and report["status"] == "failed"
    assert "servo bound violated in 1/1 runs" in report["results"][0]["violations"]
    code, out, err = cli("simulate", PROBLEMS / "steering_petc_step.toml")
    assert code == 0 and "completed_with_violations" in out and "servo bound violated" in out


def test_bcd_tracking_noise_does_not_depend_on_the_other_entries():
    base = fishocp.BCDTracking.from_file(PROBLEMS / "bcd_track_5m_to_5p05m.toml")
    alone = base.replace(plans=("safe_virtual",), controllers=("pda",)).simulate()
    both = base.replace(plans=("virtual", "safe_virtual"), controllers=("pda",)).simulate()
    assert alone.results[0]["tracking_rmse"] == both.results[1]["tracking_rmse"]
    assert alone.status.ok and alone.results[0]["outcome"] == "completed"


# ---------------------------------------------------------------- API errors
def test_no_raw_builtin_errors_from_the_api():
    p = fishocp.MinTimeJerk(0.0, 1.0, jerk_max=1.0)
    failed = p.solve("ipopt", max_iter=1)
    for call in (lambda: failed.kinematics([0.1]), lambda: failed.plot(), lambda: p.solve("analytic").sample("a"),
                 lambda: fishocp.load(None), lambda: fishocp.TomographyGrid(None, (0, 1), 2, 2),
                 lambda: fishocp.analyse_gains("steering_seed", None)):
        with pytest.raises(fishocp.FishocpError):
            call()


def test_numpy_integers_are_integers():
    p = fishocp.MinTimeJerk(0.0, 1.0, jerk_max=1.0)
    assert p.solve("ipopt", intervals=np.int64(20)).ok
    rng = np.random.default_rng(0)
    u = rng.standard_normal(300)
    fishocp.moesp(u, np.convolve(u, [0, 1, 0.5])[:300], np.int64(2), 1.0)
    fish = fishocp.Fish3DManeuver.from_file(PROBLEMS / "fish3d_vertical.toml")
    assert fish.simulate(runs=np.int64(1)).status.ok


# ---------------------------------------------------------------- results that outlive the process
def _same(a, b, path="solution"):
    """Exact equality of two results, field by field (arrays bit for bit, NaN equal to NaN)."""
    import dataclasses
    import enum

    assert type(a) is type(b), path
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, path
        np.testing.assert_array_equal(a, b, err_msg=path)
    elif dataclasses.is_dataclass(a) and not isinstance(a, type):
        for f in dataclasses.fields(a):
            if f.name != "problem" or path == "solution":
                _same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            _same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, float):
        assert (a == b) or (a != a and b != b), path
    elif isinstance(a, (int, str, bool, enum.Enum, type(None), complex)):
        assert a == b, path
    elif callable(a) and hasattr(a, "__module__") and not hasattr(a, "__dict__"):
        assert a == b, path


def _families():
    p = fishocp.MinTimeJerk(0.0, 1.0, jerk_max=1.0)
    yield "analytic", p.solve("analytic")
    yield "ipopt", p.solve("ipopt", intervals=20)
    yield "failed", p.solve("ipopt", max_iter=1)
    yield "gains", fishocp.GainSynthesis.from_file(PROBLEMS / "gains_osfc_seed.toml").solve()
    yield "gain_analysis", fishocp.GainAnalysis.from_file(PROBLEMS / "gains_analyse_seed.toml").solve()
    yield "fish3d", fishocp.Fish3DManeuver.from_file(PROBLEMS / "fish3d_vertical.toml").simulate()
    yield "steering", fishocp.SteeringScenario.from_file(PROBLEMS / "steering_petc_step.toml").simulate()
    yield "tomography", fishocp.load(PROBLEMS / "tomography_pool_60cells.toml").solve("kaczmarz")
    yield "identification", fishocp.load(PROBLEMS / "steering_identification.toml").replace(bank=2, validations=2).solve()
    yield "calibration", fishocp.load(PROBLEMS / "fish_calibration.toml").solve()


@pytest.fixture(scope="module")
def families():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return dict(_families())


@pytest.mark.parametrize("name", ["analytic", "ipopt", "failed", "gains", "gain_analysis", "fish3d", "steering",
                                  "tomography", "identification", "calibration"])
def test_save_load_and_pickle_round_trips_are_exact(families, name, tmp_path):
    sol = families[name]
    path = sol.save(tmp_path / "sol.npz")
    back = fishocp.load_solution(path)
    _same(sol, back)
    assert back.to_dict() == sol.to_dict()
    _same(sol, pickle.loads(pickle.dumps(sol)))
    if getattr(sol, "flow", None) is not None and hasattr(sol, "sample"):
        t = np.linspace(0, sol.final_time, 7)
        np.testing.assert_array_equal(back.sample(t).position, sol.sample(t).position)


def test_frozen_solutions_have_read_only_arrays(families):
    sol = families["ipopt"]
    with pytest.raises(ValueError):
        sol.x[0, 0] = 1.0
    assert not families["gains"].K.flags.writeable


def test_load_solution_refuses_other_files(tmp_path):
    with pytest.raises(fishocp.ConfigError, match="no such file"):
        fishocp.load_solution(tmp_path / "none.npz")
    np.savez(tmp_path / "plain.npz", a=np.zeros(2))
    with pytest.raises(fishocp.ConfigError, match="not a fishocp result"):
        fishocp.load_solution(tmp_path / "plain.npz")
    (tmp_path / "junk.npz").write_bytes(b"junk")
    with pytest.raises(fishocp.ConfigError, match="not a fishocp result"):
        fishocp.load_solution(tmp_path / "junk.npz")


def test_cli_save_writes_a_loadable_solution(tmp_path):
    out = tmp_path / "s.npz"
    code, _, err = cli("solve", write(tmp_path, GOOD), "--save", out)
    assert code == 0, err
    assert fishocp.load_solution(out).structure == "bang-bang"


def test_plot_for_the_calibration_and_identification_kinds(tmp_path):
    ident = (PROBLEMS / "steering_identification.toml").read_text()
    import re

    ident = re.sub(r"^bank = \d+", "bank = 2", ident, flags=re.M)
    ident = re.sub(r"^validations = \d+", "validations = 2", ident, flags=re.M)
    for name, path in (("ident", write(tmp_path, ident, "ident.toml")), ("cal", PROBLEMS / "fish_calibration.toml")):
        png = tmp_path / f"{name}.png"
        code, out, err = cli("solve", path, "--plot", png)
        assert code == 0, err
        assert png.stat().st_size > 5_000 and "no figure" not in err
