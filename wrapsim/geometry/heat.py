"""Heat-method geodesic distance (Crane, Weischedel & Wardetzky 2013; paper §2.2).

Three steps, both linear systems factored once per surface:

1. one backward-Euler heat step ``(M + t L) u = delta`` with ``t = c h**2``;
2. the normalized face gradient ``X = -grad u / |grad u|``;
3. the Poisson solve ``L phi = div X`` (shifted, ``L + eps M``, to fix the constant).

Two refinements, both measured in docs/results.md:

*Underflow guard.*  The backward-Euler kernel decays like ``exp(-d / sqrt(t))``;
on long, finely meshed bones (or with a small ``c``) ``u`` leaves the range of
float64, and obtuse (non-Delaunay) triangles make ``u`` change sign.  Either
way ``grad u`` has no meaningful direction there.  The right-hand side is
scaled so that ``u`` starts near 1e250 (doubling the usable range), every face
whose ``u`` is not positive, normal-range and finite is marked, and on the
marked faces ``X`` is taken from a heat step with a 4x larger ``t`` (an
independent, smoother estimate of the same direction), repeated until no face
is marked.  The extra factorizations are made only when needed and kept.

*Offset correction.*  The heat method recovers distance up to a near-constant
offset that comes from the point source (the discrete Poisson solution cannot
represent the cone at the source).  Edges are exact geodesics, so the
distances from a vertex source to its one-ring are known exactly: the
constant is chosen so that the field matches them on average (for a source
inside a face: the straight distances to the face's corners).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .. import defaults
from ..errors import InputError
from . import operators

_HEAT_SCALE = defaults.HEAT_SCALE
_HEAT_FLOOR = defaults.HEAT_FLOOR
_FALLBACK_GROWTH = defaults.HEAT_FALLBACK_GROWTH
_MAX_FALLBACKS = defaults.HEAT_MAX_FALLBACKS


def _factor(A: sp.spmatrix):
    """Sparse LU of a symmetric positive definite matrix without pivoting.

    Minimum-degree ordering on A^T + A with supernode relaxation and panel
    size 1: on the 40962-vertex sphere this factors 4x faster than the same
    ordering with SuperLU's default supernodes and solves 2x faster than
    SuperLU's defaults (docs/results.md, benchmarks/bench_factor.py).
    """
    return splu(
        sp.csc_matrix(A),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        relax=1,
        panel_size=1,
        options=dict(SymmetricMode=True),
    )


def _unit_directions(g: np.ndarray, u: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """X = -g/|g| for face gradients g (m, 3, k) of heat fields u (n, k), and where
    X is meaningful (m, k): finite, non-zero gradient, every corner's heat
    positive and above the floor.

    Fast path: when the whole field is in range, one global rescaling keeps
    |g|**2 inside float64.  Otherwise ``np.hypot`` takes norms without
    overflow or underflow, face by face.
    """
    if np.all(np.isfinite(u)) and u.min() > _HEAT_FLOOR:
        with np.errstate(invalid="ignore", divide="ignore", over="ignore", under="ignore"):
            big = np.abs(g).max(axis=(0, 1))
            scaled = g if np.all(big < 1e150) else g * (1.0 / big)
            norm2 = np.einsum("ijk,ijk->ik", scaled, scaled)
        if np.all(norm2 > 1e-280) and np.all(np.isfinite(norm2)):
            return scaled / -np.sqrt(norm2)[:, None], np.ones(norm2.shape, bool)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        norm = np.hypot(np.hypot(g[:, 0], g[:, 1]), g[:, 2])
        X = g / -norm[:, None]
    corner_ok = np.isfinite(u) & (u > _HEAT_FLOOR)
    ok = (norm > 0) & np.isfinite(norm) & corner_ok[F[:, 0]] & corner_ok[F[:, 1]] & corner_ok[F[:, 2]]
    X[~np.broadcast_to(ok[:, None], X.shape)] = 0.0
    return X, ok


@dataclass(frozen=True)
class HeatSource:
    """Sources of a distance query: vertex indices with weights, and exact distances
    from the source to nearby vertices for the offset correction.

    Attributes
    ----------
    vertices : (k,) int64
        Vertices carrying the initial heat.
    weights : (k,) float64
        Heat at each (barycentric coordinates for a point source, ones for vertices).
    anchors : (a,) int64
        Vertices whose exact distance to the source is known.
    anchor_distances : (a,) float64
        Those distances (metres).
    at_source : (k,) bool
        Which of ``vertices`` are source vertices, whose distance is 0.
    """

    vertices: np.ndarray
    weights: np.ndarray
    anchors: np.ndarray
    anchor_distances: np.ndarray
    at_source: np.ndarray


class HeatSolver:
    """Prefactored heat-method distance on one triangle mesh.

    Parameters
    ----------
    V : (n, 3) float64
        Vertices (a valid closed manifold, see :func:`wrapsim.mesh.validation.check_mesh`).
    F : (m, 3) int64
        Faces.
    time_factor : float
        ``c`` in ``t = c h**2``, h the mean edge length.
    correct_offset : bool
        Apply the one-ring offset correction (module docstring).
    """

    def __init__(self, V: np.ndarray, F: np.ndarray, *, time_factor: float = defaults.HEAT_TIME_FACTOR,
                 correct_offset: bool = True):
        if not np.isfinite(time_factor) or time_factor <= 0:
            raise InputError(f"time_factor must be a positive finite number; got {time_factor!r}")
        self.V, self.F = V, F
        self.n, self.m = len(V), len(F)
        self.time_factor = float(time_factor)
        self.correct_offset = bool(correct_offset)
        self.L = operators.cotangent_laplacian(V, F)
        self.M = operators.lumped_mass(V, F)
        self.G = operators.gradient_operator(V, F)
        self.D = operators.divergence_operator(V, F)
        edges = np.concatenate([V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 1]], V[F[:, 0]] - V[F[:, 2]]])
        self.mean_edge = float(np.mean(np.linalg.norm(edges, axis=1)))
        self.t = self.time_factor * self.mean_edge**2
        self._heat = {0: _factor(sp.diags(self.M) + self.t * self.L)}
        shift = defaults.POISSON_SHIFT / float(self.M.sum())
        self._poisson = _factor(self.L + shift * sp.diags(self.M))
        self.fallbacks_used = 0  # how many queries needed the underflow fallback

    # -- the three steps -------------------------------------------------------
    def _heat_factor(self, level: int):
        if level not in self._heat:
            t = self.t * _FALLBACK_GROWTH**level
            self._heat[level] = _factor(sp.diags(self.M) + t * self.L)
        return self._heat[level]

    def _direction_field(self, source: HeatSource) -> tuple[np.ndarray, int]:
        """Unit field X (m,3) pointing away from the source, and the fallback level used."""
        X = todo = None
        for level in range(_MAX_FALLBACKS + 1):
            b = np.zeros(self.n)
            b[source.vertices] = source.weights * (_HEAT_SCALE * self.M[source.vertices].max())
            u = self._heat_factor(level).solve(b)
            Xl, ok = _unit_directions((self.G @ u).reshape(self.m, 3, 1), u[:, None], self.F)
            Xl, ok = Xl[:, :, 0], ok[:, 0]
            if X is None:
                X, todo = Xl, ~ok
            else:
                use = todo & ok
                X[use] = Xl[use]
                todo &= ~ok
            if not todo.any():
                return X, level
        raise FloatingPointError(
            f"heat method: {int(todo.sum())} faces have no usable heat gradient even with "
            f"t = {self.t * _FALLBACK_GROWTH**_MAX_FALLBACKS:.3g}"
        )

    def distance(self, source: HeatSource) -> np.ndarray:
        """Geodesic distance (n,) from ``source``; non-negative and finite.

        Raises
        ------
        FloatingPointError
            If no heat step gives a usable gradient (never seen on a valid mesh).
        """
        X, level = self._direction_field(source)
        if level:
            self.fallbacks_used += 1
        phi = self._poisson.solve(self.D @ X.ravel())
        # Fix the free constant: zero at the source ...
        phi -= np.min(phi[source.vertices[source.at_source]]) if source.at_source.any() else \
            float(source.weights @ phi[source.vertices])
        # ... then match the exactly known distances near the source on average.
        if self.correct_offset and len(source.anchors):
            phi += float(np.mean(source.anchor_distances - phi[source.anchors]))
        phi[source.vertices[source.at_source]] = 0.0
        np.maximum(phi, 0.0, out=phi)
        if not np.all(np.isfinite(phi)):
            raise FloatingPointError("heat method produced non-finite distances")
        return phi

    def vertex_distances(self, sources: list[HeatSource]) -> np.ndarray:
        """Distances (k, n) from k single-vertex sources, solved in one batch.

        Same result as calling :meth:`distance` for each source; columns that
        need the underflow fallback are redone one by one.
        """
        k = len(sources)
        out = np.empty((k, self.n))
        if k == 0:
            return out
        verts = np.array([s.vertices[0] for s in sources])
        B = np.zeros((self.n, k))
        # Unscaled: columns that need the underflow range go through distance() one by one.
        B[verts, np.arange(k)] = self.M[verts]
        U = self._heat_factor(0).solve(B)
        X, ok = _unit_directions((self.G @ U).reshape(self.m, 3, k), U, self.F)
        good = ok.all(axis=0)
        X[:, :, ~good] = 0.0
        Phi = self._poisson.solve(self.D @ X.reshape(3 * self.m, k))
        for j, source in enumerate(sources):
            if not good[j]:
                out[j] = self.distance(source)
                continue
            phi = Phi[:, j] - Phi[verts[j], j]
            if self.correct_offset and len(source.anchors):
                phi += float(np.mean(source.anchor_distances - phi[source.anchors]))
            phi[verts[j]] = 0.0
            np.maximum(phi, 0.0, out=phi)
            out[j] = phi
        if not np.all(np.isfinite(out)):
            raise FloatingPointError("heat method produced non-finite distances")
        return out

