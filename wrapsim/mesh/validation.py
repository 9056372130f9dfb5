"""Checks that a triangle mesh is a closed, consistently and outward oriented 2-manifold.

wrapsim's operators and surface walks assume a closed oriented manifold:
every edge shared by exactly two faces traversing it in opposite directions,
every vertex surrounded by a single fan of faces, faces wound counter-clockwise
seen from outside (positive enclosed volume).  :func:`check_mesh` raises a
:class:`~wrapsim.MeshError` naming the first problem it finds, how many
elements have it and the first offending indices.  Fixes live in
:mod:`wrapsim.mesh.repair`.
"""

from __future__ import annotations

import numpy as np

from .. import defaults
from ..errors import MeshError
from .measures import mean_edge, signed_volume
from .topology import edge_topology, nonmanifold_vertices, winding_conflicts


def first_indices(indices: np.ndarray) -> str:
    """The first ``defaults.MAX_REPORTED`` indices, comma-separated, for messages."""
    idx = np.asarray(indices).ravel()[: defaults.MAX_REPORTED]
    return ", ".join(str(int(i)) for i in idx)


def coerce_arrays(V, F) -> tuple[np.ndarray, np.ndarray]:
    """Convert to (n,3) float64 vertices and (m,3) int64 faces, checking shapes only.

    Never modifies its inputs; always returns new arrays.
    """
    try:
        V = np.array(V, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as err:
        raise MeshError(f"vertices must be an (n, 3) array of numbers; got {type(V).__name__}") from err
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


def _pairs(edges: np.ndarray, bad: np.ndarray) -> str:
    return "; ".join(str(tuple(int(x) for x in edges[i])) for i in bad[:defaults.MAX_REPORTED])


def check_mesh(V: np.ndarray, F: np.ndarray) -> None:
    """Raise :class:`MeshError` unless (V, F) is a closed, outward oriented, manifold triangle mesh.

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
        inconsistent winding, non-manifold vertices, inside-out winding
        (enclosed volume not positive).
    """
    n = len(V)
    bad = np.flatnonzero(~np.all(np.isfinite(V), axis=1))
    if len(bad):
        raise MeshError(f"{len(bad)} vertices have non-finite coordinates (first: {first_indices(bad)})")
    bad = np.flatnonzero(np.any((F < 0) | (F >= n), axis=1))
    if len(bad):
        raise MeshError(
            f"{len(bad)} faces have vertex indices outside [0, {n - 1}] (first faces: {first_indices(bad)}; "
            f"values: {first_indices(F[bad[0]])})"
        )
    bad = np.flatnonzero((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0]))
    if len(bad):
        raise MeshError(f"{len(bad)} faces repeat a vertex index (first: {first_indices(bad)})")
    used = np.zeros(n, bool)
    used[F.ravel()] = True
    bad = np.flatnonzero(~used)
    if len(bad):
        raise MeshError(f"{len(bad)} vertices belong to no face (first: {first_indices(bad)})")
    area2 = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    h = mean_edge(V, F)
    bad = np.flatnonzero(area2 <= 2.0 * defaults.ZERO_AREA_RTOL * h * h)
    if len(bad):
        raise MeshError(f"{len(bad)} faces have zero area (first: {first_indices(bad)})")
    edges, face_edge, counts = edge_topology(F)
    bad = np.flatnonzero(counts > 2)
    if len(bad):
        raise MeshError(
            f"{len(bad)} non-manifold edges are shared by more than two faces (first vertex pairs: {_pairs(edges, bad)})")
    bad = np.flatnonzero(counts == 1)
    if len(bad):
        raise MeshError(
            f"the surface is open: {len(bad)} boundary edges belong to one face only "
            f"(first vertex pairs: {_pairs(edges, bad)})"
        )
    bad_faces = winding_conflicts(F, face_edge, len(edges))
    if len(bad_faces):
        raise MeshError(
            f"inconsistent winding: {len(bad_faces)} faces traverse a shared edge in the same direction "
            f"as their neighbour (first faces: {first_indices(bad_faces)})"
        )
    bad = nonmanifold_vertices(F, n)
    if len(bad):
        raise MeshError(f"{len(bad)} non-manifold vertices join separate fans of faces (first: {first_indices(bad)})")
    volume = signed_volume(V, F)
    if not volume > 0:
        raise MeshError(
            f"the surface is inside out: its faces must wind counter-clockwise seen from outside "
            f"(positive enclosed volume); got an enclosed volume of {volume:.6g} (coordinate units cubed). "
            "Load it with repair=True to flip every face"
        )
