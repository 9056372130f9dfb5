"""Mesh repair: welding coincident vertices on load, and the well-known fixes of :func:`repair_mesh`.

Every change is counted in a :class:`RepairReport`; nothing is dropped silently.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import defaults
from ..errors import MeshError
from .measures import mean_edge
from .topology import edge_topology
from .validation import coerce_arrays, first_indices


@dataclass
class RepairReport:
    """What loading and :func:`repair_mesh` changed.  Every list holds original indices."""

    merged_vertices: int = 0
    dropped_faces: dict = field(default_factory=dict)
    removed_vertices: int = 0
    flipped_faces: int = 0
    filled_holes: int = 0
    added_faces: int = 0
    #: Exactly coincident vertices welded on load (formats in ``defaults.WELD_SUFFIXES``).
    welded_vertices: int = 0
    #: True when every face was flipped because the mesh was inside out.
    inside_out: bool = False

    @property
    def changed(self) -> bool:
        return bool(
            self.merged_vertices or self.dropped_faces or self.removed_vertices
            or self.flipped_faces or self.filled_holes or self.welded_vertices
        )

    def __str__(self) -> str:
        if not self.changed:
            return "repair: nothing to change"
        parts = []
        if self.welded_vertices:
            parts.append(f"welded {self.welded_vertices} coincident vertices on load")
        if self.merged_vertices:
            parts.append(f"merged {self.merged_vertices} duplicate vertices")
        for reason, faces in self.dropped_faces.items():
            parts.append(f"dropped {len(faces)} {reason} faces (first: {first_indices(np.array(faces))})")
        if self.removed_vertices:
            parts.append(f"removed {self.removed_vertices} unreferenced vertices")
        if self.flipped_faces:
            what = " (the mesh was inside out)" if self.inside_out else ""
            parts.append(f"flipped {self.flipped_faces} faces to a consistent outward winding{what}")
        if self.filled_holes:
            parts.append(f"filled {self.filled_holes} holes with {self.added_faces} faces")
        return "repair: " + "; ".join(parts)


def weld_coincident(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Merge vertices with bit-identical coordinates (what STL stores for a shared corner).

    Vertices keep the order of their first occurrence.

    Returns
    -------
    V : (n', 3) float64
    F : (m, 3) int64
    welded : int
        How many vertices were merged into another (n - n').
    """
    V = np.asarray(V, dtype=np.float64)
    _, first, inverse = np.unique(V, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    remap = rank[inverse.ravel()]
    return V[first[order]], remap[np.asarray(F, dtype=np.int64)], int(len(V) - len(first))


def repair_mesh(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, RepairReport]:
    """Apply the well-known fixes and report them.

    In order: drop faces with non-finite vertices, merge vertices closer than
    ``MERGE_RTOL`` of the bounding-box diagonal, drop faces that repeat a vertex,
    zero-area and duplicate faces, peel faces off non-manifold edges (the
    faces most out of line with the edge's other faces go first), fill the
    holes left behind with fans, remove unreferenced vertices, and orient
    every connected component consistently with outward normals (an inside-out
    mesh is flipped, and ``report.inside_out`` says so).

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
    h = mean_edge(V, F) if len(F) else 0.0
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
    report.inside_out = bool(m) and report.flipped_faces == m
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
            raise MeshError(f"cannot fill the hole at vertex {int(b)}: its boundary must be a simple loop; "
                            f"got two boundary edges leaving vertex {int(b)}")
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
                raise MeshError(f"cannot fill the hole through vertex {v}: its boundary must close; "
                                f"got a boundary path that ends at vertex {v}")
        holes += 1
        pts = V[loop]
        apex = int(np.argmin(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))
        ring = loop[apex:] + loop[:apex]
        for i in range(1, len(ring) - 1):
            new_faces.append([ring[0], ring[i], ring[i + 1]])
    return np.vstack([F, np.array(new_faces, dtype=np.int64)]), len(new_faces), holes
