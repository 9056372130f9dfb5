"""Heat-method geodesic distance (Crane, Weischedel & Wardetzky 2013; paper §2.2).

Three steps, both linear systems factored once per surface (sparse Cholesky,
:mod:`wrapsim.geometry.factor`; both matrices, and the underflow guard's, live
on the cotan Laplacian's sparsity pattern and share one symbolic analysis):

1. one backward-Euler heat step ``(M + t L) u = delta`` with ``t = c h**2``;
2. the normalized face gradient ``X = -grad u / |grad u|``;
3. the Poisson solve ``L phi = div X`` (shifted, ``L + eps M``, to fix the constant).

Two refinements, both measured in docs/results.md:

*Underflow guard.*  The backward-Euler kernel decays like ``exp(-d / sqrt(t))``;
on long, finely meshed bones (or with a small ``c``) ``u`` leaves the range of
float64, and obtuse (non-Delaunay) triangles make ``u`` change sign.  Either
way ``grad u`` has no meaningful direction there.  The right-hand side is
scaled so that ``u`` starts near ``defaults.HEAT_SCALE`` (doubling the usable
range), every face whose ``u`` is not positive, normal-range and finite is
marked, and on the marked faces ``X`` is taken from a heat step with a larger
``t`` (an independent, smoother estimate of the same direction), repeated until
no face is marked.  The extra factorizations are made only when needed and kept.

*Offset correction.*  The heat method recovers distance up to a near-constant
offset that comes from the point source (the discrete Poisson solution cannot
represent the cone at the source).  Edges are exact geodesics, so the
distances from a vertex source to its one-ring are known exactly: the
constant is chosen so that the field matches them on average (for a source
inside a face: the straight distances to the face's corners).

*Several pieces.*  On a mesh made of several connected pieces (a bone and a
separate patella in one file) the heat from a source never reaches the pieces
without a source: ``u`` is exactly zero there (both systems are block-diagonal
over the pieces), so those faces get no direction (``X = 0``), the guard works
on the reached pieces only, each reached piece gets its own constant (zero at
its source vertices, its own offset correction), and the distance to a vertex
of a piece the source does not reach is ``+inf``.  Each piece gets the heat
time ``t = c h**2`` of its own mean edge length and the Poisson shift of its own
area (``M + diag(t) L`` and ``L + diag(eps) M`` stay symmetric: ``L`` is
block-diagonal over the pieces), so every piece's distances are those of the
piece alone (to 1e-9, tests/geometry/test_heat.py).

Steps 2 and 3's right-hand side (gradient, normalization, divergence) run as
one compiled pass over the faces (numba, :func:`_divergence_of_directions`)
whenever the heat field is in range; it was 48 % of a query on the 2562-vertex
sphere as sparse products (docs/results.md, bench_heat).  The guarded path
stays in numpy: it runs only on the faces the guard marks.

Every tolerance is read from :mod:`wrapsim.defaults` when it is used.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .. import defaults
from ..checks import positive
from ..compiled import kernel
from ..errors import ConvergenceError, MeshError
from . import operators
from .factor import CholeskyAnalysis, CholeskyFactor
from .sources import HeatSource, OneRing

__all__ = ["HeatSolver", "HeatSource"]


def _unit_directions(g: np.ndarray, u: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """X = -g/|g| for face gradients g (m, 3, k) of heat fields u (n, k), and where
    X is meaningful (m, k): finite, non-zero gradient, every corner's heat
    positive and above ``defaults.HEAT_FLOOR``.

    Fast path: when the whole field is in range, one global rescaling keeps
    |g|**2 inside float64.  Otherwise ``np.hypot`` takes norms without
    overflow or underflow, face by face.
    """
    floor = defaults.HEAT_FLOOR
    if np.all(np.isfinite(u)) and u.min() > floor:
        with np.errstate(invalid="ignore", divide="ignore", over="ignore", under="ignore"):
            big = np.abs(g).max(axis=(0, 1))
            scaled = g if np.all(big < defaults.HEAT_GRADIENT_RESCALE) else g * (1.0 / big)
            norm2 = np.einsum("ijk,ijk->ik", scaled, scaled)
        if np.all(norm2 > defaults.HEAT_GRADIENT_NORM2_FLOOR) and np.all(np.isfinite(norm2)):
            return scaled / -np.sqrt(norm2)[:, None], np.ones(norm2.shape, bool)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        norm = np.hypot(np.hypot(g[:, 0], g[:, 1]), g[:, 2])
        X = g / -norm[:, None]
    corner_ok = np.isfinite(u) & (u > floor)
    ok = (norm > 0) & np.isfinite(norm) & corner_ok[F[:, 0]] & corner_ok[F[:, 1]] & corner_ok[F[:, 2]]
    X[~np.broadcast_to(ok[:, None], X.shape)] = 0.0
    return X, ok


@kernel(nogil=True)
def _divergence_of_directions(U, F, basis, area, floor, norm2_floor, out):  # pragma: no cover (compiled)
    """Steps 2 and 3's right-hand side in one pass over the faces, for heat fields U (n, k):
    ``out[:, j] = D @ X_j`` with ``X_j = -grad U_j / |grad U_j|`` (D the divergence of
    :func:`~wrapsim.geometry.operators.divergence_operator`, ``basis`` the per-face hat-function
    gradients (m, 3, 3), ``area`` the face areas), for every column whose field is in range:
    every heat value above ``floor`` (and finite), and every face gradient of the field divided
    by its largest value (so that no square overflows) with a squared norm above
    ``norm2_floor``.  Returns which columns were in range; the others are left zero, for the
    guarded path (:func:`_unit_directions`).  ``out`` must be zero on entry.
    """
    n, k = U.shape
    m = F.shape[0]
    good = np.ones(k, np.bool_)
    for j in range(k):
        top = 0.0
        for i in range(n):
            v = U[i, j]
            if not (v > floor and v < np.inf):  # also catches NaN
                good[j] = False
                break
            if v > top:
                top = v
        if not good[j]:
            continue
        s = 1.0 / top
        for f in range(m):
            a, b, c = U[F[f, 0], j] * s, U[F[f, 1], j] * s, U[F[f, 2], j] * s
            x0 = basis[f, 0, 0] * a + basis[f, 0, 1] * b + basis[f, 0, 2] * c
            x1 = basis[f, 1, 0] * a + basis[f, 1, 1] * b + basis[f, 1, 2] * c
            x2 = basis[f, 2, 0] * a + basis[f, 2, 1] * b + basis[f, 2, 2] * c
            norm2 = x0 * x0 + x1 * x1 + x2 * x2
            if not norm2 > norm2_floor:
                good[j] = False
                break
            r = -area[f] / np.sqrt(norm2)
            x0, x1, x2 = x0 * r, x1 * r, x2 * r
            for q in range(3):
                out[F[f, q], j] += basis[f, 0, q] * x0 + basis[f, 1, q] * x1 + basis[f, 2, q] * x2
        if not good[j]:
            out[:, j] = 0.0
    return good


class HeatSolver:
    """Prefactored heat-method distance on one triangle mesh.

    Parameters
    ----------
    V : (n, 3) float64
        Vertices (a valid closed manifold, see :func:`wrapsim.mesh.validation.check_mesh`).
    F : (m, 3) int64
        Faces.
    time_factor : float, optional
        ``c`` in ``t = c h**2``, h the mean edge length; ``defaults.HEAT_TIME_FACTOR`` when omitted.
    correct_offset : bool
        Apply the one-ring offset correction (module docstring).
    factor : callable, optional
        ``factor(A)`` returns an object whose ``solve(b)`` solves ``A x = b`` for ``b`` of shape
        (n,) or (n, k); when omitted, a :class:`~wrapsim.geometry.factor.CholeskyFactor` on one
        :class:`~wrapsim.geometry.factor.CholeskyAnalysis` of the pattern shared by every matrix
        (benchmarks pass SuperLU or cholespy to compare).

    Attributes
    ----------
    L, M, G, D
        Cotan stiffness (n, n), lumped mass (n,), face gradient (3m, n), divergence (n, 3m).
    t : float
        Heat time in m² (from the mean edge length of the whole mesh; on a mesh of several
        pieces each piece uses its own, ``piece_times``).
    ring : OneRing
        Vertex one-rings with edge lengths, for vertex sources.
    fallbacks_used : int
        How many queries needed the underflow fallback.
    pieces : (int, (n,) int64)
        How many connected pieces the mesh has and each vertex's piece.
    piece_times : (pieces,) float
        Heat time of each piece in m² (``(t,)`` on a connected mesh).
    """

    def __init__(self, V: np.ndarray, F: np.ndarray, *, time_factor: float | None = None,
                 correct_offset: bool = True, factor: Callable | None = None):
        time_factor = defaults.HEAT_TIME_FACTOR if time_factor is None else time_factor
        self.time_factor = positive("time_factor", time_factor)
        self.V, self.F = V, F
        self.n, self.m = len(V), len(F)
        self.correct_offset = bool(correct_offset)
        self._custom_factor = factor
        self._analysis: CholeskyAnalysis | None = None
        ops = operators.heat_operators(V, F)
        self.L, self.M, self.G, self.D = ops["L"], ops["M"], ops["G"], ops["D"]
        self._basis, self._areas = ops["basis"], ops["areas"]
        # Every matrix is built on L's arrays (no sparse sums): where L keeps its diagonal.
        L = self.L
        rows = np.repeat(np.arange(self.n), np.diff(L.indptr))
        self._diagonal = np.flatnonzero(L.indices == rows)
        if len(self._diagonal) != self.n:
            raise MeshError(f"every vertex must belong to a face; got {self.n - len(self._diagonal)} of "
                            f"{self.n} vertices in none")
        self._rows = rows
        # The compiled pass takes one canonical type set (writable C arrays): one specialization to compile.
        self._faces = np.array(F, dtype=np.int64, order="C")
        self.ring = OneRing(V, F, pattern=self.L)
        self.mean_edge = float(np.mean(self.ring.lengths))
        self.t = self.time_factor * self.mean_edge**2
        count, labels = connected_components(self.L, directed=False)
        self.pieces = (int(count), labels.astype(np.int64))
        if count == 1:
            self.piece_times = np.array([self.t])
            self._vertex_times = None
            shift = defaults.POISSON_SHIFT / float(self.M.sum()) * self.M
        else:  # each piece its own t and shift, as if it were alone (module docstring)
            edge_rows = labels[np.repeat(np.arange(self.n), np.diff(self.ring.indptr))]
            edge = (np.bincount(edge_rows, weights=self.ring.lengths, minlength=count)
                    / np.bincount(edge_rows, minlength=count))
            self.piece_times = self.time_factor * edge**2
            self._vertex_times = self.piece_times[labels]
            area = np.bincount(labels, weights=self.M, minlength=count)
            shift = defaults.POISSON_SHIFT / area[labels] * self.M
        self._heat = {0: self._factorize(self._heat_matrix(0))}
        self._poisson = self._factorize(self._on_pattern(L.data, shift))
        self.fallbacks_used = 0

    def _reached(self, source: HeatSource, u: np.ndarray) -> np.ndarray | None:
        """Which vertices (n,) bool the heat of ``source`` reaches: those of the pieces holding a
        source vertex; None when that is every vertex (one piece, or every piece has a source)."""
        if np.all(u != 0.0):  # heat reaches every vertex of a piece that holds a source
            return None
        count, labels = self.pieces
        if count == 1:  # exact zeros on one piece: underflow
            return None
        held = np.zeros(count, bool)
        held[labels[source.vertices[source.weights > 0]]] = True
        return None if held.all() else held[labels]

    def vertex_source(self, i: int) -> HeatSource:
        """The :class:`HeatSource` of vertex ``i`` (in range; :meth:`wrapsim.Surface.heat_source` checks)."""
        return self.ring.vertex(int(i))

    # -- the three steps -------------------------------------------------------
    def _on_pattern(self, data: np.ndarray, diagonal: np.ndarray) -> sp.csr_matrix:
        """The matrix with L's pattern and the values ``data`` (nnz,) plus ``diagonal`` (n,) on the diagonal."""
        values = np.array(data, dtype=np.float64)
        values[self._diagonal] += diagonal
        return sp.csr_matrix((values, self.L.indices, self.L.indptr), shape=self.L.shape, copy=False)

    def _factorize(self, A: sp.csr_matrix):
        """The factor of ``A`` (L's pattern): the shared analysis' Cholesky, or the caller's ``factor``."""
        if self._custom_factor is not None:
            return self._custom_factor(A)
        if self._analysis is None:
            self._analysis = CholeskyAnalysis(A)
        return CholeskyFactor(A, self._analysis)

    def _heat_matrix(self, level: int) -> sp.spmatrix:
        """``M + t L`` with ``t`` grown ``level`` times by ``defaults.HEAT_FALLBACK_GROWTH`` (per piece)."""
        growth = defaults.HEAT_FALLBACK_GROWTH**level
        if self._vertex_times is None:
            return self._on_pattern((self.t * growth) * self.L.data, self.M)
        return self._on_pattern((self._vertex_times * growth)[self._rows] * self.L.data, self.M)

    def _heat_factor(self, level: int):
        if level not in self._heat:
            self._heat[level] = self._factorize(self._heat_matrix(level))
        return self._heat[level]

    def _rhs(self, source: HeatSource) -> np.ndarray:
        b = np.zeros(self.n)
        b[source.vertices] = source.weights * (defaults.HEAT_SCALE * self.M[source.vertices].max())
        return b

    def _fast_rhs(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Poisson right-hand sides ``D @ X`` (n, k) of heat fields U (n, k), and which columns were in range."""
        U = np.require(U, dtype=np.float64, requirements=("C", "W"))
        out = np.zeros(U.shape)
        good = _divergence_of_directions(U, self._faces, self._basis, self._areas, defaults.HEAT_FLOOR,
                                         defaults.HEAT_GRADIENT_NORM2_FLOOR, out)
        return out, good

    def _direction_field(self, source: HeatSource, b: np.ndarray, u: np.ndarray,
                         reached: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        """Guarded path: unit field X (m,3) pointing away from the source, and the fallback level used.
        ``reached`` (n,) bool: the vertices of the pieces the heat reaches (None: all); the faces of
        the other pieces get ``X = 0``."""
        live = None if reached is None else reached[self.F[:, 0]]
        todo = None
        max_fallbacks = defaults.HEAT_MAX_FALLBACKS
        for level in range(max_fallbacks + 1):
            if level:
                u = self._heat_factor(level).solve(b)
            Xl, ok = _unit_directions((self.G @ u).reshape(self.m, 3, 1), u[:, None], self.F)
            Xl, ok = Xl[:, :, 0], ok[:, 0]
            if todo is None:
                X, todo = Xl, ~ok
                if live is not None:
                    todo &= live
                    X[~live] = 0.0
            else:
                use = todo & ok
                X[use] = Xl[use]
                todo &= ~ok
            if not todo.any():
                return X, level
        raise ConvergenceError(
            f"heat method: every face needs a usable heat gradient; got {int(todo.sum())} faces without one "
            f"even with t = {self.t * defaults.HEAT_FALLBACK_GROWTH**max_fallbacks:.3g} m² "
            f"({max_fallbacks} fallbacks)"
        )

    def divergence_rhs(self, source: HeatSource) -> np.ndarray:
        """Steps 1-2 and the Poisson right-hand side ``D @ X`` (n,) for ``source`` (guard included)."""
        return self._divergence_and_reach(source)[0]

    def _divergence_and_reach(self, source: HeatSource) -> tuple[np.ndarray, np.ndarray | None]:
        """:meth:`divergence_rhs` and the vertices the heat reaches (None: all, see :meth:`_reached`)."""
        b = self._rhs(source)
        u = self._heat_factor(0).solve(b)
        rhs, good = self._fast_rhs(u[:, None])
        if good[0]:
            return rhs[:, 0], None
        reached = self._reached(source, u)
        X, level = self._direction_field(source, b, u, reached)
        if level:
            self.fallbacks_used += 1
        return self.D @ X.ravel(), reached

    def distance(self, source: HeatSource) -> np.ndarray:
        """Geodesic distance (n,) from ``source``: non-negative; finite on every piece of the mesh
        that holds a source vertex, ``+inf`` on the other pieces (module docstring).

        Raises
        ------
        ConvergenceError
            If no heat step gives a usable gradient (never seen on a valid mesh).
        """
        rhs, reached = self._divergence_and_reach(source)
        phi = self._poisson.solve(rhs)
        count, labels = self.pieces
        if count == 1:
            self._fix_constant(phi, source)
            _check_finite(phi)
            return phi
        # Several pieces: each has its own free constant.
        for piece in np.unique(labels[source.vertices[source.weights > 0]]):
            on = labels[source.vertices] == piece
            near = labels[source.anchors] == piece
            part = HeatSource(source.vertices[on], source.weights[on], source.anchors[near],
                              source.anchor_distances[near], source.at_source[on])
            where = np.flatnonzero(labels == piece)
            values = phi[where]
            self._fix_constant(values, part, where)
            phi[where] = values
        if reached is None:
            _check_finite(phi)
        else:
            _check_finite(phi[reached])
            phi[~reached] = np.inf
        return phi

    def _fix_constant(self, phi: np.ndarray, source: HeatSource, where: np.ndarray | None = None) -> None:
        """In place: zero at the source, the offset correction, clamped at 0.  ``phi`` holds the
        values of the vertices ``where`` (all when None) of one piece the source reaches."""
        local = (lambda idx: idx) if where is None else (lambda idx: np.searchsorted(where, idx))
        at = local(source.vertices[source.at_source])
        # Fix the free constant: zero at the source ...
        phi -= phi[at].min() if len(at) else float(source.weights @ phi[local(source.vertices)])
        # ... then match the exactly known distances near the source on average.
        if self.correct_offset and len(source.anchors):
            phi += float(np.mean(source.anchor_distances - phi[local(source.anchors)]))
        phi[at] = 0.0
        np.maximum(phi, 0.0, out=phi)

    def vertex_distances(self, vertices: np.ndarray) -> np.ndarray:
        """Distances (k, n) from each of k vertices, solved in one batch.

        Same result as :meth:`distance` of each :meth:`vertex_source`; columns
        that need the underflow fallback (or whose heat misses a piece of the
        mesh) are redone one by one.
        """
        verts = np.asarray(vertices, dtype=np.int64)
        k = len(verts)
        out = np.empty((k, self.n))
        if k == 0:
            return out
        B = np.zeros((self.n, k))
        # Unscaled: columns that need the underflow range go through distance() one by one.
        B[verts, np.arange(k)] = self.M[verts]
        U = self._heat_factor(0).solve(B)
        rhs, good = self._fast_rhs(U)
        Phi = self._poisson.solve(rhs)
        ring = self.ring
        for j, v in enumerate(verts.tolist()):
            if not good[j]:
                out[j] = self.distance(ring.vertex(v))
                continue
            phi = Phi[:, j] - Phi[v, j]
            if self.correct_offset:
                s, e = ring.indptr[v], ring.indptr[v + 1]
                phi += float(np.mean(ring.lengths[s:e] - phi[ring.indices[s:e]]))
            phi[v] = 0.0
            np.maximum(phi, 0.0, out=phi)
            out[j] = phi
        _check_finite(out[good])  # the others were checked by distance()
        return out


def _check_finite(a: np.ndarray) -> None:
    if not np.all(np.isfinite(a)):
        raise ConvergenceError(
            f"heat method: distances must be finite; got {int(np.sum(~np.isfinite(a)))} non-finite values")
