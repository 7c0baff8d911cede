"""The nominal closed loop of a gain set as matrices, its H2 norm and its stability margins.

The loop is the plant ``(A, B, C, D)``, the observer of Eq. 4.2 / 4.14 (when there is an L),
the output integrators of Eq. 4.5 in error form (when there is an H) and the control law
``u = -K x̃ + H q + G_u r`` with ``x̃ = x̂`` when there is an observer, else ``x``.  States
``[x, x̂, q]``; in discrete time ``x̂(k+1) = A x̂ + B u + L (y - C x̂ - D u)`` and
``q(k+1) = q(k) + y(k) - r(k)``, in continuous time the same right-hand sides are the
derivatives (``dq/dt = y - r``).  Everything here is plain linear algebra on the gains, so it
serves as the independent check of the python-control systems of
:mod:`~fishocp.methods.lti.iosys`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fishocp.core.serialize import jsonable

from .model import LTIModel

__all__ = ["LoopMatrices", "closed_loop_matrices", "h2_norm", "LoopMargins", "loop_margins"]


@dataclass(frozen=True, kw_only=True, eq=False)
class LoopMatrices:
    """The closed loop ``s' = A s + B r``, ``[y; u] = C s + D r`` and the plant-input channel.

    Attributes
    ----------
    A, B, C, D
        Closed-loop matrices; inputs the references ``r`` (p) when there is K_d or H, else an
        additive input ``v`` on u (m); outputs ``y`` (p) then ``u`` (m).
    Bd, Dd
        How a disturbance ``d`` added to the plant input (``u + d`` reaches the plant, the
        controller keeps its own ``u``) enters the states and the outputs.
    uses_reference
        Whether the inputs are references (True) or the additive input v (False).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Bd: np.ndarray
    Dd: np.ndarray
    uses_reference: bool

    def open_loop(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A_o, B_o, C_o)`` of the loop broken at the plant input: from the plant input to the control.

        The controller output ``u = C_u s`` no longer reaches the plant; ``L = -C_o (zI - A_o)^-1 B_o``
        is the return ratio in the negative-feedback convention.
        """
        Cu = self.C[-m:]
        return self.A - self.Bd @ Cu, self.Bd, Cu


def closed_loop_matrices(model: LTIModel, K: np.ndarray, L: np.ndarray | None, H: np.ndarray | None,
                         Kd: np.ndarray | None) -> LoopMatrices:
    """The nominal closed loop of ``u = -K x̃ + H q + K_d r`` (gains in the ``u = -K x`` convention)."""
    A, B, C, D = model.matrices()
    n, m, p = model.n, model.m, model.p
    has_obs, has_int = L is not None, H is not None
    size = n + (n if has_obs else 0) + (p if has_int else 0)
    uses_r = has_int or Kd is not None
    nr = p if uses_r else m
    Fu = np.zeros((m, size))            # u = Fu s + Gu r
    Fu[:, (n if has_obs else 0):(2 * n if has_obs else n)] = -K
    if has_int:
        Fu[:, size - p:] = H
    Gu = (Kd if Kd is not None else np.zeros((m, p))) if uses_r else np.eye(m)
    Cx = np.zeros((p, size))
    Cx[:, :n] = C
    Cy, Dy = Cx + D @ Fu, D @ Gu         # y = Cy s + Dy r
    Acl = np.zeros((size, size))
    Bcl = np.zeros((size, nr))
    Bd = np.zeros((size, m))
    Acl[:n, :n] = A
    Acl[:n] += B @ Fu
    Bcl[:n] = B @ Gu
    Bd[:n] = B
    if has_obs:
        obs = slice(n, 2 * n)
        Acl[obs, obs] = A - L @ C
        Acl[obs] += B @ Fu - L @ D @ Fu + L @ Cy
        Bcl[obs] = B @ Gu + L @ (Dy - D @ Gu)
        Bd[obs] = L @ D
    if has_int:
        q = slice(size - p, size)
        Acl[q, q] = np.zeros((p, p)) if model.continuous else np.eye(p)
        Acl[q] += Cy
        Bcl[q] = Dy - np.eye(p)
        Bd[q] = D
    return LoopMatrices(A=Acl, B=Bcl, C=np.vstack([Cy, Fu]), D=np.vstack([Dy, Gu]), Bd=Bd,
                        Dd=np.vstack([D, np.zeros((m, m))]), uses_reference=uses_r)


def h2_norm(loop: LoopMatrices, continuous: bool) -> float:
    """H2 norm from a plant-input disturbance ``d`` to ``[y; u]`` (inf when not finite).

    ``‖G‖₂² = trace(C W C')`` with the controllability Gramian ``A W + W A' + Bd Bd' = 0``
    (continuous; infinite with a feedthrough ``Dd ≠ 0``), or ``trace(C W C' + Dd Dd')`` with
    ``A W A' - W + Bd Bd' = 0`` (discrete); infinite for an unstable loop.
    """
    import control

    eig = np.linalg.eigvals(loop.A)
    if (continuous and np.max(eig.real) >= 0) or (not continuous and np.max(np.abs(eig)) >= 1):
        return math.inf
    if continuous and np.any(loop.Dd != 0):
        return math.inf
    BB = loop.Bd @ loop.Bd.T
    W = np.asarray(control.lyap(loop.A, BB, method="scipy") if continuous else control.dlyap(loop.A, BB, method="scipy"))
    value = np.trace(loop.C @ W @ loop.C.T) + (0.0 if continuous else np.trace(loop.Dd @ loop.Dd.T))
    return float(math.sqrt(max(value, 0.0)))


@dataclass(frozen=True, kw_only=True)
class LoopMargins:
    """Classical margins of the single-input loop broken at the plant input (``control.stability_margins``).

    Attributes
    ----------
    gain_margin
        Factor by which the loop gain may grow (or, if < 1, shrink) before instability; inf when
        the phase never crosses -180°.
    phase_margin
        Degrees of extra lag at the gain crossover; inf when |L| never crosses 1.
    stability_margin
        Smallest distance of the Nyquist curve from -1 (the inverse peak sensitivity).
    phase_crossover, gain_crossover
        Frequencies of the two margins, rad/s (nan when absent).
    """

    gain_margin: float
    phase_margin: float
    stability_margin: float
    phase_crossover: float
    gain_crossover: float

    @property
    def gain_margin_db(self) -> float:
        """The gain margin in dB."""
        return 20.0 * math.log10(self.gain_margin) if self.gain_margin > 0 else -math.inf

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary (gain margin also in dB)."""
        return jsonable({"gain_margin": self.gain_margin, "gain_margin_db": self.gain_margin_db,
                         "phase_margin_deg": self.phase_margin, "stability_margin": self.stability_margin,
                         "phase_crossover": self.phase_crossover, "gain_crossover": self.gain_crossover})


def loop_margins(loop: LoopMatrices, m: int, dt: float) -> LoopMargins | None:
    """Margins of the return ratio at the plant input; None for several inputs, no feedback, or a return
    ratio too large to evaluate in floating point."""
    import warnings

    import control

    if m != 1:
        return None
    A_o, B_o, C_o = loop.open_loop(m)
    if not np.any(C_o):
        return None
    ret = control.ss(A_o, B_o, -C_o, np.zeros((m, m)), dt)
    with warnings.catch_warnings():  # python-control warns when a margin does not exist
        warnings.simplefilter("ignore")
        try:
            gm, pm, sm, wpc, wgc, _ = control.stability_margins(ret)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, OverflowError):
            return None  # the return ratio overflows (gains ~1e150 and beyond): no margin is computable
    return LoopMargins(gain_margin=float(gm), phase_margin=float(pm), stability_margin=float(sm),
                       phase_crossover=float(wpc), gain_crossover=float(wgc))
