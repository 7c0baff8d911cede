"""SteeringIdentification (Sec. 3.4): reproducible bank, sign of the gain, bad input."""
from __future__ import annotations

import numpy as np
import pytest

import fishocp
from fishocp.applications.steering.identification import SteeringIdentification
from fishocp.models.steering import steering_model

SMALL = dict(bank=4, validations=10)


@pytest.fixture(scope="module")
def solution():
    return SteeringIdentification(**SMALL, random_seed=3).solve()


def test_identification_is_reproducible_from_the_seed(solution):
    again = SteeringIdentification(**SMALL, random_seed=3).solve()
    np.testing.assert_array_equal(np.asarray(solution.system.A), np.asarray(again.system.A))
    np.testing.assert_array_equal(solution.bank_mse, again.bank_mse)
    other = SteeringIdentification(**SMALL, random_seed=4).solve()
    assert not np.array_equal(solution.bank_mse, other.bank_mse)


def test_chosen_model_is_the_lowest_mean_mse_and_integrates(solution):
    assert solution.ok
    assert solution.chosen == int(np.argmin(solution.bank_mse))
    poles = np.linalg.eigvals(np.asarray(solution.system.A))
    assert np.min(np.abs(poles - 1)) < 0.02  # the heading integrator of Eq. 3.28
    res = solution.residuals()
    assert res.holdout_mse < 0.05  # rad^2 on fresh 20-s runs (Sec. 3.4 validation length)


def test_gain_sign_agrees_with_eq_3_30(solution):
    """Positive bias -> heading decreases, like the seed's identified Eq. 3.30 / Eq. 4.1."""
    d = solution.to_dict()
    assert d["heading_rate_per_bias"] < 0
    seed = steering_model()
    assert (np.asarray(seed.C) @ np.asarray(seed.B)).item() < 0
    report = solution.problem.report(solution)
    assert report["eq_4_1_heading_rate_per_bias"] < 0
    assert report["holdout_mse_chosen"] < report["holdout_mse_eq_4_1"]


def test_to_dict_is_json_safe(solution):
    import json

    d = json.loads(json.dumps(solution.to_dict()))
    assert d["bank_size"] == 4 and len(d["denominator"]) == 4 and d["dt"] == 0.5


@pytest.mark.parametrize("changes, field", [
    ({"duration": 5.0}, "duration"), ({"frequency": 0.0}, "frequency"), ({"bias_range": 0.7}, "bias_range"),
    ({"noise": float("nan")}, "noise"), ({"bank": 0}, "bank"), ({"hold": 0.33}, "hold"),
    ({"order": 0}, "order"), ({"duration": float("nan")}, "duration"),
])
def test_bad_input_raises_problem_error_naming_field(changes, field):
    with pytest.raises(fishocp.ProblemError, match=field):
        SteeringIdentification(**changes)
