"""The global stage of a cold solve: candidate cable paths from a coarse visibility graph.

The shortest cable from O to I outside a closed mesh is approximated by the
shortest path in a graph whose every path is a valid path outside the solid:

- nodes: the mesh vertices and ``edge_points`` Steiner points on each edge;
- on-surface moves: straight segments between nodes on the boundary of a
  common face (they lie on the face);
- free moves between nodes ("bridges" over concavities): straight segments
  between two nodes that are each on the contour seen from the other (the
  only free segments a taut string uses, as it leaves and meets the surface
  tangentially) and that cross no face;
- per query, free moves from O to the nodes on the contour seen from O, and
  from those seen from I to I, that cross no face.

Everything but the O and I moves is precomputed once per surface by
:func:`visibility_graph`.  :func:`cable_candidates` runs one Dijkstra search
from O and one from I and returns the shortest graph path and a few distinct
alternatives (paths through nodes far from the chosen ones, ranked by
``d_O(x) + d_I(x)``), each as its length -- an upper bound on the true
shortest length, since the graph path is itself a valid path -- and its chain
of contact segments.  The maximal runs of on-surface moves are the contact
segments; a run of one node is a contact point (the cable touches and lifts).

Segment tests are a compiled loop over (segment, face) pairs: faces whose
bounding sphere misses the segment are skipped, the others are checked with
Möller-Trumbore.  A segment from a surface node starts a small distance along
the segment, so that it touches the node's own faces only if it enters the
solid there; a bridge that crosses no face is kept only if its midpoint is
outside (ray parity), as it could lie wholly inside.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp
from ..compiled import kernel
from scipy.spatial import cKDTree

from .. import defaults
from ..checks import point as _point
from ..checks import positive_int as _positive_int
from ..errors import InputError
from ..geometry.operators import face_normals
from ..geometry.strip_geodesic import _mesh_arrays, bounded_dijkstra

SurfacePointTuple = tuple  # (face: int, bary: (3,) float)


class Candidate(NamedTuple):
    """A cable path proposed by the global stage.

    Attributes
    ----------
    length : float
        Length of the graph path in metres: an upper bound on the shortest
        cable, never below |O - I|.
    contacts : tuple of ((int, (3,) float), (int, (3,) float))
        Contact segments from O to I, each as (entry, exit) surface points
        (face, barycentric coordinates); entry equals exit for a contact point.
        Empty when the straight segment O-I misses the surface.
    guides : tuple of (k,) int64
        For each contact segment, the faces its on-surface moves cross (a guide
        for :meth:`wrapsim.geometry.strip_geodesic.StripGeodesicSolver.shortest`).
    points : (k, 3) float64
        The path's polyline, O first, I last.
    nodes : (k - 2,) int64
        The graph nodes the path passes (the polyline's inner points; after
        :func:`polish`, the edges they slid along are those of these nodes).
    """

    length: float
    contacts: tuple
    guides: tuple
    points: np.ndarray
    nodes: np.ndarray = np.zeros(0, np.int64)


@dataclass(eq=False)
class VisibilityGraph:
    """What the global stage precomputes per surface (see :func:`visibility_graph`).

    Plain arrays only; the solver may cache it (e.g. in a ``weakref.WeakKeyDictionary``
    keyed by the Surface).

    Attributes
    ----------
    nodes : (N, 3) float64
        Node positions: the mesh vertices first, then the edge points.
    node_face, node_bary : (N,) int64, (N, 3) float64
        One face holding each node and the node's barycentric coordinates in it.
    node_faces : (N, k) int64
        The faces holding each node, padded with -1.
    node_ends, node_t : (N, 2) int64, (N,) float64
        Node i is ``(1 - t) V[a] + t V[b]`` with (a, b) = node_ends[i], t = node_t[i]
        (a = b, t = 0 for a vertex).
    rows, cols, weights : (E,) int64, int64, float64
        The graph's moves (on-surface moves and bridges), each once, ``rows < cols``.
    bridges : set of (int, int)
        The free moves among them, as (i, j) with i < j.
    mean_edge_length : float
    tree : scipy.spatial.cKDTree
        Over the nodes.
    indptr, indices, data : CSR arrays of the symmetric graph, for :func:`bounded_dijkstra`.
    V, F, face_normals, face_offsets, centroids, radii
        The mesh, its outward face normals and plane offsets, and the faces' bounding spheres.
    """

    V: np.ndarray
    F: np.ndarray
    face_normals: np.ndarray
    face_offsets: np.ndarray
    centroids: np.ndarray
    radii: np.ndarray
    nodes: np.ndarray
    node_face: np.ndarray
    node_bary: np.ndarray
    node_faces: np.ndarray
    node_ends: np.ndarray
    node_t: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    weights: np.ndarray
    bridges: set
    mean_edge_length: float
    tree: Any = field(repr=False, default=None)
    indptr: np.ndarray = field(repr=False, default=None)
    indices: np.ndarray = field(repr=False, default=None)
    data: np.ndarray = field(repr=False, default=None)

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)


# --------------------------------------------------------------------------- segment tests
@kernel
def _ray_face(V, F, f, ax, ay, az, dx, dy, dz):  # pragma: no cover - compiled
    """Moller-Trumbore: the parameter t where the line A + t d meets face f, or -1 when it misses it."""
    i0, i1, i2 = F[f, 0], F[f, 1], F[f, 2]
    px, py, pz = V[i0, 0], V[i0, 1], V[i0, 2]
    e1x, e1y, e1z = V[i1, 0] - px, V[i1, 1] - py, V[i1, 2] - pz
    e2x, e2y, e2z = V[i2, 0] - px, V[i2, 1] - py, V[i2, 2] - pz
    hx, hy, hz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x
    det = e1x * hx + e1y * hy + e1z * hz
    if det == 0.0:
        return -1.0
    inv = 1.0 / det
    tx, ty, tz = ax - px, ay - py, az - pz
    u = (tx * hx + ty * hy + tz * hz) * inv
    if u < 0.0 or u > 1.0:
        return -1.0
    qx, qy, qz = ty * e1z - tz * e1y, tz * e1x - tx * e1z, tx * e1y - ty * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    if v < 0.0 or u + v > 1.0:
        return -1.0
    return (e2x * qx + e2y * qy + e2z * qz) * inv


@kernel
def _segments_clear_kernel(V, F, centroids, radii, A, B):  # pragma: no cover - compiled
    s = A.shape[0]
    m = F.shape[0]
    out = np.ones(s, np.bool_)
    for k in range(s):
        ax, ay, az = A[k, 0], A[k, 1], A[k, 2]
        dx, dy, dz = B[k, 0] - ax, B[k, 1] - ay, B[k, 2] - az
        dd = dx * dx + dy * dy + dz * dz
        for f in range(m):
            # bounding sphere of the face against the segment
            cx, cy, cz = centroids[f, 0] - ax, centroids[f, 1] - ay, centroids[f, 2] - az
            t = 0.0
            if dd > 0.0:
                t = (cx * dx + cy * dy + cz * dz) / dd
                if t < 0.0:
                    t = 0.0
                elif t > 1.0:
                    t = 1.0
            ex, ey, ez = cx - t * dx, cy - t * dy, cz - t * dz
            r = radii[f]
            if ex * ex + ey * ey + ez * ez > r * r * (1.0 + 1e-9) + 1e-300:
                continue
            tt = _ray_face(V, F, f, ax, ay, az, dx, dy, dz)  # on the closed segment: 0 <= t <= 1
            if tt >= 0.0 and tt <= 1.0:
                out[k] = False
                break
    return out


@kernel
def _inside_kernel(V, F, X, direction):  # pragma: no cover - compiled
    """Ray parity: X[k] inside the closed mesh when a ray from it crosses an odd number of faces."""
    out = np.zeros(X.shape[0], np.bool_)
    dx, dy, dz = direction[0], direction[1], direction[2]
    for k in range(X.shape[0]):
        ax, ay, az = X[k, 0], X[k, 1], X[k, 2]
        count = 0
        for f in range(F.shape[0]):
            if _ray_face(V, F, f, ax, ay, az, dx, dy, dz) > 0.0:
                count += 1
        out[k] = count % 2 == 1
    return out


def inside(V: np.ndarray, F: np.ndarray, X: np.ndarray) -> np.ndarray:
    """(k,) bool: points X (k, 3) strictly inside the closed mesh, by ray parity.

    The ray direction is a fixed generic unit vector (no symmetry of a test mesh
    makes it graze an edge).
    """
    d = np.array(defaults.GLOBAL_RAY_DIRECTION, dtype=np.float64)
    return _inside_kernel(V, F, np.ascontiguousarray(X, dtype=np.float64), d / np.linalg.norm(d))


def segments_clear(V: np.ndarray, F: np.ndarray, centroids: np.ndarray, radii: np.ndarray,
                   A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """For each closed segment A[k]-B[k], True when it touches no face.

    Faces whose bounding sphere misses the segment are skipped; the others are
    tested with Möller-Trumbore (compiled loop, about 2 ns per segment-face pair).

    Parameters
    ----------
    V, F : (n, 3) float64, (m, 3) int64
    centroids, radii : (m, 3), (m,) float64
        Bounding spheres of the faces.
    A, B : (s, 3) float64
        Segment ends.

    Returns
    -------
    (s,) bool
    """
    A = np.ascontiguousarray(A, dtype=np.float64)
    B = np.ascontiguousarray(B, dtype=np.float64)
    return _segments_clear_kernel(V, F, centroids, radii, A, B)


# --------------------------------------------------------------------------- precompute
def visibility_graph(V: Any, F: Any, *, edge_points: int | None = None) -> VisibilityGraph:
    """Precompute the graph of on-surface moves and bridges over a closed mesh.

    Parameters
    ----------
    V : (n, 3) array_like of float
    F : (m, 3) array_like of int
        Closed, consistently oriented (outward normals) triangle mesh.
    edge_points : int, optional
        Steiner points per edge, >= 0.  Default: ``defaults.GLOBAL_EDGE_POINT_BUDGET``
        points in all, between 1 and ``defaults.GLOBAL_EDGE_POINTS`` per edge (3 on the
        shipped bones but the pelvis, 2 there, 1 on the 2562-vertex ellipsoid).

    Returns
    -------
    VisibilityGraph
    """
    V, F = _mesh_arrays(V, F)
    n, m = len(V), len(F)
    N_f = face_normals(V, F)
    off = np.einsum("ij,ij->i", N_f, V[F[:, 0]])
    tri = V[F]
    cen = tri.mean(axis=1)
    rad = np.linalg.norm(tri - cen[:, None], axis=2).max(axis=1)
    # edges and the faces on each
    e_all = np.stack([F[:, [1, 2]], F[:, [2, 0]], F[:, [0, 1]]], axis=1).reshape(-1, 2)
    key = np.sort(e_all, axis=1)
    edges, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    n_e = len(edges)
    if edge_points is None:
        k = int(min(defaults.GLOBAL_EDGE_POINTS, max(1, round(defaults.GLOBAL_EDGE_POINT_BUDGET / n_e))))
    elif edge_points == 0 and not isinstance(edge_points, bool):
        k = 0
    else:
        k = _positive_int("edge_points", edge_points)
    counts = np.bincount(inv, minlength=n_e)
    if np.any(counts != 2):
        raise InputError(f"faces must form a closed edge-manifold mesh; {int(np.sum(counts != 2))} edges are not "
                         "in exactly 2 faces")
    order = np.argsort(inv, kind="stable")
    edge_faces = (order // 3).reshape(-1, 2)
    face_edges = inv.reshape(m, 3)  # edge opposite corner c of face f
    h = float(np.mean(np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1)))
    # nodes
    ts = np.arange(1, k + 1) / (k + 1)
    ep = (V[edges[:, 0]][:, None, :] * (1 - ts)[None, :, None] + V[edges[:, 1]][:, None, :] * ts[None, :, None])
    nodes = np.concatenate([V, ep.reshape(-1, 3)])
    N = len(nodes)
    # faces of each node (padded): vertex stars, then the two faces of each edge
    vf_order = np.argsort(F.ravel(), kind="stable")
    valence = np.bincount(F.ravel(), minlength=n)
    kmax = max(int(valence.max()), 2)
    node_faces = np.full((N, kmax), -1, np.int64)
    start = np.concatenate([[0], np.cumsum(valence)])
    slot = np.arange(3 * m) - np.repeat(start[:-1], valence)
    node_faces[F.ravel()[vf_order], slot] = vf_order // 3
    node_faces[n:, :2] = np.repeat(edge_faces, k, axis=0)
    node_face = node_faces[:, 0].copy()
    node_ends = np.concatenate([np.repeat(np.arange(n)[:, None], 2, axis=1), np.repeat(edges, k, axis=0)])
    node_t = np.concatenate([np.zeros(n), np.tile(ts, n_e)])
    node_bary = np.zeros((N, 3))
    node_bary[np.arange(n), np.argmax(F[node_face[:n]] == np.arange(n)[:, None], axis=1)] = 1.0
    if k:
        f0 = np.repeat(edge_faces[:, 0], k)
        a_id, b_id = np.repeat(edges[:, 0], k), np.repeat(edges[:, 1], k)
        t = np.tile(ts, n_e)
        ca = np.argmax(F[f0] == a_id[:, None], axis=1)
        cb = np.argmax(F[f0] == b_id[:, None], axis=1)
        rows_ = np.arange(n, N)
        node_bary[rows_, ca] = 1 - t
        node_bary[rows_, cb] = t
    # on-surface moves: every pair of nodes on a face's boundary
    if k:
        epn = n + face_edges[:, :, None] * k + np.arange(k)[None, None, :]  # (m, 3, k)
        boundary = np.concatenate([F, epn.reshape(m, -1)], axis=1)
    else:
        boundary = F
    iu, ju = np.triu_indices(boundary.shape[1], 1)
    pi, pj = boundary[:, iu].ravel(), boundary[:, ju].ravel()
    lo_, hi_ = np.minimum(pi, pj), np.maximum(pi, pj)
    pair = np.sort(lo_ * N + hi_)
    pair = pair[np.r_[True, pair[1:] != pair[:-1]]]
    ri, rj = pair // N, pair % N
    w = np.linalg.norm(nodes[ri] - nodes[rj], axis=1)
    keep = w > 0
    ri, rj, w = ri[keep], rj[keep], w[keep]
    # bridges between vertices that see each other on their contours and cross no face
    bi, bj = _bridges(V, F, N_f, off, cen, rad, node_faces[:n], h)
    bw = np.linalg.norm(V[bi] - V[bj], axis=1)
    rows = np.concatenate([ri, bi]).astype(np.int64)
    cols = np.concatenate([rj, bj]).astype(np.int64)
    weights = np.concatenate([w, bw])
    bridges = set(zip(bi.tolist(), bj.tolist()))
    G = sp.csr_matrix((np.r_[weights, weights], (np.r_[rows, cols], np.r_[cols, rows])), shape=(N, N))
    G.sort_indices()
    return VisibilityGraph(V, F, N_f, off, cen, rad, nodes, node_face, node_bary, node_faces,
                           node_ends.astype(np.int64), node_t, rows, cols,
                           weights, bridges, h, cKDTree(nodes), G.indptr.astype(np.int64),
                           G.indices.astype(np.int64), G.data.astype(np.float64))


@kernel
def _contour_nodes(node_faces, face_normals, face_offsets, X, tol):  # pragma: no cover - compiled
    """The nodes on the contour seen from X: among their faces some face X (n . X - offset >= -tol)
    and some do not (<= tol); one compiled pass over the nodes."""
    n = node_faces.shape[0]
    out = np.empty(n, np.int64)
    count = 0
    for i in range(n):
        big, small = -np.inf, np.inf
        for c in range(node_faces.shape[1]):
            f = node_faces[i, c]
            if f < 0:
                continue
            h = face_normals[f, 0] * X[0] + face_normals[f, 1] * X[1] + face_normals[f, 2] * X[2] - face_offsets[f]
            big = max(big, h)
            small = min(small, h)
        if big >= -tol and small <= tol:
            out[count] = i
            count += 1
    return out[:count]


def _bridges(V, F, N_f, off, cen, rad, vertex_faces, h):
    n = len(V)
    tol = defaults.GLOBAL_FACING_RTOL * h
    star = np.where(vertex_faces < 0, vertex_faces[:, :1], vertex_faces)  # pad with a face already there
    contour = np.zeros((n, n), bool)  # contour[i, j]: vertex i on the contour seen from vertex j
    chunk = max(1, int(defaults.GLOBAL_CHUNK_ELEMENTS // max(len(F), 1)))
    for lo in range(0, n, chunk):
        S = N_f @ V[lo:lo + chunk].T - off[:, None]  # (m, c): height of viewer j above face f
        big = S[star[:, 0]]
        small = big.copy()
        for c in range(1, star.shape[1]):
            Sc = S[star[:, c]]
            np.maximum(big, Sc, out=big)
            np.minimum(small, Sc, out=small)
        contour[:, lo:lo + chunk] = (big >= -tol) & (small <= tol)
    mutual = np.triu(contour & contour.T, 1)
    bi, bj = np.nonzero(mutual)
    if len(bi) == 0:
        return bi, bj
    # not on a common face (those pairs are on-surface moves already)
    share = np.zeros(len(bi), bool)
    for c in range(vertex_faces.shape[1]):
        fc = vertex_faces[bi, c]
        share |= (fc[:, None] == vertex_faces[bj]).any(1) & (fc >= 0)
    bi, bj = bi[~share], bj[~share]
    if len(bi) == 0:
        return bi, bj
    a, b = V[bi], V[bj]
    d = b - a
    L = np.linalg.norm(d, axis=1, keepdims=True)
    delta = defaults.GLOBAL_SEGMENT_SHIFT_RTOL * h
    u = d / L
    ok = segments_clear(V, F, cen, rad, a + delta * u, b - delta * u)
    # a segment that crosses no face is all inside or all outside: ask its midpoint
    ok[ok] = ~inside(V, F, 0.5 * (a[ok] + b[ok]))
    return bi[ok], bj[ok]


# --------------------------------------------------------------------------- query
class _FreeMoves:
    """Straight moves between a point X and the nodes on the contour seen from X, checked lazily."""

    def __init__(self, g: VisibilityGraph, X: np.ndarray):
        tol = defaults.GLOBAL_FACING_RTOL * g.mean_edge_length
        self.g, self.X = g, X
        self.nodes = _contour_nodes(g.node_faces, g.face_normals, g.face_offsets, X, tol)
        self.length = np.linalg.norm(g.nodes[self.nodes] - X, axis=1)
        self.state = np.zeros(len(self.nodes), np.int8)  # 0 unknown, 1 clear, -1 blocked or useless
        self.index = np.full(g.n_nodes, -1, np.int64)
        self.index[self.nodes] = np.arange(len(self.nodes))

    def usable(self, verified: bool = False) -> tuple[np.ndarray, np.ndarray]:
        keep = self.state > 0 if verified else self.state >= 0
        return self.nodes[keep], self.length[keep]

    def check(self, nodes) -> np.ndarray:
        """Verify the moves to ``nodes`` (those not yet known); True where clear."""
        k = self.index[np.asarray(nodes, np.int64)]
        todo = k[self.state[k] == 0]
        if len(todo):
            g = self.g
            x = g.nodes[self.nodes[todo]]
            d = self.X - x
            delta = defaults.GLOBAL_SEGMENT_SHIFT_RTOL * g.mean_edge_length
            start = x + (delta / self.length[todo])[:, None] * d
            ok = segments_clear(g.V, g.F, g.centroids, g.radii, start, np.broadcast_to(self.X, start.shape))
            self.state[todo] = np.where(ok, 1, -1)
        return self.state[k] > 0

    def check_all(self) -> None:
        self.check(self.nodes[self.state == 0])


def _chain(node: int, pred: np.ndarray) -> list[int]:
    out = [int(node)]
    while pred[out[-1]] >= 0:
        out.append(int(pred[out[-1]]))
    return out


def cable_candidates(graph: VisibilityGraph, O: Any, I: Any, *, count: int | None = None,
                     variants: int = 0) -> list[Candidate]:
    """Candidate cable paths from O to I, shortest first.

    Parameters
    ----------
    graph : VisibilityGraph
        From :func:`visibility_graph` on the obstacle's mesh.
    O, I : (3,) array_like
        Origin and insertion in metres, outside the solid (not checked here).
    count : int, optional
        At most this many candidates (default ``defaults.GLOBAL_CANDIDATES``).
    variants : int
        Also up to this many *local variants* of the shortest path: the graph
        paths through the nodes of least ``d_O(x) + d_I(x)`` off the paths
        already taken, within ``GLOBAL_VARIANT_EXCESS`` of the optimum.  They
        run beside the shortest one over other edges; pulled taut
        (:func:`polish`) one of them can be the shorter path, as the Steiner
        zigzag ranks paths by their discretization, not by their taut length
        (measured: a pelvis case whose shortest graph path polishes to 1.6 %
        over a variant 0.7 % longer in the graph).

    Returns
    -------
    list of Candidate
        The shortest graph path first, then distinct alternatives no more than
        ``defaults.GLOBAL_MAX_EXCESS`` longer.  A single candidate without
        contacts when the segment O-I touches no face; empty when the graph
        connects O to I by no path (no contour node visible from O or I).

    Notes
    -----
    Only the free moves from O and to I that can be part of a path within
    ``1 + GLOBAL_MAX_EXCESS`` of the optimum are tested: the ``GLOBAL_FIRST_MOVES``
    with the smallest bound ``|O - x| + |x - I|`` first, which gives an upper bound
    on the optimum; the moves whose bound exceeds it by more than the excess are
    skipped.
    """
    if not isinstance(graph, VisibilityGraph):
        raise InputError(f"graph must be a VisibilityGraph (from visibility_graph); got {type(graph).__name__}")
    O, I = _point("O", O), _point("I", I)
    count = _positive_int("count", defaults.GLOBAL_CANDIDATES if count is None else count)
    g = graph
    chord = float(np.linalg.norm(I - O))
    if chord == 0.0 or segments_clear(g.V, g.F, g.centroids, g.radii, O[None], I[None])[0]:
        return [Candidate(chord, (), (), np.array([O, I]))]
    from_o, to_i = _FreeMoves(g, O), _FreeMoves(g, I)
    if len(from_o.nodes) == 0 or len(to_i.nodes) == 0:
        return []
    excess = defaults.GLOBAL_MAX_EXCESS
    # A path through node x is at least |O - x| + |x - I|.  Test the moves with the smallest such
    # bound first; the best path they allow bounds the optimum from above, and every move whose
    # bound exceeds (1 + excess) times it can be left out untested.
    lb_o = from_o.length + np.linalg.norm(g.nodes[from_o.nodes] - I, axis=1)
    lb_i = to_i.length + np.linalg.norm(g.nodes[to_i.nodes] - O, axis=1)
    first = defaults.GLOBAL_FIRST_MOVES
    from_o.check(from_o.nodes[np.argsort(lb_o)[:first]])
    to_i.check(to_i.nodes[np.argsort(lb_i)[:first]])
    so, lo = from_o.usable(verified=True)
    si, li = to_i.usable(verified=True)
    upper = np.inf
    if len(so) and len(si):
        upper = bounded_dijkstra(g.indptr, g.indices, g.data, so, lo, si, li, 0.0)[2]
    if np.isfinite(upper):
        from_o.state[(from_o.state == 0) & (lb_o > (1.0 + excess) * upper)] = -1
        to_i.state[(to_i.state == 0) & (lb_i > (1.0 + excess) * upper)] = -1
    from_o.check_all()
    to_i.check_all()
    so, lo = from_o.usable(verified=True)
    si, li = to_i.usable(verified=True)
    if len(so) == 0 or len(si) == 0:
        return []
    d_o, p_o, best, last = bounded_dijkstra(g.indptr, g.indices, g.data, so, lo, si, li, excess)
    if last < 0:
        return []
    path = _chain(last, p_o)[::-1]
    d_i, p_i, _, _ = bounded_dijkstra(g.indptr, g.indices, g.data, si, li, so, lo, excess)
    out = [_candidate(g, O, I, path, chord)]
    score = d_o + d_i
    if variants:
        out += _variants(g, O, I, path, score, p_o, p_i, best, chord, variants)
    if count == 1:
        return sorted(out, key=lambda c: c.length)
    limit = best * (1.0 + excess)
    sep = defaults.GLOBAL_SEPARATION_RTOL * g.mean_edge_length
    masked = ~(score <= limit)
    chosen = np.zeros(g.n_nodes, bool)

    def near(nodes):
        hits = g.tree.query_ball_point(g.nodes[nodes], sep)
        return np.unique(np.concatenate([np.asarray(x, np.int64) for x in hits]))

    mark = near(path)
    chosen[mark] = True
    masked[mark] = True
    for _ in range(defaults.GLOBAL_MAX_TRIES):
        if len(out) >= count:
            break
        s = np.where(masked, np.inf, score)
        x = int(np.argmin(s))
        if not np.isfinite(s[x]):
            break
        path = _chain(x, p_o)[::-1] + _chain(x, p_i)[1:]
        hits = near(path)
        masked[hits] = True
        masked[x] = True
        if np.mean(chosen[path]) >= defaults.GLOBAL_MAX_OVERLAP:
            continue
        out.append(_candidate(g, O, I, path, chord))
        chosen[hits] = True
    out.sort(key=lambda c: c.length)
    return out


def _variants(g: VisibilityGraph, O, I, path, score, p_o, p_i, best: float, chord: float, n: int) -> list:
    """Up to n graph paths through the nodes of least score off the paths already taken (see
    :func:`cable_candidates`), each distinct, within ``GLOBAL_VARIANT_EXCESS`` of ``best``."""
    limit = best * (1.0 + defaults.GLOBAL_VARIANT_EXCESS)
    near = np.flatnonzero(score <= limit)
    used = set(path)
    seen = {tuple(path)}
    out = []
    for x in near[np.argsort(score[near])]:
        if len(out) >= n:
            break
        if int(x) in used:
            continue
        via = _chain(int(x), p_o)[::-1] + _chain(int(x), p_i)[1:]
        used.update(via)
        if tuple(via) in seen:
            continue
        seen.add(tuple(via))
        out.append(_candidate(g, O, I, via, chord))
    return out


def _faces_of(g: VisibilityGraph, i: int) -> np.ndarray:
    f = g.node_faces[i]
    return f[f >= 0]


def _point_in(g: VisibilityGraph, i: int, t: float, face: int) -> tuple[int, np.ndarray]:
    """The point at parameter t on node i's edge as (face, bary) in a face holding that edge."""
    a, b = (int(v) for v in g.node_ends[i])
    weight = {a: 1.0} if a == b else {a: 1.0 - t, b: t}
    bary = np.array([weight.get(int(v), 0.0) for v in g.F[face]])
    return face, bary / bary.sum()


def _positions(g: VisibilityGraph, inner, t) -> np.ndarray:
    ends = g.node_ends[inner]
    return g.V[ends[:, 0]] * (1.0 - t)[:, None] + g.V[ends[:, 1]] * t[:, None]


def _candidate(g: VisibilityGraph, O, I, inner, chord: float, t: np.ndarray | None = None) -> Candidate:
    """The candidate for the path O -> inner nodes -> I, the nodes at parameters t along their
    edges (default: where the nodes are)."""
    inner = np.asarray(inner, np.int64)
    t = g.node_t[inner] if t is None else t
    pts = np.concatenate([O[None], _positions(g, inner, t), I[None]])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    length = max(float(seg.sum()), chord)
    # split into runs of on-surface moves
    runs, cur = [], [0]
    for j in range(1, len(inner)):
        a, b = int(inner[j - 1]), int(inner[j])
        if (min(a, b), max(a, b)) in g.bridges:
            runs.append(cur)
            cur = [j]
        else:
            cur.append(j)
    runs.append(cur)
    contacts, guides = [], []
    for r in runs:
        faces = []
        for ja, jb in zip(r, r[1:]):
            common = set(_faces_of(g, inner[ja]).tolist()).intersection(_faces_of(g, inner[jb]).tolist())
            faces.append(min(common))
        if faces:
            entry = _point_in(g, inner[r[0]], t[r[0]], faces[0])
            exit_ = _point_in(g, inner[r[-1]], t[r[-1]], faces[-1])
            guide = [faces[0]] + [f for p, f in zip(faces, faces[1:]) if f != p]
        else:  # a contact point: the face the cable presses on most
            j = r[0]
            d_in = pts[j + 1] - pts[j]
            d_out = pts[j + 2] - pts[j + 1]
            d_in /= max(np.linalg.norm(d_in), 1e-300)
            d_out /= max(np.linalg.norm(d_out), 1e-300)
            fs = _faces_of(g, inner[j])
            f = int(fs[np.argmax(g.face_normals[fs] @ (d_in - d_out))])
            entry = exit_ = _point_in(g, inner[j], t[j], f)
            guide = [f]
        contacts.append((entry, exit_))
        guides.append(np.array(guide, np.int64))
    return Candidate(length, tuple(contacts), tuple(guides), pts, inner)


def _taut_parameters(O, I, A, U, t, movable, scale):
    """Minimize the length of the polyline O, A + t U, I over t[movable] in [0, 1] (projected Newton).

    The length is a sum of norms of affine functions of t (convex); its Hessian
    couples neighbours only: with unit pieces u_j of lengths n_j and
    H_j = (1 - u_j u_j^T) / n_j, the diagonal is U_i^T (H_i + H_{i+1}) U_i and
    the coupling of i and i + 1 is -U_i^T H_{i+1} U_{i+1}.  Parameters at a
    bound whose gradient pushes outwards are held there.  Compiled
    (:func:`_taut_kernel`): the Newton system is tridiagonal.
    """
    is_movable = np.zeros(len(t), np.bool_)
    is_movable[movable] = True
    return _taut_kernel(np.ascontiguousarray(O, np.float64), np.ascontiguousarray(I, np.float64),
                        np.ascontiguousarray(A, np.float64), np.ascontiguousarray(U, np.float64),
                        np.array(t, np.float64), is_movable, float(scale), defaults.GLOBAL_POLISH_ITERATIONS,
                        defaults.GLOBAL_POLISH_HALVINGS * 4, defaults.GLOBAL_POLISH_RTOL)


@kernel
def _taut_length(O, I, A, U, t, n):  # pragma: no cover - compiled
    """The polyline's piece lengths into n (k + 1) and their sum (each at least n's floor, n[0] on entry)."""
    k = t.shape[0]
    floor = n[0]
    total = 0.0
    for j in range(k + 1):
        s = 0.0
        for c in range(3):
            a = O[c] if j == 0 else A[j - 1, c] + t[j - 1] * U[j - 1, c]
            b = I[c] if j == k else A[j, c] + t[j] * U[j, c]
            s += (b - a) * (b - a)
        n[j] = max(np.sqrt(s), floor)
        total += n[j]
    return total


@kernel
def _taut_kernel(O, I, A, U, t, movable, scale, iterations, halvings, rtol):  # pragma: no cover - compiled
    """:func:`_taut_parameters`' projected Newton: Thomas elimination on the free parameters."""
    k = t.shape[0]
    floor = 1e-12 * scale
    n = np.empty(k + 1)
    nt = np.empty(k + 1)
    u = np.empty((k + 1, 3))
    grad = np.empty(k)
    diag = np.empty(k)
    off = np.zeros(max(k - 1, 1))
    free = np.empty(k, np.int64)
    sub = np.empty(k)
    rhs = np.empty(k)
    step = np.empty(k)
    trial = t.copy()
    n[0] = floor
    L = _taut_length(O, I, A, U, t, n)
    for _ in range(iterations):
        for j in range(k + 1):  # unit pieces
            for c in range(3):
                a = O[c] if j == 0 else A[j - 1, c] + t[j - 1] * U[j - 1, c]
                b = I[c] if j == k else A[j, c] + t[j] * U[j, c]
                u[j, c] = (b - a) / n[j]
        m = 0
        big = 0.0
        for i in range(k):
            UU = U[i, 0] * U[i, 0] + U[i, 1] * U[i, 1] + U[i, 2] * U[i, 2]
            uin = u[i, 0] * U[i, 0] + u[i, 1] * U[i, 1] + u[i, 2] * U[i, 2]
            uout = u[i + 1, 0] * U[i, 0] + u[i + 1, 1] * U[i, 1] + u[i + 1, 2] * U[i, 2]
            grad[i] = ((u[i, 0] - u[i + 1, 0]) * U[i, 0] + (u[i, 1] - u[i + 1, 1]) * U[i, 1]
                       + (u[i, 2] - u[i + 1, 2]) * U[i, 2])  # the difference first, as it vanishes
            diag[i] = (UU - uin * uin) / n[i] + (UU - uout * uout) / n[i + 1]
            if i + 1 < k:
                UU1 = U[i, 0] * U[i + 1, 0] + U[i, 1] * U[i + 1, 1] + U[i, 2] * U[i + 1, 2]
                uin1 = u[i + 1, 0] * U[i + 1, 0] + u[i + 1, 1] * U[i + 1, 1] + u[i + 1, 2] * U[i + 1, 2]
                off[i] = -(UU1 - uout * uin1) / n[i + 1]
            if movable[i] and not (t[i] <= 0.0 and grad[i] > 0.0) and not (t[i] >= 1.0 and grad[i] < 0.0):
                free[m] = i
                m += 1
                big = max(big, diag[i])
        if m == 0:
            break
        reg = 1e-12 * max(big, 1e-300)
        ok = True  # Thomas elimination of the free parameters' tridiagonal system
        for j in range(m):
            i = free[j]
            d = diag[i] + reg
            r = grad[i]
            if j > 0 and free[j - 1] == i - 1:
                o = off[i - 1]
                d -= o * sub[j - 1]
                r -= o * rhs[j - 1]
            if not d > 0.0:
                ok = False
                break
            sub[j] = off[i] / d if (j + 1 < m and free[j + 1] == i + 1) else 0.0
            rhs[j] = r / d
        if ok:
            for j in range(m - 1, -1, -1):
                step[j] = rhs[j] - (sub[j] * step[j + 1] if j + 1 < m else 0.0)
        else:
            for j in range(m):
                step[j] = grad[free[j]] / max(diag[free[j]], 1e-300)
        alpha = 1.0
        moved = False
        Lt = L
        for _ in range(halvings):
            for i in range(k):
                trial[i] = t[i]
            for j in range(m):
                i = free[j]
                trial[i] = min(max(t[i] - alpha * step[j], 0.0), 1.0)
            nt[0] = floor
            Lt = _taut_length(O, I, A, U, trial, nt)
            if Lt < L:
                moved = True
                break
            alpha *= 0.5
        if not moved:
            break
        gain = L - Lt
        for i in range(k):
            t[i] = trial[i]
        for j in range(k + 1):
            n[j] = nt[j]
        L = Lt
        if gain <= rtol * L:
            break
    return t


def polish(graph: VisibilityGraph, O: Any, I: Any, candidate: Candidate) -> Candidate:
    """The candidate pulled taut along the edges its nodes lie on (never longer, still outside).

    Each Steiner node of the path slides along its mesh edge (a vertex stays):
    with the sequence of edges fixed, the length is a sum of norms of affine
    functions of the edge parameters, a convex function on the box [0, 1]^k,
    minimized by projected Newton (:func:`_taut_parameters`).  On-surface
    moves stay on their faces (both ends stay on that face's boundary);
    bridges join vertices and do not move; the free moves from O and to I are
    tested again (:func:`segments_clear`) and, if one is blocked, the step
    back to the graph path is halved until they clear (by convexity the
    length stays at most the graph path's).  Most of the Steiner zigzag goes;
    what is left is where the path would leave the graph's edge sequence (at
    a vertex).
    """
    O, I = _point("O", O), _point("I", I)
    found = _polished(graph, O, I, candidate)
    if found is None:
        return candidate
    return _candidate(graph, O, I, np.asarray(candidate.nodes, np.int64), float(np.linalg.norm(I - O)), found[1])


def polished_in_order(graph: VisibilityGraph, O: Any, I: Any, candidates):
    """The candidates pulled taut (:func:`polish`), shortest first, each built only when asked for
    (a caller that takes the first one that verifies builds one or two)."""
    O, I = _point("O", O), _point("I", I)
    chord = float(np.linalg.norm(I - O))
    ranked = []
    for k, c in enumerate(candidates):
        found = _polished(graph, O, I, c)
        ranked.append((c.length if found is None else found[0], k, c, None if found is None else found[1]))
    ranked.sort(key=lambda x: (x[0], x[1]))
    for _, _, c, t in ranked:
        yield c if t is None else _candidate(graph, O, I, np.asarray(c.nodes, np.int64), chord, t)


def _polished(g: VisibilityGraph, O, I, candidate: Candidate):
    """(length, edge parameters) of the candidate pulled taut (see :func:`polish`), or None when it
    stays as it is."""
    inner = np.asarray(candidate.nodes, np.int64)
    if len(inner) == 0:
        return None
    ends = g.node_ends[inner]
    movable = np.flatnonzero(ends[:, 0] != ends[:, 1])
    t0 = g.node_t[inner].astype(np.float64)
    if len(movable) == 0:
        return None
    A = g.V[ends[:, 0]]
    U = g.V[ends[:, 1]] - A
    best = _taut_parameters(O, I, A, U, t0, movable, max(candidate.length, 1e-300))
    step = best[movable] - t0[movable]
    chord = float(np.linalg.norm(I - O))
    delta = defaults.GLOBAL_SEGMENT_SHIFT_RTOL * g.mean_edge_length
    for _ in range(defaults.GLOBAL_POLISH_HALVINGS):
        t = t0.copy()
        t[movable] += step
        X = _positions(g, inner[[0, -1]], t[[0, -1]])
        starts = X + (delta / np.maximum(np.linalg.norm([O, I] - X, axis=1), 1e-300))[:, None] * ([O, I] - X)
        if segments_clear(g.V, g.F, g.centroids, g.radii, starts, np.array([O, I])).all():
            pts = np.concatenate([O[None], _positions(g, inner, t), I[None]])
            length = max(float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()), chord)  # as _candidate's
            if length <= candidate.length:
                return length, t
        step *= 0.5
    return None


# --------------------------------------------------------------------------- warm steps: a per-step bound
class DistanceField(NamedTuple):
    """Graph distances from one endpoint to every node (:func:`distance_field`).

    Attributes
    ----------
    source : (3,) float64
        The endpoint the distances are measured from.
    at_insertion : bool
        Whether ``source`` is the cable's insertion I (else its origin O).
    dist : (N,) float64
        Length of the shortest graph path from ``source`` to each node (inf where the graph
        does not reach).
    pred : (N,) int64
        The node before each node on that path (-1 at the nodes joined to ``source`` by a free move).
    """

    source: np.ndarray
    at_insertion: bool
    dist: np.ndarray
    pred: np.ndarray


def distance_field(graph: VisibilityGraph, X: Any, *, at_insertion: bool) -> DistanceField:
    """The graph distances from endpoint X (outside the solid) to every node.

    One unbounded Dijkstra search from the nodes X sees by a free move that
    crosses no face (the same moves :func:`cable_candidates` uses).  With the
    field of I, :func:`field_path` gives the shortest graph path from any
    other point O in a few segment tests: what a warm step uses to know,
    every step, whether a path shorter than the followed branch exists.
    """
    g = graph
    X = _point("X", X)
    moves = _FreeMoves(g, X)
    moves.check_all()
    src, length = moves.usable(verified=True)
    if len(src) == 0:
        return DistanceField(X, bool(at_insertion), np.full(g.n_nodes, np.inf), np.full(g.n_nodes, -1, np.int64))
    dist, pred, _, _ = bounded_dijkstra(g.indptr, g.indices, g.data, src, length, np.zeros(0, np.int64),
                                        np.zeros(0), 0.0)
    return DistanceField(X, bool(at_insertion), dist, pred)


def field_bound(graph: VisibilityGraph, field: DistanceField, Y: Any, below: float = np.inf
                ) -> tuple[float, int] | None:
    """The shortest graph path between Y and the field's source, if shorter than ``below``.

    Over the nodes x on the contour seen from Y whose free move to Y crosses
    no face, the least ``|Y - x| + field.dist[x]``: the length of a valid path
    outside the solid, so an upper bound on the shortest cable.  Only the
    nodes whose total is below ``below`` are looked at, in order of increasing
    total, so the first clear move gives the answer.

    Returns
    -------
    (length, node) or None
        None when no such path is shorter than ``below``.
    """
    g = graph
    Y = _point("Y", Y)
    tol = defaults.GLOBAL_FACING_RTOL * g.mean_edge_length
    nodes, total = _field_candidates(g.nodes, field.dist, g.node_faces, g.face_normals, g.face_offsets, Y,
                                     float(below), tol)
    if len(nodes) == 0:
        return None
    order = np.argsort(total)
    nodes, total = nodes[order], total[order]
    delta = defaults.GLOBAL_SEGMENT_SHIFT_RTOL * g.mean_edge_length
    chunk = defaults.WATCH_MOVE_CHUNK
    for lo in range(0, len(nodes), chunk):
        part = nodes[lo:lo + chunk]
        x = g.nodes[part]
        d = Y - x
        start = x + (delta / np.maximum(np.linalg.norm(d, axis=1), 1e-300))[:, None] * d
        clear = segments_clear(g.V, g.F, g.centroids, g.radii, start, np.broadcast_to(Y, start.shape))
        if clear.any():
            k = int(np.argmax(clear))
            return float(total[lo + k]), int(part[k])
    return None


@kernel
def _field_candidates(nodes, dist, node_faces, face_normals, face_offsets, Y, below, tol):  # pragma: no cover
    """The nodes on the contour seen from Y (as :func:`_contour_nodes`) with |Y - x| + dist[x] < below,
    and those totals (compiled: one pass over the nodes)."""
    n = nodes.shape[0]
    out = np.empty(n, np.int64)
    tot = np.empty(n)
    count = 0
    for i in range(n):
        if not dist[i] < below:
            continue
        dx, dy, dz = nodes[i, 0] - Y[0], nodes[i, 1] - Y[1], nodes[i, 2] - Y[2]
        t = dist[i] + np.sqrt(dx * dx + dy * dy + dz * dz)
        if not t < below:
            continue
        big, small = -np.inf, np.inf
        for c in range(node_faces.shape[1]):
            f = node_faces[i, c]
            if f < 0:
                continue
            h = (face_normals[f, 0] * Y[0] + face_normals[f, 1] * Y[1] + face_normals[f, 2] * Y[2]
                 - face_offsets[f])
            big = max(big, h)
            small = min(small, h)
        if big >= -tol and small <= tol:
            out[count] = i
            tot[count] = t
            count += 1
    return out[:count], tot[:count]


def field_path(graph: VisibilityGraph, field: DistanceField, Y: Any, found: tuple | None = None
               ) -> Candidate | None:
    """The shortest graph path between Y and the field's source (:func:`field_bound`) as a
    :class:`Candidate` from O to I (Y is the other endpoint); None when there is none.
    ``found``: what :func:`field_bound` returned for Y, when the caller has it."""
    Y = _point("Y", Y)
    found = field_bound(graph, field, Y) if found is None else found
    if found is None:
        return None
    inner = _chain(found[1], field.pred)
    if not field.at_insertion:
        inner = inner[::-1]
    O, I = (Y, field.source) if field.at_insertion else (field.source, Y)
    return _candidate(graph, O, I, inner, float(np.linalg.norm(I - O)))


def field_variants(graph: VisibilityGraph, field: DistanceField, Y: Any, variants: int) -> list[Candidate]:
    """The shortest graph path between Y and the field's source and up to ``variants`` local
    variants of it, shortest first: :func:`cable_candidates` (``count=1``) with the distances from
    the source read from its field instead of searched again.

    Only what lies within ``GLOBAL_VARIANT_EXCESS`` of the optimum is searched (the variants'
    window): a path through the free move from Y to x is at least ``|Y - x| + field.dist[x]``, so
    the moves above that window are not tested, and the search from Y stops there.  A warm step
    whose other endpoint stays put (its field kept in the warm state) pays one bounded search.
    """
    g = graph
    Y = _point("Y", Y)
    X = field.source
    O, I = (Y, X) if field.at_insertion else (X, Y)
    chord = float(np.linalg.norm(I - O))
    if chord == 0.0 or segments_clear(g.V, g.F, g.centroids, g.radii, O[None], I[None])[0]:
        return [Candidate(chord, (), (), np.array([O, I]))]
    found = field_bound(g, field, Y)
    if found is None:
        return []
    excess = defaults.GLOBAL_VARIANT_EXCESS
    moves = _FreeMoves(g, Y)
    through = moves.length + field.dist[moves.nodes]
    moves.state[(moves.state == 0) & ~(through <= (1.0 + excess) * found[0])] = -1
    moves.check_all()
    src, length = moves.usable(verified=True)
    ends = np.flatnonzero((field.pred < 0) & np.isfinite(field.dist))  # the nodes the source sees
    if len(src) == 0 or len(ends) == 0:
        return []
    d_y, p_y, best, last = bounded_dijkstra(g.indptr, g.indices, g.data, src, length, ends, field.dist[ends],
                                            excess)
    if last < 0:
        return []
    if field.at_insertion:  # Y = O: the search runs from O
        d_o, p_o, d_i, p_i = d_y, p_y, field.dist, field.pred
        path = _chain(last, p_o)[::-1]
    else:
        d_o, p_o, d_i, p_i = field.dist, field.pred, d_y, p_y
        path = _chain(last, p_i)
    out = [_candidate(g, O, I, path, chord)]
    if variants:
        out += _variants(g, O, I, path, d_o + d_i, p_o, p_i, best, chord, variants)
    return sorted(out, key=lambda c: c.length)


def reroute(graph: VisibilityGraph, O: Any, I: Any, nodes: Any) -> Candidate | None:
    """The graph path through ``nodes`` (a candidate's inner nodes) with new endpoints O and I, or
    None when its free move from O or to I now meets a face (then it is no path outside the solid).

    A warm step keeps its last taut path's nodes this way: pulled taut again
    (:func:`polish`) it continues that path where the graph's shortest path
    has moved to another edge sequence.
    """
    g = graph
    O, I = _point("O", O), _point("I", I)
    inner = np.asarray(nodes, np.int64)
    if len(inner) == 0:
        return None
    X = g.nodes[inner[[0, -1]]]
    ends = np.array([O, I])
    d = ends - X
    delta = defaults.GLOBAL_SEGMENT_SHIFT_RTOL * g.mean_edge_length
    starts = X + (delta / np.maximum(np.linalg.norm(d, axis=1), 1e-300))[:, None] * d
    if not segments_clear(g.V, g.F, g.centroids, g.radii, starts, ends).all():
        return None
    return _candidate(g, O, I, inner, float(np.linalg.norm(I - O)))
