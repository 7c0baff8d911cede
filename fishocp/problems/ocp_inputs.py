"""Reading what a user gives :class:`~fishocp.problems.ocp.OCP`: dynamics, expressions, bounds.

Dynamics may be a :class:`~fishocp.models.base.Model`, a CasADi Function
``f(x, u[, p])``, a Python callable that builds CasADi expressions from symbols, or an
import path ``"package.module:attribute"`` naming one of those (or a factory returning
one).  Costs and constraints are CasADi Functions or callables on symbols with the
documented arguments; each is turned into a Function of fixed signature.
"""
from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.import_path import is_import_path, resolve
from fishocp.models.base import Model

__all__ = ["Dynamics", "read_dynamics", "resolve_model", "expression_function", "vector", "bounds_pair", "optional_vector"]


class Dynamics:
    """Normalised dynamics: ``F(x, u, p)``, sizes and names.

    Attributes
    ----------
    F
        CasADi Function ``(x, u, p) -> xdot`` (or ``x_next``).
    nx, nu, np
        Sizes.
    state_names, input_names, state_units, input_units
        From the model, else generic (``x0``, ``u0``, ...).
    label
        What the user gave, for ``to_dict`` and messages.
    """

    def __init__(self, F: ca.Function, nx: int, nu: int, npar: int, state_names: tuple[str, ...],
                 input_names: tuple[str, ...], state_units: tuple[str, ...], input_units: tuple[str, ...],
                 label: str) -> None:
        self.F, self.nx, self.nu, self.np = F, nx, nu, npar
        self.state_names, self.input_names = state_names, input_names
        self.state_units, self.input_units = state_units, input_units
        self.label = label


def read_dynamics(value: Any, *, nx: int | None = None, nu: int | None = None, npar: int = 0,
                  search: Sequence[str] = ()) -> Dynamics:
    """Normalise ``value`` (see the module docstring).

    ``nx``, ``nu`` are needed only for a plain Python callable (a Function and a Model
    carry their sizes).

    Raises
    ------
    ProblemError
        Not a model, a CasADi Function or a callable that builds CasADi expressions;
        wrong number of arguments; output of the wrong size.
    ConfigError
        An import path that does not resolve.
    """
    label = value if isinstance(value, str) else type(value).__name__
    value = resolve_model(value, search)
    if isinstance(value, Model):
        x, u, p = ca.SX.sym("x", value.nx), ca.SX.sym("u", value.nu), ca.SX.sym("p", 0)
        F = ca.Function("f", [x, u, p], [value.f(x, u)], ["x", "u", "p"], ["xdot"])
        units_x = tuple(value.state_units) or ("",) * value.nx
        units_u = tuple(value.input_units) or ("",) * value.nu
        return Dynamics(F, value.nx, value.nu, 0, tuple(value.state_names), tuple(value.input_names), units_x, units_u,
                        label if isinstance(label, str) and ":" in label else type(value).__name__)
    if isinstance(value, ca.Function):
        if value.n_in() not in (2, 3) or value.n_out() < 1:
            raise ProblemError(f"`dynamics` Function {value.name()!r} must take (x, u) or (x, u, p) and return xdot "
                               f"(got {value.n_in()} inputs, {value.n_out()} outputs)")
        nx_f, nu_f = value.size1_in(0), value.size1_in(1)
        np_f = value.size1_in(2) if value.n_in() == 3 else 0
        if value.size2_in(0) != 1 or value.size2_in(1) != 1:
            raise ProblemError(f"`dynamics`: x and u must be column vectors (got {value.size_in(0)}, {value.size_in(1)})")
        if value.size1_out(0) != nx_f or value.size2_out(0) != 1:
            raise ProblemError(f"`dynamics` must return xdot of size {nx_f} like x (got {value.size_out(0)})")
        x, u, p = ca.SX.sym("x", nx_f), ca.SX.sym("u", nu_f), ca.SX.sym("p", np_f)
        try:
            out = value(x, u, p) if np_f else value(x, u)
        except RuntimeError:  # an MX Function that cannot be evaluated on SX: keep it in MX
            x, u, p = ca.MX.sym("x", nx_f), ca.MX.sym("u", nu_f), ca.MX.sym("p", np_f)
            out = value(x, u, p) if np_f else value(x, u)
        F = ca.Function("f", [x, u, p], [out], ["x", "u", "p"], ["xdot"])
        return Dynamics(F, nx_f, nu_f, np_f, tuple(f"x{i}" for i in range(nx_f)), tuple(f"u{i}" for i in range(nu_f)),
                        ("",) * nx_f, ("",) * nu_f, value.name())
    if callable(value):
        if nx is None or nu is None:
            raise ProblemError("`dynamics` given as a Python callable needs the sizes: pass `x0` (or `x_bounds`) "
                               "and `u_bounds`, or give a casadi.Function")
        x, u, p = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", npar)
        out = _call_on_symbols(value, (x, u, p), "dynamics", minimum=2)
        if out.shape != (nx, 1):
            raise ProblemError(f"`dynamics` must return xdot of shape ({nx}, 1) (got {out.shape})")
        F = ca.Function("f", [x, u, p], [out], ["x", "u", "p"], ["xdot"])
        return Dynamics(F, nx, nu, npar, tuple(f"x{i}" for i in range(nx)), tuple(f"u{i}" for i in range(nu)),
                        ("",) * nx, ("",) * nu, getattr(value, "__name__", "callable"))
    raise ProblemError(f"`dynamics` must be a fishocp Model, a casadi.Function f(x, u[, p]) or an import path "
                       f"(got {type(value).__name__})")


def resolve_model(value: Any, search: Sequence[str] = ()) -> Any:
    """An import path resolved to its object; a Model class or a factory without arguments called.

    Raises
    ------
    ProblemError
        A string that is not an import path.
    ConfigError
        An import path that does not resolve.
    """
    if not isinstance(value, str):
        return value
    if not is_import_path(value):
        raise ProblemError(f"`dynamics` {value!r} must be a model, a casadi.Function or an import path "
                           "'package.module:attribute'")
    obj = resolve(value, what="model", search=search)
    if isinstance(obj, type) and issubclass(obj, Model):
        return obj()
    if callable(obj) and not isinstance(obj, (ca.Function, Model)) and _arity(obj, 3) == 0:
        return obj()
    return obj


def _call_on_symbols(fn: Callable, symbols: tuple, name: str, minimum: int = 1) -> ca.SX:
    """Call ``fn`` on the first k of ``symbols`` (k from its signature) and return a CasADi column."""
    if isinstance(fn, ca.Function):
        k = fn.n_in()
        if k < minimum or k > len(symbols):
            raise ProblemError(f"`{name}` Function {fn.name()!r} takes {k} inputs; allowed: {minimum}..{len(symbols)}")
        for i in range(k):
            if fn.size1_in(i) != symbols[i].shape[0]:
                raise ProblemError(f"`{name}` Function {fn.name()!r}: input {i} has size {fn.size1_in(i)}, "
                                   f"expected {symbols[i].shape[0]}")
        out = fn(*symbols[:k])
        return ca.vec(out[0] if isinstance(out, (list, tuple)) else out)
    k = _arity(fn, len(symbols))
    if k < minimum:
        raise ProblemError(f"`{name}` must take at least {minimum} argument(s) (got a callable of {k})")
    try:
        out = fn(*symbols[:k])
    except Exception as exc:
        shapes = ", ".join(f"{s.shape[0]}x{s.shape[1]}" for s in symbols[:k])
        raise ProblemError(f"`{name}` must build CasADi expressions from symbols; calling it on CasADi symbols of "
                           f"sizes ({shapes}) failed: {type(exc).__name__}: {exc}") from exc
    if isinstance(out, (list, tuple)):
        try:
            out = ca.vertcat(*out)
        except Exception as exc:
            raise ProblemError(f"`{name}` returned a sequence that is not CasADi expressions ({exc})") from exc
    if isinstance(out, np.ndarray) and out.dtype == object:
        try:
            out = ca.vertcat(*out.ravel())
        except Exception as exc:
            raise ProblemError(f"`{name}` returned an array that is not CasADi expressions ({exc})") from exc
    elif isinstance(out, (int, float, np.ndarray)):
        out = ca.SX(np.asarray(out, float))
    if not isinstance(out, (ca.SX, ca.MX, ca.DM)):
        raise ProblemError(f"`{name}` must return a CasADi expression (got {type(out).__name__}); "
                           "write it with casadi functions (ca.sin, ca.vertcat, ...), not numpy")
    _refuse_non_finite_constants(name, out)
    return ca.vec(out)


def _refuse_non_finite_constants(name: str, out: ca.SX | ca.MX | ca.DM) -> None:
    """``math.sin(symbol)`` silently gives NaN: a NaN or inf constant means the callable is not CasADi code."""
    if isinstance(out, ca.MX):
        return
    values = ca.SX(out)
    for i in range(values.nnz()):
        e = values.nz[i]
        if e.is_constant() and not np.isfinite(float(e)):
            raise ProblemError(f"`{name}` produced a {float(e)} constant from symbols: it must build CasADi "
                               "expressions (ca.sin, ca.exp, ...), not math or plain float arithmetic")


def _arity(fn: Callable, most: int) -> int:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return most
    params = [p for p in sig.parameters.values() if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if any(p.kind is p.VAR_POSITIONAL for p in sig.parameters.values()):
        return most
    return min(len(params), most)


def expression_function(value: Any, name: str, symbols: tuple, names: list[str], *, scalar: bool = False,
                        search: Sequence[str] = ()) -> ca.Function | None:
    """A CasADi Function of ``symbols`` from a Function, a callable on symbols or an import path (``None`` passes)."""
    if value is None:
        return None
    if isinstance(value, str):
        value = resolve(value, what=name.strip("`"), search=search)
    if isinstance(value, (list, tuple)) and value and all(callable(v) for v in value):
        outs = [_call_on_symbols(v, symbols, name) for v in value]
        out = ca.vertcat(*outs)
    elif callable(value):
        out = _call_on_symbols(value, symbols, name)
    else:
        raise ProblemError(f"`{name}` must be a casadi.Function or a callable on symbols {tuple(names)} "
                           f"(got {type(value).__name__})")
    if scalar and out.numel() != 1:
        raise ProblemError(f"`{name}` must be a scalar expression (got {out.numel()} entries)")
    return ca.Function(name, list(symbols), [out], names, ["out"])


def vector(name: str, value: Any, size: int, *, allow_none: bool = True, finite: bool = False) -> np.ndarray:
    """A float vector of ``size`` with ``None``/``nan``/``"free"`` as NaN (when allowed); scalars broadcast.

    Raises
    ------
    ProblemError
        Wrong length, not numbers, or non-finite where finite entries are needed.
    """
    if np.isscalar(value) or value is None or (isinstance(value, np.ndarray) and value.ndim == 0):
        value = [value.item() if isinstance(value, np.ndarray) else value] * size
    try:
        items = list(value)
    except TypeError as exc:
        raise ProblemError(f"`{name}` must be a sequence of {size} numbers (got {value!r})") from exc
    if len(items) != size:
        raise ProblemError(f"`{name}` must have {size} entries, one per {'state' if 'x' in name else 'entry'} "
                           f"(got {len(items)}: {value!r})")
    out = np.empty(size)
    for i, v in enumerate(items):
        if v is None or (isinstance(v, str) and v.lower() == "free"):
            if not allow_none:
                raise ProblemError(f"`{name}[{i}]` must be a number (got {v!r})")
            out[i] = np.nan
            continue
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ProblemError(f"`{name}[{i}]` must be a number or None (got {v!r})")
        out[i] = float(v)
        if np.isnan(out[i]) and not allow_none:
            raise ProblemError(f"`{name}[{i}]` must not be NaN")
        if finite and not np.isfinite(out[i]):
            raise ProblemError(f"`{name}[{i}]` must be finite (got {v!r})")
    return out


def optional_vector(name: str, value: Any, size: int) -> np.ndarray | None:
    """``vector`` or ``None``."""
    return None if value is None else vector(name, value, size)


def bounds_pair(name: str, value: Any, size: int, *, need_finite: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(lb, ub)`` from ``None`` (open), a pair ``(lb, ub)`` of scalars or sequences, with ``lb <= ub``.

    Raises
    ------
    ProblemError
        Not a pair, wrong sizes, ``lb > ub``, NaN, or non-finite when ``need_finite``.
    """
    if value is None:
        lb, ub = np.full(size, -np.inf), np.full(size, np.inf)
    else:
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or np.ndim(value) == 0 and \
                isinstance(value, np.ndarray) or len(value) != 2:
            raise ProblemError(f"`{name}` must be a pair (lower, upper) (got {value!r})")
        lb = vector(f"{name}[0]", value[0], size)
        ub = vector(f"{name}[1]", value[1], size)
        lb = np.where(np.isnan(lb), -np.inf, lb)
        ub = np.where(np.isnan(ub), np.inf, ub)
    if np.any(lb > ub):
        i = int(np.flatnonzero(lb > ub)[0])
        raise ProblemError(f"`{name}`: lower bound {lb[i]!r} exceeds upper bound {ub[i]!r} at entry {i}")
    if need_finite and not (np.all(np.isfinite(lb)) and np.all(np.isfinite(ub))):
        raise ProblemError(f"`{name}` must be finite here (got lower {lb.tolist()}, upper {ub.tolist()})")
    return lb, ub

