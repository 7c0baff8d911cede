"""Vectorised numpy evaluation of a CasADi SX Function (for Monte Carlo batches).

:func:`numpy_function` translates the SX algorithm of a Function -- the same
instructions CasADi's virtual machine executes -- into a Python function whose
work variables are numpy arrays, one element per run.  Nothing is re-derived: the
operation list comes from the Function, so the dynamics stay written once.
"""
from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError

__all__ = ["numpy_function"]

_BINARY = {ca.OP_ADD: "{0} + {1}", ca.OP_SUB: "{0} - {1}", ca.OP_MUL: "{0} * {1}", ca.OP_DIV: "{0} / {1}",
           ca.OP_POW: "np.power({0}, {1})", ca.OP_CONSTPOW: "np.power({0}, {1})", ca.OP_ATAN2: "np.arctan2({0}, {1})",
           ca.OP_FMIN: "np.minimum({0}, {1})", ca.OP_FMAX: "np.maximum({0}, {1})", ca.OP_HYPOT: "np.hypot({0}, {1})",
           ca.OP_COPYSIGN: "np.copysign({0}, {1})", ca.OP_IF_ELSE_ZERO: "np.where({0} != 0, {1}, 0.0)",
           ca.OP_LT: "1.0 * ({0} < {1})", ca.OP_LE: "1.0 * ({0} <= {1})", ca.OP_EQ: "1.0 * ({0} == {1})",
           ca.OP_NE: "1.0 * ({0} != {1})", ca.OP_FMOD: "np.fmod({0}, {1})"}
_UNARY = {ca.OP_ASSIGN: "{0}", ca.OP_NEG: "-{0}", ca.OP_SIN: "np.sin({0})", ca.OP_COS: "np.cos({0})",
          ca.OP_TAN: "np.tan({0})", ca.OP_ASIN: "np.arcsin({0})", ca.OP_ACOS: "np.arccos({0})",
          ca.OP_ATAN: "np.arctan({0})", ca.OP_EXP: "np.exp({0})", ca.OP_LOG: "np.log({0})",
          ca.OP_SQ: "{0} * {0}", ca.OP_TWICE: "2.0 * {0}", ca.OP_SQRT: "np.sqrt({0})", ca.OP_FABS: "np.abs({0})",
          ca.OP_SIGN: "np.sign({0})", ca.OP_INV: "1.0 / {0}", ca.OP_TANH: "np.tanh({0})",
          ca.OP_SINH: "np.sinh({0})", ca.OP_COSH: "np.cosh({0})", ca.OP_FLOOR: "np.floor({0})",
          ca.OP_CEIL: "np.ceil({0})", ca.OP_NOT: "1.0 * ({0} == 0)"}


def numpy_function(fn: ca.Function) -> Callable[..., list[np.ndarray]]:
    """Translate SX Function ``fn`` into ``g(*inputs) -> [outputs]`` over numpy arrays.

    Each input is an array of shape ``(n_nz, n_runs)`` (dense column vectors, one
    column per run); each output is ``(n_nz, n_runs)``.

    Raises
    ------
    ProblemError
        ``fn`` is not an SX Function or uses an operation without a numpy equivalent.
    """
    if not fn.is_a("SXFunction"):
        raise ProblemError(f"`fn` must be an SX Function (got {fn.class_name()})")
    lines = ["def generated(*args):", "    n = args[0].shape[-1]"]
    outs = [f"out{i}" for i in range(fn.n_out())]
    for i in range(fn.n_out()):
        lines.append(f"    out{i} = np.zeros(({fn.nnz_out(i)}, n))")
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        arg, res = fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{res[0]} = args[{arg[0]}][{arg[1]}]")
        elif op == ca.OP_OUTPUT:
            lines.append(f"    out{res[0]}[{res[1]}] = w{arg[0]}")
        elif op == ca.OP_CONST:
            lines.append(f"    w{res[0]} = {float(fn.instruction_constant(k))!r}")
        elif op in _BINARY:
            lines.append(f"    w{res[0]} = " + _BINARY[op].format(f"w{arg[0]}", f"w{arg[1]}"))
        elif op in _UNARY:
            lines.append(f"    w{res[0]} = " + _UNARY[op].format(f"w{arg[0]}"))
        else:
            raise ProblemError(f"operation code {op} of Function {fn.name()!r} has no numpy translation")
    lines.append(f"    return [{', '.join(outs)}]")
    namespace: dict[str, object] = {"np": np, "inf": np.inf, "nan": np.nan}
    exec(compile("\n".join(lines), f"<numpy:{fn.name()}>", "exec"), namespace)  # noqa: S102 - generated from fn
    return namespace["generated"]  # type: ignore[return-value]
