"""Exact polyhedral geodesics: unfold a strip of faces and pull the string taut.

Two layers, both on plain arrays (``V`` (n, 3) float64, ``F`` (m, 3) int64):

- :func:`strip_geodesic` -- the shortest path between a point of the first and
  a point of the last face of a *strip* (a sequence of edge-adjacent faces),
  staying inside the strip.  The strip is unfolded isometrically into the
  plane, and the funnel ("string pulling") algorithm (Lee & Preparata 1984;
  the "simple stupid funnel" formulation of Mononen 2010) gives the taut
  polyline in the plane; it is mapped back to the surface one point per
  crossed edge.  The length is that of the surface polyline, so it is
  never below the chord.
- :class:`StripGeodesicSolver` -- a locally shortest path between two surface
  points: a strip from a Dijkstra search on the face dual graph (or from a
  guide face sequence), pulled taut, then re-routed around every vertex where
  the path bends with less than pi on its other side (a shortcut exists there:
  the same "flip-out" condition as Sharp & Crane's edge-flip geodesics,
  2020), until no such vertex is left.  Each re-route strictly shortens the
  path, so the loop ends; a path through a saddle vertex (both sides >= pi)
  is kept, as it is locally shortest.

A surface point is ``(face, bary)`` with barycentric coordinates summing to 1.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Sequence

import numpy as np
import scipy.sparse as sp
from ..compiled import kernel

from .. import defaults
from ..checks import points as _points
from ..errors import InputError
from .operators import corner_angles


class StripPath(NamedTuple):
    """A taut path on a triangle mesh.

    Attributes
    ----------
    length : float
        Length of the surface polyline in metres (>= the chord by construction).
    points : (k, 3) float64
        The polyline: first the start point, then one point on each crossed
        edge where the path changes face (a mesh vertex where it turns around
        one), last the end point.  Consecutive points lie in a common face.
    strip : (s,) int64
        The faces the path crosses, in order.
    bend_vertices : (b,) int64
        Mesh vertices the path turns around, in order.
    """

    length: float
    points: np.ndarray
    strip: np.ndarray
    bend_vertices: np.ndarray


# --------------------------------------------------------------------------- checks
def _mesh_arrays(V: Any, F: Any) -> tuple[np.ndarray, np.ndarray]:
    V = _points("vertices", V, min_rows=3)
    try:
        Fa = np.asarray(F)
    except (TypeError, ValueError) as exc:  # pragma: no cover - numpy accepts nearly anything
        raise InputError(f"faces must be an (m, 3) array of integers; got {type(F).__name__}") from exc
    if Fa.ndim != 2 or Fa.shape[1] != 3:
        raise InputError(f"faces must have shape (m, 3); got {Fa.shape}")
    if Fa.dtype.kind not in "iu":
        raise InputError(f"faces must hold integers; got dtype {Fa.dtype}")
    Fa = Fa.astype(np.int64)
    if len(Fa) and (Fa.min() < 0 or Fa.max() >= len(V)):
        bad = np.flatnonzero((Fa < 0).any(1) | (Fa >= len(V)).any(1))[: defaults.MAX_REPORTED]
        raise InputError(f"faces must index vertices 0..{len(V) - 1}; rows {bad.tolist()} do not")
    return V, Fa


def _bary(name: str, value: Any) -> np.ndarray:
    try:
        b = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be (3,) barycentric coordinates; got {value!r}") from exc
    if b.shape != (3,):
        raise InputError(f"{name} must have shape (3,); got {b.shape}")
    tol = defaults.BARY_TOL
    if not np.all(np.isfinite(b)) or np.any(b < -tol) or abs(b.sum() - 1.0) > tol:
        raise InputError(
            f"{name} must be barycentric coordinates (each >= 0, summing to 1), i.e. a point in its face; "
            f"got {b.tolist()}")
    b = np.clip(b, 0.0, None)
    return b / b.sum()


def _face_index(name: str, value: Any, m: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be a face index (int); got {value!r}")
    if not 0 <= int(value) < m:
        raise InputError(f"{name} must be in [0, {m - 1}]; got {value}")
    return int(value)


def _strip_array(strip: Any, F: np.ndarray) -> np.ndarray:
    try:
        s = np.asarray(strip)
    except (TypeError, ValueError) as exc:  # pragma: no cover
        raise InputError(f"strip must be a sequence of face indices; got {strip!r}") from exc
    if s.ndim != 1 or len(s) == 0 or s.dtype.kind not in "iu":
        raise InputError(f"strip must be a non-empty 1-D sequence of face indices; got {strip!r}")
    s = s.astype(np.int64)
    if s.min() < 0 or s.max() >= len(F):
        raise InputError(f"strip faces must be in [0, {len(F) - 1}]; got {s[(s < 0) | (s >= len(F))].tolist()}")
    if len(s) > 1:
        A, B = np.sort(F[s[:-1]], axis=1), np.sort(F[s[1:]], axis=1)
        shared = (A[:, :, None] == B[:, None, :]).any(2).sum(1)
        bad = np.flatnonzero(shared != 2)
        if len(bad):
            i = int(bad[0])
            raise InputError(
                f"strip faces must be edge-adjacent (share 2 vertices) in sequence; faces {int(s[i])} and "
                f"{int(s[i + 1])} at positions {i}, {i + 1} share {int(shared[i])}")
    return s


# --------------------------------------------------------------------------- kernels
@kernel
def _cross2(ax, ay, bx, by):  # pragma: no cover - compiled
    return ax * by - ay * bx


@kernel
def _funnel_kernel(V, F, strip, pb, qb, eps_rel):  # pragma: no cover - compiled
    """Unfold ``strip`` into the plane and pull the string taut (simple stupid funnel).

    Returns the surface polyline (k, 3), its length, and the bend vertices (b,).
    """
    s = strip.shape[0]
    P = np.empty((s, 3, 2))  # 2-D position of each corner of each strip face
    f0 = strip[0]
    a, b, c = F[f0, 0], F[f0, 1], F[f0, 2]
    abx, aby, abz = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
    acx, acy, acz = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
    lab = np.sqrt(abx * abx + aby * aby + abz * abz)
    crx, cry, crz = aby * acz - abz * acy, abz * acx - abx * acz, abx * acy - aby * acx
    P[0, 0, 0], P[0, 0, 1] = 0.0, 0.0
    P[0, 1, 0], P[0, 1, 1] = lab, 0.0
    P[0, 2, 0] = (acx * abx + acy * aby + acz * abz) / lab
    P[0, 2, 1] = np.sqrt(crx * crx + cry * cry + crz * crz) / lab
    # portals: 0 is the start point, s the end point; L/R as seen travelling along the strip
    Lx = np.empty(s + 1)
    Ly = np.empty(s + 1)
    Rx = np.empty(s + 1)
    Ry = np.empty(s + 1)
    Lid = np.full(s + 1, -1, np.int64)
    Rid = np.full(s + 1, -1, np.int64)
    px = pb[0] * P[0, 0, 0] + pb[1] * P[0, 1, 0] + pb[2] * P[0, 2, 0]
    py = pb[0] * P[0, 0, 1] + pb[1] * P[0, 1, 1] + pb[2] * P[0, 2, 1]
    Lx[0], Ly[0], Rx[0], Ry[0] = px, py, px, py
    for i in range(1, s):
        fp, fc = strip[i - 1], strip[i]
        e_k = -1
        u = -1
        w = -1
        for k in range(3):
            v = F[fc, k]
            found = -1
            for j in range(3):
                if F[fp, j] == v:
                    found = j
            if found >= 0:
                P[i, k, 0], P[i, k, 1] = P[i - 1, found, 0], P[i - 1, found, 1]
                if u < 0:
                    u = k
                else:
                    w = k
            else:
                e_k = k
        d_j = 0
        for j in range(3):
            v = F[fp, j]
            if v != F[fc, 0] and v != F[fc, 1] and v != F[fc, 2]:
                d_j = j
        ux, uy = P[i, u, 0], P[i, u, 1]
        wx, wy = P[i, w, 0], P[i, w, 1]
        dx, dy = P[i - 1, d_j, 0], P[i - 1, d_j, 1]
        ex, ey = wx - ux, wy - uy
        le = np.sqrt(ex * ex + ey * ey)
        tx, ty = ex / le, ey / le
        nx, ny = -ty, tx
        if _cross2(ex, ey, dx - ux, dy - uy) > 0.0:
            nx, ny = -nx, -ny
        vu, ve, vw = F[fc, u], F[fc, e_k], F[fc, w]
        uex, uey, uez = V[ve, 0] - V[vu, 0], V[ve, 1] - V[vu, 1], V[ve, 2] - V[vu, 2]
        uwx, uwy, uwz = V[vw, 0] - V[vu, 0], V[vw, 1] - V[vu, 1], V[vw, 2] - V[vu, 2]
        luw = np.sqrt(uwx * uwx + uwy * uwy + uwz * uwz)
        along = (uex * uwx + uey * uwy + uez * uwz) / luw
        cx_, cy_, cz_ = uwy * uez - uwz * uey, uwz * uex - uwx * uez, uwx * uey - uwy * uex
        off = np.sqrt(cx_ * cx_ + cy_ * cy_ + cz_ * cz_) / luw
        P[i, e_k, 0] = ux + along * tx + off * nx
        P[i, e_k, 1] = uy + along * ty + off * ny
        if _cross2(ex, ey, nx, ny) > 0.0:  # the new corner is left of u->w: u is on the left
            Lx[i], Ly[i], Rx[i], Ry[i], Lid[i], Rid[i] = ux, uy, wx, wy, vu, vw
        else:
            Lx[i], Ly[i], Rx[i], Ry[i], Lid[i], Rid[i] = wx, wy, ux, uy, vw, vu
    qx = qb[0] * P[s - 1, 0, 0] + qb[1] * P[s - 1, 1, 0] + qb[2] * P[s - 1, 2, 0]
    qy = qb[0] * P[s - 1, 0, 1] + qb[1] * P[s - 1, 1, 1] + qb[2] * P[s - 1, 2, 1]
    Lx[s], Ly[s], Rx[s], Ry[s], Lid[s], Rid[s] = qx, qy, qx, qy, -2, -2

    eps2 = (eps_rel * lab) ** 2
    # funnel; path points (x, y, portal index, vertex id)
    cap = 2 * s + 4
    hx = np.empty(cap)
    hy = np.empty(cap)
    hi = np.empty(cap, np.int64)
    hv = np.empty(cap, np.int64)
    n_path = 1
    hx[0], hy[0], hi[0], hv[0] = px, py, 0, -1
    apx, apy = px, py
    lx, ly, rx, ry = px, py, px, py
    left_i = 0
    right_i = 0
    left_id = -1
    right_id = -1
    i = 1
    guard = 0
    limit = 4 * (s + 1) * (s + 1) + 16
    # n_path < cap - 1: a degenerate strip can make the funnel cycle between apexes; the buffer
    # (and the final point) must never be overrun (an overrun corrupts the heap).
    while i <= s and guard < limit and n_path < cap - 1:
        guard += 1
        pLx, pLy, pRx, pRy = Lx[i], Ly[i], Rx[i], Ry[i]
        if _cross2(rx - apx, ry - apy, pRx - apx, pRy - apy) >= 0.0:
            if ((apx - rx) ** 2 + (apy - ry) ** 2 <= eps2) or _cross2(lx - apx, ly - apy, pRx - apx, pRy - apy) < 0.0:
                rx, ry, right_i, right_id = pRx, pRy, i, Rid[i]
            else:
                apx, apy = lx, ly
                if (apx - hx[n_path - 1]) ** 2 + (apy - hy[n_path - 1]) ** 2 > eps2:
                    hx[n_path], hy[n_path], hi[n_path], hv[n_path] = apx, apy, left_i, left_id
                    n_path += 1
                rx, ry, right_i, right_id = lx, ly, left_i, left_id
                i = left_i + 1
                continue
        if _cross2(lx - apx, ly - apy, pLx - apx, pLy - apy) <= 0.0:
            if ((apx - lx) ** 2 + (apy - ly) ** 2 <= eps2) or _cross2(rx - apx, ry - apy, pLx - apx, pLy - apy) > 0.0:
                lx, ly, left_i, left_id = pLx, pLy, i, Lid[i]
            else:
                apx, apy = rx, ry
                if (apx - hx[n_path - 1]) ** 2 + (apy - hy[n_path - 1]) ** 2 > eps2:
                    hx[n_path], hy[n_path], hi[n_path], hv[n_path] = apx, apy, right_i, right_id
                    n_path += 1
                lx, ly, left_i, left_id = rx, ry, right_i, right_id
                i = right_i + 1
                continue
        i += 1
    if n_path > 1 and (qx - hx[n_path - 1]) ** 2 + (qy - hy[n_path - 1]) ** 2 <= eps2:
        n_path -= 1
    hx[n_path], hy[n_path], hi[n_path], hv[n_path] = qx, qy, s, -2
    n_path += 1

    # back to the surface: the start, one point per portal, the end
    pts = np.empty((s + 1, 3))
    f_first, f_last = strip[0], strip[s - 1]
    for c3 in range(3):
        pts[0, c3] = pb[0] * V[F[f_first, 0], c3] + pb[1] * V[F[f_first, 1], c3] + pb[2] * V[F[f_first, 2], c3]
    n_pts = 1
    bends = np.empty(n_path, np.int64)
    n_b = 0
    k = 0
    for i in range(1, s):
        while k + 1 < n_path - 1 and hi[k + 1] <= i:
            k += 1
            if hv[k] >= 0:
                bends[n_b] = hv[k]
                n_b += 1
        aid = hv[k]
        x0 = 0.0
        x1 = 0.0
        x2 = 0.0
        if aid >= 0 and (aid == Lid[i] or aid == Rid[i]):
            x0, x1, x2 = V[aid, 0], V[aid, 1], V[aid, 2]
        else:
            ax_, ay_ = hx[k], hy[k]
            dxp, dyp = hx[k + 1] - ax_, hy[k + 1] - ay_
            den = _cross2(dxp, dyp, Lx[i] - Rx[i], Ly[i] - Ry[i])
            t = 0.5
            if den != 0.0:
                t = _cross2(dxp, dyp, ax_ - Rx[i], ay_ - Ry[i]) / den
            if t <= 0.0:
                x0, x1, x2 = V[Rid[i], 0], V[Rid[i], 1], V[Rid[i], 2]
            elif t >= 1.0:
                x0, x1, x2 = V[Lid[i], 0], V[Lid[i], 1], V[Lid[i], 2]
            else:
                r_, l_ = Rid[i], Lid[i]
                x0 = V[r_, 0] + t * (V[l_, 0] - V[r_, 0])
                x1 = V[r_, 1] + t * (V[l_, 1] - V[r_, 1])
                x2 = V[r_, 2] + t * (V[l_, 2] - V[r_, 2])
        if x0 != pts[n_pts - 1, 0] or x1 != pts[n_pts - 1, 1] or x2 != pts[n_pts - 1, 2]:
            pts[n_pts, 0], pts[n_pts, 1], pts[n_pts, 2] = x0, x1, x2
            n_pts += 1
    q0 = qb[0] * V[F[f_last, 0], 0] + qb[1] * V[F[f_last, 1], 0] + qb[2] * V[F[f_last, 2], 0]
    q1 = qb[0] * V[F[f_last, 0], 1] + qb[1] * V[F[f_last, 1], 1] + qb[2] * V[F[f_last, 2], 1]
    q2 = qb[0] * V[F[f_last, 0], 2] + qb[1] * V[F[f_last, 1], 2] + qb[2] * V[F[f_last, 2], 2]
    if n_pts == 1 or q0 != pts[n_pts - 1, 0] or q1 != pts[n_pts - 1, 1] or q2 != pts[n_pts - 1, 2]:
        pts[n_pts, 0], pts[n_pts, 1], pts[n_pts, 2] = q0, q1, q2
        n_pts += 1
    length = 0.0
    for j in range(n_pts - 1):
        d0 = pts[j + 1, 0] - pts[j, 0]
        d1 = pts[j + 1, 1] - pts[j, 1]
        d2 = pts[j + 1, 2] - pts[j, 2]
        length += np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    return length, pts[:n_pts].copy(), bends[:n_b].copy()


def _funnel(V: np.ndarray, F: np.ndarray, strip: np.ndarray, pb: np.ndarray, qb: np.ndarray):
    """Length, polyline and bend vertices of the taut string in ``strip`` (compiled kernel)."""
    return _funnel_kernel(V, F, np.ascontiguousarray(strip, dtype=np.int64), pb, qb, defaults.STRIP_POINT_RTOL)


def strip_geodesic(V: Any, F: Any, strip: Sequence[int], p_bary: Any, q_bary: Any) -> StripPath:
    """Shortest path inside a strip of edge-adjacent faces (unfolding + funnel).

    Parameters
    ----------
    V : (n, 3) array_like of float
        Vertex positions.
    F : (m, 3) array_like of int
        Faces (zero-based vertex indices).
    strip : (s,) sequence of int
        Face indices; consecutive faces share an edge.
    p_bary : (3,) array_like
        Start point, barycentric coordinates in ``strip[0]``.
    q_bary : (3,) array_like
        End point, barycentric coordinates in ``strip[-1]``.

    Returns
    -------
    StripPath
        Length (never below the chord), polyline, strip and bend vertices.

    Raises
    ------
    InputError
        Bad shapes, indices out of range, faces that are not edge-adjacent in
        sequence, barycentric coordinates outside the face.
    """
    V, F = _mesh_arrays(V, F)
    s = _strip_array(strip, F)
    pb = _bary("p_bary", p_bary)
    qb = _bary("q_bary", q_bary)
    length, pts, bends = _funnel(V, F, s, pb, qb)
    return StripPath(length, pts, s, bends)


# --------------------------------------------------------------------------- graph search
@kernel
def bounded_dijkstra(indptr, indices, data, src, src_dist, dst, dst_dist, excess):  # pragma: no cover
    """Multi-source Dijkstra from virtual node S (edges S -> src[k] of length src_dist[k]) that
    also tracks the virtual target T (edges dst[k] -> T of length dst_dist[k]).

    Stops once the settled distance exceeds (1 + excess) * d(S, T): every node x with
    d(S, x) <= (1 + excess) d(S, T) is then settled.  Returns dist, pred (-1 at the sources and
    unsettled nodes), d(S, T) and the node before T.
    """
    n = indptr.shape[0] - 1
    dist = np.full(n, np.inf)
    pred = np.full(n, -1, np.int64)
    done = np.zeros(n, np.bool_)
    off = np.full(n, np.inf)
    for k in range(dst.shape[0]):
        if dst_dist[k] < off[dst[k]]:
            off[dst[k]] = dst_dist[k]
    cap = indices.shape[0] + src.shape[0] + 1
    hd = np.empty(cap)
    hn = np.empty(cap, np.int64)
    size = 0
    for k in range(src.shape[0]):
        u = src[k]
        if src_dist[k] < dist[u]:
            dist[u] = src_dist[k]
    for u in range(n):
        if dist[u] < np.inf:
            # push
            i = size
            size += 1
            hd[i] = dist[u]
            hn[i] = u
            while i > 0:
                parent = (i - 1) // 2
                if hd[parent] <= hd[i]:
                    break
                hd[parent], hd[i] = hd[i], hd[parent]
                hn[parent], hn[i] = hn[i], hn[parent]
                i = parent
    best = np.inf
    best_node = -1
    while size > 0:
        d = hd[0]
        u = hn[0]
        size -= 1
        hd[0] = hd[size]
        hn[0] = hn[size]
        i = 0
        while True:
            l = 2 * i + 1
            if l >= size:
                break
            c = l
            if l + 1 < size and hd[l + 1] < hd[l]:
                c = l + 1
            if hd[i] <= hd[c]:
                break
            hd[c], hd[i] = hd[i], hd[c]
            hn[c], hn[i] = hn[i], hn[c]
            i = c
        if done[u] or d > dist[u]:
            continue
        if d > (1.0 + excess) * best:
            break
        done[u] = True
        if d + off[u] < best:
            best = d + off[u]
            best_node = u
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            nd = d + data[e]
            if nd < dist[v]:
                dist[v] = nd
                pred[v] = u
                i = size
                size += 1
                hd[i] = nd
                hn[i] = v
                while i > 0:
                    parent = (i - 1) // 2
                    if hd[parent] <= hd[i]:
                        break
                    hd[parent], hd[i] = hd[i], hd[parent]
                    hn[parent], hn[i] = hn[i], hn[parent]
                    i = parent
    for u in range(n):
        if not done[u]:
            dist[u] = np.inf
            pred[u] = -1
    return dist, pred, best, best_node


# --------------------------------------------------------------------------- solver
class StripGeodesicSolver:
    """Locally shortest polyhedral geodesics between surface points of one mesh.

    Holds what does not depend on the endpoints (face adjacency, the dual
    graph, vertex angle sums); :meth:`shortest` answers a query.

    Parameters
    ----------
    V : (n, 3) array_like of float
    F : (m, 3) array_like of int
        A closed, consistently oriented, edge-manifold mesh.
    face_adjacency : (m, 3) array_like of int, optional
        Face across the edge opposite each corner (``Surface.face_adjacency``);
        computed when omitted.
    """

    def __init__(self, V: Any, F: Any, face_adjacency: Any = None):
        V, F = _mesh_arrays(V, F)
        self.V, self.F = V, F
        m = len(F)
        if face_adjacency is None:
            face_adjacency = _face_adjacency(F)
        adj = np.asarray(face_adjacency)
        if adj.shape != F.shape or adj.dtype.kind not in "iu" or adj.min() < 0 or adj.max() >= m:
            raise InputError(f"face_adjacency must be an (m, 3) array of face indices with m = {m}; "
                             f"got shape {adj.shape}")
        self.adjacency = adj.astype(np.int64)
        self.angles = corner_angles(V, F)
        self.angle_sum = np.bincount(F.ravel(), self.angles.ravel(), minlength=len(V))
        c = V[F].mean(axis=1)
        self.centroids = c
        rows = np.repeat(np.arange(m), 3)
        cols = self.adjacency.ravel()
        w = np.linalg.norm(c[rows] - c[cols], axis=1)
        dual = sp.csr_matrix((np.maximum(w, 1e-300), (rows, cols)), shape=(m, m))
        dual.sort_indices()
        self._indptr = dual.indptr.astype(np.int64)
        self._indices = dual.indices.astype(np.int64)
        self._data = dual.data.astype(np.float64)
        self._Fl = F.tolist()
        self._Vl = V.tolist()
        # vertex graph over the mesh edges, and the face holding each directed edge
        e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
        fid = np.tile(np.arange(m), 3)
        self._directed_face = dict(zip(map(tuple, e.tolist()), fid.tolist()))
        vg = sp.csr_matrix((np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1), (e[:, 0], e[:, 1])),
                           shape=(len(V), len(V)))
        vg = ((vg + vg.T) * 0.5).tocsr()
        vg.sort_indices()
        self._vptr = vg.indptr.astype(np.int64)
        self._vidx = vg.indices.astype(np.int64)
        self._vlen = vg.data.astype(np.float64)
        self._adjl = self.adjacency.tolist()
        self._angl = self.angles.tolist()
        order = np.argsort(F.ravel(), kind="stable")
        self.vertex_faces = (order // 3).astype(np.int64)
        self.vertex_start = np.concatenate([[0], np.cumsum(np.bincount(F.ravel(), minlength=len(V)))])

    # -- helpers ------------------------------------------------------------------
    def _star(self, v: int) -> np.ndarray:
        return self.vertex_faces[self.vertex_start[v]:self.vertex_start[v + 1]]

    def _carriers(self, face: int, bary: np.ndarray) -> tuple[dict, np.ndarray]:
        """The point as {vertex: weight} and every face holding it."""
        tol = defaults.BARY_TOL
        w = {int(self.F[face, k]): float(bary[k]) for k in range(3) if bary[k] > tol}
        verts = list(w)
        if len(verts) == 3:
            return w, np.array([face])
        if len(verts) == 1:
            return w, self._star(verts[0]).copy()
        a, b = verts
        both = set(self._star(a).tolist()).intersection(self._star(b).tolist())
        return w, np.array(sorted(both), np.int64)

    def _bary_in(self, face: int, w: dict) -> np.ndarray:
        f = self.F[face]
        b = np.array([w.get(int(f[k]), 0.0) for k in range(3)])
        return b / b.sum()

    def _check_point(self, name: str, point: Any) -> tuple[int, np.ndarray]:
        try:
            face, bary = point
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name} must be (face, bary); got {point!r}") from exc
        return _face_index(f"{name} face", face, len(self.F)), _bary(f"{name} bary", bary)

    def _dual_path(self, sources: np.ndarray, targets: np.ndarray) -> list[int]:
        """Faces of a shortest dual-graph path from any of ``sources`` to any of ``targets``."""
        src = np.asarray(sources, np.int64)
        dst = np.asarray(targets, np.int64)
        _, pred, _, last = bounded_dijkstra(self._indptr, self._indices, self._data, src, np.zeros(len(src)),
                                            dst, np.zeros(len(dst)), 0.0)
        if last < 0:
            raise InputError(f"no surface path joins faces {src.tolist()} and {dst.tolist()}: they lie on "
                             "different connected components of the mesh")
        path = [int(last)]
        while pred[path[-1]] >= 0:
            path.append(int(pred[path[-1]]))
        return path[::-1]

    def _connect(self, strip: list[int]) -> list[int]:
        """Fill gaps between consecutive faces that are not edge-adjacent."""
        out = [strip[0]]
        for f in strip[1:]:
            g = out[-1]
            if f == g:
                continue
            if f in self._adjl[g]:
                out.append(f)
                continue
            c = self.centroids
            bridge = self._dual_path(np.array([g]), np.array([f]))
            out.extend(bridge[1:])
        return out

    @staticmethod
    def _without_loops(strip: list[int]) -> list[int]:
        out: list[int] = []
        seen: dict[int, int] = {}
        for f in strip:
            if f in seen:
                k = seen[f]
                for g in out[k + 1:]:
                    del seen[g]
                del out[k + 1:]
            else:
                seen[f] = len(out)
                out.append(f)
        return out

    def _trim(self, strip: list[int], ws: dict, wt: dict) -> list[int]:
        """Start at the last face holding the start point, end at the first holding the end point."""
        vs, vt = set(ws), set(wt)
        Fl = self._Fl
        first = 0
        for i, f in enumerate(strip):
            if vs.issubset(Fl[f]):
                first = i
        strip = strip[first:]
        last = len(strip) - 1
        for i in range(len(strip) - 1, -1, -1):
            if vt.issubset(Fl[strip[i]]):
                last = i
        return strip[:last + 1]

    def _wedge_angle(self, v: int, x, y) -> float:
        """Angle at vertex v between the directions to points x and y (< pi: inside one face)."""
        o = self._Vl[v]
        ax, ay, az = x[0] - o[0], x[1] - o[1], x[2] - o[2]
        bx, by, bz = y[0] - o[0], y[1] - o[1], y[2] - o[2]
        na = math.sqrt(ax * ax + ay * ay + az * az)
        nb = math.sqrt(bx * bx + by * by + bz * bz)
        if na == 0.0 or nb == 0.0:
            return 0.0
        return math.acos(min(1.0, max(-1.0, (ax * bx + ay * by + az * bz) / (na * nb))))

    def _corner(self, f: int, v: int) -> float:
        return self._angl[f][self._Fl[f].index(v)]

    def _reroute(self, strip: list[int], pts: np.ndarray, bends: np.ndarray) -> list[int] | None:
        """The strip re-routed around the bend vertex with the smallest other-side angle, or None."""
        F = self._Fl
        best = None
        for v in bends.tolist():
            inside = [i for i, f in enumerate(strip) if v in F[f]]
            # the run(s) of consecutive strip faces around v
            runs, start = [], inside[0]
            for a_, b_ in zip(inside, inside[1:] + [None]):
                if b_ != a_ + 1:
                    runs.append((start, a_))
                    start = b_
            j = int(np.flatnonzero(np.all(pts == self.V[v], axis=1))[0])
            if j == 0 or j == len(pts) - 1:
                continue
            prev, nxt = pts[j - 1].tolist(), pts[j + 1].tolist()
            for a, b in runs:
                if a == b:
                    continue
                fa, fb = strip[a], strip[b]
                e_in = [x for x in F[fa] if x != v and x in F[strip[a + 1]]][0]
                e_out = [x for x in F[fb] if x != v and x in F[strip[b - 1]]][0]
                beta = (self._wedge_angle(v, prev, self._Vl[e_in]) + self._wedge_angle(v, self._Vl[e_out], nxt)
                        + sum(self._corner(strip[i], v) for i in range(a + 1, b)))
                other = self.angle_sum[v] - beta
                if other < math.pi - defaults.STRIP_ANGLE_TOL and (best is None or other < best[0]):
                    best = (other, v, a, b, e_in)
        if best is None:
            return None
        _, v, a, b, e_in = best
        fan = self._fan(v, strip[a], e_in, strip[b])
        if fan is None:  # pragma: no cover - a closed manifold's star is a cycle
            return None
        return strip[:a + 1] + fan + strip[b:]

    def _fan(self, v: int, start: int, came: int, stop: int) -> list[int] | None:
        """Faces strictly between ``start`` and ``stop`` walking around vertex ``v`` from
        ``start`` away from its edge (v, came)."""
        F = self._Fl
        fan, f = [], start
        for _ in range(len(self._star(v)) + 1):
            fv = F[f]
            other_corner = [x for x in fv if x != v and x != came][0]
            nxt_face = self._adjl[f][fv.index(came)]  # across the edge (v, other_corner)
            came, f = other_corner, nxt_face
            if f == stop:
                return fan
            fan.append(f)
        return None

    def _edge_path_strips(self, ws: dict, wt: dict, fs: int, ft: int) -> list[list[int]]:
        """Two strips along a shortest path over mesh edges: the faces on its left, on its right."""
        V = self.V
        xs = sum(w * V[v] for v, w in ws.items())
        xt = sum(w * V[v] for v, w in wt.items())
        src = np.array(self._Fl[fs], np.int64)
        dst = np.array(self._Fl[ft], np.int64)
        _, pred, _, last = bounded_dijkstra(self._vptr, self._vidx, self._vlen, src,
                                            np.linalg.norm(V[src] - xs, axis=1), dst,
                                            np.linalg.norm(V[dst] - xt, axis=1), 0.0)
        if last < 0:
            return []
        path = [int(last)]
        while pred[path[-1]] >= 0:
            path.append(int(pred[path[-1]]))
        path.reverse()
        if len(path) < 2:
            return []
        out = []
        for side in (0, 1):
            faces = [self._directed_face.get((u, w) if side == 0 else (w, u)) for u, w in zip(path, path[1:])]
            if None in faces:  # faces not consistently oriented: no left/right
                continue
            strip = [fs]
            prev = None
            for i, f in enumerate(faces):
                if prev is not None and f != prev:
                    fan = self._fan(path[i], prev, path[i - 1], f)
                    if fan is None:  # pragma: no cover
                        break
                    strip.extend(fan)
                strip.append(f)
                prev = f
            strip.append(ft)
            out.append(self._connect(strip))
        return out

    # -- the query ---------------------------------------------------------------
    def shortest(self, source: Any, target: Any, guide: Sequence[int] | None = None) -> StripPath:
        """A locally shortest surface path from ``source`` to ``target``.

        Parameters
        ----------
        source, target : (int, (3,) array_like)
            Surface points as (face, barycentric coordinates).
        guide : sequence of int, optional
            Faces an approximate path crosses, in order (e.g. from a traced
            heat-method geodesic); gaps between non-adjacent faces are filled.
            Without it the strip comes from a Dijkstra search on the dual graph.

        Returns
        -------
        StripPath
            Exact length of a polyline on the surface, >= the chord.
        """
        fs, bs = self._check_point("source", source)
        ft, bt = self._check_point("target", target)
        g = None if guide is None else _strip_array_loose(guide, len(self.F))
        ws, src = self._carriers(fs, bs)
        wt, dst = self._carriers(ft, bt)
        common = set(src.tolist()).intersection(dst.tolist())
        if common:
            f = min(common)
            return StripPath(*_funnel(self.V, self.F, np.array([f]), self._bary_in(f, ws), self._bary_in(f, wt))[:2],
                             np.array([f]), np.zeros(0, np.int64))
        if g is not None:
            starts = [self._connect([fs] + g + [ft])]
        else:
            starts = [self._dual_path(src, dst)] + self._edge_path_strips(ws, wt, fs, ft)
        best = None
        for strip in starts:
            path = self._pull(strip, ws, wt)
            if best is None or path.length < best.length:
                best = path
        return best

    def _pull(self, strip: list[int], ws: dict, wt: dict) -> StripPath:
        """Pull the string taut in ``strip`` and re-route it until no bend vertex has a shortcut."""
        strip = self._trim(self._without_loops(strip), ws, wt)
        best = None
        for _ in range(defaults.STRIP_MAX_REROUTES):
            arr = np.array(strip, np.int64)
            length, pts, bends = _funnel(self.V, self.F, arr, self._bary_in(strip[0], ws), self._bary_in(strip[-1], wt))
            if best is not None and length >= best.length:
                break
            best = StripPath(length, pts, arr, bends)
            new = self._reroute(strip, pts, bends)
            if new is None:
                break
            strip = self._trim(self._without_loops(new), ws, wt)
        return best


def polyhedral_geodesic(V: Any, F: Any, source: Any, target: Any, guide: Sequence[int] | None = None) -> StripPath:
    """One-shot :meth:`StripGeodesicSolver.shortest` (builds the solver each call)."""
    return StripGeodesicSolver(V, F).shortest(source, target, guide)


def _strip_array_loose(guide: Any, m: int) -> list[int]:
    g = np.asarray(guide)
    if g.ndim != 1 or g.dtype.kind not in "iu":
        raise InputError(f"guide must be a 1-D sequence of face indices; got {guide!r}")
    if len(g) and (g.min() < 0 or g.max() >= m):
        raise InputError(f"guide faces must be in [0, {m - 1}]; got {g[(g < 0) | (g >= m)].tolist()}")
    return g.astype(np.int64).tolist()


def _face_adjacency(F: np.ndarray) -> np.ndarray:
    """Face across the edge opposite each corner; raises InputError unless every edge has two faces."""
    m = len(F)
    e = np.stack([F[:, [1, 2]], F[:, [2, 0]], F[:, [0, 1]]], axis=1).reshape(-1, 2)
    key = np.sort(e, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    if np.any(counts != 2):
        raise InputError("faces must form a closed edge-manifold mesh (every edge in exactly 2 faces); "
                         f"{int(np.sum(counts != 2))} edges are not")
    order = np.argsort(inv, kind="stable")
    pair = order.reshape(-1, 2)
    adj = np.empty(3 * m, np.int64)
    adj[pair[:, 0]] = pair[:, 1] // 3
    adj[pair[:, 1]] = pair[:, 0] // 3
    return adj.reshape(m, 3)
