"""Per-surface geometric quantities, computed once on first use: normals, areas, edge length,
length scale, curvature, convexity, enclosed volume and the per-vertex gradient."""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .. import defaults
from ..geometry import operators
from .topology import Topology


def signed_volume(V: np.ndarray, F: np.ndarray) -> float:
    """Enclosed volume in m³ by the divergence theorem: positive when the faces wind
    counter-clockwise seen from outside, negative for an inside-out mesh."""
    tri = V[F]
    c = V.mean(axis=0)  # about the centroid: less cancellation far from the origin
    a, b, d = tri[:, 0] - c, tri[:, 1] - c, tri[:, 2] - c
    return float(np.einsum("ij,ij->", a, np.cross(b, d))) / 6.0


def mean_edge(V: np.ndarray, F: np.ndarray) -> float:
    """Mean length of the face edges (each interior edge counted from both faces), in metres."""
    e = np.concatenate([V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 1]], V[F[:, 0]] - V[F[:, 2]]])
    return float(np.mean(np.linalg.norm(e, axis=1)))


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class Measures:
    """Geometric caches of one mesh.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    topology : Topology
        The same mesh's connectivity.
    """

    def __init__(self, V: np.ndarray, F: np.ndarray, topology: Topology):
        self.V, self.F, self.topology = V, F, topology

    @cached_property
    def face_normals(self) -> np.ndarray:
        """Unit outward face normals, (m, 3)."""
        return _readonly(operators.face_normals(self.V, self.F))

    @cached_property
    def face_areas(self) -> np.ndarray:
        """Face areas in m², (m,)."""
        return _readonly(operators.face_areas(self.V, self.F))

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """Angle-weighted unit vertex normals, (n, 3)."""
        return _readonly(operators.vertex_normals(self.V, self.F))

    @cached_property
    def area(self) -> float:
        """Total area in m²."""
        return float(self.face_areas.sum())

    @cached_property
    def volume(self) -> float:
        """Enclosed volume in m³ (positive: the faces wind outward)."""
        return signed_volume(self.V, self.F)

    @cached_property
    def mean_edge_length(self) -> float:
        """Mean length h of the undirected edges, in metres."""
        e = self.topology.edges
        return float(np.mean(np.linalg.norm(self.V[e[:, 0]] - self.V[e[:, 1]], axis=1)))

    @cached_property
    def length_scale(self) -> float:
        """Root-mean-square distance of the vertices from their centroid, in metres."""
        c = self.V.mean(axis=0)
        return float(np.sqrt(np.mean(np.sum((self.V - c) ** 2, axis=1))))

    @cached_property
    def max_curvature(self) -> np.ndarray:
        """Largest absolute normal curvature at each vertex, (n,) in 1/m.

        Estimated along every edge from the vertex normals,
        ``kappa_ij = (n_j - n_i) . (x_j - x_i) / |x_j - x_i|**2``
        (1/r on a sphere of radius r), maximized over the edges at the vertex.
        """
        e = self.topology.edges
        N = self.vertex_normals
        d = self.V[e[:, 1]] - self.V[e[:, 0]]
        k = np.abs(np.einsum("ij,ij->i", N[e[:, 1]] - N[e[:, 0]], d))
        k /= np.einsum("ij,ij->i", d, d)
        out = np.zeros(len(self.V))
        np.maximum.at(out, e[:, 0], k)
        np.maximum.at(out, e[:, 1], k)
        return _readonly(out)

    @cached_property
    def turning_angles(self) -> np.ndarray:
        """(m, 3) angles in radians between each face's normal and its neighbour's across the edge
        opposite each corner: 0 where the surface is flat, pi/2 at the edge of a cube."""
        n1 = self.face_normals[:, None, :]
        n2 = self.face_normals[self.topology.face_adjacency]
        return _readonly(np.arctan2(np.linalg.norm(np.cross(n1, n2), axis=2), np.einsum("mkc,mkc->mk", n1, n2)))

    @cached_property
    def max_turning_angle(self) -> float:
        """The largest of :attr:`turning_angles` (radians): how sharp the sharpest edge is."""
        return float(self.turning_angles.max())

    @cached_property
    def is_convex(self) -> bool:
        """True when every edge is convex: the far corner of each face lies on or below the
        plane of its neighbour across every edge (to ``defaults.CONVEX_EDGE_RTOL`` of h)."""
        adj = self.topology.face_adjacency
        V, F, N = self.V, self.F, self.face_normals
        far = V[F]  # corner k of face f is opposite the edge shared with adj[f, k]
        height = np.einsum("fkc,fkc->fk", far - V[F[adj, 0]], N[adj])
        return bool(np.all(height <= defaults.CONVEX_EDGE_RTOL * self.mean_edge_length))

    @cached_property
    def vertex_gradient(self) -> sp.csr_matrix:
        """Per-vertex gradient operator (3n, n), tangent to the vertex normals."""
        return operators.vertex_gradient_operator(self.V, self.F, self.vertex_normals)
