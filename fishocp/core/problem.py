"""What every declarative problem offers: validation at construction, ``solve()``, files.

A problem is a frozen dataclass mixing in :class:`Problem`.  It says what is
wanted; backends (registered in :mod:`fishocp.core.registry`) say how.  A class
that sets its own ``kind`` registers itself for problem files when it is
created.  Scenarios -- closed-loop simulation studies -- mix in :class:`Scenario`:
their ``solve()`` is their ``simulate()``.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, ClassVar, Self

from .errors import ConfigError
from .registry import register_kind, run
from .schema import from_mapping, read_toml
from .serialize import jsonable

__all__ = ["Problem", "Scenario", "FILE_META_KEYS"]

FILE_META_KEYS = frozenset({"kind", "title", "source", "description", "solve"})
"""Keys of a problem file that are not fields of the problem."""


class Problem:
    """Mixin for frozen problem dataclasses.

    Subclasses set ``kind`` (the problem-file ``kind``) and validate every field
    in ``__post_init__``.  Solving never mutates the problem.  A subclass that
    does not set its own ``kind`` gets ``kind = ""``: it is not a file kind, and
    backends written for its parent's exact kind do not claim it.
    """

    kind: ClassVar[str] = ""
    derived_problems: ClassVar[tuple[str, ...]] = ()
    """Names of methods returning related problems, usable as ``problem = "..."`` in compare entries."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "__post_init__" in cls.__dict__:
            cls.__post_init__ = _named_errors(cls.__dict__["__post_init__"], cls.__name__)  # type: ignore[attr-defined]
        if "kind" not in cls.__dict__:
            cls.kind = ""
        elif cls.kind:
            register_kind(cls)

    def solve(self, solver: Any = None, **options: Any) -> Any:
        """Solve with a registered backend, a profile (or its path), or the default.

        Parameters
        ----------
        solver
            Backend name, :class:`~fishocp.core.registry.Profile`, path to a
            profile TOML, or ``None`` for the best available backend.
        **options
            Backend options; unknown names raise :class:`~fishocp.core.errors.ConfigError`.

        Returns
        -------
        Solution
            A new solution object; check ``.status`` or call ``.raise_for_status()``.
        """
        return run(self, solver, options)

    def derived(self, name: str) -> Problem:
        """The related problem ``name`` (``"self"`` is this one), e.g. ``"virtual"``.

        Raises
        ------
        ConfigError
            ``name`` is not one of :attr:`derived_problems`.
        """
        if name == "self":
            return self
        if name not in self.derived_problems:
            raise ConfigError(f"unknown derived problem {name!r} for {self.kind}; allowed: {['self', *self.derived_problems]}")
        return getattr(self, name)()

    def report(self, solution: Any) -> dict[str, Any]:
        """Problem-specific extras for the CLI and JSON output (none by default)."""
        return {}

    def replace(self, **changes: Any) -> Self:
        """A validated copy with some fields changed (for sweeps)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-safe description, with ``kind``; ``from_dict`` reads it back."""
        out: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            out[f.name] = dataclasses.asdict(value) if dataclasses.is_dataclass(value) else value
        return jsonable(out)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of :meth:`to_dict` (``kind`` optional; unknown keys are errors)."""
        body = {k: v for k, v in data.items() if k != "kind"}
        body = {k: (float(v) if v in ("inf", "-inf") else v) for k, v in body.items()}
        return from_mapping(cls, body, where=cls.__name__)

    @classmethod
    def from_table(cls, data: Mapping[str, Any], where: str) -> Self:
        """Build from the table of a problem file; its metadata keys and ``[solve]`` table are skipped."""
        return from_mapping(cls, {k: v for k, v in data.items() if k not in FILE_META_KEYS}, where=where)

    @classmethod
    def from_file(cls, path: str | Path) -> Self:
        """Load from a problem file (its ``kind`` must match).

        Raises
        ------
        ConfigError
            Missing or malformed file, another kind, unknown keys.
        """
        data = read_toml(path)
        if data.get("kind") != cls.kind:
            raise ConfigError(f"{path}: kind {data.get('kind')!r} is not {cls.kind!r}")
        return cls.from_table(data, where=str(path))


def _named_errors(post_init: Callable[..., None], name: str) -> Callable[..., None]:
    """Wrap a problem's validation so that a builtin error from a value of the wrong type becomes a ProblemError."""
    import functools

    from .errors import FishocpError, ProblemError

    @functools.wraps(post_init)
    def checked(self: Any) -> None:
        try:
            post_init(self)
        except FishocpError:
            raise
        except (TypeError, ValueError, ArithmeticError, LookupError, AttributeError) as exc:
            raise ProblemError(f"{name}: invalid value ({type(exc).__name__}: {exc})") from exc

    return checked


class Scenario(Problem):
    """Mixin for closed-loop simulation studies (heading control, depth tracking, manoeuvres).

    Subclasses implement ``simulate(*, runs=None, progress=None)`` returning a
    :class:`~fishocp.results.simulation.SimulationSolution`; ``progress(done, total)``
    is called after each run.  ``solve()`` runs the same simulation: a scenario
    has no solver to choose.
    """

    def simulate(self, *, runs: int | None = None,
                 progress: Callable[[int, int], None] | None = None) -> Any:  # pragma: no cover - abstract
        """Run the scenario; see the subclass."""
        raise NotImplementedError

    def solve(self, solver: Any = None, **options: Any) -> Any:
        """The same as :meth:`simulate` (``solver`` must be ``None`` or ``"simulate"``).

        Raises
        ------
        ConfigError
            A solver name was given, or an option other than ``runs`` / ``progress``.
        """
        if solver not in (None, "simulate"):
            raise ConfigError(f"{type(self).__name__} is a simulation scenario: it has no solver "
                              f"(got solver={solver!r}); call simulate() or `fishocp simulate FILE`")
        unknown = sorted(set(options) - {"runs", "progress"})
        if unknown:
            raise ConfigError(f"{type(self).__name__}.solve(): unknown option(s) {unknown}; allowed: ['progress', 'runs']")
        return self.simulate(**options)
