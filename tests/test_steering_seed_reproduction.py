"""Chapters 3-4 on the seed's simulator (Eq. 3.29, linearised damping): the numbers the reproduction supports.

Every scenario here is a problem file of problems/ with fewer runs where that keeps the test fast;
the tolerances are the run-to-run spread measured with the files' own run counts (module docstring
of fishocp/applications/steering/plant.py has the seed's numbers next to these).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fishocp.applications.steering.identification import SteeringIdentification
from fishocp.applications.steering.plant import SteeringPlant
from fishocp.applications.steering.tradeoff import TradeoffPoint, dominating_point, tradeoff_points
from fishocp.io.problem_files import load
from fishocp.sim.sensors import PositionNoise

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _results(name: str, runs: int | None = None) -> dict[str, dict]:
    s = load(PROBLEMS / f"{name}.toml").simulate(runs=runs)
    return {r["controller"]: r for r in s.results}


def test_position_noise_readings_of_plus_minus_a():
    """Sec. 4.2.3's "+-0.02 m": 3-sigma bound (default), uniform within the bound, plain sigma."""
    assert PositionNoise(bound=0.02, sigmas=3).std == pytest.approx(0.02 / 3)
    assert PositionNoise(law="uniform", bound=0.02).std == pytest.approx(0.02 / math.sqrt(3))
    assert PositionNoise(sigma=0.01).std == 0.01
    draws = PositionNoise(law="uniform", bound=0.02).sample(np.random.default_rng(0), (20000,))
    assert np.max(np.abs(draws)) <= 0.02 and np.std(draws) == pytest.approx(0.02 / math.sqrt(3), rel=0.03)
    sc = load(PROBLEMS / "steering_table_4_1.toml")
    assert sc.position_noise.std == pytest.approx(0.00667, abs=1e-5)


def test_identification_on_the_seed_plant_recovers_eq_3_30_and_eq_4_1_fits():
    """Sec. 3.4 on Eq. 3.29 (small bank): integrator and yaw pole of Eq. 3.30; Eq. 4.1 predicts the plant.

    Full bank (problems/steering_identification.toml, 20 x 50): poles 1.0019, 0.8898, -0.785; hold-out
    MSE of Eq. 4.1 0.0182 rad^2 (0.13 on the quadratic-damping plant).
    """
    ident = SteeringIdentification(bank=4, validations=10, random_seed=0)
    sol = ident.solve()
    poles = np.abs(np.linalg.eigvals(np.asarray(sol.system.A)))
    assert np.any((poles > 0.99) & (poles < 1.02))
    assert np.any((poles > 0.85) & (poles < 0.93))
    seed_fit = ident.report(sol)["holdout_mse_eq_4_1"]
    quad = SteeringIdentification(bank=1, validations=2, random_seed=0,   # the hold-out runs do not depend on the bank
                                  plant=SteeringPlant(preset="seed_calibrated"))
    quad_fit = quad.report(quad.solve())["holdout_mse_eq_4_1"]
    assert seed_fit < 0.025 and seed_fit < quad_fit / 4


def test_fig_4_4_petc_step():
    """Fig. 4.4 (5 runs): negligible overshoot (seed) reproduced; triggers 26.8 +- 2.1 (seed 13, noise-driven).

    The count is set by the heading noise through the 0.5-s chord; the tolerance is 3 run-to-run
    standard deviations of the 5-run mean.
    """
    r = _results("steering_petc_step")["PETC σ=0.2"]
    assert r["overshoot"][0] < 0.1
    assert 7.0 <= r["settling_time"][0] <= 13.0          # seed's experiments: 9 s on average
    assert 20.0 <= r["triggers"] <= 33.0


def test_fig_4_4_longer_heading_chord_brings_the_seeds_count():
    """With the heading from a 2-s chord (``heading_lag = 20``) the PETC triggers about as often as the seed's 13."""
    sc = load(PROBLEMS / "steering_petc_step.toml").replace(heading_lag=20)
    r = sc.simulate(runs=3).results[0]
    assert 7.0 <= r["triggers"] <= 18.0 and r["overshoot"][0] < 0.15


def test_table_4_1_petc_counts_with_the_longer_chord():
    """Table 4.1 with a 2-s heading chord: PETC 4.4 / 3.4 triggers over 5 runs (seed 3 / 5, total 7.8 vs 8)."""
    sc = load(PROBLEMS / "steering_table_4_1.toml").replace(heading_lag=20)
    sc = sc.replace(controllers=sc.controllers[:1])
    r = sc.simulate(runs=3).results[0]
    assert 5.0 <= r["triggers"] <= 12.0 and r["triggers_subtasks"][1] <= 5.0


def test_table_4_1_experimental_gains_run_away_on_the_simulator():
    """Sec. 4.2.4's K = [3.7, -3.33, 2.93] is unstable on Eq. 4.1 (spectral radius 1.016) and on Eq. 3.29."""
    sc = load(PROBLEMS / "steering_table_4_1_experimental.toml")
    r = {x["controller"]: x for x in sc.replace(controllers=sc.controllers[:2]).simulate(runs=2).results}
    assert r["PETC σ=0.2"]["mse_total"] > 0.3 and r["OSFC"]["mse_total"] > 0.3


def test_fig_4_5_fewer_triggers_for_larger_sigma():
    """Fig. 4.5: the trigger count falls strictly with sigma (5 runs: 32.4 / 25.8 / 19.2 / 11.4)."""
    r = _results("steering_sigma_sweep")
    counts = [r[f"PETC σ={s}"]["triggers"] for s in (0.1, 0.2, 0.3, 0.5)]
    assert all(a > b for a, b in zip(counts, counts[1:]))
    assert counts[0] == pytest.approx(32.4, abs=6) and counts[-1] == pytest.approx(11.4, abs=6)


def test_fig_4_6_osfc_every_slot_petc_better():
    """Fig. 4.6 at 0.5 Hz: OSFC sends at all 11 slots (seed 11); PETC's error is smaller (seed: qualitatively).

    PETC running Eq. 4.1 sends 10.4 times (5 runs; seed 3); the same PETC running the model identified on
    this simulator, with gains designed on it to Eq. 4.20's specification, sends 5.0 times.
    """
    r = _results("steering_rcr_0p5hz", runs=3)
    assert r["OSFC"]["triggers"] == 11.0
    petc, fitted = r["PETC σ=0.2"], r["PETC σ=0.2, plant model"]
    assert petc["mse_total"] < r["OSFC"]["mse_total"]
    assert 9.0 <= petc["triggers"] <= 11.0 and 4.0 <= fitted["triggers"] <= 6.0
    assert fitted["bias_violations"] == 0.0


def test_plant_model_of_fig_4_6_is_the_identified_one_and_its_gains_follow():
    """The model and gains printed in the Fig. 4.6 file are what their own files compute.

    problems/steering_identification_2nd_order.toml gives the model (compared through its Markov
    parameters and poles, which do not depend on the state basis); problems/gains_petc_plant_model.toml
    designs K, L, H on it.
    """
    rcr = load(PROBLEMS / "steering_rcr_0p5hz.toml").controllers[2]
    gains_problem = load(PROBLEMS / "gains_petc_plant_model.toml")
    A, B, C, _ = rcr.model.matrices()
    np.testing.assert_array_equal(np.asarray(gains_problem.model.A), A)
    sol = load(PROBLEMS / "steering_identification_2nd_order.toml").solve()
    Ai, Bi, Ci = (np.asarray(getattr(sol.system, n)) for n in "ABC")
    markov = [(C @ np.linalg.matrix_power(A, j) @ B).item() for j in range(12)]
    markov_i = [(Ci @ np.linalg.matrix_power(Ai, j) @ Bi).item() for j in range(12)]
    np.testing.assert_allclose(markov, markov_i, rtol=1e-9, atol=1e-12)
    gains = gains_problem.solve()
    assert gains.ok
    np.testing.assert_allclose(np.ravel(gains.K), rcr.K, rtol=1e-12)
    np.testing.assert_allclose(np.ravel(gains.L), rcr.L, rtol=1e-12)
    assert float(np.ravel(gains.H)[0]) == pytest.approx(rcr.H, rel=1e-12)


def test_table_4_1_counts_and_ranking():
    """Table 4.1 (5 runs): OSFC and PID exactly 30 / 5 / 35 as the seed; PID's 2-Hz MSE 0.077 (seed 0.083);
    at 0.3 Hz PETC < OSFC < PID; the MPC sends less than PETC within the servo bound."""
    r = _results("steering_table_4_1")
    for name in ("OSFC", "PID"):
        assert r[name]["triggers_subtasks"] == [30.0, 5.0] and r[name]["triggers"] == 35.0
    assert 0.05 <= r["PID"]["mse_subtasks"][0] <= 0.11
    petc, osfc, pid, mpc = r["PETC σ=0.2"], r["OSFC"], r["PID"], r["MPC"]
    assert petc["mse_subtasks"][1] < osfc["mse_subtasks"][1] < pid["mse_subtasks"][1]
    assert 0.02 <= petc["mse_total"] <= 0.05                 # seed 0.118 (pool): differs, see plant.py
    assert mpc["triggers"] < petc["triggers"] and mpc["bias_violations"] == 0.0
    assert mpc["mse_total"] <= 1.1 * petc["mse_total"]


def test_osfc_eq_4_3_fig_4_1():
    """Fig. 4.1: Eq. 4.3 turns full left first (servo bound) and comes back; no integral action, psi(12 s) 0.6 rad."""
    sc = load(PROBLEMS / "steering_osfc_eq_4_3.toml")
    tr = sc.run(0, 0, 0)
    u, psi, t = np.asarray(tr.u), np.asarray(tr.psi), np.asarray(tr.t)
    assert np.all(u[t < 1.5] == -0.5)
    assert abs(u[np.searchsorted(t, 6.0)]) < 0.15
    assert 0.5 <= psi[-1] <= 0.75


def test_mpc_trade_off_point_dominates_petc_on_a_lossy_link():
    """Gilbert-Elliott bursts (mean 4, 28.6 % loss), 8 runs on common random numbers: an input-gap MPC point
    reaches PETC sigma = 0.2's MSE with at least a third fewer transmissions and no servo-bound violation."""
    sc = load(PROBLEMS / "steering_lossy_bursts.toml")
    points = tradeoff_points(sc, petc_sigmas=(0.2,), mpc_floors=(0.01, 0.03, 0.1), rates=(), runs=8)
    petc = points[0]
    best = dominating_point(points, "MPC", petc)
    assert best is not None, points
    assert best.transmissions <= petc.transmissions * 2 / 3 and best.bias_violations == 0.0
    assert petc.bias_violations > 0


def test_dominating_point_logic():
    a = TradeoffPoint("PETC", "sigma", 0.2, 20.0, 0.03, 0.0, 1.0)
    pts = [a, TradeoffPoint("MPC", "floor", 0.1, 5.0, 0.04, 0.0, 0.0),
           TradeoffPoint("MPC", "floor", 0.03, 12.0, 0.029, 0.0, 0.0),
           TradeoffPoint("MPC", "floor", 0.01, 19.0, 0.028, 0.0, 0.0)]
    assert dominating_point(pts, "MPC", a).value == 0.03
    assert dominating_point(pts[:2], "MPC", a) is None


def test_plot_tradeoff_draws_one_line_per_family(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from fishocp.applications.steering.tradeoff import plot_tradeoff

    pts = [TradeoffPoint(f, "k", v, 10.0 * v + i, 0.03 + 0.01 * v, 0.0, 0.0)
           for i, f in enumerate(("PETC", "MPC", "OSFC", "PID")) for v in (0.1, 0.5)]
    ax = plot_tradeoff(pts, title="t")
    assert [line.get_label() for line in ax.get_lines()] == ["PETC", "MPC", "OSFC", "PID"]
    ax.figure.savefig(tmp_path / "tradeoff.png")
    assert (tmp_path / "tradeoff.png").stat().st_size > 0
