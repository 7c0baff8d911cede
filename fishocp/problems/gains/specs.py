"""Method specifications of :class:`~fishocp.problems.gains.GainSynthesis`: what the gains should do.

Each is a small frozen dataclass, validated at construction; in problem files it is a table
tagged with ``method`` (``"poles"``, ``"continuous_poles"``, ``"continuous_spec"``, ``"lqr"``,
``"kalman"``).  Complex poles are Python complex numbers or ``[re, im]`` pairs.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.serialize import jsonable
from fishocp.core.validation import require_finite, require_in, require_positive
from fishocp.methods.lti.design import continuous_spec_poles
from fishocp.methods.lti.model import DiscreteLTI, Matrix, as_matrix, weight_matrix

__all__ = ["MatrixLike", "Poles", "ContinuousPoles", "ContinuousSpec", "LQR", "Kalman", "NoiseEntry",
           "format_modes", "spec_to_dict"]

MatrixLike = Matrix | tuple[float, ...] | float
"""A matrix, a 1-D array (a diagonal for weights, one row/column for gains) or a scalar."""


def format_modes(modes: Any) -> str:
    """Poles or modes as short text: ``1.0122, 0.9099+0.009j``."""
    out = []
    for z in np.atleast_1d(np.asarray(modes, dtype=complex)):
        out.append(f"{z.real:.6g}" if abs(z.imag) < 1e-12 else f"{z.real:.6g}{z.imag:+.6g}j")
    return ", ".join(out)


def _complex_poles(field: str, values: Any) -> tuple[complex, ...]:
    """Normalise poles given as numbers, complex numbers or ``[re, im]`` pairs."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ProblemError(f"`{field}` must be a list of poles (got {values!r})")
    out = []
    for v in values:
        if isinstance(v, (list, tuple, np.ndarray)) and len(v) == 2 and not isinstance(v[0], (list, tuple)):
            re_, im_ = require_finite(f"{field} (real part)", v[0]), require_finite(f"{field} (imaginary part)", v[1])
            out.append(complex(re_, im_))
        elif isinstance(v, (complex, np.complexfloating)):
            if not (math.isfinite(v.real) and math.isfinite(v.imag)):
                raise ProblemError(f"`{field}` poles must be finite (got {v!r})")
            out.append(complex(v))
        else:
            out.append(complex(require_finite(field, v)))
    if not out:
        raise ProblemError(f"`{field}` must list at least one pole (got none)")
    _require_conjugates(field, out)
    return tuple(out)


def _require_conjugates(field: str, poles: list[complex]) -> None:
    """Complex poles must come with their conjugates (a real gain cannot place them otherwise)."""
    upper = sorted((p for p in poles if p.imag > 1e-12 * max(1.0, abs(p))), key=lambda p: (p.real, p.imag))
    lower = sorted((p.conjugate() for p in poles if p.imag < -1e-12 * max(1.0, abs(p))), key=lambda p: (p.real, p.imag))
    unmatched = []
    remaining = list(lower)
    for p in upper:
        match = next((q for q in remaining if abs(q - p) <= 1e-9 * max(1.0, abs(p))), None)
        if match is None:
            unmatched.append(p)
        else:
            remaining.remove(match)
    unmatched += [q.conjugate() for q in remaining]
    if unmatched:
        raise ProblemError(f"`{field}` has complex pole(s) {format_modes(unmatched)} without their conjugate; "
                           "a real gain places complex poles only in conjugate pairs")


def _check_count(field: str, poles: tuple[complex, ...], size: int) -> None:
    if len(poles) != size:
        raise ProblemError(f"`{field}` must list {size} poles, one per state of the loop (got {len(poles)})")


def _canonical(field: str, value: Any) -> Any:
    """A weight as float (× I), tuple (diagonal) or tuple of tuples, with finite entries."""
    arr = np.asarray(value, dtype=float) if not isinstance(value, bool) else None
    if arr is None or arr.dtype.kind not in "fiu":
        raise ProblemError(f"`{field}` must be a real scalar, diagonal or matrix (got {value!r})")
    if not np.isfinite(arr).all():
        raise ProblemError(f"`{field}` must have finite entries (got {value!r})")
    if arr.ndim == 0:
        return float(arr)
    if arr.ndim == 1:
        return tuple(float(v) for v in arr)
    if arr.ndim == 2:
        return tuple(tuple(float(v) for v in row) for row in arr)
    raise ProblemError(f"`{field}` must be at most two-dimensional (got shape {arr.shape})")


@dataclass(frozen=True)
class Poles:
    """Pole placement with the closed-loop (or observer) poles given in z.

    Attributes
    ----------
    poles
        Poles in the z-plane; complex ones as conjugate pairs (``[re, im]`` in files).
    """

    method: ClassVar[str] = "poles"
    poles: tuple[complex, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "poles", _complex_poles("poles", self.poles))

    def discrete_poles(self, dt: float, size: int, field: str) -> np.ndarray:
        """The poles in z, checked to number ``size``."""
        _check_count(f"{field}.poles", self.poles, size)
        return np.array(self.poles, dtype=complex)


@dataclass(frozen=True)
class ContinuousPoles:
    """Pole placement with poles given in continuous time, mapped by ``z = exp(s T)``.

    Attributes
    ----------
    poles
        Poles in the s-plane, rad/s; complex ones as conjugate pairs.  Sec. 4.1's gain K
        places ``s = -0.15, -0.5, -5`` rad/s at T = 0.5 s.
    """

    method: ClassVar[str] = "continuous_poles"
    poles: tuple[complex, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "poles", _complex_poles("poles", self.poles))

    def discrete_poles(self, dt: float, size: int, field: str) -> np.ndarray:
        """``exp(s dt)`` of the poles, checked to number ``size``."""
        _check_count(f"{field}.poles", self.poles, size)
        return np.exp(np.array(self.poles, dtype=complex) * dt)


@dataclass(frozen=True, kw_only=True)
class ContinuousSpec:
    """Poles from a continuous-time settling time and damping ratio.

    A dominant pair with damping ``damping`` whose exact step-response settling time (band
    ``tolerance``) is ``settling_time``; the remaining poles real at ``-fast_factor · ζ ω_n``.
    ``damping = 1`` is the critically damped, no-overshoot design named in Sec. 4.1; its double
    pole makes ``control.place`` refuse, and single-input designs fall back to Ackermann's
    formula with a :class:`~fishocp.core.errors.FishocpWarning`.

    Attributes
    ----------
    settling_time
        Settling time of the dominant pair, s (> 0).
    damping
        Damping ratio ζ (> 0; 1 critically damped, > 1 overdamped).
    fast_factor
        How many times faster than ``ζ ω_n`` the other poles decay (>= 1).
    tolerance
        Settling band as a fraction of the step (0.02 = 2 %).
    """

    method: ClassVar[str] = "continuous_spec"
    settling_time: float
    damping: float = 1.0
    fast_factor: float = 5.0
    tolerance: float = 0.02

    def __post_init__(self) -> None:
        require_positive("settling_time", self.settling_time)
        require_positive("damping", self.damping)
        if require_finite("fast_factor", self.fast_factor) < 1.0:
            raise ProblemError(f"`fast_factor` must be finite and >= 1 (got {self.fast_factor!r})")
        require_in("tolerance", self.tolerance, 0.0, 1.0, closed=(False, False))

    def continuous_poles(self, size: int) -> np.ndarray:
        """The s-plane poles, rad/s."""
        return continuous_spec_poles(size, self.settling_time, self.damping, self.fast_factor, self.tolerance)

    def discrete_poles(self, dt: float, size: int, field: str) -> np.ndarray:
        """``exp(s dt)`` of :meth:`continuous_poles`."""
        return np.exp(self.continuous_poles(size) * dt)


@dataclass(frozen=True)
class LQR:
    """Discrete LQR: minimise ``Σ x'Qx + u'Ru + 2x'Nu`` (``control.dlqr``).

    Attributes
    ----------
    Q
        State weight, symmetric positive semidefinite: scalar (× I), diagonal or matrix; with
        integral action it weighs ``x' = [x, q]``.
    R
        Input weight, symmetric positive definite.
    N
        Cross weight (states × inputs), or None.
    """

    method: ClassVar[str] = "lqr"
    Q: MatrixLike
    R: MatrixLike
    N: Matrix | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "Q", _canonical("feedback.Q", self.Q))
        object.__setattr__(self, "R", _canonical("feedback.R", self.R))
        if self.N is not None:
            object.__setattr__(self, "N", _canonical("feedback.N", self.N))
        if isinstance(self.Q, float) and self.Q < 0:
            raise ProblemError(f"`feedback.Q` must be symmetric positive semidefinite (got {self.Q!r} × I)")
        if isinstance(self.R, float) and not self.R > 0:
            raise ProblemError(f"`feedback.R` must be symmetric positive definite (got {self.R!r} × I)")

    def matrices(self, n: int, m: int, field: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """``(Q, R, N)`` expanded and checked for a loop with n states and m inputs."""
        Q = weight_matrix(f"{field}.Q", self.Q, n, definite=False)
        R = weight_matrix(f"{field}.R", self.R, m, definite=True)
        N = None if self.N is None else as_matrix(f"{field}.N", self.N, (n, m))
        return Q, R, N


class NoiseEntry(enum.StrEnum):
    """Where the process noise of a Kalman design enters."""

    STATE = "state"
    """``x(k+1) = A x + B u + w`` (G = I, W is n × n)."""
    INPUT = "input"
    """``x(k+1) = A x + B (u + w)`` (G = B, W is m × m): e.g. bias disturbances of the fish."""


@dataclass(frozen=True)
class Kalman:
    """Steady-state Kalman predictor gain for the observer of Eq. 4.2 (``control.dlqe``).

    Attributes
    ----------
    W
        Process-noise covariance (positive semidefinite): scalar (× I), diagonal or matrix.
    V
        Measurement-noise covariance (positive definite), rad² for the heading.
    noise
        Where the process noise enters (:class:`NoiseEntry`).
    """

    method: ClassVar[str] = "kalman"
    W: MatrixLike
    V: MatrixLike
    noise: NoiseEntry = NoiseEntry.STATE

    def __post_init__(self) -> None:
        object.__setattr__(self, "W", _canonical("observer.W", self.W))
        object.__setattr__(self, "V", _canonical("observer.V", self.V))
        try:
            object.__setattr__(self, "noise", NoiseEntry(self.noise))
        except ValueError:
            raise ProblemError(f"`observer.noise` must be one of {[e.value for e in NoiseEntry]} (got {self.noise!r})") from None

    def matrices(self, model: DiscreteLTI, field: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(G, W, V)`` expanded and checked for ``model``."""
        A, B, _, _ = model.matrices()
        G = np.eye(model.n) if self.noise is NoiseEntry.STATE else B
        W = weight_matrix(f"{field}.W", self.W, G.shape[1], definite=False)
        V = weight_matrix(f"{field}.V", self.V, model.p, definite=True)
        return G, W, V


def spec_to_dict(spec: Any) -> dict[str, Any]:
    """A method spec as a TOML-safe table with its ``method`` tag (real poles as numbers)."""
    out: dict[str, Any] = {"method": spec.method}
    for f in fields(spec):
        value = getattr(spec, f.name)
        if value is None:
            continue
        if f.name == "poles":
            value = [p.real if p.imag == 0 else [p.real, p.imag] for p in value]
        out[f.name] = value
    return jsonable(out)
