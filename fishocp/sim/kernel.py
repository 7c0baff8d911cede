"""Exact numpy evaluation of a CasADi SX step Function over a batch of runs.

A per-run loop calls ``step.mapaccum(per)(x, u)``: ``per`` applications of the SX step
Function ``step(x, u) -> x_next`` with ``u`` held.  CasADi's virtual machine executes the
step's instruction list one scalar IEEE operation at a time.  :func:`compile_kernel`
translates that instruction list into numpy over arrays of runs, so each operation is the
same IEEE operation on the same operands (bitwise equal results), with three exact
transformations:

* common-subexpression elimination: an instruction whose operation and operand *values*
  repeat an earlier one reuses its result (``+`` and ``*`` are keyed order-free: IEEE
  addition and multiplication are commutative);
* hoisting: instructions that depend only on the held input ``u`` (and constants) run once
  per held interval instead of once per application;
* register allocation by liveness; registers are preallocated and written in place
  (``np.multiply(a, b, out=r)`` is the same ufunc loop as ``a * b``); outputs are fresh arrays.

Operations whose numpy ufunc is *not* bitwise equal to CasADi's (libm) evaluation -- measured
on x86-64 with glibc: exp, log, tan, atan, asin, acos, sinh, cosh, tanh, atan2, pow -- are
evaluated by CasADi itself (a one-operation Function mapped over the runs), so they stay exact;
sin, cos, sqrt and the arithmetic, rounding and comparison operations run in numpy.

Nothing is re-derived from the model: the kernel is generic over any SX step Function
(any plant parameters, damping model, integrator, sub-steps).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError

from .vectorize import _BINARY, _UNARY

__all__ = ["PlantKernel", "compile_kernel"]

_COMMUTATIVE = {ca.OP_ADD, ca.OP_MUL}

# numpy ufuncs measured bitwise equal to CasADi's scalar evaluation (numpy 2.4.6, glibc libm, x86-64);
# every other operation is delegated to CasADi (_CasadiOp)
_NUMPY_EXACT = {ca.OP_ASSIGN, ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV, ca.OP_NEG, ca.OP_SQ, ca.OP_TWICE,
                ca.OP_INV, ca.OP_SIN, ca.OP_COS, ca.OP_SQRT, ca.OP_FABS, ca.OP_SIGN, ca.OP_FLOOR, ca.OP_CEIL,
                ca.OP_FMIN, ca.OP_FMAX, ca.OP_COPYSIGN, ca.OP_FMOD, ca.OP_HYPOT, ca.OP_LT, ca.OP_LE, ca.OP_EQ,
                ca.OP_NE, ca.OP_NOT, ca.OP_IF_ELSE_ZERO}


class _CasadiOp:
    """One CasADi operation evaluated element-wise over runs by CasADi (exact by construction)."""

    def __init__(self, op: int, nargs: int) -> None:
        syms = [ca.SX.sym(f"a{i}") for i in range(nargs)]
        expr = ca.SX.unary(op, syms[0]) if nargs == 1 else ca.SX.binary(op, syms[0], syms[1])
        self.fn = ca.Function(f"op{op}", syms, [expr])
        self.maps: dict[int, ca.Function] = {}

    def __call__(self, *args):
        R = max(np.size(a) for a in args)
        f = self.maps.get(R)
        if f is None:
            f = self.maps[R] = self.fn.map(R)
        return np.asarray(f(*[np.reshape(np.asarray(a, float), (1, -1)) for a in args])).ravel()

# in-place forms (same ufunc as the _BINARY/_UNARY expressions, result written into a register)
_INPLACE = {
    ca.OP_ADD: "np.add({0}, {1}, out={out})", ca.OP_SUB: "np.subtract({0}, {1}, out={out})",
    ca.OP_MUL: "np.multiply({0}, {1}, out={out})", ca.OP_DIV: "np.divide({0}, {1}, out={out})",
    ca.OP_NEG: "np.negative({0}, out={out})", ca.OP_SQ: "np.multiply({0}, {0}, out={out})",
    ca.OP_TWICE: "np.multiply(2.0, {0}, out={out})", ca.OP_INV: "np.divide(1.0, {0}, out={out})",
    ca.OP_SIN: "np.sin({0}, out={out})", ca.OP_COS: "np.cos({0}, out={out})", ca.OP_TAN: "np.tan({0}, out={out})",
    ca.OP_ASIN: "np.arcsin({0}, out={out})", ca.OP_ACOS: "np.arccos({0}, out={out})",
    ca.OP_ATAN: "np.arctan({0}, out={out})", ca.OP_EXP: "np.exp({0}, out={out})", ca.OP_LOG: "np.log({0}, out={out})",
    ca.OP_SQRT: "np.sqrt({0}, out={out})", ca.OP_FABS: "np.abs({0}, out={out})", ca.OP_TANH: "np.tanh({0}, out={out})",
    ca.OP_SINH: "np.sinh({0}, out={out})", ca.OP_COSH: "np.cosh({0}, out={out})",
    ca.OP_POW: "np.power({0}, {1}, out={out})", ca.OP_CONSTPOW: "np.power({0}, {1}, out={out})",
    ca.OP_ATAN2: "np.arctan2({0}, {1}, out={out})", ca.OP_FMIN: "np.minimum({0}, {1}, out={out})",
    ca.OP_FMAX: "np.maximum({0}, {1}, out={out})", ca.OP_HYPOT: "np.hypot({0}, {1}, out={out})",
    ca.OP_COPYSIGN: "np.copysign({0}, {1}, out={out})",
}


@dataclass
class PlantKernel:
    """A compiled step: ``pre(u) -> hoisted`` once per held input, ``body(x, hoisted, registers) -> x_next``.

    ``x`` and ``u`` are lists of (R,) arrays, one per state / input entry.

    Attributes
    ----------
    pre, body
        The generated functions.
    nx, nu
        State and input sizes.
    n_instructions
        Instructions of the SX Function.
    n_pre, n_body
        Numpy operations hoisted out of the loop and left in it.
    source
        The generated Python source.
    n_registers
        Preallocated work arrays of ``body``.
    """

    pre: Callable
    body: Callable
    nx: int
    nu: int
    n_instructions: int
    n_pre: int
    n_body: int
    source: str
    n_registers: int = 0

    def run(self, x: list[np.ndarray], u: list[np.ndarray], times: int) -> list[list[np.ndarray]]:
        """``times`` applications of the step from ``x`` with ``u`` held: the list of states after each."""
        p = self.pre(u)
        R = np.shape(x[0])[0]
        regs = tuple(np.empty(R) for _ in range(self.n_registers))
        out = []
        for _ in range(times):
            x = self.body(x, p, regs)
            out.append(x)
        return out


def compile_kernel(fn: ca.Function, inplace: bool = True) -> PlantKernel:
    """Translate SX Function ``fn(x, u) -> x_next`` into a hoisted, CSE'd numpy kernel.

    Parameters
    ----------
    fn
        An SX Function of two inputs (state, held input) and one output (next state).
    inplace
        Write work registers in place with ufunc ``out=`` (same values, fewer allocations).

    Raises
    ------
    ProblemError
        ``fn`` is not an SX Function of that signature, or uses an operation without a translation.
    """
    if not fn.is_a("SXFunction"):
        raise ProblemError(f"`fn` must be an SX Function (got {fn.class_name()})")
    if fn.n_in() != 2 or fn.n_out() != 1:
        raise ProblemError(f"`fn` must map (x, u) to x_next (got {fn.n_in()} inputs, {fn.n_out()} outputs)")
    nx, nu = fn.nnz_in(0), fn.nnz_in(1)
    reg: dict[int, int] = {}          # work register -> value id
    exprs: dict[int, tuple] = {}      # value id -> (op, args...) expression
    dep: dict[int, int] = {}          # value id -> bit 1: depends on x, bit 2: depends on u
    key_to_val: dict[tuple, int] = {}
    outputs: dict[int, int] = {}      # output nz -> value id
    order: list[int] = []
    nval = 0

    def new_value(key, expr, d):
        nonlocal nval
        if key in key_to_val:
            return key_to_val[key]
        v = nval
        nval += 1
        key_to_val[key] = v
        exprs[v] = expr
        dep[v] = d
        order.append(v)
        return v

    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        arg, res = fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_INPUT:
            key = ("in", arg[0], arg[1])
            reg[res[0]] = new_value(key, key, 1 if arg[0] == 0 else 2)
        elif op == ca.OP_OUTPUT:
            outputs[res[1]] = reg[arg[0]]
        elif op == ca.OP_CONST:
            c = float(fn.instruction_constant(k))
            key = ("const", np.float64(c).tobytes())
            reg[res[0]] = new_value(key, ("const", c), 0)
        elif op in _BINARY:
            a, b = reg[arg[0]], reg[arg[1]]
            ka = (a, b) if op not in _COMMUTATIVE else tuple(sorted((a, b)))
            reg[res[0]] = new_value((op, *ka), (op, a, b), dep[a] | dep[b])
        elif op in _UNARY:
            a = reg[arg[0]]
            if op == ca.OP_ASSIGN:
                reg[res[0]] = a
            else:
                reg[res[0]] = new_value((op, a), (op, a), dep[a])
        else:
            raise ProblemError(f"operation code {op} of Function {fn.name()!r} has no numpy translation")

    # only values needed by the outputs
    needed: set[int] = set()
    stack = list(outputs.values())
    while stack:
        v = stack.pop()
        if v in needed:
            continue
        needed.add(v)
        e = exprs[v]
        if e[0] not in ("in", "const"):
            stack.extend(e[1:])
    live = [v for v in order if v in needed]
    hoist = [v for v in live if not (dep[v] & 1)]
    loop = [v for v in live if dep[v] & 1]

    delegated: dict[str, _CasadiOp] = {}

    def code_named(v, name):
        e = exprs[v]
        if e[0] == "in":
            return f"{'x' if e[1] == 0 else 'u'}[{e[2]}]"
        if e[0] == "const":
            return repr(e[1])
        op = e[0]
        args = [name[a] for a in e[1:]]
        if op not in _NUMPY_EXACT:
            key = f"_ca{op}"
            delegated.setdefault(key, _CasadiOp(op, len(args)))
            return f"{key}({', '.join(args)})"
        return (_BINARY if op in _BINARY else _UNARY)[op].format(*args)

    def code(v):
        e = exprs[v]
        return code_named(v, {a: f"v{a}" for a in e[1:]} if e[0] not in ("in", "const") else {})

    # pre(u): hoisted non-constant values that the loop (or outputs) use
    used_by_body = set()
    for v in loop:
        e = exprs[v]
        if e[0] not in ("in", "const"):
            used_by_body.update(a for a in e[1:] if not (dep[a] & 1))
    used_by_body.update(v for v in outputs.values() if not (dep[v] & 1))
    consts = [v for v in hoist if exprs[v][0] == "const"]
    pre_vals = [v for v in hoist if exprs[v][0] != "const"]
    exported = [v for v in pre_vals if v in used_by_body]
    lines = ["def pre(u):"]
    for v in consts:
        lines.append(f"    v{v} = {code(v)}")
    for v in pre_vals:
        lines.append(f"    v{v} = {code(v)}")
    lines.append(f"    return ({', '.join(f'v{v}' for v in exported)}{',' if len(exported) == 1 else ''})")
    # body: register allocation by liveness; with ``inplace`` every register is a preallocated (R,) array
    # written with ``out=`` (no allocation); outputs are fresh arrays (the caller keeps them)
    last_use: dict[int, int] = {}
    for i, v in enumerate(loop):
        e = exprs[v]
        if e[0] not in ("in", "const"):
            for a in e[1:]:
                last_use[a] = i
    outset = set(outputs.values())
    name: dict[int, str] = {v: f"v{v}" for v in exported + consts}
    free: list[str] = []
    nreg = 0
    body = []
    for i, v in enumerate(loop):
        e = exprs[v]
        if e[0] == "in":
            name[v] = f"x[{e[2]}]"
            continue
        rhs = code_named(v, name)
        args = [name[a] for a in e[1:]]
        for a in set(e[1:]):
            if dep[a] & 1 and exprs[a][0] != "in" and a not in outset and last_use.get(a) == i:
                free.append(name[a])
        if v in outset:
            r = f"o{v}"
            body.append(f"    {r} = {rhs}")
        else:
            if free:
                r = free.pop()
            else:
                r = f"r{nreg}"
                nreg += 1
            tpl = _INPLACE.get(e[0]) if inplace and e[0] in _NUMPY_EXACT else None
            body.append(f"    {tpl.format(*args, out=r)}" if tpl else f"    {r} = {rhs}")
        name[v] = r
    lines.append("def body(x, p, regs):")
    if exported:
        lines.append(f"    {', '.join(f'v{v}' for v in exported)}{',' if len(exported) == 1 else ''} = p")
    if nreg:
        lines.append(f"    {', '.join(f'r{i}' for i in range(nreg))}{',' if nreg == 1 else ''} = regs")
    for v in consts:
        lines.append(f"    v{v} = {code(v)}")
    lines.extend(body)
    outs = [name[outputs[i]] for i in range(nx)]
    lines.append(f"    return [{', '.join(outs)}]")
    src = "\n".join(lines)
    ns: dict[str, object] = {"np": np, "inf": np.inf, "nan": np.nan, **delegated}
    exec(compile(src, f"<kernel:{fn.name()}>", "exec"), ns)  # noqa: S102 - generated from fn
    return PlantKernel(ns["pre"], ns["body"], nx, nu, fn.n_instructions(), len(pre_vals), len(loop), src, nreg)
