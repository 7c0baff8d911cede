"""No ``optimal`` gain result without its certificate (stable loop and Lyapunov P, Eq. 4.8 / 4.11).

``allow_unstable`` computes gains for unstable requested poles; the result is ``not_certified``
(gains readable, not ok, exit 1 in the CLI), the same as given gains whose loop is unstable.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import control
import numpy as np
import pytest
from typer.testing import CliRunner

from fishocp import load
from fishocp.cli.app import app
from fishocp.core.errors import NoSolution
from fishocp.problems.gains import (
    ContinuousPoles,
    Discretisation,
    GainAnalysis,
    GainSet,
    GainSynthesis,
    PartialPoles,
    Poles,
    analyse_gains,
)
from fishocp.problems.gains.verdict import LYAPUNOV_TOL, loop_failures

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
DOUBLE_INTEGRATOR = control.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], 0)
runner = CliRunner()


def _not_certified(sol, *words):
    assert sol.status.value == "not_certified" and not sol.ok and sol.status.has_solution, (sol.status, sol.message)
    assert not sol.stable and sol.K is not None
    sol.residuals()  # the gains stay readable: no NoSolution
    for word in words:
        assert word in sol.message, (word, sol.message)


def test_allow_unstable_feedback_is_computed_not_certified():
    """z = 1.1 accepted by allow_unstable: the placed gain gives |z| = 1.1, named in the message."""
    sol = GainSynthesis(model="steering_seed", feedback=Poles([1.1, 0.5, 0.2]), allow_unstable=True).solve()
    _not_certified(sol, "spectral radius 1.1 >= 1", "|z| = 1.1", "allow_unstable")
    np.testing.assert_allclose(np.sort(np.abs(sol.closed_loop_poles)), [0.2, 0.5, 1.1], atol=1e-9)
    with pytest.raises(Exception, match="not_certified"):
        sol.raise_for_status()
    assert sol.raise_for_status(allow_inaccurate=True) is sol


def test_allow_unstable_continuous_names_re_s():
    sol = GainSynthesis(model=DOUBLE_INTEGRATOR, feedback=Poles([0.5, -1.0]), allow_unstable=True).solve()
    _not_certified(sol, "spectral abscissa 0.5 >= 0", "Re s = 0.5", "allow_unstable")
    assert sol.P is None


def test_allow_unstable_observer_is_not_certified():
    sol = GainSynthesis(model="steering_seed", feedback=Poles([0.5, 0.4, 0.2]), observer=Poles([1.05, 0.3, 0.2]),
                        allow_unstable=True).solve()
    _not_certified(sol, "|z| = 1.05", "allow_unstable")
    assert sol.certificates.lyapunov is not None  # Λ itself is stable: only the observer fails


def test_partial_placement_keeping_an_unstable_mode_is_not_certified():
    pytest.importorskip("slycot")
    A, B = np.diag([1.0, 1.5]), np.array([[5.0], [7.0]])
    sol = GainSynthesis(model=control.ss(A, B, np.eye(2), 0, 1.0), feedback=PartialPoles(poles=[0.6], alpha=1.2),
                        allow_unstable=True).solve()
    _not_certified(sol, "|z| = 1)", "allow_unstable")


def test_allow_unstable_sampled_loop_is_not_certified():
    """A stable continuous design sampled too slowly (2 s) is unstable in discrete time: allow_unstable
    used to let it through as optimal; now it is not certified either way."""
    base = load(PROBLEMS / "gains_bcd_lqr_5m.toml").replace(discretise=Discretisation(dt=2.0))
    for allow in (False, True):
        sol = base.replace(allow_unstable=allow).solve()
        _not_certified(sol, "the sampled loop is unstable, spectral radius 4.86", "(|z| = 4.86")
        assert sol.certificates.stable  # the continuous loop is certified; the sampled one is not
        assert ("allow_unstable" in sol.message) is allow


def test_stable_designs_stay_optimal():
    sol = GainSynthesis(model="steering_seed", feedback=Poles([1.0 - 1e-6, 0.5, 0.2]), allow_unstable=True).solve()
    assert sol.ok and sol.status.value == "optimal" and sol.stable and sol.P is not None
    assert sol.certificates.lyapunov.residual <= LYAPUNOV_TOL


def test_analysis_of_unstable_given_gains_is_not_certified():
    """The experimental K of Sec. 4.2.4 (spectral radius 1.0157 on Eq. 4.1) is not certified; the OSFC of
    Sec. 4.1 is."""
    exp = analyse_gains("steering_seed", [3.7, -3.33, 2.93], H=0.05)
    _not_certified(exp, "spectral radius 1.01569 >= 1", "|z| = 1.01569")
    osfc = analyse_gains("steering_seed", [-4.173, 3.614, -3.115], L=[-36.238, -76.058, -40.044], Kd=-3.344,
                         convention="u=Kx")
    assert osfc.ok and osfc.status.value == "optimal"
    both = GainAnalysis(model="steering_seed", gain_sets=(GainSet(name="good", K=[-4.173, 3.614, -3.115],
                                                                  convention="u=Kx"),
                                                          GainSet(name="bad", K=[3.7, -3.33, 2.93], H=0.05))).solve()
    assert both.status.value == "not_certified" and not both.ok and "bad:" in both.message and "good:" not in both.message
    assert [r.status.value for r in both] == ["optimal", "not_certified"]
    alone = GainAnalysis(model="steering_seed", gain_sets=(both.problem.gain_sets[0],)).solve()
    assert alone.ok and alone.status.value == "optimal"


def test_analysis_continuous_names_re_s():
    sol = analyse_gains(DOUBLE_INTEGRATOR, [-1.0, 1.0])  # u = x1 - x2: poles of s^2 + s - 1
    _not_certified(sol, "Re s = 0.618")


def test_lyapunov_certificate_must_hold():
    """A stable loop whose P does not solve Λ'PΛ - P = -Q (or is not positive definite) is not certified."""
    cert = analyse_gains("steering_seed", [-4.173, 3.614, -3.115], convention="u=Kx").certificates
    assert loop_failures(cert) == []
    lyap = cert.lyapunov
    off = dataclasses.replace(cert, lyapunov=dataclasses.replace(lyap, residual=10 * LYAPUNOV_TOL))
    assert "relative residual 1e-07 > 1e-08" in loop_failures(off)[0]
    indefinite = dataclasses.replace(cert, lyapunov=dataclasses.replace(lyap, P=-lyap.P))
    assert "not positive definite" in loop_failures(indefinite)[0]
    assert "no Lyapunov matrix" in loop_failures(dataclasses.replace(cert, lyapunov=None))[0]


def test_cli_allow_unstable_prints_the_gains_and_exits_1(tmp_path):
    path = tmp_path / "unstable.toml"
    path.write_text('kind = "gain_synthesis"\nmodel = "steering_seed"\nallow_unstable = true\nname = "u"\n'
                    '[feedback]\nmethod = "poles"\npoles = [1.1, 0.5, 0.2]\n')
    table = runner.invoke(app, ["gains", str(path)])
    assert table.exit_code == 1, table.output
    rows = {line.split("  ")[0]: line.split()[-1] for line in table.stdout.splitlines() if "  " in line}
    assert "[4.128, -3.6, 2.9124]" in table.stdout and rows["stable"] == "NO"
    last = table.stdout.strip().splitlines()[-1]
    assert last.startswith("solver control: not_certified") and "|z| = 1.1" in last and "allow_unstable" in last
    result = runner.invoke(app, ["gains", str(path), "--json"])
    assert result.exit_code == 1
    report = json.loads(result.stdout)
    assert report["status"] == "not_certified" and report["ok"] is False
    np.testing.assert_allclose(report["K"], [[4.128, -3.6, 2.9124]], atol=1e-9)
    header = tmp_path / "u.h"
    result = runner.invoke(app, ["gains", str(path), "--format", "c-header", "-o", str(header)])
    assert result.exit_code == 1 and "u_K" in header.read_text()  # written, but the run is not a success


def test_bad_input_still_exits_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('kind = "gain_synthesis"\nmodel = "steering_seed"\nallow_unstable = "yes"\n'
                    '[feedback]\nmethod = "poles"\npoles = [1.1, 0.5, 0.2]\n')
    result = runner.invoke(app, ["gains", str(path), "--json"])
    assert result.exit_code == 2 and "`allow_unstable`" in json.loads(result.stdout)["error"]["message"]


def test_failed_design_has_no_gains():
    """not_certified keeps gains; a failure without gains raises NoSolution when asked for numbers."""
    sol = GainSynthesis(model="steering_seed", feedback=ContinuousPoles([-0.15, -0.5, -5.0])).solve()
    failed = dataclasses.replace(sol, status=sol.status.SOLVER_ERROR, K=None)
    with pytest.raises(NoSolution):
        failed.residuals()


# ---------------------------------------------------------------------------------- the sdp backend
def test_sdp_keeps_unstable_sets_not_certified():
    """No Lyapunov matrix exists for an unstable loop: the sdp backend keeps not_certified (and the gains)
    instead of reporting the SDP infeasible, and certifies the stable sets."""
    pytest.importorskip("cvxpy")
    analysis = load(PROBLEMS / "gains_analyse_seed.toml").solve("sdp")
    assert analysis.status.value == "not_certified" and "petc_experiment" in analysis.message
    assert [r.status.value for r in analysis] == ["optimal", "optimal", "not_certified"]
    assert analysis["petc_experiment"].K is not None and "not Schur stable" in analysis["petc_experiment"].message
    sol = GainSynthesis(model="steering_seed", feedback=Poles([1.1, 0.5, 0.2]), allow_unstable=True).solve("sdp")
    _not_certified(sol, "|z| = 1.1")


def test_sdp_p_that_is_no_lyapunov_matrix_is_not_certified(monkeypatch):
    """The SDP's P is re-checked: P - Λ'PΛ must be positive definite (Eq. 4.8) whatever the solver said."""
    pytest.importorskip("cvxpy")
    import fishocp.problems.gains.backends as backends
    from fishocp.methods.lti.trigger_bound import SDPResult, trigger_bound

    problem = load(PROBLEMS / "gains_osfc_seed.toml")
    good = problem.solve("sdp")
    assert good.ok and good.certificates.lyapunov.method == "sdp"
    loop = backends.loop_matrices(good.model, good.gain, good.H)
    P = np.eye(loop.Lam.shape[0])           # I - Λ'Λ is indefinite for this loop
    assert np.linalg.eigvalsh(P - loop.Lam.T @ P @ loop.Lam).min() < 0
    fake = SDPResult(P=P, bound=dataclasses.replace(trigger_bound(loop.Lam, loop.M, P), sigma=1e3), solves=1,
                     status="optimal", message="bisection (faked)")
    monkeypatch.setattr(backends, "maximise_trigger_bound", lambda *a, **k: fake)
    sol = problem.solve("sdp")
    assert sol.status.value == "not_certified" and not sol.ok and "no Lyapunov certificate" in sol.message
    assert sol.certificates.lyapunov.method == "dlyap"  # the dlyap P is kept
