"""C text of the active-set polish of the generated MPC: :func:`fishocp.methods.qp_polish.polish` in C99.

When the generated OSQP stops short of its tolerance (``OSQP_SOLVED_INACCURATE`` or
``OSQP_MAX_ITER_REACHED`` -- typically a soft state box that must be violated, whose slack
rows carry multipliers of the size of ``soft_weight``), ``<prefix>_solve`` does what
:meth:`fishocp.LinearMPC.step` does: it takes the rows OSQP's last iterate ``(w, y)`` holds
at a bound as equalities, solves the reduced KKT system

.. math::

    \\begin{bmatrix} P + \\delta I & A_a^T \\\\ A_a & -\\delta I \\end{bmatrix}
    \\begin{bmatrix} w \\\\ y_a \\end{bmatrix} = \\begin{bmatrix} -q \\\\ b_a \\end{bmatrix}

(``L D L^T`` without pivoting over a static sparsity pattern, then ``REFINE`` steps of iterative
refinement against the unregularised matrix), adds the most violated free row or drops the row whose
multiplier has the most wrong sign, one a round, at most ``ROUNDS`` rounds, and tries the
regularisations ``DELTAS`` in turn.  The point replaces OSQP's only when it passes OSQP's own
termination test (primal and dual residuals, duality gap with OSQP's scales, multiplier
signs); then the step returns ``OSQP_SOLVED`` and OSQP is warm-started from it.  Otherwise
the outputs and status stay OSQP's.  The rule, thresholds and order of the decisions are
those of the Python function, so the C and Python steps take the same decisions up to
rounding.

The factorization.  The system is written over *all* constraint rows, an inactive row decoupled
(its row and column zero, ``-1`` on the diagonal, so its multiplier is 0): the matrix is
quasi-definite for every active set and its pattern is that of the KKT matrix with every row
active, whose symbolic factorization (minimum-degree ordering, elimination tree, pattern of
``L``) :mod:`.kkt_pattern` computes when the code is generated.  Each round computes the numbers
of ``L`` and ``D`` row by row over that pattern (an up-looking ``L D L^T``) and stops on a zero
pivot.  Compiled with ``-D<P>_POLISH_CHECK``, the factorization also counts its writes outside the
pattern (``<prefix>_polish_outside()``, 0 by construction; the tests check it).

Storage is static and sized at generation time: the pattern, ``P`` (both triangles) and ``A`` (by
rows) unscaled (OSQP's workspace holds them scaled) are ``static const`` arrays; the RAM is the
``nnz(L)`` numbers of ``L``, ``D`` and the vectors of length ``n_variables + n_constraints``
(:func:`polish_ram`, written in the header).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from fishocp.methods.qp_polish import DELTAS, REFINE, ROUNDS

from .cwriter import Precision, c_array, c_literal
from .kkt_pattern import KKTPattern, kkt_pattern

__all__ = ["POLISH_DELTAS", "full_hessian", "polish_header", "polish_source", "polish_pattern", "polish_ram",
           "polish_info"]

POLISH_DELTAS: dict[Precision, tuple[float, ...]] = {Precision.FLOAT64: DELTAS, Precision.FLOAT32: DELTAS}
"""Regularisations tried in turn: those of :meth:`fishocp.LinearMPC.step` in both precisions.  In float32
``1e-9`` is below the rounding of ``P``'s unit-size entries, but the pivots and the refinement against
the unregularised matrix do not need it where the active rows are independent: on the double integrator
of ``tests/test_linear_mpc_soft.py`` (200 starts, ``eps = 1e-4``) these certified 200 of 200 float32 steps
in both formulations with the sparse ``L D L^T`` (and with the dense LU this polish had before);
``(1e-6, 1e-4)`` certified 199 of 200 in each (measured with the dense LU)."""


def _unscaled(P_full: sp.spmatrix, A: sp.spmatrix) -> tuple[sp.csc_matrix, sp.csr_matrix]:
    Pc = sp.csc_matrix(P_full, copy=True)
    Pc.sum_duplicates()
    Pc.sort_indices()
    Ar = sp.csr_matrix(A, copy=True)
    Ar.sum_duplicates()
    Ar.sort_indices()
    return Pc, Ar


def polish_pattern(P_full: sp.spmatrix, A: sp.spmatrix) -> KKTPattern:
    """The static symbolic factorization the generated polish uses (:func:`.kkt_pattern.kkt_pattern`)."""
    Pc, Ar = _unscaled(P_full, A)
    return kkt_pattern(Pc, Ar)


def _ram_arrays(pat: KKTPattern) -> list[tuple[str, str, int]]:
    """``(kind, name, length)`` of every static array the polish writes (kind ``real``, ``int``, ``char``)."""
    nv, nc, n = pat.nv, pat.nc, pat.n
    return [("real", "fpol_Lx", max(pat.nnz_l, 1)), ("real", "fpol_D", n), ("real", "fpol_x", n),
            ("char", "fpol_low", nc), ("char", "fpol_up", nc),
            ("real", "fpol_w", nv), ("real", "fpol_y", nc), ("real", "fpol_Aw", nc), ("real", "fpol_Pw", nv),
            ("real", "fpol_Aty", nv), ("real", "fpol_rhs", n), ("real", "fpol_sol", n), ("real", "fpol_res", n),
            ("int", "fpol_last", 1)]


def polish_ram(pat: KKTPattern, prec: Precision) -> int:
    """Bytes of the static RAM of the polish (its writable arrays; ``int`` of 4 bytes), padding aside."""
    size = {"real": 4 if prec is Precision.FLOAT32 else 8, "int": 4, "char": 1}
    return sum(size[k] * m for k, _, m in _ram_arrays(pat))


def _solve_work(pat: KKTPattern) -> int:
    """Multiply-adds of one solve with the factors: ``2 nnz(L)`` and ``n`` divisions."""
    return 2 * pat.nnz_l + pat.n


def _worst_case(pat: KKTPattern, prec: Precision) -> int:
    """Multiply-adds of the factorizations and solves of one polish at most (every round, both regularisations)."""
    return len(POLISH_DELTAS[prec]) * ROUNDS * (pat.work() + (1 + REFINE) * _solve_work(pat))


def polish_info(pat: KKTPattern, prec: Precision) -> dict[str, object]:
    """The manifest entry ``info["polish"]``."""
    return {"kkt_dimension": pat.n, "kkt_nonzeros": int(pat.Kp[-1]), "l_nonzeros": pat.nnz_l,
            "factor_flops": pat.work(), "worst_case_flops": _worst_case(pat, prec), "ram_bytes": polish_ram(pat, prec),
            "deltas": list(POLISH_DELTAS[prec])}


def polish_header(P: str, prefix: str, pat: KKTPattern, prec: Precision) -> list[str]:
    """Header lines: the worst-case cost and RAM of the polish and ``<prefix>_last_polished``."""
    return ["/* Active-set polish of OSQP's last iterate when OSQP stops short (SOLVED_INACCURATE or",
            "   MAX_ITER_REACHED), as LinearMPC.step in Python: the step returns SOLVED only when the polished",
            "   point passes OSQP's own termination test; otherwise status and outputs stay OSQP's.",
            f"   Worst case per solve: {len(POLISH_DELTAS[prec])} regularisations x {ROUNDS} rounds, each one sparse",
            f"   LDL^T over the static pattern of the KKT matrix of dimension {P}_POLISH_KKT_DIM ({pat.work()}",
            f"   multiply-adds, nnz(L) = {P}_POLISH_L_NNZ) and {1 + REFINE} solves of {_solve_work(pat)} each, "
            f"{_worst_case(pat, prec)} in all",
            f"   (plus the O(nnz(A)) products of each round); static RAM {polish_ram(pat, prec)} B (L, D and the "
            "vectors; the pattern is const). */",
            f"#define {P}_POLISH 1",
            f"#define {P}_POLISH_KKT_DIM {pat.n}  /* n_variables + n_constraints */",
            f"#define {P}_POLISH_L_NNZ {pat.nnz_l}  /* entries of L below the diagonal */",
            f"#define {P}_POLISH_RAM_BYTES {polish_ram(pat, prec)}",
            f"#define {P}_POLISH_ROUNDS {ROUNDS}",
            f"/* 1 when the outputs of the last solve are the polished point (its status is then {P}_SOLVED) */",
            f"int {prefix}_last_polished(void);",
            f"#ifdef {P}_POLISH_CHECK",
            "/* writes of the factorization outside the static pattern since start-up (0 by construction) */",
            f"long {prefix}_polish_outside(void);",
            "#endif"]


_FACTOR = r"""
/* the KKT matrix of the active set (inactive rows decoupled) with regularisation delta, entry p of FPOL_KI */
static @R@ fpol_entry(int p, int k, @R@ delta)
{
    int s = FPOL_KS[p];
    int act = s >= 0 && (fpol_low[s] || fpol_up[s]);
    if (FPOL_KI[p] == k) {  /* diagonal */
        if (FPOL_PERM[k] < @NV@) { return FPOL_KX[p] + delta; }
        return act ? -delta : -1;
    }
    return (s < 0 || act) ? FPOL_KX[p] : 0;
}

/* L D L^T of that matrix over the static pattern, row by row; 0 on a zero or non-finite pivot */
static int fpol_factor(@R@ delta)
{
    int k, p, q, j, e;
    @R@ d, yj, lkj;
    for (k = 0; k < @N@; ++k) { fpol_x[k] = 0; }
    for (k = 0; k < @N@; ++k) {
@MARK@
        for (p = FPOL_KP[k]; p < FPOL_KP[k + 1]; ++p) {
@CHECK_K@
            fpol_x[FPOL_KI[p]] = fpol_entry(p, k, delta);
        }
        d = fpol_x[k];
        fpol_x[k] = 0;
        for (q = FPOL_RP[k]; q < FPOL_RP[k + 1]; ++q) {
            j = FPOL_RJ[q];
            e = FPOL_RPOS[q];  /* where L(k, j) goes */
            yj = fpol_x[j];
            fpol_x[j] = 0;
            for (p = FPOL_LP[j]; p < e; ++p) {
@CHECK_L@
                fpol_x[FPOL_LI[p]] -= fpol_Lx[p] * yj;
            }
            lkj = yj / fpol_D[j];
            d -= lkj * yj;
            fpol_Lx[e] = lkj;
        }
        if (d == 0 || d - d != 0) { return 0; }
        fpol_D[k] = d;
    }
    return 1;
}

/* b = K^{-1} b with the factors (b in the original order; fpol_x holds the permuted vector) */
static void fpol_ldlsolve(@R@ *b)
{
    int j, p;
    for (j = 0; j < @N@; ++j) { fpol_x[j] = b[FPOL_PERM[j]]; }
    for (j = 0; j < @N@; ++j) {
        for (p = FPOL_LP[j]; p < FPOL_LP[j + 1]; ++p) { fpol_x[FPOL_LI[p]] -= fpol_Lx[p] * fpol_x[j]; }
    }
    for (j = 0; j < @N@; ++j) { fpol_x[j] /= fpol_D[j]; }
    for (j = @N@ - 1; j >= 0; --j) {
        for (p = FPOL_LP[j]; p < FPOL_LP[j + 1]; ++p) { fpol_x[j] -= fpol_Lx[p] * fpol_x[FPOL_LI[p]]; }
    }
    for (j = 0; j < @N@; ++j) { b[FPOL_PERM[j]] = fpol_x[j]; }
}

/* the KKT point with the rows fpol_low at l and fpol_up at u as equalities -> fpol_w, fpol_y */
static int fpol_reduced(const @R@ *q, const @R@ *l, const @R@ *u, @R@ delta)
{
    int i, j, k, it;
    @R@ acc;
    for (j = 0; j < @NV@; ++j) { fpol_rhs[j] = -q[j]; }
    for (i = 0; i < @NC@; ++i) { fpol_rhs[@NV@ + i] = fpol_low[i] ? l[i] : (fpol_up[i] ? u[i] : 0); }
    if (!fpol_factor(delta)) { return 0; }
    for (i = 0; i < @N@; ++i) { fpol_sol[i] = fpol_rhs[i]; }
    fpol_ldlsolve(fpol_sol);
    for (it = 0; it < @REFINE@; ++it) {  /* refinement against the unregularised matrix */
        fpol_Pmul(fpol_sol, fpol_res);
        for (j = 0; j < @NV@; ++j) { fpol_res[j] = fpol_rhs[j] - fpol_res[j]; }
        for (i = 0; i < @NC@; ++i) {
            if (!fpol_low[i] && !fpol_up[i]) { fpol_res[@NV@ + i] = 0; continue; }
            acc = 0;
            for (k = AL_RP[i]; k < AL_RP[i + 1]; ++k) {
                fpol_res[AL_CI[k]] -= AL_AX[k] * fpol_sol[@NV@ + i];
                acc += AL_AX[k] * fpol_sol[AL_CI[k]];
            }
            fpol_res[@NV@ + i] = fpol_rhs[@NV@ + i] - acc;
        }
        fpol_ldlsolve(fpol_res);
        for (i = 0; i < @N@; ++i) { fpol_sol[i] += fpol_res[i]; }
    }
    for (i = 0; i < @N@; ++i) { if (fpol_sol[i] - fpol_sol[i] != 0) { return 0; } }  /* inf or nan */
    for (j = 0; j < @NV@; ++j) { fpol_w[j] = fpol_sol[j]; }
    for (i = 0; i < @NC@; ++i) { fpol_y[i] = (fpol_low[i] || fpol_up[i]) ? fpol_sol[@NV@ + i] : 0; }
    return 1;
}
"""

_CHECK = {"@MARK@": ("#ifdef @P@_POLISH_CHECK\n"
                     "        for (q = FPOL_RP[k]; q < FPOL_RP[k + 1]; ++q) { fpol_mark[FPOL_RJ[q]] = k; }\n"
                     "        fpol_mark[k] = k;\n"
                     "#endif"),
          "@CHECK_K@": ("#ifdef @P@_POLISH_CHECK\n"
                        "            if (fpol_mark[FPOL_KI[p]] != k) { ++fpol_outside; }\n"
                        "#endif"),
          "@CHECK_L@": ("#ifdef @P@_POLISH_CHECK\n"
                        "                if (FPOL_LI[p] >= k || fpol_mark[FPOL_LI[p]] != k) { ++fpol_outside; }\n"
                        "#endif")}


def _factor_source(pat: KKTPattern, R: str, P: str) -> list[str]:
    text = _FACTOR
    for key, block in _CHECK.items():
        text = text.replace(key, block)
    for key, val in (("@R@", R), ("@P@", P), ("@NV@", str(pat.nv)), ("@NC@", str(pat.nc)), ("@N@", str(pat.n)),
                     ("@REFINE@", str(REFINE))):
        text = text.replace(key, val)
    return text.strip("\n").split("\n") + [""]


def polish_source(pat: KKTPattern, P_full: sp.spmatrix, A: sp.spmatrix, R: str, prec: Precision, prefix: str,
                  P: str) -> list[str]:
    """Static data and functions of ``<prefix>.c``: ``fpol_run(q, l, u, w, y)`` (1 = certified point in ``fpol_w``)."""
    nv, nc, n = pat.nv, pat.nc, pat.n
    Pc, Ar = _unscaled(P_full, A)
    lit = lambda x: c_literal(x, prec)  # noqa: E731
    deltas = POLISH_DELTAS[prec]
    # where each entry L(k, j) of the row pattern sits in the column pattern
    rpos = np.empty(pat.nnz_l, dtype=np.int64)
    fill = pat.Lp[:-1].copy()
    for k in range(n):
        for q in range(pat.Rp[k], pat.Rp[k + 1]):
            j = pat.Rj[q]
            rpos[q] = fill[j]
            fill[j] += 1
    ram = {name: (kind, m) for kind, name, m in _ram_arrays(pat)}
    ctype = {"real": R, "int": "int", "char": "signed char"}

    def decl(*names: str) -> str:
        kind = ram[names[0]][0]
        return f"static {ctype[kind]} " + ", ".join(f"{m}[{ram[m][1]}]" for m in names) + ";"

    L = [f"/* ---- active-set polish (fishocp.methods.qp_polish; see {prefix}.h for its cost) ---- */",
         "/* P unscaled, both triangles, by columns */",
         c_array("int", "PL_CP", Pc.indptr), c_array("int", "PL_RI", Pc.indices), c_array(R, "PL_PX", Pc.data, prec),
         "/* A unscaled, by rows */",
         c_array("int", "AL_RP", Ar.indptr), c_array("int", "AL_CI", Ar.indices), c_array(R, "AL_AX", Ar.data, prec),
         f"static const {R} FPOL_DELTAS[{len(deltas)}] = {{{', '.join(lit(d) for d in deltas)}}};",
         f"/* static symbolic LDL^T of the KKT matrix with every row active ({n} x {n}): pivot order (original",
         f"   index: variable j < {nv}, row i of A at {nv} + i), upper triangle permuted by columns (diagonal last)",
         "   with the constraint row of each entry (-1: P), unregularised values */",
         c_array("int", "FPOL_PERM", pat.perm), c_array("int", "FPOL_KP", pat.Kp), c_array("int", "FPOL_KI", pat.Ki),
         c_array("int", "FPOL_KS", pat.Ksrc), c_array(R, "FPOL_KX", pat.Kval, prec),
         "/* pattern of L below the diagonal: by columns (rows ascending), by rows with each entry's place by columns */",
         c_array("int", "FPOL_LP", pat.Lp), c_array("int", "FPOL_LI", pat.Li),
         c_array("int", "FPOL_RP", pat.Rp), c_array("int", "FPOL_RJ", pat.Rj), c_array("int", "FPOL_RPOS", rpos),
         f"/* RAM: {polish_ram(pat, prec)} B */",
         decl("fpol_Lx", "fpol_D", "fpol_x") + "  /* L, D, permuted work vector */",
         decl("fpol_low", "fpol_up"),
         decl("fpol_w", "fpol_y", "fpol_Aw", "fpol_Pw", "fpol_Aty"),
         decl("fpol_rhs", "fpol_sol", "fpol_res"),
         "static int fpol_last;",
         f"#ifdef {P}_POLISH_CHECK",
         f"static int fpol_mark[{n}];", "static long fpol_outside;",
         f"long {prefix}_polish_outside(void)", "{", "    return fpol_outside;", "}",
         "#endif", "",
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
         *_factor_source(pat, R, P),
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
