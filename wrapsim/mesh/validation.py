"""Checks that a triangle mesh is a closed, consistently oriented 2-manifold, and repairs.

wrapsim's operators and surface walks assume a closed oriented manifold:
every edge shared by exactly two faces traversing it in opposite directions,
every vertex surrounded by a single fan of faces.  :func:`check_mesh` raises a
:class:`~wrapsim.MeshError` naming the first problem it finds, how many
elements have it and the first offending indices.  :func:`repair_mesh` applies
the well-known fixes and reports every change; it never drops data silently.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .. import defaults
from ..errors import MeshError


def _first(indices: np.ndarray) -> str:
    idx = np.asarray(indices).ravel()[: defaults.MAX_REPORTED]
    return ", ".join(str(int(i)) for i in idx)


def coerce_arrays(V, F) -> tuple[np.ndarray, np.ndarray]:
    """Convert to (n,3) float64 vertices and (m,3) int64 faces, checking shapes only.

    Never modifies its inputs; always returns new arrays.
    """
    V = np.array(V, dtype=np.float64, copy=True)
    F_in = np.asarray(F)
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshError(f"vertices must have shape (n, 3); got {V.shape}")
    if F_in.ndim != 2 or F_in.shape[1] != 3:
        raise MeshError(f"faces must have shape (m, 3); got {F_in.shape}")
    if len(V) == 0 or len(F_in) == 0:
        raise MeshError(f"a surface needs vertices and faces; got {len(V)} vertices and {len(F_in)} faces")
    if F_in.dtype.kind not in "iu":
        if F_in.dtype.kind == "f" and np.all(np.isfinite(F_in)) and np.all(F_in == np.round(F_in)):
            F_in = F_in.astype(np.int64)
        else:
            raise MeshError(f"faces must hold integer vertex indices; got dtype {F_in.dtype}")
    return V, np.array(F_in, dtype=np.int64, copy=True)


def edge_topology(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undirected edges of a face list.

    Returns
    -------
    edges : (e, 2) int64
        Unique undirected edges, sorted vertex pairs.
    face_edge : (m, 3) int64
        Index into ``edges`` of the edge opposite each corner of each face
        (corner k is opposite the edge (k+1, k+2)).
    counts : (e,) int64
        How many faces use each edge.
    """
    m = len(F)
    directed = np.stack([F[:, [1, 2]], F[:, [2, 0]], F[:, [0, 1]]], axis=1).reshape(-1, 2)
    keys = np.sort(directed, axis=1)
    edges, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    return edges, inverse.reshape(m, 3), counts


def check_mesh(V: np.ndarray, F: np.ndarray) -> None:
    """Raise :class:`MeshError` unless (V, F) is a closed, oriented, manifold triangle mesh.

    Parameters
    ----------
    V : (n, 3) float64
        Vertex coordinates.
    F : (m, 3) int64
        Triangles as vertex indices.

    Raises
    ------
    MeshError
        For the first failed check, in this order: non-finite coordinates,
        out-of-range indices, repeated indices in a face, unreferenced
        vertices, zero-area faces, non-manifold edges, open boundaries,
        inconsistent winding, non-manifold vertices.
    """
    n = len(V)
    bad = np.flatnonzero(~np.all(np.isfinite(V), axis=1))
    if len(bad):
        raise MeshError(f"{len(bad)} vertices have non-finite coordinates (first: {_first(bad)})")
    bad = np.flatnonzero(np.any((F < 0) | (F >= n), axis=1))
    if len(bad):
        raise MeshError(
            f"{len(bad)} faces have vertex indices outside [0, {n - 1}] (first faces: {_first(bad)}; "
            f"values: {_first(F[bad[0]])})"
        )
    bad = np.flatnonzero((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0]))
    if len(bad):
        raise MeshError(f"{len(bad)} faces repeat a vertex index (first: {_first(bad)})")
    used = np.zeros(n, bool)
    used[F.ravel()] = True
    bad = np.flatnonzero(~used)
    if len(bad):
        raise MeshError(f"{len(bad)} vertices belong to no face (first: {_first(bad)})")
    area2 = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    h = _mean_edge(V, F)
    bad = np.flatnonzero(area2 <= 2.0 * defaults.ZERO_AREA_RTOL * h * h)
    if len(bad):
        raise MeshError(f"{len(bad)} faces have zero area (first: {_first(bad)})")
    edges, face_edge, counts = edge_topology(F)
    bad = np.flatnonzero(counts > 2)
    if len(bad):
        raise MeshError(
            f"{len(bad)} non-manifold edges are shared by more than two faces "
            f"(first vertex pairs: {'; '.join(str(tuple(int(x) for x in edges[i])) for i in bad[:defaults.MAX_REPORTED])})"
        )
    bad = np.flatnonzero(counts == 1)
    if len(bad):
        raise MeshError(
            f"the surface is open: {len(bad)} boundary edges belong to one face only "
            f"(first vertex pairs: {'; '.join(str(tuple(int(x) for x in edges[i])) for i in bad[:defaults.MAX_REPORTED])})"
        )
    bad_faces = _winding_conflicts(F, face_edge, len(edges))
    if len(bad_faces):
        raise MeshError(
            f"inconsistent winding: {len(bad_faces)} faces traverse a shared edge in the same direction "
            f"as their neighbour (first faces: {_first(bad_faces)})"
        )
    bad = _nonmanifold_vertices(F, n)
    if len(bad):
        raise MeshError(f"{len(bad)} non-manifold vertices join separate fans of faces (first: {_first(bad)})")


def _mean_edge(V: np.ndarray, F: np.ndarray) -> float:
    e = np.concatenate([V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 1]], V[F[:, 0]] - V[F[:, 2]]])
    return float(np.mean(np.linalg.norm(e, axis=1)))


def _winding_conflicts(F: np.ndarray, face_edge: np.ndarray, n_edges: int) -> np.ndarray:
    """Faces whose directed edge (a->b) also appears, same direction, in another face."""
    directed = np.stack([F[:, [1, 2]], F[:, [2, 0]], F[:, [0, 1]]], axis=1).reshape(-1, 2)
    forward = directed[:, 0] < directed[:, 1]
    e = face_edge.ravel()
    nf = np.bincount(e[forward], minlength=n_edges)
    nb = np.bincount(e[~forward], minlength=n_edges)
    conflict = (nf > 1) | (nb > 1)
    return np.unique(np.flatnonzero(conflict[e]) // 3)


def _nonmanifold_vertices(F: np.ndarray, n: int) -> np.ndarray:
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


@dataclass
class RepairReport:
    """What :func:`repair_mesh` changed.  Every list holds original indices."""

    merged_vertices: int = 0
    dropped_faces: dict = field(default_factory=dict)
    removed_vertices: int = 0
    flipped_faces: int = 0
    filled_holes: int = 0
    added_faces: int = 0

    @property
    def changed(self) -> bool:
        return bool(
            self.merged_vertices or self.dropped_faces or self.removed_vertices
            or self.flipped_faces or self.filled_holes
        )

    def __str__(self) -> str:
        if not self.changed:
            return "repair: nothing to change"
        parts = []
        if self.merged_vertices:
            parts.append(f"merged {self.merged_vertices} duplicate vertices")
        for reason, faces in self.dropped_faces.items():
            parts.append(f"dropped {len(faces)} {reason} faces (first: {_first(np.array(faces))})")
        if self.removed_vertices:
            parts.append(f"removed {self.removed_vertices} unreferenced vertices")
        if self.flipped_faces:
            parts.append(f"flipped {self.flipped_faces} faces to a consistent outward winding")
        if self.filled_holes:
            parts.append(f"filled {self.filled_holes} holes with {self.added_faces} faces")
        return "repair: " + "; ".join(parts)


def repair_mesh(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, RepairReport]:
    """Apply the well-known fixes and report them.

    In order: drop faces with non-finite vertices, merge vertices closer than
    ``MERGE_RTOL`` of the bounding-box diagonal, drop faces that repeat a vertex,
    zero-area and duplicate faces, peel faces off non-manifold edges (the
    faces most out of line with the edge's other faces go first), fill the
    holes left behind with fans, remove unreferenced vertices, and orient
    every connected component consistently with outward normals.

    Returns
    -------
    V : (n', 3) float64
    F : (m', 3) int64
    report : RepairReport
    """
    V, F = coerce_arrays(V, F)
    report = RepairReport()
    finite = np.all(np.isfinite(V), axis=1)
    in_range = np.all((F >= 0) & (F < len(V)), axis=1)
    keep = in_range.copy()
    keep[in_range] = np.all(finite[F[in_range]], axis=1)
    _drop(report, "out-of-range or non-finite", ~keep, np.arange(len(F)))
    F, ids = F[keep], np.flatnonzero(keep)

    # Merge duplicate vertices.
    good = np.flatnonzero(finite)
    diag = float(np.linalg.norm(np.ptp(V[good], axis=0))) if len(good) else 1.0
    quantum = max(defaults.MERGE_RTOL * diag, np.finfo(float).tiny)
    keys = np.round(V[good] / quantum).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    remap = np.arange(len(V))
    remap[good] = good[first[inverse.ravel()]]
    report.merged_vertices = int(np.sum(remap[good] != good))
    F = remap[F]

    bad = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    _drop(report, "repeated-vertex", bad, ids)
    F, ids = F[~bad], ids[~bad]
    h = _mean_edge(V, F) if len(F) else 0.0
    area2 = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    bad = area2 <= 2.0 * defaults.ZERO_AREA_RTOL * h * h
    _drop(report, "zero-area", bad, ids)
    F, ids = F[~bad], ids[~bad]
    _, first = np.unique(np.sort(F, axis=1), axis=0, return_index=True)
    bad = np.ones(len(F), bool)
    bad[first] = False
    _drop(report, "duplicate", bad, ids)
    F, ids = F[~bad], ids[~bad]

    bad = _nonmanifold_edge_faces(V, F)
    _drop(report, "non-manifold-edge", bad, ids)
    F, ids = F[~bad], ids[~bad]

    F = _orient(V, F, report)
    F, added, holes = _fill_holes(V, F)
    report.filled_holes, report.added_faces = holes, added
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    report.removed_vertices = int(np.sum(~used)) - report.merged_vertices
    new_index = np.cumsum(used) - 1
    return V[used], new_index[F], report


def _drop(report: RepairReport, reason: str, mask: np.ndarray, ids: np.ndarray) -> None:
    if np.any(mask):
        report.dropped_faces[reason] = ids[mask].tolist()


def _nonmanifold_edge_faces(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Faces to remove so that no edge has more than two faces.

    At an edge shared by k > 2 faces, keep the pair of faces that are most
    nearly opposite (the pair that forms the flattest, most surface-like
    continuation) and mark the rest.  Repeats until no such edge is left.
    """
    remove = np.zeros(len(F), bool)
    normals = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    while True:
        alive = np.flatnonzero(~remove)
        edges, face_edge, counts = edge_topology(F[alive])
        crowded = np.flatnonzero(counts > 2)
        if len(crowded) == 0:
            return remove
        e = crowded[0]
        faces = alive[np.flatnonzero(np.any(face_edge == e, axis=1))]
        best, best_score = None, -np.inf
        for i in range(len(faces)):
            for j in range(i + 1, len(faces)):
                # Agreeing normals (after orientation) mean a smooth continuation.
                score = abs(float(normals[faces[i]] @ normals[faces[j]]))
                if score > best_score:
                    best, best_score = (faces[i], faces[j]), score
        for f in faces:
            if f not in best:
                remove[f] = True


def _orient(V: np.ndarray, F: np.ndarray, report: RepairReport) -> np.ndarray:
    """Make the winding consistent per component, then outward (positive volume)."""
    F = F.copy()
    m = len(F)
    edges, face_edge, counts = edge_topology(F)
    # Faces adjacent through manifold edges.
    owners = [[] for _ in range(len(edges))]
    for f in range(m):
        for k in range(3):
            owners[face_edge[f, k]].append((f, k))
    flipped = np.zeros(m, bool)
    visited = np.zeros(m, bool)
    components = []
    for seed in range(m):
        if visited[seed]:
            continue
        visited[seed] = True
        stack, comp = [seed], [seed]
        while stack:
            f = stack.pop()
            for k in range(3):
                pair = owners[face_edge[f, k]]
                if len(pair) != 2:
                    continue
                (g, kg) = pair[0] if pair[1][0] == f else pair[1]
                if visited[g]:
                    continue
                a, b = F[f, (k + 1) % 3], F[f, (k + 2) % 3]
                c, d = F[g, (kg + 1) % 3], F[g, (kg + 2) % 3]
                if (a, b) == (c, d):  # same direction: flip g
                    F[g, [1, 2]] = F[g, [2, 1]]
                    flipped[g] = ~flipped[g]
                visited[g] = True
                stack.append(g)
                comp.append(g)
        components.append(np.array(comp))
    for comp in components:
        tri = V[F[comp]]
        volume = np.sum(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])))
        if volume < 0:
            F[comp] = F[comp][:, [0, 2, 1]]
            flipped[comp] = ~flipped[comp]
    report.flipped_faces = int(np.sum(flipped))
    return F


def _fill_holes(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, int, int]:
    """Close every boundary loop with a fan around its centroid-nearest vertex."""
    edges, face_edge, counts = edge_topology(F)
    boundary = np.flatnonzero(counts == 1)
    if len(boundary) == 0:
        return F, 0, 0
    # Directed boundary edges as they appear in their face; the hole runs the other way.
    directed = np.stack([F[:, [1, 2]], F[:, [2, 0]], F[:, [0, 1]]], axis=1).reshape(-1, 2)
    is_boundary = np.isin(face_edge.ravel(), boundary)
    nxt = {}
    for a, b in directed[is_boundary]:
        if int(b) in nxt:  # a vertex with two outgoing hole edges: cannot fill simply
            raise MeshError(f"cannot fill the hole at vertex {int(b)}: its boundary is not a simple loop")
        nxt[int(b)] = int(a)
    new_faces, holes = [], 0
    while nxt:
        start = next(iter(nxt))
        loop = [start]
        while True:
            v = nxt.pop(loop[-1])
            if v == start:
                break
            loop.append(v)
            if v not in nxt:
                raise MeshError(f"cannot fill the hole through vertex {v}: its boundary does not close")
        holes += 1
        pts = V[loop]
        apex = int(np.argmin(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))
        ring = loop[apex:] + loop[:apex]
        for i in range(1, len(ring) - 1):
            new_faces.append([ring[0], ring[i], ring[i + 1]])
    return np.vstack([F, np.array(new_faces, dtype=np.int64)]), len(new_faces), holes
