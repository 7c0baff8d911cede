"""C for the discrete heading PID (Sec. 4.2.4) and the AHC (Eq. 6.18), with servo bound and anti-windup.

Per sample, on ``e = sign * y`` (``y = psi - psi_d``, Eq. 4.4; ``sign`` = +1 for the PID,
-1 for the AHC, see :mod:`fishocp.control.pid`):

.. math::

    v = K_p e + K_i (I + e) + K_d (e - e_{prev}),\\quad u = \\mathrm{sat}(v),\\quad I \\leftarrow I + e

(``e_prev = e`` on the first sample of a sub-task).  Anti-windup ``"clamp"``
(conditional integration) skips ``I <- I + e`` when ``u`` is saturated and ``K_i e``
pushes ``v`` further out; ``"none"`` always integrates, which is what
:class:`fishocp.PID` does (the loop then clips its output to the servo bound).
"""
from __future__ import annotations

import enum
from typing import Any

import numpy as np

from fishocp.core.errors import ProblemError

from .cwriter import CTypes, Precision, banner, c_identifier, guard_name
from .library import LibraryFiles

__all__ = ["AntiWindup", "generate_pid"]

GENERATOR = "fishocp.io.codegen.pid"


class AntiWindup(enum.StrEnum):
    """How the integral behaves while the output is saturated."""

    NONE = "none"
    """Always integrate (the Python PID; only the output is bounded)."""
    CLAMP = "clamp"
    """Conditional integration: hold the integral while it would deepen the saturation."""


def generate_pid(controller: Any, precision: Precision | str = Precision.FLOAT64, prefix: str = "pid", *,
                 u_max: float | None = 0.5, anti_windup: AntiWindup | str = AntiWindup.CLAMP,
                 dt: float = 0.5) -> LibraryFiles:
    """The PID / AHC library ``<prefix>.h`` / ``<prefix>.c`` for a :class:`fishocp.PID` or :class:`fishocp.AHC`.

    Parameters
    ----------
    controller
        The PID or AHC (gains ``kp, ki, kd`` and ``sign``).
    u_max
        Servo bound, rad (Sec. 2.5: 0.5), or None.
    anti_windup
        :class:`AntiWindup` (ignored without a bound).
    dt
        Controller sample time, s (documentation constant; the gains are per sample).

    Raises
    ------
    ProblemError
        Bad prefix, precision, bound or anti-windup mode.
    """
    prec = Precision.parse(precision)
    prefix = c_identifier(prefix)
    try:
        aw = AntiWindup(anti_windup)
    except ValueError:
        raise ProblemError(f"`anti_windup` must be one of {[a.value for a in AntiWindup]} (got {anti_windup!r})") from None
    if u_max is not None and not (np.isfinite(u_max) and u_max > 0):
        raise ProblemError(f"`u_max` must be > 0 and finite, or None (got {u_max!r})")
    ct = CTypes(prec)
    R, P, S = f"{prefix}_real", prefix.upper(), f"{prefix}_state"
    kp, ki, kd, sign = (float(getattr(controller, a)) for a in ("kp", "ki", "kd", "sign"))
    kind = type(controller).__name__
    has_sat = u_max is not None
    g = guard_name(prefix)
    eq = "Eq. 6.18 (AHC)" if kind == "AHC" else "Sec. 4.2.4 (PID)"
    h = [banner(f"Discrete heading {kind}, {eq}, servo bound and anti-windup.", GENERATOR,
                ["", f"Call {prefix}_step once per sample (every {dt:g} s) with y = psi - psi_d (rad);",
                 "it returns the servo bias (rad)."]),
         f"#ifndef {g}", f"#define {g}", "", f"typedef {ct.real} {R};", "",
         f"#define {P}_DT {ct.lit(dt)}  /* sample time, s (the gains are per sample) */",
         f"#define {P}_KP {ct.lit(kp)}", f"#define {P}_KI {ct.lit(ki)}  /* per sample */",
         f"#define {P}_KD {ct.lit(kd)}  /* per sample */",
         f"#define {P}_SIGN {ct.lit(sign)}  /* e = SIGN * y */",
         f"#define {P}_HAS_INPUT_BOUND {int(has_sat)}",
         f"#define {P}_ANTI_WINDUP {int(has_sat and aw is AntiWindup.CLAMP)}  /* conditional integration */"]
    if has_sat:
        h.append(f"#define {P}_U_MAX {ct.lit(u_max)}  /* servo bound, rad */")
    h += [f"#define {P}_N_INPUTS 1", f"#define {P}_INPUT_DELTA 0", f"#define {P}_N_OUTPUTS 1",
          f"#define {P}_OUTPUT_PSI 0", "",
          "/* integral of e, previous e, whether there is one */",
          "typedef struct {", f"    {R} integral;", f"    {R} previous;", "    int has_previous;", f"}} {S};", "",
          f"void {prefix}_init({S} *s);",
          "/* task divider (Sec. 4.2.2): integral and previous error restart */",
          f"void {prefix}_reset({S} *s);",
          "/* one sample: the bias for output error y (rad), then the integral and previous error advance */",
          f"{R} {prefix}_step({S} *s, {R} y);", "", f"#endif /* {g} */"]
    body = [f"    {R} e = {P}_SIGN * y;", f"    {R} de = s->has_previous ? e - s->previous : 0;",
            f"    {R} v = {P}_KP * e + {P}_KI * (s->integral + e) + {P}_KD * de;", f"    {R} u = v;"]
    if has_sat:
        body += [f"    if (u > {P}_U_MAX) {{ u = {P}_U_MAX; }} else if (u < -{P}_U_MAX) {{ u = -{P}_U_MAX; }}"]
        if aw is AntiWindup.CLAMP:
            body += ["    /* hold the integral while saturated and K_i e drives v further out */",
                     f"    if (!(u != v && ({P}_KI * e) * (v - u) > 0)) {{ s->integral += e; }}"]
        else:
            body += ["    s->integral += e;"]
    else:
        body += ["    s->integral += e;"]
    body += ["    s->previous = e;", "    s->has_previous = 1;", "    return u;"]
    c = [banner(f"Discrete heading {kind}, implementation; see {prefix}.h.", GENERATOR), "",
         f'#include "{prefix}.h"', "",
         f"void {prefix}_init({S} *s)", "{", "    s->integral = 0;", "    s->previous = 0;", "    s->has_previous = 0;",
         "}", "", f"void {prefix}_reset({S} *s)", "{", f"    {prefix}_init(s);", "}", "",
         f"{R} {prefix}_step({S} *s, {R} y)", "{", *body, "}"]
    info = {"controller": kind, "kp": kp, "ki": ki, "kd": kd, "sign": sign, "u_max": u_max,
            "anti_windup": aw.value if has_sat else "none", "dt": dt, "step": f"{prefix}_step"}
    return LibraryFiles(kind="pid", prefix=prefix, precision=prec,
                        files={f"{prefix}.h": "\n".join(h), f"{prefix}.c": "\n".join(c)},
                        sources=(f"{prefix}.c",), headers=(f"{prefix}.h",), info=info)
