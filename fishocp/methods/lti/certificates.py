"""Certificates of a gain set: rank tests, closed-loop and observer poles, Lyapunov matrix.

Everything here is computed from the model and the gains alone, never from how the gains were
designed, so the same report serves synthesis and the analysis of given gains (Sec. 4.1-4.2.1).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fishocp.core.serialize import jsonable

from .design import augment_integral, uncontrollable_modes
from .model import DiscreteLTI
from .trigger_bound import TriggerBound, trigger_bound

__all__ = ["RankCertificate", "LyapunovCertificate", "Certificates", "Loop", "loop_matrices",
           "rank_certificate", "lyapunov_certificate", "certify"]


@dataclass(frozen=True, kw_only=True, eq=False)
class RankCertificate:
    """Controllability or observability of a pair.

    Attributes
    ----------
    rank
        Numerical rank of the controllability (observability) matrix.
    size
        Number of states; full rank means ``rank == size``.
    condition
        2-norm condition number of that matrix (large: nearly uncontrollable/unobservable,
        and pole placement by Ackermann's formula loses that many digits).
    deficient_modes
        Eigenvalues failing the PBH rank test (the uncontrollable / unobservable modes).
    """

    rank: int
    size: int
    condition: float
    deficient_modes: tuple[complex, ...] = ()

    @property
    def full(self) -> bool:
        """Whether the pair is controllable (observable)."""
        return self.rank == self.size and not self.deficient_modes

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary (modes as ``[re, im]``)."""
        return jsonable({"rank": self.rank, "size": self.size, "full": self.full,
                         "condition": self.condition, "deficient_modes": list(self.deficient_modes)})


def rank_certificate(A: np.ndarray, B: np.ndarray) -> RankCertificate:
    """Controllability certificate of ``(A, B)``; pass ``(A.T, C.T)`` for observability of ``(A, C)``."""
    import control  # lazily: python-control is heavy to import

    W = np.asarray(control.ctrb(A, B))
    return RankCertificate(rank=int(np.linalg.matrix_rank(W)), size=A.shape[0],
                           condition=float(np.linalg.cond(W)),
                           deficient_modes=tuple(uncontrollable_modes(A, B)))


@dataclass(frozen=True, kw_only=True)
class Loop:
    """The state-feedback loop of Eq. 4.6-4.10 in matrix form.

    Attributes
    ----------
    Lam
        Closed-loop matrix Λ = A' + B'K' (or ``A - B K`` without integral action).
    M
        ``B'K'``: how the held-state error ``e(k)`` enters, ``x'(k+1) = Λ x' + B'K' e`` (Eq. 4.10).
    """

    Lam: np.ndarray
    M: np.ndarray


def loop_matrices(model: DiscreteLTI, K: np.ndarray, H: np.ndarray | None) -> Loop:
    """Λ and B'K' for gains in the ``u = -K x (+ H q)`` convention.

    With integral action ``K' = [-K, H]`` on ``x' = [x, q]`` (Eq. 4.7); without it ``K' = -K``.
    """
    A, B, C, D = model.matrices()
    if H is None:
        return Loop(Lam=A - B @ K, M=-B @ K)
    A_aug, B_aug = augment_integral(A, B, C, D)
    K_prime = np.hstack([-K, H])
    return Loop(Lam=A_aug + B_aug @ K_prime, M=B_aug @ K_prime)


@dataclass(frozen=True, kw_only=True, eq=False)
class LyapunovCertificate:
    """A Lyapunov matrix for Λ (Eq. 4.8) and the event-trigger bound it gives (Eq. 4.13).

    Attributes
    ----------
    P
        Symmetric positive definite P with ``Λ'PΛ - P = -Q``.
    Q
        ``P - Λ'PΛ`` (positive definite).
    method
        ``"dlyap"`` (P solves the Lyapunov equation for the given Q) or ``"sdp"`` (P chosen to
        maximise the bound).
    residual
        ``‖Λ'PΛ - P + Q_given‖ / ‖P‖`` for ``dlyap``; for ``sdp`` 0 (Q is defined from P).
    bound
        The terms of Eq. 4.13 and the bound ε itself.
    """

    P: np.ndarray
    Q: np.ndarray
    method: str
    residual: float
    bound: TriggerBound

    @property
    def sigma_bound(self) -> float:
        """ε of Eq. 4.13: every σ in (0, ε) guarantees a negative Lyapunov difference."""
        return self.bound.sigma

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary."""
        return jsonable({"P": self.P, "Q": self.Q, "method": self.method, "residual": self.residual,
                         **self.bound.to_dict()})


def lyapunov_certificate(loop: Loop, Q: np.ndarray) -> LyapunovCertificate | None:
    """P from ``Λ'PΛ - P + Q = 0`` (``control.dlyap``) and the bound of Eq. 4.13.

    Returns None when Λ is not Schur stable (then no positive definite P exists).
    """
    import control

    if np.max(np.abs(np.linalg.eigvals(loop.Lam))) >= 1.0:
        return None
    P = np.asarray(control.dlyap(loop.Lam.T, Q))
    P = (P + P.T) / 2
    residual = float(np.linalg.norm(loop.Lam.T @ P @ loop.Lam - P + Q) / max(1.0, np.linalg.norm(P)))
    return LyapunovCertificate(P=P, Q=Q, method="dlyap", residual=residual,
                               bound=trigger_bound(loop.Lam, loop.M, P))


@dataclass(frozen=True, kw_only=True, eq=False)
class Certificates:
    """What a gain set provably does on the nominal model.

    Attributes
    ----------
    controllability, observability
        Rank certificates of ``(A, B)`` and ``(A, C)``.
    augmented_controllability
        Of ``(A', B')`` (Eq. 4.6) when there is integral action, else None.
    closed_loop_poles
        Eigenvalues of Λ (state feedback, with integrators if any), in z.
    observer_poles
        Eigenvalues of ``A - L C`` (Eq. 4.2 / 4.14), or None without an observer.
    spectral_radius
        Largest pole modulus of the whole loop: by the separation principle the
        output-feedback loop has the union of closed-loop and observer poles.
    stable
        ``spectral_radius < 1``.
    lyapunov
        Lyapunov certificate of Λ, None when Λ is unstable.
    """

    controllability: RankCertificate
    observability: RankCertificate
    augmented_controllability: RankCertificate | None
    closed_loop_poles: np.ndarray
    observer_poles: np.ndarray | None
    spectral_radius: float
    stable: bool
    lyapunov: LyapunovCertificate | None

    @property
    def stability_margin(self) -> float:
        """``1 - spectral_radius``: distance of the slowest pole from the unit circle (> 0: stable)."""
        return 1.0 - self.spectral_radius


def _sorted_poles(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=complex)
    values = np.where(np.abs(values.imag) < 1e-12 * np.maximum(1.0, np.abs(values)), values.real + 0j, values)
    return values[np.lexsort((values.imag, -np.abs(values)))]


def certify(model: DiscreteLTI, K: np.ndarray, L: np.ndarray | None, H: np.ndarray | None,
            lyapunov_Q: np.ndarray | None, loop_certificate: LyapunovCertificate | None = None) -> Certificates:
    """All certificates of the gains ``u = -K x (+ H q)``, observer L, on ``model``.

    Parameters
    ----------
    lyapunov_Q
        Q of the Lyapunov equation (identity of the loop's size when None).
    loop_certificate
        A Lyapunov certificate computed elsewhere (the SDP search) to use instead of ``dlyap``.
    """
    A, B, C, D = model.matrices()
    loop = loop_matrices(model, K, H)
    cl = _sorted_poles(np.linalg.eigvals(loop.Lam))
    obs = None if L is None else _sorted_poles(np.linalg.eigvals(A - L @ C))
    rho = float(np.max(np.abs(np.concatenate([cl, obs if obs is not None else []]))))
    augmented = None
    if H is not None:
        augmented = rank_certificate(*augment_integral(A, B, C, D))
    Q = np.eye(loop.Lam.shape[0]) if lyapunov_Q is None else lyapunov_Q
    lyap = loop_certificate if loop_certificate is not None else lyapunov_certificate(loop, Q)
    return Certificates(controllability=rank_certificate(A, B), observability=rank_certificate(A.T, C.T),
                        augmented_controllability=augmented, closed_loop_poles=cl, observer_poles=obs,
                        spectral_radius=rho, stable=bool(rho < 1.0), lyapunov=lyap)
