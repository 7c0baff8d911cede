"""Static symbolic LDL^T factorization of the polish's KKT matrix, computed when the C is generated.

The polish of :mod:`.mpc_polish` solves, for an active set ``a`` of the constraint rows and a
regularisation ``delta > 0``,

.. math::

    K_a = \\begin{bmatrix} P + \\delta I & A^T E_a \\\\ E_a A & -\\delta E_a - (I - E_a) \\end{bmatrix},

``E_a`` the diagonal 0/1 matrix of the active rows: an inactive row has its row and column zero
and ``-1`` on the diagonal, so its multiplier comes out 0 and the rest is the reduced KKT system
of the active rows.  ``K_a`` is quasi-definite (``P + delta I`` positive definite, the second
diagonal block negative definite), so it has an ``L D L^T`` factorization without pivoting in
every symmetric permutation (Vanderbei 1995), and the nonzero pattern of ``K_a`` is contained in
that of ``K`` = all rows active -- the pattern of OSQP's own KKT matrix.  One symbolic
factorization of ``K`` therefore serves every active set: :func:`kkt_pattern` computes a
fill-reducing ordering (minimum degree), the elimination tree and the pattern of ``L`` (by
columns and by rows), which the generated C holds as ``static const`` arrays; each round then
only computes the numbers of ``L`` and ``D`` over that pattern.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["KKTPattern", "kkt_pattern", "minimum_degree", "full_kkt_pattern"]


@dataclass(frozen=True)
class KKTPattern:
    """The symbolic factorization of the full KKT pattern, in the permuted order.

    Attributes
    ----------
    perm
        ``perm[k]`` is the original index (``j < nv``: variable ``j``; ``nv + i``: row ``i`` of
        ``A``) of the ``k``-th pivot.
    Kp, Ki
        Upper triangle of the permuted ``K`` by columns (row indices sorted, the diagonal last).
    Ksrc
        For each entry of ``Ki``: ``-1`` a Hessian entry (its value in ``Kval``), ``i >= 0`` an
        entry of constraint row ``i`` (a coefficient of ``A``, or the row's diagonal).
    Kval
        Unregularised values: ``P`` (zero on a diagonal ``P`` lacks), ``A``, and 0 on the
        constraint diagonal.
    Lp, Li
        Strictly lower pattern of ``L`` by columns (row indices sorted ascending).
    Rp, Rj
        The same pattern by rows (column indices sorted ascending).
    etree
        Elimination tree (parent of each pivot, ``-1`` at a root).
    """

    nv: int
    nc: int
    perm: np.ndarray
    Kp: np.ndarray
    Ki: np.ndarray
    Ksrc: np.ndarray
    Kval: np.ndarray
    Lp: np.ndarray
    Li: np.ndarray
    Rp: np.ndarray
    Rj: np.ndarray
    etree: np.ndarray

    @property
    def n(self) -> int:
        """Dimension of the KKT matrix: variables plus constraint rows."""
        return self.nv + self.nc

    @property
    def nnz_l(self) -> int:
        """Entries of ``L`` below the diagonal."""
        return int(self.Lp[-1])

    def work(self) -> int:
        """Multiply-adds of one numeric factorization over the pattern: ``sum_j c_j (c_j + 3) / 2``,
        ``c_j`` the entries of column ``j`` of ``L`` (the update of the rows below ``j``, and the
        scaling and pivot update per entry)."""
        c = np.diff(self.Lp).astype(np.int64)
        return int(np.sum(c * (c + 3) // 2))


def full_kkt_pattern(P_full: sp.spmatrix, A: sp.spmatrix) -> sp.csc_matrix:
    """Symmetric 0/1 pattern of ``[[P + I, A'], [A, -I]]`` (every row active, the whole diagonal)."""
    nv, nc = P_full.shape[0], A.shape[0]
    Pb = sp.csc_matrix((np.ones(sp.csc_matrix(P_full).nnz), sp.csc_matrix(P_full).indices,
                        sp.csc_matrix(P_full).indptr), shape=(nv, nv))
    Ab = sp.csc_matrix(A, copy=True)
    Ab.data = np.ones_like(Ab.data)
    K = sp.bmat([[Pb + sp.eye(nv), Ab.T], [Ab, sp.eye(nc)]], format="csc")
    K.data[:] = 1.0
    return K


def minimum_degree(S: sp.spmatrix) -> np.ndarray:
    """A minimum-degree ordering of the symmetric pattern ``S`` (ties: the smallest index).

    Plain elimination-graph version: eliminating a node joins its neighbours into a clique.
    Enough for the KKT systems of an MPC (a few hundred to a few thousand nodes, banded).
    """
    S = sp.csr_matrix(S)
    n = S.shape[0]
    adj = [set(S.indices[S.indptr[i]:S.indptr[i + 1]].tolist()) - {i} for i in range(n)]
    heap = [(len(adj[i]), i) for i in range(n)]
    heapq.heapify(heap)
    done = np.zeros(n, bool)
    order = []
    while heap:
        d, v = heapq.heappop(heap)
        if done[v] or d != len(adj[v]):
            continue
        done[v] = True
        order.append(v)
        nb = adj[v]
        for a in nb:
            adj[a].discard(v)
            adj[a] |= nb - {a}
            heapq.heappush(heap, (len(adj[a]), a))
        adj[v] = set()
    return np.array(order, dtype=np.int64)


def kkt_pattern(P_full: sp.spmatrix, A: sp.spmatrix) -> KKTPattern:
    """The static symbolic factorization of the polish's KKT matrix (see the module docstring).

    Parameters
    ----------
    P_full
        Hessian, both triangles (nv x nv), unscaled.
    A
        Constraint matrix (nc x nv), unscaled.
    """
    Pc = sp.csc_matrix(P_full)
    nv, nc = Pc.shape[0], A.shape[0]
    n = nv + nc
    perm = minimum_degree(full_kkt_pattern(Pc, A))
    inv = np.empty(n, dtype=np.int64)
    inv[perm] = np.arange(n)
    # the entries of the upper triangle of K, original indices (r, c) with r <= c in the permuted order
    rows, cols, src, val = [], [], [], []
    Pcoo = sp.coo_matrix(Pc)
    diag = np.zeros(nv)
    for r, c, v in zip(Pcoo.row, Pcoo.col, Pcoo.data, strict=True):
        if r == c:
            diag[r] += v
        elif inv[r] < inv[c]:
            rows.append(r), cols.append(c), src.append(-1), val.append(v)
    for j in range(nv):
        rows.append(j), cols.append(j), src.append(-1), val.append(diag[j])
    Acoo = sp.coo_matrix(sp.csr_matrix(A))
    for i, j, v in zip(Acoo.row, Acoo.col, Acoo.data, strict=True):
        a, b = (nv + i, j) if inv[nv + i] < inv[j] else (j, nv + i)
        rows.append(a), cols.append(b), src.append(int(i)), val.append(v)
    for i in range(nc):
        rows.append(nv + i), cols.append(nv + i), src.append(i), val.append(0.0)
    pr, pc = inv[np.array(rows, dtype=np.int64)], inv[np.array(cols, dtype=np.int64)]
    order = np.lexsort((pr, pc))
    pr, pc = pr[order], pc[order]
    if np.any((pr[1:] == pr[:-1]) & (pc[1:] == pc[:-1])):
        # duplicate coefficients of A are summed by the caller (scipy's sum_duplicates)
        raise ValueError("kkt_pattern: duplicate entries in P or A")
    Kp = np.searchsorted(pc, np.arange(n + 1)).astype(np.int64)
    Ki = pr.astype(np.int64)
    Ksrc = np.array(src, dtype=np.int64)[order]
    Kval = np.array(val, dtype=float)[order]
    # elimination tree with path compression (Liu), then the row patterns by the row-subtree walk
    parent = np.full(n, -1, dtype=np.int64)
    ancestor = np.full(n, -1, dtype=np.int64)
    row_sets: list[list[int]] = []
    mark = np.full(n, -1, dtype=np.int64)
    for k in range(n):
        for p in range(Kp[k], Kp[k + 1]):
            i = int(Ki[p])
            while i != -1 and i < k:
                nxt = int(ancestor[i])
                ancestor[i] = k
                if nxt == -1:
                    parent[i] = k
                i = nxt
    for k in range(n):
        mark[k] = k
        row: list[int] = []
        for p in range(Kp[k], Kp[k + 1]):
            i = int(Ki[p])
            while i < k and mark[i] != k:
                row.append(i)
                mark[i] = k
                i = int(parent[i])
        row_sets.append(sorted(row))
    Rp = np.zeros(n + 1, dtype=np.int64)
    Rp[1:] = np.cumsum([len(r) for r in row_sets])
    Rj = np.array([j for r in row_sets for j in r], dtype=np.int64)
    counts = np.bincount(Rj, minlength=n)
    Lp = np.zeros(n + 1, dtype=np.int64)
    Lp[1:] = np.cumsum(counts)
    Li = np.empty(Lp[-1], dtype=np.int64)
    fill = Lp[:-1].copy()
    for k in range(n):                      # rows in ascending order: each column comes out sorted
        for j in row_sets[k]:
            Li[fill[j]] = k
            fill[j] += 1
    return KKTPattern(nv=nv, nc=nc, perm=perm, Kp=Kp, Ki=Ki, Ksrc=Ksrc, Kval=Kval, Lp=Lp, Li=Li, Rp=Rp, Rj=Rj,
                      etree=parent)
