"""The surface walker: moving points along a triangle mesh by in-plane displacements,
walked across edges.

A surface point is (face, bary).  A displacement Z is a 3-vector in the plane
of the point's face; :func:`walk_kernel` follows it as a straight line on the
surface, and where the line leaves the face through an edge it continues in
the neighbouring face after rotating Z about the shared edge (unfolding), so
that the point never leaves the mesh.  This is how each Newton or Marching
step moves P and Q (paper §2.1: the local parametrization (u, v)).

The walk is a numba kernel (:mod:`wrapsim.compiled`) over the surface's plain
arrays (vertices, faces, face normals, face adjacency, the barycentric inverse
maps), which :class:`SurfaceWalker` prepares once per surface; 3-vectors and
barycentric coordinates travel as tuples of floats, so each kernel has one
compiled signature.
"""

from __future__ import annotations

import numpy as np

from .. import defaults
from ..compiled import frozen, kernel
from ..mesh.surface import Surface


@kernel
def in_plane(normals, face, z0, z1, z2):
    """Z = (z0, z1, z2) projected on the plane of ``face``: Z - (Z.n) n, as a 3-tuple."""
    n0, n1, n2 = normals[face, 0], normals[face, 1], normals[face, 2]
    s = z0 * n0 + z1 * n1 + z2 * n2
    return z0 - s * n0, z1 - s * n1, z2 - s * n2


@kernel
def bary_rate(bary_inverse, face, z0, z1, z2):
    """Barycentric rates (mu, nu, -mu - nu) of the in-plane vector Z in ``face`` (paper eq. 5)."""
    mu = z0 * bary_inverse[face, 0, 0] + z1 * bary_inverse[face, 0, 1] + z2 * bary_inverse[face, 0, 2]
    nu = z0 * bary_inverse[face, 1, 0] + z1 * bary_inverse[face, 1, 1] + z2 * bary_inverse[face, 1, 2]
    return mu, nu, -(mu + nu)


@kernel
def _clean(b0, b1, b2):
    """Clip round-off below zero and renormalize to sum 1."""
    b0 = 0.0 if b0 < 0.0 else b0
    b1 = 0.0 if b1 < 0.0 else b1
    b2 = 0.0 if b2 < 0.0 else b2
    total = b0 + b1 + b2
    return b0 / total, b1 / total, b2 / total


@kernel
def _cross(V, F, normals, adjacency, face, k, b, z):
    """Step over the edge opposite corner k into the neighbour; unfold Z about the edge (Rodrigues).

    ``b`` and ``z`` are 3-tuples; returns (neighbour, its barycentric 3-tuple, Z in its plane)."""
    nb = adjacency[face, k]
    a_vertex, b_vertex = F[face, (k + 1) % 3], F[face, (k + 2) % 3]
    wa, wb = b[(k + 1) % 3], b[(k + 2) % 3]
    new = [0.0, 0.0, 0.0]
    for j in range(3):  # the shared edge's corners keep their weights in the neighbour
        if F[nb, j] == a_vertex:
            new[j] = wa
        elif F[nb, j] == b_vertex:
            new[j] = wb
    e0 = V[b_vertex, 0] - V[a_vertex, 0]
    e1 = V[b_vertex, 1] - V[a_vertex, 1]
    e2 = V[b_vertex, 2] - V[a_vertex, 2]
    length = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    e0, e1, e2 = e0 / length, e1 / length, e2 / length
    m0, m1, m2 = normals[face, 0], normals[face, 1], normals[face, 2]
    n0, n1, n2 = normals[nb, 0], normals[nb, 1], normals[nb, 2]
    cos = m0 * n0 + m1 * n1 + m2 * n2
    sin = (m1 * n2 - m2 * n1) * e0 + (m2 * n0 - m0 * n2) * e1 + (m0 * n1 - m1 * n0) * e2
    z0, z1, z2 = z
    ez = e0 * z0 + e1 * z1 + e2 * z2
    r0 = z0 * cos + (e1 * z2 - e2 * z1) * sin + e0 * ez * (1.0 - cos)
    r1 = z1 * cos + (e2 * z0 - e0 * z2) * sin + e1 * ez * (1.0 - cos)
    r2 = z2 * cos + (e0 * z1 - e1 * z0) * sin + e2 * ez * (1.0 - cos)
    return nb, (new[0], new[1], new[2]), in_plane(normals, nb, r0, r1, r2)


@kernel
def walk_kernel(V, F, normals, adjacency, bary_inverse, face, b0, b1, b2, z0, z1, z2, max_crossings):
    """Walk the point (face, (b0, b1, b2)) by the displacement Z = (z0, z1, z2) along the surface.

    Returns (face, b0, b1, b2, travelled); see :meth:`SurfaceWalker.walk`.
    """
    r = in_plane(normals, face, z0, z1, z2)
    total = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    left = total
    b = (b0, b1, b2)
    for _ in range(max_crossings):
        if left <= 0.0:
            break
        rate = bary_rate(bary_inverse, face, r[0], r[1], r[2])
        t0, t1, t2 = b[0] + rate[0], b[1] + rate[1], b[2] + rate[2]
        if min(t0, min(t1, t2)) >= 0.0:
            c = _clean(t0, t1, t2)
            return face, c[0], c[1], c[2], total
        # The edge the line leaves through: the first corner weight to reach zero.
        k, s = 0, np.inf
        for j in range(3):
            sj = -b[j] / rate[j] if rate[j] < 0.0 else np.inf
            if sj < s:
                k, s = j, sj
        s = min(max(s, 0.0), 1.0)
        moved = [b[0] + s * rate[0], b[1] + s * rate[1], b[2] + s * rate[2]]
        moved[k] = 0.0
        b = _clean(moved[0], moved[1], moved[2])
        r = (r[0] * (1.0 - s), r[1] * (1.0 - s), r[2] * (1.0 - s))
        left = left * (1.0 - s)
        face, b, r = _cross(V, F, normals, adjacency, face, k, b, r)
    c = _clean(b[0], b[1], b[2])
    return face, c[0], c[1], c[2], total - left


@kernel
def _in_plane_rows(normals, face, Z, out):
    for i in range(Z.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = in_plane(normals, face, Z[i, 0], Z[i, 1], Z[i, 2])


@kernel
def _bary_rate_rows(bary_inverse, face, Z, out):
    for i in range(Z.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = bary_rate(bary_inverse, face, Z[i, 0], Z[i, 1], Z[i, 2])


class SurfaceWalker:
    """Walks surface points along a mesh; per-face data for walking and for derivatives
    of barycentric coordinates.

    Attributes
    ----------
    V, F, normals, adjacency : read-only arrays
        The surface's vertices (n, 3), faces (m, 3) int64, unit face normals (m, 3)
        and face adjacency (m, 3) int64, as the kernels take them.
    bary_inverse : (m, 2, 3) float
        Maps an in-plane vector Z to (mu, nu) with Z = mu (v1 - v3) + nu (v2 - v3)
        (paper eq. 5); the barycentric rates are (mu, nu, -mu - nu).
    """

    def __init__(self, surface: Surface):
        # No reference to the surface itself: the solver cache is keyed weakly by it.
        self.V = frozen(surface.vertices, np.float64)
        self.F = frozen(surface.faces, np.int64)
        self.normals = frozen(surface.face_normals, np.float64)
        self.adjacency = frozen(surface.face_adjacency, np.int64)
        tri = self.V[self.F]
        E = np.stack([tri[:, 0] - tri[:, 2], tri[:, 1] - tri[:, 2]], axis=2)  # (m, 3, 2)
        gram = np.einsum("mki,mkj->mij", E, E)
        self.bary_inverse = frozen(np.linalg.solve(gram, np.transpose(E, (0, 2, 1))), np.float64)

    def bary_rate(self, face: int, Z: np.ndarray) -> np.ndarray:
        """Barycentric rates (..., 3) of in-plane vectors Z (..., 3) in ``face``."""
        Z = np.asarray(Z, dtype=np.float64)
        out = np.empty((int(np.prod(Z.shape[:-1])), 3))
        _bary_rate_rows(self.bary_inverse, int(face), np.ascontiguousarray(Z.reshape(-1, 3)), out)
        return out.reshape(Z.shape)

    def in_plane(self, face: int, Z: np.ndarray) -> np.ndarray:
        """Z (..., 3) projected on the plane of ``face``."""
        Z = np.asarray(Z, dtype=np.float64)
        out = np.empty((int(np.prod(Z.shape[:-1])), 3))
        _in_plane_rows(self.normals, int(face), np.ascontiguousarray(Z.reshape(-1, 3)), out)
        return out.reshape(Z.shape)

    def walk(self, face: int, bary: np.ndarray, Z: np.ndarray) -> tuple[int, np.ndarray, float]:
        """Move the point (face, bary) by the in-plane displacement Z along the surface.

        Parameters
        ----------
        face : int
        bary : (3,) float
        Z : (3,) float
            Displacement in metres; its component along the face normal is ignored.

        Returns
        -------
        face : int
            Face of the end point.
        bary : (3,) float
            Its barycentric coordinates (non-negative, summing to 1).
        travelled : float
            Distance walked along the surface (|Z| unless ``defaults.WALK_MAX_CROSSINGS`` stopped it).
        """
        b0, b1, b2 = np.asarray(bary, dtype=np.float64).tolist()  # Python floats: one signature
        z0, z1, z2 = np.asarray(Z, dtype=np.float64).tolist()
        face, b0, b1, b2, travelled = walk_kernel(self.V, self.F, self.normals, self.adjacency, self.bary_inverse,
                                                  int(face), b0, b1, b2, z0, z1, z2,
                                                  int(defaults.WALK_MAX_CROSSINGS))
        return face, np.array((b0, b1, b2)), travelled
