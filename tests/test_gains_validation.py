"""Bad input to gain problems: every rule raises ProblemError/ConfigError naming field, value and rule."""
from __future__ import annotations

import math

import control
import numpy as np
import pytest

import fishocp
from fishocp.core.errors import ConfigError, ProblemError
from fishocp.problems.gains.problem import (
    LQR,
    ContinuousPoles,
    ContinuousSpec,
    GainAnalysis,
    GainSet,
    GainSynthesis,
    Kalman,
    Poles,
    analyse_gains,
)

UNCONTROLLABLE = control.ss(np.diag([0.5, 0.8]), [[1.0], [0.0]], [[1.0, 1.0]], 0, 0.1)
UNOBSERVABLE = control.ss(np.diag([0.5, 0.8]), [[1.0], [1.0]], [[1.0, 0.0]], 0, 0.1)


def test_uncontrollable_mode_is_named():
    with pytest.raises(ProblemError, match=r"uncontrollable mode\(s\) 0\.8 of \(A, B\)"):
        GainSynthesis(model=UNCONTROLLABLE, feedback=Poles([0.1, 0.2]))


def test_lqr_accepts_stable_uncontrollable_but_not_unstable():
    sol = GainSynthesis(model=UNCONTROLLABLE, feedback=LQR(Q=1.0, R=1.0)).solve()
    assert sol.ok and sol.stable and not sol.certificates.controllability.full
    unstable = control.ss(np.diag([0.5, 1.2]), [[1.0], [0.0]], [[1.0, 1.0]], 0, 0.1)
    with pytest.raises(ProblemError, match=r"unstable uncontrollable mode\(s\) 1\.2"):
        GainSynthesis(model=unstable, feedback=LQR(Q=1.0, R=1.0))


def test_unobservable_mode_is_named():
    with pytest.raises(ProblemError, match=r"unobservable mode\(s\) 0\.8 of \(A, C\)"):
        GainSynthesis(model=UNOBSERVABLE, feedback=Poles([0.1, 0.2]), observer=Poles([0.3, 0.4]))


def test_integrator_needs_no_plant_zero_at_one():
    """A plant with a zero at z = 1 cannot take integral action: (A', B') loses the mode z = 1."""
    plant = control.ss(control.tf([1.0, -1.0], [1.0, -0.5, 0.06], 0.1))
    with pytest.raises(ProblemError, match=r"uncontrollable mode\(s\) 1 of \(A', B'\)"):
        GainSynthesis(model=plant, feedback=Poles([0.1, 0.2, 0.3]), integral=True)


def test_unstable_poles_refused_unless_allowed():
    with pytest.raises(ProblemError, match=r"`feedback` requests pole\(s\) 1\.1 on or outside the unit circle"):
        GainSynthesis(model="steering_seed", feedback=Poles([1.1, 0.5, 0.2]))
    with pytest.raises(ProblemError, match="outside the unit circle"):
        GainSynthesis(model="steering_seed", feedback=ContinuousPoles([0.1, -0.5, -1.0]))
    # allow_unstable computes the gains; an unstable loop is never certified (not ok, gains readable)
    sol = GainSynthesis(model="steering_seed", feedback=Poles([1.1, 0.5, 0.2]), allow_unstable=True).solve()
    assert not sol.ok and sol.status.value == "not_certified" and sol.status.has_solution
    assert not sol.stable and sol.P is None and any("UNSTABLE" in w for w in sol.warnings)
    assert sol.K is not None and np.max(np.abs(sol.closed_loop_poles)) == pytest.approx(1.1, abs=1e-9)
    assert "|z| = 1.1" in sol.message and "allow_unstable = true accepted them" in sol.message


def test_complex_pole_needs_its_conjugate():
    with pytest.raises(ProblemError, match="without their conjugate"):
        Poles([0.5 + 0.1j, 0.5 - 0.2j, 0.3])
    with pytest.raises(ProblemError, match="without their conjugate"):
        ContinuousPoles([[-1.0, 0.5], -2.0, -3.0])


def test_wrong_pole_count():
    with pytest.raises(ProblemError, match=r"`feedback.poles` must list 4 poles, one per state of the loop \(got 3\)"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3]), integral=True)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_entries(bad):
    with pytest.raises(ProblemError, match="finite"):
        GainSynthesis(model={"A": [[0.5]], "B": [[1.0]], "C": [[bad]], "dt": 0.1}, feedback=Poles([0.1]))
    with pytest.raises(ProblemError, match="finite"):
        analyse_gains("steering_seed", [1.0, bad, 0.0])
    with pytest.raises(ProblemError):
        Poles([bad, 0.2])


def test_wrong_dimensions():
    with pytest.raises(ProblemError, match=r"`gains.K` must have shape \(1, 3\) \(got \(1, 2\)\)"):
        analyse_gains("steering_seed", [1.0, 2.0])
    with pytest.raises(ProblemError, match=r"`gains.L` must have shape \(3, 1\)"):
        analyse_gains("steering_seed", [1.0, 2.0, 3.0], L=[1.0, 2.0])
    with pytest.raises(ProblemError, match=r"`model.B` must have 2 rows"):
        GainSynthesis(model={"A": [[0.5, 0], [0, 0.4]], "B": [[1.0], [0.0], [1.0]], "C": [[1.0, 0.0]], "dt": 0.1},
                      feedback=Poles([0.1, 0.2]))


def test_negative_definite_weights():
    with pytest.raises(ProblemError, match=r"`feedback.Q` must be symmetric positive semidefinite; smallest eigenvalue -1"):
        GainSynthesis(model="steering_seed", feedback=LQR(Q=-np.eye(3), R=1.0))
    with pytest.raises(ProblemError, match="positive semidefinite"):
        LQR(Q=-2.0, R=1.0)
    with pytest.raises(ProblemError, match="`feedback.R` must be symmetric positive definite"):
        GainSynthesis(model="steering_seed", feedback=LQR(Q=1.0, R=[[0.0]]))
    with pytest.raises(ProblemError, match="`lyapunov_Q` must be symmetric positive definite"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3]), lyapunov_Q=[1.0, 0.0, 1.0])
    with pytest.raises(ProblemError, match="`feedback.Q` must be symmetric"):
        GainSynthesis(model="steering_seed", feedback=LQR(Q=[[1, 2, 0], [0, 1, 0], [0, 0, 1]], R=1.0))
    with pytest.raises(ProblemError, match="`observer.V` must be symmetric positive definite"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3]), observer=Kalman(W=1.0, V=0.0))


def test_time_base_rules():
    """A continuous model takes its poles in s; dt=True needs the problem's `dt`; bad time bases are named."""
    sys_c = control.ss([[-1.0]], [[1.0]], [[1.0]], 0)
    with pytest.raises(ProblemError, match=r"pole\(s\) 0.5 in the closed right half-plane"):
        GainSynthesis(model=sys_c, feedback=Poles([0.5]))
    assert GainSynthesis(model=sys_c, feedback=Poles([-2.0])).model.continuous
    sys_true = control.ss([[0.5]], [[1.0]], [[1.0]], 0, True)
    with pytest.raises(ProblemError, match=r"unspecified sample time \(dt=True\); give the sample time as the "
                                           r"problem's `dt` \(e.g. GainSynthesis\(model=sys, dt=0.5"):
        GainSynthesis(model=sys_true, feedback=Poles([0.1]))
    assert GainSynthesis(model=sys_true, feedback=Poles([0.1]), dt=0.25).model.dt == 0.25
    with pytest.raises(ProblemError, match="`dt` must be a finite sample time > 0 s"):
        GainSynthesis(model=sys_true, feedback=Poles([0.1]), dt=0.0)
    with pytest.raises(ProblemError, match=r"`dt` = 0.5 overrides only an unspecified sample time"):
        GainSynthesis(model=control.ss([[0.5]], [[1.0]], [[1.0]], 0, 0.1), feedback=Poles([0.1]), dt=0.5)
    with pytest.raises(ProblemError, match="`dt` = 0.5 overrides only the unspecified sample time"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3]), dt=0.5)
    with pytest.raises(ProblemError, match=r"`model.dt` must be 0 \(continuous time\) or a finite sample time > 0"):
        GainSynthesis(model={"A": [[0.5]], "B": [[1.0]], "C": [[1.0]], "dt": -0.1}, feedback=Poles([0.1]))
    table = GainSynthesis(model={"A": [[0.5]], "B": [[1.0]], "C": [[1.0]], "dt": 0.0}, feedback=Poles([-1.0]))
    assert table.model.continuous
    with pytest.raises(ProblemError, match="preset 'nope' is unknown"):
        GainSynthesis(model="nope", feedback=Poles([0.1]))
    with pytest.raises(ProblemError, match="`discretise` applies to a continuous-time model"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3]), discretise={"dt": 0.5})


def test_spec_values():
    with pytest.raises(ProblemError, match="`settling_time` must be > 0"):
        ContinuousSpec(settling_time=-1.0)
    with pytest.raises(ProblemError, match="`damping` must be > 0"):
        ContinuousSpec(settling_time=1.0, damping=0.0)
    with pytest.raises(ProblemError, match="`fast_factor` must be finite and >= 1"):
        ContinuousSpec(settling_time=1.0, fast_factor=0.5)
    with pytest.raises(ProblemError, match="`tolerance` must be in"):
        ContinuousSpec(settling_time=1.0, tolerance=1.5)


def test_tagged_tables():
    with pytest.raises(ConfigError, match=r"`feedback.method` must be one of .* \(got 'bode'\)"):
        GainSynthesis(model="steering_seed", feedback={"method": "bode", "poles": [0.1]})
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['pols'\]"):
        GainSynthesis(model="steering_seed", feedback={"method": "poles", "pols": [0.1, 0.2, 0.3]})
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['E'\]"):
        GainSynthesis(model={"A": [[0.5]], "B": [[1.0]], "C": [[1.0]], "E": [[1.0]], "dt": 0.1}, feedback=Poles([0.1]))
    ok = GainSynthesis(model="steering_seed", feedback={"method": "poles", "poles": [[0.5, 0.1], [0.5, -0.1], 0.2]})
    assert ok.feedback == Poles([0.5 + 0.1j, 0.5 - 0.1j, 0.2])


def test_convention_and_flags():
    with pytest.raises(ProblemError, match=r"`convention` must be one of \['u=-Kx', 'u=Kx'\] \(got 'u=K\*x'\)"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3]), convention="u=K*x")
    with pytest.raises(ProblemError, match="`reference_gain` must be false when `integral` is true"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3, 0.4]), integral=True, reference_gain=True)
    with pytest.raises(ProblemError, match="`integral` must be true or false"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3]), integral=1)
    with pytest.raises(ProblemError, match="`name` must be empty or a C identifier"):
        GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3]), name="my gains")


def test_gain_sets_rules():
    with pytest.raises(ProblemError, match="at least one gain set"):
        GainAnalysis(model="steering_seed", gain_sets=())
    a = GainSet(name="a", K=[1.0, 2.0, 3.0])
    with pytest.raises(ProblemError, match=r"names must be unique \(repeated: \['a'\]\)"):
        GainAnalysis(model="steering_seed", gain_sets=(a, a))


def test_unknown_solver_option():
    problem = GainSynthesis(model="steering_seed", feedback=Poles([0.1, 0.2, 0.3]))
    with pytest.raises(ConfigError, match=r"unknown option\(s\) \['tol'\]"):
        problem.solve(tol=1e-3)
    with pytest.raises(ConfigError, match="`pole_method` must be one of"):
        problem.solve(pole_method="magic")


def test_repeated_poles_beyond_input_count_name_the_field():
    """A pole repeated more often than rank(B) is bad input for control.place: ProblemError naming the field.

    With the default pole method a single-input pair falls back to Ackermann's formula (the
    critically damped spec of Sec. 4.1 needs it); with ``pole_method = "place"`` or several
    inputs the request is refused before python-control is called.
    """
    problem = GainSynthesis(model="steering_seed", feedback=Poles([0.5, 0.5, 0.2]))
    with pytest.raises(ProblemError, match=r"`feedback.poles` repeats 0.5 \(2 times\), more often than the 1 "
                                           r"independent input\(s\) \(rank B = 1\)"):
        problem.solve(pole_method="place")
    mimo = control.ss([[0.5, 1.0, 0.0], [0.0, 0.6, 1.0], [0.0, 0.0, 0.7]], [[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]],
                      np.eye(3), 0, 0.1)
    with pytest.raises(ProblemError, match=r"`feedback.poles` repeats 0.2 \(3 times\).*rank B = 2"):
        GainSynthesis(model=mimo, feedback=Poles([0.2, 0.2, 0.2])).solve()
    with pytest.raises(ProblemError, match="`feedback`: pole_method 'acker' .* single-input only"):
        GainSynthesis(model=mimo, feedback=Poles([0.1, 0.2, 0.3]), observer=Poles([0.1, 0.2, 0.3])).solve(
            pole_method="acker")


def test_numerical_failure_is_a_status():
    """LQR whose weight leaves an integrator unobservable has no stabilising Riccati solution.

    scipy returns K = 0 (the loop keeps its pole at s = 0): the certificate fails, so the status
    is not_certified with the pole named (the gain is kept, for inspection); slycot raises, and
    its message is the message of a solver_error without gains.
    """
    plant = control.ss([[0.0]], [[1.0]], [[1.0]], 0)
    problem = GainSynthesis(model=plant, feedback=LQR(Q=0.0, R=1.0))
    sol = problem.solve()
    assert not sol.ok and sol.status.value == "not_certified" and not sol.stable
    assert "the LQR gain (lqr) leaves the closed loop unstable (largest Re pole 0 >= 0)" in sol.message
    pytest.importorskip("slycot")
    sol = problem.solve(riccati_method="slycot")
    assert sol.status.value == "solver_error" and "SlycotArithmeticError" in sol.message
    assert "Hamiltonian" in sol.message and sol.K is None and sol.certificates is None
    with pytest.raises(fishocp.NoSolution, match="no gains"):
        sol.closed_loop()
