"""The sparse LDL^T of the generated polish (``fishocp/io/codegen/mpc_polish.py``, ``kkt_pattern.py``).

* The static pattern: the symbolic factorization of the KKT matrix with every row active holds the
  numeric factor of every active set (inactive rows decoupled) -- a hypothesis property test against
  a dense ``L D L^T`` without pivoting of the same permuted matrices, and, in the generated C compiled
  with ``-D<P>_POLISH_CHECK``, a count of the factorization's writes outside the pattern over
  warm-started MPC runs whose polish adds and drops rows (0).
* The polish itself against :func:`fishocp.methods.qp_polish.polish` on the *same* iterates
  ``(w, y)``: a C harness that includes the generated ``<prefix>.c`` calls its polish directly, so the
  comparison does not go through OSQP's warm-started iterations.  The iterates are the optimum
  perturbed at several sizes (the polish certifies, adds and drops rows, or is refused), on the soft
  double integrator of ``tests/test_linear_mpc_soft.py`` and on the same QP with every constraint row
  written twice, so each active set has dependent rows (the case the larger regularisation is for):
  the same verdict on every iterate, the same point where certified (``1e-9``).
"""
from __future__ import annotations

import ctypes
import dataclasses

import numpy as np
import osqp
import pytest
import scipy.sparse as sp
from codegen_support import arr, compile_library, need_compiler, real
from hypothesis import given, settings
from hypothesis import strategies as st

from fishocp import LinearMPC
from fishocp.io.codegen import export_c
from fishocp.io.codegen.build import build_shared
from fishocp.io.codegen.kkt_pattern import kkt_pattern
from fishocp.io.codegen.mpc import affine_qp
from fishocp.io.codegen.mpc_polish import full_hessian
from fishocp.io.codegen.osqp_sources import OSQP_INFTY
from fishocp.methods.qp_polish import DELTAS, polish

_DI = {"A": [[1.0, 0.1], [0.0, 1.0]], "B": [[0.005], [0.1]], "C": [[1.0, 0.0]], "dt": 0.1}
_TWO_INPUTS = {"A": [[1.0, 0.1], [0.0, 0.9]], "B": [[0.1, 0.0], [0.05, 0.1]], "C": [[1.0, 0.0]], "dt": 0.1}


def _soft(formulation="sparse", **kw):
    return LinearMPC(_DI, 20, np.diag([1.0, 0.1]), 0.01, u_bounds=1.0, x_bounds=([-np.inf, -0.5], [np.inf, 0.5]),
                     formulation=formulation, **kw)


def _dense_ldl_pattern(pat, active, delta):
    """Dense L D L^T without pivoting of the permuted KKT matrix of ``active`` (inactive rows decoupled)."""
    n, nv = pat.n, pat.nv
    K = np.zeros((n, n))
    for k in range(n):
        for p in range(pat.Kp[k], pat.Kp[k + 1]):
            i, s = pat.Ki[p], pat.Ksrc[p]
            act = s >= 0 and active[s]
            if i == k:
                v = pat.Kval[p] + delta if pat.perm[k] < nv else (-delta if act else -1.0)
            else:
                v = pat.Kval[p] if (s < 0 or act) else 0.0
            K[i, k] = K[k, i] = v
    L, D, W = np.eye(n), np.zeros(n), K.copy()
    for j in range(n):
        D[j] = W[j, j]
        L[j + 1:, j] = W[j + 1:, j] / D[j]
        W[j + 1:, j + 1:] -= np.outer(L[j + 1:, j], W[j, j + 1:])
    return K, L, D


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 7), st.integers(1, 8), st.integers(0, 2**31 - 1))
def test_static_pattern_holds_the_factor_of_every_active_set(nv, nc, seed):
    """Random sparse convex QPs (P = M'M + diagonal, some diagonal entries of P absent), random active sets:
    the numeric factor's nonzeros lie in the static pattern, the pivots have the quasi-definite signs, and
    ``L D L^T`` is the permuted KKT matrix."""
    rng = np.random.default_rng(seed)
    M = sp.random(nv, nv, density=0.3, random_state=rng)
    P = (M.T @ M + sp.diags(rng.uniform(0, 1, nv) * (rng.uniform(size=nv) < 0.6))).tocsc()
    A = sp.random(nc, nv, density=0.4, random_state=rng, format="csr")
    pat = kkt_pattern(P, A)
    pattern = {(int(pat.Li[p]), j) for j in range(pat.n) for p in range(pat.Lp[j], pat.Lp[j + 1])}
    rows = {(int(k), int(pat.Rj[q])) for k in range(pat.n) for q in range(pat.Rp[k], pat.Rp[k + 1])}
    assert rows == pattern and sorted(pat.perm.tolist()) == list(range(pat.n))
    for _ in range(4):
        active = rng.uniform(size=nc) < 0.6
        K, L, D = _dense_ldl_pattern(pat, active, 1e-3)
        nz = {(int(i), int(j)) for i, j in zip(*np.nonzero(np.tril(L, -1)), strict=True)}
        assert nz <= pattern
        variable = pat.perm < nv
        assert np.all(D[variable] > 0) and np.all(D[~variable] < 0)
        assert np.allclose(L @ np.diag(D) @ L.T, K, atol=1e-8 * max(1.0, np.abs(K).max()))


def _checked_library(mpc, tmp_path, prefix):
    need_compiler()
    lib = export_c(mpc, tmp_path / f"{prefix}_src", prefix=prefix)
    so = build_shared(lib, tmp_path / f"{prefix}.so", flags=("-O2", f"-D{prefix.upper()}_POLISH_CHECK"))
    return ctypes.CDLL(str(so))


def test_factorization_never_writes_outside_the_static_pattern(tmp_path):
    """Warm-started runs whose polish certifies, adds and drops rows and is refused: not one write of the numeric
    factorization falls outside the pattern (``<prefix>_polish_outside``, compiled in with ``-D<P>_POLISH_CHECK``)."""
    R = real("float64")
    so = _checked_library(_soft(), tmp_path, "soft")
    so.soft_polish_outside.restype = ctypes.c_long
    so.soft_init()
    polished = 0
    for x in np.random.default_rng(0).uniform([-3.0, -1.0], [3.0, 1.0], size=(12, 2)):
        so.soft_solve(arr(R, np.r_[x, 0.0, 0.0, 0.0]), (R * 20)(), None)
        polished += so.soft_last_polished()
    assert polished >= 3 and so.soft_polish_outside() == 0
    early = LinearMPC(_TWO_INPUTS, 10, np.diag([10.0, 1.0]), 0.1 * np.eye(2), u_bounds=1.0, du_bounds=0.3,
                      x_bounds=([-1.0, -0.4], [1.0, 0.4]), max_iter=50)
    so = _checked_library(early, tmp_path, "early")
    so.early_polish_outside.restype = ctypes.c_long
    so.early_init()
    rng = np.random.default_rng(11)
    for _ in range(12):
        x, r = rng.uniform(-2.0, 2.0, 2), np.array([rng.uniform(-1.0, 1.0), 0.0])
        so.early_solve(arr(R, np.r_[x, 0.0, 0.0, r, 0.0, 0.0]), (R * 20)(), None)
    assert so.early_polish_outside() == 0


_HARNESS = """#include "{p}.c"
int {p}_test_polish(const {p}_real *q, const {p}_real *l, const {p}_real *u, const {p}_real *w, const {p}_real *y,
                    {p}_real *w_out, {p}_real *y_out);
int {p}_test_polish(const {p}_real *q, const {p}_real *l, const {p}_real *u, const {p}_real *w, const {p}_real *y,
                    {p}_real *w_out, {p}_real *y_out)
{{
    int i, ok = fpol_run(q, l, u, w, y);
    for (i = 0; i < {nv}; ++i) {{ w_out[i] = fpol_w[i]; }}
    for (i = 0; i < {nc}; ++i) {{ y_out[i] = fpol_y[i]; }}
    return ok;
}}
"""


def _harness(qp, tmp_path, prefix, precision="float64"):
    """The generated library with its polish callable on given iterates (a C file including ``<prefix>.c``)."""
    need_compiler()
    lib = export_c(qp, tmp_path / f"{prefix}_src", prefix=prefix, precision=precision)
    nv, nc = qp.P.shape[0], qp.A.shape[0]
    harness = lib.directory / f"{prefix}_harness.c"
    harness.write_text(_HARNESS.format(p=prefix, nv=nv, nc=nc))
    own = lib.directory / f"{prefix}.c"
    lib = dataclasses.replace(lib, sources=(harness, *[s for s in lib.sources if s != own]))
    return lib, ctypes.CDLL(str(build_shared(lib, tmp_path / f"{prefix}_harness.so")))


def _python_verdict(qp, q, lo, hi, w, y, eps):
    for delta in DELTAS:                       # as LinearMPC.step
        out = polish(full_hessian(qp.P), q, qp.A, lo, hi, w, y, eps_abs=eps, eps_rel=eps, delta=delta)
        if out is not None:
            return out
    return None


def _doubled(qp):
    """The same QP with every constraint row written twice (each active set then has dependent rows)."""
    return dataclasses.replace(qp, A=sp.csc_matrix(sp.vstack([qp.A, qp.A])), l0=np.r_[qp.l0, qp.l0],
                               u0=np.r_[qp.u0, qp.u0], Gl=np.vstack([qp.Gl, qp.Gl]), Gu=np.vstack([qp.Gu, qp.Gu]),
                               free_rows=None)


@pytest.mark.parametrize("doubled", [False, True], ids=["soft", "rows_twice"])
def test_c_polish_takes_pythons_verdict_on_the_same_iterates(doubled, tmp_path):
    """Perturbed optima of the soft double integrator: the C polish certifies exactly the iterates Python's
    polish certifies, refuses the others, and its certified points are Python's (``1e-9``)."""
    mpc = _soft()
    base = affine_qp(mpc)
    qp = _doubled(base) if doubled else base
    eps = float(qp.settings["eps_abs"])
    _, so = _harness(qp, tmp_path, "hp")
    R = real("float64")
    nv, nc = qp.P.shape[0], qp.A.shape[0]
    rng = np.random.default_rng(3)
    verdicts = {"certified": 0, "refused": 0}
    diffs = []
    for x in rng.uniform([-3.0, -1.0], [3.0, 1.0], size=(4, 2)):
        p = np.r_[x, 0.0, 0.0, 0.0]
        q, lo, hi = base.vectors(p)
        tight = osqp.OSQP()
        tight.setup(sp.triu(base.P, format="csc"), q, base.A, lo, hi, eps_abs=1e-10, eps_rel=1e-10,
                    max_iter=200_000, polishing=True, verbose=False)
        res = tight.solve()
        w0, y0 = res.x, (np.r_[res.y, res.y] / 2 if doubled else res.y)
        q, lo, hi = qp.vectors(p)
        for size in (1e-6, 1e-3, 1e-1, 1.0):
            w = w0 + size * rng.standard_normal(nv) * np.maximum(1.0, np.abs(w0))
            y = y0 + size * rng.standard_normal(nc) * np.maximum(1.0, np.abs(y0))
            py = _python_verdict(qp, q, lo, hi, w, y, eps)
            wc, yc = (R * nv)(), (R * nc)()
            ok = so.hp_test_polish(arr(R, q), arr(R, np.where(np.isfinite(lo), lo, -OSQP_INFTY)),
                                   arr(R, np.where(np.isfinite(hi), hi, OSQP_INFTY)), arr(R, w), arr(R, y), wc, yc)
            assert bool(ok) == (py is not None), (size, ok)
            verdicts["certified" if ok else "refused"] += 1
            if ok:
                diffs.append(float(np.abs(np.array(wc[:]) - py[0]).max()) / max(1.0, float(np.abs(py[0]).max())))
    print(f"{'rows twice' if doubled else 'soft'}: {verdicts}, max |w C - Python| / max(1, |w|) "
          f"{max(diffs, default=0):.3g}")
    assert verdicts["certified"] >= 4 and verdicts["refused"] >= 2
    assert max(diffs) <= 1e-9


def test_float32_sparse_polish_builds_and_certifies(tmp_path):
    """float32 (``eps = 1e-4``): the library compiles strict and its polish certifies OSQP's stops."""
    _, so = compile_library(_soft(eps=1e-4), tmp_path, "float32", prefix="soft")
    R = real("float32")
    so.soft_init()
    polished = 0
    for x in np.random.default_rng(0).uniform([-3.0, -1.0], [3.0, 1.0], size=(30, 2)):
        st = so.soft_solve(arr(R, np.r_[x, 0.0, 0.0, 0.0]), (R * 20)(), None)
        assert st == next(int(s.value) for s in osqp.SolverStatus if s.name == "OSQP_SOLVED")
        polished += so.soft_last_polished()
    assert polished >= 1
