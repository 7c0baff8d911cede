"""C text of the active-set polish of the generated MPC: :func:`fishocp.methods.qp_polish.polish` in C99.

When the generated OSQP stops short of its tolerance (``OSQP_SOLVED_INACCURATE`` or
``OSQP_MAX_ITER_REACHED`` -- typically a soft state box that must be violated, whose slack
rows carry multipliers of the size of ``soft_weight``), ``<prefix>_solve`` does what
:meth:`fishocp.LinearMPC.step` does: it takes the rows OSQP's last iterate ``(w, y)`` holds
at a bound as equalities, solves the reduced KKT system

.. math::

    \\begin{bmatrix} P + \\delta I & A_a^T \\\\ A_a & -\\delta I \\end{bmatrix}
    \\begin{bmatrix} w \\\\ y_a \\end{bmatrix} = \\begin{bmatrix} -q \\\\ b_a \\end{bmatrix}

(dense LU with partial pivoting, then ``REFINE`` steps of iterative refinement against the
unregularised matrix), adds the most violated free row or drops the row whose multiplier
has the most wrong sign, one a round, at most ``ROUNDS`` rounds, and tries the
regularisations ``DELTAS`` in turn.  The point replaces OSQP's only when it passes OSQP's own
termination test (primal and dual residuals, duality gap with OSQP's scales, multiplier
signs); then the step returns ``OSQP_SOLVED`` and OSQP is warm-started from it.  Otherwise
the outputs and status stay OSQP's.  The rule, thresholds and order of the decisions are
those of the Python function, so the C and Python steps take the same decisions up to
rounding.

Storage is static and sized at generation time: the KKT matrix is at most ``n_variables +
n_constraints`` square (every row active); ``P`` (both triangles) and ``A`` (by rows) are
kept unscaled as ``static const`` arrays (OSQP's workspace holds them scaled).
"""
from __future__ import annotations

import scipy.sparse as sp

from fishocp.methods.qp_polish import DELTAS, REFINE, ROUNDS

from .cwriter import Precision, c_array, c_literal

__all__ = ["POLISH_DELTAS", "full_hessian", "polish_header", "polish_source", "polish_dimension"]

POLISH_DELTAS: dict[Precision, tuple[float, ...]] = {Precision.FLOAT64: DELTAS, Precision.FLOAT32: DELTAS}
"""Regularisations tried in turn: those of :meth:`fishocp.LinearMPC.step` in both precisions.  In float32
``1e-9`` is below the rounding of ``P``'s unit-size entries, but the LU pivots and the refinement against
the unregularised matrix do not need it where the active rows are independent: on the double integrator
of ``tests/test_linear_mpc_soft.py`` (200 starts, ``eps = 1e-4``) these certified 200 of 200 float32 steps
in both formulations, ``(1e-6, 1e-4)`` 199 of 200 in each."""


def polish_dimension(nv: int, nc: int) -> int:
    """Largest reduced KKT system: every variable and every constraint row active."""
    return nv + nc


def polish_header(P: str, prefix: str, nv: int, nc: int, prec: Precision) -> list[str]:
    """Header lines: the worst-case cost of the polish and ``<prefix>_last_polished``."""
    nk = polish_dimension(nv, nc)
    size = 4 if prec is Precision.FLOAT32 else 8
    return ["/* Active-set polish of OSQP's last iterate when OSQP stops short (SOLVED_INACCURATE or",
            "   MAX_ITER_REACHED), as LinearMPC.step in Python: the step returns SOLVED only when the polished",
            "   point passes OSQP's own termination test; otherwise status and outputs stay OSQP's.",
            f"   Worst case per solve: {len(POLISH_DELTAS[prec])} regularisations x {ROUNDS} rounds, each one dense LU",
            f"   (partial pivoting, n^3/3 multiply-adds) of the KKT system of dimension n <= {P}_POLISH_KKT_DIM and",
            f"   {1 + REFINE} triangular solves; static RAM {nk}^2 reals (~{nk * nk * size} B) for that matrix. */",
            f"#define {P}_POLISH 1",
            f"#define {P}_POLISH_KKT_DIM {nk}  /* n_variables + n_constraints */",
            f"#define {P}_POLISH_ROUNDS {ROUNDS}",
            f"/* 1 when the outputs of the last solve are the polished point (its status is then {P}_SOLVED) */",
            f"int {prefix}_last_polished(void);"]


def polish_source(P_full: sp.spmatrix, A: sp.spmatrix, R: str, prec: Precision, prefix: str, P: str) -> list[str]:
    """Static data and functions of ``<prefix>.c``: ``fpol_run(q, l, u, w, y)`` (1 = certified point in ``fpol_w``)."""
    nv, nc = P_full.shape[0], A.shape[0]
    nk = polish_dimension(nv, nc)
    Pc = sp.csc_matrix(P_full)
    Pc.sum_duplicates()
    Pc.sort_indices()
    Ar = sp.csr_matrix(A)
    Ar.sum_duplicates()
    Ar.sort_indices()
    lit = lambda x: c_literal(x, prec)  # noqa: E731
    deltas = POLISH_DELTAS[prec]
    L = [f"/* ---- active-set polish (fishocp.methods.qp_polish; see {prefix}.h for its cost) ---- */",
         "/* P unscaled, both triangles, by columns */",
         c_array("int", "PL_CP", Pc.indptr), c_array("int", "PL_RI", Pc.indices), c_array(R, "PL_PX", Pc.data, prec),
         "/* A unscaled, by rows */",
         c_array("int", "AL_RP", Ar.indptr), c_array("int", "AL_CI", Ar.indices), c_array(R, "AL_AX", Ar.data, prec),
         f"static const {R} FPOL_DELTAS[{len(deltas)}] = {{{', '.join(lit(d) for d in deltas)}}};",
         f"static {R} fpol_K[{nk * nk}];  /* the reduced KKT matrix, then its LU factors (row-major) */",
         f"static int fpol_perm[{nk}], fpol_act[{nc}];",
         f"static signed char fpol_low[{nc}], fpol_up[{nc}];",
         f"static {R} fpol_w[{nv}], fpol_y[{nc}], fpol_Aw[{nc}], fpol_Pw[{nv}], fpol_Aty[{nv}];",
         f"static {R} fpol_rhs[{nk}], fpol_sol[{nk}], fpol_res[{nk}];",
         "static int fpol_last;", "",
         f"int {prefix}_last_polished(void)", "{", "    return fpol_last;", "}", "",
         f"static {R} fpol_abs({R} v) {{ return v < 0 ? -v : v; }}",
         f"static {R} fpol_max({R} a, {R} b) {{ return a > b ? a : b; }}",
         f"static {R} fpol_clip({R} v, {R} lo, {R} hi) {{ return v < lo ? lo : (v > hi ? hi : v); }}", "",
         f"static void fpol_Amul(const {R} *w, {R} *out)  /* out = A w */", "{", "    int i, k;", f"    {R} acc;",
         f"    for (i = 0; i < {nc}; ++i) {{",
         "        acc = 0;",
         "        for (k = AL_RP[i]; k < AL_RP[i + 1]; ++k) { acc += AL_AX[k] * w[AL_CI[k]]; }",
         "        out[i] = acc;", "    }", "}", "",
         f"static void fpol_Pmul(const {R} *w, {R} *out)  /* out = P w */", "{", "    int j, k;",
         f"    for (j = 0; j < {nv}; ++j) {{ out[j] = 0; }}",
         f"    for (j = 0; j < {nv}; ++j) {{",
         "        for (k = PL_CP[j]; k < PL_CP[j + 1]; ++k) { out[PL_RI[k]] += PL_PX[k] * w[j]; }", "    }", "}", "",
         f"static void fpol_Atmul(const {R} *y, {R} *out)  /* out = A' y */", "{", "    int i, k;",
         f"    for (i = 0; i < {nv}; ++i) {{ out[i] = 0; }}",
         f"    for (i = 0; i < {nc}; ++i) {{",
         "        if (y[i] == 0) { continue; }",
         "        for (k = AL_RP[i]; k < AL_RP[i + 1]; ++k) { out[AL_CI[k]] += AL_AX[k] * y[i]; }", "    }", "}", "",
         "/* LU with partial pivoting of fpol_K (n x n) in place; 0 on a zero pivot (singular) */",
         "static int fpol_lu(int n)", "{", "    int i, j, k, p;", f"    {R} m, t;",
         "    for (k = 0; k < n; ++k) {",
         "        p = k;", "        m = fpol_abs(fpol_K[k * n + k]);",
         "        for (i = k + 1; i < n; ++i) {",
         "            t = fpol_abs(fpol_K[i * n + k]);", "            if (t > m) { m = t; p = i; }", "        }",
         "        fpol_perm[k] = p;", "        if (m == 0) { return 0; }",
         "        if (p != k) {",
         "            for (j = 0; j < n; ++j) { t = fpol_K[k * n + j]; fpol_K[k * n + j] = fpol_K[p * n + j]; "
         "fpol_K[p * n + j] = t; }",
         "        }",
         "        for (i = k + 1; i < n; ++i) {",
         "            if (fpol_K[i * n + k] == 0) { continue; }",
         "            t = fpol_K[i * n + k] / fpol_K[k * n + k];", "            fpol_K[i * n + k] = t;",
         "            for (j = k + 1; j < n; ++j) { fpol_K[i * n + j] -= t * fpol_K[k * n + j]; }", "        }",
         "    }", "    return 1;", "}", "",
         "/* b = K^{-1} b with the factors of fpol_lu */",
         f"static void fpol_lusolve(int n, {R} *b)", "{", "    int i, j;", f"    {R} t;",
         "    for (i = 0; i < n; ++i) {",
         "        if (fpol_perm[i] != i) { t = b[i]; b[i] = b[fpol_perm[i]]; b[fpol_perm[i]] = t; }", "    }",
         "    for (i = 0; i < n; ++i) {",
         "        for (j = 0; j < i; ++j) { b[i] -= fpol_K[i * n + j] * b[j]; }", "    }",
         "    for (i = n - 1; i >= 0; --i) {",
         "        for (j = i + 1; j < n; ++j) { b[i] -= fpol_K[i * n + j] * b[j]; }",
         "        b[i] /= fpol_K[i * n + i];", "    }", "}", "",
         "/* the KKT point with the rows fpol_low at l and fpol_up at u as equalities -> fpol_w, fpol_y */",
         f"static int fpol_reduced(const {R} *q, const {R} *l, const {R} *u, {R} delta)", "{",
         "    int na = 0, n, i, j, k, r, it;", f"    {R} acc;",
         f"    for (i = 0; i < {nc}; ++i) {{ if (fpol_low[i] || fpol_up[i]) {{ fpol_act[na++] = i; }} }}",
         f"    n = {nv} + na;",
         "    for (i = 0; i < n * n; ++i) { fpol_K[i] = 0; }",
         f"    for (j = 0; j < {nv}; ++j) {{",
         "        for (k = PL_CP[j]; k < PL_CP[j + 1]; ++k) { fpol_K[PL_RI[k] * n + j] = PL_PX[k]; }",
         "        fpol_K[j * n + j] += delta;", "        fpol_rhs[j] = -q[j];", "    }",
         "    for (r = 0; r < na; ++r) {", "        i = fpol_act[r];",
         "        for (k = AL_RP[i]; k < AL_RP[i + 1]; ++k) {",
         f"            fpol_K[({nv} + r) * n + AL_CI[k]] = AL_AX[k];",
         f"            fpol_K[AL_CI[k] * n + {nv} + r] = AL_AX[k];", "        }",
         f"        fpol_K[({nv} + r) * n + {nv} + r] = -delta;",
         f"        fpol_rhs[{nv} + r] = fpol_low[i] ? l[i] : u[i];", "    }",
         "    if (!fpol_lu(n)) { return 0; }",
         "    for (i = 0; i < n; ++i) { fpol_sol[i] = fpol_rhs[i]; }",
         "    fpol_lusolve(n, fpol_sol);",
         f"    for (it = 0; it < {REFINE}; ++it) {{  /* refinement against the unregularised matrix */",
         "        fpol_Pmul(fpol_sol, fpol_res);",
         f"        for (j = 0; j < {nv}; ++j) {{ fpol_res[j] = fpol_rhs[j] - fpol_res[j]; }}",
         "        for (r = 0; r < na; ++r) {", "            i = fpol_act[r];", "            acc = 0;",
         "            for (k = AL_RP[i]; k < AL_RP[i + 1]; ++k) {",
         f"                fpol_res[AL_CI[k]] -= AL_AX[k] * fpol_sol[{nv} + r];",
         "                acc += AL_AX[k] * fpol_sol[AL_CI[k]];", "            }",
         f"            fpol_res[{nv} + r] = fpol_rhs[{nv} + r] - acc;", "        }",
         "        fpol_lusolve(n, fpol_res);",
         "        for (i = 0; i < n; ++i) { fpol_sol[i] += fpol_res[i]; }", "    }",
         "    for (i = 0; i < n; ++i) { if (fpol_sol[i] - fpol_sol[i] != 0) { return 0; } }  /* inf or nan */",
         f"    for (j = 0; j < {nv}; ++j) {{ fpol_w[j] = fpol_sol[j]; }}",
         f"    for (i = 0; i < {nc}; ++i) {{ fpol_y[i] = 0; }}",
         f"    for (r = 0; r < na; ++r) {{ fpol_y[fpol_act[r]] = fpol_sol[{nv} + r]; }}",
         "    return 1;", "}", "",
         "/* polish (w, y) with regularisation delta; 1 when the point in fpol_w, fpol_y passes OSQP's test */",
         f"static int fpol_try(const {R} *q, const {R} *l, const {R} *u, const {R} *w, const {R} *y, {R} delta)", "{",
         "    int i, round, bi, ai, pi, eq;",
         f"    {R} z, v, bmax, amax, pmax, prim, dual, nAw, nz, nPw, nAty, nq, support, wPw, qw, tol;",
         f"    const {R} ea = {P}_EPS_ABS, er = {P}_EPS_REL;",
         "    fpol_Amul(w, fpol_Aw);",
         f"    for (i = 0; i < {nc}; ++i) {{",
         "        z = fpol_clip(fpol_Aw[i], l[i], u[i]);",
         "        fpol_low[i] = (signed char)(l[i] == u[i] || z - l[i] < -y[i]);",
         "        fpol_up[i] = (signed char)(!fpol_low[i] && u[i] - z < y[i]);", "    }",
         f"    for (round = 0; round < {ROUNDS}; ++round) {{",
         "        if (!fpol_reduced(q, l, u, delta)) { return 0; }",
         "        fpol_Amul(fpol_w, fpol_Aw);",
         "        bmax = amax = pmax = 0;", "        bi = ai = pi = -1;",
         f"        for (i = 0; i < {nc}; ++i) {{",
         "            if (!fpol_low[i] && !fpol_up[i]) {  /* violations of the free rows */",
         "                v = l[i] - fpol_Aw[i];", "                if (v > ea && v > bmax) { bmax = v; bi = i; }",
         "                v = fpol_Aw[i] - u[i];", "                if (v > ea && v > amax) { amax = v; ai = i; }",
         "            }",
         "            v = (fpol_low[i] && l[i] != u[i]) ? fpol_y[i] : (fpol_up[i] ? -fpol_y[i] : 0);  /* wrong signs */",
         "            if (v > ea && v > pmax) { pmax = v; pi = i; }", "        }",
         "        if (bi < 0 && ai < 0 && pi < 0) { break; }",
         "        if (bi >= 0 || ai >= 0) {  /* one row a round */",
         "            if (bmax >= amax) { fpol_low[bi] = 1; } else { fpol_up[ai] = 1; }",
         "        } else {", "            fpol_low[pi] = fpol_up[pi] = 0;", "        }", "    }",
         "    prim = nAw = nz = support = 0;",
         f"    for (i = 0; i < {nc}; ++i) {{",
         "        eq = l[i] == u[i];",
         "        if ((fpol_low[i] && !eq && fpol_y[i] > ea) || (fpol_up[i] && fpol_y[i] < -ea)) { return 0; }",
         "        z = fpol_clip(fpol_Aw[i], l[i], u[i]);",
         "        prim = fpol_max(prim, fpol_abs(fpol_Aw[i] - z));",
         "        nAw = fpol_max(nAw, fpol_abs(fpol_Aw[i]));", "        nz = fpol_max(nz, fpol_abs(z));",
         "        support += fpol_y[i] * (fpol_low[i] ? l[i] : (fpol_up[i] ? u[i] : 0));", "    }",
         "    fpol_Pmul(fpol_w, fpol_Pw);", "    fpol_Atmul(fpol_y, fpol_Aty);",
         "    dual = nPw = nAty = nq = wPw = qw = 0;",
         f"    for (i = 0; i < {nv}; ++i) {{",
         "        dual = fpol_max(dual, fpol_abs(fpol_Pw[i] + q[i] + fpol_Aty[i]));",
         "        nPw = fpol_max(nPw, fpol_abs(fpol_Pw[i]));", "        nAty = fpol_max(nAty, fpol_abs(fpol_Aty[i]));",
         "        nq = fpol_max(nq, fpol_abs(q[i]));",
         "        wPw += fpol_w[i] * fpol_Pw[i];", "        qw += q[i] * fpol_w[i];", "    }",
         "    if (prim > ea + er * fpol_max(nAw, nz)) { return 0; }",
         "    if (dual > ea + er * fpol_max(nPw, fpol_max(nAty, nq))) { return 0; }",
         "    tol = ea + er * fpol_max(fpol_abs(wPw), fpol_max(fpol_abs(qw), fpol_abs(support)));",
         "    return fpol_abs(wPw + qw + support) <= tol;", "}", "",
         "/* the regularisations in turn (the larger one: dependent active rows), as LinearMPC.step */",
         f"static int fpol_run(const {R} *q, const {R} *l, const {R} *u, const {R} *w, const {R} *y)", "{",
         "    int k;",
         f"    for (k = 0; k < {len(deltas)}; ++k) {{ if (fpol_try(q, l, u, w, y, FPOL_DELTAS[k])) {{ return 1; }} }}",
         "    return 0;", "}", ""]
    return L


def full_hessian(P: sp.spmatrix) -> sp.csc_matrix:
    """Both triangles of ``P`` from its upper triangle (what :class:`~fishocp.io.codegen.mpc.AffineQP` reads)."""
    U = sp.triu(sp.csc_matrix(P), format="csc")
    return sp.csc_matrix(U + sp.triu(U, k=1).T)
