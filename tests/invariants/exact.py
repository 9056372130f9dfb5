"""Exact polyhedral geodesics between two surface points: the shortest of two independent solvers.

- potpourri3d's ``EdgeFlipGeodesicSolver`` (Sharp & Crane 2020, "You can find
  geodesic paths in triangle meshes by just flipping edges") shortens the
  Dijkstra path between two *vertices* to a straight polyhedral geodesic.
  That geodesic is only locally shortest: it keeps the Dijkstra path's side
  of every ridge, and on the shipped femur it can be 2 % longer than the
  shortest one (measured).
- pygeodesic's ``PyGeodesicAlgorithmExact`` (Mitchell, Mount and
  Papadimitriou's exact algorithm, Kirsanov's implementation) gives the
  globally shortest polyhedral geodesic.

:func:`exact_geodesic` returns the shorter of the two (both are paths on the
surface, so the shorter is the better reference; the two agree to round-off
where the edge-flip path is the shortest).
Contact points lie inside faces, so each is first inserted as a vertex:
a point inside a face splits it in three, a point on an edge (a barycentric
coordinate below SNAP) splits the two faces beside that edge, a point at a
corner is that vertex.  Splitting keeps the polyhedron (same surface,
finer triangulation), so the geodesic on the split mesh is the geodesic on
the original one.
"""

from __future__ import annotations

import numpy as np

from .obstacles import MeshModel, obstacle_model

#: Barycentric coordinates below this snap the point onto an edge or corner (moves it < 1e-6 edge).
SNAP = 1e-6


def _insert(V: np.ndarray, F: np.ndarray, parent: np.ndarray, face: int, bary: np.ndarray):
    """Insert the surface point (face, bary) as a vertex; returns V, F, parent, vertex index."""
    bary = np.clip(np.asarray(bary, dtype=np.float64), 0.0, None)
    bary = bary / bary.sum()
    corners = F[face]
    big = bary > 1.0 - SNAP
    if big.any():
        return V, F, parent, int(corners[int(np.argmax(bary))])
    x = bary @ V[corners]
    V = np.vstack([V, x])
    v = len(V) - 1
    small = bary < SNAP
    if small.any():  # on the edge opposite the small coordinate: split both faces beside it
        k = int(np.argmax(small))
        a, b = corners[(k + 1) % 3], corners[(k + 2) % 3]
        keep = np.ones(len(F), dtype=bool)
        new_faces, new_parent = [], []
        for f in np.flatnonzero(np.any(F == a, axis=1) & np.any(F == b, axis=1)):
            tri = list(F[f])
            i = tri.index(a)
            if tri[(i + 1) % 3] == b:  # oriented a -> b -> c
                c = tri[(i + 2) % 3]
                new_faces += [[a, v, c], [v, b, c]]
            else:  # oriented b -> a -> c
                c = tri[(i + 1) % 3]
                new_faces += [[b, v, c], [v, a, c]]
            new_parent += [parent[f], parent[f]]
            keep[f] = False
        F = np.vstack([F[keep], new_faces])
        parent = np.concatenate([parent[keep], new_parent])
        return V, F, parent, v
    a, b, c = corners
    F = np.vstack([np.delete(F, face, axis=0), [[a, b, v], [b, c, v], [c, a, v]]])
    parent = np.concatenate([np.delete(parent, face), [parent[face]] * 3])
    return V, F, parent, v


def _locate(V: np.ndarray, F: np.ndarray, parent: np.ndarray, original_face: int, x: np.ndarray):
    """The current face (child of ``original_face``) holding x and x's barycentric coordinates there."""
    best = None
    for f in np.flatnonzero(parent == original_face):
        A, B, C = V[F[f]]
        M = np.column_stack([B - A, C - A])
        uv, *_ = np.linalg.lstsq(M, x - A, rcond=None)
        bary = np.array([1.0 - uv.sum(), uv[0], uv[1]])
        if best is None or bary.min() > best[1].min():
            best = (int(f), bary)
    return best


def exact_geodesic(obstacle, entry, exit) -> tuple[float, np.ndarray]:
    """Length (m) and polyline of the exact polyhedral geodesic from entry to exit.

    Parameters
    ----------
    obstacle : wrapsim.Surface or MeshModel
    entry, exit : ContactPoint-like
        Anything with ``face`` and ``bary`` (a wrapsim ContactPoint), or a
        ``(face, bary)`` pair.
    """
    import potpourri3d as pp3d

    m = obstacle_model(obstacle)
    if not isinstance(m, MeshModel):
        raise TypeError(f"exact polyhedral geodesics need a mesh; got {m.kind}")
    (fa, ba), (fb, bb) = (_face_bary(p, len(m.F)) for p in (entry, exit))
    V, F, parent = m.V.copy(), m.F.copy(), np.arange(len(m.F))
    xb = bb @ m.V[m.F[fb]]
    V, F, parent, va = _insert(V, F, parent, fa, ba)
    fb2, bb2 = _locate(V, F, parent, fb, xb)
    V, F, parent, vb = _insert(V, F, parent, fb2, bb2)
    if va == vb:
        return 0.0, V[[va, va]]
    path = pp3d.EdgeFlipGeodesicSolver(V, F).find_geodesic_path(va, vb)
    flipped = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    shortest, mmp_path = _mmp(V, F, va, vb)
    if shortest < flipped:
        return shortest, mmp_path
    return flipped, path


def _mmp(V: np.ndarray, F: np.ndarray, va: int, vb: int) -> tuple[float, np.ndarray]:
    """The globally shortest polyhedral geodesic from vertex va to vb (pygeodesic's exact MMP)."""
    from pygeodesic.geodesic import PyGeodesicAlgorithmExact

    distance, path = PyGeodesicAlgorithmExact(np.ascontiguousarray(V, np.float64),
                                              np.ascontiguousarray(F, np.int32)).geodesicDistance(va, vb)
    path = np.asarray(path, np.float64)[::-1]  # pygeodesic lists it from vb to va
    return float(distance), path


def _face_bary(p, n_faces: int) -> tuple[int, np.ndarray]:
    face, bary = (p.face, p.bary) if hasattr(p, "face") else p
    if face is None or bary is None:
        raise ValueError("an exact polyhedral geodesic needs mesh contact points (face and bary)")
    face = int(face)
    bary = np.asarray(bary, dtype=np.float64).reshape(-1)
    if not 0 <= face < n_faces:
        raise ValueError(f"face must lie in [0, {n_faces}); got {face}")
    if bary.shape != (3,) or not np.all(np.isfinite(bary)) or bary.min() < -1e-6 or abs(bary.sum() - 1) > 1e-6:
        raise ValueError(f"bary must be three non-negative numbers summing to 1; got {bary.tolist()}")
    return face, bary
