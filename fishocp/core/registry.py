"""Registries of problem kinds and solver backends.

Problem kinds: every :class:`~fishocp.core.problem.Problem` subclass that sets its
own ``kind`` registers itself when its class is created, so that problem files can
name it.

Backends register with a test of the problems they support -- problem kinds (the
exact class that declared the kind, never a subclass that did not declare its own)
or a capability such as "describes itself by ``ocp()``" -- and with the modules
they need.  Availability is checked when ``solve`` runs
(``importlib.util.find_spec``), never at import.  ``solver`` may be a registered
name, a :class:`Profile`, a path to a profile file, or ``None`` for the best
available backend.
"""
from __future__ import annotations

import dataclasses
import functools
import importlib.util
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import BackendUnavailable, ConfigError, SolverNotFound

__all__ = ["Backend", "Profile", "register_backend", "register_kind", "problem_kind", "problem_kinds", "backends_for", "kinds",
           "resolve", "run", "parse_options"]


@dataclass(frozen=True)
class Backend:
    """A registered solver backend for one or more problem classes.

    Attributes
    ----------
    name
        Registered name (``"analytic"``, ``"ipopt"``, ...).
    supports_problem
        ``supports_problem(problem) -> bool``: whether it solves this problem.
    options
        Frozen dataclass of its typed options; unknown options are errors.
    solve
        ``solve(problem, options) -> Solution``.
    requires
        Importable module names it needs (checked lazily).
    priority
        Higher is preferred when ``solver=None``.
    extra
        The pip extra that installs what it requires, for error messages.
    """

    name: str
    supports_problem: Callable[[Any], bool]
    options: type
    solve: Callable[[Any, Any], Any]
    requires: tuple[str, ...] = ()
    priority: int = 0
    extra: str = ""
    plugin_check: Callable[[], bool] | None = field(default=None, compare=False)

    def supports(self, problem: Any) -> bool:
        """Whether this backend solves this problem."""
        return bool(self.supports_problem(problem))

    def available(self) -> bool:
        """Whether the libraries it needs are importable (without importing them)."""
        if not all(importlib.util.find_spec(m) is not None for m in self.requires):
            return False
        return self.plugin_check() if self.plugin_check is not None else True


@dataclass(frozen=True)
class Profile:
    """A named option set for a backend, usually read from ``solvers/NAME.toml``.

    Attributes
    ----------
    backend
        Registered backend name.
    options
        Options passed to the backend (validated against its options class).
    name
        Profile name (the file stem).
    """

    backend: str
    options: Mapping[str, Any] = field(default_factory=dict)
    name: str = ""

    @classmethod
    def load(cls, path: str | Path) -> Profile:
        """Read a profile file: ``backend = "ipopt"`` and an ``[options]`` table."""
        from .schema import read_toml

        path = Path(path)
        data = read_toml(path, "solver profile")
        unknown = set(data) - {"backend", "options", "description"}
        if unknown:
            raise ConfigError(
                f"{path}: unknown key(s) {sorted(unknown)} in solver profile; "
                "allowed: backend, options, description"
            )
        if "backend" not in data or not isinstance(data["backend"], str):
            raise ConfigError(f"{path}: solver profile needs a string key 'backend'")
        options = data.get("options", {})
        if not isinstance(options, Mapping):
            raise ConfigError(f"{path}: 'options' must be a table (got {options!r})")
        return cls(backend=data["backend"], options=dict(options), name=path.stem)


_REGISTRY: dict[str, list[Backend]] = {}
_KINDS: dict[str, type] = {}


def register_kind(cls: type) -> type:
    """Make problem class ``cls`` loadable from files by its ``kind`` (called by ``Problem.__init_subclass__``).

    Raises
    ------
    ConfigError
        Another class already registered the same kind.
    """
    other = _KINDS.get(cls.kind)
    if other is not None and other.__qualname__ != cls.__qualname__:
        raise ConfigError(f"problem kind {cls.kind!r} of {cls.__qualname__} is already taken by {other.__qualname__}")
    _KINDS[cls.kind] = cls
    return cls


def problem_kinds() -> dict[str, type]:
    """The registered problem kinds (those whose modules have been imported)."""
    return dict(_KINDS)


def problem_kind(name: Any, where: str = "problem file") -> type:
    """The problem class registered as ``name``.

    Raises
    ------
    ConfigError
        ``name`` is missing, not a string, or not a registered kind.
    """
    if not isinstance(name, str) or name not in _KINDS:
        shown = repr(name) if len(repr(name)) <= 60 else repr(name)[:57] + "..."
        got = "missing 'kind'" if name is None else (f"unknown 'kind' {shown}" if isinstance(name, str)
                                                      else f"'kind' must be a string (got {type(name).__name__} {shown})")
        raise ConfigError(f"{where}: {got}; known kinds: {sorted(_KINDS)}")
    return _KINDS[name]


def kinds(*names: str) -> Callable[[Any], bool]:
    """A support test accepting problems whose class declared one of the kinds ``names``.

    Subclasses that do not declare their own kind have ``kind == ""`` and are not
    accepted: a backend written for one exact problem never silently answers a
    variant of it.
    """
    accepted = frozenset(names)

    def test(problem: Any) -> bool:
        return getattr(type(problem), "kind", "") in accepted

    return test


def register_backend(
    name: str,
    *,
    supports: Callable[[Any], bool],
    options: type,
    requires: tuple[str, ...] = (),
    priority: int = 0,
    extra: str = "",
    plugin_check: Callable[[], bool] | None = None,
) -> Callable[[Callable[[Any, Any], Any]], Callable[[Any, Any], Any]]:
    """Decorator registering ``solve(problem, options)`` as backend ``name``.

    ``supports(problem) -> bool`` says which problems it solves (see :func:`kinds`).
    """

    def decorate(fn: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
        _REGISTRY.setdefault(name, []).append(
            Backend(name, supports, options, fn, requires, priority, extra, plugin_check)
        )
        return fn

    return decorate


def backends_for(problem: Any) -> list[Backend]:
    """All registered backends supporting ``problem``, best first."""
    found = [b for group in _REGISTRY.values() for b in group if b.supports(problem)]
    return sorted(found, key=lambda b: -b.priority)


def resolve(problem: Any, solver: str | Path | Profile | Backend | None) -> tuple[Backend, Mapping[str, Any]]:
    """Find the backend for ``problem`` and the profile options that come with it.

    Raises
    ------
    SolverNotFound
        Unknown name, or no backend supports the problem.
    BackendUnavailable
        The backend needs a library that is not installed.
    """
    profile_options: Mapping[str, Any] = {}
    if isinstance(solver, Path) or (isinstance(solver, str) and solver.endswith(".toml")):
        solver = Profile.load(solver)
    if isinstance(solver, Profile):
        profile_options = solver.options
        solver = solver.backend
    candidates = backends_for(problem)
    kind = type(problem).__name__
    if isinstance(solver, Backend):
        backend = solver
        if not backend.supports(problem):
            raise SolverNotFound(f"backend {backend.name!r} does not support {kind}")
    elif solver is None:
        backend = next((b for b in candidates if b.available()), None)  # the best usable one (no later checks)
        if backend is None:
            raise SolverNotFound(f"no installed backend supports {kind}")
    else:
        named = [b for b in candidates if b.name == solver]
        if not named:
            names = sorted({b.name for b in candidates})
            raise SolverNotFound(f"unknown solver {solver!r} for {kind}; available: {', '.join(names)}")
        backend = named[0]
    if not backend.available():
        hint = f" (pip install 'fishocp[{backend.extra}]')" if backend.extra else ""
        raise BackendUnavailable(f"solver {backend.name!r} needs {', '.join(backend.requires) or 'a plugin'} which is not installed{hint}")
    return backend, profile_options


def parse_options(cls: type, options: Mapping[str, Any], where: str = "solve()") -> Any:
    """Build the typed options dataclass, refusing unknown keys.

    Raises
    ------
    ConfigError
        An option is not a field of ``cls``.
    """
    from .schema import build

    if not isinstance(options, Mapping):
        raise ConfigError(f"{where}: options must be a table of name = value (got {type(options).__name__})")
    allowed = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(map(str, set(options) - allowed))
    if unknown:
        raise ConfigError(
            f"{where}: unknown option(s) {unknown} for {cls.__name__}; allowed: {sorted(allowed)}"
        )
    _check_tables(cls, options, where)
    return build(lambda: cls(**options), f"{where} options")


@functools.lru_cache(maxsize=None)
def _mapping_options(cls: type) -> frozenset[str]:
    """Names of the options of ``cls`` declared as mappings (computed once per options class)."""
    import collections.abc
    import types
    import typing

    try:
        hints = typing.get_type_hints(cls)
    except Exception:  # noqa: BLE001 - unresolvable annotations: nothing to check
        return frozenset()
    names = set()
    for name, tp in hints.items():
        args = [a for a in typing.get_args(tp) if a is not type(None)] if typing.get_origin(tp) in (
            typing.Union, types.UnionType) else [tp]
        if any(typing.get_origin(a) in (dict, collections.abc.Mapping) or a in (dict, collections.abc.Mapping)
               for a in args):
            names.add(name)
    return frozenset(names)


def _check_tables(cls: type, options: Mapping[str, Any], where: str) -> None:
    """Options declared as mappings (e.g. ``solver_options``) must be tables, not strings or arrays."""
    mappings = _mapping_options(cls)
    for name, value in options.items():
        if name in mappings and value is not None and not isinstance(value, Mapping):
            raise ConfigError(f"{where}: option `{name}` must be a table of name = value "
                              f"(got {type(value).__name__} {str(value)[:40]!r})")


def run(problem: Any, solver: str | Path | Profile | Backend | None, options: Mapping[str, Any]) -> Any:
    """Resolve the backend, validate the options, solve, and stamp the wall time."""
    backend, profile_options = resolve(problem, solver)
    opts = parse_options(backend.options, {**profile_options, **options}, where=f"solver {backend.name!r}")
    start = time.perf_counter()
    solution = backend.solve(problem, opts)
    wall = time.perf_counter() - start
    if solution.stats.wall_time == 0.0:
        solution = dataclasses.replace(solution, stats=dataclasses.replace(solution.stats, wall_time=wall))
    return solution
