"""The :class:`Surface`: a validated closed triangle mesh and everything precomputed on it.

A Surface is built once per bone and shared by every cable that wraps it: its
geometry (normals, areas, adjacency), the prefactored heat-method solver and
the table of distance rows all live here, computed on first use.
"""

from __future__ import annotations

import hashlib
import os
from functools import cached_property
from typing import Any, Sequence

import numpy as np
import scipy.sparse as sp

from .. import defaults
from ..checks import point as _point
from ..checks import positive_int as _positive_int
from ..errors import InputError, MeshError
from ..geometry import operators
from ..geometry.distance_table import DistanceTable
from ..geometry.heat import HeatSolver, HeatSource
from ..geometry.strip_geodesic import polyhedral_geodesic
from .locate import PointLocator, SurfacePoint
from .validation import RepairReport, check_mesh, coerce_arrays, edge_topology

SourceLike = Any  # int | Sequence[int] | SurfacePoint | tuple[int, Sequence[float]]


class Surface:
    """A closed, consistently oriented triangle mesh in metres.

    Parameters
    ----------
    vertices : (n, 3) array_like of float
        Vertex positions in metres.
    faces : (m, 3) array_like of int
        Zero-based vertex indices, counter-clockwise seen from outside.
    name : str
        A label for logs and messages.
    analytic : object, optional
        The smooth shape this mesh approximates (set by
        ``shape.to_mesh()``), so studies can log both solutions.
    heat_time_factor : float
        ``c`` in the heat time ``t = c h**2``.
    distance_mode : {"auto", "matrix", "rows"}
        How distance rows are served to the wrapping solver: an all-pairs
        float32 matrix built once, an on-demand row cache, or the matrix when
        it fits in ``matrix_max_bytes`` (``auto``).
    matrix_max_bytes : int
        Cap on the all-pairs matrix in bytes; asking for a bigger one raises
        :class:`~wrapsim.MemoryLimitError`.

    Raises
    ------
    MeshError
        When the mesh is not a closed, oriented 2-manifold (see
        :func:`wrapsim.mesh.validation.check_mesh`).

    Notes
    -----
    The input arrays are copied and never modified; ``vertices`` and ``faces``
    are read-only views of the copies.
    """

    def __init__(self, vertices, faces, *, name: str = "mesh", analytic: Any = None,
                 heat_time_factor: float = defaults.HEAT_TIME_FACTOR, distance_mode: str = "auto",
                 matrix_max_bytes: int = defaults.DISTANCE_MATRIX_MAX_BYTES,
                 repair_report: RepairReport | None = None, source: str | None = None):
        V, F = coerce_arrays(vertices, faces)
        check_mesh(V, F)
        if distance_mode not in ("auto", "matrix", "rows"):
            raise InputError(f"distance_mode must be 'auto', 'matrix' or 'rows'; got {distance_mode!r}")
        if not np.isfinite(heat_time_factor) or heat_time_factor <= 0:
            raise InputError(f"heat_time_factor must be positive and finite; got {heat_time_factor!r}")
        V.setflags(write=False)
        F.setflags(write=False)
        self.vertices: np.ndarray = V
        self.faces: np.ndarray = F
        self.name = str(name)
        self.analytic = analytic
        self.heat_time_factor = float(heat_time_factor)
        self.distance_mode = distance_mode
        self.matrix_max_bytes = int(matrix_max_bytes)
        self.repair_report = repair_report
        #: Where the mesh came from (a file path or a built-in name), when it was loaded.
        self.source = source

    # -- pickling: keep the arrays and settings, rebuild caches on demand ------
    _SETTINGS = ("vertices", "faces", "name", "analytic", "heat_time_factor", "distance_mode",
                 "matrix_max_bytes", "repair_report", "source")

    def __getstate__(self) -> dict:
        return {k: self.__dict__[k] for k in self._SETTINGS}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    def __repr__(self) -> str:
        return f"Surface({self.name!r}, {self.n_vertices} vertices, {self.n_faces} faces)"

    # -- sizes and geometry -----------------------------------------------------
    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """Unit outward face normals, (m, 3)."""
        return _readonly(operators.face_normals(self.vertices, self.faces))

    @cached_property
    def face_areas(self) -> np.ndarray:
        """Face areas in m², (m,)."""
        return _readonly(operators.face_areas(self.vertices, self.faces))

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """Angle-weighted unit vertex normals, (n, 3)."""
        return _readonly(operators.vertex_normals(self.vertices, self.faces))

    @cached_property
    def area(self) -> float:
        """Total area in m²."""
        return float(self.face_areas.sum())

    @cached_property
    def mean_edge_length(self) -> float:
        """Mean length h of the undirected edges, in metres."""
        e = self.edges
        return float(np.mean(np.linalg.norm(self.vertices[e[:, 0]] - self.vertices[e[:, 1]], axis=1)))

    @cached_property
    def length_scale(self) -> float:
        """Root-mean-square distance of the vertices from their centroid, in metres.

        1 for the unit spheres; the Marching step (paper eq. 15) is measured in it.
        """
        c = self.vertices.mean(axis=0)
        return float(np.sqrt(np.mean(np.sum((self.vertices - c) ** 2, axis=1))))

    @cached_property
    def max_curvature(self) -> np.ndarray:
        """Largest absolute normal curvature at each vertex, (n,) in 1/m.

        Estimated along every edge from the vertex normals,
        ``kappa_ij = (n_j - n_i) . (x_j - x_i) / |x_j - x_i|**2``
        (1/r on a sphere of radius r), maximized over the edges at the vertex.
        """
        e = self.edges
        d = self.vertices[e[:, 1]] - self.vertices[e[:, 0]]
        k = np.abs(np.einsum("ij,ij->i", self.vertex_normals[e[:, 1]] - self.vertex_normals[e[:, 0]], d))
        k /= np.einsum("ij,ij->i", d, d)
        out = np.zeros(self.n_vertices)
        np.maximum.at(out, e[:, 0], k)
        np.maximum.at(out, e[:, 1], k)
        return _readonly(out)

    @cached_property
    def is_convex(self) -> bool:
        """True when every edge is convex: the far corner of each face lies on or
        below the plane of its neighbour across every edge (to 1e-9 of h)."""
        adj = self.face_adjacency
        V, F, N = self.vertices, self.faces, self.face_normals
        far = V[F]  # corner k of face f is opposite the edge shared with adj[f, k]
        height = np.einsum("fkc,fkc->fk", far - V[F[adj, 0]], N[adj])
        return bool(np.all(height <= 1e-9 * self.mean_edge_length))

    @cached_property
    def _topology(self) -> tuple[np.ndarray, np.ndarray]:
        edges, face_edge, _ = edge_topology(self.faces)
        return edges, face_edge

    @cached_property
    def edges(self) -> np.ndarray:
        """Undirected edges as sorted vertex pairs, (e, 2) int64."""
        return _readonly(self._topology[0])

    @cached_property
    def face_adjacency(self) -> np.ndarray:
        """Face across the edge opposite each corner, (m, 3) int64."""
        edges, face_edge = self._topology
        owner = np.full((len(edges), 2), -1, np.int64)
        flat = face_edge.ravel()
        faces = np.repeat(np.arange(self.n_faces), 3)
        order = np.argsort(flat, kind="stable")
        owner[:, 0] = faces[order[0::2]]
        owner[:, 1] = faces[order[1::2]]
        first = owner[face_edge, 0]
        return _readonly(np.where(first == faces.reshape(-1, 3), owner[face_edge, 1], first))

    @cached_property
    def vertex_adjacency(self) -> sp.csr_matrix:
        """Vertex-vertex adjacency (n, n) CSR of 0/1; row i lists the one-ring of i."""
        e = self.edges
        n = self.n_vertices
        A = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
        return A.tocsr()

    @cached_property
    def content_hash(self) -> str:
        """SHA-256 of the vertex and face arrays (hex), identifying the geometry in logs."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.vertices, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(self.faces, dtype="<i8").tobytes())
        return h.hexdigest()

    def subdivided(self, levels: int = 1) -> "Surface":
        """The same polyhedron, each face split into 4 through its edge midpoints, ``levels`` times."""
        import trimesh

        if isinstance(levels, bool) or int(levels) != levels or levels < 0:
            raise InputError(f"levels must be a non-negative integer; got {levels!r}")
        V, F = self.vertices, self.faces
        for _ in range(int(levels)):
            V, F = trimesh.remesh.subdivide(V, F)
        return Surface(np.asarray(V), np.asarray(F), name=f"{self.name}-x{4**int(levels)}",
                       heat_time_factor=self.heat_time_factor, distance_mode=self.distance_mode,
                       matrix_max_bytes=self.matrix_max_bytes)

    # -- points -------------------------------------------------------------------
    def point_xyz(self, face: int, bary) -> np.ndarray:
        """Position (3,) of the point with barycentric coordinates ``bary`` in ``face``."""
        return np.asarray(bary, dtype=np.float64) @ self.vertices[self.faces[face]]

    def geodesic_polyline(self, segment: Any, n: int = 64) -> np.ndarray:
        """A (k, 3) polyline on the surface along a result's contact segment, first point its entry.

        The exact polyhedral geodesic between the segment's ends (strip
        unfolding, :mod:`wrapsim.geometry.strip_geodesic`): every point lies
        on a face, and its length is the segment's ``geodesic_length`` on
        non-convex surfaces (within the heat method's error on convex ones).

        Parameters
        ----------
        segment : wrapsim.result.ContactSegment
            A contact segment of a result solved on this surface.
        n : int
            Points requested: at least the polyline's own corners (one per crossed edge) are
            returned, and more points are added on its straight pieces up to about ``n``.
        """
        n = max(_positive_int("n", n), 2)
        path = polyhedral_geodesic(self.vertices, self.faces, (segment.entry.face, segment.entry.bary),
                                   (segment.exit.face, segment.exit.bary))
        pts = path.points
        if len(pts) >= n:
            return pts
        # Densify: extra points on the longest pieces (each piece is straight inside one face).
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        extra = np.floor((n - len(pts)) * seg / max(seg.sum(), 1e-300)).astype(int)
        out = [pts[0]]
        for k in range(len(seg)):
            t = np.linspace(0.0, 1.0, extra[k] + 2)[1:]
            out.extend(pts[k] + t[:, None] * (pts[k + 1] - pts[k]))
        return np.array(out)

    @cached_property
    def locator(self) -> PointLocator:
        return PointLocator(self.vertices, self.faces, self.face_normals, self.vertex_normals,
                            self.face_adjacency)

    def closest_point(self, xyz) -> SurfacePoint:
        """Closest point of the surface to ``xyz`` (exact; 0.3 ms per query on the ellipsoid and
        the femur, docs/results.md).  The solver calls it only at cold starts: warm steps check
        the endpoints' clearance instead.

        Parameters
        ----------
        xyz : (3,) array_like
            Query point in metres.

        Returns
        -------
        SurfacePoint
            Face index, barycentric coordinates and position of the closest point.
        """
        return self.locator.closest(_point("xyz", xyz))[0]

    def signed_distance(self, xyz) -> float:
        """Distance from ``xyz`` to the surface in metres, negative inside."""
        return self.locator.signed_distance(_point("xyz", xyz))[0]

    # -- heat-method distance -----------------------------------------------------
    @cached_property
    def heat(self) -> HeatSolver:
        """The prefactored heat-method solver (built on first use)."""
        return HeatSolver(self.vertices, self.faces, time_factor=self.heat_time_factor)

    def heat_source(self, source: SourceLike) -> HeatSource:
        """Interpret ``source`` (vertex, vertices or surface point) as a :class:`HeatSource`."""
        V, F, n = self.vertices, self.faces, self.n_vertices
        if isinstance(source, SurfacePoint) or (
            isinstance(source, tuple) and len(source) in (2, 3) and np.ndim(source[1]) == 1
            and np.size(source[1]) == 3 and np.ndim(source[0]) == 0
        ):
            face, bary = int(source[0]), np.asarray(source[1], dtype=np.float64)
            if not 0 <= face < self.n_faces:
                raise InputError(f"source face must be in [0, {self.n_faces - 1}]; got {face}")
            if not np.all(np.isfinite(bary)) or np.any(bary < -1e-12) or abs(bary.sum() - 1) > 1e-9:
                raise InputError(f"source barycentric coordinates must be >= 0 and sum to 1; got {bary.tolist()}")
            corners = F[face]
            x = bary @ V[corners]
            return HeatSource(corners, bary, corners, np.linalg.norm(V[corners] - x, axis=1),
                              np.zeros(3, bool))
        idx = np.atleast_1d(np.asarray(source))
        if idx.ndim != 1 or len(idx) == 0 or idx.dtype.kind not in "iu":
            raise InputError(
                f"source must be a vertex index, a list of vertex indices or (face, bary); got {source!r}"
            )
        idx = np.unique(idx.astype(np.int64))
        if idx[0] < 0 or idx[-1] >= n:
            raise InputError(f"source vertices must be in [0, {n - 1}]; got {idx[(idx < 0) | (idx >= n)].tolist()}")
        adj = self.vertex_adjacency
        if len(idx) == 1:  # the common case, kept cheap for the distance table
            i = int(idx[0])
            ring = adj.indices[adj.indptr[i]:adj.indptr[i + 1]]
            return HeatSource(idx, np.ones(1), ring, np.linalg.norm(V[ring] - V[i], axis=1), np.ones(1, bool))
        ring = adj[idx]
        rows = np.repeat(idx, np.diff(ring.indptr))
        cols = ring.indices
        d = np.linalg.norm(V[cols] - V[rows], axis=1)
        keep = ~np.isin(cols, idx)
        anchors, inv = np.unique(cols[keep], return_inverse=True)
        dist = np.full(len(anchors), np.inf)
        np.minimum.at(dist, inv, d[keep])
        return HeatSource(idx, np.ones(len(idx)), anchors, dist, np.ones(len(idx), bool))

    def distance(self, source: SourceLike) -> np.ndarray:
        """Geodesic distance in metres from ``source`` to every vertex (heat method).

        Parameters
        ----------
        source : int, sequence of int, SurfacePoint or (face, bary)
            A vertex, a set of vertices (distance to the nearest), or a point
            inside a face given by barycentric coordinates.

        Returns
        -------
        (n,) float64
            Non-negative, finite distances.
        """
        return self.heat.distance(self.heat_source(source))

    def tangent_field(self, source: SourceLike) -> np.ndarray:
        """Unit tangent vectors (n, 3) pointing towards ``source`` along geodesics.

        The negative normalized vertex gradient of :meth:`distance` (paper
        §2.1, eq. 4 interpolates it inside faces).
        """
        return self.tangents_of(self.distance(source))

    @cached_property
    def vertex_gradient(self) -> sp.csr_matrix:
        """Per-vertex gradient operator (3n, n), tangent to the vertex normals."""
        return operators.vertex_gradient_operator(self.vertices, self.faces, self.vertex_normals)

    def tangents_of(self, phi: np.ndarray) -> np.ndarray:
        """Negative normalized vertex gradients (n, 3) of a per-vertex field ``phi``."""
        g = (self.vertex_gradient @ np.asarray(phi, dtype=np.float64)).reshape(-1, 3)
        norm = np.linalg.norm(g, axis=1, keepdims=True)
        return -np.divide(g, norm, out=np.zeros_like(g), where=norm > 0)

    # -- distance rows ------------------------------------------------------------
    @cached_property
    def distance_table(self) -> DistanceTable:
        """Distance rows for the wrapping solver: a matrix or an on-demand cache.

        In ``auto`` mode the matrix is used when it needs at most
        ``DISTANCE_MATRIX_AUTO_BYTES`` (and ``matrix_max_bytes``).
        """
        mode = self.distance_mode
        if mode == "auto":
            limit = min(defaults.DISTANCE_MATRIX_AUTO_BYTES, self.matrix_max_bytes)
            mode = "matrix" if DistanceTable.matrix_bytes(self.n_vertices) <= limit else "rows"
        return DistanceTable(self, mode=mode, max_bytes=self.matrix_max_bytes)

    def distance_matrix(self) -> np.ndarray:
        """All-pairs heat-method distances, (n, n) float32, row i from vertex i.

        Needs ``4 n**2`` bytes; refuses with :class:`~wrapsim.MemoryLimitError`
        above ``matrix_max_bytes``.  Built once and shared with the solver.
        """
        table = self.distance_table
        if table.mode != "matrix":
            table = DistanceTable(self, mode="matrix", max_bytes=self.matrix_max_bytes)
            self.__dict__["distance_table"] = table
        return table.matrix


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


