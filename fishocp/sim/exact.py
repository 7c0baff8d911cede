"""Row-wise numpy operations that equal their per-run scalar counterparts bit for bit.

Batched closed loops (:mod:`fishocp.control.batch`,
:mod:`fishocp.applications.steering.batch_loop`) replay a per-run loop on arrays of runs.
Bitwise equality needs each floating-point operation of the per-run code to be the same
IEEE operation on the same operands, and three per-run operations are not element-wise:

* ``v @ z`` and ``np.linalg.norm(z)`` (``sqrt(z.dot(z))``) of 1-D arrays are BLAS ``ddot``
  calls, and ``A @ z`` is a ``dgemv``; the optimised kernels use fused multiply-adds, so an
  element-wise rewrite differs in the last bits.  :func:`row_dot` (``np.vecdot`` over the last
  axis) and :func:`row_matvec` (``np.matmul`` on a stack of columns) issue the same BLAS
  call once per row;
* ``math.remainder`` (the heading unwrap) has no ufunc: :func:`ieee_remainder` is ``fmod``
  followed by one exact correction.

``tests/test_batch_loop.py`` checks each helper against the per-run expression.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["row_dot", "row_matvec", "row_norm", "clip", "ieee_remainder"]


def row_dot(z: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v @ z[r]`` for every row ``r`` of ``z`` (R, n), through the same BLAS ``ddot``."""
    return np.vecdot(z, v)


def row_matvec(A: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``A @ z[r]`` for every row ``r`` of ``z`` (R, n), through the same BLAS ``dgemv``; (R, m)."""
    return np.matmul(A, z[:, :, None])[:, :, 0]


def row_norm(z: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(z[r])`` (``sqrt(z[r].dot(z[r]))``) for every row of ``z`` (R, n)."""
    return np.sqrt(np.vecdot(z, z))


def clip(u: np.ndarray, bound: float) -> np.ndarray:
    """``min(max(u, -bound), bound)`` element-wise (the servo limit of the per-run loop)."""
    return np.minimum(np.maximum(u, -bound), bound)


def ieee_remainder(x: np.ndarray, y: float) -> np.ndarray:
    """``math.remainder(x, y)`` element-wise, bit for bit (``y > 0`` finite, ``x`` finite).

    ``fmod`` is exact (``|r| < y``, sign of ``x``); when ``|r| > y / 2`` the result is
    ``r - copysign(y, r)``, exact by Sterbenz's lemma.  Exact ties ``|r| = y / 2`` depend on the
    parity of the quotient and are left to ``math.remainder``.
    """
    r = np.fmod(x, y)
    half = 0.5 * y
    r = np.where(np.abs(r) > half, r - np.copysign(y, r), r)
    tie = np.abs(r) == half
    if tie.any():
        r[tie] = [math.remainder(v, y) for v in np.asarray(x)[tie]]
    return r
