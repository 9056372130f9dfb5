"""Heat sources on plain arrays: a vertex, a set of vertices, or a point inside a face.

A :class:`HeatSource` carries where the initial heat goes and the exactly
known distances from the source to nearby vertices (edges are geodesics), which
the heat method's offset correction matches on average.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class HeatSource:
    """Sources of a distance query.

    Attributes
    ----------
    vertices : (k,) int64
        Vertices carrying the initial heat.
    weights : (k,) float64
        Heat at each (barycentric coordinates for a point source, ones for vertices).
    anchors : (a,) int64
        Vertices whose exact distance to the source is known.
    anchor_distances : (a,) float64
        Those distances (metres).
    at_source : (k,) bool
        Which of ``vertices`` are source vertices, whose distance is 0.
    """

    vertices: np.ndarray
    weights: np.ndarray
    anchors: np.ndarray
    anchor_distances: np.ndarray
    at_source: np.ndarray


class OneRing:
    """The one-ring of every vertex with its edge lengths, CSR style.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    pattern : (n, n) CSR, optional
        A matrix with sorted indices whose off-diagonal entries are exactly the
        edges (the cotan Laplacian): its pattern is reused instead of rebuilt.
        Ignored unless it has 2 entries per edge of a closed mesh (3m in all).

    Attributes
    ----------
    indptr : (n + 1,) int64
    indices : (2e,) int64
        ``indices[indptr[i]:indptr[i + 1]]`` are the neighbours of vertex i, sorted.
    lengths : (2e,) float64
        The matching edge lengths.
    """

    def __init__(self, V: np.ndarray, F: np.ndarray, pattern: sp.csr_matrix | None = None):
        n = len(V)
        indptr = indices = None
        if pattern is not None:  # reuse the sorted sparsity pattern of an edge operator (the cotan Laplacian)
            rows = np.repeat(np.arange(n), np.diff(pattern.indptr))
            off = pattern.indices != rows
            if pattern.has_sorted_indices and int(off.sum()) == 3 * len(F):  # closed: 2 entries per edge
                indices = pattern.indices[off].astype(np.int64)
                indptr = np.concatenate([[0], np.cumsum(np.bincount(rows[off], minlength=n))])
        if indices is None:
            i = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
            j = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
            A = sp.csr_matrix((np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])), shape=(n, n))
            A.sum_duplicates()
            A.sort_indices()
            indptr, indices = A.indptr.astype(np.int64), A.indices.astype(np.int64)
        self.indptr, self.indices = indptr, indices
        rows = np.repeat(np.arange(n), np.diff(self.indptr))
        self.lengths = np.linalg.norm(V[self.indices] - V[rows], axis=1)

    def vertex(self, i: int) -> HeatSource:
        """The source at vertex ``i`` (an in-range index; callers check)."""
        s, e = self.indptr[i], self.indptr[i + 1]
        return HeatSource(np.array([i], np.int64), np.ones(1), self.indices[s:e], self.lengths[s:e],
                          np.ones(1, bool))

    def vertex_set(self, idx: np.ndarray) -> HeatSource:
        """The source at the sorted, unique, in-range vertices ``idx``: distance to the nearest."""
        if len(idx) == 1:
            return self.vertex(int(idx[0]))
        counts = self.indptr[idx + 1] - self.indptr[idx]
        starts = np.repeat(self.indptr[idx] - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())
        cols, d = self.indices[starts], self.lengths[starts]
        keep = ~np.isin(cols, idx)
        anchors, inv = np.unique(cols[keep], return_inverse=True)
        dist = np.full(len(anchors), np.inf)
        np.minimum.at(dist, inv, d[keep])
        return HeatSource(idx, np.ones(len(idx)), anchors, dist, np.ones(len(idx), bool))


def point_source(V: np.ndarray, F: np.ndarray, face: int, bary: np.ndarray) -> HeatSource:
    """The source at the point with barycentric coordinates ``bary`` in ``face`` (checked by the caller)."""
    corners = F[face]
    x = bary @ V[corners]
    return HeatSource(corners, bary, corners, np.linalg.norm(V[corners] - x, axis=1), np.zeros(3, bool))
