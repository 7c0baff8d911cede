"""Designed loops as python-control I/O systems: names, interconnection, time-varying Kalman, sampling, figures."""
from __future__ import annotations

import json
from pathlib import Path

import control
import matplotlib
import numpy as np
import pytest
import scipy.linalg

matplotlib.use("Agg")

from fishocp.core.errors import ProblemError  # noqa: E402
from fishocp.io.problem_files import load  # noqa: E402
from fishocp.methods.lti.certificates import certify  # noqa: E402
from fishocp.methods.lti.model import LTIModel  # noqa: E402
from fishocp.problems.gains import (  # noqa: E402
    LQR,
    ContinuousPoles,
    Discretisation,
    GainAnalysis,
    GainSynthesis,
    Poles,
    TimeVaryingKalman,
)

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def named_plant(dt=0.0):
    """A two-state heading plant with named signals (continuous, or sampled at dt)."""
    sys = control.ss([[0.0, 1.0], [0.0, -0.5]], [[0.0], [0.8]], [[1.0, 0.0]], [[0.0]], name="fish",
                     states=["psi", "r"], inputs=["delta"], outputs=["heading"])
    return sys if dt == 0 else control.c2d(sys, dt)


@pytest.fixture(scope="module")
def bcd_lqr():
    return load(PROBLEMS / "gains_bcd_lqr_5m.toml").solve()


@pytest.fixture(scope="module")
def bcd_poles():
    return load(PROBLEMS / "gains_bcd_poles_5m.toml").solve()


@pytest.mark.parametrize("dt", [0.0, 0.25])
@pytest.mark.parametrize("integral", [False, True])
def test_signal_names_end_to_end(dt, integral):
    """The model's names reach every system; input_output_response runs the closed loop and agrees with
    a simulation of the plain closed-loop matrices."""
    fb = ContinuousPoles([-1.0, -1.5] + ([-2.0] if integral else []))
    sol = GainSynthesis(model=named_plant(dt), feedback=fb, observer=ContinuousPoles([-3.0, -4.0]),
                        integral=integral, reference_gain=not integral, name="hdg").solve()
    assert sol.ok and sol.model.states == ("psi", "r")
    est, ctrl, loop = sol.estimator(), sol.controller(), sol.closed_loop()
    assert list(est.input_labels) == ["heading", "delta"] and list(est.output_labels) == ["psi_hat", "r_hat"]
    assert list(ctrl.output_labels) == ["delta"] and "psi_hat" in ctrl.input_labels
    assert list(loop.input_labels) == ["heading_ref"] and list(loop.output_labels) == ["heading", "delta"]
    if integral:
        assert "heading_int" in ctrl.state_labels and "heading" in ctrl.input_labels
    else:
        assert ctrl.name == "hdg_controller"  # control.create_statefbk_iosystem's controller
    t = np.arange(0, 8.0, 0.25)
    tight = {} if dt else dict(solve_ivp_kwargs=dict(rtol=1e-11, atol=1e-12))  # the ODE solver's error, not ours
    io = control.input_output_response(loop, t, np.ones_like(t), **tight)
    m = sol.closed_loop_matrices()
    ref = control.forced_response(control.ss(m.A, m.B, m.C, m.D, dt), t, np.ones_like(t))
    np.testing.assert_allclose(io.outputs, ref.outputs, atol=1e-8 if dt == 0 else 1e-12)
    assert abs(io.outputs[0, -1] - 1.0) < 0.05  # tracks the heading reference


@pytest.mark.parametrize("path", ["gains_osfc_seed.toml", "gains_petc_seed.toml", "gains_bcd_lqr_5m.toml",
                                  "gains_bcd_poles_5m.toml"])
def test_interconnect_equals_plain_matrices(path):
    """control.interconnect of plant, estimator and controller gives the closed loop of the plain
    construction (states [x, x̂, q]) to rounding, for the seed's designs and the BCD files."""
    sol = load(PROBLEMS / path).solve()
    loop, m = sol.closed_loop(), sol.closed_loop_matrices()
    for name in "ABCD":
        np.testing.assert_allclose(np.asarray(getattr(loop, name)), getattr(m, name), rtol=1e-12, atol=1e-12)


def test_time_varying_kalman_matches_python_control_discrete():
    """stochsys test_estimator_iosys: drss(4, 2, 2), dlqr K, P0 = I: fishocp's time-varying design builds
    python-control's estimator, its closed loop linearises to python-control's, and the gain schedule is
    the estimator's own covariance trajectory."""
    rng = np.random.default_rng(4)
    A = np.diag(rng.uniform(-0.8, 0.8, 4)) + 0.1 * rng.standard_normal((4, 4))
    sys = control.ss(A, rng.standard_normal((4, 2)), rng.standard_normal((2, 4)), np.zeros((2, 2)), 0.1)
    K, _, _ = control.dlqr(sys, np.eye(4), np.eye(2))
    spec = TimeVaryingKalman(W=np.eye(2), V=np.eye(2), noise="input", P0=np.eye(4), horizon=2.0)
    sol = GainSynthesis(model=sys, feedback=LQR(Q=np.eye(4), R=np.eye(2)), observer=spec).solve()
    assert sol.ok and sol.observer_method == "time-varying dlqe"
    np.testing.assert_allclose(sol.gain, K, rtol=1e-10)
    estim = control.create_estimator_iosystem(sys, np.eye(2), np.eye(2), np.eye(4))
    _, clsys = control.create_statefbk_iosystem(sys, K, estimator=estim)
    mine = sol.closed_loop().linearize(0, 0)
    ref = clsys.linearize(0, 0)  # inputs xd (4), ud (2); fishocp's additive input v is python-control's ud
    np.testing.assert_allclose(mine.A, ref.A, atol=1e-12)
    np.testing.assert_allclose(mine.C, ref.C, atol=1e-12)
    np.testing.assert_allclose(mine.B, ref.B[:, 4:], atol=1e-12)
    np.testing.assert_allclose(mine.D, ref.D[:, 4:], atol=1e-12)
    schedule = sol.kalman_schedule
    assert schedule.gains.shape == (21, 4, 2)
    run = control.input_output_response(sol.estimator(), schedule.times, np.zeros((4, 21)),
                                        X0=np.concatenate([np.zeros(4), np.eye(4).ravel()]))
    P_run = np.asarray(run.states)[4:].T.reshape(-1, 4, 4)
    np.testing.assert_allclose(P_run, schedule.covariances, rtol=1e-12, atol=1e-12)
    L_ss, P_ss, _ = control.dlqe(sys, np.eye(2), np.eye(2))
    np.testing.assert_allclose(sol.L, L_ss, rtol=1e-10)


@pytest.mark.parametrize("sys_args", [
    ([[-1.0]], [[1.0]], [[1.0]], 0),
    ([[-1.0, 0.1], [0.0, -2.0]], [[0.0], [1.0]], [[1.0, 0.0]], 0),
    ([[-1.0, 0.1, 0.1], [0.0, -2.0, 0.0], [0.1, 0.0, -3.0]], [[1.0, 0.0], [0.0, 0.1], [0.0, 1.0]],
     [[1.0, 0.0, 0.1], [0.0, 1.0, 0.1]], 0),
])
def test_time_varying_kalman_continuous(sys_args):
    """stochsys test_estimator_iosys_ctime systems: the Riccati ODE schedule equals the covariance that
    python-control's continuous filter integrates (input_output_response), and tends to lqe's P."""
    sys = control.ss(*sys_args)
    n, m = sys.nstates, sys.ninputs
    T = 10 * np.log(1e-2) / np.max(sys.poles().real)
    spec = TimeVaryingKalman(W=np.eye(m), V=np.eye(sys.noutputs), noise="input", P0=np.eye(n), horizon=T, points=200)
    sol = GainSynthesis(model=sys, feedback=LQR(Q=1.0, R=1.0), observer=spec).solve()
    schedule = sol.kalman_schedule
    run = control.input_output_response(sol.estimator(), schedule.times, np.zeros((sys.noutputs + m, 200)),
                                        X0=np.concatenate([np.zeros(n), np.eye(n).ravel()]),
                                        solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
    P_run = np.asarray(run.states)[n:].T.reshape(-1, n, n)
    np.testing.assert_allclose(schedule.covariances, P_run, rtol=1e-6, atol=1e-9)
    _, P_ss, _ = control.lqe(sys, np.eye(m), np.eye(sys.noutputs))
    np.testing.assert_allclose(schedule.covariances[-1], P_ss, rtol=1e-3, atol=1e-6)
    assert schedule.convergence < 1e-3


def test_time_varying_kalman_rules():
    with pytest.raises(ProblemError, match="`observer.horizon` = 1.05 must be a whole multiple of the sample time"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.5, 0.4, 0.3]),
                      observer=TimeVaryingKalman(W=1.0, V=1.0, horizon=1.05))
    with pytest.raises(ProblemError, match="`observer.P0` must be symmetric positive semidefinite"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.5, 0.4, 0.3]),
                      observer=TimeVaryingKalman(W=1.0, V=1.0, P0=[[-1.0, 0, 0], [0, 1, 0], [0, 0, 1]], horizon=1.0))
    with pytest.raises(ProblemError, match="`discretise` needs a steady-state observer"):
        GainSynthesis(model=named_plant(), feedback=ContinuousPoles([-1.0, -2.0]),
                      observer=TimeVaryingKalman(W=1.0, V=1.0, horizon=1.0), discretise=Discretisation(dt=0.1))


def test_zoh_sampling_of_state_feedback_is_exact():
    """Without an observer, the zoh-sampled loop is Φ - Γ K with Φ, Γ from the matrix exponential, and the
    sampled integrator has the seed's form with H_d = T H (Eq. 4.5-4.7); ε of Eq. 4.13 is that of the
    sampled gains."""
    T = 0.2
    sol = GainSynthesis(model=named_plant(), feedback=ContinuousPoles([-1.0, -1.5, -2.0]), integral=True,
                        discretise=Discretisation(dt=T)).solve()
    assert sol.ok and sol.discretised is not None
    A, B, C, _ = sol.model.matrices()
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 3))]]) * T)
    Phi, Gam = E[:2, :2], E[:2, 2:]
    np.testing.assert_allclose(sol.discretised.H, T * sol.H, rtol=1e-12)
    Lam = np.block([[Phi - Gam @ sol.gain, Gam @ sol.discretised.H], [C, np.eye(1)]])
    np.testing.assert_allclose(np.sort_complex(sol.discretised.loop_poles), np.sort_complex(np.linalg.eigvals(Lam)),
                               atol=1e-10)
    direct = certify(sol.discretised.model, sol.gain, None, sol.discretised.H, None)
    assert sol.discretised.sigma_bound == pytest.approx(direct.lyapunov.sigma_bound, rel=1e-12)
    assert sol.discretised.model.states == ("psi", "r") and sol.discretised.model.dt == T
    assert sol.residuals().sampled_lyapunov_residual < 1e-12


def test_bcd_designs_sampled_at_nmpc_interval(bcd_lqr, bcd_poles):
    """The BCD files: continuous LQR + Kalman and pole placement + integral action on the linearisation at
    5 m, both stable in continuous time and after sampling at 0.2 s, with every certificate present."""
    for sol in (bcd_lqr, bcd_poles):
        assert sol.ok and sol.stable and sol.continuous
        cert = sol.certificates
        assert cert.spectral_abscissa < 0 and cert.lyapunov.method == "lyap" and cert.lyapunov.residual < 1e-12
        assert np.isfinite(cert.h2_norm) and cert.margins is not None and cert.margins.stability_margin > 0.25
        disc = sol.discretised
        assert disc.dt == 0.2 and disc.stable and disc.spectral_radius < 0.97 and disc.lyapunov_residual < 1e-12
        assert list(disc.systems.closed_loop.output_labels) == ["depth", "gas_rate_ml_s"]
    assert np.all(bcd_lqr.closed_loop_poles.real < -0.19)
    np.testing.assert_allclose(np.sort_complex(bcd_poles.closed_loop_poles),
                               np.sort_complex([-0.4 + 0.2j, -0.4 - 0.2j, -1.5, -2.0]), atol=1e-8)
    # the open loop has the unstable pole +sqrt(c2 / P) of Eq. 5.18
    assert np.max(np.linalg.eigvals(np.array(bcd_lqr.model.A)).real) == pytest.approx(0.79530, abs=1e-5)


def test_sampling_too_slow_is_not_certified(tmp_path):
    from typer.testing import CliRunner

    from fishocp.cli.app import app

    problem = load(PROBLEMS / "gains_bcd_lqr_5m.toml").replace(discretise=Discretisation(dt=2.0))
    sol = problem.solve()
    assert sol.status.value == "not_certified" and "the sampled loop is unstable, spectral radius 4.86" in sol.message
    assert not sol.stable and sol.certificates.stable  # the continuous design itself is fine
    path = tmp_path / "slow.toml"
    text = (PROBLEMS / "gains_bcd_lqr_5m.toml").read_text().replace("dt = 0.2                     # s", "dt = 2.0  # s")
    path.write_text(text)
    result = CliRunner().invoke(app, ["gains", str(path), "--json"])
    assert result.exit_code == 1 and json.loads(result.stdout)["status"] == "not_certified"


def test_roundtrip_of_continuous_problems(bcd_lqr):
    """to_dict -> from_dict keeps signal names, discretisation and time-varying Kalman specs."""
    problems = [bcd_lqr.problem,
                GainSynthesis(model=named_plant(0.25), feedback=LQR(Q=1.0, R=1.0, N=[[0.0], [0.1]]),
                              observer=TimeVaryingKalman(W=1.0, V=0.1, noise="input", horizon=2.5)),
                GainAnalysis(model=named_plant(), gain_sets=({"name": "a", "K": [1.0, 2.0]},))]
    for problem in problems:
        again = type(problem).from_dict(json.loads(json.dumps(problem.to_dict())))
        assert again == problem
    assert problems[1].model.outputs == ("heading",) and isinstance(problems[1].model, LTIModel)
    report = json.loads(json.dumps(bcd_lqr.to_dict()))
    assert report["time_domain"] == "continuous" and report["spectral_radius"] is None
    assert report["discretised"]["stable"] and report["margins"]["phase_margin_deg"] > 0
    assert report["signals"]["inputs"] == ["gas_rate_ml_s"]


def test_figures(bcd_poles, tmp_path):
    """plot() draws pole maps and step responses; with one axes only the pole map (as `fishocp gains --plot`)."""
    import matplotlib.pyplot as plt

    axes = bcd_poles.plot()
    assert len(axes) == 4  # s-plane map, sampled z-plane map, depth and gas-rate responses
    assert axes[0].get_xlabel().startswith("Re s") and axes[1].get_xlabel() == "Re z"
    depth = axes[2].get_lines()[0].get_ydata()
    assert abs(depth[-1] - 1.0) < 0.02  # unit step on the depth reference, integral action
    axes[0].figure.savefig(tmp_path / "bcd.png")
    plt.close("all")
    _, ax = plt.subplots()
    assert bcd_poles.plot(ax=ax) is ax
    analysis = load(PROBLEMS / "gains_analyse_seed.toml").solve()
    axes = analysis.plot()
    assert len(axes) == 3 + 2 and axes[0].get_xlabel() == "Re z"
    plt.close("all")


def test_codegen_refuses_continuous_design(bcd_lqr, tmp_path):
    """The OSFC C library runs the discrete observer of Eq. 4.2: a continuous design is refused, naming why."""
    import fishocp

    with pytest.raises(ProblemError, match="continuous-time design"):
        fishocp.export_c(bcd_lqr, tmp_path / "bcd")


def test_sampled_design_saves_and_loads(bcd_poles, tmp_path):
    """A sampled continuous design holds only arrays: it saves, loads, and rebuilds its systems."""
    from fishocp.core.solution import load_solution

    again = load_solution(bcd_poles.save(tmp_path / "bcd_poles.npz"))
    np.testing.assert_array_equal(again.K, bcd_poles.K)
    assert again.discretised.spectral_radius == bcd_poles.discretised.spectral_radius
    assert list(again.discretised.systems.closed_loop.input_labels) == ["depth_ref"]
    np.testing.assert_allclose(again.discretised.systems.closed_loop.A, bcd_poles.discretised.systems.closed_loop.A,
                               rtol=0, atol=0)
