"""The batched closed loop: run r of a batch equals run r of run_loop to 1e-12 (observed: bit for bit)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fishocp.applications.steering.batch_loop import plant_kernel, run_loop_batch
from fishocp.applications.steering.batch_metrics import batch_metrics, metrics_of_run
from fishocp.applications.steering.loop import LoopSettings, SubTaskWindow, run_loop
from fishocp.applications.steering.metrics import run_metrics
from fishocp.applications.steering.scenario import ControllerSpec, SteeringScenario, SubTask
from fishocp.control.mpc.loop import EventTriggeredMPCLoop
from fishocp.io.problem_files import load
from fishocp.models.fish2d import Damping, Fish2D, Fish2DParams
from fishocp.sim.channels import ChannelSpec, GilbertElliott
from fishocp.sim.exact import ieee_remainder, row_dot, row_matvec, row_norm

TOL = 1e-12
FIELDS = ("t", "psi", "psi_meas", "psi_d", "u_cmd", "u", "sent", "received", "event", "subtask", "mirror_gap", "xy")

CHANNELS = {
    "perfect": ChannelSpec("perfect"),
    "ccr_2hz": ChannelSpec("CCR 2 Hz", rate=2.0),
    "rcr_0p3hz": ChannelSpec("RCR 0.3 Hz", rate=0.3),
    "bernoulli": ChannelSpec("Bernoulli 0.3", loss=0.3),
    "gilbert_elliott": ChannelSpec("GE bursts", burst=GilbertElliott(p_good_bad=0.1, p_bad_good=0.3, loss_good=0.05)),
    "delay": ChannelSpec("delay 1 s", delay=1.0),
    "composite": ChannelSpec("all", rate=1.0, loss=0.1, burst=GilbertElliott(), delay=0.5),
}
# two sub-tasks with a rate change: slots, sessions, in-flight packets and controllers restart
SCENARIO = SteeringScenario(controllers=(ControllerSpec(kind="petc"),), straight=2.0,
                            schedule=(SubTask(math.pi / 4, 8.0), SubTask(math.pi / 2, 6.0, rate=0.5)))


def max_diff(a_trace, b_trace) -> float:
    worst = 0.0
    for f in FIELDS:
        a, b = np.asarray(getattr(a_trace, f), float), np.asarray(getattr(b_trace, f), float)
        assert a.shape == b.shape, f
        assert np.array_equal(np.isnan(a), np.isnan(b)), f
        if a.size and np.isfinite(a).any():
            worst = max(worst, float(np.nanmax(np.abs(a - b))))
    return worst


def compare(make, settings, windows, channel, seeds) -> float:
    bt = run_loop_batch(make, settings, windows, channel, [np.random.default_rng(s) for s in seeds], record_xy=True)
    worst = 0.0
    for r, s in enumerate(seeds):
        tr = run_loop(make(), settings, windows, channel, np.random.default_rng(s))
        worst = max(worst, max_diff(tr, bt.run(r)))
        for key, v in tr.extras.items():
            if key != "median_solve_time":  # a timing
                assert bt.run(r).extras[key] == v
    return worst


@pytest.mark.parametrize("channel", list(CHANNELS))
@pytest.mark.parametrize("kind", ["petc", "osfc", "pid", "ahc"])
def test_batch_equals_per_run_loop(kind, channel):
    worst = compare(ControllerSpec(kind=kind).factory(), SCENARIO.settings(), SCENARIO.windows(), CHANNELS[channel],
                    [[7, 3, r] for r in range(2)])
    assert worst <= TOL


@pytest.mark.parametrize("trigger,channel", [("state_error", "composite"), ("cost_rise", "bernoulli"),
                                             ("periodic", "ccr_2hz")])
def test_mpc_batch_equals_per_run_loop(trigger, channel):
    """The MPC: batched around a per-run QP on each run's own OSQP workspace."""
    spec = ControllerSpec(kind="mpc", horizon=10, trigger=trigger, rate_max=0.2 if trigger == "cost_rise" else None)
    windows = [SubTaskWindow(2.0, 8.0, math.pi / 4, None), SubTaskWindow(8.0, 12.0, math.pi / 2, 0.5)]
    worst = compare(spec.factory(), SCENARIO.settings(), windows, CHANNELS[channel], [[1, 2, r] for r in range(2)])
    assert worst <= TOL


@pytest.mark.parametrize("spec,channel", [(ControllerSpec(kind="osfc43"), "bernoulli"),
                                          (ControllerSpec(kind="osfc43"), "composite"),
                                          (ControllerSpec(kind="petc", initial_send=True), "rcr_0p3hz"),
                                          (ControllerSpec(kind="petc", initial_send=True), "composite")],
                         ids=["osfc43-bernoulli", "osfc43-composite", "petc_initial-rcr", "petc_initial-composite"])
def test_batch_equals_per_run_loop_new_kinds(spec, channel):
    """The Eq. 4.3 OSFC and the PETC with the initial send of Sec. 4.2.1 have exact batched twins."""
    worst = compare(spec.factory(), SCENARIO.settings(), SCENARIO.windows(), CHANNELS[channel],
                    [[5, 1, r] for r in range(2)])
    assert worst <= TOL


@pytest.mark.parametrize("channel", ["delay", "gilbert_elliott", "composite"])
def test_mpc_input_gap_batch_equals_per_run_loop(channel):
    """The input-gap MPC (roll-out of the robot's mirror, delay compensation, in-flight plans) batched."""
    spec = ControllerSpec(kind="mpc", horizon=10, trigger="input_gap", floor=0.02)
    windows = [SubTaskWindow(2.0, 8.0, math.pi / 4, None), SubTaskWindow(8.0, 12.0, math.pi / 2, 0.5)]
    worst = compare(spec.factory(), SCENARIO.settings(), windows, CHANNELS[channel], [[4, 2, r] for r in range(2)])
    assert worst <= TOL


def test_mpc_lqr_cost_falls_back_to_per_run_step():
    spec = ControllerSpec(kind="mpc", horizon=8)
    problem = spec.mpc()
    from dataclasses import replace

    lqr = replace(problem, cost="lqr").compile()

    def make():
        return EventTriggeredMPCLoop(lqr.fresh(), spec.gains())

    windows = [SubTaskWindow(2.0, 6.0, math.pi / 4, None)]
    assert compare(make, SCENARIO.settings(), windows, CHANNELS["ccr_2hz"], [[0, 0, r] for r in range(2)]) <= TOL


def test_mpc_runs_of_simulate_are_independent():
    """Each run of simulate() gets a fresh OSQP workspace: run r equals SteeringScenario.run(r) alone."""
    p = SteeringScenario(controllers=(ControllerSpec(kind="mpc", horizon=10, rate_max=0.1),), straight=2.0,
                         schedule=(SubTask(math.pi / 4, 4.0),))        # the rate bound is active: OSQP iterates
    spec = p.controllers[0]
    make = spec.factory()
    settings, windows = p.settings(), p.windows()
    runs = [run_loop(make(), settings, windows, p.channels[0], np.random.default_rng([p.seed, 0, r])) for r in range(2)]
    assert max_diff(p.run(run=1), runs[1]) == 0.0
    # one workspace for both runs (what simulate() did before): run 1 starts from run 0's last solve
    compiled = spec.mpc().compile()
    shared = [run_loop(EventTriggeredMPCLoop(compiled, spec.gains()), settings, windows, p.channels[0],
                       np.random.default_rng([p.seed, 0, r])) for r in range(2)]
    assert max_diff(p.run(run=1), shared[1]) > 1e-7


PLANTS = {
    "linear_damping": Fish2DParams.seed_calibrated().replace(damping=Damping.LINEAR),
    "munk_seed": Fish2DParams.seed().replace(munk_moment=True),
}


@pytest.mark.parametrize("plant", list(PLANTS))
def test_generic_plant_and_sensing(plant):
    """Other plant parameters, camera rate, lag beyond one controller sample, sub-steps, servo bound."""
    lag = 12 if plant == "linear_damping" else 7      # 12 > 10 camera samples per controller sample
    settings = LoopSettings(model=Fish2D(PLANTS[plant]), frequency=2.5, bias_max=0.4, camera_rate=20.0,
                            position_noise=0.01, heading_lag=lag, substeps=3)
    windows = [SubTaskWindow(2.0, 8.0, -0.6, None), SubTaskWindow(8.0, 12.0, 0.3, 1.0)]
    channel = ChannelSpec("mixed", rate=2.0, loss=0.2, delay=0.5)
    for kind in ("petc", "pid"):
        worst = compare(ControllerSpec(kind=kind, sigma=0.1).factory(), settings, windows, channel,
                        [[0, 0, r] for r in range(2)])
        assert worst <= TOL


def test_plant_kernel_bitwise_against_casadi():
    for params in (Fish2DParams.seed_calibrated(), *PLANTS.values()):
        settings = LoopSettings(model=Fish2D(params))
        step = settings.plant_step()
        kern = plant_kernel(settings)
        rng = np.random.default_rng(0)
        R = 32
        X = np.array([rng.uniform(-1, 1, R), rng.uniform(0, 0.3, R), rng.uniform(-1, 1, R),
                      rng.uniform(-0.05, 0.05, R), rng.uniform(-7, 7, R), rng.uniform(-0.6, 0.6, R)])
        u = rng.uniform(-0.5, 0.5, R)
        got = np.array(kern.run(list(X), [np.full(R, 2.0), u], settings.camera_per_sample))  # (per, 6, R)
        for r in range(R):
            ref = np.asarray(step(X[:, r], np.array([2.0, u[r]])))
            assert np.array_equal(got[:, :, r].T, ref)


def test_plant_kernel_exact_for_transcendental_ops():
    """exp, log, tan, atan, asin, acos, sinh, cosh, tanh, atan2, pow go through CasADi and stay exact."""
    import casadi as ca

    from fishocp.sim.kernel import compile_kernel

    x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    f = ca.vertcat(ca.exp(-x[1] ** 2) * ca.tanh(u[0]) + ca.log(1 + x[0] ** 2) * ca.asin(0.5 * ca.tanh(x[2])),
                   ca.atan2(x[2], x[0]) + ca.fabs(x[1]) ** 1.7 + ca.fabs(x[0]) ** u[1] + ca.acos(0.3 * ca.cos(x[1])),
                   ca.sinh(0.1 * x[0]) * ca.cosh(0.2 * x[2]) + ca.tan(0.1 * x[1]) + ca.atan(x[2] * u[1]))
    step = ca.Function("step", [x, u], [x + 0.01 * f])
    kern = compile_kernel(step)
    rng = np.random.default_rng(3)
    R = 2000
    X = rng.uniform(-2, 2, (3, R))
    U = np.vstack([rng.uniform(-1, 1, R), rng.uniform(0.5, 2, R)])
    got = np.array(kern.run(list(X), list(U), 4))            # (4, 3, R)
    ref = np.asarray(step.mapaccum(4).map(R)(X, np.repeat(U, 4, axis=1))).reshape(3, R, 4)
    assert np.array_equal(got.transpose(1, 2, 0), ref)


def test_kernel_refuses_mx_functions():
    import casadi as ca

    from fishocp import ProblemError
    from fishocp.sim.kernel import compile_kernel

    x, u = ca.MX.sym("x", 2), ca.MX.sym("u", 1)
    with pytest.raises(ProblemError, match="SX"):
        compile_kernel(ca.Function("f", [x, u], [x * u]))


def test_exact_helpers():
    rng = np.random.default_rng(5)
    Z = rng.standard_normal((3000, 3)) * rng.uniform(1e-3, 10, (3000, 1))
    A = np.array(((2.832, -1.335, 0.8381), (2.0, 0.0, 0.0), (0.0, 0.5, 0.0)))
    v = np.array((-0.1232, 0.05285, 0.0))
    assert np.array_equal(row_dot(Z, v), np.array([float(v @ z) for z in Z]))
    assert np.array_equal(row_matvec(A, Z), np.array([A @ z for z in Z]))
    assert np.array_equal(row_norm(Z), np.array([np.linalg.norm(z) for z in Z]))
    x = np.concatenate([rng.uniform(-40, 40, 5000), np.arange(-9, 10) * math.pi, [0.0, -0.0]])
    x = np.concatenate([x, np.nextafter(x, np.inf), np.nextafter(x, -np.inf)])
    got = ieee_remainder(x, 2 * math.pi)
    ref = np.array([math.remainder(t, 2 * math.pi) for t in x])
    assert np.array_equal(got.view(np.int64), ref.view(np.int64))


def test_fast_generators_equal_default_rng():
    from numpy.random import SeedSequence

    from fishocp.sim.rng import generators, seed_words

    for prefix in ([0, 0], [3, 1], [2**40 + 5, 2], []):
        rs = list(range(100)) + [2**32 - 1, 65536]
        ref = np.array([SeedSequence([*prefix, r]).generate_state(4, np.uint64) for r in rs])
        assert np.array_equal(seed_words(prefix, rs), ref)
        for g, r in zip(generators(prefix, rs[:20]), rs):
            d = np.random.default_rng([*prefix, r])
            assert g.bit_generator.state == d.bit_generator.state
            assert np.array_equal(g.standard_normal(7), d.standard_normal(7)) and g.random() == d.random()


@pytest.mark.parametrize("channel", ["ccr_2hz", "gilbert_elliott"])
def test_metrics_equal_run_metrics(channel):
    settings, windows = SCENARIO.settings(), SCENARIO.windows()
    make = ControllerSpec(kind="petc").factory()
    seeds = [[0, 1, r] for r in range(3)]
    bt = run_loop_batch(make, settings, windows, CHANNELS[channel], [np.random.default_rng(s) for s in seeds])
    m = batch_metrics(bt, 2, 0.5, 0.5, 5.0, 0.15)
    for r, s in enumerate(seeds):
        tr = run_loop(make(), settings, windows, CHANNELS[channel], np.random.default_rng(s))
        assert repr(metrics_of_run(m, r)) == repr(run_metrics(tr, 2, 0.5, 0.5, 5.0, 0.15))  # nan-aware equality


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def test_simulate_engines_agree(root):
    """simulate(engine='batch') == simulate(engine='loop'): Table 4.1 (every controller incl. MPC) + a bursty channel."""
    p = load(root / "problems" / "steering_table_4_1.toml")
    p = p.replace(schedule=(SubTask(math.pi / 4, 6.0, rate=2.0), SubTask(math.pi / 2, 6.0, rate=0.3)),
                  steady_after=2.0,
                  channels=p.channels + (ChannelSpec("bursty", burst=GilbertElliott(), loss=0.1, delay=0.5),))
    a = p.simulate(runs=3, engine="loop")
    b = p.simulate(runs=3, engine="batch")
    for x, y in zip(a.results, b.results):
        for k in x:
            assert _same(x[k], y[k]), (x["controller"], x["channel"], k)
    for key, tr in a.traces["runs"].items():
        assert max_diff(tr, b.traces["runs"][key]) == 0.0


def test_simulate_chunks_do_not_change_runs():
    from fishocp.applications.steering.batch_runs import simulate_entry

    p = SCENARIO
    whole = simulate_entry(p, 0, 0, range(5))
    parts = simulate_entry(p, 0, 0, range(5), chunk=2)
    subset = simulate_entry(p, 0, 0, [3, 4])
    for k, v in whole.metrics.items():
        assert np.array_equal(v, parts.metrics[k], equal_nan=True)
        assert np.array_equal(v[3:], subset.metrics[k], equal_nan=True)


def test_bad_engine():
    from fishocp import ProblemError

    with pytest.raises(ProblemError, match="engine"):
        SCENARIO.simulate(runs=1, engine="gpu")


def test_table_4_1_mpc_number(root):
    """Table 4.1's MPC entry (5 runs, seed plant Eq. 3.29, input-gap trigger): mean steady-state MSE 0.03116892 rad^2.

    Each run gets a fresh OSQP workspace, so the number does not depend on which runs share a process
    (a shared workspace warm-starts each run from the previous run's last solve and moves the 8th digit).
    """
    p = load(root / "problems" / "steering_table_4_1.toml")
    p = p.replace(controllers=tuple(c for c in p.controllers if c.kind.value == "mpc"))
    result = p.simulate().results[0]
    assert result["mse_total"] == pytest.approx(0.03116892, abs=5e-9)
    assert result["triggers"] == pytest.approx(11.4)
    assert result["bias_violations"] == 0.0


class _Recorder:
    """A generator that logs the kind of every value drawn ('n' normal, 'u' uniform), in order."""

    def __init__(self, seed):
        self.g, self.log = np.random.default_rng(seed), []

    def standard_normal(self, size=None, out=None):
        values = self.g.standard_normal(size, out=out) if out is not None else self.g.standard_normal(size)
        self.log += ["n"] * int(np.size(values))
        return values

    def random(self, size=None, out=None):
        values = self.g.random(size, out=out) if out is not None else self.g.random(size)
        self.log += ["u"] * int(np.size(values))
        return values


@pytest.mark.parametrize("channel", ["bernoulli", "gilbert_elliott", "composite"])
def test_lossy_batch_draws_each_run_in_the_per_run_order(channel):
    """Every run's stream, value by value: the batch draws what run_loop draws, in the same order."""
    make = ControllerSpec(kind="petc", sigma=0.1).factory()
    settings, windows = SCENARIO.settings(), SCENARIO.windows()
    batch = [_Recorder([9, 0, r]) for r in range(3)]
    run_loop_batch(make, settings, windows, CHANNELS[channel], batch)
    for r, rec in enumerate(batch):
        alone = _Recorder([9, 0, r])
        run_loop(make(), settings, windows, CHANNELS[channel], alone)
        assert rec.log == alone.log and "u" in rec.log


def test_lossy_batch_with_a_shared_generator_keeps_the_interleaved_order():
    """One generator object for every run: each sending run's loss draw comes right before its own noise."""
    shared = _Recorder(4)
    run_loop_batch(ControllerSpec(kind="pid").factory(), SCENARIO.settings(), SCENARIO.windows(),
                   ChannelSpec("lossy", rate=2.0, loss=0.3), [shared, shared])
    text = "".join(shared.log)
    assert "un" in text and "uu" not in text


@pytest.mark.parametrize("channel", ["bernoulli", "composite"])
def test_uniform_noise_over_a_lossy_channel(channel):
    from fishocp.sim.sensors import PositionNoise

    settings = LoopSettings(model=Fish2D(Fish2DParams.seed_eq_3_29()), position_noise=PositionNoise(law="uniform",
                                                                                                    bound=0.02))
    assert compare(ControllerSpec(kind="petc").factory(), settings, SCENARIO.windows(), CHANNELS[channel],
                   [[5, 1, r] for r in range(2)]) <= TOL


def test_plant_kernels_are_cached_per_plant_and_bounded(monkeypatch):
    import fishocp.applications.steering.batch_loop as bl

    monkeypatch.setattr(bl, "_KERNELS", {})
    monkeypatch.setattr(bl, "_KERNELS_LIMIT", 2)
    plants = [Fish2DParams.seed_eq_3_29().replace(u_bar=u) for u in (0.15, 0.175, float(np.nextafter(0.175, 1)))]
    kernels = [plant_kernel(LoopSettings(model=Fish2D(p))) for p in plants]
    assert len(bl._KERNELS) <= 2 and len({id(k) for k in kernels}) == 3     # the last ulp is another plant
    assert plant_kernel(LoopSettings(model=Fish2D(plants[2]))) is kernels[2]
    x = [np.full(3, v) for v in (0.0, 0.1, 0.0, 0.01, 0.3, 0.05)]
    for p, k in zip(plants, kernels):
        step = LoopSettings(model=Fish2D(p))._step
        out = np.asarray(step(np.array([v[0] for v in x]), np.array([2.0, 0.2])))
        assert np.array_equal(np.array([s[0] for s in k.run(x, [np.full(3, 2.0), np.full(3, 0.2)], 1)[-1]]), out.ravel())
