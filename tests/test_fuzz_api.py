"""Hostile input to the Python API of the generic pieces: only fishocp errors escape, a ProblemError
names the field it is about, and no result says ok/optimal unless its certificate holds.

Each entry point gets a valid call with one argument replaced by a drawn hostile value (wrong types,
NaN/inf, negative/zero/huge sizes, wrong shapes, empty and ragged arrays, complex numbers, strings,
None, booleans, mappings).  The draws are derandomised (the suite's "default" hypothesis profile);
the per-example deadline is generous (a hostile size that makes a call run for tens of seconds is a
finding, a loaded machine is not).  Certificates are checked against independent truths: the
spectral radius of ``A - B K`` from numpy, the Lyapunov inequality, the closed-form minimum time of
the double integrator.  Inputs that once escaped as raw exceptions are listed in ``REGRESSIONS``.
"""
from __future__ import annotations

import dataclasses
import math
import re
import warnings
from datetime import timedelta

import casadi as ca
import control
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import fishocp
from fishocp.core.errors import FishocpError, NoSolution, ProblemError
from fishocp.core.status import Status

FUZZ = settings(max_examples=40, deadline=timedelta(seconds=20), suppress_health_check=[HealthCheck.too_slow])
FEW = settings(max_examples=12, deadline=timedelta(seconds=20), suppress_health_check=[HealthCheck.too_slow])

FIXED = [None, True, False, "abc", "", "free", 0, -1, 1e308, -1e308, 1e-308, math.nan, math.inf, -math.inf, 1j,
         [], [[]], [[1.0, 2.0], [3.0]], [1.0, "x"], [math.nan], [None, None], {"a": 1}, object(), (1.0,),
         np.array([]), np.ones((2, 3)), np.ones((2, 2, 2)), np.array([1j, 2.0]), np.full(2, np.nan),
         np.eye(2) * -1.0, np.int64(-3), np.float32(math.nan), b"bytes", 10**400, np.array(0.0), np.array("x")]


def hostile() -> st.SearchStrategy:
    """Values no argument of the generic API should turn into a traceback."""
    floats = st.floats(allow_nan=True, allow_infinity=True)
    return st.one_of(
        st.sampled_from(FIXED),
        floats,
        st.integers(min_value=-10**30, max_value=10**30),
        st.text(max_size=6),
        st.complex_numbers(allow_nan=True, allow_infinity=True),
        st.lists(st.one_of(floats, st.none(), st.text(max_size=2), st.booleans()), max_size=4),
        st.lists(st.lists(floats, max_size=3), max_size=3),
        hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4), elements=floats),
        st.dictionaries(st.text(max_size=3), floats, max_size=2),
    )


def names_field(message: str, field: str, *, quoted: bool = True) -> bool:
    """Whether a back-quoted name in ``message`` is ``field`` or a path ending/starting with it
    (``quoted=False``: the name anywhere in the message)."""
    for span in re.findall(r"`([^`]*)`", message) if quoted else [message]:
        if re.search(rf"(?<![\w]){re.escape(field)}(?![\w])", span):
            return True
    return False


def call_hostile(call, field: str, *, aliases: tuple[str, ...] = (), quoted: bool = True):
    """Run ``call``; a fishocp error is fine (a ProblemError must name ``field``), anything else fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return call()
        except ProblemError as exc:
            assert any(names_field(str(exc), f, quoted=quoted) for f in (field, *aliases)), \
                f"ProblemError does not name `{field}`: {exc}"
        except FishocpError:
            pass
    return None


# ---------------------------------------------------------------- models the entry points share
def _double_integrator() -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    return ca.Function("f", [x, u], [ca.vertcat(x[1], u)])


F = _double_integrator()
A_D = np.array([[1.0, 0.1], [0.0, 1.0]])
B_D = np.array([[0.005], [0.1]])
DSYS = control.ss(A_D, B_D, np.eye(2), np.zeros((2, 1)), 0.1)


# ---------------------------------------------------------------- fishocp.OCP
OCP_BASE = dict(dynamics=F, x0=[0.0, 0.0], xf=[1.0, 0.0], u_bounds=([-1.0], [1.0]), objective="min_time",
                intervals=10)
OCP_FIELDS = sorted({*OCP_BASE, "x_bounds", "x0_bounds", "xf_bounds", "p_bounds", "parameters", "time_weight", "Q",
                     "R", "reference", "input_reference", "input_rate_weight", "path", "path_bounds", "terminal",
                     "terminal_bounds", "final_time", "time_bounds", "time_guess", "method", "integrator", "steps",
                     "degree", "scheme", "discrete", "dt", "x_scale", "u_scale", "x_offset", "guess", "state_names",
                     "input_names", "parameter_names", "lagrange", "mayer"})
# a bound or weight is reported with the field it belongs to, or the field it needs
OCP_ALIASES = {"reference": ("Q",), "input_reference": ("R",), "path_bounds": ("path",),
               "terminal_bounds": ("terminal",), "x0": ("x_bounds", "x0_bounds"), "xf": ("x_bounds", "xf_bounds"),
               "time_guess": ("time_bounds",), "time_bounds": ("time_guess", "final_time"),
               "final_time": ("time_bounds",), "objective": ("final_time", "lagrange"), "discrete": ("dt",),
               "dt": ("discrete",), "x_bounds": ("x0", "xf"), "x0_bounds": ("x0",), "xf_bounds": ("xf",),
               "u_bounds": ("x0", "xf"), "parameters": ("p_bounds",), "p_bounds": ("parameters",),
               "method": ("discrete",), "dynamics": ("x0", "u_bounds")}


@FUZZ
@given(field=st.sampled_from(OCP_FIELDS), value=hostile())
def test_ocp_constructor(field, value):
    call_hostile(lambda: fishocp.OCP(**{**OCP_BASE, field: value}), field, aliases=OCP_ALIASES.get(field, ()))


OCP_GOOD = fishocp.OCP(**OCP_BASE)


@FEW
@given(field=st.sampled_from(["intervals", "max_iter", "tol", "refine", "solver_options"]), value=hostile())
def test_ocp_solve_options(field, value):
    sol = call_hostile(lambda: OCP_GOOD.solve("ipopt", **{field: value}), field)
    if sol is not None and sol.ok:
        assert sol.residuals().ok(1e-5), sol.residuals()


# ---------------------------------------------------------------- NonlinearMPC
NMPC_BASE = dict(dynamics=F, dt=0.1, horizon=4, Q=np.eye(2), R=[[1.0]], u_bounds=(-1.0, 1.0), max_iter=30)
NMPC_FIELDS = sorted({*NMPC_BASE, "P", "R_rate", "x_bounds", "soft_x_bounds", "soft_weight", "x_scale", "u_scale",
                      "steps", "discrete", "rti", "tol", "solver_options"})


@FUZZ
@given(field=st.sampled_from(NMPC_FIELDS), value=hostile())
def test_nonlinear_mpc_constructor(field, value):
    aliases = {"u_bounds": ("u_scale",), "x_bounds": ("x_scale",), "soft_x_bounds": ("x_scale",)}.get(field, ())
    call_hostile(lambda: fishocp.NonlinearMPC(**{**NMPC_BASE, field: value}), field, aliases=aliases)


NMPC = fishocp.NonlinearMPC(**NMPC_BASE)


@FUZZ
@given(field=st.sampled_from(["x", "r", "u_ref"]), value=hostile())
def test_nonlinear_mpc_step(field, value):
    args = {"x": [0.1, 0.0], "r": None, "u_ref": None, field: value}
    step = call_hostile(lambda: NMPC.step(args["x"], args["r"], args["u_ref"]), field)
    if step is not None and step.ok:
        assert np.all(np.abs(step.u) <= 1.0 + 1e-9) and np.isfinite(step.u).all()


# ---------------------------------------------------------------- LinearMPC (weights and model: shared validation)
LMPC_BASE = dict(model=DSYS, horizon=5, Q=np.eye(2), R=[[1.0]], u_bounds=(-1.0, 1.0))


@FUZZ
@given(field=st.sampled_from(["model", "horizon", "Q", "R", "P", "soft_weight"]), value=hostile())
def test_linear_mpc_model_and_weights(field, value):
    model = LMPC_BASE["model"] if field != "model" else value
    kw = {k: v for k, v in {**LMPC_BASE, field: value}.items() if k != "model"}
    call_hostile(lambda: fishocp.LinearMPC(model, **kw), field, aliases=("dt",) if field == "model" else ())


@pytest.mark.parametrize("make", [
    pytest.param(lambda: fishocp.LinearMPC(DSYS, horizon=5, Q=1.0, R=1.0, u_bounds=[1.0, "x"]), id="u_bounds-string"),
    pytest.param(lambda: fishocp.LinearMPC(DSYS, horizon=5, Q=1.0, R=1.0, u_bounds=np.ones((2, 3))), id="u_bounds-2x3"),
    pytest.param(lambda: fishocp.LinearMPC(DSYS, horizon=5, Q=1.0, R=1.0, du_bounds=[[1, 2], [3]]), id="du_bounds-ragged"),
    pytest.param(lambda: fishocp.LinearMPC(DSYS, horizon=5, Q=1.0, R=1.0, x_bounds=np.ones((2, 3))), id="x_bounds-2x3"),
    pytest.param(lambda: fishocp.LinearMPC(DSYS, horizon=5, Q=1.0, R=1.0, feedback="abc"), id="feedback-string"),
    pytest.param(lambda: fishocp.LinearMPC(DSYS, horizon=5, Q=1.0, R=1.0).step("abc"), id="step-x-string"),
    pytest.param(lambda: fishocp.LinearMPC(DSYS, horizon=5, Q=1.0, R=1.0).step([0.0, 0.0], {"a": 1}), id="step-r-dict"),
])
def test_linear_mpc_arguments_are_named(make):
    with pytest.raises(FishocpError):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            make()


def test_linear_mpc_nan_state_is_refused():
    mpc = fishocp.LinearMPC(DSYS, horizon=5, Q=1.0, R=1.0, u_bounds=(-1.0, 1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ProblemError, match="`x"):
            mpc.step([math.nan, 0.0])


# ---------------------------------------------------------------- controllers for discrete LTI plants, their batched twins
def _controllers():
    from fishocp.control import AHC, OSFC, PETC, PID
    from fishocp.control.osfc import OSFC43

    return {"PETC": (PETC, ["gains", "sigma", "model", "initial_send"]), "OSFC": (OSFC, ["gains", "model"]),
            "OSFC43": (OSFC43, ["gains", "model"]), "PID": (PID, ["gains"]), "AHC": (AHC, ["gains"])}


CONTROLLERS = _controllers()


@FUZZ
@given(case=st.sampled_from([(name, f) for name, (_, fields) in CONTROLLERS.items() for f in fields]), value=hostile())
def test_controllers(case, value):
    name, field = case
    call_hostile(lambda: CONTROLLERS[name][0](**{field: value}), field)


@FEW
@given(name=st.sampled_from(sorted(CONTROLLERS)), field=st.sampled_from(["runs", "samples"]), value=hostile())
def test_batched_twins(name, field, value):
    from fishocp.control.batch import batch_controller

    sizes = {"runs": 2, "samples": 5, field: value}
    call_hostile(lambda: batch_controller(CONTROLLERS[name][0](), sizes["runs"], sizes["samples"]), field)


# ---------------------------------------------------------------- gain synthesis and analysis
def _spec(cls, base):
    return cls, base


SPECS = [_spec(fishocp.Poles, dict(poles=[0.5, 0.6])), _spec(fishocp.LQR, dict(Q=1.0, R=1.0, N=None)),
         _spec(fishocp.ContinuousSpec, dict(settling_time=1.0, damping=1.0, fast_factor=5.0, tolerance=0.02)),
         _spec(fishocp.Kalman, dict(W=1.0, V=1.0, noise="state")),
         _spec(fishocp.TimeVaryingKalman, dict(W=1.0, V=1.0, horizon=1.0, points=5)),
         _spec(fishocp.PartialPoles, dict(poles=[0.5], alpha=0.9)), _spec(fishocp.ContinuousPoles, dict(poles=[-1.0, -2.0])),
         _spec(fishocp.Discretisation, dict(dt=0.1))]
SPEC_FIELDS = [(cls, f) for cls, base in SPECS for f in base]


@FUZZ
@given(case=st.sampled_from(SPEC_FIELDS), value=hostile())
def test_gain_specs(case, value):
    cls, field = case
    base = dict(SPECS)[cls]
    call_hostile(lambda: cls(**{**base, field: value}), field)


GS_FIELDS = ["model", "feedback", "observer", "integral", "reference_gain", "convention", "allow_unstable",
             "lyapunov_Q", "name", "dt", "discretise"]


@FUZZ
@given(field=st.sampled_from(GS_FIELDS), value=hostile())
def test_gain_synthesis(field, value):
    base = dict(model=DSYS, feedback=fishocp.LQR(Q=1.0, R=1.0))
    aliases = {"model": ("dt",), "dt": ("model",), "integral": ("feedback",), "discretise": ("model",)}.get(field, ())
    sol = call_hostile(lambda: fishocp.GainSynthesis(**{**base, field: value}).solve(), field, aliases=aliases)
    if sol is not None and sol.status is Status.OPTIMAL and sol.P is not None:
        _assert_lyapunov(sol)


@FUZZ
@given(field=st.sampled_from(["model", "K", "L", "H", "Kd", "convention", "lyapunov_Q", "name", "dt"]),
       value=hostile())
def test_analyse_gains(field, value):
    kw = {"model": DSYS, "K": [[1.0, 1.0]], field: value}
    aliases = {"model": ("dt",), "dt": ("model",), "name": ("gain_sets.name",)}.get(field, ())
    sol = call_hostile(lambda: fishocp.analyse_gains(**kw), field, aliases=aliases)
    if sol is not None and getattr(sol, "P", None) is not None:
        _assert_lyapunov(sol)


def _assert_lyapunov(sol) -> None:
    """A claimed Lyapunov certificate of a state-feedback loop holds: P > 0 and (A-BK)' P (A-BK) - P < 0."""
    if sol.L is not None or sol.H is not None or sol.model.continuous:
        return
    A, B, _, _ = sol.model.matrices()
    Acl = A - B @ sol.gain
    P = np.asarray(sol.P)
    assert np.linalg.eigvalsh((P + P.T) / 2).min() > 0
    assert np.linalg.eigvalsh(Acl.T @ P @ Acl - P).max() < 0
    assert np.abs(np.linalg.eigvals(Acl)).max() < 1


matrices2 = hnp.arrays(np.float64, (2, 2), elements=st.floats(-2.0, 2.0))
inputs2 = hnp.arrays(np.float64, (2, 1), elements=st.floats(-2.0, 2.0))


@FUZZ
@given(A=matrices2, B=inputs2)
def test_lqr_is_optimal_only_with_a_stable_loop(A, B):
    """Any (A, B), uncontrollable and unstable ones included: refused, or optimal with rho(A - BK) < 1."""
    sys = control.ss(A, B, np.eye(2), np.zeros((2, 1)), 0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            sol = fishocp.GainSynthesis(model=sys, feedback=fishocp.LQR(Q=1.0, R=1.0)).solve()
        except ProblemError as exc:
            assert "feedback" in str(exc)
            return
    if sol.status is Status.OPTIMAL:
        assert np.abs(np.linalg.eigvals(A - B @ sol.gain)).max() < 1
        _assert_lyapunov(sol)
    else:
        assert not sol.ok or not sol.stable


@FUZZ
@given(A=matrices2, B=inputs2, K=hnp.arrays(np.float64, (1, 2), elements=st.floats(-1e3, 1e3)))
def test_analysis_stability_matches_numpy(A, B, K):
    sys = control.ss(A, B, np.eye(2), np.zeros((2, 1)), 0.1)
    radius = np.abs(np.linalg.eigvals(A - B @ K)).max()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = fishocp.analyse_gains(sys, K)
    if abs(radius - 1) > 1e-6:
        assert sol.stable == (radius < 1)
    if sol.P is not None:
        _assert_lyapunov(sol)
    else:
        assert not sol.stable or radius > 1 - 1e-6


# ---------------------------------------------------------------- identification
_RNG = np.random.default_rng(0)
U_ID = _RNG.standard_normal(200)
Y_ID = np.convolve(U_ID, [0.0, 1.0, 0.5])[:200]


@FUZZ
@given(field=st.sampled_from(["u", "y", "order", "dt", "horizon", "feedthrough", "center"]), value=hostile())
def test_moesp(field, value):
    kw = {"u": U_ID, "y": Y_ID, "order": 2, "dt": 1.0, field: value}
    aliases = {"u": ("y",), "y": ("u",), "order": ("u", "horizon"), "horizon": ("order",)}.get(field, ())
    call_hostile(lambda: fishocp.moesp(**kw), field, aliases=aliases)


# ---------------------------------------------------------------- simulation and channels
def _sim_base():
    from fishocp.models.triple_integrator import TripleIntegrator

    return dict(model=TripleIntegrator(), x0=np.zeros(3), inputs=np.ones((4, 1)), dt=0.1, method="rk4", substeps=1)


@FUZZ
@given(field=st.sampled_from(["model", "x0", "inputs", "dt", "method", "substeps"]), value=hostile(),
       batched=st.booleans())
def test_simulate(field, value, batched):
    from fishocp.sim import simulate, simulate_batch

    base = _sim_base()
    if batched:
        base.update(x0=np.zeros((2, 3)), inputs=np.ones((2, 4, 1)))
    run = simulate_batch if batched else simulate
    aliases = ("inputs",) if field == "x0" else ("x0",) if field == "inputs" else ()
    out = call_hostile(lambda: run(**{**base, field: value}), field, aliases=aliases)
    if out is not None:
        assert np.isfinite(out.t).all()


def _channel_cases():
    from fishocp.sim import channels as ch

    out = []
    for cls in (ch.ConstantRate, ch.BernoulliLoss, ch.GilbertElliott, ch.FixedDelay, ch.ChannelSpec):
        base = {f.name: f.default for f in dataclasses.fields(cls) if f.init}
        out += [(cls, base, f) for f in base]
    out.append((ch.Composite, {"parts": (ch.Perfect(),)}, "parts"))
    return out


CHANNELS = _channel_cases()


@FUZZ
@given(case=st.sampled_from(range(len(CHANNELS))), value=hostile())
def test_channels(case, value):
    cls, base, field = CHANNELS[case]

    def run():
        made = cls(**{**base, field: value})
        channel = made.channel() if hasattr(made, "channel") else made
        session = channel.session(np.random.default_rng(0), 0.5)
        return [session.send(0.5 * k) for k in range(4)]

    call_hostile(run, field, aliases=(f"channels.{field}",))


@FUZZ
@given(field=st.sampled_from(["rate", "noise", "indices", "t", "x", "dt", "rng"]), value=hostile())
def test_position_sensor(field, value):
    from fishocp.sim.sensors import PositionSensor

    made = {"rate": 10.0, "noise": 0.01, "indices": (0, 2)}
    measured = {"t": np.linspace(0.0, 1.0, 11), "x": np.zeros((11, 3)), "dt": 0.1, "rng": 0}
    (made if field in made else measured)[field] = value
    aliases = {"t": ("x",), "x": ("t",), "dt": ("1/rate",), "rate": ("1/rate",), "indices": ("x",)}.get(field, ())
    call_hostile(lambda: PositionSensor(**made).measure(**measured), field, aliases=aliases)


# ---------------------------------------------------------------- the QP layer (MPC and bounded least squares)
QP_BASE = dict(P=np.eye(2), q=np.zeros(2), A=np.eye(2), l=-np.ones(2), u=np.ones(2))


@FUZZ
@given(field=st.sampled_from(sorted(QP_BASE)), value=hostile())
def test_solve_qp(field, value):
    from fishocp.methods.qp import solve_qp

    res = call_hostile(lambda: solve_qp(**{**QP_BASE, field: value}), field, aliases=("A", "q"))
    if res is not None and res.status is Status.OPTIMAL:
        l, u = np.asarray(QP_BASE["l"] if field != "l" else value, float), np.asarray(QP_BASE["u"] if field != "u" else value, float)
        A = np.asarray(QP_BASE["A"] if field != "A" else value, float)
        assert np.all(A @ res.x >= l - 1e-3) and np.all(A @ res.x <= u + 1e-3)


# ---------------------------------------------------------------- MinTimeJerk.batch / synchronized (read-only here)
BATCH_BASE = dict(start=np.zeros(3), target=np.ones(3), jerk_max=1.0, velocity_max=1.0, acceleration_max=1.0)
BATCH_FIELDS = [*BATCH_BASE, "start_velocity", "start_acceleration", "target_velocity", "target_acceleration",
                "velocity_min", "acceleration_min"]


@FUZZ
@given(field=st.sampled_from(BATCH_FIELDS), value=hostile(), mask=st.booleans())
def test_min_time_batch(field, value, mask):
    kw = {**BATCH_BASE, field: value, "on_error": "mask" if mask else "raise"}
    # the batch names its fields without back quotes ("got start (0,), target (3,)")
    res = call_hostile(lambda: fishocp.MinTimeJerk.batch(**kw), field, aliases=tuple(BATCH_FIELDS), quoted=False)
    if res is not None:
        assert np.all(np.isfinite(res.final_time[res.ok]))


_AXES = [fishocp.MinTimeJerk(0.0, 1.0, jerk_max=1.0), fishocp.MinTimeJerk(0.0, 2.0, jerk_max=1.0)]


@pytest.mark.parametrize("make", [
    pytest.param(lambda: fishocp.MinTimeJerk.batch(**BATCH_BASE, on_error=np.array([])), id="batch-on_error-array"),
    pytest.param(lambda: fishocp.MinTimeJerk.synchronized(None), id="synchronized-axes-None"),
    pytest.param(lambda: fishocp.MinTimeJerk.synchronized(3.0), id="synchronized-axes-float"),
    pytest.param(lambda: fishocp.MinTimeJerk.synchronized(_AXES, np.ones(2)), id="synchronized-mode-array"),
])
def test_min_time_jerk_arguments_are_named(make):
    with pytest.raises(FishocpError):
        make()


@FUZZ
@given(value=hostile())
def test_synchronized_axes_and_mode(value):
    if not isinstance(value, (list, tuple, str, dict, np.ndarray)) or isinstance(value, np.ndarray) and value.ndim == 0:
        return  # non-iterables: the open cases above
    # "axis 0 must be a MinTimeJerk": the index, unquoted
    call_hostile(lambda: fishocp.MinTimeJerk.synchronized(value), "axes", aliases=("axis",), quoted=False)
    if isinstance(value, str):
        call_hostile(lambda: fishocp.MinTimeJerk.synchronized(_AXES, value), "mode")


# ---------------------------------------------------------------- results: a failed solve has no numbers
def _failed_solutions():
    ocp = fishocp.OCP(**OCP_BASE)
    infeasible = fishocp.OCP(dynamics=F, x0=[0.0, 0.0], xf=[1.0, 0.0], u_bounds=([-1.0], [1.0]), final_time=0.1,
                             intervals=10, input_rate_weight=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {"iteration_limit": ocp.solve("ipopt", max_iter=1), "infeasible": infeasible.solve("ipopt"),
                "jerk_iteration_limit": fishocp.MinTimeJerk(0.0, 1.0, jerk_max=1.0).solve("ipopt", max_iter=1)}


@pytest.fixture(scope="module")
def failed():
    return _failed_solutions()


@pytest.mark.parametrize("name", ["iteration_limit", "infeasible", "jerk_iteration_limit"])
@pytest.mark.parametrize("ask", ["sample", "residuals", "plot", "kinematics"])
def test_a_failed_result_has_no_numbers(failed, name, ask):
    sol = failed[name]
    assert not sol.ok and sol.x is None and sol.final_time is None
    if ask == "kinematics" and not callable(getattr(sol.problem, "kinematics", None)):
        return  # a general OCP has no kinematics at all (AttributeError by design, see TrajectorySolution)
    call = {"sample": lambda: sol.sample([0.1]), "residuals": sol.residuals, "plot": sol.plot,
            "kinematics": lambda: sol.kinematics([0.1])}[ask]
    with pytest.raises(NoSolution, match=sol.status.value):
        call()


def test_a_failed_gain_design_has_no_numbers():
    """A design python-control cannot finish (Q = 1e300, R = 1e-300) keeps no gains: residuals() once
    returned a GainResiduals of Nones, as if there were something checked."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plant = control.ss(A_D, np.array([[0.0], [0.1]]), np.eye(2), np.zeros((2, 1)), 0.1)
        sol = fishocp.GainSynthesis(model=plant, feedback=fishocp.LQR(Q=1e300, R=1e-300)).solve()
    assert sol.status is Status.SOLVER_ERROR and not sol.ok and sol.gain is None and sol.P is None
    for ask in (sol.residuals, sol.systems, sol.plot):
        with pytest.raises(NoSolution, match="solver_error"):
            ask()


@FUZZ
@given(t=hostile())
def test_sampling_a_good_result_at_hostile_times(t):
    out = call_hostile(lambda: OCP_GOOD_SOLUTION.sample(t), "t")
    if out is not None:
        assert np.isfinite(out.states).all()


with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    OCP_GOOD_SOLUTION = OCP_GOOD.solve("ipopt")


# ---------------------------------------------------------------- optimal means the certificate holds
@FEW
@given(distance=st.floats(1e-3, 1e3), u_max=st.floats(1e-2, 1e2), sign=st.sampled_from([-1.0, 1.0]),
       solver=st.sampled_from(["ipopt", "sqpmethod"]))
def test_min_time_double_integrator_optimal_means_the_closed_form(distance, u_max, sign, solver):
    """Rest to rest, |u| <= u_max: T = 2 sqrt(d / u_max) (bang-bang); an `optimal` status must give it, and
    any status with a solution must re-integrate."""
    ocp = fishocp.OCP(dynamics=F, x0=[0.0, 0.0], xf=[sign * distance, 0.0], u_bounds=([-u_max], [u_max]),
                      objective="min_time", intervals=20)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = ocp.solve(solver)
    if sol.status is Status.OPTIMAL:
        assert sol.final_time == pytest.approx(2 * math.sqrt(distance / u_max), rel=1e-5)
        assert sol.residuals().ok(1e-5)
    if sol.status.has_solution:
        r = sol.residuals()
        assert r.dynamics_defect < 1e-2 and r.input_violation < 1e-2 * u_max, (sol.status, r)


@pytest.mark.parametrize("change", [dict(xf=[1e12, 0.0]), dict(u_bounds=([0.0], [0.0])), dict(time_bounds=(0.0, 1e-3)),
                                    dict(x0=[1e300, 0.0], xf=[1e300 + 1.0, 0.0])],
                         ids=["unreachable-far", "no-input", "time-bound-too-short", "huge-start"])
@pytest.mark.parametrize("solver", ["ipopt", "sqpmethod"])
def test_a_point_that_violates_the_constraints_is_no_solution(change, solver):
    """sqpmethod stopped ('Search_Direction_Becomes_Too_Small') at points violating the dynamics by 0.1 and the
    input bound by 0.5; they came back as optimal_inaccurate and, after a failed refinement, as `feasible`."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = fishocp.OCP(**{**OCP_BASE, **change}).solve(solver)
    assert not sol.ok
    if sol.status.has_solution:
        r = sol.residuals()
        assert r.dynamics_defect < 1e-2 and r.input_violation < 1e-2, (sol.status, r)
    if sol.status is Status.FEASIBLE:
        assert sol.residuals().ok(1e-4)


@FEW
@given(x0=hnp.arrays(np.float64, (2,), elements=st.floats(-1e6, 1e6)))
def test_mpc_steps_that_are_ok_respect_their_bounds(x0):
    lin = fishocp.LinearMPC(DSYS, horizon=8, Q=np.eye(2), R=[[1.0]], u_bounds=(-0.5, 0.5))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        steps = [lin.step(x0), NMPC.step(x0)]
    for bound, step in zip((0.5, 1.0), steps):
        if step.ok:
            assert np.all(np.abs(step.u) <= bound + 1e-6)
        else:
            assert step.plan is None or not step.status.has_solution or step.status.is_inaccurate


# ---------------------------------------------------------------- inputs that once escaped as raw exceptions
def _ocp(**kw):
    return lambda: fishocp.OCP(**{**OCP_BASE, **kw})


def _nmpc(**kw):
    return lambda: fishocp.NonlinearMPC(**{**NMPC_BASE, **kw})


def _sim(**kw):
    from fishocp.sim import simulate

    return lambda: simulate(**{**_sim_base(), **kw})


def _qp(**kw):
    from fishocp.methods.qp import solve_qp

    return lambda: solve_qp(**{**QP_BASE, **kw})


REGRESSIONS = [
    # (id, call, error class, the back-quoted field the message must name)
    ("ocp-Q-string", _ocp(Q="abc"), ProblemError, "Q"),
    ("ocp-R-ragged", _ocp(R=[[1, 2], [3]]), ProblemError, "R"),
    ("ocp-method-array", _ocp(method=np.array([])), ProblemError, "method"),
    ("ocp-objective-array", _ocp(objective=np.ones(2)), ProblemError, "objective"),
    ("ocp-state_names-number", _ocp(state_names=3.0), ProblemError, "state_names"),
    ("ocp-guess-array", _ocp(guess=np.ones(3)), ProblemError, "guess"),
    ("ocp-x0-object", _ocp(x0=object()), ProblemError, "x0"),
    ("ocp-parameters-ragged", _ocp(parameters=[[1, 2], [3]]), ProblemError, "parameters"),
    ("ocp-p_bounds-without-parameters", _ocp(p_bounds=([0.0], [1.0])), ProblemError, "p_bounds"),
    ("ocp-path_bounds-without-path", _ocp(path_bounds=(0.0, 1.0)), ProblemError, "path_bounds"),
    ("ocp-terminal_bounds-without-terminal", _ocp(terminal_bounds=(0.0, 1.0)), ProblemError, "terminal_bounds"),
    ("ocp-fatrop-unknown-option", lambda: OCP_GOOD.solve("fatrop", solver_options={"no_such_option": 1}),
     fishocp.ConfigError, "solver_options"),
    ("ocp-ipopt-unknown-option", lambda: OCP_GOOD.solve("ipopt", solver_options={"no_such_option": 1}),
     fishocp.ConfigError, "solver_options"),
    ("ocp-dynamics-callable-raises", _ocp(dynamics=lambda *a: {}["boom"]), ProblemError, "dynamics"),
    ("ocp-path-callable-raises", _ocp(path=lambda *a: {}["boom"]), ProblemError, "path"),
    ("ocp-reference-callable-raises", _ocp(objective="none", final_time=1.0, Q=1.0, reference=lambda t: {}["boom"]),
     ProblemError, "reference"),
    ("ocp-reference-Function-wrong-size", _ocp(objective="none", final_time=1.0, Q=1.0,
                                               reference=(lambda t: ca.Function("r", [t], [t]))(ca.SX.sym("t"))),
     ProblemError, "reference"),
    ("ocp-guess-raises", lambda: fishocp.OCP(**{**OCP_BASE, "guess": lambda t: {}["boom"]}).solve("ipopt"),
     ProblemError, "guess"),
    ("ocp-guess-wrong-shape", lambda: fishocp.OCP(**{**OCP_BASE, "guess": lambda t: (np.zeros(3), np.zeros(3))}
                                                  ).solve("ipopt"), ProblemError, "guess"),
    ("nmpc-Q-string", _nmpc(Q="abc"), ProblemError, "Q"),
    ("nmpc-R_rate-complex", _nmpc(R_rate=1j), ProblemError, "R_rate"),
    ("nmpc-solver_options-number", _nmpc(solver_options=3), ProblemError, "solver_options"),
    ("nmpc-solver_options-unknown", _nmpc(solver_options={"no_such_option": 1}), fishocp.ConfigError,
     "solver_options"),
    ("nmpc-step-x-string", lambda: NMPC.step("abc"), ProblemError, "x"),
    ("nmpc-step-x-nan", lambda: NMPC.step([math.nan, 0.0]), ProblemError, "x"),
    ("nmpc-step-r-dict", lambda: NMPC.step([0.0, 0.0], {"a": 1}), ProblemError, "r"),
    ("nmpc-step-u_ref-ragged", lambda: NMPC.step([0.0, 0.0], None, [[1, 2], [3]]), ProblemError, "u_ref"),
    ("lmpc-Q-string", lambda: fishocp.LinearMPC(DSYS, horizon=3, Q="abc", R=1.0), ProblemError, "Q"),
    ("lqr-Q-string", lambda: fishocp.LQR(Q="abc", R=1.0), ProblemError, "feedback.Q"),
    ("lqr-N-ragged", lambda: fishocp.LQR(Q=1.0, R=1.0, N=[[1, 2], [3]]), ProblemError, "feedback.N"),
    ("kalman-W-complex", lambda: fishocp.Kalman(W=1j, V=1.0), ProblemError, "observer.W"),
    ("gains-lyapunov_Q-string", lambda: fishocp.GainSynthesis(model=DSYS, feedback=fishocp.LQR(Q=1.0, R=1.0),
                                                              lyapunov_Q="abc"), ProblemError, "lyapunov_Q"),
    ("analyse-name-array", lambda: fishocp.analyse_gains(DSYS, [[1.0, 1.0]], name=np.ones(2)), ProblemError,
     "gain_sets.name"),
    ("analyse-K-1e200", lambda: fishocp.analyse_gains(DSYS, [[1e200, 1e200]]).stable, None, ""),
    ("simulate-model-None", _sim(model=None), ProblemError, "model"),
    ("simulate-x0-complex", _sim(x0=np.array([1j, 0, 0])), ProblemError, "x0"),
    ("simulate_batch-engine-array", lambda: fishocp.sim.simulate_batch(
        **{**_sim_base(), "x0": np.zeros((1, 3)), "inputs": np.ones((1, 4, 1)), "engine": np.ones(2)}),
     ProblemError, "engine"),
    ("fixed-delay-1e308", lambda: fishocp.sim.channels.FixedDelay(1e308).session(np.random.default_rng(0), 0.5),
     ProblemError, "delay"),
    ("channel-spec-name-array", lambda: fishocp.sim.channels.ChannelSpec(name=np.ones(2)), ProblemError,
     "channels.name"),
    ("composite-parts-None", lambda: fishocp.sim.channels.Composite(None), ProblemError, "parts"),
    ("petc-gains-list", lambda: fishocp.PETC(gains=[1.0, 2.0]), ProblemError, "gains"),
    ("osfc-gains-array", lambda: fishocp.OSFC(gains=np.ones(3)), ProblemError, "gains"),
    ("pid-gains-number", lambda: fishocp.PID(gains=0.5), ProblemError, "gains"),
    ("petc-model-string", lambda: fishocp.PETC(model="steering_seed"), ProblemError, "model"),
    ("batch-runs-negative", lambda: __import__("fishocp.control.batch", fromlist=["x"]).batch_controller(
        fishocp.PETC(), -1, 10), ProblemError, "runs"),
    ("ocp-x0-0d-array-is-a-scalar", _ocp(x0=np.array(0.0)), None, ""),
    ("ocp-u_bounds-0d-array", _ocp(u_bounds=np.array(0.0)), ProblemError, "u_bounds"),
    ("ocp-parameters-0d-array", _ocp(parameters=np.array(0.0)), ProblemError, "parameters"),
    ("channel-rate-10**400", lambda: fishocp.sim.channels.ConstantRate(10**400), ProblemError, "rate"),
    ("qp-q-empty", _qp(q=[]), ProblemError, "q"),
    ("qp-P-string", _qp(P="abc"), ProblemError, "P"),
    ("qp-q-scalar", _qp(q=0.0), ProblemError, "q"),
    ("qp-q-matrix", _qp(q=-np.eye(2)), ProblemError, "q"),
    ("qp-A-1d", _qp(A=np.ones(2)), ProblemError, "A"),
    ("qp-l-above-u", _qp(l=np.ones(2), u=-np.ones(2)), ProblemError, "l"),
]


@pytest.mark.parametrize("call, error, field", [pytest.param(c, e, f, id=i) for i, c, e, f in REGRESSIONS])
def test_regressions(call, error, field):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if error is None:  # once raised, now answers
            call()
            return
        with pytest.raises(error) as info:
            call()
    assert names_field(str(info.value), field), str(info.value)
