"""The vocabulary of the reproduction registry: items, quantities, checks, verdicts and computations.

An :class:`Item` is one figure, table or equation of the seed.  It lists the
:class:`Quantity` values it is judged by (the seed's value, where the text states it,
and the :class:`Check` that decides whether fishocp's value reproduces it), how
fishocp computes them (a :class:`ProblemFile` run or a :class:`Call` of a function)
and the :class:`Verdict` the project expects, with its explanation.  Nothing here
computes anything; :mod:`fishocp.reproduce.runner` does.
"""
from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Verdict", "Check", "close", "equal", "at_most", "at_least", "rounds_to", "factor", "decreasing", "Quantity", "ProblemFile",
           "Call", "Item"]


class Verdict(enum.StrEnum):
    """How fishocp's result relates to the seed's."""

    REPRODUCED = "reproduced"
    """Every compared quantity is within its tolerance of the seed's value."""
    EXPLAINED = "differs, explained"
    """At least one quantity differs from the seed's value, for a reason the explanation gives."""
    OPEN = "differs, open"
    """Not settled: the entry is defined, its numbers are reported, no verdict is claimed yet."""


@dataclass(frozen=True)
class Check:
    """How a computed value is compared with a reference value.

    Attributes
    ----------
    kind
        ``"close"`` (``|a - b| <= abs + rel |b|``), ``"equal"`` (exact, also for strings and
        booleans), ``"at_most"`` (``a <= b + abs``), ``"at_least"`` (``a >= b - abs``) or
        ``"rounds_to"`` (``a`` rounded to ``decimals`` places equals ``b``: the printed digits),
        ``"factor"`` (``b / rel <= a <= b rel``, ``rel > 1``) or ``"decreasing"`` (a sequence that
        strictly decreases; the reference is the seed's statement in words).
    abs, rel
        Absolute and relative tolerance (``close``; ``abs`` also for the one-sided kinds).
    decimals
        Decimal places of the printed value (``rounds_to``).
    """

    kind: str = "close"
    abs: float = 0.0
    rel: float = 0.0
    decimals: int | None = None

    def holds(self, value: Any, reference: Any) -> bool:
        """True when ``value`` passes this check against ``reference`` (element-wise for sequences)."""
        if self.kind == "decreasing":
            return (isinstance(value, (list, tuple)) and len(value) > 1
                    and all(a > b for a, b in zip(value[:-1], value[1:])))
        if isinstance(reference, (list, tuple)):
            if not isinstance(value, (list, tuple)) or len(value) != len(reference):
                return False
            return all(self.holds(v, r) for v, r in zip(value, reference))
        if self.kind == "equal":
            return value == reference
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return False
        if self.kind == "close":
            return abs(value - reference) <= self.abs + self.rel * abs(reference)
        if self.kind == "at_most":
            return value <= reference + self.abs
        if self.kind == "at_least":
            return value >= reference - self.abs
        if self.kind == "rounds_to":
            return round(value, self.decimals or 0) == reference
        if self.kind == "factor":
            return reference / self.rel <= value <= reference * self.rel if reference > 0 else False
        raise ValueError(f"unknown check kind {self.kind!r}")

    def describe(self) -> str:
        """The tolerance in words, e.g. ``"within 1e-4"``, ``"at most"``, ``"to 3 decimals"``."""
        if self.kind == "equal":
            return "exactly"
        if self.kind == "rounds_to":
            return f"to the printed {self.decimals} decimals"
        if self.kind == "factor":
            return f"within a factor {self.rel:g}"
        if self.kind == "decreasing":
            return "strictly decreasing"
        if self.kind == "at_most":
            return "at most" + (f" (+{self.abs:g})" if self.abs else "")
        if self.kind == "at_least":
            return "at least" + (f" (-{self.abs:g})" if self.abs else "")
        parts = ([f"{self.abs:g}"] if self.abs else []) + ([f"{100 * self.rel:g} %"] if self.rel else [])
        return "within " + " + ".join(parts) if parts else "exactly"


def close(abs: float = 0.0, rel: float = 0.0) -> Check:  # noqa: A002 - the tolerance's name
    """``|value - reference| <= abs + rel |reference|``."""
    return Check("close", abs=abs, rel=rel)


def equal() -> Check:
    """Exactly equal (numbers, strings, booleans)."""
    return Check("equal")


def at_most(abs: float = 0.0) -> Check:  # noqa: A002
    """``value <= reference + abs``."""
    return Check("at_most", abs=abs)


def at_least(abs: float = 0.0) -> Check:  # noqa: A002
    """``value >= reference - abs``."""
    return Check("at_least", abs=abs)


def factor(ratio: float) -> Check:
    """``reference / ratio <= value <= reference * ratio``."""
    return Check("factor", rel=ratio)


def decreasing() -> Check:
    """A strictly decreasing sequence."""
    return Check("decreasing")


def rounds_to(decimals: int) -> Check:
    """``round(value, decimals) == reference``: fishocp's value prints as the seed's digits."""
    return Check("rounds_to", decimals=decimals)


@dataclass(frozen=True)
class Quantity:
    """One number (or structure name, or yes/no fact) an item is judged by.

    Attributes
    ----------
    key
        Name of the value in what the computation returns.
    label
        What it is, in words.
    unit
        Unit of the value (``""`` when dimensionless).
    seed
        The seed's value (``None``: the seed states none; the quantity is fishocp's own).
    where
        Where the seed states it (``"Table 5.2"``, ``"Sec. 2.5"``).
    check
        How fishocp's value is compared with ``seed`` (``None``: reported, not compared).
    expect
        fishocp's own value, pinned so that a change shows (``None``: not pinned).
    expect_check
        How fishocp's value is compared with ``expect``.
    """

    key: str
    label: str
    unit: str = ""
    seed: Any = None
    where: str = ""
    check: Check | None = None
    expect: Any = None
    expect_check: Check | None = None

    @property
    def compared(self) -> bool:
        """Whether the quantity is compared with the seed's value."""
        return self.seed is not None and self.check is not None

    @property
    def pinned(self) -> bool:
        """Whether fishocp's value is pinned to an expected value."""
        return self.expect is not None and self.expect_check is not None


@dataclass(frozen=True)
class ProblemFile:
    """Computed by running a problem file as ``fishocp solve`` or ``fishocp simulate`` does.

    Attributes
    ----------
    path
        Problem file, relative to the project root (``problems/...``).
    metrics
        Quantity key -> dotted path into the result's ``to_dict()`` (``results.0.triggers``);
        a list index is a number, ``*`` maps over a list.
    runs, quick_runs
        Monte Carlo runs of a scenario (``None``: the file's own), full and ``--quick``.
    options, quick_options
        Solver options replacing the file's ``[solve] options`` (``None``: the file's).
    quick_fields
        Fields of the problem replaced with ``--quick`` (through the problem's own ``replace``,
        so its rules apply), e.g. fewer controllers of a scenario; the metrics must still
        point at the same entries.
    """

    path: str
    metrics: Mapping[str, str] = field(default_factory=dict)
    runs: int | None = None
    quick_runs: int | None = None
    options: Mapping[str, Any] | None = None
    quick_options: Mapping[str, Any] | None = None
    quick_fields: Mapping[str, Any] | None = None


@dataclass(frozen=True)
class Call:
    """Computed by a function ``"module:function"`` taking ``quick: bool`` and returning a :class:`Measured`.

    Attributes
    ----------
    target
        Import path of the function.
    source
        What it runs, for the report (a model call or an example).
    """

    target: str
    source: str = ""


@dataclass(frozen=True)
class Item:
    """One reproduction of a seed figure, table or equation.

    Attributes
    ----------
    id
        Identifier for ``--only`` (``fig_5_12``, ``table_4_1``, ``eq_3_31``).
    title
        What is reproduced, in words.
    chapter
        Chapter of the seed.
    seed_ref
        The place in the seed (figure, table, equation, section).
    quantities
        The values the item is judged by.
    compute
        How fishocp computes them.
    command
        The exact command that shows the result (``fishocp solve problems/...``).
    expected
        The verdict the project expects.
    explanation
        Why the verdict is what it is (for ``differs``: the reason).
    full_only
        Only the full report runs it (``--quick`` lists it as skipped).
    """

    id: str
    title: str
    chapter: int
    seed_ref: str
    quantities: tuple[Quantity, ...]
    compute: ProblemFile | Call
    command: str
    expected: Verdict
    explanation: str
    full_only: bool = False

    @property
    def source(self) -> str:
        """The problem file or the function that computes the item."""
        if isinstance(self.compute, ProblemFile):
            return self.compute.path
        return self.compute.source or self.compute.target
