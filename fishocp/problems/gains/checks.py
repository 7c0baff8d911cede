"""Validation shared by the gain problems: tagged method tables, names, pole and mode rules."""
from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.schema import from_mapping
from fishocp.methods.lti.design import modes_beyond, uncontrollable_modes, unstable

from .specs import (
    LQR,
    ContinuousPoles,
    ContinuousSpec,
    Kalman,
    PartialPoles,
    Poles,
    TimeVaryingKalman,
    format_modes,
)

__all__ = ["FEEDBACK_METHODS", "OBSERVER_METHODS"]

FEEDBACK_METHODS: dict[str, type] = {"poles": Poles, "partial_poles": PartialPoles, "continuous_poles": ContinuousPoles,
                                     "continuous_spec": ContinuousSpec, "lqr": LQR}
OBSERVER_METHODS: dict[str, type] = {"poles": Poles, "partial_poles": PartialPoles, "continuous_poles": ContinuousPoles,
                                     "continuous_spec": ContinuousSpec, "kalman": Kalman,
                                     "time_varying_kalman": TimeVaryingKalman}
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def parse_spec(field: str, value: Any, methods: dict[str, type]) -> Any:
    """A method spec from an instance or a table tagged with ``method``."""
    if type(value) in methods.values():
        return value
    if isinstance(value, Mapping):
        body = dict(value)
        method = body.pop("method", None)
        if method not in methods:
            raise ConfigError(f"`{field}.method` must be one of {sorted(methods)} (got {method!r})")
        return from_mapping(methods[method], body, where=f"`{field}`")
    raise ProblemError(f"`{field}` must be one of {[c.__name__ for c in methods.values()]} (got {value!r})")


def check_name(field: str, name: str) -> None:
    if not isinstance(name, str) or (name and not _IDENTIFIER.match(name)):
        raise ProblemError(f"`{field}` must be empty or a C identifier (letters, digits, _) (got {name!r})")


def check_stable(field: str, poles: np.ndarray, allow_unstable: bool, continuous: bool = False) -> None:
    bad = np.asarray(poles, dtype=complex)[unstable(poles, continuous)]
    if bad.size and not allow_unstable:
        if continuous:
            raise ProblemError(f"`{field}` requests pole(s) {format_modes(bad)} in the closed right half-plane "
                               "(Re s >= 0); set allow_unstable = true to accept")
        raise ProblemError(f"`{field}` requests pole(s) {format_modes(bad)} on or outside the unit circle "
                           f"(|z| = {', '.join(f'{abs(z):.6g}' for z in bad)}); set allow_unstable = true to accept")


def check_partial(field: str, spec: PartialPoles, A: np.ndarray, B: np.ndarray, pair: str, continuous: bool,
                   allow_unstable: bool) -> None:
    """The modes partial placement moves: as many as poles given, controllable, the kept ones stable."""
    moved = modes_beyond(A, spec.alpha, continuous)
    where = f"Re λ >= {spec.alpha:g}" if continuous else f"|λ| >= {spec.alpha:g}"
    if len(moved) != len(spec.poles):
        raise ProblemError(f"`{field}.poles` must list {len(moved)} pole(s), one per mode of {pair} with {where} "
                           f"({format_modes(moved) or 'none'}) (got {len(spec.poles)})")
    bad = [z for z in uncontrollable_modes(A, B) if any(abs(z - w) <= 1e-9 * max(1.0, abs(z)) for w in moved)]
    require_modes(field, bad, "uncontrollable", pair, "the modes partial placement moves must be controllable")
    eig = np.linalg.eigvals(A)
    kept = eig[~(eig.real >= spec.alpha if continuous else np.abs(eig) >= spec.alpha)]
    if not allow_unstable and np.any(unstable(kept, continuous)):
        raise ProblemError(f"`{field}.alpha` = {spec.alpha:g} keeps the unstable mode(s) "
                           f"{format_modes(kept[unstable(kept, continuous)])} of {pair}; lower alpha to move them "
                           "or set allow_unstable = true")


def requested(spec: Any, A: np.ndarray, dt: float, size: int, field: str) -> np.ndarray:
    """The poles a placement spec asks for (for partial placement: the kept modes and the new poles)."""
    poles = spec.model_poles(dt, size, field)
    if isinstance(spec, PartialPoles):
        eig = np.linalg.eigvals(A)
        kept = eig[~(eig.real >= spec.alpha if dt == 0 else np.abs(eig) >= spec.alpha)]
        return np.concatenate([kept, poles])
    return poles


def require_modes(field: str, modes: list[complex], what: str, pair: str, rule: str) -> None:
    if modes:
        raise ProblemError(f"`{field}`: {what} mode(s) {format_modes(modes)} of {pair}; {rule}")
