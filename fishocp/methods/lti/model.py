"""Discrete LTI models as immutable values, gain conventions, and matrix validation helpers.

A :class:`DiscreteLTI` is what a gain problem stores: the matrices of
``x(k+1) = A x(k) + B u(k)``, ``y(k) = C x(k) + D u(k)`` as tuples (hashable, comparable,
JSON-safe) and the sample time.  It is built from a ``control.StateSpace`` /
``control.TransferFunction`` with a sample time, a preset name, or a table of matrices.
"""
from __future__ import annotations

import enum
import math
import os
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fishocp.core.errors import FishocpWarning, ProblemError

if TYPE_CHECKING:
    import control

__all__ = [
    "Convention",
    "DiscreteLTI",
    "Matrix",
    "as_matrix",
    "matrix_tuple",
    "weight_matrix",
    "as_model",
    "MODEL_PRESETS",
    "warn_user",
]

Matrix = tuple[tuple[float, ...], ...]
"""A real matrix stored row by row (what TOML arrays of arrays give)."""


class Convention(enum.StrEnum):
    """Sign convention of a state-feedback gain K.

    The seed uses both: ``u = K x̄ + K_d ψ_d`` in Eq. 4.3 (OSFC) and ``u = -K x + H q`` in
    Eq. 4.7 / 4.18 (PETC).  Only the sign of K changes; the integral gain H and the reference
    gain K_d always enter with a plus sign: ``u = ∓K x + H q + K_d r``.
    """

    NEGATIVE = "u=-Kx"
    """``u = -K x + H q + K_d r`` (python-control, Eq. 4.7 / 4.18)."""
    POSITIVE = "u=Kx"
    """``u = K x + H q + K_d r`` (Eq. 4.3)."""

    @property
    def sign(self) -> float:
        """Factor turning a gain in this convention into the ``u = -K x`` gain: -1 or +1."""
        return 1.0 if self is Convention.NEGATIVE else -1.0

    @classmethod
    def parse(cls, value: Any, name: str = "convention") -> Convention:
        """A Convention from itself or its string value.

        Raises
        ------
        ProblemError
            ``value`` is not ``"u=-Kx"`` or ``"u=Kx"``.
        """
        if isinstance(value, cls):
            return value
        try:
            return cls(str(value).replace(" ", ""))
        except ValueError:
            raise ProblemError(f"`{name}` must be one of {[m.value for m in cls]} (got {value!r})") from None


def as_matrix(name: str, value: Any, shape: tuple[int, int] | None = None, *,
              row_if_1d: bool = True) -> np.ndarray:
    """A finite real 2-D array; scalars become 1×1, 1-D arrays one row (or one column).

    Parameters
    ----------
    name
        Field name for error messages.
    value
        Scalar, sequence or array.
    shape
        Required shape, or None.
    row_if_1d
        Read a 1-D input as a row (True) or a column (False).

    Raises
    ------
    ProblemError
        Not real, not finite, more than two dimensions, or the wrong shape.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(f"`{name}` must be a real matrix (got {value!r})") from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr[None, :] if row_if_1d else arr[:, None]
    elif arr.ndim > 2:
        raise ProblemError(f"`{name}` must be at most two-dimensional (got shape {arr.shape})")
    if not np.isfinite(arr).all():
        raise ProblemError(f"`{name}` must have finite entries (got {value!r})")
    if shape is not None and arr.shape != shape:
        raise ProblemError(f"`{name}` must have shape {shape} (got {arr.shape})")
    return arr


def matrix_tuple(arr: np.ndarray) -> Matrix:
    """Rows of a 2-D array as a tuple of tuples of floats."""
    return tuple(tuple(float(v) for v in row) for row in np.atleast_2d(arr))


def weight_matrix(name: str, value: Any, size: int, *, definite: bool) -> np.ndarray:
    """A symmetric weight (``Q``, ``R``, covariances) from a scalar (× I), a diagonal or a matrix.

    Parameters
    ----------
    name
        Field name for error messages.
    value
        Scalar ``q`` (meaning ``q I``), 1-D diagonal of length ``size``, or ``size × size`` matrix.
    size
        Required dimension.
    definite
        Require positive definite (True) or positive semidefinite (False).

    Raises
    ------
    ProblemError
        Wrong size, not symmetric, or not (semi)definite; the message gives the smallest eigenvalue.
    """
    arr = np.asarray(value, dtype=float) if not isinstance(value, np.ndarray) else value.astype(float)
    if not np.isfinite(arr).all():
        raise ProblemError(f"`{name}` must have finite entries (got {value!r})")
    if arr.ndim == 0:
        arr = float(arr) * np.eye(size)
    elif arr.ndim == 1:
        if arr.size != size:
            raise ProblemError(f"`{name}` given as a diagonal must have {size} entries (got {arr.size})")
        arr = np.diag(arr)
    elif arr.shape != (size, size):
        raise ProblemError(f"`{name}` must be {size}×{size} (got shape {arr.shape})")
    scale = max(1.0, float(np.abs(arr).max()))
    if not np.allclose(arr, arr.T, rtol=0.0, atol=1e-12 * scale):
        raise ProblemError(f"`{name}` must be symmetric (largest asymmetry {np.abs(arr - arr.T).max():.3g})")
    smallest = float(np.linalg.eigvalsh((arr + arr.T) / 2).min())
    if definite and not smallest > 0:
        raise ProblemError(f"`{name}` must be symmetric positive definite; smallest eigenvalue {smallest:.6g}")
    if not definite and smallest < -1e-12 * scale:
        raise ProblemError(f"`{name}` must be symmetric positive semidefinite; smallest eigenvalue {smallest:.6g}")
    return (arr + arr.T) / 2


@dataclass(frozen=True, kw_only=True)
class DiscreteLTI:
    """A discrete-time LTI model ``x(k+1) = A x + B u``, ``y = C x + D u``.

    Attributes
    ----------
    A, B, C
        System matrices, rows as tuples: (n, n), (n, m), (p, n).
    D
        Feedthrough (p, m); empty means zero.
    dt
        Sample time, s (> 0).
    name
        Preset name or label (provenance only).
    """

    A: Matrix
    B: Matrix
    C: Matrix
    D: Matrix = ()
    dt: float
    name: str = ""

    def __post_init__(self) -> None:
        a = as_matrix("model.A", self.A)
        n = a.shape[0]
        if a.shape != (n, n) or n == 0:
            raise ProblemError(f"`model.A` must be square and non-empty (got shape {a.shape})")
        b = as_matrix("model.B", self.B, row_if_1d=False)
        if b.shape[0] != n:
            raise ProblemError(f"`model.B` must have {n} rows like A (got shape {b.shape})")
        c = as_matrix("model.C", self.C)
        if c.shape[1] != n:
            raise ProblemError(f"`model.C` must have {n} columns like A (got shape {c.shape})")
        d = np.zeros((c.shape[0], b.shape[1])) if len(self.D) == 0 else as_matrix("model.D", self.D, (c.shape[0], b.shape[1]))
        if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float)) or not (math.isfinite(self.dt) and self.dt > 0):
            raise ProblemError(f"`model.dt` must be a finite sample time > 0 s (got {self.dt!r}); "
                               "discretise continuous models explicitly, e.g. control.c2d(sys, dt)")
        for name, arr in (("A", a), ("B", b), ("C", c), ("D", d)):
            object.__setattr__(self, name, matrix_tuple(arr))
        object.__setattr__(self, "dt", float(self.dt))

    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.A)

    @property
    def m(self) -> int:
        """Number of inputs."""
        return len(self.B[0])

    @property
    def p(self) -> int:
        """Number of outputs."""
        return len(self.C)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` as float arrays."""
        return tuple(np.array(getattr(self, k), dtype=float) for k in "ABCD")  # type: ignore[return-value]

    def ss(self) -> control.StateSpace:
        """The model as a discrete ``control.StateSpace`` with its sample time."""
        import control  # lazily: python-control is heavy to import

        return control.ss(*self.matrices(), self.dt, name=self.name or None)

    @classmethod
    def from_lti(cls, system: control.StateSpace | control.TransferFunction, name: str = "") -> DiscreteLTI:
        """Convert a python-control model (transfer functions via ``control.ss``: its own realisation).

        Raises
        ------
        ProblemError
            The model is continuous-time or has no numeric sample time.
        """
        dt = system.dt
        if dt is None or dt is True or dt == 0:
            raise ProblemError(f"`model` must be a discrete-time model with a numeric sample time (got dt={dt!r}); "
                               "discretise explicitly, e.g. control.c2d(sys, 0.5)")
        import control

        s = control.ss(system)
        return cls(A=matrix_tuple(s.A), B=matrix_tuple(s.B), C=matrix_tuple(s.C), D=matrix_tuple(s.D),
                   dt=float(dt), name=name or str(getattr(system, "name", "")))


def seed_steering_model() -> DiscreteLTI:
    """The seed's identified steering model Eq. 4.1 (``dt = 0.5`` s), built without python-control.

    See :func:`fishocp.models.steering.steering_model` for the python-control form and provenance.
    """
    from fishocp.models.steering import STEERING_A, STEERING_B, STEERING_C, STEERING_SAMPLE_TIME

    return DiscreteLTI(A=STEERING_A, B=STEERING_B, C=STEERING_C, D=((0.0,),), dt=STEERING_SAMPLE_TIME,
                       name="steering_seed")


MODEL_PRESETS = {"steering_seed": seed_steering_model}
"""Named models usable as ``model = "NAME"`` in problem files."""


def as_model(value: Any, name: str = "model") -> DiscreteLTI:
    """Normalise a model given as DiscreteLTI, python-control LTI, preset name or table.

    Raises
    ------
    ProblemError
        Unknown preset, continuous-time model, bad matrices.
    ConfigError
        A table with unknown keys.
    """
    if isinstance(value, DiscreteLTI):
        return value
    control = sys.modules.get("control")  # a python-control model means python-control is imported
    if control is not None and isinstance(value, (control.StateSpace, control.TransferFunction)):
        return DiscreteLTI.from_lti(value)
    if isinstance(value, str):
        if value not in MODEL_PRESETS:
            raise ProblemError(f"`{name}` preset {value!r} is unknown; known presets: {sorted(MODEL_PRESETS)}")
        return MODEL_PRESETS[value]()
    if isinstance(value, Mapping):
        from fishocp.core.schema import from_mapping

        return from_mapping(DiscreteLTI, value, where=f"`{name}`")
    raise ProblemError(f"`{name}` must be a control.StateSpace/TransferFunction, a preset name "
                       f"{sorted(MODEL_PRESETS)} or a table of A, B, C, dt (got {type(value).__name__})")


def warn_user(message: str) -> None:
    """Issue a :class:`~fishocp.core.errors.FishocpWarning` attributed to the first frame outside fishocp."""
    package_dir = str(Path(__file__).resolve().parents[2])
    level, frame = 2, sys._getframe(1)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package_dir + os.sep):
        frame = frame.f_back
        level += 1
    warnings.warn(message, FishocpWarning, stacklevel=level)

