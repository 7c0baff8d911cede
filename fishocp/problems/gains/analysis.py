"""Analysis of given gain sets: :class:`GainSet`, :class:`GainAnalysis` and :func:`analyse_gains`."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.problem import Problem
from fishocp.core.schema import from_mapping
from fishocp.core.serialize import jsonable
from fishocp.methods.lti.model import (
    Convention,
    LTIModel,
    as_lti_model,
    as_matrix,
    matrix_tuple,
    model_to_dict,
    weight_matrix,
)

from .checks import check_name
from .specs import MatrixLike

__all__ = ["GainSet", "GainAnalysis", "analyse_gains"]


@dataclass(frozen=True, kw_only=True)
class GainSet:
    """One set of given gains to analyse.

    Attributes
    ----------
    name
        Identifier (C identifier; used as prefix in exports).
    K
        State-feedback gain (m, n); a flat list is one row.
    L
        Observer gain (n, p) of Eq. 4.2 / 4.14; a flat list is one column.
    H
        Integral gain (m, p) on ``q(k+1) = q(k) + y(k)`` (Eq. 4.5, 4.7); a scalar is 1×1.
    Kd
        Reference gain (m, p) of Eq. 4.3; a scalar is 1×1.
    convention
        Sign convention of K: ``"u=-Kx"`` (Eq. 4.7, 4.18) or ``"u=Kx"`` (Eq. 4.3).
    source
        Where the numbers come from (e.g. ``"Sec. 4.1"``).
    """

    name: str
    K: MatrixLike
    L: MatrixLike | None = None
    H: MatrixLike | None = None
    Kd: MatrixLike | None = None
    convention: Convention = Convention.NEGATIVE
    source: str = ""

    def __post_init__(self) -> None:
        check_name("gain_sets.name", self.name)
        if not self.name:
            raise ProblemError("`gain_sets.name` must be a non-empty C identifier (got '')")
        if self.K is None:
            raise ProblemError(f"`{self.name}.K` is required: the state-feedback gain (m, n) to analyse (got None)")
        object.__setattr__(self, "convention", Convention.parse(self.convention, f"{self.name}.convention"))
        for field, column in (("K", False), ("L", True), ("H", False), ("Kd", False)):
            value = getattr(self, field)
            if value is not None:
                arr = as_matrix(f"{self.name}.{field}", value, row_if_1d=not column)
                object.__setattr__(self, field, matrix_tuple(arr))

    def arrays(self, model: LTIModel) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """``(K, L, H, Kd)`` as arrays, K converted to ``u = -K x``, shapes checked against ``model``.

        Raises
        ------
        ProblemError
            A gain has the wrong shape for the model.
        """
        n, m, p = model.n, model.m, model.p
        shapes = {"K": (m, n), "L": (n, p), "H": (m, p), "Kd": (m, p)}
        out = []
        for field, shape in shapes.items():
            value = getattr(self, field)
            out.append(None if value is None else as_matrix(f"{self.name}.{field}", value, shape))
        out[0] = self.convention.sign * out[0]
        return tuple(out)  # type: ignore[return-value]

    def to_dict(self) -> dict[str, Any]:
        """TOML-safe table (None fields left out)."""
        out = {"name": self.name, "K": self.K, "L": self.L, "H": self.H, "Kd": self.Kd,
               "convention": self.convention.value, "source": self.source}
        return jsonable({k: v for k, v in out.items() if v is not None})


@dataclass(frozen=True, kw_only=True)
class GainAnalysis(Problem):
    """Certificates of given gain sets on one model (the report of :class:`GainSynthesis`).

    Each set is ``optimal`` only when its loop is stable and its Lyapunov certificate holds
    (:mod:`~fishocp.problems.gains.verdict`), else ``not_certified`` naming the unstable poles;
    the analysis is ``optimal`` when every set is.

    Parameters
    ----------
    model
        As for :class:`GainSynthesis` (discrete or continuous).
    gain_sets
        One or more :class:`GainSet` (tables ``[[gain_sets]]`` in files); names unique.
    lyapunov_Q
        Q of Eq. 4.8 / 4.11 for every set (identity of the loop's size if None).
    dt
        Sample time for a python-control model with ``dt = True`` (consumed into the model).

    Raises
    ------
    ProblemError
        No gain set, duplicate names, gains of the wrong shape, non-finite entries.
    """

    kind: ClassVar[str] = "gain_analysis"

    model: LTIModel | str
    gain_sets: tuple[GainSet, ...]
    lyapunov_Q: MatrixLike | None = None
    dt: float | None = None

    def __post_init__(self) -> None:
        model = as_lti_model(self.model, dt=self.dt)
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "dt", None)
        sets = self.gain_sets
        if isinstance(sets, GainSet):
            sets = (sets,)
        sets = tuple(s if isinstance(s, GainSet) else from_mapping(GainSet, s, where="`gain_sets`") for s in sets)
        if not sets:
            raise ProblemError("`gain_sets` must hold at least one gain set (got none)")
        names = [s.name for s in sets]
        dupes = sorted({x for x in names if names.count(x) > 1})
        if dupes:
            raise ProblemError(f"`gain_sets` names must be unique (repeated: {dupes})")
        object.__setattr__(self, "gain_sets", sets)
        for s in sets:
            _, _, H, _ = s.arrays(model)
            if self.lyapunov_Q is not None:
                size = model.n + (model.p if H is not None else 0)
                weight_matrix("lyapunov_Q", self.lyapunov_Q, size, definite=True)

    def lyapunov_weight(self, integral: bool) -> np.ndarray:
        """Q of Eq. 4.8 / 4.11 for a loop with or without integrators."""
        size = self.model.n + (self.model.p if integral else 0)
        return np.eye(size) if self.lyapunov_Q is None else weight_matrix("lyapunov_Q", self.lyapunov_Q, size, definite=True)

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-safe description; ``from_dict`` reads it back."""
        out: dict[str, Any] = {"kind": self.kind, "model": model_to_dict(self.model),
                               "gain_sets": [s.to_dict() for s in self.gain_sets]}
        if self.lyapunov_Q is not None:
            out["lyapunov_Q"] = self.lyapunov_Q
        return jsonable(out)


def analyse_gains(model: Any, K: Any, L: Any = None, H: Any = None, Kd: Any = None,
                  convention: Convention | str = "u=-Kx", *, lyapunov_Q: Any = None, name: str = "gains",
                  solver: Any = None, dt: float | None = None) -> Any:
    """Certificates of given gains: ranks, poles, spectral radius, Lyapunov P and ε (Eq. 4.8, 4.13).

    Parameters
    ----------
    model
        ``control.StateSpace`` / ``TransferFunction`` (continuous or with a sample time), or a
        preset name.
    K, L, H, Kd
        Feedback (m, n), observer (n, p), integral (m, p) and reference (m, p) gains.
    convention
        ``"u=-Kx"`` (``u = -K x + H q + K_d r``, Eq. 4.7) or ``"u=Kx"`` (Eq. 4.3).
    lyapunov_Q
        Q of ``Λ'PΛ - P = -Q``; identity if None.
    name
        Identifier of the gain set.
    solver
        ``None``/``"control"`` (P from Q) or ``"sdp"`` (P maximising ε; needs ``fishocp[sdp]``).
    dt
        Sample time for a model with ``dt = True``.

    Returns
    -------
    GainSolution
        ``optimal`` when the loop is stable and its Lyapunov certificate holds, else
        ``not_certified`` with the reason (:mod:`~fishocp.problems.gains.verdict`); check
        ``.stable``; ``.to_dict()`` for export.

    Examples
    --------
    >>> sol = analyse_gains("steering_seed", [3.7, -3.33, 2.93], H=0.05)  # Sec. 4.2.4
    >>> sol.stable, round(sol.spectral_radius, 4)
    (False, 1.0157)
    """
    gains = GainSet(name=name, K=K, L=L, H=H, Kd=Kd, convention=Convention.parse(convention))
    problem = GainAnalysis(model=model, gain_sets=(gains,), lyapunov_Q=lyapunov_Q, dt=dt)
    return problem.solve(solver).results[0]

