"""Method specifications of :class:`~fishocp.problems.gains.GainSynthesis`: what the gains should do.

Each is a small frozen dataclass, validated at construction; in problem files it is a table
tagged with ``method`` (``"poles"``, ``"partial_poles"``, ``"continuous_poles"``,
``"continuous_spec"``, ``"lqr"``, ``"kalman"``, ``"time_varying_kalman"``).  Complex poles are
Python complex numbers or ``[re, im]`` pairs.  Poles are in the model's own time base: z for a
discrete model, s (rad/s) for a continuous one; the ``continuous_*`` specifications are in s and
are mapped by ``z = exp(s T)`` onto a discrete model.  :class:`Discretisation` says how a
continuous design is turned into a discrete one.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.serialize import jsonable
from fishocp.core.validation import as_real_array, require_finite, require_in, require_int, require_positive
from fishocp.methods.lti.design import continuous_spec_poles
from fishocp.methods.lti.model import LTIModel, Matrix, as_matrix, weight_matrix

from .discretisation import Discretisation

__all__ = ["MatrixLike", "Poles", "PartialPoles", "ContinuousPoles", "ContinuousSpec", "LQR", "Kalman",
           "TimeVaryingKalman", "NoiseEntry", "Discretisation", "format_modes", "spec_to_dict"]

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
    if isinstance(values, (str, bytes, dict)) or not hasattr(values, "__iter__") or \
            (isinstance(values, np.ndarray) and values.ndim == 0):
        raise ProblemError(f"`{field}` must be a list of poles (got {values!r})")
    out = []
    for v in values:
        if isinstance(v, (list, tuple, np.ndarray)) and not (isinstance(v, np.ndarray) and v.ndim == 0) and len(v) == 2 \
                and not isinstance(v[0], (list, tuple)):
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
    if isinstance(value, (bool, np.bool_)):
        raise ProblemError(f"`{field}` must be a real scalar, diagonal or matrix (got {value!r})")
    arr = as_real_array(field, value, finite=False)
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
    """Pole placement with the closed-loop (or observer) poles in the model's time base.

    Attributes
    ----------
    poles
        Poles in the z-plane for a discrete model, in the s-plane (rad/s) for a continuous one;
        complex ones as conjugate pairs (``[re, im]`` in files).
    """

    method: ClassVar[str] = "poles"
    poles: tuple[complex, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "poles", _complex_poles("poles", self.poles))

    def discrete_poles(self, dt: float, size: int, field: str) -> np.ndarray:
        """The poles in z, checked to number ``size``."""
        _check_count(f"{field}.poles", self.poles, size)
        return np.array(self.poles, dtype=complex)

    def model_poles(self, dt: float, size: int, field: str) -> np.ndarray:
        """The poles in the model's time base (``dt = 0``: s), checked to number ``size``."""
        _check_count(f"{field}.poles", self.poles, size)
        return np.array(self.poles, dtype=complex)


@dataclass(frozen=True, kw_only=True)
class PartialPoles:
    """Partial pole placement (``control.place_varga`` with ``alpha``, SLICOT ``SB01BD``; needs slycot).

    Only the modes of the pair beyond ``alpha`` move: those with ``Re λ >= alpha`` (continuous,
    rad/s) or ``|λ| >= alpha`` (discrete); the others are kept.

    Attributes
    ----------
    poles
        Where the moved modes go, in the model's time base; one pole per moved mode.
    alpha
        The boundary: a real part in rad/s (continuous) or a modulus >= 0 (discrete).
    """

    method: ClassVar[str] = "partial_poles"
    poles: tuple[complex, ...]
    alpha: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "poles", _complex_poles("poles", self.poles))
        object.__setattr__(self, "alpha", require_finite("alpha", self.alpha))

    def model_poles(self, dt: float, size: int, field: str) -> np.ndarray:
        """The poles for the moved modes (their number is checked against the pair by the problem)."""
        if dt > 0 and self.alpha < 0:
            raise ProblemError(f"`{field}.alpha` is a modulus for a discrete model and must be >= 0 (got {self.alpha!r})")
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

    def model_poles(self, dt: float, size: int, field: str) -> np.ndarray:
        """s-plane poles for a continuous model (``dt = 0``), else :meth:`discrete_poles`."""
        if dt == 0:
            _check_count(f"{field}.poles", self.poles, size)
            return np.array(self.poles, dtype=complex)
        return self.discrete_poles(dt, size, field)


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

    def model_poles(self, dt: float, size: int, field: str) -> np.ndarray:
        """:meth:`continuous_poles` for a continuous model (``dt = 0``), else :meth:`discrete_poles`."""
        return self.continuous_poles(size) if dt == 0 else self.discrete_poles(dt, size, field)


@dataclass(frozen=True)
class LQR:
    """LQR: minimise ``Σ x'Qx + u'Ru + 2x'Nu`` (``control.dlqr``), or ``∫ x'Qx + u'Ru + 2x'Nu dt``
    for a continuous model (``control.lqr``).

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
        if N is not None:
            joint = np.block([[Q, N], [N.T, R]])
            smallest = float(np.linalg.eigvalsh(joint).min())
            if smallest < -1e-12 * max(1.0, float(np.abs(joint).max())):
                raise ProblemError(f"`{field}.N`: the joint weight [[Q, N], [N', R]] must be positive semidefinite "
                                   f"(a cost bounded below); smallest eigenvalue {smallest:.6g}")
        return Q, R, N


class NoiseEntry(enum.StrEnum):
    """Where the process noise of a Kalman design enters."""

    STATE = "state"
    """``x(k+1) = A x + B u + w`` (G = I, W is n × n)."""
    INPUT = "input"
    """``x(k+1) = A x + B (u + w)`` (G = B, W is m × m): e.g. bias disturbances of the fish."""


@dataclass(frozen=True)
class Kalman:
    """Steady-state Kalman gain for the observer of Eq. 4.2: the one-step predictor of a discrete
    model (``control.dlqe``) or the Kalman-Bucy filter of a continuous one (``control.lqe``).

    Attributes
    ----------
    W
        Process-noise covariance (positive semidefinite): scalar (× I), diagonal or matrix; a
        spectral density (units² · s) for a continuous model.
    V
        Measurement-noise covariance (positive definite), rad² for the heading; a spectral
        density for a continuous model.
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

    def matrices(self, model: LTIModel, field: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(G, W, V)`` expanded and checked for ``model``."""
        A, B, _, _ = model.matrices()
        G = np.eye(model.n) if self.noise is NoiseEntry.STATE else B
        W = weight_matrix(f"{field}.W", self.W, G.shape[1], definite=False)
        V = weight_matrix(f"{field}.V", self.V, model.p, definite=True)
        return G, W, V


@dataclass(frozen=True, kw_only=True)
class TimeVaryingKalman(Kalman):
    """Finite-horizon (time-varying) Kalman filter from a given initial covariance.

    Discrete: the Riccati recursion ``P(k+1) = A P A' + G W G' - A P C'(C P C' + V)^-1 C P A'``
    from ``P(0) = P0`` with the predictor gains ``L(k) = A P(k) C'(C P(k) C' + V)^-1``;
    continuous: ``dP/dt = A P + P A' + G W G' - P C' V^-1 C P`` with ``L(t) = P(t) C' V^-1``.
    The solution reports the gain schedule over ``horizon``; its estimator is python-control's
    time-varying filter (``control.create_estimator_iosystem``); its ``L`` and certificates are
    those of the steady state the schedule tends to.

    Attributes
    ----------
    P0
        Initial error covariance (positive semidefinite): scalar (× I), diagonal or matrix.
    horizon
        Length of the schedule, s (a whole number of samples for a discrete model).
    points
        Number of schedule points of a continuous model (the discrete schedule has one per sample).
    """

    method: ClassVar[str] = "time_varying_kalman"
    P0: MatrixLike = 1.0
    horizon: float = 10.0
    points: int = 101

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "P0", _canonical("observer.P0", self.P0))
        require_positive("observer.horizon", self.horizon)
        require_int("observer.points", self.points, minimum=2)

    def initial_covariance(self, n: int, field: str) -> np.ndarray:
        """``P0`` as an n × n matrix, checked positive semidefinite."""
        return weight_matrix(f"{field}.P0", self.P0, n, definite=False)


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
