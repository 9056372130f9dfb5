"""Point location on a triangle mesh: closest surface point, inside test, segment hits.

Every query is a numba kernel (:mod:`wrapsim.compiled`) over the mesh's plain
arrays and an axis-aligned bounding-box hierarchy (BVH) of its faces, built
once per mesh.  The closest-point query is exact: a depth-first walk of the
hierarchy, nearer child first, skips a box only when it lies farther than the
best distance found so far, and each face is checked with the exact
point-triangle distance (Ericson, *Real-Time Collision Detection*, §5.1.5).
Signs use angle-weighted pseudonormals (Bærentzen & Aanæs 2005), which are
exact for closed oriented meshes.  Segment queries test the faces of the boxes
the segment meets with the Möller-Trumbore ray-triangle test.

Arrays handed to the kernels are read-only C-contiguous float64/int64 and
3-vectors travel as scalars, so each kernel compiles one signature.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import defaults
from ..compiled import frozen, kernel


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


# -- kernels ---------------------------------------------------------------------------------
@kernel
def _dot(a0, a1, a2, b0, b1, b2):
    """a . b summed as numpy's ``einsum("ij,ij->i")`` sums rows of three, (a0 b0 + a2 b2) + a1 b1, so
    the kernels give the same bits as that vectorized form of the same formulas."""
    return (a0 * b0 + a2 * b2) + a1 * b1


@kernel
def _triangle_closest(x0, x1, x2, A, B, C):
    """Closest point to x on triangle (A, B, C) (3-vectors as arrays of 3): (b0, b1, b2, region, dist2).

    Region: 0 interior, 1-3 edge opposite corner (region-1), 4-6 corner (region-4) (Ericson §5.1.5)."""
    ab0, ab1, ab2 = B[0] - A[0], B[1] - A[1], B[2] - A[2]
    ac0, ac1, ac2 = C[0] - A[0], C[1] - A[1], C[2] - A[2]
    ap0, ap1, ap2 = x0 - A[0], x1 - A[1], x2 - A[2]
    d1 = _dot(ab0, ab1, ab2, ap0, ap1, ap2)
    d2 = _dot(ac0, ac1, ac2, ap0, ap1, ap2)
    bp0, bp1, bp2 = x0 - B[0], x1 - B[1], x2 - B[2]
    d3 = _dot(ab0, ab1, ab2, bp0, bp1, bp2)
    d4 = _dot(ac0, ac1, ac2, bp0, bp1, bp2)
    cp0, cp1, cp2 = x0 - C[0], x1 - C[1], x2 - C[2]
    d5 = _dot(ab0, ab1, ab2, cp0, cp1, cp2)
    d6 = _dot(ac0, ac1, ac2, cp0, cp1, cp2)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    if d1 <= 0.0 and d2 <= 0.0:
        b0, b1, b2, region = 1.0, 0.0, 0.0, 4
    elif d3 >= 0.0 and d4 <= d3:
        b0, b1, b2, region = 0.0, 1.0, 0.0, 5
    elif d6 >= 0.0 and d5 <= d6:
        b0, b1, b2, region = 0.0, 0.0, 1.0, 6
    elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        b0, b1, b2, region = 1.0 - v, v, 0.0, 3
    elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        b0, b1, b2, region = 1.0 - w, 0.0, w, 2
    elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        b0, b1, b2, region = 0.0, 1.0 - w, w, 1
    else:
        denom = 1.0 / (va + vb + vc)
        v, w = vb * denom, vc * denom
        b0, b1, b2, region = 1.0 - v - w, v, w, 0
    e0 = b0 * A[0] + b1 * B[0] + b2 * C[0] - x0
    e1 = b0 * A[1] + b1 * B[1] + b2 * C[1] - x1
    e2 = b0 * A[2] + b1 * B[2] + b2 * C[2] - x2
    return b0, b1, b2, region, _dot(e0, e1, e2, e0, e1, e2)


@kernel
def _closest_on_triangles(X, A, B, C):
    """:func:`_triangle_closest` on each row of X, A, B, C: (bary (k, 3), region (k,), dist2 (k,))."""
    k = A.shape[0]
    bary = np.empty((k, 3))
    region = np.empty(k, np.int64)
    dist2 = np.empty(k)
    for i in range(k):
        b0, b1, b2, r, d = _triangle_closest(X[i, 0], X[i, 1], X[i, 2], A[i], B[i], C[i])
        bary[i, 0], bary[i, 1], bary[i, 2] = b0, b1, b2
        region[i], dist2[i] = r, d
    return bary, region, dist2


@kernel
def _build_bvh(V, F, leaf):
    """Median-split AABB hierarchy of the faces (longest axis of the centroids' box).

    Returns (boxes (n, 6): low corner then high corner; nodes (n, 3): first child (the second is
    the next node; -1 at leaves), first position and count in ``order``; order (m,): faces); node 0
    is the root."""
    m = F.shape[0]
    cen = np.empty((m, 3))
    tlo = np.empty((m, 3))
    thi = np.empty((m, 3))
    for f in range(m):
        for j in range(3):
            a, b, c = V[F[f, 0], j], V[F[f, 1], j], V[F[f, 2], j]
            cen[f, j] = (a + b + c) / 3.0
            tlo[f, j] = min(a, min(b, c))
            thi[f, j] = max(a, max(b, c))
    order = np.arange(m)
    cap = 2 * m + 1
    lo = np.empty((cap, 3))
    hi = np.empty((cap, 3))
    child = np.full((cap, 2), -1, np.int64)
    span = np.zeros((cap, 2), np.int64)
    stack = np.empty(cap, np.int64)
    span[0, 0], span[0, 1] = 0, m
    n, top = 1, 1
    stack[0] = 0
    while top > 0:
        top -= 1
        node = stack[top]
        s, c = span[node, 0], span[node, 1]
        clo = np.full(3, np.inf)
        chi = np.full(3, -np.inf)
        for j in range(3):
            lo[node, j], hi[node, j] = np.inf, -np.inf
        for i in range(s, s + c):
            f = order[i]
            for j in range(3):
                lo[node, j] = min(lo[node, j], tlo[f, j])
                hi[node, j] = max(hi[node, j], thi[f, j])
                clo[j] = min(clo[j], cen[f, j])
                chi[j] = max(chi[j], cen[f, j])
        if c <= leaf:
            continue
        axis = int(np.argmax(chi - clo))
        part = order[s:s + c].copy()
        keys = np.empty(c)
        for i in range(c):
            keys[i] = cen[part[i], axis]
        idx = np.argsort(keys, kind="mergesort")
        for i in range(c):
            order[s + i] = part[idx[i]]
        half = c // 2
        for side in range(2):
            child[node, side] = n
            span[n, 0] = s if side == 0 else s + half
            span[n, 1] = half if side == 0 else c - half
            stack[top] = n
            top += 1
            n += 1
    boxes = np.empty((n, 6))
    nodes = np.empty((n, 3), np.int64)
    for i in range(n):
        for j in range(3):
            boxes[i, j], boxes[i, 3 + j] = lo[i, j], hi[i, j]
        nodes[i, 0], nodes[i, 1], nodes[i, 2] = child[i, 0], span[i, 0], span[i, 1]
    return boxes, nodes, order


@kernel
def _box_dist2(boxes, node, x0, x1, x2):
    """Squared distance from x to the box of ``node``."""
    total = 0.0
    for j in range(3):
        x = x0 if j == 0 else (x1 if j == 1 else x2)
        if x < boxes[node, j]:
            total += (boxes[node, j] - x) ** 2
        elif x > boxes[node, 3 + j]:
            total += (x - boxes[node, 3 + j]) ** 2
    return total


@kernel
def _closest(V, F, boxes, nodes, order, x0, x1, x2):
    """Closest face to x: (face, b0, b1, b2, region, dist2, p0, p1, p2), p the closest point.  Exact;
    among faces at the same distance (a shared corner) the one with the nearest centroid wins, then
    the lowest index."""
    stack = np.empty(128, np.int64)  # a median split is balanced: depth <= log2(m) + 1 < 128
    stack[0], top = 0, 1
    best, best_c, bf = np.inf, np.inf, -1
    bb0, bb1, bb2, br = 0.0, 0.0, 0.0, 0
    while top > 0:
        top -= 1
        node = stack[top]
        if _box_dist2(boxes, node, x0, x1, x2) > best:
            continue
        left = nodes[node, 0]
        if left < 0:
            s = nodes[node, 1]
            for i in range(s, s + nodes[node, 2]):
                f = order[i]
                A, B, C = V[F[f, 0]], V[F[f, 1]], V[F[f, 2]]
                b0, b1, b2, r, d = _triangle_closest(x0, x1, x2, A, B, C)
                if d <= best:
                    c = 0.0
                    for j in range(3):
                        x = x0 if j == 0 else (x1 if j == 1 else x2)
                        c += ((A[j] + B[j] + C[j]) / 3.0 - x) ** 2
                    if d < best or c < best_c or (c == best_c and f < bf):
                        best, best_c, bf, bb0, bb1, bb2, br = d, c, f, b0, b1, b2, r
            continue
        right = left + 1
        dl = _box_dist2(boxes, left, x0, x1, x2)
        dr = _box_dist2(boxes, right, x0, x1, x2)
        if dl <= dr:  # the nearer child is popped first
            stack[top], stack[top + 1] = right, left
        else:
            stack[top], stack[top + 1] = left, right
        top += 2
    A, B, C = V[F[bf, 0]], V[F[bf, 1]], V[F[bf, 2]]
    return (bf, bb0, bb1, bb2, br, best, bb0 * A[0] + bb1 * B[0] + bb2 * C[0], bb0 * A[1] + bb1 * B[1] + bb2 * C[1],
            bb0 * A[2] + bb1 * B[2] + bb2 * C[2])


@kernel
def _pseudonormal(F, face_normals, vertex_normals, adjacency, face, region):
    """Angle-weighted pseudonormal of the feature (face, edge or corner) as a 3-tuple."""
    if region == 0:
        return face_normals[face, 0], face_normals[face, 1], face_normals[face, 2]
    if region <= 3:
        other = adjacency[face, region - 1]
        n0 = face_normals[face, 0] + face_normals[other, 0]
        n1 = face_normals[face, 1] + face_normals[other, 1]
        n2 = face_normals[face, 2] + face_normals[other, 2]
        length = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        return n0 / length, n1 / length, n2 / length
    v = F[face, region - 4]
    return vertex_normals[v, 0], vertex_normals[v, 1], vertex_normals[v, 2]


@kernel
def _signed(V, F, boxes, nodes, order, face_normals, vertex_normals, adjacency, x0, x1, x2):
    """Closest point and the sign of x against its feature's pseudonormal:
    (face, b0, b1, b2, region, dist2, p0, p1, p2, sign)."""
    f, b0, b1, b2, r, d, p0, p1, p2 = _closest(V, F, boxes, nodes, order, x0, x1, x2)
    n0, n1, n2 = _pseudonormal(F, face_normals, vertex_normals, adjacency, f, r)
    sign = 1.0 if (x0 - p0) * n0 + (x1 - p1) * n1 + (x2 - p2) * n2 >= 0.0 else -1.0
    return f, b0, b1, b2, r, d, p0, p1, p2, sign


@kernel
def _signed_many(V, F, boxes, nodes, order, face_normals, vertex_normals, adjacency, X):
    """Signed distances (k,) of the points X (k, 3): :func:`_signed` for each."""
    out = np.empty(X.shape[0])
    for k in range(X.shape[0]):
        r = _signed(V, F, boxes, nodes, order, face_normals, vertex_normals, adjacency, X[k, 0], X[k, 1], X[k, 2])
        out[k] = r[9] * np.sqrt(r[5])
    return out


@kernel
def _segment_meets(V, F, f, a0, a1, a2, d0, d1, d2):
    """True when the closed segment a + t d, t in [0, 1], touches face f (Möller-Trumbore)."""
    A, B, C = V[F[f, 0]], V[F[f, 1]], V[F[f, 2]]
    e10, e11, e12 = B[0] - A[0], B[1] - A[1], B[2] - A[2]
    e20, e21, e22 = C[0] - A[0], C[1] - A[1], C[2] - A[2]
    p0, p1, p2 = d1 * e22 - d2 * e21, d2 * e20 - d0 * e22, d0 * e21 - d1 * e20
    det = _dot(e10, e11, e12, p0, p1, p2)
    if det == 0.0:
        return False
    inv = 1.0 / det
    t0, t1, t2 = a0 - A[0], a1 - A[1], a2 - A[2]
    u = _dot(t0, t1, t2, p0, p1, p2) * inv
    q0, q1, q2 = t1 * e12 - t2 * e11, t2 * e10 - t0 * e12, t0 * e11 - t1 * e10
    v = (q0 * d0 + q1 * d1 + q2 * d2) * inv
    t = _dot(e20, e21, e22, q0, q1, q2) * inv
    return u >= 0.0 and v >= 0.0 and u + v <= 1.0 and t >= 0.0 and t <= 1.0


@kernel
def _box_meets(boxes, node, pad, a0, a1, a2, d0, d1, d2):
    """True when the segment meets the box of ``node`` grown by ``pad`` on every side (slab test)."""
    tmin, tmax = 0.0, 1.0
    for j in range(3):
        a = a0 if j == 0 else (a1 if j == 1 else a2)
        d = d0 if j == 0 else (d1 if j == 1 else d2)
        low, high = boxes[node, j] - pad, boxes[node, 3 + j] + pad
        if d == 0.0:
            if a < low or a > high:
                return False
        else:
            s, t = (low - a) / d, (high - a) / d
            if s > t:
                s, t = t, s
            tmin, tmax = max(tmin, s), min(tmax, t)
            if tmin > tmax:
                return False
    return True


@kernel
def _crossings(V, F, boxes, nodes, order, pad, a0, a1, a2, d0, d1, d2):
    """Every face the closed segment a + t d touches, ascending."""
    out = np.empty(F.shape[0], np.int64)
    count = 0
    stack = np.empty(128, np.int64)  # a median split is balanced: depth <= log2(m) + 1 < 128
    stack[0], top = 0, 1
    while top > 0:
        top -= 1
        node = stack[top]
        if not _box_meets(boxes, node, pad, a0, a1, a2, d0, d1, d2):
            continue
        if nodes[node, 0] < 0:
            s = nodes[node, 1]
            for i in range(s, s + nodes[node, 2]):
                if _segment_meets(V, F, order[i], a0, a1, a2, d0, d1, d2):
                    out[count] = order[i]
                    count += 1
            continue
        stack[top], stack[top + 1] = nodes[node, 0] + 1, nodes[node, 0]
        top += 2
    return np.sort(out[:count])


@kernel
def _lowest_hit(V, F, boxes, nodes, order, pad, a0, a1, a2, d0, d1, d2):
    """The lowest-numbered face the closed segment a + t d touches, or -1 (the first of
    :func:`_crossings`, without collecting the others)."""
    best = -1
    stack = np.empty(128, np.int64)  # a median split is balanced: depth <= log2(m) + 1 < 128
    stack[0], top = 0, 1
    while top > 0:
        top -= 1
        node = stack[top]
        if not _box_meets(boxes, node, pad, a0, a1, a2, d0, d1, d2):
            continue
        if nodes[node, 0] < 0:
            s = nodes[node, 1]
            for i in range(s, s + nodes[node, 2]):
                f = order[i]
                if (best < 0 or f < best) and _segment_meets(V, F, f, a0, a1, a2, d0, d1, d2):
                    best = f
            continue
        stack[top], stack[top + 1] = nodes[node, 0] + 1, nodes[node, 0]
        top += 2
    return best


@kernel
def segment_hit_kernel(V, F, boxes, nodes, order, pad, around_start, around, near, a0, a1, a2, b0, b1, b2):
    """:meth:`PointLocator.segment_hit_face` of segment a-b with ``first_try`` the faces around face
    ``near`` (none when ``near`` < 0)."""
    d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
    if np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) == 0.0:
        return -1
    if near >= 0:
        for i in range(around_start[near], around_start[near + 1]):
            if _segment_meets(V, F, around[i], a0, a1, a2, d0, d1, d2):
                return around[i]
    return _lowest_hit(V, F, boxes, nodes, order, pad, a0, a1, a2, d0, d1, d2)


@kernel
def _hit_mask(V, F, faces, a0, a1, a2, d0, d1, d2):
    """For each of ``faces``: does the closed segment touch it."""
    out = np.empty(faces.shape[0], np.bool_)
    for i in range(faces.shape[0]):
        out[i] = _segment_meets(V, F, faces[i], a0, a1, a2, d0, d1, d2)
    return out


@kernel
def _first_hit(V, F, faces, a0, a1, a2, d0, d1, d2):
    """The first of ``faces`` the closed segment touches, or -1."""
    for i in range(faces.shape[0]):
        if _segment_meets(V, F, faces[i], a0, a1, a2, d0, d1, d2):
            return faces[i]
    return -1


@kernel
def _faces_around_all(F, vertex_faces, vertex_start):
    """For every face, the sorted distinct faces sharing a corner with it, CSR: (start (m+1,), faces)."""
    m = F.shape[0]
    start = np.zeros(m + 1, np.int64)
    total = 0
    for f in range(m):
        for j in range(3):
            v = F[f, j]
            total += vertex_start[v + 1] - vertex_start[v]
    flat = np.empty(total, np.int64)
    count = 0
    for f in range(m):
        first = count
        for j in range(3):
            v = F[f, j]
            for i in range(vertex_start[v], vertex_start[v + 1]):
                flat[count] = vertex_faces[i]
                count += 1
        row = np.sort(flat[first:count])
        kept = 0
        for i in range(row.shape[0]):
            if i == 0 or row[i] != row[i - 1]:
                flat[first + kept] = row[i]
                kept += 1
        count = first + kept
        start[f + 1] = count
    return start, flat[:count].copy()


# -- Python interface ------------------------------------------------------------------------
def closest_on_triangles(x: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest point to ``x`` on each triangle (A, B, C).

    Parameters
    ----------
    x : (3,) or (k, 3) float
        Query point, or one per triangle.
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
    A = frozen(A, np.float64)
    X = frozen(np.broadcast_to(np.asarray(x, dtype=np.float64), A.shape), np.float64)
    return _closest_on_triangles(X, A, frozen(B, np.float64), frozen(C, np.float64))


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
        self.V, self.F = frozen(V, np.float64), frozen(F, np.int64)
        self.face_normals = frozen(face_normals, np.float64)
        self.vertex_normals = frozen(vertex_normals, np.float64)
        self.face_adjacency = frozen(face_adjacency, np.int64)
        self._bvh = tuple(frozen(a, a.dtype) for a in _build_bvh(self.V, self.F, int(defaults.LOCATE_LEAF_FACES)))
        extent = float(np.max(self.V.max(axis=0) - self.V.min(axis=0))) if len(self.V) else 0.0
        self._pad = defaults.LOCATE_BOX_PAD_RTOL * extent
        # Faces around each vertex, CSR-style: vertex_faces[vertex_start[v]:vertex_start[v + 1]].
        order = np.argsort(self.F.ravel(), kind="stable")
        self.vertex_faces = frozen(order // 3, np.int64)
        self.vertex_start = frozen(np.concatenate([[0], np.cumsum(np.bincount(self.F.ravel(),
                                                                            minlength=len(self.V)))]), np.int64)
        start, flat = _faces_around_all(self.F, self.vertex_faces, self.vertex_start)
        self.around_start, self.around = frozen(start, np.int64), frozen(flat, np.int64)
        self._around_start = start.tolist()

    def faces_around(self, face: int) -> np.ndarray:
        """The faces that share a corner with ``face`` (itself included), ascending (read-only)."""
        return self.around[self._around_start[face]:self._around_start[face + 1]]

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
        f, b0, b1, b2, region, d2, p0, p1, p2 = _closest(self.V, self.F, *self._bvh, float(x[0]), float(x[1]),
                                                         float(x[2]))
        return SurfacePoint(f, np.array((b0, b1, b2)), np.array((p0, p1, p2))), float(np.sqrt(d2)), region

    def pseudonormal(self, face: int, region: int) -> np.ndarray:
        """Angle-weighted pseudonormal of the closest feature (face, edge or corner)."""
        return np.array(_pseudonormal(self.F, self.face_normals, self.vertex_normals, self.face_adjacency,
                                      face, region))

    def signed_distance(self, x: np.ndarray) -> tuple[float, SurfacePoint]:
        """Distance to the surface, negative inside, and the closest point."""
        f, b0, b1, b2, _, d2, p0, p1, p2, sign = _signed(self.V, self.F, *self._bvh, self.face_normals,
                                                         self.vertex_normals, self.face_adjacency, float(x[0]),
                                                         float(x[1]), float(x[2]))
        return sign * float(np.sqrt(d2)), SurfacePoint(f, np.array((b0, b1, b2)), np.array((p0, p1, p2)))

    def signed_distances(self, X: np.ndarray) -> np.ndarray:
        """Distances (k,) of the points X (k, 3) to the surface, negative inside (as :meth:`signed_distance`)."""
        return _signed_many(self.V, self.F, *self._bvh, self.face_normals, self.vertex_normals, self.face_adjacency,
                            np.ascontiguousarray(X, dtype=np.float64))

    def segment_hits(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the closed segment a-b touches the surface."""
        return self.segment_hit_face(a, b) >= 0

    def segment_hit_face(self, a: np.ndarray, b: np.ndarray, first_try=None) -> int:
        """A face the closed segment a-b touches, or -1 (Möller-Trumbore).

        ``first_try`` (faces) are tested first, in order, e.g. the faces the
        segment hit at the previous step; only if none is hit is the whole
        mesh searched, and the lowest-numbered face hit is returned.
        """
        d = b - a
        if float(np.sqrt(d @ d)) == 0.0:
            return -1
        if first_try is not None:
            hit = self._hits(a, d, first_try)
            if hit >= 0:
                return hit
        return int(_lowest_hit(self.V, self.F, *self._bvh, self._pad, float(a[0]), float(a[1]), float(a[2]),
                               float(d[0]), float(d[1]), float(d[2])))

    @property
    def bvh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(boxes, nodes, order, pad): the face hierarchy and the box padding, as the kernels take them."""
        return (*self._bvh, self._pad)

    def segment_crossings(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Every face the closed segment a-b touches, (k,) int64, ascending."""
        d = b - a
        if float(np.sqrt(d @ d)) == 0.0:
            return np.zeros(0, np.int64)
        return _crossings(self.V, self.F, *self._bvh, self._pad, float(a[0]), float(a[1]),
                          float(a[2]), float(d[0]), float(d[1]), float(d[2]))

    def _hits(self, a: np.ndarray, d: np.ndarray, faces) -> int:
        """The first of ``faces`` the segment a + t d, t in [0, 1], touches, or -1."""
        return int(_first_hit(self.V, self.F, frozen(faces, np.int64), float(a[0]), float(a[1]), float(a[2]),
                              float(d[0]), float(d[1]), float(d[2])))

    def _hit_faces(self, a: np.ndarray, d: np.ndarray, faces: np.ndarray) -> np.ndarray:
        """Those of ``faces`` (in their order) the segment a + t d, t in [0, 1], touches."""
        faces = frozen(faces, np.int64)
        return faces[_hit_mask(self.V, self.F, faces, float(a[0]), float(a[1]), float(a[2]), float(d[0]),
                               float(d[1]), float(d[2]))]
