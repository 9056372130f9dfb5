"""The surface walker: moving points along a triangle mesh by in-plane displacements,
walked across edges.

A surface point is (face, bary).  A displacement Z is a 3-vector in the plane
of the point's face; :func:`walk` follows it as a straight line on the
surface, and where the line leaves the face through an edge it continues in
the neighbouring face after rotating Z about the shared edge (unfolding), so
that the point never leaves the mesh.  This is how each Newton or Marching
step moves P and Q (paper §2.1: the local parametrization (u, v)).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from .. import defaults
from ..mesh.surface import Surface

class SurfaceWalker:
    """Walks surface points along a mesh; per-face data for walking and for derivatives
    of barycentric coordinates.

    Attributes
    ----------
    bary_inverse : (m, 2, 3) float
        Maps an in-plane vector Z to (mu, nu) with Z = mu (v1 - v3) + nu (v2 - v3)
        (paper eq. 5); the barycentric rates are (mu, nu, -mu - nu).
    """

    def __init__(self, surface: Surface):
        # No reference to the surface itself: the solver cache is keyed weakly by it.
        self.V = surface.vertices
        self.F = surface.faces
        self.normals = surface.face_normals
        self.adjacency = surface.face_adjacency

    @cached_property
    def bary_inverse(self) -> np.ndarray:
        tri = self.V[self.F]
        E = np.stack([tri[:, 0] - tri[:, 2], tri[:, 1] - tri[:, 2]], axis=2)  # (m, 3, 2)
        gram = np.einsum("mki,mkj->mij", E, E)
        return np.linalg.solve(gram, np.transpose(E, (0, 2, 1)))  # (m, 2, 3)

    def bary_rate(self, face: int, Z: np.ndarray) -> np.ndarray:
        """Barycentric rates (..., 3) of in-plane vectors Z (..., 3) in ``face``."""
        mu_nu = Z @ self.bary_inverse[face].T
        return np.concatenate([mu_nu, -mu_nu.sum(axis=-1, keepdims=True)], axis=-1)

    def in_plane(self, face: int, Z: np.ndarray) -> np.ndarray:
        """Z projected on the plane of ``face``."""
        n = self.normals[face]
        return Z - np.multiply.outer(Z @ n, n)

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
        bary = np.asarray(bary, dtype=np.float64).copy()
        remaining = self.in_plane(face, np.asarray(Z, dtype=np.float64))
        total = float(np.linalg.norm(remaining))
        left = total
        for _ in range(defaults.WALK_MAX_CROSSINGS):
            if left <= 0.0:
                break
            rate = self.bary_rate(face, remaining)
            target = bary + rate
            if target.min() >= 0.0:
                return face, _clean(target), total
            with np.errstate(divide="ignore", invalid="ignore"):
                s_k = np.where(rate < 0, -bary / rate, np.inf)
            k = int(np.argmin(s_k))
            s = float(min(max(s_k[k], 0.0), 1.0))
            bary = bary + s * rate
            bary[k] = 0.0
            bary = _clean(bary)
            remaining = remaining * (1.0 - s)
            left = left * (1.0 - s)
            face, bary, remaining = self._cross(face, k, bary, remaining)
        return face, _clean(bary), total - left

    def _cross(self, face: int, k: int, bary: np.ndarray, Z: np.ndarray):
        """Step over the edge opposite corner k into the neighbour; unfold Z about the edge."""
        nb = int(self.adjacency[face, k])
        a, b = self.F[face, (k + 1) % 3], self.F[face, (k + 2) % 3]
        wa, wb = bary[(k + 1) % 3], bary[(k + 2) % 3]
        corners = self.F[nb]
        new_bary = np.zeros(3)
        new_bary[int(np.flatnonzero(corners == a)[0])] = wa
        new_bary[int(np.flatnonzero(corners == b)[0])] = wb
        e = self.V[b] - self.V[a]
        e /= np.linalg.norm(e)
        n1, n2 = self.normals[face], self.normals[nb]
        cos, sin = float(n1 @ n2), float(_cross3(n1, n2) @ e)
        Z = Z * cos + _cross3(e, Z) * sin + e * (e @ Z) * (1.0 - cos)  # Rodrigues about e
        return nb, new_bary, self.in_plane(nb, Z)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross costs 15 us on these)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _clean(bary: np.ndarray) -> np.ndarray:
    """Clip round-off below zero and renormalize to sum 1."""
    b = np.maximum(bary, 0.0)
    return b / b.sum()
