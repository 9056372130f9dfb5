"""Plain-array geometry for the invariant checkers: winding numbers, distances, crossings.

Nothing here imports wrapsim: every routine is written from its textbook
formula over numpy arrays so that the checkers share no code with the solver.

- :func:`winding_number`: generalized winding number of points w.r.t. a
  triangle soup (Jacobson et al. 2013), from the solid angle of each
  triangle by van Oosterom & Strackee (1983).
- :func:`triangle_distance`: exact unsigned distance from points to the
  nearest triangle (projection to the plane, else nearest edge).
- :func:`segment_crossings`: parameters t in [0, 1] where a segment meets
  triangles (Moeller & Trumbore 1997).
"""

from __future__ import annotations

import numpy as np

#: Points per block in the (points x triangles) broadcasts: keeps temporaries near 10 MB.
BLOCK = 200_000


def triangles(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3, 3) corner coordinates of the faces F over the vertices V."""
    return np.asarray(V, dtype=np.float64)[np.asarray(F, dtype=np.int64)]


def _blocks(n_points: int, n_triangles: int):
    step = max(1, BLOCK // max(1, n_triangles))
    for start in range(0, n_points, step):
        yield slice(start, min(n_points, start + step))


def winding_number(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Generalized winding number of each point w.r.t. the triangles T.

    Parameters
    ----------
    points : (p, 3) float
    T : (m, 3, 3) float
        Triangles, counter-clockwise seen from outside (outward normals).

    Returns
    -------
    (p,) float
        1 inside a closed outward-oriented surface, 0 outside, about 1/2 on it.
    """
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    out = np.empty(len(points))
    for s in _blocks(len(points), len(T)):
        a = T[None, :, 0, :] - points[s, None, :]
        b = T[None, :, 1, :] - points[s, None, :]
        c = T[None, :, 2, :] - points[s, None, :]
        la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
        num = np.einsum("pmi,pmi->pm", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("pmi,pmi->pm", a, b) * lc
               + np.einsum("pmi,pmi->pm", a, c) * lb + np.einsum("pmi,pmi->pm", b, c) * la)
        out[s] = (2.0 * np.arctan2(num, den)).sum(axis=1) / (4.0 * np.pi)
    return out


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (..., 3) to segments a-b (..., 3)."""
    d = b - a
    dd = np.einsum("...i,...i->...", d, d)
    t = np.clip(np.einsum("...i,...i->...", p - a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * d), axis=-1)


def triangle_distance(points: np.ndarray, T: np.ndarray, return_face: bool = False):
    """Unsigned distance from each point to the nearest triangle of T.

    Parameters
    ----------
    points : (p, 3) float
    T : (m, 3, 3) float
    return_face : bool
        Also return the index of the nearest triangle.

    Returns
    -------
    (p,) float, and (p,) int when ``return_face``.
    """
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    dist = np.empty(len(points))
    face = np.empty(len(points), dtype=np.int64)
    e0 = T[:, 1] - T[:, 0]
    e1 = T[:, 2] - T[:, 0]
    n = np.cross(e0, e1)
    nn = np.einsum("mi,mi->m", n, n)
    nn = np.where(nn > 0, nn, np.inf)  # a degenerate face: plane test fails, edges decide
    for s in _blocks(len(points), len(T)):
        w = points[s, None, :] - T[None, :, 0, :]
        # w = c1 e0 + c2 e1 + (normal part): c1 n = w x e1 and c2 n = e0 x w, dotted with n
        c1 = np.einsum("pmi,mi->pm", np.cross(w, e1[None]), n) / nn
        c2 = np.einsum("pmi,mi->pm", np.cross(e0[None], w), n) / nn
        inside = (c1 >= 0) & (c2 >= 0) & (c1 + c2 <= 1)
        plane = np.abs(np.einsum("pmi,mi->pm", w, n)) / np.sqrt(nn)
        inside &= np.isfinite(nn)[None, :]
        p = points[s, None, :]
        edge = np.minimum(np.minimum(_segment_distance(p, T[None, :, 0], T[None, :, 1]),
                                     _segment_distance(p, T[None, :, 1], T[None, :, 2])),
                          _segment_distance(p, T[None, :, 2], T[None, :, 0]))
        d = np.where(inside, plane, edge)
        k = np.argmin(d, axis=1)
        dist[s] = d[np.arange(len(k)), k]
        face[s] = k
    return (dist, face) if return_face else dist


def segment_crossings(a: np.ndarray, b: np.ndarray, T: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Sorted parameters t in [0, 1] where the segment a + t (b - a) meets a triangle of T.

    Parameters
    ----------
    a, b : (3,) float
    T : (m, 3, 3) float
    margin : float
        Barycentric margin: > 0 also counts near-misses within ``margin`` of
        a triangle's edges (conservative visibility), < 0 only clear hits.
    """
    a = np.asarray(a, dtype=np.float64)
    d = np.asarray(b, dtype=np.float64) - a
    e0 = T[:, 1] - T[:, 0]
    e1 = T[:, 2] - T[:, 0]
    p = np.cross(d, e1)
    det = np.einsum("mi,mi->m", e0, p)
    ok = np.abs(det) > 1e-300
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = a - T[:, 0]
    u = np.einsum("mi,mi->m", s, p) * inv
    q = np.cross(s, e0)
    v = (q @ d) * inv
    t = np.einsum("mi,mi->m", q, e1) * inv
    hit = ok & (u >= -margin) & (v >= -margin) & (u + v <= 1.0 + margin) & (t >= 0.0) & (t <= 1.0)
    return np.sort(t[hit])


def segments_blocked(starts: np.ndarray, ends: np.ndarray, T: np.ndarray, t_max: float,
                     margin: float = 1e-9) -> np.ndarray:
    """For many segments, whether any triangle is met at a parameter t in (0, t_max).

    Used for visibility: a segment from an outside point to a surface node
    is free when nothing blocks it before it arrives (t_max just below 1
    excludes the node's own faces).  ``margin`` > 0 counts grazing hits as
    blocking, so a free move is never accepted on a rounding error.

    Parameters
    ----------
    starts, ends : (k, 3) float
    T : (m, 3, 3) float
    t_max : float

    Returns
    -------
    (k,) bool
    """
    starts = np.atleast_2d(starts)
    ends = np.atleast_2d(ends)
    out = np.zeros(len(starts), dtype=bool)
    e0 = T[:, 1] - T[:, 0]
    e1 = T[:, 2] - T[:, 0]
    for sl in _blocks(len(starts), len(T)):
        d = (ends[sl] - starts[sl])[:, None, :]
        p = np.cross(d, e1[None])
        det = np.einsum("mi,kmi->km", e0, p)
        ok = np.abs(det) > 1e-300
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = starts[sl, None, :] - T[None, :, 0]
        u = np.einsum("kmi,kmi->km", s, p) * inv
        q = np.cross(s, e0[None])
        v = np.einsum("kmi,kmi->km", q, d) * inv
        t = np.einsum("kmi,mi->km", q, e1) * inv
        hit = ok & (u >= -margin) & (v >= -margin) & (u + v <= 1.0 + margin) & (t > 1e-12) & (t < t_max)
        out[sl] = hit.any(axis=1)
    return out


class TriangleSet:
    """Triangles with what fast distance and visibility queries need precomputed.

    Parameters
    ----------
    T : (m, 3, 3) float
    """

    def __init__(self, T: np.ndarray):
        from scipy.spatial import cKDTree

        self.T = np.asarray(T, dtype=np.float64)
        self.e0 = self.T[:, 1] - self.T[:, 0]
        self.e1 = self.T[:, 2] - self.T[:, 0]
        self.n = np.cross(self.e0, self.e1)
        self.centroid = self.T.mean(axis=1)
        self.radius = np.linalg.norm(self.T - self.centroid[:, None], axis=2).max(axis=1)
        self.corner_tree = cKDTree(self.T.reshape(-1, 3))
        self.centroid_tree = cKDTree(self.centroid)

    def distance(self, points: np.ndarray, return_face: bool = False):
        """Exact unsigned distance of points to the nearest triangle (as :func:`triangle_distance`).

        Only triangles whose bounding sphere comes within the nearest corner's
        distance can be nearest; those pairs are measured exactly.
        """
        points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if len(points) == 0:
            return (np.zeros(0), np.zeros(0, dtype=np.int64)) if return_face else np.zeros(0)
        upper, _ = self.corner_tree.query(points)
        lists = self.centroid_tree.query_ball_point(points, upper + self.radius.max() + 1e-12)
        counts = np.array([len(x) for x in lists])
        pi = np.repeat(np.arange(len(points)), counts)
        fi = np.fromiter((f for x in lists for f in x), dtype=np.int64, count=int(counts.sum()))
        keep = np.linalg.norm(points[pi] - self.centroid[fi], axis=1) - self.radius[fi] <= upper[pi] + 1e-12
        pi, fi = pi[keep], fi[keep]
        d = _pair_distance(points[pi], self.T[fi])
        dist = np.full(len(points), np.inf)
        np.minimum.at(dist, pi, d)
        if not return_face:
            return dist
        face = np.zeros(len(points), dtype=np.int64)
        best = d <= dist[pi]
        face[pi[best]] = fi[best]
        return dist, face

    def blocked_from(self, x: np.ndarray, ends: np.ndarray, t_max: float, margin: float = 1e-9) -> np.ndarray:
        """Whether each segment x -> ends[k] meets a triangle at t in (0, t_max) (see :func:`segments_blocked`).

        ``x`` must lie outside the closed surface the triangles form (only
        the faces facing x are tested).
        """
        ends = np.atleast_2d(ends)
        x = np.asarray(x, dtype=np.float64)
        s = x - self.T[:, 0]
        # From a point outside a closed outward-oriented surface, the first crossing enters the
        # solid through a face whose normal faces x: only those faces can block.
        front = np.einsum("mi,mi->m", self.n, s) > 0.0
        if len(ends) == 0 or not front.any():
            return np.zeros(len(ends), dtype=bool)
        s, e0, e1, n = s[front], self.e0[front], self.e1[front], self.n[front]
        A = np.cross(e1, s)  # u det = d . (e1 x s)
        q = np.cross(s, e0)  # v det = d . q
        tq = np.einsum("mi,mi->m", q, e1)  # t det
        out = np.zeros(len(ends), dtype=bool)
        step = max(1, BLOCK // len(s))
        for start in range(0, len(ends), step):
            D = ends[start:start + step] - x
            det = -(D @ n.T)
            ok = np.abs(det) > 1e-300
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            u = (D @ A.T) * inv
            v = (D @ q.T) * inv
            t = tq[None, :] * inv
            hit = ok & (u >= -margin) & (v >= -margin) & (u + v <= 1.0 + margin) & (t > 1e-12) & (t < t_max)
            out[start:start + step] = hit.any(axis=1)
        return out


def _pair_distance(p: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Distance from each point p[k] to the triangle T[k] (k, 3) x (k, 3, 3)."""
    e0 = T[:, 1] - T[:, 0]
    e1 = T[:, 2] - T[:, 0]
    n = np.cross(e0, e1)
    nn = np.einsum("ki,ki->k", n, n)
    good = nn > 0
    nn = np.where(good, nn, 1.0)
    w = p - T[:, 0]
    c1 = np.einsum("ki,ki->k", np.cross(w, e1), n) / nn
    c2 = np.einsum("ki,ki->k", np.cross(e0, w), n) / nn
    inside = good & (c1 >= 0) & (c2 >= 0) & (c1 + c2 <= 1)
    plane = np.abs(np.einsum("ki,ki->k", w, n)) / np.sqrt(nn)
    edge = np.minimum(np.minimum(_segment_distance(p, T[:, 0], T[:, 1]), _segment_distance(p, T[:, 1], T[:, 2])),
                      _segment_distance(p, T[:, 2], T[:, 0]))
    return np.where(inside, plane, edge)


def polyline_length(points: np.ndarray) -> float:
    """Sum of the lengths of a (k, 3) polyline's pieces."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
