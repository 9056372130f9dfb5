"""The :class:`Surface`: a validated closed triangle mesh and everything precomputed on it.

A Surface is built once per bone and shared by every cable that wraps it.  It
is a thin composition of parts, each computed on first use:

- :class:`~wrapsim.mesh.topology.Topology`: edges, face and vertex adjacency;
- :class:`~wrapsim.mesh.measures.Measures`: normals, areas, edge length, curvature, convexity;
- :class:`~wrapsim.mesh.locate.PointLocator`: closest points and inside tests;
- :class:`~wrapsim.geometry.heat.HeatSolver`: the prefactored heat method;
- :func:`~wrapsim.mesh.sources.parse_source`: what a ``source`` argument means;
- :mod:`~wrapsim.mesh.tables`: which distance table, built or read from the disk cache.
"""

from __future__ import annotations

import hashlib
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp

from .. import defaults
from ..checks import choice, non_negative_int, positive, positive_int
from ..checks import point as _point
from ..geometry.distance_table import DistanceTable
from ..geometry.heat import HeatSolver, HeatSource
from ..geometry.strip_geodesic import StripGeodesicSolver
from . import tables
from .locate import PointLocator, SurfacePoint
from .measures import Measures
from .repair import RepairReport
from .sources import SourceLike, parse_source
from .topology import Topology
from .validation import check_mesh, coerce_arrays

__all__ = ["Surface", "SourceLike"]


class Surface:
    """A closed, outward oriented triangle mesh in metres.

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
    heat_time_factor : float, optional
        ``c`` in the heat time ``t = c h**2`` (``defaults.HEAT_TIME_FACTOR``).
    distance_mode : {"auto", "matrix", "rows"}
        How distance rows are served to the wrapping solver: an all-pairs
        float32 matrix built once (and kept in the disk cache,
        :mod:`wrapsim.mesh.cache`), an on-demand row cache, or the matrix when
        it fits in ``defaults.DISTANCE_MATRIX_AUTO_BYTES`` (``auto``).
    matrix_max_bytes : int, optional
        Cap on the all-pairs matrix in bytes (``defaults.DISTANCE_MATRIX_MAX_BYTES``);
        asking for a bigger one raises :class:`~wrapsim.MemoryLimitError`.

    Raises
    ------
    MeshError
        When the mesh is not a closed, outward oriented 2-manifold (see
        :func:`wrapsim.mesh.validation.check_mesh`).

    Notes
    -----
    The input arrays are copied and never modified; ``vertices`` and ``faces``
    are read-only views of the copies.
    """

    def __init__(self, vertices, faces, *, name: str = "mesh", analytic: Any = None,
                 heat_time_factor: float | None = None, distance_mode: str = "auto",
                 matrix_max_bytes: int | None = None,
                 repair_report: RepairReport | None = None, source: str | None = None):
        V, F = coerce_arrays(vertices, faces)
        check_mesh(V, F)
        choice("distance_mode", distance_mode, ("auto", "matrix", "rows"))
        heat_time_factor = defaults.HEAT_TIME_FACTOR if heat_time_factor is None else heat_time_factor
        matrix_max_bytes = defaults.DISTANCE_MATRIX_MAX_BYTES if matrix_max_bytes is None else matrix_max_bytes
        V.setflags(write=False)
        F.setflags(write=False)
        self.vertices: np.ndarray = V
        self.faces: np.ndarray = F
        self.name = str(name)
        self.analytic = analytic
        self.heat_time_factor = positive("heat_time_factor", heat_time_factor)
        self.distance_mode = distance_mode
        self.matrix_max_bytes = positive_int("matrix_max_bytes", matrix_max_bytes)
        #: What loading and repair changed (welded STL vertices, flipped faces, ...), or None.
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

    # -- parts ------------------------------------------------------------------
    @cached_property
    def topology(self) -> Topology:
        """Edges and adjacency."""
        return Topology(self.faces, self.n_vertices)

    @cached_property
    def measures(self) -> Measures:
        """Normals, areas, lengths, curvature, convexity."""
        return Measures(self.vertices, self.faces, self.topology)

    # -- sizes, geometry and topology (see Measures and Topology) ----------------
    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @property
    def face_normals(self) -> np.ndarray:
        """Unit outward face normals, (m, 3)."""
        return self.measures.face_normals

    @property
    def face_areas(self) -> np.ndarray:
        """Face areas in m², (m,)."""
        return self.measures.face_areas

    @property
    def vertex_normals(self) -> np.ndarray:
        """Angle-weighted unit vertex normals, (n, 3)."""
        return self.measures.vertex_normals

    @property
    def area(self) -> float:
        """Total area in m²."""
        return self.measures.area

    @property
    def volume(self) -> float:
        """Enclosed volume in m³ (positive: validation refuses inside-out meshes)."""
        return self.measures.volume

    @property
    def mean_edge_length(self) -> float:
        """Mean length h of the undirected edges, in metres."""
        return self.measures.mean_edge_length

    @property
    def length_scale(self) -> float:
        """Root-mean-square distance of the vertices from their centroid, in metres.

        1 for the unit spheres; the Marching step (paper eq. 15) is measured in it.
        """
        return self.measures.length_scale

    @property
    def max_curvature(self) -> np.ndarray:
        """Largest absolute normal curvature at each vertex, (n,) in 1/m (see :class:`Measures`)."""
        return self.measures.max_curvature

    @property
    def is_convex(self) -> bool:
        """True when every edge is convex (see :attr:`Measures.is_convex`)."""
        return self.measures.is_convex

    @property
    def is_smooth_convex(self) -> bool:
        """Whether the mesh stands for a smooth convex shape: convex, and no two neighbouring faces
        turning by more than ``defaults.SMOOTH_TURNING_ANGLE``.  The mesh solver keeps the paper's
        model there (interpolated normals, Marching first, heat-method lengths, and a free segment
        leaving a contact point cannot enter); a convex mesh with sharp edges (a box, a capped
        cylinder) is solved like a non-convex one, since near a sharp edge the interpolated
        normals' tangent enters the solid and the rounded path is longer than the polyhedral one."""
        return self.is_convex and self.max_turning_angle <= defaults.SMOOTH_TURNING_ANGLE

    @property
    def max_turning_angle(self) -> float:
        """The largest angle between the normals of two neighbouring faces, in radians
        (see :attr:`Measures.turning_angles`): small on a finely tessellated smooth shape."""
        return self.measures.max_turning_angle

    @property
    def edges(self) -> np.ndarray:
        """Undirected edges as sorted vertex pairs, (e, 2) int64."""
        return self.topology.edges

    @property
    def face_adjacency(self) -> np.ndarray:
        """Face across the edge opposite each corner, (m, 3) int64."""
        return self.topology.face_adjacency

    @property
    def vertex_adjacency(self) -> sp.csr_matrix:
        """Vertex-vertex adjacency (n, n) CSR of 0/1; row i lists the one-ring of i."""
        return self.topology.vertex_adjacency

    @cached_property
    def content_hash(self) -> str:
        """SHA-256 of the vertex and face arrays (hex), identifying the geometry in logs and the disk cache."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.vertices, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(self.faces, dtype="<i8").tobytes())
        return h.hexdigest()

    def subdivided(self, levels: int = 1) -> "Surface":
        """The same polyhedron, each face split into 4 through its edge midpoints, ``levels`` times."""
        import trimesh  # lazy: importing trimesh costs 0.8 s of CPU here, and only tests and benchmarks subdivide

        levels = non_negative_int("levels", levels)
        V, F = self.vertices, self.faces
        for _ in range(levels):
            V, F = trimesh.remesh.subdivide(V, F)
        return Surface(np.asarray(V), np.asarray(F), name=f"{self.name}-x{4**levels}",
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
        n = max(positive_int("n", n), 2)
        path = self.strip_geodesics.shortest((segment.entry.face, segment.entry.bary),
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
    def strip_geodesics(self) -> StripGeodesicSolver:
        """The exact polyhedral geodesic solver, built once: its set-up (dual graph, angle sums) costs
        ~1000x one query on the 2562-vertex ellipsoid, so building it per polyline made drawing the
        cable every step cost more than the step (benchmarks/bench_env.py).  The wrapping solver's
        reported lengths on non-convex surfaces use this same solver."""
        return StripGeodesicSolver(self.vertices, self.faces, self.face_adjacency)

    @cached_property
    def locator(self) -> PointLocator:
        """Closest-point and inside/outside queries."""
        return PointLocator(self.vertices, self.faces, self.face_normals, self.vertex_normals,
                            self.face_adjacency)

    def closest_point(self, xyz) -> SurfacePoint:
        """Closest point of the surface to ``xyz`` (exact; 4-7 µs per query on the ellipsoid and
        the femur, docs/results.md, bench_locate).  The solver calls it only at cold starts: warm steps check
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
        return parse_source(source, self.vertices, self.faces, self.heat)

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
            Non-negative distances, finite on the pieces of the mesh the source
            touches and ``+inf`` on pieces it does not reach.
        """
        return self.heat.distance(self.heat_source(source))

    def tangent_field(self, source: SourceLike) -> np.ndarray:
        """Unit tangent vectors (n, 3) pointing towards ``source`` along geodesics.

        The negative normalized vertex gradient of :meth:`distance` (paper
        §2.1, eq. 4 interpolates it inside faces).
        """
        return self.tangents_of(self.distance(source))

    @property
    def vertex_gradient(self) -> sp.csr_matrix:
        """Per-vertex gradient operator (3n, n), tangent to the vertex normals."""
        return self.measures.vertex_gradient

    def tangents_of(self, phi: np.ndarray) -> np.ndarray:
        """Negative normalized vertex gradients (n, 3) of a per-vertex field ``phi``."""
        g = (self.vertex_gradient @ np.asarray(phi, dtype=np.float64)).reshape(-1, 3)
        norm = np.linalg.norm(g, axis=1, keepdims=True)
        return -np.divide(g, norm, out=np.zeros_like(g), where=norm > 0)

    # -- distance rows ------------------------------------------------------------
    def _table(self, mode: str) -> DistanceTable:
        return tables.distance_table(lambda: self.heat, mode=mode, n_vertices=self.n_vertices,
                                     content_hash=self.content_hash, heat_time_factor=self.heat_time_factor,
                                     max_bytes=self.matrix_max_bytes, name=self.name)

    @cached_property
    def distance_table(self) -> DistanceTable:
        """Distance rows for the wrapping solver: a matrix or an on-demand cache (:mod:`wrapsim.mesh.tables`)."""
        return self._table(tables.table_mode(self.distance_mode, self.n_vertices, self.matrix_max_bytes))

    def distance_matrix(self) -> np.ndarray:
        """All-pairs heat-method distances, (n, n) float32, row i from vertex i.

        Needs ``4 n**2`` bytes; refuses with :class:`~wrapsim.MemoryLimitError`
        above ``matrix_max_bytes``.  Built once (or read from the disk cache) and
        shared with the solver.
        """
        table = self.__dict__.get("distance_table")
        if table is None or table.mode != "matrix":  # never build a row cache only to replace it
            table = self._table("matrix")
            self.__dict__["distance_table"] = table
        return table.matrix
