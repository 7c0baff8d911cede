"""Controller-gain synthesis and analysis as declarative problems (Sec. 4.1-4.2.1, Eq. 4.1-4.13).

:class:`GainSynthesis` designs a state-feedback gain (poles in z, continuous-time poles or
specifications, or discrete LQR), optionally with output integrators (Eq. 4.5-4.7), an observer
(poles or steady-state Kalman) and the reference gain of Eq. 4.3.  :class:`GainAnalysis` reports
the same certificates for given gain sets.  Method choices are small frozen dataclasses; in
problem files they are tables tagged with ``method``::

    [feedback]
    method = "continuous_poles"      # poles | continuous_poles | continuous_spec | lqr
    poles = [-0.15, -0.5, -5.0]      # complex poles as [re, im]
"""
from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.problem import Problem
from fishocp.core.schema import from_mapping
from fishocp.core.serialize import jsonable
from fishocp.methods.lti.design import augment_integral, uncontrollable_modes
from fishocp.methods.lti.model import Convention, DiscreteLTI, as_matrix, as_model, matrix_tuple, weight_matrix

from .specs import (
    LQR,
    ContinuousPoles,
    ContinuousSpec,
    Kalman,
    MatrixLike,
    NoiseEntry,
    Poles,
    format_modes,
    spec_to_dict,
)

__all__ = ["Poles", "ContinuousPoles", "ContinuousSpec", "LQR", "Kalman", "NoiseEntry", "GainSet",
           "GainSynthesis", "GainAnalysis", "analyse_gains"]

FEEDBACK_METHODS: dict[str, type] = {"poles": Poles, "continuous_poles": ContinuousPoles,
                                     "continuous_spec": ContinuousSpec, "lqr": LQR}
OBSERVER_METHODS: dict[str, type] = {"poles": Poles, "continuous_poles": ContinuousPoles,
                                     "continuous_spec": ContinuousSpec, "kalman": Kalman}
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _parse_spec(field: str, value: Any, methods: dict[str, type]) -> Any:
    """A method spec from an instance or a table tagged with ``method``."""
    if isinstance(value, tuple(methods.values())):
        return value
    if isinstance(value, Mapping):
        body = dict(value)
        method = body.pop("method", None)
        if method not in methods:
            raise ConfigError(f"`{field}.method` must be one of {sorted(methods)} (got {method!r})")
        return from_mapping(methods[method], body, where=f"`{field}`")
    raise ProblemError(f"`{field}` must be one of {[c.__name__ for c in methods.values()]} (got {value!r})")


def _check_name(field: str, name: str) -> None:
    if not isinstance(name, str) or (name and not _IDENTIFIER.match(name)):
        raise ProblemError(f"`{field}` must be empty or a C identifier (letters, digits, _) (got {name!r})")


def _check_stable(field: str, poles: np.ndarray, allow_unstable: bool) -> None:
    bad = [z for z in poles if abs(z) >= 1.0]
    if bad and not allow_unstable:
        raise ProblemError(f"`{field}` requests pole(s) {format_modes(bad)} on or outside the unit circle "
                           f"(|z| = {', '.join(f'{abs(z):.6g}' for z in bad)}); set allow_unstable = true to accept")


def _require_modes(field: str, modes: list[complex], what: str, pair: str, rule: str) -> None:
    if modes:
        raise ProblemError(f"`{field}`: {what} mode(s) {format_modes(modes)} of {pair}; {rule}")


@dataclass(frozen=True, kw_only=True)
class GainSynthesis(Problem):
    """Design controller gains for a discrete LTI model (Sec. 4.1-4.2.1).

    Parameters
    ----------
    model
        ``control.StateSpace`` / ``TransferFunction`` with a sample time, a preset name
        (``"steering_seed"``: Eq. 4.1) or a table ``{A, B, C, D?, dt}``; stored as
        :class:`~fishocp.methods.lti.model.DiscreteLTI`.
    feedback
        :class:`Poles`, :class:`ContinuousPoles`, :class:`ContinuousSpec` or :class:`LQR`;
        with ``integral`` it applies to the augmented pair (A', B') of Eq. 4.6 (n + p poles).
    observer
        :class:`Poles`, :class:`ContinuousPoles`, :class:`ContinuousSpec`, :class:`Kalman` or
        None: the gain L of Eq. 4.2 / 4.14 (n poles of ``A - L C``).
    integral
        Add output integrators ``q(k+1) = q(k) + y(k)`` and design ``K' = [-K, H]`` (Eq. 4.5-4.7).
    reference_gain
        Compute K_d for zero steady-state error of ``y`` to a constant reference (Eq. 4.3);
        needs as many inputs as outputs and no integral action (which already gives it).
    convention
        Sign convention of the reported K (``"u=-Kx"`` or ``"u=Kx"``, the latter is Eq. 4.3's).
    allow_unstable
        Accept requested poles on or outside the unit circle.
    lyapunov_Q
        Q of ``Λ'PΛ - P = -Q`` (Eq. 4.8, 4.11): scalar (× I), diagonal or matrix; identity if None.
    name
        Identifier used as the prefix in firmware exports.

    Raises
    ------
    ProblemError
        Bad dimensions or values, unstable or unpaired poles, uncontrollable/unobservable modes.
    ConfigError
        Unknown ``method`` or keys in a method table.

    Examples
    --------
    >>> from fishocp.models.steering import steering_model
    >>> p = GainSynthesis(model=steering_model(), feedback=ContinuousPoles([-0.15, -0.5, -5.0]),
    ...                   reference_gain=True, convention="u=Kx")
    >>> p.model.n, p.requested_poles().round(4).real.tolist()
    (3, [0.9277, 0.7788, 0.0821])
    """

    kind: ClassVar[str] = "gain_synthesis"

    model: DiscreteLTI | str
    feedback: Poles | ContinuousPoles | ContinuousSpec | LQR
    observer: Poles | ContinuousPoles | ContinuousSpec | Kalman | None = None
    integral: bool = False
    reference_gain: bool = False
    convention: Convention = Convention.NEGATIVE
    allow_unstable: bool = False
    lyapunov_Q: MatrixLike | None = None
    name: str = ""

    def __post_init__(self) -> None:
        model = as_model(self.model)
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "feedback", _parse_spec("feedback", self.feedback, FEEDBACK_METHODS))
        if self.observer is not None:
            object.__setattr__(self, "observer", _parse_spec("observer", self.observer, OBSERVER_METHODS))
        object.__setattr__(self, "convention", Convention.parse(self.convention))
        for flag in ("integral", "reference_gain", "allow_unstable"):
            if not isinstance(getattr(self, flag), bool):
                raise ProblemError(f"`{flag}` must be true or false (got {getattr(self, flag)!r})")
        _check_name("name", self.name)
        n, m, p = model.n, model.m, model.p
        A, B, C, D = model.matrices()
        A_fb, B_fb = augment_integral(A, B, C, D) if self.integral else (A, B)
        pair = "(A', B') of Eq. 4.6" if self.integral else "(A, B)"
        hint = " (integral action also needs m >= p and no plant zero at z = 1)" if self.integral else ""
        fb = self.feedback
        if isinstance(fb, LQR):
            fb.matrices(A_fb.shape[0], m, "feedback")
            unstable = [z for z in uncontrollable_modes(A_fb, B_fb) if abs(z) >= 1]
            _require_modes("feedback", unstable, "unstable uncontrollable", pair,
                           "LQR needs a stabilisable pair" + hint)
        else:
            poles = fb.discrete_poles(model.dt, A_fb.shape[0], "feedback")
            _check_stable("feedback", poles, self.allow_unstable)
            _require_modes("feedback", uncontrollable_modes(A_fb, B_fb), "uncontrollable", pair,
                           "pole placement needs a controllable pair" + hint)
        obs = self.observer
        if isinstance(obs, Kalman):
            obs.matrices(model, "observer")
            unstable = [z for z in uncontrollable_modes(A.T, C.T) if abs(z) >= 1]
            _require_modes("observer", unstable, "unstable unobservable", "(A, C)", "a Kalman gain needs a detectable pair")
        elif obs is not None:
            poles = obs.discrete_poles(model.dt, n, "observer")
            _check_stable("observer", poles, self.allow_unstable)
            _require_modes("observer", uncontrollable_modes(A.T, C.T), "unobservable", "(A, C)",
                           "observer pole placement needs an observable pair")
        if self.reference_gain and self.integral:
            raise ProblemError("`reference_gain` must be false when `integral` is true: "
                               "the integrators already remove the steady-state error (Eq. 4.5-4.7)")
        if self.reference_gain and m != p:
            raise ProblemError(f"`reference_gain` needs as many inputs as outputs (model has m = {m}, p = {p})")
        if self.lyapunov_Q is not None:
            weight_matrix("lyapunov_Q", self.lyapunov_Q, A_fb.shape[0], definite=True)

    def requested_poles(self) -> np.ndarray | None:
        """The closed-loop poles in z the feedback spec asks for (None for LQR)."""
        if isinstance(self.feedback, LQR):
            return None
        size = self.model.n + (self.model.p if self.integral else 0)
        return self.feedback.discrete_poles(self.model.dt, size, "feedback")

    def requested_observer_poles(self) -> np.ndarray | None:
        """The observer poles in z the observer spec asks for (None for Kalman or no observer)."""
        if self.observer is None or isinstance(self.observer, Kalman):
            return None
        return self.observer.discrete_poles(self.model.dt, self.model.n, "observer")

    def lyapunov_weight(self) -> np.ndarray:
        """Q of Eq. 4.8 / 4.11 as a matrix of the loop's size."""
        size = self.model.n + (self.model.p if self.integral else 0)
        return np.eye(size) if self.lyapunov_Q is None else weight_matrix("lyapunov_Q", self.lyapunov_Q, size, definite=True)

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-safe description with tagged method tables; ``from_dict`` reads it back."""
        out: dict[str, Any] = {"kind": self.kind, "model": dataclasses.asdict(self.model),
                               "feedback": spec_to_dict(self.feedback)}
        if self.observer is not None:
            out["observer"] = spec_to_dict(self.observer)
        out.update(integral=self.integral, reference_gain=self.reference_gain, convention=self.convention.value,
                   allow_unstable=self.allow_unstable, name=self.name)
        if self.lyapunov_Q is not None:
            out["lyapunov_Q"] = self.lyapunov_Q
        return jsonable(out)


@dataclass(frozen=True, kw_only=True)
class GainSet:
    """One set of given gains to analyse.

    Attributes
    ----------
    name
        Identifier (C identifier; used as prefix in exports).
    K
        State-feedback gain (m, n); a flat list is one row.
    L
        Observer gain (n, p) of Eq. 4.2 / 4.14; a flat list is one column.
    H
        Integral gain (m, p) on ``q(k+1) = q(k) + y(k)`` (Eq. 4.5, 4.7); a scalar is 1×1.
    Kd
        Reference gain (m, p) of Eq. 4.3; a scalar is 1×1.
    convention
        Sign convention of K: ``"u=-Kx"`` (Eq. 4.7, 4.18) or ``"u=Kx"`` (Eq. 4.3).
    source
        Where the numbers come from (e.g. ``"Sec. 4.1"``).
    """

    name: str
    K: MatrixLike
    L: MatrixLike | None = None
    H: MatrixLike | None = None
    Kd: MatrixLike | None = None
    convention: Convention = Convention.NEGATIVE
    source: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            raise ProblemError("`gain_sets.name` must be a non-empty C identifier (got '')")
        _check_name("gain_sets.name", self.name)
        if self.K is None:
            raise ProblemError(f"`{self.name}.K` is required: the state-feedback gain (m, n) to analyse (got None)")
        object.__setattr__(self, "convention", Convention.parse(self.convention, f"{self.name}.convention"))
        for field, column in (("K", False), ("L", True), ("H", False), ("Kd", False)):
            value = getattr(self, field)
            if value is not None:
                arr = as_matrix(f"{self.name}.{field}", value, row_if_1d=not column)
                object.__setattr__(self, field, matrix_tuple(arr))

    def arrays(self, model: DiscreteLTI) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """``(K, L, H, Kd)`` as arrays, K converted to ``u = -K x``, shapes checked against ``model``.

        Raises
        ------
        ProblemError
            A gain has the wrong shape for the model.
        """
        n, m, p = model.n, model.m, model.p
        shapes = {"K": (m, n), "L": (n, p), "H": (m, p), "Kd": (m, p)}
        out = []
        for field, shape in shapes.items():
            value = getattr(self, field)
            out.append(None if value is None else as_matrix(f"{self.name}.{field}", value, shape))
        out[0] = self.convention.sign * out[0]
        return tuple(out)  # type: ignore[return-value]

    def to_dict(self) -> dict[str, Any]:
        """TOML-safe table (None fields left out)."""
        out = {"name": self.name, "K": self.K, "L": self.L, "H": self.H, "Kd": self.Kd,
               "convention": self.convention.value, "source": self.source}
        return jsonable({k: v for k, v in out.items() if v is not None})


@dataclass(frozen=True, kw_only=True)
class GainAnalysis(Problem):
    """Certificates of given gain sets on one model (the report of :class:`GainSynthesis`).

    Parameters
    ----------
    model
        As for :class:`GainSynthesis`.
    gain_sets
        One or more :class:`GainSet` (tables ``[[gain_sets]]`` in files); names unique.
    lyapunov_Q
        Q of Eq. 4.8 / 4.11 for every set (identity of the loop's size if None).

    Raises
    ------
    ProblemError
        No gain set, duplicate names, gains of the wrong shape, non-finite entries.
    """

    kind: ClassVar[str] = "gain_analysis"

    model: DiscreteLTI | str
    gain_sets: tuple[GainSet, ...]
    lyapunov_Q: MatrixLike | None = None

    def __post_init__(self) -> None:
        model = as_model(self.model)
        object.__setattr__(self, "model", model)
        sets = self.gain_sets
        if isinstance(sets, GainSet):
            sets = (sets,)
        sets = tuple(s if isinstance(s, GainSet) else from_mapping(GainSet, s, where="`gain_sets`") for s in sets)
        if not sets:
            raise ProblemError("`gain_sets` must hold at least one gain set (got none)")
        names = [s.name for s in sets]
        dupes = sorted({x for x in names if names.count(x) > 1})
        if dupes:
            raise ProblemError(f"`gain_sets` names must be unique (repeated: {dupes})")
        object.__setattr__(self, "gain_sets", sets)
        for s in sets:
            _, _, H, _ = s.arrays(model)
            if self.lyapunov_Q is not None:
                size = model.n + (model.p if H is not None else 0)
                weight_matrix("lyapunov_Q", self.lyapunov_Q, size, definite=True)

    def lyapunov_weight(self, integral: bool) -> np.ndarray:
        """Q of Eq. 4.8 / 4.11 for a loop with or without integrators."""
        size = self.model.n + (self.model.p if integral else 0)
        return np.eye(size) if self.lyapunov_Q is None else weight_matrix("lyapunov_Q", self.lyapunov_Q, size, definite=True)

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-safe description; ``from_dict`` reads it back."""
        out: dict[str, Any] = {"kind": self.kind, "model": dataclasses.asdict(self.model),
                               "gain_sets": [s.to_dict() for s in self.gain_sets]}
        if self.lyapunov_Q is not None:
            out["lyapunov_Q"] = self.lyapunov_Q
        return jsonable(out)


def analyse_gains(model: Any, K: Any, L: Any = None, H: Any = None, Kd: Any = None,
                  convention: Convention | str = "u=-Kx", *, lyapunov_Q: Any = None, name: str = "gains",
                  solver: Any = None) -> Any:
    """Certificates of given gains: ranks, poles, spectral radius, Lyapunov P and ε (Eq. 4.8, 4.13).

    Parameters
    ----------
    model
        ``control.StateSpace`` / ``TransferFunction`` with a sample time, or a preset name.
    K, L, H, Kd
        Feedback (m, n), observer (n, p), integral (m, p) and reference (m, p) gains.
    convention
        ``"u=-Kx"`` (``u = -K x + H q + K_d r``, Eq. 4.7) or ``"u=Kx"`` (Eq. 4.3).
    lyapunov_Q
        Q of ``Λ'PΛ - P = -Q``; identity if None.
    name
        Identifier of the gain set.
    solver
        ``None``/``"control"`` (P from Q) or ``"sdp"`` (P maximising ε; needs ``fishocp[sdp]``).

    Returns
    -------
    GainSolution
        Check ``.stable``; ``.to_dict()`` for export.

    Examples
    --------
    >>> sol = analyse_gains("steering_seed", [3.7, -3.33, 2.93], H=0.05)  # Sec. 4.2.4
    >>> sol.stable, round(sol.spectral_radius, 4)
    (False, 1.0157)
    """
    gains = GainSet(name=name, K=K, L=L, H=H, Kd=Kd, convention=Convention.parse(convention))
    problem = GainAnalysis(model=model, gain_sets=(gains,), lyapunov_Q=lyapunov_Q)
    return problem.solve(solver).results[0]

