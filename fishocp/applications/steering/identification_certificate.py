"""The certificate of an identified steering model (Sec. 3.4): the data excite it, and it predicts.

MOESP (:mod:`fishocp.methods.subspace`) returns a model of the requested order for any
record that passes its minimal excitation check; whether that model can be trusted is a
property of the data, checked here on the model the bank chose:

* excitation: the block Hankel matrix of the identification input with the ``2 i`` block
  rows MOESP used (``i`` its horizon) has full row rank -- the input is persistently exciting
  of order ``2 i`` -- measured by its smallest singular value relative to the largest
  (:data:`EXCITATION_RCOND`); the seed's uniform bias held one sample gives about 0.6;
* prediction: the model's mean validation MSE is finite and at most
  :data:`PREDICTION_FRACTION` (one half) of the mean square of the validation heading itself
  (the error of the zero model, which predicts no turning): the model explains at least half
  of the heading it is validated on.  The problem states no MSE bound of its own; the half is
  this module's choice (the seed's procedure explains about 88 %: 0.0037 against 0.031 rad^2
  on ``problems/steering_identification.toml``, while a model fitted to a heading the bias
  does not drive predicts about zero and sits at 99.6 % of the zero model's error).

Stability is deliberately not a test: the steering model has an integrator (the heading),
a pole at about 1.  The gap in MOESP's singular values after the chosen order is reported but
not required: on the seed's noisy heading it is small for every order above 1 (about 1.1-1.3
after order 3, 2 after order 2, measured on ``problems/steering_identification.toml``), so
the order stays the problem's choice (Eq. 3.30: 3).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fishocp.core.serialize import jsonable
from fishocp.core.status import Status

__all__ = ["EXCITATION_RCOND", "PREDICTION_FRACTION", "IdentificationCertificate", "certify_identification",
           "input_excitation"]

EXCITATION_RCOND = 1e-6
"""Smallest over largest singular value of the input's block Hankel matrix below which the data do not excite
the model (a rank-deficient input: a constant, a few sinusoids, a hold longer than the sample time)."""

PREDICTION_FRACTION = 0.5
"""Largest validation MSE, as a fraction of the zero model's (the validation heading's mean square), that certifies."""


@dataclass(frozen=True)
class IdentificationCertificate:
    """What decides whether the chosen model is ``optimal`` (see the module docstring).

    Attributes
    ----------
    excitation
        Smallest / largest singular value of the ``2 i``-block-row Hankel matrix of the input.
    hankel_rows
        Its rows, ``2 i``.
    validation_mse
        The chosen model's mean validation MSE, rad^2.
    zero_model_mse
        Mean square of the validation heading (the zero model's MSE), rad^2.
    order_gap
        MOESP singular value ``order`` over ``order + 1`` (reported, not required).
    """

    excitation: float
    hankel_rows: int
    validation_mse: float
    zero_model_mse: float
    order_gap: float

    @property
    def excited(self) -> bool:
        """The input's block Hankel matrix has full row rank (to :data:`EXCITATION_RCOND`)."""
        return bool(self.excitation > EXCITATION_RCOND)

    @property
    def predicts(self) -> bool:
        """The validation MSE is finite and at most :data:`PREDICTION_FRACTION` of the zero model's."""
        return bool(np.isfinite(self.validation_mse) and self.validation_mse <= PREDICTION_FRACTION * self.zero_model_mse)

    def status(self) -> tuple[Status, str]:
        """``optimal`` when both certificates hold, else ``not_certified``; the message names the cause."""
        causes = []
        if not self.excited:
            causes.append(f"the input does not excite the model: its {self.hankel_rows}-row block Hankel matrix has "
                          f"relative smallest singular value {self.excitation:.3g} (needs > {EXCITATION_RCOND:g})")
        if not self.predicts:
            causes.append(f"the model does not predict the validation heading: MSE {self.validation_mse:.3g} rad^2, "
                          f"above {PREDICTION_FRACTION:g} x the zero model's {self.zero_model_mse:.3g} rad^2")
        if causes:
            return Status.NOT_CERTIFIED, "not certified: " + "; ".join(causes)
        return Status.OPTIMAL, (f"certified: input excitation {self.excitation:.3g} ({self.hankel_rows} Hankel rows), "
                                f"validation MSE {self.validation_mse:.3g} <= {PREDICTION_FRACTION:g} x zero model "
                                f"{self.zero_model_mse:.3g} rad^2; "
                                f"singular-value gap after the order {self.order_gap:.3g} (reported)")

    def to_dict(self) -> dict[str, float]:
        """JSON-safe dictionary."""
        return jsonable({**self.__dict__, "excited": self.excited, "predicts": self.predicts})


def input_excitation(u: np.ndarray, rows: int) -> float:
    """Smallest over largest singular value of the ``rows``-block-row Hankel matrix of a scalar input ``u`` (N,)."""
    u = np.asarray(u, float).ravel()
    if u.size < rows or rows < 1:
        return 0.0
    hankel = np.lib.stride_tricks.sliding_window_view(u, rows)      # (N - rows + 1, rows): the transpose
    s = np.linalg.svd(hankel, compute_uv=False)
    return float(s[-1] / s[0]) if s.size and s[0] > 0 else 0.0


def certify_identification(u: np.ndarray, horizon: int, singular_values: np.ndarray, order: int,
                           validation_mse: float, y_validation: np.ndarray) -> IdentificationCertificate:
    """The certificate of a model identified from input ``u`` (N,) with ``horizon`` block rows.

    Parameters
    ----------
    u
        The identification input of the chosen model, rad.
    horizon
        MOESP's block rows ``i`` (:attr:`~fishocp.methods.subspace.MoespFit.horizon`).
    singular_values, order
        MOESP's singular values and the model order (for the reported gap).
    validation_mse
        The model's mean validation MSE, rad^2.
    y_validation
        The validation headings, rad, ``(runs, N)``.
    """
    sv = np.asarray(singular_values, float)
    gap = float(sv[order - 1] / sv[order]) if sv.size > order and sv[order] > 0 else float("inf")
    return IdentificationCertificate(excitation=input_excitation(u, 2 * horizon), hankel_rows=2 * horizon,
                                     validation_mse=float(validation_mse),
                                     zero_model_mse=float(np.mean(np.asarray(y_validation, float) ** 2)),
                                     order_gap=gap)
