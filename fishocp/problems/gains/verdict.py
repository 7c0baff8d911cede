"""What a gain result certifies, and why it does not: the rule behind ``optimal`` and ``not_certified``.

A gain set (designed or given) is certified when

* its loop is stable: every pole of the state-feedback loop Λ and of the observer ``A - L C``
  strictly inside the unit circle (``|z| < 1``, Eq. 4.8) or, for a continuous model, in the open
  left half-plane (``Re s < 0``, Eq. 4.11), and
* the Lyapunov certificate of Λ holds: a P with ``Λ'PΛ - P = -Q`` (``Λ'P + PΛ = -Q``) exists,
  is symmetric positive definite and solves the equation to :data:`LYAPUNOV_TOL`, and
* a continuous design that is discretised also gives a stable sampled loop whose Lyapunov
  matrix solves its equation to :data:`LYAPUNOV_TOL`.

Anything else keeps its gains with the status ``not_certified`` and a message naming the failed
part; ``allow_unstable`` only lets a design with unstable requested poles be computed.
"""
from __future__ import annotations

import numpy as np

from fishocp.methods.lti.certificates import Certificates
from fishocp.methods.lti.discretise import DiscretisedLoop

__all__ = ["LYAPUNOV_TOL", "unstable_poles", "loop_failures", "sampled_failures"]

LYAPUNOV_TOL = 1e-8
"""Largest relative residual ``‖Λ'PΛ - P + Q‖ / max(1, ‖P‖)`` of a Lyapunov certificate that holds
(the seed's loops solve it to about 1e-15)."""


def _format(values: np.ndarray, continuous: bool) -> str:
    def one(z: complex) -> str:
        text = f"{z.real:.6g}{z.imag:+.3g}j" if abs(z.imag) > 0 else f"{z.real:.6g}"
        return f"{text} (Re s = {z.real:.6g})" if continuous else f"{text} (|z| = {abs(z):.6g})"

    return ", ".join(one(complex(z)) for z in values)


def unstable_poles(cert: Certificates) -> str:
    """The loop's poles on or beyond the stability boundary, with ``|z|`` (``Re s``) of each."""
    every = np.concatenate([cert.closed_loop_poles, cert.observer_poles if cert.observer_poles is not None else []])
    bad = [z for z in every if not np.isfinite(z) or (z.real >= 0 if cert.continuous else abs(z) >= 1)]
    return _format(np.asarray(bad, dtype=complex), cert.continuous)


def loop_failures(cert: Certificates) -> list[str]:
    """Why the certificate of a gain set on its own model fails (empty when it holds).

    Parameters
    ----------
    cert
        The certificates of :func:`~fishocp.methods.lti.certificates.certify`.
    """
    if not cert.stable:
        where = ("in the closed right half-plane (Re s >= 0)" if cert.continuous
                 else "on or outside the unit circle (|z| >= 1)")
        measure = (f"spectral abscissa {cert.spectral_abscissa:.6g} >= 0" if cert.continuous
                   else f"spectral radius {cert.spectral_radius:.6g} >= 1")
        return [f"the closed loop is unstable ({measure}): pole(s) {where}: {unstable_poles(cert)}"]
    lyap = cert.lyapunov
    equation = "Λ'P + PΛ = -Q" if cert.continuous else "Λ'PΛ - P = -Q"
    if lyap is None:
        return [f"no Lyapunov matrix P solves {equation} (Eq. {'4.11' if cert.continuous else '4.8'})"]
    reasons = []
    smallest = float(np.min(np.linalg.eigvalsh((lyap.P + lyap.P.T) / 2))) if np.all(np.isfinite(lyap.P)) else np.nan
    if not smallest > 0.0:
        reasons.append(f"the Lyapunov matrix P is not positive definite (smallest eigenvalue {smallest:.3g})")
    if not lyap.residual <= LYAPUNOV_TOL:
        reasons.append(f"P solves {equation} only to a relative residual {lyap.residual:.3g} > {LYAPUNOV_TOL:g}")
    return reasons


def sampled_failures(loop: DiscretisedLoop) -> list[str]:
    """Why the certificate of a discretised design's sampled loop fails (empty when it holds)."""
    if not loop.stable:
        bad = loop.loop_poles[~(np.abs(loop.loop_poles) < 1.0)]
        return [f"the sampled loop is unstable, spectral radius {loop.spectral_radius:.6g} >= 1: "
                f"pole(s) {_format(bad, False)}"]
    if loop.lyapunov_residual is None or not loop.lyapunov_residual <= LYAPUNOV_TOL:
        return [f"the sampled loop's Lyapunov matrix solves A_cl'PA_cl - P = -I only to a relative residual "
                f"{loop.lyapunov_residual} (> {LYAPUNOV_TOL:g})"]
    return []
