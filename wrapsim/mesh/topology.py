"""Connectivity of a triangle mesh on plain arrays: edges, face and vertex adjacency,
winding conflicts and non-manifold vertices.

Conventions: F (m, 3) int64; corner k of a face is opposite the edge (k+1, k+2).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


def directed_edges(F: np.ndarray) -> np.ndarray:
    """The directed edge opposite each corner, (3m, 2): rows 3f+k hold (F[f, k+1], F[f, k+2])."""
    return np.stack([F[:, [1, 2]], F[:, [2, 0]], F[:, [0, 1]]], axis=1).reshape(-1, 2)


def edge_topology(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undirected edges of a face list.

    Returns
    -------
    edges : (e, 2) int64
        Unique undirected edges, sorted vertex pairs.
    face_edge : (m, 3) int64
        Index into ``edges`` of the edge opposite each corner of each face.
    counts : (e,) int64
        How many faces use each edge.
    """
    keys = np.sort(directed_edges(F), axis=1)
    edges, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    return edges, inverse.reshape(len(F), 3), counts


def winding_conflicts(F: np.ndarray, face_edge: np.ndarray, n_edges: int) -> np.ndarray:
    """Faces whose directed edge (a->b) also appears, same direction, in another face."""
    directed = directed_edges(F)
    forward = directed[:, 0] < directed[:, 1]
    e = face_edge.ravel()
    nf = np.bincount(e[forward], minlength=n_edges)
    nb = np.bincount(e[~forward], minlength=n_edges)
    conflict = (nf > 1) | (nb > 1)
    return np.unique(np.flatnonzero(conflict[e]) // 3)


def nonmanifold_vertices(F: np.ndarray, n: int) -> np.ndarray:
    """Vertices whose incident faces form more than one edge-connected fan.

    Corners (face, local vertex) are graph nodes; two corners at the same
    vertex are linked when their faces share an edge through that vertex.
    A manifold vertex has all its corners in one connected component.
    """
    m = len(F)
    directed = np.stack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]], axis=1).reshape(-1, 2)
    owner = np.repeat(np.arange(m), 3)
    local = np.tile(np.array([[0, 1], [1, 2], [2, 0]]), (m, 1))
    key = np.sort(directed, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    k = key[order]
    same = np.flatnonzero(np.all(k[1:] == k[:-1], axis=1))
    i, j = order[same], order[same + 1]
    # Corner ids of both endpoints in both faces; match endpoints by vertex id.
    ci = owner[i, None] * 3 + local[i]
    cj = owner[j, None] * 3 + local[j]
    swap = directed[i, 0] != directed[j, 0]
    cj[swap] = cj[swap][:, ::-1]
    rows, cols = ci.ravel(), cj.ravel()
    graph = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * m, 3 * m))
    _, labels = connected_components(graph, directed=False)
    fans = np.unique(np.stack([F.ravel(), labels], axis=1), axis=0)
    per_vertex = np.bincount(fans[:, 0], minlength=n)
    return np.flatnonzero(per_vertex > 1)


def _readonly(a):
    a.setflags(write=False)
    return a


class Topology:
    """Edges and adjacency of a closed manifold face list, computed on first use.

    Parameters
    ----------
    F : (m, 3) int64
        Faces of a closed oriented manifold (every edge in exactly two faces).
    n_vertices : int
    """

    def __init__(self, F: np.ndarray, n_vertices: int):
        self.F = F
        self.n_vertices = int(n_vertices)

    @cached_property
    def _edges(self) -> tuple[np.ndarray, np.ndarray]:
        edges, face_edge, _ = edge_topology(self.F)
        return edges, face_edge

    @cached_property
    def edges(self) -> np.ndarray:
        """Undirected edges as sorted vertex pairs, (e, 2) int64."""
        return _readonly(self._edges[0])

    @cached_property
    def face_adjacency(self) -> np.ndarray:
        """Face across the edge opposite each corner, (m, 3) int64."""
        edges, face_edge = self._edges
        m = len(self.F)
        owner = np.full((len(edges), 2), -1, np.int64)
        flat = face_edge.ravel()
        faces = np.repeat(np.arange(m), 3)
        order = np.argsort(flat, kind="stable")
        owner[:, 0] = faces[order[0::2]]
        owner[:, 1] = faces[order[1::2]]
        first = owner[face_edge, 0]
        return _readonly(np.where(first == faces.reshape(-1, 3), owner[face_edge, 1], first))

    @cached_property
    def vertex_adjacency(self) -> sp.csr_matrix:
        """Vertex-vertex adjacency (n, n) CSR of 0/1; row i lists the one-ring of i."""
        e = self.edges
        n = self.n_vertices
        A = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
        return A.tocsr()
