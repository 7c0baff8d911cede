"""SteeringScenario.settings(): the cached plant step is the one a fresh build gives, keyed on what defines it.

The RK2 camera step of the plant (Sec. 4.2.3) is built once per plant (``loop.camera_step``); these
tests check that equal scenarios get equal settings and the same step, that every field the
settings depend on changes them (a cache keyed on the wrong thing, or on rounded values, fails
here), that the cached step gives a fresh build's numbers bit for bit, and that runs are the same
with a cold and a warm cache.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import settings as hsettings
from hypothesis import strategies as st

from fishocp.applications.steering import loop
from fishocp.applications.steering.plant import PlantParams, SteeringPlant
from fishocp.applications.steering.scenario import ControllerSpec, SteeringScenario, SubTask
from fishocp.models.fish2d import Damping, Fish2D
from fishocp.sim.channels import ChannelSpec
from fishocp.sim.integrators import Method, step_function
from fishocp.sim.sensors import PositionNoise

BASE = SteeringScenario(controllers=(ControllerSpec(kind="petc"),), schedule=(SubTask(math.pi / 4, 4.0),),
                        straight=2.0, steady_after=1.0)
X0 = np.array([0.1, 0.2, -0.05, 0.03, 0.4, 0.1])
U0 = np.array([2.0, 0.3])


def _bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.int64)


def _fresh_step(problem: SteeringScenario):
    s = problem.settings()
    return step_function(Fish2D(problem.fish_plant.params()), 1.0 / s.camera_rate, Method.RK2, s.substeps)


def _fingerprint(problem: SteeringScenario) -> tuple:
    """Everything the runs take from settings(): the fields as text (exact), the plant's parameters, the step's output."""
    s = problem.settings()
    fields = tuple((f.name, repr(getattr(s, f.name))) for f in dataclasses.fields(s) if f.name not in ("model", "_step"))
    return fields, repr(s.model.params), tuple(_bits(s._step(X0, U0)).ravel().tolist())


def test_equal_scenarios_have_equal_settings_and_share_the_step():
    a, b = BASE, BASE.replace(runs=3, seed=7, steady_after=2.0, settle_band=0.2)   # fields the settings do not use
    assert _fingerprint(a) == _fingerprint(b)
    assert a.settings()._step is b.settings()._step
    assert a.settings().model.params == b.settings().model.params
    assert a.settings().model is not b.settings().model                              # a fresh model per call
    twin = SteeringScenario(controllers=(ControllerSpec(kind="pid"),), schedule=(SubTask(math.pi / 4, 4.0),),
                            straight=2.0, steady_after=1.0)                           # built apart
    assert _fingerprint(twin) == _fingerprint(a)


VARIANTS = {
    "frequency": {"frequency": 2.5},
    "bias_max": {"bias_max": 0.4},
    "sample_time": {"sample_time": 1.0},
    "camera_rate": {"camera_rate": 20.0},
    "position_noise": {"position_noise": 0.01},
    "noise_law": {"position_noise": PositionNoise(law="uniform", bound=0.02)},
    "heading_lag": {"heading_lag": 7},
    "heading_hold_sigmas": {"heading_hold_sigmas": 3.0},
    "heading_hold": {"heading_hold": "start"},
    "plant.u_bar": {"plant": SteeringPlant(u_bar=0.2)},
    "plant.u_bar last digit": {"plant": SteeringPlant(u_bar=float(np.nextafter(0.175, 1.0)))},
    "plant.r_bar": {"plant": SteeringPlant(r_bar=0.2)},
    "plant.damping": {"plant": SteeringPlant(damping=Damping.QUADRATIC)},
    "plant.printed_signs": {"plant": SteeringPlant(printed_signs=True)},
    "plant.preset": {"plant": SteeringPlant(preset=PlantParams.SEED_CALIBRATED)},
    "params": {"params": PlantParams.SEED},
}
PLANT_CHANGES = {k for k in VARIANTS if k.startswith(("plant", "params", "camera_rate"))}


@pytest.mark.parametrize("name", list(VARIANTS))
def test_every_field_the_settings_use_changes_them(name):
    variant = BASE.replace(**VARIANTS[name])
    assert _fingerprint(variant) != _fingerprint(BASE)
    step = variant.settings()._step
    assert np.array_equal(_bits(step(X0, U0)), _bits(_fresh_step(variant)(X0, U0)))   # the right cached step
    if name in PLANT_CHANGES:
        assert step is not BASE.settings()._step
    if name != "plant.u_bar last digit":  # one ulp of u_bar may not show in one step
        same_step = name not in PLANT_CHANGES
        assert (_fingerprint(variant)[2] == _fingerprint(BASE)[2]) == same_step


def test_the_cache_tells_what_equality_does_not():
    """``-0.0 == 0.0`` and ``2 == 2.0``: the settings keep what the scenario was given."""
    neg = BASE.replace(heading_hold_sigmas=-0.0).settings()
    pos = BASE.replace(heading_hold_sigmas=0.0).settings()
    assert math.copysign(1.0, neg.heading_hold_sigmas) == -1.0 and math.copysign(1.0, pos.heading_hold_sigmas) == 1.0
    assert type(BASE.replace(frequency=2).settings().frequency) is int
    assert type(BASE.replace(frequency=2.0).settings().frequency) is float
    assert loop.camera_step(Fish2D(SteeringPlant(u_bar=0.175).params()), 0.1, 2) is not \
        loop.camera_step(Fish2D(SteeringPlant(u_bar=float(np.nextafter(0.175, 1.0))).params()), 0.1, 2)
    assert loop.camera_step(Fish2D(SteeringPlant().params()), 0.1, 2) is not \
        loop.camera_step(Fish2D(SteeringPlant().params()), float(np.nextafter(0.1, 1.0)), 2)
    assert loop.camera_step(Fish2D(SteeringPlant().params()), 0.1, 2) is not \
        loop.camera_step(Fish2D(SteeringPlant().params()), 0.1, 3)


def test_other_models_are_not_cached():
    class Twin(Fish2D):
        pass

    params = SteeringPlant().params()
    assert loop.camera_step(Twin(params), 0.1, 2) is not loop.camera_step(Twin(params), 0.1, 2)


@hsettings(max_examples=15, deadline=None)
@given(u_bar=st.floats(0.05, 0.5), r_bar=st.floats(0.05, 0.5), camera_rate=st.sampled_from([4.0, 10.0, 20.0]),
       damping=st.sampled_from(list(Damping)))
def test_cached_step_is_a_fresh_build_bit_for_bit(u_bar, r_bar, camera_rate, damping):
    problem = BASE.replace(plant=SteeringPlant(u_bar=u_bar, r_bar=r_bar, damping=damping), camera_rate=camera_rate)
    problem.settings()                                         # fill the cache
    cached = problem.settings()._step
    assert np.array_equal(_bits(cached(X0, U0)), _bits(_fresh_step(problem)(X0, U0)))


def test_runs_are_the_same_with_a_cold_and_a_warm_cache(monkeypatch):
    problem = BASE.replace(channels=(ChannelSpec("lossy", rate=2.0, loss=0.2),), runs=3)
    monkeypatch.setattr(loop, "_STEPS", {})
    cold = problem.simulate()
    assert len(loop._STEPS) == 1
    warm = problem.simulate()
    for key in ("mse_total", "triggers", "transmissions", "max_abs_bias"):
        assert _bits(cold.results[0][key]) == _bits(warm.results[0][key])
    monkeypatch.setattr(loop, "_STEPS", {})
    assert problem.run(run=1).psi.tobytes() == problem.run(run=1).psi.tobytes()
