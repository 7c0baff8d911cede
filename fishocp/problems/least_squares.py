"""Constrained linear least squares: the generic piece behind fits, calibrations and inversions.

.. math::

    \\min_x \\; \\tfrac12 \\lVert W (A x - b) \\rVert_2^2 + \\tfrac12 \\rho \\lVert R x \\rVert_2^2
    \\quad \\text{s.t.} \\quad \\ell \\le x \\le u, \\qquad c_\\ell \\le C x \\le c_u

The motion tomography of Sec. 6.1 (the bounded, regularised least squares inside the fixed point
on ``L(f)``, Eq. 6.11-6.12) is one of these per outer iteration; the calibrations of Sec. 2.5 are
unconstrained ones.  Backends: ``osqp`` (everything) and ``lsq_linear`` (bounds only), in
:mod:`fishocp.methods.least_squares`; the status is ``optimal`` only when fishocp's own check of
the KKT conditions holds (:class:`~fishocp.results.least_squares.KKTResiduals`).
"""
from __future__ import annotations

import math
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp

from fishocp.core.errors import ConfigError, ProblemError
from fishocp.core.problem import FILE_META_KEYS, Problem
from fishocp.core.schema import from_mapping
from fishocp.core.serialize import jsonable
from fishocp.core.validation import as_real_array, require_names, require_nonnegative
from fishocp.methods import least_squares as _backends  # noqa: F401  (registers osqp and lsq_linear)
from fishocp.results.least_squares import LeastSquaresSolution

__all__ = ["LeastSquares", "LeastSquaresSolution", "ARRAY_FIELDS"]

ARRAY_FIELDS = ("A", "b", "weights", "R", "lower", "upper", "C", "constraint_lower", "constraint_upper")
"""Fields a problem file may take from its ``data = "FILE.npz"`` archive."""

_MATRICES = ("A", "R", "C")


@dataclass(frozen=True, eq=False)
class LeastSquares(Problem):
    """Bounded, constrained, weighted and regularised linear least squares.

    Minimise ``1/2 ||W (A x - b)||^2 + 1/2 rho ||R x||^2`` over ``x`` (n unknowns) subject to
    ``lower <= x <= upper`` and ``constraint_lower <= C x <= constraint_upper``, with
    ``W = diag(weights)``.  A row of ``C`` whose two bounds are equal is an equality.  The
    problem is convex; it has a unique minimiser when ``[W A; sqrt(rho) R]`` has full column rank.

    Parameters
    ----------
    A
        Model matrix, (m, n), dense (nested lists, an array) or ``scipy.sparse``; its entry
        ``A_ij`` has the units of ``b_i`` per unit of ``x_j``.  In a file also a sparse table
        ``{ shape = [m, n], row = [...], col = [...], data = [...] }``.
    b
        Data, (m,), in the units of the measurements.
    weights
        Row weights ``w_i >= 0`` (m,), in 1 / units of ``b_i``; default 1.  With ``w_i = 1 / sigma_i``
        for measurement noise ``sigma_i`` the objective is half the chi-square.
    R
        Regularisation operator, (k, n) (e.g. a difference matrix); default the identity when
        ``rho > 0`` (Tikhonov / ridge).
    rho
        Regularisation weight ``rho >= 0``, in units of ``b^2 / (R x)^2``; 0 (default) for none.
    lower, upper
        Bounds on ``x`` (a number for every unknown, or (n,)), in the units of ``x``; ``-inf`` /
        ``inf`` (default) where open.
    C
        General constraint matrix, (p, n), dense or sparse; default none.
    constraint_lower, constraint_upper
        Bounds on ``C x`` (a number or (p,)); ``-inf`` / ``inf`` where open (default).
    names
        Names of the unknowns (n), for tables and figures (optional).

    Raises
    ------
    ProblemError
        NaN or inf in ``A``, ``b``, ``weights``, ``R`` or ``C``; NaN in a bound; shapes that do not
        match; ``lower > upper``; a negative weight; ``rho`` negative or not finite; constraint
        bounds without ``C``.  The message names the field, the value and the rule.

    Examples
    --------
    >>> import fishocp
    >>> problem = fishocp.LeastSquares(A=[[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], b=[1.0, 2.0, 4.0],
    ...                                upper=[1.5, 1.5])
    >>> sol = problem.solve("lsq_linear")
    >>> sol.status.value, sol.x.round(6).tolist(), sol.active_bounds.tolist()
    ('optimal', [1.5, 1.5], [1, 1])
    """

    kind: ClassVar[str] = "least_squares"

    A: Any
    b: Any
    weights: Any = None
    R: Any = None
    rho: float = 0.0
    lower: Any = None
    upper: Any = None
    C: Any = None
    constraint_lower: Any = None
    constraint_upper: Any = None
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        A = _matrix("A", self.A)
        m, n = A.shape
        b = _vector("b", self.b, m, rows_of="A")
        weights = _vector("weights", self.weights, m, default=1.0, rows_of="A")
        if np.any(weights < 0):
            i = int(np.flatnonzero(weights < 0)[0])
            raise ProblemError(f"`weights`[{i}] = {float(weights[i])!r} must be >= 0")
        rho = require_nonnegative("rho", self.rho)
        R = None if self.R is None else _matrix("R", self.R, columns=n)
        lower = _vector("lower", self.lower, n, default=-math.inf, finite=False, rows_of="columns of A")
        upper = _vector("upper", self.upper, n, default=math.inf, finite=False, rows_of="columns of A")
        _check_bounds("lower", lower, "upper", upper)
        if self.C is None:
            for name in ("constraint_lower", "constraint_upper"):
                if getattr(self, name) is not None:
                    raise ProblemError(f"`{name}` is given but `C` is not: bounds on C x need the matrix `C`")
            C, cl, cu = None, np.zeros(0), np.zeros(0)
        else:
            C = _matrix("C", self.C, columns=n)
            p = C.shape[0]
            if self.constraint_lower is None and self.constraint_upper is None:
                raise ProblemError("`C` is given without `constraint_lower` or `constraint_upper`: it constrains nothing")
            cl = _vector("constraint_lower", self.constraint_lower, p, default=-math.inf, finite=False, rows_of="C")
            cu = _vector("constraint_upper", self.constraint_upper, p, default=math.inf, finite=False, rows_of="C")
            _check_bounds("constraint_lower", cl, "constraint_upper", cu)
        names = require_names("names", list(self.names) if isinstance(self.names, tuple) else self.names,
                              n) if self.names else ()
        for name, value in (("A", A), ("b", b), ("weights", weights), ("R", R), ("lower", lower), ("upper", upper),
                            ("C", C), ("constraint_lower", cl), ("constraint_upper", cu), ("rho", rho),
                            ("names", names)):
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
            object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ sizes and derived matrices
    @property
    def m(self) -> int:
        """Rows of ``A`` (data)."""
        return int(self.A.shape[0])

    @property
    def n(self) -> int:
        """Unknowns (columns of ``A``)."""
        return int(self.A.shape[1])

    @cached_property
    def regularizer(self) -> Any:
        """``R``, or the identity (sparse) when ``R`` is not given."""
        return sp.identity(self.n, format="csr") if self.R is None else self.R

    def stacked(self) -> tuple[Any, np.ndarray]:
        """``[W A; sqrt(rho) R]`` and ``[W b; 0]``: the same objective as one plain least squares."""
        w = self.weights
        wa = sp.diags(w) @ self.A if sp.issparse(self.A) else w[:, None] * self.A
        if self.rho == 0:
            return wa, w * self.b
        reg = math.sqrt(self.rho) * self.regularizer
        rhs = np.concatenate([w * self.b, np.zeros(reg.shape[0])])
        if sp.issparse(wa) or sp.issparse(reg):
            return sp.vstack([sp.csr_matrix(wa), sp.csr_matrix(reg)], format="csr"), rhs
        return np.vstack([wa, reg]), rhs

    def report(self, solution: Any) -> dict[str, Any]:
        """The bounds on ``x`` for the CLI table (``x`` and the rest are in the solution's report)."""
        return jsonable({"lower": self.lower, "upper": self.upper})

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-safe description (sparse matrices as ``{shape, row, col, data}`` tables)."""
        out: dict[str, Any] = {"kind": self.kind}
        for name in ("A", "b", "weights", "R", "rho", "lower", "upper", "C", "constraint_lower", "constraint_upper",
                     "names"):
            value = getattr(self, name)
            if name in ("constraint_lower", "constraint_upper") and self.C is None:
                continue
            if sp.issparse(value):
                coo = value.tocoo()
                value = {"shape": list(coo.shape), "row": coo.row, "col": coo.col, "data": coo.data}
            out[name] = value
        return jsonable(out)

    @classmethod
    def from_table(cls, data: Mapping[str, Any], where: str) -> LeastSquares:
        """Build from a problem-file table; ``data = "FILE.npz"`` (relative to the file) supplies arrays.

        Raises
        ------
        ConfigError
            The archive is missing or unreadable, holds an array that is not a field
            (allowed: :data:`ARRAY_FIELDS`), or gives a field the file also gives.
        """
        body = {k: v for k, v in data.items() if k not in FILE_META_KEYS}
        if "data" in body:
            ref = body.pop("data")
            if not isinstance(ref, str) or not ref:
                raise ConfigError(f"{where}: `data` must be the name of a .npz file (got {ref!r:.60})")
            arrays = _read_npz(Path(where).parent / ref, where)
            both = sorted(set(arrays) & set(body))
            if both:
                raise ConfigError(f"{where}: {both} given both in the file and in `data` = {ref!r}; give each once")
            body.update(arrays)
        return from_mapping(cls, body, where=where)


def _read_npz(path: Path, where: str) -> dict[str, Any]:
    """The arrays of a ``.npz`` archive for the fields of :class:`LeastSquares` (no pickles)."""
    if not path.is_file():
        raise ConfigError(f"{where}: `data` file {str(path)!r} does not exist")
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {k: archive[k] for k in archive.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ConfigError(f"{where}: `data` file {str(path)!r} is not a readable .npz archive ({exc})") from None
    unknown = sorted(set(arrays) - set(ARRAY_FIELDS))
    if unknown:
        raise ConfigError(f"{where}: `data` file {str(path)!r} holds unknown array(s) {unknown}; "
                          f"allowed: {list(ARRAY_FIELDS)}")
    return arrays


def _matrix(name: str, value: Any, *, columns: int | None = None) -> Any:
    """A finite real matrix: a read-only float array, or a CSR matrix for sparse input."""
    if isinstance(value, Mapping):
        value = _sparse_table(name, value)
    if sp.issparse(value):
        if value.dtype.kind not in "fiu":
            raise ProblemError(f"`{name}` must be a real matrix (got a sparse matrix of dtype {value.dtype})")
        mat = sp.csr_matrix(value, dtype=float, copy=True)
        if not np.isfinite(mat.data).all():
            raise ProblemError(f"`{name}` must have finite entries (no NaN or inf)")
    else:
        mat = np.array(as_real_array(name, value), dtype=float, copy=True)
        if mat.ndim != 2:
            raise ProblemError(f"`{name}` must be a matrix (a list of rows) (got shape {mat.shape})")
    if mat.shape[0] == 0 or mat.shape[1] == 0:
        raise ProblemError(f"`{name}` must have at least one row and one column (got shape {mat.shape})")
    if columns is not None and mat.shape[1] != columns:
        raise ProblemError(f"`{name}` must have {columns} columns, one per unknown like `A` (got shape {mat.shape})")
    return mat


def _sparse_table(name: str, table: Mapping[str, Any]) -> sp.coo_matrix:
    """``{shape, row, col, data}`` -> COO matrix (the sparse form of files and ``to_dict``)."""
    keys = {"shape", "row", "col", "data"}
    if set(table) != keys:
        raise ProblemError(f"`{name}` as a sparse table needs exactly the keys {sorted(keys)} (got {sorted(table)})")
    shape = as_real_array(f"{name}.shape", table["shape"])
    if shape.shape != (2,) or np.any(shape != np.round(shape)) or np.any(shape < 1):
        raise ProblemError(f"`{name}.shape` must be two whole numbers >= 1 (got {table['shape']!r:.60})")
    rows, cols = (as_real_array(f"{name}.{k}", table[k]).ravel() for k in ("row", "col"))
    data = as_real_array(f"{name}.data", table["data"]).ravel()
    if not rows.size == cols.size == data.size:
        raise ProblemError(f"`{name}`: `row`, `col` and `data` must have the same length "
                           f"(got {rows.size}, {cols.size}, {data.size})")
    m, n = int(shape[0]), int(shape[1])
    for key, idx, size in (("row", rows, m), ("col", cols, n)):
        if np.any(idx != np.round(idx)) or np.any(idx < 0) or np.any(idx >= size):
            raise ProblemError(f"`{name}.{key}` must hold whole numbers in [0, {size - 1}]")
    return sp.coo_matrix((data, (rows.astype(int), cols.astype(int))), shape=(m, n))


def _vector(name: str, value: Any, size: int, *, default: float | None = None, finite: bool = True,
            rows_of: str = "") -> np.ndarray:
    """A float vector of ``size`` entries; a single number is repeated; ``None`` is ``default``."""
    if value is None:
        if default is None:
            raise ProblemError(f"`{name}` is required")
        return np.full(size, float(default))
    if not finite and isinstance(value, (list, tuple)):
        value = [float(v) if v in ("inf", "-inf") else v for v in value]   # to_dict writes inf as "inf"
    elif not finite and isinstance(value, str) and value in ("inf", "-inf"):
        value = float(value)
    arr = np.array(as_real_array(name, value, finite=finite), dtype=float, copy=True)
    if arr.ndim == 0:
        return np.full(size, float(arr))
    if arr.shape != (size,):
        what = f", one per row of {rows_of}" if rows_of in ("A", "C") else f", one per {rows_of}" if rows_of else ""
        raise ProblemError(f"`{name}` must have shape ({size},){what} (got shape {arr.shape})")
    return arr


def _check_bounds(low_name: str, low: np.ndarray, up_name: str, up: np.ndarray) -> None:
    """``low <= up`` elementwise, ``low < inf`` and ``up > -inf``."""
    for name, v, bad in ((low_name, low, np.inf), (up_name, up, -np.inf)):
        if np.any(v == bad):
            i = int(np.flatnonzero(v == bad)[0])
            raise ProblemError(f"`{name}`[{i}] = {float(v[i])!r} leaves no feasible value")
    if np.any(low > up):
        i = int(np.flatnonzero(low > up)[0])
        raise ProblemError(f"`{low_name}`[{i}] = {float(low[i])!r} exceeds `{up_name}`[{i}] = {float(up[i])!r}; "
                           f"the rule is {low_name} <= {up_name}")
