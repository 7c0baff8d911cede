"""The rectangular cell grid of motion tomography and exact polyline traversal (Eq. 6.8-6.11).

Cells are numbered row-major from the lower-left corner: cell ``j = iy * nx + ix``
with ``ix`` counting along X (columns, the seed's R) and ``iy`` along Y (rows, the
seed's S), so ``P = nx * ny`` (Sec. 6.1).

Tie-break on cell edges: a point lying exactly on the grid line ``x = x_k`` belongs
to the cell on its +X side (``ix = k``), and on ``y = y_k`` to the cell on its +Y side,
except on the upper domain boundary, which belongs to the last column/row.  A path
running along an edge therefore gives its length to exactly one cell, and a path
through a grid corner visits no spurious corner cell: the traversal lengths of a
polyline always add up to its length inside the domain.

Eq. 6.8 writes the length in a cell as the chord ``||r_j^f - r_j^0||`` between entry and
exit; that is exact for a straight piece.  A recorded polyline may bend inside a cell, so
the length used here is the polyline's own length inside the cell (the ``integral dl`` of
Eq. 6.8), which equals the chord whenever the piece is straight.

:meth:`TomographyGrid.traversal` is geometry only and ignores the parts of a polyline
outside the domain; :class:`~fishocp.applications.tomography.problem.Tomography` refuses data points
outside the domain instead of clipping them.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from fishocp.core.errors import ProblemError
from fishocp.core.validation import as_real_array, require_finite, require_int, require_size

__all__ = ["TomographyGrid", "Traversal"]

_T_MERGE = 1e-12
"""Crossing parameters closer than this (relative to the segment) are one event (corners)."""


@dataclass(frozen=True)
class Traversal:
    """How one polyline crosses the grid: its pieces in visit order (Eq. 6.8, Fig. 6.1).

    Attributes
    ----------
    cells
        Cell index of each piece, in the order visited, shape (n,); consecutive
        pieces in the same cell are merged, so re-entering a cell gives a new piece.
    piece_lengths
        Length of each piece, m, shape (n,): ``L_j = ||r_j^f - r_j^0||`` summed over
        the polyline segments inside the cell.
    entry, exit
        Entry and exit point of each piece, m, shape (n, 2).
    lengths
        Total length inside each cell, m, shape (n_cells,).
    """

    cells: np.ndarray
    piece_lengths: np.ndarray
    entry: np.ndarray
    exit: np.ndarray
    lengths: np.ndarray

    @property
    def order(self) -> tuple[int, ...]:
        """Distinct cells in the order of their first visit."""
        seen: dict[int, None] = {}
        for c in self.cells.tolist():
            seen.setdefault(int(c), None)
        return tuple(seen)

    @property
    def total_length(self) -> float:
        """Polyline length inside the domain, m."""
        return float(self.piece_lengths.sum())


MAX_CELLS = 250_000
"""Largest grid accepted (the seed's grids have 36 to 240 cells; the OSQP problem grows with the square)."""


@dataclass(frozen=True)
class TomographyGrid:
    """A rectangular domain ``D`` split into ``nx * ny`` equal cells ``D_j`` (Sec. 6.1).

    Exported as ``fishocp.Grid`` too; named ``TomographyGrid`` in code so it is not
    mistaken for the time grid of an OCP transcription.

    Parameters
    ----------
    x_range, y_range
        ``(low, high)`` extent of the domain along X and Y, m; ``low < high``.
    nx, ny
        Number of cell columns (along X) and rows (along Y), each >= 1.

    Examples
    --------
    >>> g = TomographyGrid((0.0, 10.0), (0.0, 10.0), 6, 6)
    >>> g.n_cells, round(g.traversal_lengths([[0, 0], [10, 10]]).total_length, 12)
    (36, 14.142135623731)
    """

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    nx: int
    ny: int

    def __post_init__(self) -> None:
        for name in ("x_range", "y_range"):
            value = getattr(self, name)
            if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
                raise ProblemError(f"`{name}` must be (low, high) (got {value!r})")
            lo = require_finite(f"{name}[0]", value[0])
            hi = require_finite(f"{name}[1]", value[1])
            if not hi > lo:
                raise ProblemError(f"`{name}` must have low < high (got {value!r})")
            object.__setattr__(self, name, (lo, hi))
        for name in ("nx", "ny"):
            value = getattr(self, name)
            require_int(name, value, minimum=1)
            object.__setattr__(self, name, int(value))
        require_size("`nx` x `ny`", self.nx * self.ny, MAX_CELLS, "cells")

    # ------------------------------------------------------------------ geometry
    @property
    def n_cells(self) -> int:
        """Number of cells ``P = nx * ny``."""
        return self.nx * self.ny

    @property
    def dx(self) -> float:
        """Cell width along X, m."""
        return (self.x_range[1] - self.x_range[0]) / self.nx

    @property
    def dy(self) -> float:
        """Cell height along Y, m."""
        return (self.y_range[1] - self.y_range[0]) / self.ny

    @cached_property
    def x_edges(self) -> np.ndarray:
        """Grid-line abscissae, m, shape (nx + 1,)."""
        return np.linspace(*self.x_range, self.nx + 1)

    @cached_property
    def y_edges(self) -> np.ndarray:
        """Grid-line ordinates, m, shape (ny + 1,)."""
        return np.linspace(*self.y_range, self.ny + 1)

    @cached_property
    def centers(self) -> np.ndarray:
        """Cell centres, m, shape (n_cells, 2), in cell-index order."""
        xc = 0.5 * (self.x_edges[:-1] + self.x_edges[1:])
        yc = 0.5 * (self.y_edges[:-1] + self.y_edges[1:])
        xx, yy = np.meshgrid(xc, yc)
        return np.column_stack([xx.ravel(), yy.ravel()])

    def contains(self, points: ArrayLike) -> np.ndarray:
        """Whether each point lies in the closed domain, shape (n,)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        return ((p[:, 0] >= self.x_range[0]) & (p[:, 0] <= self.x_range[1])
                & (p[:, 1] >= self.y_range[0]) & (p[:, 1] <= self.y_range[1]))

    def cell_of(self, points: ArrayLike) -> np.ndarray:
        """Cell index of each point (edge tie-break of the module docstring); -1 outside."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        ix = np.clip(np.searchsorted(self.x_edges, p[:, 0], side="right") - 1, 0, self.nx - 1)
        iy = np.clip(np.searchsorted(self.y_edges, p[:, 1], side="right") - 1, 0, self.ny - 1)
        return np.where(self.contains(p), iy * self.nx + ix, -1)

    @cached_property
    def neighbour_pairs(self) -> np.ndarray:
        """Index pairs ``(j, k)`` of cells sharing an edge, shape (n_pairs, 2), each pair once."""
        idx = np.arange(self.n_cells).reshape(self.ny, self.nx)
        horizontal = np.column_stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()])
        vertical = np.column_stack([idx[:-1, :].ravel(), idx[1:, :].ravel()])
        return np.vstack([horizontal, vertical]).astype(int)

    def difference_operator(self, cells: ArrayLike | None = None) -> sp.csr_matrix:
        """Sparse first-difference matrix ``D`` between neighbouring cells.

        Parameters
        ----------
        cells
            Restrict to these cells (pairs with both ends in the set; columns in the
            order given); all cells when None.

        Returns
        -------
        scipy.sparse.csr_matrix
            Shape (n_pairs, n_selected); row ``(j, k)`` is ``f_k - f_j``.
        """
        pairs = self.neighbour_pairs
        if cells is None:
            col = np.arange(self.n_cells)
        else:
            col = np.full(self.n_cells, -1)
            sel = np.asarray(cells, dtype=int)
            col[sel] = np.arange(sel.size)
        keep = (col[pairs[:, 0]] >= 0) & (col[pairs[:, 1]] >= 0)
        a, b = col[pairs[keep, 0]], col[pairs[keep, 1]]
        n_rows, n_cols = int(keep.sum()), int(col.max() + 1)
        rows = np.repeat(np.arange(n_rows), 2)
        data = np.tile([-1.0, 1.0], n_rows)
        return sp.csr_matrix((data, (rows, np.column_stack([a, b]).ravel())), shape=(n_rows, n_cols))

    # ------------------------------------------------------------------ traversal
    def traversal(self, points: ArrayLike) -> Traversal:
        """Exact traversal of the polyline through ``points`` (Eq. 6.8, Fig. 6.1).

        Each segment is clipped to the domain (Liang-Barsky), split at every grid
        line it crosses, and each sub-segment is assigned to the cell containing its
        midpoint (edges: module docstring).  Parts outside the domain are ignored.

        Parameters
        ----------
        points
            Polyline vertices, m, shape (n, 2), n >= 1.

        Returns
        -------
        Traversal
            Pieces in visit order and per-cell lengths.
        """
        p = as_real_array("points", points)
        if p.ndim != 2 or p.shape[1] != 2:
            raise ProblemError(f"`points` must have shape (n, 2) (got {p.shape})")
        cells: list[int] = []
        lengths: list[float] = []
        entry: list[tuple[float, float]] = []
        exit_: list[tuple[float, float]] = []
        xe, ye = self.x_edges, self.y_edges
        for a, b in zip(p[:-1], p[1:]):
            for c, length, pa, pb in self._segment_pieces(a, b, xe, ye):
                if cells and cells[-1] == c and exit_[-1] == pa:
                    lengths[-1] += length
                    exit_[-1] = pb
                else:
                    cells.append(c)
                    lengths.append(length)
                    entry.append(pa)
                    exit_.append(pb)
        cell_arr = np.asarray(cells, dtype=int)
        len_arr = np.asarray(lengths, dtype=float)
        return Traversal(
            cells=cell_arr, piece_lengths=len_arr,
            entry=np.asarray(entry, dtype=float).reshape(-1, 2),
            exit=np.asarray(exit_, dtype=float).reshape(-1, 2),
            lengths=np.bincount(cell_arr, weights=len_arr, minlength=self.n_cells).astype(float),
        )

    def traversal_lengths(self, points: ArrayLike) -> Traversal:
        """Alias of :meth:`traversal`: per-cell lengths ``.lengths`` and visit order ``.order``."""
        return self.traversal(points)

    def _segment_pieces(self, a: np.ndarray, b: np.ndarray, xe: np.ndarray, ye: np.ndarray):
        x0, y0 = float(a[0]), float(a[1])
        ddx, ddy = float(b[0]) - x0, float(b[1]) - y0
        seg = math.hypot(ddx, ddy)
        if seg == 0.0:
            return []
        t0, t1 = _clip(x0, y0, ddx, ddy, self.x_range, self.y_range)
        if t1 <= t0:
            return []
        ts = [t0, t1]
        for edges, start, delta in ((xe, x0, ddx), (ye, y0, ddy)):
            if delta != 0.0:
                lo, hi = sorted((start + t0 * delta, start + t1 * delta))
                i0 = int(np.searchsorted(edges, lo, side="right"))
                i1 = int(np.searchsorted(edges, hi, side="left"))
                ts.extend((float(e) - start) / delta for e in edges[i0:i1])
        ts.sort()
        merged = [ts[0]]
        for t in ts[1:]:
            if t - merged[-1] > _T_MERGE:
                merged.append(t)
        merged[-1] = t1
        out = []
        xl, yl = self._edge_lists
        for ta, tb in zip(merged[:-1], merged[1:]):
            tm = 0.5 * (ta + tb)
            c = self._cell_scalar(x0 + tm * ddx, y0 + tm * ddy, xl, yl)
            pa = (x0 + ta * ddx, y0 + ta * ddy)
            pb = (x0 + tb * ddx, y0 + tb * ddy)
            out.append((c, (tb - ta) * seg, pa, pb))
        return out

    @cached_property
    def _edge_lists(self) -> tuple[list[float], list[float]]:
        return self.x_edges.tolist(), self.y_edges.tolist()

    def _cell_scalar(self, x: float, y: float, xl: list[float], yl: list[float]) -> int:
        ix = min(max(bisect.bisect_right(xl, x) - 1, 0), self.nx - 1)
        iy = min(max(bisect.bisect_right(yl, y) - 1, 0), self.ny - 1)
        return iy * self.nx + ix

    # ------------------------------------------------------------------ Eq. 6.11
    def length_matrix(self, polylines: list[np.ndarray] | tuple[np.ndarray, ...]) -> sp.csr_matrix:
        """Sparse matrix of traversal lengths, m: row i, column j = length of path i in cell j."""
        rows = [self.traversal(p).lengths for p in polylines]
        return sp.csr_matrix(np.vstack(rows)) if rows else sp.csr_matrix((0, self.n_cells))

    def memory_matrix(self, lengths: sp.spmatrix, headings: ArrayLike, speeds: ArrayLike,
                      flow: ArrayLike) -> sp.csr_matrix:
        """The memory matrix ``L(f)`` of Eq. 6.11: entries ``L_(i,j) / s_tr^(i,j)(f_j)``, s.

        Parameters
        ----------
        lengths
            Traversal lengths from :meth:`length_matrix`, m, shape (K, P).
        headings
            Heading ``psi_i`` of each trajectory (held constant, Eq. 6.7), rad, shape (K,).
        speeds
            Vehicle speed ``s_h`` of each trajectory, m/s, shape (K,).
        flow
            Current per-cell flow estimate ``f_j``, m/s, shape (P, 2).

        Notes
        -----
        ``s_tr = ||s_h (cos psi, sin psi) + f_j||`` (Eq. 6.7) is floored at
        ``1e-3 s_h``: a cell where the flow cancels the vehicle exactly would mean an
        infinite stay, which the data (a finite traversal time) rule out.
        """
        coo = sp.coo_matrix(lengths)
        psi = np.asarray(headings, dtype=float)[coo.row]
        sh = np.asarray(speeds, dtype=float)[coo.row]
        f = np.asarray(flow, dtype=float)[coo.col]
        s_tr = np.hypot(sh * np.cos(psi) + f[:, 0], sh * np.sin(psi) + f[:, 1])
        s_tr = np.maximum(s_tr, 1e-3 * sh)
        return sp.csr_matrix((coo.data / s_tr, (coo.row, coo.col)), shape=coo.shape)


def _clip(x0: float, y0: float, dx: float, dy: float,
          xr: tuple[float, float], yr: tuple[float, float]) -> tuple[float, float]:
    """Liang-Barsky: parameter interval of ``(x0, y0) + t (dx, dy)``, t in [0, 1], inside the box."""
    t0, t1 = 0.0, 1.0
    for p, q in ((-dx, x0 - xr[0]), (dx, xr[1] - x0), (-dy, y0 - yr[0]), (dy, yr[1] - y0)):
        if p == 0.0:
            if q < 0.0:
                return 1.0, 0.0
            continue
        r = q / p
        if p < 0.0:
            t0 = max(t0, r)
        else:
            t1 = min(t1, r)
    return t0, t1
