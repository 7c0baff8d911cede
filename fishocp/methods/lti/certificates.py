"""Certificates of a gain set: rank tests, closed-loop and observer poles, Lyapunov matrix, H2, margins.

Everything here is computed from the model and the gains alone, never from how the gains were
designed, so the same report serves synthesis and the analysis of given gains (Sec. 4.1-4.2.1).
Discrete loops are certified by the spectral radius (Schur stability), ``dlyap`` (Eq. 4.8) and
the event-trigger bound of Eq. 4.13; continuous loops by the spectral abscissa (Hurwitz
stability) and ``lyap`` (``Λ'P + PΛ = -Q``); both by the H2 norm and, for one input, the gain
and phase margins of the loop broken at the plant input.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fishocp.core.serialize import jsonable

from .design import augment_integral, uncontrollable_modes
from .loop import LoopMargins, closed_loop_matrices, h2_norm, loop_margins
from .model import LTIModel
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


def loop_matrices(model: LTIModel, K: np.ndarray, H: np.ndarray | None) -> Loop:
    """Λ and B'K' for gains in the ``u = -K x (+ H q)`` convention.

    With integral action ``K' = [-K, H]`` on ``x' = [x, q]`` (Eq. 4.7); without it ``K' = -K``.
    """
    A, B, C, D = model.matrices()
    if H is None:
        return Loop(Lam=A - B @ K, M=-B @ K)
    A_aug, B_aug = augment_integral(A, B, C, D, model.continuous)
    K_prime = np.hstack([-K, H])
    return Loop(Lam=A_aug + B_aug @ K_prime, M=B_aug @ K_prime)


@dataclass(frozen=True, kw_only=True, eq=False)
class LyapunovCertificate:
    """A Lyapunov matrix for Λ (Eq. 4.8) and the event-trigger bound it gives (Eq. 4.13).

    Attributes
    ----------
    P
        Symmetric positive definite P with ``Λ'PΛ - P = -Q`` (discrete) or ``Λ'P + PΛ = -Q``
        (continuous).
    Q
        ``P - Λ'PΛ`` or ``-(Λ'P + PΛ)`` (positive definite).
    method
        ``"dlyap"`` / ``"lyap"`` (P solves the Lyapunov equation for the given Q) or ``"sdp"``
        (P chosen to maximise the bound).
    residual
        ``‖Λ'PΛ - P + Q_given‖ / ‖P‖`` (``‖Λ'P + PΛ + Q_given‖ / ‖P‖``); for ``sdp`` 0 (Q is
        defined from P).
    bound
        The terms of Eq. 4.13 and the bound ε itself (discrete loops only; None in continuous time).
    """

    P: np.ndarray
    Q: np.ndarray
    method: str
    residual: float
    bound: TriggerBound | None

    @property
    def sigma_bound(self) -> float | None:
        """ε of Eq. 4.13: every σ in (0, ε) guarantees a negative Lyapunov difference (None: continuous)."""
        return None if self.bound is None else self.bound.sigma

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary."""
        bound = {"sigma_bound": None} if self.bound is None else self.bound.to_dict()
        return jsonable({"P": self.P, "Q": self.Q, "method": self.method, "residual": self.residual, **bound})


def lyapunov_certificate(loop: Loop, Q: np.ndarray, continuous: bool = False) -> LyapunovCertificate | None:
    """P from ``Λ'PΛ - P + Q = 0`` (``control.dlyap``) and the bound of Eq. 4.13, or from
    ``Λ'P + PΛ + Q = 0`` (``control.lyap``) in continuous time.

    Returns None when Λ is not Schur (Hurwitz) stable: then no positive definite P exists.
    """
    import control

    eig = np.linalg.eigvals(loop.Lam)
    if (np.max(eig.real) >= 0.0) if continuous else (np.max(np.abs(eig)) >= 1.0):
        return None
    if continuous:
        P = np.asarray(control.lyap(loop.Lam.T, Q, method="scipy"))
        P = (P + P.T) / 2
        residual = float(np.linalg.norm(loop.Lam.T @ P + P @ loop.Lam + Q) / max(1.0, np.linalg.norm(P)))
        return LyapunovCertificate(P=P, Q=Q, method="lyap", residual=residual, bound=None)
    P = np.asarray(control.dlyap(loop.Lam.T, Q, method="scipy"))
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
        Eigenvalues of Λ (state feedback, with integrators if any), in z (s when continuous).
    observer_poles
        Eigenvalues of ``A - L C`` (Eq. 4.2 / 4.14), or None without an observer.
    spectral_radius
        Largest pole modulus of the whole loop: by the separation principle the
        output-feedback loop has the union of closed-loop and observer poles (None when continuous).
    stable
        ``spectral_radius < 1`` (discrete) or ``spectral_abscissa < 0`` (continuous).
    lyapunov
        Lyapunov certificate of Λ, None when Λ is unstable.
    continuous
        Whether the loop is continuous-time.
    spectral_abscissa
        Largest real part of the loop's poles, 1/s (continuous only).
    h2_norm
        H2 norm from a plant-input disturbance to ``[y; u]`` (:func:`~fishocp.methods.lti.loop.h2_norm`).
    margins
        Gain / phase margins at the plant input (single input only), or None.
    """

    controllability: RankCertificate
    observability: RankCertificate
    augmented_controllability: RankCertificate | None
    closed_loop_poles: np.ndarray
    observer_poles: np.ndarray | None
    spectral_radius: float | None
    stable: bool
    lyapunov: LyapunovCertificate | None
    continuous: bool = False
    spectral_abscissa: float | None = None
    h2_norm: float | None = None
    margins: LoopMargins | None = None

    @property
    def stability_margin(self) -> float:
        """Distance of the slowest pole from the stability boundary (> 0: stable).

        ``1 - spectral_radius`` in discrete time; ``-spectral_abscissa`` (the decay rate, 1/s) in
        continuous time.
        """
        return -self.spectral_abscissa if self.continuous else 1.0 - self.spectral_radius


def _sorted_poles(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=complex)
    values = np.where(np.abs(values.imag) < 1e-12 * np.maximum(1.0, np.abs(values)), values.real + 0j, values)
    return values[np.lexsort((values.imag, -np.abs(values)))]


def certify(model: LTIModel, K: np.ndarray, L: np.ndarray | None, H: np.ndarray | None,
            lyapunov_Q: np.ndarray | None, loop_certificate: LyapunovCertificate | None = None) -> Certificates:
    """All certificates of the gains ``u = -K x (+ H q)``, observer L, on ``model`` (either time base).

    Parameters
    ----------
    lyapunov_Q
        Q of the Lyapunov equation (identity of the loop's size when None).
    loop_certificate
        A Lyapunov certificate computed elsewhere (the SDP search) to use instead of ``dlyap``.
    """
    A, B, C, D = model.matrices()
    continuous = model.continuous
    loop = loop_matrices(model, K, H)
    cl = _sorted_poles(np.linalg.eigvals(loop.Lam))
    obs = None if L is None else _sorted_poles(np.linalg.eigvals(A - L @ C))
    every = np.concatenate([cl, obs if obs is not None else []])
    rho = None if continuous else float(np.max(np.abs(every)))
    abscissa = float(np.max(every.real)) if continuous else None
    stable = bool(abscissa < 0.0) if continuous else bool(rho < 1.0)
    augmented = None
    if H is not None:
        augmented = rank_certificate(*augment_integral(A, B, C, D, continuous))
    Q = np.eye(loop.Lam.shape[0]) if lyapunov_Q is None else lyapunov_Q
    lyap = loop_certificate if loop_certificate is not None else lyapunov_certificate(loop, Q, continuous)
    full = closed_loop_matrices(model, K, L, H, None)
    return Certificates(controllability=rank_certificate(A, B), observability=rank_certificate(A.T, C.T),
                        augmented_controllability=augmented, closed_loop_poles=cl, observer_poles=obs,
                        spectral_radius=rho, stable=stable, lyapunov=lyap, continuous=continuous,
                        spectral_abscissa=abscissa, h2_norm=h2_norm(full, continuous),
                        margins=loop_margins(full, model.m, model.dt))
