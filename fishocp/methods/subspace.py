"""MOESP subspace identification (Verhaegen & Dewilde 1992; PO-MOESP, Verhaegen 1994), Sec. 3.4.

The seed identifies its discrete steering model (Eq. 3.30) with MOESP [90].  This
is the past-output (PO) variant: past inputs and outputs instrument the future
outputs, which keeps the estimate consistent when the output noise is coloured --
as it is for a heading computed from differences of noisy positions.

Steps: block Hankel matrices of past/future inputs and outputs; an LQ
factorisation; the SVD of the block that maps past data to future outputs gives
the extended observability matrix, hence ``C`` and (shift invariance) ``A``;
``B``, ``D`` and the initial state follow from linear least squares on the record.

Peers (``benchmarks/bench_moesp.py``, ``tests/test_moesp.py``): on the seed's 100-s
steering record SIPPY's MOESP (sippy-unipi) and nfoursid agree with this
implementation on noise-free data (Markov parameters to 1e-6) but were 4x and 19x
slower, and on that noisy heading record their models validated with about twice the
MSE on the same 50 validation runs.  Neither replaces this module; they stay
test/benchmark references.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.validation import as_real_array, require_int, require_positive

if TYPE_CHECKING:
    import control

__all__ = ["moesp", "moesp_fit", "MoespFit", "default_horizon"]


@dataclass(frozen=True)
class MoespFit:
    """Everything :func:`moesp_fit` estimates.

    Attributes
    ----------
    system
        ``x+ = A x + B u``, ``y = C x + D u`` with sample time ``dt``.
    x0
        Least-squares initial state in the same basis.
    singular_values
        Singular values of the past-to-future block (order selection: a gap after ``order``).
    horizon
        Block rows used.
    """

    system: control.StateSpace
    x0: np.ndarray
    singular_values: np.ndarray
    horizon: int


def default_horizon(order: int) -> int:
    """Block rows used unless given: ``2 order + 2`` (more than the order, not too many)."""
    return 2 * order + 2


def moesp(u: ArrayLike, y: ArrayLike, order: int = 3, dt: float = 1.0, *, horizon: int | None = None,
          feedthrough: bool = False) -> control.StateSpace:
    """Identify a discrete state-space model of ``order`` from input ``u`` and output ``y``.

    Parameters
    ----------
    u, y
        Input and output records, shape ``(N,)`` or ``(N, m)`` / ``(N, l)``, sampled every ``dt``.
    order
        State dimension ``n`` (the seed's steering model: 3).
    dt
        Sample time, s (the seed's: 0.5 s).
    horizon
        Block rows ``i > n``; default :func:`default_horizon`.
    feedthrough
        Estimate ``D``; ``False`` fixes ``D = 0`` (a strictly proper model, as Eq. 3.30).

    Returns
    -------
    control.StateSpace
        The identified model with sample time ``dt``.

    Raises
    ------
    ProblemError
        ``u``/``y`` of different lengths, NaN, a bad ``order``/``horizon``, or a
        record too short for the Hankel matrices the order needs.
    """

    return moesp_fit(u, y, order, dt, horizon=horizon, feedthrough=feedthrough).system


def moesp_fit(u: ArrayLike, y: ArrayLike, order: int = 3, dt: float = 1.0, *, horizon: int | None = None,
              feedthrough: bool = False) -> MoespFit:
    """:func:`moesp`, also returning the initial state and the singular values."""
    import control

    u2, y2 = _records(u, y)
    dt = require_positive("dt", dt)
    require_int('order', order, minimum=1)
    i = default_horizon(order) if horizon is None else horizon
    require_int('horizon', i, minimum=order + 1)
    n_samples, m = u2.shape
    l = y2.shape[1]
    cols = n_samples - 2 * i + 1
    rows = 2 * i * (m + l)
    if cols < rows:
        need = rows + 2 * i - 1
        raise ProblemError(
            f"`u`/`y` record of {n_samples} samples is too short for `order` = {order} (horizon {i}): "
            f"MOESP needs at least {need} samples")
    uf, up = _hankel(u2, i, i, cols), _hankel(u2, 0, i, cols)
    yp, yf = _hankel(y2, 0, i, cols), _hankel(y2, i, i, cols)
    stacked = np.vstack([uf, up, yp, yf]) / np.sqrt(cols)
    lower = np.linalg.qr(stacked.T, mode="r").T  # LQ factorisation: stacked = L Q
    r1, r2 = i * m, i * (m + l)
    l32 = lower[r1 + r2:, r1:r1 + r2]
    left, sv, _ = np.linalg.svd(l32, full_matrices=False)
    if sv[order - 1] <= 1e-12 * max(sv[0], 1e-300):
        raise ProblemError(f"the data do not excite `order` = {order} states (singular values {sv[:order + 1]})")
    gamma = left[:, :order] * np.sqrt(sv[:order])
    c = gamma[:l]
    a = np.linalg.lstsq(gamma[:-l], gamma[l:], rcond=None)[0]
    b, d, x0 = _input_matrices(a, c, u2, y2, feedthrough)
    system = control.ss(a, b, c, d, dt)
    return MoespFit(system=system, x0=x0, singular_values=sv, horizon=i)


def _records(u: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    u2 = as_real_array("u", u)
    y2 = as_real_array("y", y)
    u2 = u2[:, None] if u2.ndim == 1 else u2
    y2 = y2[:, None] if y2.ndim == 1 else y2
    if u2.ndim != 2 or y2.ndim != 2:
        raise ProblemError(f"`u` and `y` must be 1-D or 2-D (samples first); got shapes {u2.shape} and {y2.shape}")
    if u2.shape[0] != y2.shape[0]:
        raise ProblemError(f"`u` and `y` must have the same length (got {u2.shape[0]} and {y2.shape[0]} samples)")
    return u2, y2


def _hankel(w: np.ndarray, start: int, blocks: int, cols: int) -> np.ndarray:
    """Block Hankel matrix: block row ``k`` holds ``w[start + k : start + k + cols]`` transposed."""
    return np.vstack([w[start + k:start + k + cols].T for k in range(blocks)])


def _input_matrices(a: np.ndarray, c: np.ndarray, u: np.ndarray, y: np.ndarray,
                    feedthrough: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least squares for ``x0``, ``B`` (and ``D``) given ``A, C``: the output is linear in them."""
    n, (n_samples, m), l = a.shape[0], u.shape, y.shape[1]
    blocks = [np.empty((n_samples, l, n))]  # free response: C A^k
    state = np.eye(n)
    for k in range(n_samples):
        blocks[0][k] = c @ state
        state = a @ state
    for q in range(m):  # forced response to B[:, q]: z+ = A z + I u_q, output C z
        reg = np.empty((n_samples, l, n))
        z = np.zeros((n, n))
        for k in range(n_samples):
            reg[k] = c @ z
            z = a @ z + np.eye(n) * u[k, q]
        blocks.append(reg)
    if feedthrough:
        for q in range(m):
            reg = np.zeros((n_samples, l, l))
            reg[:, np.arange(l), np.arange(l)] = u[:, q:q + 1]
            blocks.append(reg)
    phi = np.concatenate(blocks, axis=2).reshape(n_samples * l, -1)
    theta = np.linalg.lstsq(phi, y.reshape(-1), rcond=None)[0]
    x0 = theta[:n]
    b = theta[n:n + n * m].reshape(m, n).T
    d = theta[n + n * m:].reshape(m, l).T if feedthrough else np.zeros((l, m))
    return b, d, x0
