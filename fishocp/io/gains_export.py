"""Exports of gain solutions: JSON, YAML (written here, no PyYAML) and a C header for firmware.

The C header holds ``static const double`` arrays for the model (A, B, C), each gain set's
K, L, H, K_d, the sign convention, the sample time and the dimensions, so a microcontroller
can run the observer of Eq. 4.2 and the control law ``u = K_sign·K x̂ + H q + K_d r``.  For a
continuous design with ``discretise`` the header holds what the firmware runs: the sampled
plant, K, the seed-form integral gain and the sampled observer ``x̂(k+1) = Ae x̂ + Be [y; u]``;
a continuous design without it is written with ``dt = 0`` and a note that it must be sampled.
"""
from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from fishocp.core.errors import ConfigError, NoSolution
from fishocp.problems.gains.solution import GainAnalysisSolution, GainSolution

from .export_format import ExportFormat

__all__ = ["ExportFormat", "to_json", "to_yaml", "to_c_header", "export"]


def to_json(report: Mapping[str, Any]) -> str:
    """One JSON object (the report is already JSON-safe)."""
    return json.dumps(report)


_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*\Z")
_YAML_WORDS = {"true", "false", "null", "yes", "no", "on", "off", "y", "n", "~"}


def _yaml_scalar(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    text = str(value)
    if text in ("inf", "-inf"):
        return ".inf" if text == "inf" else "-.inf"
    if _PLAIN.match(text) and text.lower() not in _YAML_WORDS:
        return text
    return json.dumps(text, ensure_ascii=False)  # a JSON string is a valid YAML double-quoted scalar


def _is_flat(value: Any) -> bool:
    """A scalar or a (nested) list of scalars, written in flow style."""
    if isinstance(value, list):
        return all(_is_flat(v) for v in value)
    return not isinstance(value, Mapping)


def _yaml_flow(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_yaml_flow(v) for v in value) + "]"
    return _yaml_scalar(value)


def _yaml_lines(value: Any, indent: int) -> list[str]:
    pad = " " * indent
    lines: list[str] = []
    if isinstance(value, Mapping):
        if not value:
            return [pad + "{}"]
        for key, item in value.items():
            name = _yaml_scalar(str(key))
            if _is_flat(item):
                lines.append(f"{pad}{name}: {_yaml_flow(item)}")
            elif isinstance(item, Mapping) and not item:
                lines.append(f"{pad}{name}: {{}}")
            else:
                lines.append(f"{pad}{name}:")
                lines.extend(_yaml_lines(item, indent + 2))
        return lines
    if isinstance(value, list):
        for item in value:
            if _is_flat(item):
                lines.append(f"{pad}- {_yaml_flow(item)}")
            else:
                inner = _yaml_lines(item, indent + 2)
                lines.append(pad + "- " + inner[0].lstrip())
                lines.extend(inner[1:])
        return lines
    return [pad + _yaml_flow(value)]


def to_yaml(report: Mapping[str, Any]) -> str:
    """A YAML document of a JSON-safe report (block mappings, flow-style arrays)."""
    return "\n".join(_yaml_lines(report, 0)) + "\n"


def _c_number(x: float) -> str:
    text = repr(float(x))
    return text if ("." in text or "e" in text) else text + ".0"


def _c_array(name: str, arr: np.ndarray, comment: str) -> list[str]:
    arr = np.atleast_2d(np.asarray(arr, dtype=float))
    rows = ", ".join("{" + ", ".join(_c_number(v) for v in row) + "}" for row in arr)
    return [f"/* {comment} */", f"static const double {name}[{arr.shape[0]}][{arr.shape[1]}] = {{{rows}}};"]


def _c_identifier(text: str) -> str:
    ident = re.sub(r"[^A-Za-z0-9_]", "_", text) or "gains"
    return ident if not ident[0].isdigit() else "_" + ident


def to_c_header(solution: GainSolution | GainAnalysisSolution, prefix: str = "", title: str = "") -> str:
    """A C99 header with the model, each gain set, its convention, sample time and dimensions.

    Parameters
    ----------
    solution
        A synthesis or an analysis (every gain set is written, prefixed by its name).
    prefix
        Prefix of the model arrays and the include guard (default: the set's name or ``fishocp``).
    title
        Comment line naming the source (e.g. the problem file).

    Raises
    ------
    NoSolution
        A gain set has no gains (a failed design): nothing to flash.
    """
    sets: Sequence[GainSolution] = solution.results if isinstance(solution, GainAnalysisSolution) else (solution,)
    for s in sets:
        if s.K is None:
            raise NoSolution(f"gain set {s.name or '(unnamed)'} has no gains ({s.status.value}: {s.message})")
    first = sets[0]
    disc = getattr(first, "discretised", None)
    model = disc.model if disc is not None else first.model
    base = _c_identifier(prefix or (first.name if len(sets) == 1 and first.name else "fishocp"))
    guard = f"FISHOCP_{base.upper()}_H"
    A, B, C, D = model.matrices()
    if model.continuous:
        kind = (" * CONTINUOUS-TIME model dx/dt = A x + B u, y = C x + D u (dt = 0): sample the design before",
                " * running it on a microcontroller (a [discretise] table in the problem file);")
    elif disc is not None:
        kind = (f" * Sampled model (continuous design, plant {disc.plant_method}, controller {disc.method}, "
                f"dt = {disc.dt:g} s):", " * x(k+1) = A x(k) + B u(k), y(k) = C x(k) + D u(k);")
    else:
        kind = (" * Discrete-time model x(k+1) = A x(k) + B u(k), y(k) = C x(k) + D u(k) (Eq. 4.1);",)
    observer = (" * observer xh(k+1) = Ae xh + Be [y; u] (sampled observer);" if disc is not None and first.L is not None
                else " * observer xh(k+1) = A xh + B u + L (y - C xh - D u) (Eq. 4.2 / 4.14);")
    out = [f"/* Generated by fishocp{': ' + title if title else ''}.", *kind, observer,
           " * control u = K_sign * K xh + H q + Kd r, integrator q(k+1) = q(k) + y(k) - r(k) (Eq. 4.5-4.7).",
           " * Generated code: regenerate it from its gain problem rather than editing it. */",
           f"#ifndef {guard}", f"#define {guard}", "",
           f"#define {base.upper()}_N_STATES {model.n}", f"#define {base.upper()}_N_INPUTS {model.m}",
           f"#define {base.upper()}_N_OUTPUTS {model.p}", "",
           "/* sample time, s (0: continuous time) */", f"static const double {base}_dt = {_c_number(model.dt)};"]
    out += _c_array(f"{base}_A", A, "state matrix A") + _c_array(f"{base}_B", B, "input matrix B")
    out += _c_array(f"{base}_C", C, "output matrix C") + _c_array(f"{base}_D", D, "feedthrough D")
    for s in sets:
        name = _c_identifier(s.name or base)
        sampled = getattr(s, "discretised", None)
        stable = s.stable
        radius = sampled.spectral_radius if sampled is not None else s.spectral_radius
        what = (f"spectral radius {radius:.6g}" if radius is not None
                else f"spectral abscissa {s.spectral_abscissa:.6g} 1/s")
        out += ["", f"/* ---- gain set {name}: convention {s.convention.value}, "
                f"{'stable' if stable else 'UNSTABLE'}, {what} ---- */",
                f"static const double {name}_K_sign = {_c_number(-s.convention.sign)};  /* u = K_sign*K x + ... */",
                f"static const int {name}_stable = {int(stable)};"]
        if radius is not None:
            out.append(f"static const double {name}_spectral_radius = {_c_number(radius)};")
        sigma = sampled.sigma_bound if sampled is not None else s.sigma_bound
        if sigma is not None and math.isfinite(sigma):
            out.append(f"static const double {name}_sigma_bound = {_c_number(sigma)};  /* Eq. 4.13 */")
        out += _c_array(f"{name}_K", s.K, f"state-feedback gain K ({model.m}x{model.n})")
        H = s.H if sampled is None else sampled.H
        if sampled is not None and s.H is not None and sampled.H is None:
            raise NoSolution(f"gain set {name}: the {sampled.method}-sampled integrators are not of the form "
                             "q(k+1) = q(k) + y(k) - r(k); sample with zoh to export them")
        if sampled is not None and s.L is not None:
            est = sampled.systems.estimator
            out += _c_array(f"{name}_Ae", np.asarray(est.A), f"sampled observer state matrix ({model.n}x{model.n})")
            out += _c_array(f"{name}_Be", np.asarray(est.B),
                            f"sampled observer input matrix on [y; u] ({model.n}x{model.p + model.m})")
            L = None
        else:
            L = s.L
        for label, arr, what in (("L", L, "observer gain L"), ("H", H, "integral gain H"),
                                 ("Kd", s.Kd, "reference gain Kd (Eq. 4.3)")):
            if arr is not None:
                out.append(f"#define {name.upper()}_HAS_{label.upper()} 1")
                out += _c_array(f"{name}_{label}", arr, f"{what} ({arr.shape[0]}x{arr.shape[1]})")
    out += ["", f"#endif /* {guard} */", ""]
    return "\n".join(out)


def export(solution: GainSolution | GainAnalysisSolution, report: Mapping[str, Any], fmt: ExportFormat,
           title: str = "", prefix: str = "") -> str:
    """The text of ``report`` / ``solution`` in format ``fmt`` (not ``TABLE``); ``prefix`` for C headers."""
    if fmt is ExportFormat.JSON:
        return to_json(report)
    if fmt is ExportFormat.YAML:
        return to_yaml(report)
    if fmt is ExportFormat.C_HEADER:
        return to_c_header(solution, prefix=prefix, title=title)
    raise ConfigError(f"no text export for format {fmt.value!r}")
