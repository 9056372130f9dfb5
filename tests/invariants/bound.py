"""An independent upper bound on the shortest cable: Dijkstra over a Steiner graph.

Graph nodes: the mesh vertices, ``per_edge`` evenly spaced Steiner points on
every edge, and the endpoints O and I.  Graph edges:

- between any two nodes on the boundary of one face (a straight move inside
  a flat face lies on the surface);
- from O to a node and from a node to I when the straight move crosses no
  face before it arrives (tested against every face, near-misses counted as
  blocking), so it lies outside the solid.

Every graph path is therefore a path from O to I that never enters the
solid, and its length is at least the true shortest length: the shortest
graph path is an *upper bound* on the cable's length.  It exceeds the
polyhedral shortest path by the Steiner discretization, which shrinks like
the spacing l / (per_edge + 1); it misses paths that bridge a concavity
with a free segment between two contacts (no surface-to-surface free
moves), so it may exceed the true shortest there but never undercuts it.

Free moves are tried only to nodes on the *silhouette* edges seen from the
endpoint (one adjacent face towards it, the other away): a shortest path
outside a polyhedron leaves a free segment tangentially, over such an edge.
Restricting the candidates only raises the bound, so it stays valid.

Analytic ellipsoids: :func:`circumscribed_mesh` scales an inscribed mesh
until every face lies outside the ellipsoid; the bound over it is an upper
bound for the smooth shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from .geometry import polyline_length, segment_crossings, triangle_distance
from .obstacles import MeshModel, obstacle_model

#: Steiner points per edge (spacing l / 4).
PER_EDGE = 3
#: A free move must arrive unblocked up to this fraction of its length (the node's own faces meet it at 1).
ARRIVAL = 1.0 - 1e-9


@dataclass(frozen=True)
class Bound:
    """The shortest graph path: its length (m) and its polyline O ... I."""

    length: float
    path: np.ndarray
    free_direct: bool


class SteinerBound:
    """Precomputed Steiner graph of one closed mesh; :meth:`__call__` bounds one case.

    Parameters
    ----------
    obstacle : wrapsim.Surface or MeshModel
    per_edge : int
        Steiner points per edge, >= 0.
    all_free : bool
        Try free moves to every node instead of the silhouette nodes only
        (slow; for tests on tiny meshes).
    """

    def __init__(self, obstacle, per_edge: int = PER_EDGE, all_free: bool = False):
        m = obstacle_model(obstacle)
        if not isinstance(m, MeshModel):
            raise TypeError(f"the Steiner bound needs a mesh; got {m.kind}")
        if int(per_edge) != per_edge or per_edge < 0:
            raise ValueError(f"per_edge must be a non-negative integer; got {per_edge!r}")
        k = int(per_edge)
        self.model, self.per_edge, self.all_free = m, k, bool(all_free)
        V, E, n = m.V, m.edges, len(m.V)
        frac = np.arange(1, k + 1) / (k + 1)
        steiner = (V[E[:, 0]][:, None, :] * (1.0 - frac)[None, :, None]
                   + V[E[:, 1]][:, None, :] * frac[None, :, None]).reshape(-1, 3)
        self.X = np.vstack([V, steiner])
        self.edge_nodes = np.hstack([E, n + np.arange(len(E) * k).reshape(len(E), k)])  # (ne, 2 + k)
        face_nodes = np.hstack([m.F] + [self.edge_nodes[m.face_edges[:, i], 2:] for i in range(3)])
        iu = np.triu_indices(face_nodes.shape[1], 1)
        a, b = face_nodes[:, iu[0]].ravel(), face_nodes[:, iu[1]].ravel()
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        key = np.unique(lo * len(self.X) + hi)
        self.rows, self.cols = key // len(self.X), key % len(self.X)
        self.weights = np.linalg.norm(self.X[self.rows] - self.X[self.cols], axis=1)

    @property
    def spacing(self) -> float:
        """Mean distance between neighbouring nodes along an edge (m)."""
        return self.model.mean_edge / (self.per_edge + 1)

    def candidates(self, x: np.ndarray) -> np.ndarray:
        """Nodes a free move from the outside point x may reach (before the visibility test)."""
        if self.all_free:
            return np.arange(len(self.X))
        m = self.model
        side = np.einsum("mi,mi->m", m.face_normals, x - m.T[:, 0]) > 0.0
        s = side[m.edge_faces]
        silhouette = s[:, 0] != s[:, 1]
        return np.unique(self.edge_nodes[silhouette].ravel())

    def visible(self, x: np.ndarray) -> np.ndarray:
        """Nodes reached from x by a straight move that crosses no face."""
        c = self.candidates(x)
        if len(c) == 0:
            return c
        blocked = self.model.triangles.blocked_from(x, self.X[c], ARRIVAL)
        return c[~blocked]

    def __call__(self, origin, insertion) -> Bound:
        """The shortest graph path from ``origin`` to ``insertion`` (both outside the solid).

        Returns a Bound with length inf when no graph path exists.
        """
        O = np.asarray(origin, dtype=np.float64).reshape(3)
        I = np.asarray(insertion, dtype=np.float64).reshape(3)
        for name, x in (("origin", O), ("insertion", I)):
            if self.model.depth(x[None])[0] > 0.0:
                raise ValueError(f"the {name} must lie outside the solid; got {x.tolist()}")
        if len(segment_crossings(O, I, self.model.T, margin=1e-9)) == 0:
            return Bound(float(np.linalg.norm(I - O)), np.array([O, I]), True)
        N = len(self.X)
        vo, vi = self.visible(O), self.visible(I)
        rows = np.concatenate([self.rows, np.full(len(vo), N), vi])
        cols = np.concatenate([self.cols, vo, np.full(len(vi), N + 1)])
        w = np.concatenate([self.weights, np.linalg.norm(self.X[vo] - O, axis=1),
                            np.linalg.norm(self.X[vi] - I, axis=1)])
        w = np.maximum(w, 1e-300)  # scipy drops explicit zeros: keep coincident nodes connected
        graph = csr_matrix((w, (rows, cols)), shape=(N + 2, N + 2))
        dist, pred = dijkstra(graph, directed=False, indices=N, return_predecessors=True)
        if not np.isfinite(dist[N + 1]):
            return Bound(np.inf, np.array([O, I]), False)
        chain, j = [], N + 1
        while j != N:
            chain.append(j)
            j = pred[j]
        chain.append(N)
        X = np.vstack([self.X, O, I])
        path = X[chain[::-1]]
        return Bound(polyline_length(path), path, False)


def circumscribed_mesh(V, F, radii, centre=(0.0, 0.0, 0.0), rotation=None) -> MeshModel:
    """A mesh inscribed in an ellipsoid, scaled about the centre until every face lies outside it.

    In the scaled frame y = diag(1/r) R^T (x - c) the ellipsoid is the unit
    sphere and each face stays a triangle, so the smallest scaled radius
    over a face is its exact distance from the origin; scaling by the
    inverse of the smallest over all faces puts the whole mesh on or
    outside the ellipsoid.
    """
    V = np.asarray(V, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    c = np.asarray(centre, dtype=np.float64)
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    Y = (V - c) @ R / r
    closest = float(triangle_distance(np.zeros((1, 3)), Y[np.asarray(F)])[0])
    return MeshModel(c + (V - c) * (1.0 + 1e-12) / closest, F)


#: A cold solve may exceed the bound by this fraction of it (issue 9: "0 % more than 0.5 % over").
COLD_RTOL = 0.005
#: ...plus this fraction of its own geodesic length: the heat method's geodesic error on the shipped
#: bones (issue 9 §5 asks for <= 1 % against the exact polyhedral geodesic).
HEAT_RTOL = 0.01


def excess(result, bound: float) -> float:
    """Relative excess of an ok result's length over the bound: L / B - 1 (negative: shorter)."""
    return float(result.length) / float(bound) - 1.0


def shortest_allowance(result, bound: float, rtol: float = COLD_RTOL, heat_rtol: float = HEAT_RTOL) -> float:
    """The longest length a correct cold solve may report (m): B (1 + rtol) + heat_rtol * geodesic length."""
    geodesic = float(sum(s.geodesic_length for s in result.segments))
    return float(bound) * (1.0 + rtol) + heat_rtol * geodesic
