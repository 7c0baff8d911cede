"""The generated C MPC on a soft state box that must be violated: the polish of ``LinearMPC.step`` in C.

The case of ``tests/test_linear_mpc_soft.py``: a double integrator (dt = 0.1 s), horizon 20,
``Q = diag(1, 0.1)``, ``R = 0.01``, ``|u| <= 1``, soft velocity box ``|x_2| <= 0.5``
(``soft_weight = 1e4``), starts drawn uniformly in ``[-3, 3] x [-1, 1]`` (seed 0), solved one after
the other by one controller (so each solve is warm-started from the previous one, polished or not).
OSQP alone stops at its iteration limit or ``solved_inaccurate`` on most sparse solves; Python then
polishes the last iterate on its active set (``fishocp/methods/qp_polish.py``), and so does the
generated C (``fishocp/io/codegen/mpc_polish.py``).

Tolerances.  The status must be the same in every step.  Where both sides polished, both first
inputs are the KKT point of the same active set solved with iterative refinement, so they agree to
rounding: ``1e-9`` (measured: 8e-16).  Elsewhere at least one side is OSQP's own certified iterate,
which with multipliers of the size of ``soft_weight`` is only ``eps``-accurate in the scaled
residuals: the bound is ``50 eps``, the one of the other C-vs-Python MPC tests
(``tests/test_codegen_mpc_models.py``), asserted on the steps before the two runs first differ in
their computation (OSQP's iteration count, or one side polishing where the other's OSQP certified by
itself; measured 7.0e-7 (sparse) and 6.2e-8 (condensed), after it 3.8e-4 and 2.8e-6).  From that step on the two warm starts differ
and so do OSQP's iterations: the ADMM stops at a residual check near its tolerance, so a
rounding-level change of the warm start moves the stop by a few checks, and OSQP's certified iterates
are then up to 4.8e-4 apart over seeds 0-5 -- with the dense LU polish this generator had before as
with the sparse one (its 6.3e-7 "elsewhere" at seed 0 was that seed's luck: 1.3e-4 to 2.6e-4 at seeds
2, 4, 5; with the rule here both pass seeds 0-5, at most 7.0e-7).  There only the status is compared.
Without the polish the sparse run ends ``iteration_limit`` or ``optimal_inaccurate`` in 26 of the 40 steps that Python reports
``optimal``, and its first inputs differ by up to 9.6e-5.
"""
from __future__ import annotations

import ctypes

import numpy as np
import osqp
import pytest
from codegen_support import arr, compile_library, real

from fishocp import LinearMPC, Status
from fishocp.core.errors import ProblemError
from fishocp.methods.qp import OSQP_STATUS

_DI = {"A": [[1.0, 0.1], [0.0, 1.0]], "B": [[0.005], [0.1]], "C": [[1.0, 0.0]], "dt": 0.1}
_NAMES = {int(s.value): s.name for s in osqp.SolverStatus}
STARTS = {"sparse": 40, "condensed": 100}


def _mpc(formulation):
    return LinearMPC(_DI, 20, np.diag([1.0, 0.1]), 0.01, u_bounds=1.0, x_bounds=([-np.inf, -0.5], [np.inf, 0.5]),
                     formulation=formulation)


def _spy_polish(monkeypatch):
    """Record whether each ``LinearMPC.step`` polished (a certified point came back)."""
    import fishocp.control.linear_mpc as linear_mpc

    calls: list[bool] = []
    real_polish = linear_mpc.polish

    def spy(*args, **kwargs):
        out = real_polish(*args, **kwargs)
        calls.append(out is not None)
        return out

    monkeypatch.setattr(linear_mpc, "polish", spy)
    return calls


def _c_step(so, R, x, u=None):
    out, it = (R * 20)(), ctypes.c_int()
    st = so.soft_solve(arr(R, np.r_[x, 0.0, 0.0, 0.0]), out, ctypes.byref(it))
    polished = getattr(so, "soft_last_polished", None)     # absent from a library without the polish
    return OSQP_STATUS[_NAMES[st]], np.array(out[:]), bool(polished and polished()), it.value


def _compare(py_steps, c_steps, eps):
    """Per-step agreement (see the module docstring): the |u0| differences where both polished, where not
    while the two runs had run the same computation (the same OSQP iterations and polish decisions in every
    step so far), and after they first differed."""
    both, other, later = [], [], []
    synced = True
    for (ps, pu, ppol, pit), (cs, cu, cpol, cit) in zip(py_steps, c_steps, strict=True):
        assert cs is ps, (ps, cs, ppol, cpol)
        synced = synced and ppol == cpol and pit == cit
        (both if ppol and cpol else other if synced else later).append(abs(cu[0] - pu[0]))
    return both, other, later


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
def test_generated_c_polishes_as_linear_mpc_step(formulation, tmp_path, monkeypatch):
    """Fixed-seed starts, one warm-started controller each side: same status, same first input."""
    mpc = _mpc(formulation)
    lib, so = compile_library(mpc, tmp_path, "float64", prefix="soft")
    R = real("float64")
    calls = _spy_polish(monkeypatch)
    states = np.random.default_rng(0).uniform([-3.0, -1.0], [3.0, 1.0], size=(200, 2))[:STARTS[formulation]]
    so.soft_init()
    py_steps, c_steps = [], []
    for x in states:
        calls.clear()
        step = mpc.step(x)
        py_steps.append((step.status, step.plan.inputs.ravel(), any(calls), step.iterations))
        c_steps.append(_c_step(so, R, x))
    both, other, later = _compare(py_steps, c_steps, mpc.eps)
    n_py = sum(s[2] for s in py_steps)
    print(f"{formulation}: Python polished {n_py}, C {sum(s[2] for s in c_steps)}, both {len(both)}; "
          f"|u0 C - Python| both polished <= {max(both, default=0):.3g}, else <= {max(other, default=0):.3g} "
          f"before the runs' computations first differ, {max(later, default=0):.3g} after ({len(later)} steps)")
    assert all(s[0] is Status.OPTIMAL for s in py_steps)
    assert len(both) >= (20 if formulation == "sparse" else 1)          # the polish really ran, on both sides
    assert max(both) <= 1e-9
    assert other and max(other) <= 50 * mpc.eps  # (never vacuous: some steps precede the first divergence)
    assert lib.info["polish"]["kkt_dimension"] == lib.info["n_variables"] + lib.info["n_constraints"]


def test_closed_loop_from_outside_the_box_matches_python(tmp_path, monkeypatch):
    """40 steps from beyond the box: the next solves start from the polished points on both sides."""
    mpc = _mpc("sparse")
    _, so = compile_library(mpc, tmp_path, "float64", prefix="soft")
    R = real("float64")
    calls = _spy_polish(monkeypatch)
    A, B = np.array(_DI["A"]), np.array(_DI["B"])[:, 0]
    x = np.array([2.0, -0.9])
    so.soft_init()
    py_steps, c_steps = [], []
    for _ in range(40):
        calls.clear()
        step = mpc.step(x)
        py_steps.append((step.status, step.plan.inputs.ravel(), any(calls), step.iterations))
        c_steps.append(_c_step(so, R, x))
        x = A @ x + B * step.u[0]
    both, other, later = _compare(py_steps, c_steps, mpc.eps)
    print(f"closed loop: both polished {len(both)} (<= {max(both, default=0):.3g}), else {len(other)} "
          f"(<= {max(other, default=0):.3g}), after the computations first differ {len(later)}")
    assert len(both) >= 5
    assert max(both) <= 1e-9 and max(other, default=0.0) <= 50 * mpc.eps


def test_without_polish_the_c_keeps_osqps_status(tmp_path):
    """``polish=False``: OSQP alone, as the generator did before; the steps Python certifies stay short of it."""
    mpc = _mpc("sparse")
    lib, so = compile_library(mpc, tmp_path, "float64", prefix="raw", polish=False)
    src = (lib.directory / "raw.h").read_text()
    assert "#define RAW_POLISH 0" in src and "raw_last_polished" not in src
    assert lib.info["polish"] is None
    R = real("float64")
    states = np.random.default_rng(0).uniform([-3.0, -1.0], [3.0, 1.0], size=(200, 2))[:20]
    so.raw_init()
    short = 0
    for x in states:
        out = (R * 20)()
        st = OSQP_STATUS[_NAMES[so.raw_solve(arr(R, np.r_[x, 0.0, 0.0, 0.0]), out, None)]]
        short += st in (Status.ITERATION_LIMIT, Status.OPTIMAL_INACCURATE)
    assert short >= 5


def test_header_documents_the_worst_case_cost():
    from fishocp.io.codegen import generate

    mpc = _mpc("condensed")
    lib = generate(mpc, prefix="cost")
    h = lib.files["cost.h"]
    nk = lib.info["n_variables"] + lib.info["n_constraints"]
    assert f"#define COST_POLISH_KKT_DIM {nk}" in h and "#define COST_POLISH_ROUNDS 40" in h
    assert "int cost_last_polished(void);" in h
    info = lib.info["polish"]
    assert info["kkt_dimension"] == nk and info["l_nonzeros"] < nk * (nk - 1) // 2
    assert f"#define COST_POLISH_L_NNZ {info['l_nonzeros']}" in h
    assert f"#define COST_POLISH_RAM_BYTES {info['ram_bytes']}" in h and f"{info['factor_flops']}" in h
    assert "fpol_K" not in lib.files["cost.c"]                         # no dense KKT matrix any more
    assert f"static cost_real fpol_Lx[{info['l_nonzeros']}]" in lib.files["cost.c"]
    with pytest.raises(ProblemError, match="polish"):
        generate(mpc, prefix="cost", polish="yes")


def test_float32_polish_certifies_every_step_and_its_points_are_the_optimum(tmp_path):
    """float32 C (``eps = 1e-4``, the float32 tolerance of ``tests/test_codegen_mpc_models.py``): every step of
    the first 60 starts ends ``OSQP_SOLVED`` (OSQP alone in float32: 53), and the polished first inputs are
    within 1e-5 of a tight float64 solve (measured 1.2e-8; OSQP's own certified float32 and float64 iterates
    are up to 3e-3 and 1.2e-2 away from it at this ``eps``)."""
    mpc = LinearMPC(_DI, 20, np.diag([1.0, 0.1]), 0.01, u_bounds=1.0, x_bounds=([-np.inf, -0.5], [np.inf, 0.5]),
                    eps=1e-4)
    _, so = compile_library(mpc, tmp_path, "float32", prefix="soft")
    R = real("float32")
    states = np.random.default_rng(0).uniform([-3.0, -1.0], [3.0, 1.0], size=(200, 2))[:60]
    so.soft_init()
    polished = []
    for x in states:
        status, u, pol, _ = _c_step(so, R, x)
        assert status is Status.OPTIMAL
        if pol:
            polished.append((x, u[0]))
    assert len(polished) >= 3
    errs = []
    for x, u0 in polished:
        ref = LinearMPC(_DI, 20, np.diag([1.0, 0.1]), 0.01, u_bounds=1.0, x_bounds=([-np.inf, -0.5], [np.inf, 0.5]),
                        eps=1e-10, max_iter=200_000).step(x)
        assert ref.status is Status.OPTIMAL
        errs.append(abs(u0 - ref.u[0]))
    print(f"float32: {len(polished)} polished, |u0 - tight| <= {max(errs):.3g}")
    assert max(errs) <= 1e-5


_TWO_INPUTS = {"A": [[1.0, 0.1], [0.0, 0.9]], "B": [[0.1, 0.0], [0.05, 0.1]], "C": [[1.0, 0.0]], "dt": 0.1}


@pytest.mark.parametrize(("formulation", "max_iter"), [("sparse", 50), ("condensed", 30)])
def test_early_stops_are_polished_or_refused_exactly_as_in_python(formulation, max_iter, tmp_path, monkeypatch):
    """Two inputs, input, rate and soft state boxes, a reference, and an iteration limit so low that every solve
    stops short: the polish starts from a poor active set, adds and drops rows, and is refused in many steps.
    C and Python take the same decisions from the same OSQP iterate: the same status in each of 30 steps
    (measured: 14 and 6 certified, the rest ``iteration_limit`` on both sides; a refused step costs
    Python 2 x 40 rounds, about 0.4 s, hence only 30) and the same first input
    to rounding (measured 3e-16)."""
    def make():
        return LinearMPC(_TWO_INPUTS, 10, np.diag([10.0, 1.0]), 0.1 * np.eye(2), u_bounds=1.0, du_bounds=0.3,
                         x_bounds=([-1.0, -0.4], [1.0, 0.4]), formulation=formulation, max_iter=max_iter)

    mpc = make()
    _, so = compile_library(mpc, tmp_path, "float64", prefix="early")
    R = real("float64")
    calls = _spy_polish(monkeypatch)
    rng = np.random.default_rng(11)
    so.early_init()
    u_prev, outcomes, diffs = np.zeros(2), {"certified": 0, "refused": 0}, []
    for _ in range(30):
        x, r = rng.uniform(-2.0, 2.0, 2), np.array([rng.uniform(-1.0, 1.0), 0.0])
        calls.clear()
        step = mpc.step(x, r, u_prev=u_prev)
        out = (R * 20)()
        st = OSQP_STATUS[_NAMES[so.early_solve(arr(R, np.r_[x, u_prev, r, 0.0, 0.0]), out, None)]]
        assert st is step.status and bool(so.early_last_polished()) == any(calls), (step.status, st)
        assert step.status in (Status.OPTIMAL, Status.ITERATION_LIMIT)
        outcomes["certified" if step.status is Status.OPTIMAL else "refused"] += 1
        if step.status.has_solution:                       # OSQP's iterate otherwise: u is nan in Python
            diffs.append(float(np.abs(np.array(out[:2]) - step.u).max()))
            u_prev = step.u.copy()
    print(f"{formulation}: {outcomes}, |u0 C - Python| <= {max(diffs):.3g}")
    assert outcomes["certified"] >= 5 and outcomes["refused"] >= 5
    assert max(diffs) <= 1e-9
