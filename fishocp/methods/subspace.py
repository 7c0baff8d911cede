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

import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from fishocp.core.errors import FishocpWarning, ProblemError
from fishocp.core.validation import as_real_array, require_bool, require_int, require_positive

if TYPE_CHECKING:
    import control

__all__ = ["moesp", "moesp_fit", "MoespFit", "default_horizon", "horizon_candidates"]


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
    u_mean, y_mean
        Means removed from the records before the fit (zeros unless ``center``): the model
        maps ``u - u_mean`` to ``y - y_mean``.
    fit_mse
        Mean-square error of the model's simulation of the record (from ``x0``), in the output's unit squared.
    """

    system: control.StateSpace
    x0: np.ndarray
    singular_values: np.ndarray
    horizon: int
    u_mean: np.ndarray = field(default_factory=lambda: np.zeros(1))
    y_mean: np.ndarray = field(default_factory=lambda: np.zeros(1))
    fit_mse: float = float("nan")

    @property
    def stable(self) -> bool:
        """Whether every pole of the identified ``A`` lies strictly inside the unit circle."""
        return bool(np.max(np.abs(np.linalg.eigvals(np.asarray(self.system.A))), initial=0.0) < 1.0)


def default_horizon(order: int) -> int:
    """The smallest block-row count tried when none is given: ``2 order + 2``."""
    return 2 * order + 2


def horizon_candidates(order: int, n_samples: int, m: int, l: int) -> list[int]:
    """Block rows tried when none is given: ``k (order + 1)`` for k = 2, 3, 4, 6, those the record is long enough for."""
    out = []
    for k in (2, 3, 4, 6):
        i = k * (order + 1)
        if n_samples - 2 * i + 1 >= 2 * i * (m + l):
            out.append(i)
    return out or [default_horizon(order)]


def moesp(u: ArrayLike, y: ArrayLike, order: int = 3, dt: float = 1.0, *, horizon: int | None = None,
          feedthrough: bool = False, center: bool = False) -> control.StateSpace:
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
        Block rows ``i > n``.  Default: chosen from the data among :func:`horizon_candidates`
        -- the fit with a stable ``A`` that simulates the record best (a slow system needs
        more block rows than ``2 n + 2``).
    feedthrough
        Estimate ``D``; ``False`` fixes ``D = 0`` (a strictly proper model, as Eq. 3.30).
    center
        Remove the means of ``u`` and ``y`` first (for records around an operating point
        that is not zero); the means are in :class:`MoespFit`.

    A fit whose ``A`` has a pole on or outside the unit circle is returned with a
    :class:`~fishocp.core.errors.FishocpWarning` (an integrating plant is legitimate;
    an unstable fit of a stable plant is a sign of too few block rows or poor data).

    Returns
    -------
    control.StateSpace
        The identified model with sample time ``dt``.

    Raises
    ------
    ProblemError
        ``u``/``y`` of different lengths, NaN, a bad ``order``/``horizon``, a record
        too short for the Hankel matrices the order needs, or an input that does not
        excite the system (zero, constant, or of fewer than ``order + 1`` independent
        components): no model identified from it can be trusted.
    """

    return moesp_fit(u, y, order, dt, horizon=horizon, feedthrough=feedthrough, center=center).system


def moesp_fit(u: ArrayLike, y: ArrayLike, order: int = 3, dt: float = 1.0, *, horizon: int | None = None,
              feedthrough: bool = False, center: bool = False, warn: bool = True) -> MoespFit:
    """:func:`moesp`, also returning the initial state, the singular values and the fit's error.

    ``warn=False`` leaves out the warning on an unstable fit (the caller checks :attr:`MoespFit.stable`).
    """
    u2, y2 = _records(u, y)
    dt = require_positive("dt", dt)
    order = require_int('order', order, minimum=1)
    if horizon is not None:
        horizon = require_int('horizon', horizon, minimum=order + 1)
    feedthrough, center = require_bool("feedthrough", feedthrough), require_bool("center", center)
    u_mean = u2.mean(axis=0) if center else np.zeros(u2.shape[1])
    y_mean = y2.mean(axis=0) if center else np.zeros(y2.shape[1])
    u2, y2 = u2 - u_mean, y2 - y_mean
    n_samples, m = u2.shape
    l = y2.shape[1]
    candidates = [horizon] if horizon is not None else horizon_candidates(order, n_samples, m, l)
    if n_samples - 2 * candidates[0] + 1 < 2 * candidates[0] * (m + l):
        _fit(u2, y2, order, dt, candidates[0], feedthrough, u_mean, y_mean)  # raises: the record is too short
    _check_excitation(u2, order, candidates[0])
    fits, last_error = [], None
    for i in candidates:
        try:
            fits.append(_fit(u2, y2, order, dt, i, feedthrough, u_mean, y_mean))
        except ProblemError as exc:
            last_error = exc
    if not fits:
        raise last_error  # type: ignore[misc]
    fit = min(fits, key=lambda f: (not f.stable, f.fit_mse if np.isfinite(f.fit_mse) else np.inf))
    if warn and not fit.stable:
        radius = float(np.max(np.abs(np.linalg.eigvals(np.asarray(fit.system.A)))))
        warnings.warn(FishocpWarning(
            f"moesp: the identified model is not stable (spectral radius {radius:.6g} >= 1; horizon {fit.horizon}); "
            "fine for an integrating plant, otherwise try more data, a larger `horizon` or `center=True`"),
            stacklevel=2)
    return fit


def _check_excitation(u: np.ndarray, order: int, i: int) -> None:
    """Refuse an input that cannot identify ``order`` states: its block Hankel matrix has rank <= ``order``."""
    n_samples, m = u.shape
    cols = n_samples - 2 * i + 1
    if cols < 1:
        return  # too short: _fit says so
    s = np.linalg.svd(_hankel(u, 0, 2 * i, cols) / np.sqrt(cols), compute_uv=False)
    rank = int(np.sum(s > 1e-10 * s[0])) if s.size and s[0] > 0 else 0
    if rank < order + 1:
        what = "zero" if rank == 0 else f"of rank {rank} (constant or too few frequencies)"
        raise ProblemError(f"`u` does not excite the system: its block Hankel matrix ({2 * i} block rows) is {what}, "
                           f"below the `order` + 1 = {order + 1} an order-{order} model needs; no model identified from it "
                           "can be trusted")


def _fit(u2: np.ndarray, y2: np.ndarray, order: int, dt: float, i: int, feedthrough: bool, u_mean: np.ndarray,
         y_mean: np.ndarray) -> MoespFit:
    """MOESP with ``i`` block rows on records whose means were removed (or not)."""
    import control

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
    return MoespFit(system=system, x0=x0, singular_values=sv, horizon=i, u_mean=u_mean, y_mean=y_mean,
                    fit_mse=_simulation_mse(a, b, c, d, x0, u2, y2))


def _simulation_mse(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, x0: np.ndarray, u: np.ndarray,
                    y: np.ndarray) -> float:
    """Mean-square error of the model simulated from ``x0`` over the record (inf when it blows up)."""
    x = np.array(x0, float)
    err = 0.0
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(u.shape[0]):
            e = y[k] - (c @ x + d @ u[k])
            err += float(e @ e)
            x = a @ x + b @ u[k]
            if not np.all(np.isfinite(x)) or abs(err) > 1e300:
                return float("inf")
    return err / (u.shape[0] * y.shape[1])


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
