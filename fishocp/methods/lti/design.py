"""The numerical design steps: integral augmentation, pole placement, LQR, Kalman, reference gain.

All gains here use python-control's convention ``u = -K x`` (closed loop ``A - B K``) and the
observer form of Eq. 4.2 / 4.14, ``x̂(k+1) = A x̂ + B u + L (y - C x̂)`` (error dynamics
``A - L C``); in continuous time the same with ``dx̂/dt`` on the left.  Every step takes
``continuous``: False for a discrete pair (poles in z, ``dlqr``, ``dlqe``), True for a
continuous one (poles in s, ``lqr``, ``lqe``).  Sign conventions of the seed are applied by the
caller (:class:`~fishocp.methods.lti.model.Convention`).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "PoleMethod",
    "Placement",
    "augment_integral",
    "uncontrollable_modes",
    "place_gain",
    "lqr_gain",
    "kalman_gain",
    "reference_gain",
    "normalised_settling_time",
    "continuous_spec_poles",
    "riccati_residual",
    "unstable",
    "repeated_beyond",
    "modes_beyond",
]


class PoleMethod(enum.StrEnum):
    """How poles are assigned."""

    AUTO = "auto"
    """``control.place`` (Kautsky-Nichols / Tits-Yang, robust); Ackermann when it refuses repeated poles."""
    PLACE = "place"
    """``control.place`` only; repeated poles beyond rank(B) are a failure."""
    ACKER = "acker"
    """``control.acker`` (Ackermann's formula; single-input only, ill-conditioned for large n)."""
    VARGA = "varga"
    """``control.place_varga`` (Varga's Schur method, SLICOT ``SB01BD``; needs slycot); repeated poles
    and partial placement (``alpha``) allowed."""

    @classmethod
    def parse(cls, value: object) -> PoleMethod:
        """A PoleMethod from itself or its value; ``"yt"`` (Tits-Yang, what ``control.place`` runs) is ``place``."""
        return cls("place" if value == "yt" else value)


@dataclass(frozen=True)
class Placement:
    """Outcome of a pole assignment.

    Attributes
    ----------
    gain
        ``K`` with ``eig(A - B K)`` at the requested poles.
    method
        The method actually used (``place`` or ``acker``).
    warning
        Conditioning warning when Ackermann was the fallback, else ``""``.
    """

    gain: np.ndarray
    method: PoleMethod
    warning: str = ""


def unstable(poles: np.ndarray, continuous: bool) -> np.ndarray:
    """Mask of the poles on or beyond the stability boundary (``Re s >= 0`` or ``|z| >= 1``)."""
    poles = np.asarray(poles, dtype=complex)
    return poles.real >= 0 if continuous else np.abs(poles) >= 1


def augment_integral(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                     continuous: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The plant with output integrators ``q(k+1) = q(k) + y(k)`` (Eq. 4.5-4.6), or ``dq/dt = y``.

    Returns
    -------
    A_aug, B_aug
        ``A' = [[A, 0], [C, I]]`` (discrete; ``[[A, 0], [C, 0]]`` continuous) and
        ``B' = [[B], [D]]`` (``D = 0`` in the seed).
    """
    n, p = A.shape[0], C.shape[0]
    A_aug = np.block([[A, np.zeros((n, p))], [C, np.zeros((p, p)) if continuous else np.eye(p)]])
    B_aug = np.vstack([B, D])
    return A_aug, B_aug


def uncontrollable_modes(A: np.ndarray, B: np.ndarray, rtol: float = 1e-9) -> list[complex]:
    """Eigenvalues ``λ`` of A with ``rank [A - λI, B] < n`` (Popov-Belevitch-Hautus test).

    For observability pass ``(A.T, C.T)``.  The rank uses a singular-value threshold of
    ``rtol`` times the largest singular value of ``[A, B]``.
    """
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(np.hstack([A, B]), 2)))
    modes = []
    for lam in np.linalg.eigvals(A):
        sv = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)
        if sv[n - 1] <= rtol * scale:
            modes.append(complex(lam))
    return modes


def repeated_beyond(poles: np.ndarray, rank: int, tol: float = 1e-9) -> list[tuple[complex, int]]:
    """Poles requested more often than ``rank`` (= rank B): what ``control.place`` refuses."""
    poles = np.asarray(poles, dtype=complex)
    out: list[tuple[complex, int]] = []
    for p in poles:
        count = int(np.sum(np.abs(poles - p) <= tol * max(1.0, abs(p))))
        if count > rank and not any(abs(q - p) <= tol * max(1.0, abs(p)) for q, _ in out):
            out.append((complex(p), count))
    return out


def modes_beyond(A: np.ndarray, alpha: float, continuous: bool) -> np.ndarray:
    """Eigenvalues of A that partial placement with ``alpha`` moves: ``Re λ >= alpha`` (s) or ``|λ| >= alpha`` (z)."""
    eig = np.linalg.eigvals(A)
    return eig[eig.real >= alpha] if continuous else eig[np.abs(eig) >= alpha]


def place_gain(A: np.ndarray, B: np.ndarray, poles: np.ndarray, method: PoleMethod = PoleMethod.AUTO, *,
               continuous: bool = False, alpha: float | None = None) -> Placement:
    """State-feedback gain K placing ``eig(A - B K)`` at ``poles``.

    Parameters
    ----------
    A, B
        Controllable pair (discrete or continuous).
    poles
        Requested closed-loop poles (z or s), closed under conjugation; with ``alpha`` only
        the modes of A beyond ``alpha`` are moved, to these poles.
    method
        :class:`PoleMethod`; with ``AUTO`` a refusal of ``control.place`` (a pole repeated
        more often than ``rank(B)``) falls back to ``control.acker`` for single-input systems.
        ``alpha`` always uses ``control.place_varga``.
    continuous
        Continuous pair (``place_varga(..., dtime=False)``); the other methods do not depend on it.
    alpha
        Partial placement: keep the modes with ``Re λ < alpha`` (continuous) or ``|λ| < alpha``
        (discrete) and move the others (``control.place_varga``).

    Raises
    ------
    ValueError, RuntimeError
        python-control refuses (and no fallback applies), or slycot fails.
    """
    import control  # lazily: python-control is heavy to import

    poles = np.asarray(poles, dtype=complex)
    if alpha is not None or method is PoleMethod.VARGA:
        K = control.place_varga(A, B, poles, dtime=not continuous, alpha=alpha)
        return Placement(np.atleast_2d(np.real(np.asarray(K))), PoleMethod.VARGA)
    if method is PoleMethod.ACKER:
        return Placement(np.atleast_2d(np.real(np.asarray(control.acker(A, B, poles)))), PoleMethod.ACKER)
    try:
        return Placement(np.asarray(control.place(A, B, poles)), PoleMethod.PLACE)
    except ValueError as exc:
        if method is PoleMethod.PLACE or B.shape[1] != 1:
            raise
        cond = float(np.linalg.cond(control.ctrb(A, B)))
        warning = (f"control.place refused the poles ({exc}); used Ackermann's formula instead, "
                   f"which is numerically ill-conditioned (cond(ctrb) = {cond:.3g}); check residuals()")
        return Placement(np.atleast_2d(np.real(np.asarray(control.acker(A, B, poles)))), PoleMethod.ACKER, warning)


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, N: np.ndarray | None = None, *,
             continuous: bool = False, method: str = "scipy") -> tuple[np.ndarray, np.ndarray]:
    """LQR gain minimising ``Σ x'Qx + u'Ru + 2x'Nu`` (``control.dlqr``) or its integral (``control.lqr``).

    Parameters
    ----------
    method
        Riccati solver of python-control: ``"scipy"`` or ``"slycot"``.

    Returns
    -------
    K, X
        The gain (``u = -K x``) and the stabilising solution of the algebraic Riccati equation.
    """
    import control

    solve = control.lqr if continuous else control.dlqr
    args = (A, B, Q, R) if N is None else (A, B, Q, R, N)
    K, X, _ = solve(*args, method=method)
    return np.asarray(K), np.asarray(X)


def riccati_residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, X: np.ndarray,
                     N: np.ndarray | None = None, continuous: bool = False) -> float:
    """Relative residual of the DARE ``A'XA - X - (A'XB + N)(R + B'XB)^-1 (B'XA + N') + Q = 0``,
    or of the CARE ``A'X + XA - (XB + N) R^-1 (B'X + N') + Q = 0``."""
    N = np.zeros((A.shape[0], B.shape[1])) if N is None else N
    if continuous:
        G = X @ B + N
        res = A.T @ X + X @ A - G @ np.linalg.solve(R, G.T) + Q
    else:
        G = A.T @ X @ B + N
        res = A.T @ X @ A - X - G @ np.linalg.solve(R + B.T @ X @ B, G.T) + Q
    return float(np.linalg.norm(res) / max(1.0, np.linalg.norm(X)))


def kalman_gain(A: np.ndarray, G: np.ndarray, C: np.ndarray, W: np.ndarray, V: np.ndarray, *,
                continuous: bool = False, method: str = "scipy") -> tuple[np.ndarray, np.ndarray]:
    """Steady-state Kalman gain for ``x(k+1) = A x + B u + G w`` (or ``dx/dt = ...``), ``y = C x + v``.

    ``cov(w) = W``, ``cov(v) = V`` (spectral densities in continuous time).  Discrete: the gain
    of the one-step predictor of Eq. 4.2, ``L = A P C' (C P C' + V)^-1`` with P the stabilising
    DARE solution (``control.dlqe``); continuous: ``L = P C' V^-1`` (``control.lqe``).

    Returns
    -------
    L, P
        Observer gain (n, p) and the steady-state (prediction) error covariance (n, n).
    """
    import control

    L, P, _ = (control.lqe if continuous else control.dlqe)(A, G, C, W, V, method=method)
    return np.asarray(L), np.asarray(P)


def reference_gain(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, K: np.ndarray,
                   continuous: bool = False) -> np.ndarray:
    """Reference gain K_d for unit DC gain from r to y under ``u = -K x + K_d r`` (Eq. 4.3).

    Solves ``G_cl K_d = I`` with the closed-loop DC gain ``G_cl = (C - D K)(I - A + B K)^-1 B + D``
    (discrete, z = 1) or ``-(C - D K)(A - B K)^-1 B + D`` (continuous, s = 0); square: as many
    inputs as outputs.

    Raises
    ------
    numpy.linalg.LinAlgError
        The closed loop has a pole or a transmission zero at z = 1 (s = 0).
    """
    n = A.shape[0]
    if continuous:
        dc = -(C - D @ K) @ np.linalg.solve(A - B @ K, B) + D
    else:
        dc = (C - D @ K) @ np.linalg.solve(np.eye(n) - A + B @ K, B) + D
    return np.linalg.solve(dc, np.eye(dc.shape[0]))


def normalised_settling_time(damping: float, tolerance: float = 0.02) -> float:
    """Settling time of ``ω_n² / (s² + 2ζω_n s + ω_n²)`` for ``ω_n = 1`` rad/s, s.

    The exact last time the unit-step error ``|1 - y(t)|`` exceeds ``tolerance`` (not the
    envelope estimate ``4 / ζ``): 5.834 s for ``ζ = 1`` and 2 % tolerance.  Settling time
    scales as ``1 / ω_n``.
    """
    from scipy.optimize import brentq

    z = damping
    if z < 1:
        wd = math.sqrt(1 - z * z)

        def err(t: np.ndarray | float) -> np.ndarray | float:
            return np.exp(-z * t) * (np.cos(wd * t) + z / wd * np.sin(wd * t))

        t_env = math.log(1.0 / (tolerance * wd)) / z  # envelope below tolerance after this
        grid = np.linspace(0.0, t_env, 20000)
        above = np.flatnonzero(np.abs(err(grid)) > tolerance)
        i = int(above[-1])
        if i + 1 >= grid.size:
            return float(t_env)
        lo, hi = grid[i], grid[i + 1]
        sign = 1.0 if err(lo) > 0 else -1.0
        return float(brentq(lambda t: sign * err(t) - tolerance, lo, hi, xtol=1e-12))
    if z == 1:
        def err1(t: float) -> float:
            return (1 + t) * math.exp(-t) - tolerance
    else:
        r = math.sqrt(z * z - 1)
        p1, p2 = -z + r, -z - r

        def err1(t: float) -> float:
            return (p2 * math.exp(p1 * t) - p1 * math.exp(p2 * t)) / (p2 - p1) - tolerance
    hi = 1.0
    while err1(hi) > 0:
        hi *= 2.0
    return float(brentq(err1, 0.0, hi, xtol=1e-12))


def continuous_spec_poles(n: int, settling_time: float, damping: float, fast_factor: float,
                          tolerance: float = 0.02) -> np.ndarray:
    """Continuous-time poles (rad/s) meeting a settling-time and damping specification.

    A dominant second-order pair with damping ``ζ`` and ``ω_n = T_s(ζ, 1) / settling_time``
    (:func:`normalised_settling_time`, exact), plus ``n - 2`` real poles at
    ``-fast_factor · ζ ω_n``.  ``ζ = 1`` gives the critically damped double pole ``-ω_n``
    ("critically damped, no overshoot", Sec. 4.1).  ``n = 1`` gives the first-order pole
    ``ln(tolerance) / settling_time``.
    """
    if n == 1:
        return np.array([math.log(tolerance) / settling_time], dtype=complex)
    wn = normalised_settling_time(damping, tolerance) / settling_time
    if damping < 1:
        wd = wn * math.sqrt(1 - damping * damping)
        pair = [complex(-damping * wn, wd), complex(-damping * wn, -wd)]
    elif damping == 1:
        pair = [complex(-wn), complex(-wn)]
    else:
        r = wn * math.sqrt(damping * damping - 1)
        pair = [complex(-damping * wn + r), complex(-damping * wn - r)]
    extra = [complex(-fast_factor * damping * wn)] * (n - 2)
    return np.array(pair + extra, dtype=complex)
