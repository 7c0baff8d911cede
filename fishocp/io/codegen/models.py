"""C for CasADi model functions (dynamics, one RK4 step) through ``casadi.CodeGenerator``.

For a :class:`fishocp.models.base.Model` (the BCD of Eq. 5.11-5.16, the planar fish,
the triple integrator, ...) the library holds

* ``<prefix>_dynamics(x, u, xdot)``: the model's ``f(x, u) -> xdot``;
* ``<prefix>_rk4(x, u, h, x_next)``: :func:`fishocp.models.base.rk4_step` over ``h`` seconds
  with ``steps`` classical RK4 sub-steps at constant ``u``.

The function bodies are CasADi's generated code (its helpers renamed with the prefix);
the wrappers give them fixed-size arguments and static work arrays, so a call
allocates nothing and needs no CasADi runtime.
"""
from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_int

from .cwriter import CTypes, Precision, banner, c_identifier, guard_name, name_list, names_block
from .library import LibraryFiles

__all__ = ["generate_model"]

GENERATOR = "fishocp.io.codegen.models"
# CasADi's generated bodies leave the work-array arguments of simple functions unused
_CASADI_PRAGMAS = ("-Wunused-parameter",)


def _functions(model: Any, prefix: str, steps: int) -> list[Any]:
    import casadi as ca

    from fishocp.models.base import rk4_step

    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    h = ca.SX.sym("h")
    f = ca.Function(f"{prefix}_cs_f", [x, u], [model.f(x, u)], ["x", "u"], ["xdot"])
    F = ca.Function(f"{prefix}_cs_rk4", [x, u, h], [rk4_step(model.f, x, u, h, steps)], ["x", "u", "h"], ["x_next"])
    return [f, F]


def _casadi_code(functions: Sequence[Any], prefix: str, prec: Precision) -> str:
    import casadi as ca

    real = "float" if prec is Precision.FLOAT32 else "double"
    gen = ca.CodeGenerator(f"{prefix}_casadi.c", {"with_header": False, "casadi_real": real, "casadi_int": "int",
                                                  "prefix": f"{prefix}_", "verbose": False})
    for fn in functions:
        gen.add(fn)
    code = gen.dump()
    includes = set(re.findall(r"#include\s*<([^>]+)>", code))
    if includes - {"math.h"}:
        raise ProblemError(f"CasADi's generated code includes {sorted(includes - {'math.h'})}, beyond <math.h>")
    return code


def generate_model(model: Any, precision: Precision | str = Precision.FLOAT64, prefix: str = "model", *,
                   steps: int = 1, state_names: Sequence[str] = (), input_names: Sequence[str] = ()) -> LibraryFiles:
    """The model library ``<prefix>.h`` / ``<prefix>.c`` for a fishocp CasADi model.

    Parameters
    ----------
    model
        A :class:`fishocp.models.base.Model` (``f``, ``state_names``, ``input_names``).
    steps
        RK4 sub-steps per call of ``<prefix>_rk4`` (>= 1).
    state_names, input_names
        C-safe names (default: the model's, made C-safe).

    Raises
    ------
    ProblemError
        Not a model, bad prefix, precision or steps.
    """
    if not hasattr(model, "f") or not hasattr(model, "state_names"):
        raise ProblemError(f"cannot generate model functions from {type(model).__name__} (no CasADi `f`)")
    prec = Precision.parse(precision)
    prefix = c_identifier(prefix)
    steps = require_int("steps", steps, minimum=1, maximum=10_000)
    ct = CTypes(prec)
    nx, nu = int(model.nx), int(model.nu)
    safe = lambda names: tuple(re.sub(r"\W", "_", n) for n in names)  # noqa: E731
    sx = name_list(state_names or safe(model.state_names), "x", nx)
    su = name_list(input_names or safe(model.input_names), "u", nu)
    fns = _functions(model, prefix, steps)
    body = _casadi_code(fns, prefix, prec)
    R, _P = f"{prefix}_real", prefix.upper()
    names_h, names_c = names_block(prefix, [("STATE", sx), ("INPUT", su)])
    units = getattr(model, "state_units", ()) or ()
    g = guard_name(prefix)
    title = f"{type(model).__name__} model functions: dynamics f(x, u) and one RK4 step."
    h = [banner(title, GENERATOR, ["", f"{prefix}_dynamics evaluates xdot = f(x, u); {prefix}_rk4 advances x by h",
                                   f"seconds with {steps} RK4 sub-step(s) at constant u. Both return 0 on success."]),
         f"#ifndef {g}", f"#define {g}", "", f"typedef {ct.real} {R};", "", *names_h, ""]
    if units and len(units) == nx:
        h += [f"/* state units: {', '.join(f'{n} [{u_}]' for n, u_ in zip(sx, units))} */", ""]
    h += [f"int {prefix}_dynamics(const {R} x[{nx}], const {R} u[{nu}], {R} xdot[{nx}]);",
          f"int {prefix}_rk4(const {R} x[{nx}], const {R} u[{nu}], {R} h, {R} x_next[{nx}]);", "", f"#endif /* {g} */"]
    wrappers = []
    for fn, (api, args, outs) in zip(fns, ((f"{prefix}_dynamics", ["x", "u"], "xdot"),
                                           (f"{prefix}_rk4", ["x", "u", "&h"], "x_next"))):
        name = fn.name()
        sig = (f"int {api}(const {R} x[{nx}], const {R} u[{nu}], {R} xdot[{nx}])" if api.endswith("dynamics") else
               f"int {api}(const {R} x[{nx}], const {R} u[{nu}], {R} h, {R} x_next[{nx}])")
        n_arg, n_res, n_iw, n_w = fn.sz_arg(), fn.sz_res(), fn.sz_iw(), fn.sz_w()
        wrappers += [f"static casadi_int {name}_iw[{max(n_iw, 1)}];", f"static casadi_real {name}_w[{max(n_w, 1)}];",
                     "", sig, "{", f"    const casadi_real *arg[{max(n_arg, 1)}];", f"    casadi_real *res[{max(n_res, 1)}];",
                     "    int i;", f"    for (i = 0; i < {max(n_arg, 1)}; ++i) {{ arg[i] = 0; }}",
                     f"    for (i = 0; i < {max(n_res, 1)}; ++i) {{ res[i] = 0; }}",
                     *[f"    arg[{i}] = {a};" for i, a in enumerate(args)], f"    res[0] = {outs};",
                     f"    return {name}(arg, res, {name}_iw, {name}_w, 0);", "}", ""]
    c = [banner(f"{title} Implementation; see {prefix}.h.", GENERATOR,
                ["The function bodies between the markers below are CasADi's generated code."]), "",
         f'#include "{prefix}.h"', "", *names_c, "",
         "/* ---- CasADi generated code ---- */",
         "#if defined(__GNUC__)", "#pragma GCC diagnostic push",
         *[f'#pragma GCC diagnostic ignored "{w}"' for w in _CASADI_PRAGMAS], "#endif",
         f"#define casadi_real {R}",
         body.rstrip(), "#if defined(__GNUC__)", "#pragma GCC diagnostic pop", "#endif",
         "/* ---- end of CasADi generated code ---- */", "", *wrappers]
    info = {"model": type(model).__name__, "nx": nx, "nu": nu, "states": list(sx), "inputs": list(su),
            "rk4_steps": steps, "functions": [f"{prefix}_dynamics", f"{prefix}_rk4"]}
    return LibraryFiles(kind="model", prefix=prefix, precision=prec,
                        files={f"{prefix}.h": "\n".join(h), f"{prefix}.c": "\n".join(c)},
                        sources=(f"{prefix}.c",), headers=(f"{prefix}.h",), info=info)
