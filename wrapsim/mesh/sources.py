"""Parsing the ``source`` argument of :meth:`wrapsim.Surface.distance` into a heat source.

Accepted: a vertex index, a sequence of vertex indices (distance to the
nearest), or a surface point ``(face, bary)`` (a :class:`SurfacePoint` or a
pair).  Anything else, or an index out of range, is an
:class:`~wrapsim.InputError` that says what came.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import defaults
from ..errors import InputError
from ..geometry.heat import HeatSolver
from ..geometry.sources import HeatSource, point_source
from .locate import SurfacePoint

SourceLike = Any  # int | Sequence[int] | SurfacePoint | tuple[int, Sequence[float]]


def _is_surface_point(source: Any) -> bool:
    return isinstance(source, SurfacePoint) or (
        isinstance(source, tuple) and len(source) in (2, 3) and np.ndim(source[1]) == 1
        and np.size(source[1]) == 3 and np.ndim(source[0]) == 0
    )


def parse_source(source: SourceLike, V: np.ndarray, F: np.ndarray, heat: HeatSolver) -> HeatSource:
    """The :class:`~wrapsim.geometry.sources.HeatSource` of ``source`` on the mesh (V, F).

    Parameters
    ----------
    source : int, sequence of int, SurfacePoint or (face, bary)
    V : (n, 3) float64
    F : (m, 3) int64
    heat : HeatSolver
        The mesh's solver (its one-rings give vertex sources their anchors).
    """
    n, m = len(V), len(F)
    if isinstance(source, (int, np.integer)) and not isinstance(source, bool):
        i = int(source)
        if not 0 <= i < n:
            raise InputError(f"source vertices must be in [0, {n - 1}]; got {[i]}")
        return heat.vertex_source(i)
    if _is_surface_point(source):
        face, bary = int(source[0]), np.asarray(source[1], dtype=np.float64)
        if not 0 <= face < m:
            raise InputError(f"source face must be in [0, {m - 1}]; got {face}")
        if (not np.all(np.isfinite(bary)) or np.any(bary < -defaults.BARY_NEGATIVE_TOL)
                or abs(bary.sum() - 1) > defaults.BARY_SUM_TOL):
            raise InputError(f"source barycentric coordinates must be >= 0 and sum to 1; got {bary.tolist()}")
        return point_source(V, F, face, bary)
    idx = np.atleast_1d(np.asarray(source))
    if idx.ndim != 1 or len(idx) == 0 or idx.dtype.kind not in "iu":
        raise InputError(
            f"source must be a vertex index, a list of vertex indices or (face, bary); got {source!r}"
        )
    idx = np.unique(idx.astype(np.int64))
    if idx[0] < 0 or idx[-1] >= n:
        raise InputError(f"source vertices must be in [0, {n - 1}]; got {idx[(idx < 0) | (idx >= n)].tolist()}")
    return heat.ring.vertex_set(idx)
