"""Point location on a triangle mesh: closest surface point, inside test, segment hits.

The closest-point query is exact: a k-d tree over face centroids proposes
candidates, and every face whose bounding sphere could hold a closer point is
checked with the exact point-triangle distance (Ericson, *Real-Time Collision
Detection*, §5.1.5).  Signs use angle-weighted pseudonormals (Bærentzen &
Aanæs 2005), which are exact for closed oriented meshes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from .. import defaults


class SurfacePoint(NamedTuple):
    """A point on a mesh: face index and barycentric coordinates, plus its position.

    Attributes
    ----------
    face : int
        Index of the face holding the point.
    bary : (3,) float
        Barycentric coordinates with respect to the face's corners, summing to 1.
    xyz : (3,) float
        Position in metres.
    """

    face: int
    bary: np.ndarray
    xyz: np.ndarray


def closest_on_triangles(x: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest point to ``x`` on each triangle (A, B, C).

    Parameters
    ----------
    x : (3,) float
        Query point.
    A, B, C : (k, 3) float
        Triangle corners.

    Returns
    -------
    bary : (k, 3) float
        Barycentric coordinates of the closest points.
    region : (k,) int
        0 interior, 1-3 edge opposite corner (region-1), 4-6 corner (region-4).
    dist2 : (k,) float
        Squared distances.
    """
    ab, ac, ap = B - A, C - A, x - A
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp = x - B
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    cp = x - C
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    k = len(A)
    bary = np.zeros((k, 3))
    region = np.zeros(k, np.int64)
    done = np.zeros(k, bool)

    def assign(mask, b, r):
        sel = mask & ~done
        bary[sel] = b[sel] if np.ndim(b) == 2 else b
        region[sel] = r
        done[sel] = True

    with np.errstate(divide="ignore", invalid="ignore"):
        assign((d1 <= 0) & (d2 <= 0), np.array([1.0, 0, 0]), 4)
        assign((d3 >= 0) & (d4 <= d3), np.array([0, 1.0, 0]), 5)
        assign((d6 >= 0) & (d5 <= d6), np.array([0, 0, 1.0]), 6)
        v = d1 / (d1 - d3)
        assign((vc <= 0) & (d1 >= 0) & (d3 <= 0), np.stack([1 - v, v, 0 * v], 1), 3)
        w = d2 / (d2 - d6)
        assign((vb <= 0) & (d2 >= 0) & (d6 <= 0), np.stack([1 - w, 0 * w, w], 1), 2)
        w2 = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        assign((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0), np.stack([0 * w2, 1 - w2, w2], 1), 1)
        denom = 1.0 / (va + vb + vc)
        vv, ww = vb * denom, vc * denom
        assign(np.ones(k, bool), np.stack([1 - vv - ww, vv, ww], 1), 0)
    P = bary[:, :1] * A + bary[:, 1:2] * B + bary[:, 2:] * C
    return bary, region, np.einsum("ij,ij->i", P - x, P - x)


class PointLocator:
    """Closest-point and inside/outside queries on a closed oriented mesh.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    face_normals : (m, 3) float64
    vertex_normals : (n, 3) float64
        Angle-weighted vertex normals (pseudonormals at corners).
    face_adjacency : (m, 3) int64
        Face across the edge opposite each corner.
    """

    def __init__(self, V, F, face_normals, vertex_normals, face_adjacency):
        self.V, self.F = V, F
        self.face_normals = face_normals
        self.vertex_normals = vertex_normals
        self.face_adjacency = face_adjacency
        tri = V[F]
        self.centroids = tri.mean(axis=1)
        self.radii = np.linalg.norm(tri - self.centroids[:, None], axis=2).max(axis=1)
        self.max_radius = float(self.radii.max())
        self.tree = cKDTree(self.centroids)
        # Faces around each vertex, CSR-style: vertex_faces[vertex_start[v]:vertex_start[v + 1]].
        order = np.argsort(F.ravel(), kind="stable")
        self.vertex_faces = (order // 3).astype(np.int64)
        self.vertex_start = np.concatenate([[0], np.cumsum(np.bincount(F.ravel(), minlength=len(V)))])

    def faces_around(self, face: int) -> np.ndarray:
        """The faces that share a corner with ``face`` (itself included)."""
        s = self.vertex_start
        return np.unique(np.concatenate([self.vertex_faces[s[v]:s[v + 1]] for v in self.F[face]]))

    def closest(self, x: np.ndarray) -> tuple[SurfacePoint, float, int]:
        """Closest surface point to ``x``, its distance and the feature region.

        Returns
        -------
        point : SurfacePoint
        distance : float
            Unsigned distance from ``x`` to the surface.
        region : int
            As in :func:`closest_on_triangles`.
        """
        k = min(defaults.LOCATE_CANDIDATES, len(self.F))
        dk, cand = self.tree.query(x, k=k)
        cand, dk = np.atleast_1d(cand), np.atleast_1d(dk)
        bary, region, d2 = closest_on_triangles(x, *(self.V[self.F[cand]].transpose(1, 0, 2)))
        best = float(np.sqrt(d2.min()))
        # Faces not among the k candidates have centroids at least dk[-1] away, so none can be
        # closer than dk[-1] - max_radius; otherwise check every face whose bounding sphere
        # reaches within `best` of x.
        if dk[-1] - self.max_radius <= best and k < len(self.F):
            more = self.tree.query_ball_point(x, best + self.max_radius)
            more = np.setdiff1d(np.asarray(more, dtype=np.int64), cand)
            if len(more):
                more = more[np.linalg.norm(self.centroids[more] - x, axis=1) - self.radii[more] <= best]
            if len(more):
                b2, r2, e2 = closest_on_triangles(x, *(self.V[self.F[more]].transpose(1, 0, 2)))
                cand = np.concatenate([cand, more])
                bary, region, d2 = np.concatenate([bary, b2]), np.concatenate([region, r2]), np.concatenate([d2, e2])
        i = int(np.argmin(d2))
        f = int(cand[i])
        b = bary[i]
        xyz = b @ self.V[self.F[f]]
        return SurfacePoint(f, b, xyz), float(np.sqrt(d2[i])), int(region[i])

    def pseudonormal(self, face: int, region: int) -> np.ndarray:
        """Angle-weighted pseudonormal of the closest feature (face, edge or corner)."""
        if region == 0:
            return self.face_normals[face]
        if region <= 3:
            other = self.face_adjacency[face, region - 1]
            n = self.face_normals[face] + self.face_normals[other]
            return n / np.linalg.norm(n)
        return self.vertex_normals[self.F[face, region - 4]]

    def signed_distance(self, x: np.ndarray) -> tuple[float, SurfacePoint]:
        """Distance to the surface, negative inside, and the closest point."""
        p, d, region = self.closest(x)
        n = self.pseudonormal(p.face, region)
        sign = 1.0 if float((x - p.xyz) @ n) >= 0 else -1.0
        return sign * d, p

    def segment_hits(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the closed segment a-b touches the surface."""
        return self.segment_hit_face(a, b) >= 0

    def segment_hit_face(self, a: np.ndarray, b: np.ndarray, first_try=None) -> int:
        """A face the closed segment a-b touches, or -1 (Möller-Trumbore).

        ``first_try`` (faces) are tested first, e.g. the faces the segment hit
        at the previous step; only if none is hit is the whole mesh searched.
        Candidates come from the k-d tree: sample points every ``2 r`` along
        the segment (r the largest face bounding radius); a face the segment
        crosses has its centroid within ``2 r`` of one of them.
        """
        d = b - a
        length = float(np.sqrt(d @ d))
        if length == 0.0:
            return -1
        if first_try is not None:
            hit = self._hits(a, d, np.asarray(first_try, dtype=np.int64))
            if hit >= 0:
                return hit
        hits = self.segment_crossings(a, b)
        return int(hits[0]) if len(hits) else -1

    def segment_crossings(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Every face the closed segment a-b touches, (k,) int64."""
        d = b - a
        length = float(np.sqrt(d @ d))
        if length == 0.0:
            return np.zeros(0, np.int64)
        spacing = 2.0 * self.max_radius
        count = int(np.ceil(length / spacing)) + 1
        samples = a + np.linspace(0.0, 1.0, count)[:, None] * d
        lists = self.tree.query_ball_point(samples, spacing, return_sorted=False)
        faces = np.unique(np.concatenate([np.asarray(x, dtype=np.int64) for x in lists]))
        return self._hit_faces(a, d, faces) if len(faces) else faces

    def _hits(self, a: np.ndarray, d: np.ndarray, faces: np.ndarray) -> int:
        hit = self._hit_faces(a, d, faces)
        return int(hit[0]) if len(hit) else -1

    def _hit_faces(self, a: np.ndarray, d: np.ndarray, faces: np.ndarray) -> np.ndarray:
        tri = self.V[self.F[faces]]
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = a - tri[:, 0]
            u = np.einsum("ij,ij->i", tv, p) * inv
            q = np.cross(tv, e1)
            v = (q @ d) * inv
            t = np.einsum("ij,ij->i", e2, q) * inv
        hit = (det != 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)
        return faces[hit]
