"""Independent models of the obstacles: inside tests, depths and distances to the surface.

A checker never asks the solver's obstacle anything but its raw data: a
mesh's vertices and faces, an analytic shape's centre, rotation and radii.

Inside tolerance on meshes
--------------------------
A cable that is tangent to the *interpolated* surface (vertex normals, the
smooth surface the solver's contact condition sees) leaves a contact point
on a flat face and may dip into the neighbouring flat faces.  On a circle of
curvature kappa approximated by chords of length h, the chord polygon lies
inside the circle by at most the sagitta h^2 kappa / 8; a line tangent to
the circle at the contact's angle but through the contact point on the
chord is shifted inwards by at most that sagitta, so it dips below the
polygon by at most h^2 kappa / 8 = h theta / 8, with theta = h kappa the
turning angle between neighbouring faces.  So a sample point counts as
inside only when it is deeper than

    tol(x) = max(INSIDE_FRACTION * mean edge length, SAGITTA_FACTOR * s(f))

where f is the face nearest to x and s(f) the largest l_e theta_e / 8 over
f's edges (l_e the edge length, theta_e its dihedral turning angle).  On the
shipped bones s(f) is 0.02-0.03 h (median edge), 0.08-0.14 h at the 90th
percentile and up to 0.6-1.4 h on the few sharp ridges; the floor 0.1 h
(1.2 mm on the femur) also absorbs the heat method's slightly tilted
tangents.  A free segment through the bone, as issue 9 reports them, is
centimetres deep.
"""

from __future__ import annotations

import numpy as np

from .geometry import TriangleSet, segment_crossings, triangles, winding_number

#: Floor of the inside tolerance on meshes, as a fraction of the mean edge length (see module docstring).
INSIDE_FRACTION = 0.1
#: Safety factor on the local sagitta bound l theta / 8.
SAGITTA_FACTOR = 1.5
#: Inside tolerance on analytic shapes, as a fraction of the smallest radius (their surfaces are exact;
#: the solver's Newton tolerance puts tangent points within ~1e-8 of the surface).
ANALYTIC_INSIDE_FRACTION = 1e-5


_MODELS: dict[int, tuple] = {}  # id(obstacle) -> (obstacle, model); the obstacle is kept alive


def obstacle_model(obstacle):
    """The checker's own model of a wrapsim obstacle (Surface, Ellipsoid or Sphere), or a model as is.

    Models are cached per obstacle object (built once: a mesh model costs a few ms).
    """
    if isinstance(obstacle, (MeshModel, EllipsoidModel)):
        return obstacle
    hit = _MODELS.get(id(obstacle))
    if hit is not None and hit[0] is obstacle:
        return hit[1]
    model = _new_model(obstacle)
    _MODELS[id(obstacle)] = (obstacle, model)
    return model


def _new_model(obstacle):
    if hasattr(obstacle, "vertices") and hasattr(obstacle, "faces"):
        return MeshModel(obstacle.vertices, obstacle.faces)
    if hasattr(obstacle, "radii"):
        return EllipsoidModel(obstacle.radii, obstacle.centre, obstacle.rotation)
    if hasattr(obstacle, "radius") and type(obstacle).__name__ == "Sphere":
        return EllipsoidModel((obstacle.radius,) * 3, obstacle.centre, obstacle.rotation)
    raise TypeError(f"no independent model for an obstacle of type {type(obstacle).__name__}")


class MeshModel:
    """A closed, outward-oriented triangle mesh.

    Parameters
    ----------
    V : (n, 3) float
        Vertices (m).
    F : (m, 3) int
        Faces, counter-clockwise seen from outside.
    inside_tol : float, optional
        A constant inside tolerance (m) replacing the local sagitta rule.
    """

    kind = "mesh"

    def __init__(self, V, F, inside_tol: float | None = None):
        V = np.array(V, dtype=np.float64)
        F = np.array(F)
        if V.ndim != 2 or V.shape[1] != 3 or not np.all(np.isfinite(V)):
            raise ValueError(f"vertices must be a finite (n, 3) array; got shape {V.shape}")
        if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
            raise ValueError(f"faces must have shape (m, 3), m > 0; got {F.shape}")
        if not np.issubdtype(F.dtype, np.integer):
            raise ValueError(f"faces must be integers; got {F.dtype}")
        if F.min() < 0 or F.max() >= len(V):
            raise ValueError(f"face indices must lie in [0, {len(V)}); got [{F.min()}, {F.max()}]")
        self.V, self.F = V, F.astype(np.int64)
        self.T = triangles(V, self.F)
        self.triangles = TriangleSet(self.T)
        edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        self.edges, inverse, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
        if np.any(counts != 2):
            raise ValueError(f"the mesh must be closed and manifold (every edge in two faces); "
                             f"got {int(np.sum(counts != 2))} edges in {sorted(set(counts.tolist()) - {2})} faces")
        self.edge_faces = np.argsort(inverse.reshape(-1), kind="stable").reshape(-1, 2) % len(F)
        self.face_edges = inverse.reshape(3, len(F)).T  # edge k of face f is (F[f, k], F[f, k+1])
        lengths = np.linalg.norm(V[self.edges[:, 1]] - V[self.edges[:, 0]], axis=1)
        self.mean_edge = float(lengths.mean())
        n = np.cross(self.T[:, 1] - self.T[:, 0], self.T[:, 2] - self.T[:, 0])
        self.face_normals = n / np.linalg.norm(n, axis=1, keepdims=True)
        n1, n2 = self.face_normals[self.edge_faces[:, 0]], self.face_normals[self.edge_faces[:, 1]]
        turning = np.arctan2(np.linalg.norm(np.cross(n1, n2), axis=1), np.einsum("ij,ij->i", n1, n2))
        self.edge_sagitta = lengths * turning / 8.0
        self.face_sagitta = self.edge_sagitta[self.face_edges].max(axis=1)
        self.inside_tol_constant = inside_tol
        self.lo, self.hi = V.min(axis=0), V.max(axis=0)
        self.scale = float(np.linalg.norm(self.hi - self.lo))

    # -- points ---------------------------------------------------------------------------
    def winding(self, points) -> np.ndarray:
        """Generalized winding number of points (1 inside)."""
        return winding_number(points, self.T)

    def surface_distance(self, points) -> np.ndarray:
        """Unsigned distance of points to the mesh (m)."""
        return self.triangles.distance(points)

    def inside_tol(self, points) -> np.ndarray:
        """Depth beyond which a point counts as inside (m), per point (module docstring)."""
        points = np.atleast_2d(points)
        if self.inside_tol_constant is not None:
            return np.full(len(points), float(self.inside_tol_constant))
        _, face = self.triangles.distance(points, return_face=True)
        return np.maximum(INSIDE_FRACTION * self.mean_edge, SAGITTA_FACTOR * self.face_sagitta[face])

    def depth(self, points) -> np.ndarray:
        """Depth of each point inside the solid (m): 0 outside, else its distance to the surface."""
        points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        out = np.zeros(len(points))
        box = np.all((points >= self.lo) & (points <= self.hi), axis=1)
        if box.any():
            w = self.winding(points[box])
            idx = np.flatnonzero(box)[w > 0.5]
            if len(idx):
                out[idx] = self.surface_distance(points[idx])
        return out

    # -- segments -------------------------------------------------------------------------
    def segment_depth(self, a, b, spacing: float | None = None) -> tuple[float, float]:
        """Deepest penetration of the segment a-b into the solid.

        The segment is cut at its exact crossings with the faces; each piece
        is classified by the winding number of its midpoint; inside pieces
        are sampled at ``spacing`` (default a tenth of the inside floor) and
        their depth measured.  Sampling between the crossings finds the
        deepest point within spacing / 2 (depth is 1-Lipschitz).

        Returns
        -------
        depth : float
            Largest depth of a sample (m), 0 if the segment stays outside.
        excess : float
            Largest depth minus the local inside tolerance (m); the segment
            enters the solid when it is > 0.
        """
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        length = float(np.linalg.norm(b - a))
        if length == 0.0:
            d = float(self.depth(a[None])[0])
            return d, d - float(self.inside_tol(a[None])[0])
        spacing = spacing or INSIDE_FRACTION * self.mean_edge / 10.0
        cuts = np.unique(np.concatenate([[0.0], segment_crossings(a, b, self.T), [1.0]]))
        mids = 0.5 * (cuts[:-1] + cuts[1:])
        pieces = [(lo, hi) for lo, hi, m in zip(cuts[:-1], cuts[1:], mids) if hi > lo]
        if not pieces:
            return 0.0, -np.inf
        w = self.winding(a + np.array([0.5 * (lo + hi) for lo, hi in pieces])[:, None] * (b - a))
        samples = []
        for (lo, hi), wk in zip(pieces, w):
            if wk <= 0.5:
                continue
            k = max(2, int(np.ceil((hi - lo) * length / spacing)) + 1)
            samples.append(np.linspace(lo, hi, k))
        if not samples:
            return 0.0, -np.inf
        t = np.concatenate(samples)
        points = a + t[:, None] * (b - a)
        depth = self.surface_distance(points)
        excess = depth - self.inside_tol(points)
        return float(depth.max()), float(excess.max())

    def crosses(self, a, b) -> bool:
        """True when the open segment a-b meets the surface (used to draw wrapping cases)."""
        t = segment_crossings(a, b, self.T)
        return bool(np.any((t > 1e-12) & (t < 1.0 - 1e-12)))


class EllipsoidModel:
    """An ellipsoid sum(p_i^2 / r_i^2) = 1 in the local frame p = R^T (x - c).

    Depths and distances use the lower bound |rho - 1| * min(r) (rho the
    scaled radius), so a flagged point is certainly that far off.
    """

    kind = "ellipsoid"

    def __init__(self, radii, centre=(0.0, 0.0, 0.0), rotation=None, inside_tol: float | None = None):
        self.radii = np.array(radii, dtype=np.float64).reshape(-1)
        if self.radii.shape != (3,) or not np.all(self.radii > 0):
            raise ValueError(f"radii must be three positive numbers; got {radii!r}")
        self.centre = np.array(centre, dtype=np.float64).reshape(3)
        self.R = np.eye(3) if rotation is None else np.array(rotation, dtype=np.float64).reshape(3, 3)
        self.r_min = float(self.radii.min())
        self.scale = 2.0 * float(self.radii.max())
        self.tol = ANALYTIC_INSIDE_FRACTION * self.r_min if inside_tol is None else float(inside_tol)

    def _local(self, points) -> np.ndarray:
        return (np.atleast_2d(np.asarray(points, dtype=np.float64)) - self.centre) @ self.R / self.radii

    def rho(self, points) -> np.ndarray:
        """Scaled radius: < 1 inside, 1 on the surface."""
        return np.linalg.norm(self._local(points), axis=1)

    def surface_distance(self, points) -> np.ndarray:
        return np.abs(self.rho(points) - 1.0) * self.r_min

    def inside_tol(self, points) -> np.ndarray:
        return np.full(len(np.atleast_2d(points)), self.tol)

    def depth(self, points) -> np.ndarray:
        return np.maximum(0.0, 1.0 - self.rho(points)) * self.r_min

    def segment_depth(self, a, b, spacing: float | None = None) -> tuple[float, float]:
        """Deepest point of the segment, exactly: rho^2 is a quadratic in t."""
        pa, pb = self._local(a)[0], self._local(b)[0]
        d = pb - pa
        dd = float(d @ d)
        t = 0.0 if dd == 0.0 else float(np.clip(-(pa @ d) / dd, 0.0, 1.0))
        depth = float(max(0.0, 1.0 - np.linalg.norm(pa + t * d)) * self.r_min)
        return depth, depth - self.tol

    def crosses(self, a, b) -> bool:
        return self.segment_depth(a, b)[0] > 0.0
