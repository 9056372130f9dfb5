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
from scipy.sparse.csgraph import dijkstra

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


# --------------------------------------------------------------------------- kernel
def _cross2(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def _funnel(V: np.ndarray, F: np.ndarray, strip: np.ndarray, pb: np.ndarray, qb: np.ndarray):
    """Unfold ``strip`` and pull the string taut.

    Returns the surface polyline (k, 3), the bend vertices and, per polyline
    point, the strip position of a face holding it and the next point.
    """
    s = len(strip)
    # 2-D positions of the current face's corners, keyed by vertex id.
    f0 = F[strip[0]]
    a, b, c = (int(f0[0]), int(f0[1]), int(f0[2]))
    A, B, C = V[a], V[b], V[c]
    ab = B - A
    lab = math.sqrt(ab @ ab)
    ac = C - A
    cx = float(ac @ ab) / lab
    cr = np.cross(ab, ac)
    cy = math.sqrt(cr @ cr) / lab
    pos = {a: (0.0, 0.0), b: (lab, 0.0), c: (cx, cy)}
    px = pb[0] * 0.0 + pb[1] * lab + pb[2] * cx
    py = pb[2] * cy
    # Portals: (Lx, Ly, Rx, Ry, Lid, Rid); portal 0 is the start point, portal s the end point.
    portals = [(px, py, px, py, -1, -1)]
    prev = (a, b, c)
    for i in range(1, s):
        cur = F[strip[i]]
        cur_set = (int(cur[0]), int(cur[1]), int(cur[2]))
        shared = [v for v in prev if v in cur_set]
        d = [v for v in prev if v not in cur_set][0]
        e = [v for v in cur_set if v not in prev][0]
        u, w = shared
        ux, uy = pos[u]
        wx, wy = pos[w]
        dx, dy = pos[d]
        ex_, ey_ = wx - ux, wy - uy
        le = math.hypot(ex_, ey_)
        tx, ty = ex_ / le, ey_ / le
        nx, ny = -ty, tx
        if _cross2(ex_, ey_, dx - ux, dy - uy) > 0:  # put the new corner on the other side of d
            nx, ny = -nx, -ny
        Vu, Ve, Vw = V[u], V[e], V[w]
        ue = Ve - Vu
        uw = Vw - Vu
        luw = math.sqrt(uw @ uw)
        along = float(ue @ uw) / luw
        cr = np.cross(uw, ue)
        off = math.sqrt(cr @ cr) / luw
        pos[e] = (ux + along * tx + off * nx, uy + along * ty + off * ny)
        # The new corner is on the side of n: left of u->w when n is the left normal of u->w.
        if _cross2(ex_, ey_, nx, ny) > 0:  # e left of u->w: travelling towards e, u is left
            portals.append((ux, uy, wx, wy, u, w))
        else:
            portals.append((wx, wy, ux, uy, w, u))
        prev = cur_set
        if len(pos) > 8:  # keep only the current face's corners
            pos = {v: pos[v] for v in cur_set}
    fl = F[strip[-1]]
    qx = sum(qb[k] * pos[int(fl[k])][0] for k in range(3))
    qy = sum(qb[k] * pos[int(fl[k])][1] for k in range(3))
    portals.append((qx, qy, qx, qy, -2, -2))

    # Simple stupid funnel (Mononen 2010) with "left" counter-clockwise of "right".
    eps2 = (defaults.STRIP_POINT_RTOL * max(lab, 1e-300)) ** 2

    def same(x1, y1, x2, y2):
        return (x1 - x2) ** 2 + (y1 - y2) ** 2 <= eps2

    apx, apy = px, py
    lx, ly, rx, ry = px, py, px, py
    apex_i = left_i = right_i = 0
    left_id = right_id = -1
    path = [(px, py, 0, -1)]  # x, y, portal index, vertex id
    n_portals = len(portals)
    i = 1
    guard = 0
    while i < n_portals:
        guard += 1
        if guard > 4 * n_portals * n_portals + 16:  # pragma: no cover - the funnel always advances
            break
        Lx, Ly, Rx, Ry, Lid, Rid = portals[i]
        # right side
        if _cross2(rx - apx, ry - apy, Rx - apx, Ry - apy) >= 0.0:
            if same(apx, apy, rx, ry) or _cross2(lx - apx, ly - apy, Rx - apx, Ry - apy) < 0.0:
                rx, ry, right_i, right_id = Rx, Ry, i, Rid
            else:
                apx, apy, apex_i = lx, ly, left_i
                if not same(apx, apy, path[-1][0], path[-1][1]):
                    path.append((apx, apy, apex_i, left_id))
                rx, ry, right_i, right_id = lx, ly, left_i, left_id
                i = apex_i + 1
                continue
        # left side
        if _cross2(lx - apx, ly - apy, Lx - apx, Ly - apy) <= 0.0:
            if same(apx, apy, lx, ly) or _cross2(rx - apx, ry - apy, Lx - apx, Ly - apy) > 0.0:
                lx, ly, left_i, left_id = Lx, Ly, i, Lid
            else:
                apx, apy, apex_i = rx, ry, right_i
                if not same(apx, apy, path[-1][0], path[-1][1]):
                    path.append((apx, apy, apex_i, right_id))
                lx, ly, left_i, left_id = rx, ry, right_i, right_id
                i = apex_i + 1
                continue
        i += 1
    if not same(qx, qy, path[-1][0], path[-1][1]) or len(path) == 1:
        path.append((qx, qy, s, -2))
    else:
        path[-1] = (qx, qy, s, -2)

    # Back to the surface: the start, one point per portal, the end.
    P0 = pb @ V[F[strip[0]]]
    P1 = qb @ V[F[strip[-1]]]
    out = [P0]
    where = [0]  # strip position of a face holding the point and the segment after it
    bends = []
    k = 0
    for i in range(1, s):
        Lx, Ly, Rx, Ry, Lid, Rid = portals[i]
        while k + 1 < len(path) - 1 and path[k + 1][2] <= i:
            k += 1
            vid = path[k][3]
            if vid >= 0:
                bends.append(vid)
        ax_, ay_, ai, aid = path[k]
        bx_, by_, bi, bid = path[k + 1] if k + 1 < len(path) else path[k]
        if aid >= 0 and aid in (Lid, Rid):
            x = V[aid]
        elif bid >= 0 and bid in (Lid, Rid) and bi == i:
            x = V[bid]
        else:
            dxp, dyp = bx_ - ax_, by_ - ay_
            den = _cross2(dxp, dyp, Lx - Rx, Ly - Ry)
            t = _cross2(dxp, dyp, ax_ - Rx, ay_ - Ry) / den if den != 0.0 else 0.5
            t = min(max(t, 0.0), 1.0)
            x = V[Rid] + t * (V[Lid] - V[Rid]) if 0.0 < t < 1.0 else (V[Rid] if t <= 0.0 else V[Lid])
        if not np.array_equal(x, out[-1]):
            out.append(x)
            where.append(i)
        else:
            where[-1] = i
    if not np.array_equal(P1, out[-1]) or len(out) == 1:
        out.append(P1)
        where.append(s - 1)
    pts = np.array(out)
    seg = np.diff(pts, axis=0)
    length = float(np.sqrt(np.einsum("ij,ij->i", seg, seg)).sum())
    return length, pts, np.array(bends, np.int64)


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
        self.dual = sp.csr_matrix((np.maximum(w, 1e-300), (rows, cols)), shape=(m, m))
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
        sa, sb = self._star(a), self._star(b)
        return w, np.intersect1d(sa, sb)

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

    def _dual_path(self, sources: np.ndarray, targets: np.ndarray, limit: float) -> list[int]:
        dist, pred, _ = dijkstra(self.dual, indices=sources, min_only=True, return_predecessors=True,
                                 limit=limit)
        t = targets[np.argmin(dist[targets])]
        if not np.isfinite(dist[t]):
            dist, pred, _ = dijkstra(self.dual, indices=sources, min_only=True, return_predecessors=True)
            t = targets[np.argmin(dist[targets])]
        path = [int(t)]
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
            if f in self.adjacency[g]:
                out.append(f)
                continue
            c = self.centroids
            bridge = self._dual_path(np.array([g]), np.array([f]), 4.0 * float(np.linalg.norm(c[f] - c[g])) + 1e-300)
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
        first = 0
        for i, f in enumerate(strip):
            if vs <= set(self.F[f].tolist()):
                first = i
        strip = strip[first:]
        last = len(strip) - 1
        for i in range(len(strip) - 1, -1, -1):
            if vt <= set(self.F[strip[i]].tolist()):
                last = i
        return strip[:last + 1]

    def _wedge_angle(self, v: int, x: np.ndarray, y: np.ndarray) -> float:
        a, b = x - self.V[v], y - self.V[v]
        na, nb = math.sqrt(a @ a), math.sqrt(b @ b)
        if na == 0.0 or nb == 0.0:
            return 0.0
        return math.acos(min(1.0, max(-1.0, float(a @ b) / (na * nb))))

    def _corner(self, f: int, v: int) -> float:
        return float(self.angles[f][list(self.F[f]).index(v)])

    def _reroute(self, strip: list[int], pts: np.ndarray, bends: np.ndarray) -> list[int] | None:
        """The strip re-routed around the bend vertex with the smallest other-side angle, or None."""
        F = self.F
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
            prev, nxt = pts[j - 1], pts[j + 1]
            for a, b in runs:
                if a == b:
                    continue
                fa, fb = strip[a], strip[b]
                e_in = [x for x in F[fa] if x != v and x in F[strip[a + 1]]][0]
                e_out = [x for x in F[fb] if x != v and x in F[strip[b - 1]]][0]
                beta = (self._wedge_angle(v, prev, self.V[e_in]) + self._wedge_angle(v, self.V[e_out], nxt)
                        + sum(self._corner(strip[i], v) for i in range(a + 1, b)))
                other = self.angle_sum[v] - beta
                if other < math.pi - defaults.STRIP_ANGLE_TOL and (best is None or other < best[0]):
                    best = (other, v, a, b, e_in)
        if best is None:
            return None
        _, v, a, b, e_in = best
        fa, fb = strip[a], strip[b]
        # walk around v from fa, away from the edge (v, e_in), until fb
        fan, f, came = [], fa, e_in
        for _ in range(len(self._star(v)) + 1):
            fv = list(F[f])
            other_corner = [x for x in fv if x != v and x != came][0]
            nxt_face = int(self.adjacency[f][fv.index(came)])  # across the edge (v, other_corner)
            came, f = other_corner, nxt_face
            if f == fb:
                break
            fan.append(f)
        else:  # pragma: no cover - a closed manifold's star is a cycle
            return None
        return strip[:a + 1] + fan + strip[b:]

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
        common = np.intersect1d(src, dst)
        if len(common):
            f = int(common[0])
            return StripPath(*_funnel(self.V, self.F, np.array([f]), self._bary_in(f, ws), self._bary_in(f, wt))[:2],
                             np.array([f]), np.zeros(0, np.int64))
        if g is not None:
            strip = self._connect([fs] + g + [ft])
        else:
            chord = float(np.linalg.norm(bs @ self.V[self.F[fs]] - bt @ self.V[self.F[ft]]))
            strip = self._dual_path(src, dst, 4.0 * chord + 4.0 * float(np.max(np.abs(self.centroids[src[0]] - self.V[self.F[src[0]]]))) + 1e-300)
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
    return [int(x) for x in g]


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
