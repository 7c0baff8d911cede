"""SteeringIdentification is ``optimal`` only with its certificate: the chosen model's input excites it (full-rank
block Hankel matrix) and it predicts the validation heading better than the zero model; else ``not_certified``."""
from __future__ import annotations

import json

import numpy as np
import pytest

from fishocp.applications.steering.identification import SteeringIdentification
from fishocp.applications.steering.identification_certificate import (
    EXCITATION_RCOND,
    certify_identification,
    input_excitation,
)
from fishocp.core.status import Status

SMALL = dict(bank=2, validations=4, duration=60.0)


def _integrator_heading(u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A heading that integrates a lagged bias (the shape of Eq. 3.30), plus a little noise."""
    y = np.zeros_like(u)
    rate = np.zeros(u.shape[0])
    for k in range(1, u.shape[1]):
        rate = 0.8 * rate - 0.05 * u[:, k - 1]
        y[:, k] = y[:, k - 1] + rate
    return y + 1e-3 * rng.standard_normal(u.shape)


def _patch_runs(monkeypatch, make_u, heading=_integrator_heading):
    def runs(self, count, duration, rng):
        n = int(round(duration / self.hold))
        u = make_u(rng, count, n)
        return u, heading(u, rng)

    monkeypatch.setattr(SteeringIdentification, "runs", runs)


def test_the_seed_procedure_on_a_small_bank_is_certified():
    sol = SteeringIdentification(bank=2, validations=4).solve()
    cert = json.loads(json.dumps(sol.to_dict()))["certificate"]
    assert sol.status is Status.OPTIMAL and "certified" in sol.message, sol.message
    assert cert["excited"] and cert["predicts"] and cert["hankel_rows"] == 16 and cert["excitation"] > 0.1
    assert cert["validation_mse"] <= 0.5 * cert["zero_model_mse"]


def test_an_input_of_two_sinusoids_does_not_excite_an_order_3_model(monkeypatch):
    """Rank 4 passes MOESP's own check (order + 1) but not the 16-row Hankel of the horizon it used."""
    def two_tones(rng, count, n):
        k = np.arange(n)
        phase = rng.uniform(0, 2 * np.pi, (count, 2, 1))
        return 0.2 * np.sin(0.7 * k + phase[:, 0]) + 0.1 * np.sin(1.9 * k + phase[:, 1])

    _patch_runs(monkeypatch, two_tones)
    sol = SteeringIdentification(**SMALL).solve()
    assert sol.status is Status.NOT_CERTIFIED and not sol.ok and sol.system is not None
    assert "does not excite" in sol.message and sol.certificate.excitation <= EXCITATION_RCOND


def test_a_heading_the_bias_does_not_drive_is_not_predicted(monkeypatch):
    _patch_runs(monkeypatch, lambda rng, count, n: rng.uniform(-0.3, 0.3, (count, n)),
                heading=lambda u, rng: 0.1 * rng.standard_normal(u.shape))
    sol = SteeringIdentification(**SMALL).solve()
    assert sol.status is Status.NOT_CERTIFIED and "does not predict" in sol.message
    assert sol.certificate.validation_mse > 0.5 * sol.certificate.zero_model_mse


def test_a_driven_integrating_heading_is_certified(monkeypatch):
    """The integrator (a pole at 1) is no reason to refuse the model: stability is not the test."""
    _patch_runs(monkeypatch, lambda rng, count, n: rng.uniform(-0.3, 0.3, (count, n)))
    sol = SteeringIdentification(**SMALL).solve()
    assert sol.status is Status.OPTIMAL, sol.message
    assert np.max(np.abs(np.linalg.eigvals(np.asarray(sol.system.A)))) > 0.98


def test_certificate_rules():
    rng = np.random.default_rng(0)
    white = rng.uniform(-1, 1, 200)
    assert input_excitation(white, 16) > 0.1 and input_excitation(np.ones(200), 16) < 1e-12
    y = rng.standard_normal((3, 50))
    base = dict(u=white, horizon=8, singular_values=np.array([1.0, 0.5, 0.1, 0.01]), order=3, y_validation=y)
    assert certify_identification(**base, validation_mse=0.1).status()[0] is Status.OPTIMAL
    assert certify_identification(**base, validation_mse=np.inf).status()[0] is Status.NOT_CERTIFIED
    zero = float(np.mean(y ** 2))
    assert certify_identification(**base, validation_mse=0.5 * zero).status()[0] is Status.OPTIMAL
    assert certify_identification(**base, validation_mse=0.51 * zero).status()[0] is Status.NOT_CERTIFIED
    assert certify_identification(**base, validation_mse=0.1).order_gap == pytest.approx(10.0)

