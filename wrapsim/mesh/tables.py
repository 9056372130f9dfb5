"""Which distance table a surface gets, and where its matrix comes from.

Policy: ``distance_mode="auto"`` uses the all-pairs matrix when it needs at most
``defaults.DISTANCE_MATRIX_AUTO_BYTES`` (and ``matrix_max_bytes``), the row
cache above.  A matrix is read from the disk cache (:mod:`wrapsim.mesh.cache`)
when a file for the same mesh and settings exists, and stored there after a
build; a build estimated (from its first batch) to take more than
``defaults.BUILD_NOTICE_SECONDS`` says so on one line of stderr.

A mesh of several connected pieces gets no table: the wrapping solver needs
one connected surface (across pieces the distance is infinite), so it is
refused with a :class:`~wrapsim.MeshError` that says how to wrap over the
pieces instead (``Surface.distance`` itself works per piece).
"""

from __future__ import annotations

import sys
from typing import Callable

import numpy as np

from .. import defaults
from ..errors import MeshError
from ..geometry.distance_table import DistanceTable, build_matrix, check_matrix_size, matrix_bytes
from ..geometry.heat import HeatSolver
from . import cache

#: Bump when the stored distance matrix would change for the same mesh and settings.
MATRIX_VERSION = 1


def table_mode(distance_mode: str, n_vertices: int, max_bytes: int) -> str:
    """``matrix`` or ``rows`` for a surface's ``distance_mode``."""
    if distance_mode != "auto":
        return distance_mode
    limit = min(defaults.DISTANCE_MATRIX_AUTO_BYTES, max_bytes)
    return "matrix" if matrix_bytes(n_vertices) <= limit else "rows"


def matrix_key(content_hash: str, heat_time_factor: float) -> str:
    """Cache key of a distance matrix: the mesh and every setting its values depend on."""
    settings = (heat_time_factor, defaults.HEAT_SCALE, defaults.HEAT_FLOOR, defaults.HEAT_FALLBACK_GROWTH,
                defaults.HEAT_MAX_FALLBACKS, defaults.POISSON_SHIFT, defaults.HEAT_GRADIENT_RESCALE,
                defaults.HEAT_GRADIENT_NORM2_FLOOR)
    return cache.key("distance-matrix", MATRIX_VERSION, content_hash, settings)


def _notice(name: str, n: int, where: str) -> Callable[[float], None]:
    def say(seconds: float) -> None:
        print(f"wrapsim: building the {n} x {n} distance table of {name!r}, about {seconds:.0f} s ({where})",
              file=sys.stderr, flush=True)
    return say


def distance_table(heat: Callable[[], HeatSolver], *, mode: str, n_vertices: int, content_hash: str,
                   heat_time_factor: float, max_bytes: int, name: str) -> DistanceTable:
    """The :class:`DistanceTable` of a surface.

    Parameters
    ----------
    heat : callable
        Returns the surface's :class:`HeatSolver` (not called when the matrix comes from the cache).
    mode : {"matrix", "rows"}
        As chosen by :func:`table_mode`.
    """
    if mode == "rows":
        return DistanceTable(_connected(heat(), name), mode="rows", name=name)
    check_matrix_size(n_vertices, max_bytes, name)
    k = matrix_key(content_hash, heat_time_factor)
    matrix = cache.load(k)
    if matrix is not None and matrix.shape == (n_vertices, n_vertices):
        return DistanceTable(None, mode="matrix", matrix=matrix, name=name)
    path = cache.path_of(k)
    where = "disk cache off" if path is None else f"cached in {path.parent} for next time"
    solver = _connected(heat(), name)  # a stored matrix is of a connected mesh: only built ones are checked
    matrix = build_matrix(solver, max_bytes, name, on_slow=_notice(name, n_vertices, where))
    cache.store(k, matrix)
    return DistanceTable(solver, mode="matrix", matrix=matrix, name=name)


def _connected(heat: HeatSolver, name: str) -> HeatSolver:
    """``heat``, or a :class:`~wrapsim.MeshError` when its mesh has several connected pieces."""
    count, labels = heat.pieces
    if count > 1:
        sizes = np.bincount(labels)
        raise MeshError(
            f"the distance table of {name!r} needs one connected surface; got {count} pieces "
            f"({', '.join(map(str, sizes[:5]))}{', ...' if count > 5 else ''} vertices): across pieces "
            "the geodesic distance is infinite; load each piece as its own Surface and wrap over the list "
            "(Surface.distance works per piece)")
    return heat
