"""Gain sign conventions and the matrix validation helpers of the LTI models and gain problems."""
from __future__ import annotations

import enum
from typing import Any

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import as_real_array

__all__ = ["Convention", "Matrix", "as_matrix", "matrix_tuple", "weight_matrix"]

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
    arr = as_real_array(name, value)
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
    arr = as_real_array(name, value)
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
