"""State coordinates of the generated observers and predictors: the original ones or an orthogonal Schur basis.

A float32 library that runs the observer (Eq. 4.2 / 4.14) or the predictors (Eq. 4.15-4.16)
of the steering model Eq. 4.1 in the model's own coordinates loses about 5e-5 of the state's
size over a run.  The cause is the realization, not the arithmetic: Eq. 4.1 is in a
companion-like form (one dense row, shifts below), where the eigenvalues of ``A``
(1.012, 0.910 +- 0.009i) are roots of a polynomial whose coefficients are the first row;
rounding those coefficients to float32 alone moves the observer state by 5.3e-5 of its
size (float64 arithmetic, float32 constants), while the same run in the real Schur basis
of ``A`` moves it by 7e-7.

The Schur basis ``A = Z S Z^T`` (``Z`` orthogonal, ``S`` quasi-upper-triangular) carries
the eigenvalues on the diagonal of ``S``, where rounding perturbs them by float32's
relative epsilon only.  Measured for Eq. 4.1 with the gains Eq. 4.20: rounding the matrices
to float32 moves the eigenvalues of ``A`` by 2.1e-5 in the original coordinates and by
4e-8 in the Schur basis, and the observer's steady-state gain ``(I - A + L C)^-1 L`` by
5.9e-5 and 1.8e-7 of its size.  ``cond(I - A + L C)`` is 5.7e4 in both (an orthogonal
change of coordinates leaves it unchanged): it is the realization's sensitivity to its
coefficients, not that condition number, that the transform removes.  The generated code keeps ``x~ = T x`` with ``T = Z^T``, and every
matrix is transformed in float64 before it is rounded:

* ``A~ = T A T^T``, ``B~ = T B``, ``C~ = C T^T``, ``L~ = T L``, ``K~ = K T^T``;
* norms are unchanged (``||T v|| = ||v||``), so the trigger rule Eq. 4.19 reads the same;
* every value crossing the API (reset states, packets, ``get_state``) is in the original
  coordinates; only the state structs hold ``x~``.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from .cwriter import Precision, c_array, parse_choice

__all__ = ["StateTransform", "Coordinates", "state_transform", "transform_lines", "convert_function"]


class StateTransform(enum.StrEnum):
    """Which state coordinates a generated library computes in."""

    AUTO = "auto"
    """``schur`` for float32, ``original`` for float64 (where the realization costs nothing)."""
    ORIGINAL = "original"
    """The model's own coordinates (``T = I``)."""
    SCHUR = "schur"
    """The real Schur basis of ``A`` (orthogonal ``T``)."""

    @classmethod
    def parse(cls, value: object) -> StateTransform:
        """A StateTransform from itself or its name.

        Raises
        ------
        ProblemError
            Any other value.
        """
        return parse_choice(cls, value, "transform")


@dataclass(frozen=True)
class Coordinates:
    """An orthogonal change of state coordinates ``x~ = T x`` (``T^-1 = T^T``).

    Attributes
    ----------
    kind
        :class:`StateTransform` actually used (never ``AUTO``).
    T
        n x n orthogonal matrix.
    """

    kind: StateTransform
    T: np.ndarray

    @property
    def identity(self) -> bool:
        """True for the original coordinates."""
        return self.kind is StateTransform.ORIGINAL

    @property
    def T_inv(self) -> np.ndarray:
        """``T^-1 = T^T``."""
        return self.T.T

    def state(self, M: np.ndarray) -> np.ndarray:
        """A matrix acting into the state (``A``'s left factor, ``B``, ``L``, vectors): ``T M``."""
        return self.T @ M

    def similar(self, A: np.ndarray) -> np.ndarray:
        """``T A T^T``."""
        return self.T @ A @ self.T.T

    def read(self, M: np.ndarray) -> np.ndarray:
        """A matrix reading the state (``C``, ``K``): ``M T^T``."""
        return M @ self.T.T


def state_transform(A: np.ndarray, precision: Precision, transform: StateTransform | str = StateTransform.AUTO
                    ) -> Coordinates:
    """The coordinates a library of ``precision`` computes ``A``'s state in.

    The Schur vectors are computed in float64 (``scipy.linalg.schur``, real form) and each
    column's sign is fixed so that its entry of largest magnitude is positive, which makes
    ``T`` a function of ``A`` alone on a given LAPACK.
    """
    kind = StateTransform.parse(transform)
    n = A.shape[0]
    if kind is StateTransform.AUTO:
        kind = StateTransform.SCHUR if precision is Precision.FLOAT32 else StateTransform.ORIGINAL
    if kind is StateTransform.ORIGINAL or n == 1:
        return Coordinates(StateTransform.ORIGINAL, np.eye(n))
    from scipy.linalg import schur

    _, Z = schur(np.asarray(A, float), output="real")
    for j in range(n):
        i = int(np.argmax(np.abs(Z[:, j])))
        if Z[i, j] < 0:
            Z[:, j] = -Z[:, j]
    return Coordinates(StateTransform.SCHUR, Z.T.copy())


def transform_lines(prefix: str, real: str, coords: Coordinates, precision: Precision
                    ) -> tuple[list[str], list[str]]:
    """Header text and array definitions of the coordinates: ``P_HAS_TRANSFORM``, ``P_T``, ``P_T_INV``.

    The arrays have external linkage (defined once, in the source that gets the second
    list) and are declared in the header so that a user can convert a state by hand.
    """
    n = coords.T.shape[0]
    P = prefix.upper()
    head = [f"/* State coordinates: {coords.kind.value}.  The state structs hold x~ = T x (T orthogonal,",
            "   T^-1 = T^T"
            + (", here the identity" if coords.identity else ", the real Schur basis of A, Z^T in A = Z S Z^T")
            + "); every state passed to or returned by",
            "   a function, and every packet, is in the model's original coordinates x. */",
            f"#define {P}_HAS_TRANSFORM {int(not coords.identity)}",
            f"extern const {real} {prefix}_T[{n * n}];      /* x~ = T x, row-major */",
            f"extern const {real} {prefix}_T_INV[{n * n}];  /* x = T_INV x~ = T^T x~ */"]
    src = ["/* state coordinates x~ = T x and back (T orthogonal) */",
           c_array(real, f"{prefix}_T", coords.T, precision, static=False),
           c_array(real, f"{prefix}_T_INV", coords.T_inv, precision, static=False)]
    return head, src


def convert_function(prefix: str, real: str, coords: Coordinates, name: str, to_internal: bool) -> list[str]:
    """A static C function ``name(const real in[n], real out[n])`` (``in`` and ``out`` must not alias).

    ``to_internal``: ``out = T in`` (original -> x~), else ``out = T^T in``.
    """
    n = coords.T.shape[0]
    matrix = f"{prefix}_T" if to_internal else f"{prefix}_T_INV"
    return [f"static void {name}(const {real} in[{n}], {real} out[{n}])", "{",
            *_apply_lines(real, n, matrix, "in", "out", coords.identity), "}"]


def _apply_lines(real: str, n: int, matrix: str, src: str, dst: str, identity: bool) -> list[str]:
    if identity:
        return ["    int i;", f"    for (i = 0; i < {n}; ++i) {{ {dst}[i] = {src}[i]; }}"]
    return ["    int i, j;", f"    {real} acc;", f"    for (i = 0; i < {n}; ++i) {{", "        acc = 0;",
            f"        for (j = 0; j < {n}; ++j) {{ acc += {matrix}[i * {n} + j] * {src}[j]; }}",
            f"        {dst}[i] = acc;", "    }"]
