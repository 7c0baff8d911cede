"""Shared behaviour of the declarative problem classes (DESIGN.md, "Problem")."""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, ClassVar, Self

from ..solution import jsonable

__all__ = ["Problem"]


class Problem:
    """Mixin for frozen problem dataclasses.

    Subclasses set ``kind`` (the problem-file ``kind``) and validate every field
    in ``__post_init__``.  Solving never mutates the problem.
    """

    kind: ClassVar[str] = ""
    derived_problems: ClassVar[tuple[str, ...]] = ()
    """Names of methods returning related problems, usable as ``problem = "..."`` in compare entries."""

    def solve(self, solver: Any = None, **options: Any) -> Any:
        """Solve with a registered backend, a profile (or its path), or the default.

        Parameters
        ----------
        solver
            Backend name, :class:`~fishocp.solvers.registry.Profile`, path to a
            profile TOML, or ``None`` for the best available backend.
        **options
            Backend options; unknown names raise :class:`~fishocp.errors.ConfigError`.

        Returns
        -------
        Solution
            A new solution object; check ``.status`` or call ``.raise_for_status()``.
        """
        from ..solvers.registry import run

        return run(self, solver, options)

    def derived(self, name: str) -> Problem:
        """The related problem ``name`` (``"self"`` is this one), e.g. ``"virtual"``.

        Raises
        ------
        ConfigError
            ``name`` is not one of :attr:`derived_problems`.
        """
        from ..errors import ConfigError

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
        from ..io import from_mapping

        body = {k: v for k, v in data.items() if k != "kind"}
        body = {k: (float(v) if v in ("inf", "-inf") else v) for k, v in body.items()}
        return from_mapping(cls, body, where=cls.__name__)

    @classmethod
    def from_file(cls, path: str | Path) -> Self:
        """Load from a problem file (its ``kind`` must match)."""
        from ..errors import ConfigError
        from ..io import load

        problem = load(path)
        if not isinstance(problem, cls):
            raise ConfigError(f"{path}: kind {problem.kind!r} is not {cls.kind!r}")
        return problem
