"""Small helpers that emit C99 text: number literals, constant arrays, banners, identifiers.

Everything here is deterministic: the same inputs give byte-identical text (no dates,
no paths, no hash-ordered iteration), so a generated library can be checked in and
diffed.
"""
from __future__ import annotations

import enum
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from fishocp.core.errors import ProblemError

__all__ = ["Precision", "CTypes", "parse_choice", "c_identifier", "c_literal", "c_array", "banner", "guard_name",
           "name_list", "names_block", "fishocp_version"]


E = TypeVar("E", bound=enum.Enum)


def parse_choice(cls: type[E], value: object, field: str) -> E:
    """Member of the string enum ``cls`` given as itself or its (case-insensitive) name.

    Raises
    ------
    ProblemError
        Any other value, naming ``field`` and the allowed names.
    """
    if isinstance(value, cls):
        return value
    try:
        return cls(str(value).lower())
    except ValueError:
        raise ProblemError(f"`{field}` must be one of {[m.value for m in cls]} (got {value!r})") from None


class Precision(enum.StrEnum):
    """Floating-point type of a generated library."""

    FLOAT32 = "float32"
    """IEEE single (``float``): constants rounded to 24-bit mantissas, ``sqrtf``."""
    FLOAT64 = "float64"
    """IEEE double (``double``): constants written to round-trip exactly."""

    @classmethod
    def parse(cls, value: object) -> Precision:
        """A Precision from itself or ``"float32"`` / ``"float64"``.

        Raises
        ------
        ProblemError
            Any other value.
        """
        return parse_choice(cls, value, "precision")


@dataclass(frozen=True)
class CTypes:
    """C spellings for one precision: the real type, the literal suffix and the square root."""

    precision: Precision

    @property
    def real(self) -> str:
        """``float`` or ``double``."""
        return "float" if self.precision is Precision.FLOAT32 else "double"

    @property
    def sqrt(self) -> str:
        """``sqrtf`` or ``sqrt`` (the only libm function the controllers use)."""
        return "sqrtf" if self.precision is Precision.FLOAT32 else "sqrt"

    def lit(self, x: float) -> str:
        """A C literal of ``x`` in this precision (see :func:`c_literal`)."""
        return c_literal(x, self.precision)


_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_RESERVED = {"auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
             "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return",
             "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void",
             "volatile", "while", "main"}


def c_identifier(name: str, what: str = "prefix") -> str:
    """Check that ``name`` is a usable C identifier prefix (letters, digits, ``_``; no leading digit).

    Raises
    ------
    ProblemError
        Empty, not an identifier, a C keyword, or longer than 40 characters.
    """
    if not isinstance(name, str) or not _IDENT.match(name) or name in _RESERVED or len(name) > 40:
        raise ProblemError(f"`{what}` must be a C identifier of at most 40 characters (letters, digits, '_', "
                           f"no leading digit, not a keyword) (got {name!r})")
    return name


def c_literal(x: float, precision: Precision) -> str:
    """A C literal that parses to ``x`` rounded to ``precision``.

    float64: the shortest decimal that round-trips (``repr``); float32: 9 significant
    digits of the float32 value with an ``f`` suffix.

    Raises
    ------
    ProblemError
        ``x`` is not finite (infinite bounds are handled by the generators, not as literals),
        or overflows float32.
    """
    x = float(x)
    if not math.isfinite(x):
        raise ProblemError(f"cannot write the non-finite number {x!r} as a C constant")
    if precision is Precision.FLOAT32:
        if abs(x) > float(np.finfo(np.float32).max):
            raise ProblemError(f"{x!r} overflows float32")
        text = f"{float(np.float32(x)):.9g}"
        suffix = "f"
    else:
        text = repr(x)
        suffix = ""
    if not any(c in text for c in ".en"):
        text += ".0"
    elif "e" in text and "." not in text.split("e")[0]:
        mant, exp = text.split("e")
        text = f"{mant}.0e{exp}"
    return text + suffix


def c_array(ctype: str, name: str, values: Iterable[float] | np.ndarray, precision: Precision | None = None,
            *, static: bool = True, per_line: int = 6) -> str:
    """A ``static const`` one-dimensional array definition (rows flattened in C order).

    ``precision`` None writes integers.
    """
    flat = np.asarray(values, dtype=float if precision is not None else np.int64).ravel()
    items = [c_literal(v, precision) if precision is not None else str(int(v)) for v in flat]
    if not items:
        items = ["0"] if precision is None else [c_literal(0.0, precision)]
    lines = [", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    body = ",\n    ".join(lines)
    storage = "static const " if static else "const "
    return f"{storage}{ctype} {name}[{max(flat.size, 1)}] = {{\n    {body}\n}};"


def banner(what: str, generator: str, details: Sequence[str] = ()) -> str:
    """The comment that opens every generated file: what it is and what made it.

    It names the generator (module and fishocp version), never a date or a path, so
    regenerating the same controller gives the same bytes.
    """
    lines = ["/*", f" * {what}", " *", f" * Generated by fishocp {fishocp_version()} ({generator}).",
             " * Self-contained C99; no dynamic memory; uses nothing beyond <math.h>."]
    lines += [f" * {d}" if d else " *" for d in details]
    lines.append(" */")
    return "\n".join(lines)


def fishocp_version() -> str:
    """The installed fishocp version (without importing the package root)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fishocp")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def guard_name(prefix: str, suffix: str = "H") -> str:
    """Include-guard macro for a file of ``prefix``."""
    return f"{prefix.upper()}_{suffix}"


def name_list(names: Sequence[str], default: str, count: int) -> tuple[str, ...]:
    """``names`` if given with ``count`` entries, else ``default1..defaultN``; each a C-safe token.

    Raises
    ------
    ProblemError
        Wrong count or a name that is not an identifier.
    """
    out = tuple(names) if names else tuple(f"{default}{i + 1}" for i in range(count))
    if len(out) != count:
        raise ProblemError(f"expected {count} {default} names (got {len(out)}: {list(out)})")
    for n in out:
        c_identifier(n, f"{default} name")
    return out


def names_block(prefix: str, groups: Sequence[tuple[str, Sequence[str]]]) -> tuple[list[str], list[str]]:
    """Named constants: ``(header lines, source lines)``.

    The header gets ``#define PREFIX_N_<GROUP>S`` sizes, ``PREFIX_<GROUP>_<NAME>`` indices and
    ``extern`` declarations of the name strings ``prefix_<group>_names``; the source defines them.
    ``groups`` is ``[("STATE", names), ("INPUT", names), ...]``.
    """
    P = prefix.upper()
    head: list[str] = []
    src: list[str] = []
    for group, names in groups:
        head.append(f"#define {P}_N_{group}S {len(names)}")
        for i, n in enumerate(names):
            head.append(f"#define {P}_{group}_{n.upper()} {i}")
    for group, names in groups:
        size = max(len(names), 1)
        items = ", ".join(f'"{n}"' for n in names) if names else '""'
        head.append(f"extern const char *const {prefix}_{group.lower()}_names[{size}];")
        src.append(f"const char *const {prefix}_{group.lower()}_names[{size}] = {{{items}}};")
    return head, src
