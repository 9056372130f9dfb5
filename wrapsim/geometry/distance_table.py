"""Distance rows served to the wrapping solver: an all-pairs matrix or an on-demand cache.

The paper's §5 notes that precomputing every distance field (an "affinity"
matrix) makes wrapping about 100x faster at a modest memory cost for small
meshes.  :class:`DistanceTable` gives the solver rows ``D[i, :]`` (distances
from vertex i to all vertices) either from that float32 matrix, built once in
batched solves on the heat solver's factors, or from a bounded LRU cache of
rows computed on first use, for meshes whose matrix would not fit.

It works on a :class:`~wrapsim.geometry.heat.HeatSolver` alone (plain arrays
and the prefactored solver); which mode a surface uses, and whether the matrix
comes from the disk cache, is decided in :mod:`wrapsim.mesh.tables`.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import Callable

import numpy as np

from .. import defaults
from ..checks import choice, positive_int
from ..errors import InputError, MemoryLimitError
from .heat import HeatSolver


def matrix_bytes(n_vertices: int) -> int:
    """Memory of the all-pairs float32 matrix for ``n_vertices`` vertices."""
    return 4 * int(n_vertices) ** 2


def check_matrix_size(n_vertices: int, max_bytes: int, name: str = "mesh") -> None:
    """Raise :class:`~wrapsim.MemoryLimitError` when the matrix would need more than ``max_bytes``."""
    need = matrix_bytes(n_vertices)
    if need > max_bytes:
        raise MemoryLimitError(
            f"the all-pairs distance matrix of {name!r} ({n_vertices} vertices) needs "
            f"{need / 1024**2:.1f} MiB, above the limit of {max_bytes / 1024**2:.1f} MiB; "
            "raise matrix_max_bytes or use distance_mode='rows'"
        )


def build_matrix(heat: HeatSolver, max_bytes: int | None = None, name: str = "mesh",
                 on_slow: Callable[[float], None] | None = None) -> np.ndarray:
    """All-pairs distances (n, n) float32, read-only, refusing above ``max_bytes``.

    Parameters
    ----------
    heat : HeatSolver
    max_bytes : int, optional
        ``defaults.DISTANCE_MATRIX_MAX_BYTES`` when omitted.
    name : str
        Surface label for the error message.
    on_slow : callable, optional
        Called once with the estimated remaining seconds (measured on the first
        batch) when that exceeds ``defaults.BUILD_NOTICE_SECONDS``.
    """
    n = heat.n
    check_matrix_size(n, defaults.DISTANCE_MATRIX_MAX_BYTES if max_bytes is None else max_bytes, name)
    out = np.empty((n, n), dtype=np.float32)
    t0 = time.perf_counter()
    for start, rows in _batches(heat, np.arange(n)):
        out[start:start + len(rows)] = rows
        if start == 0 and on_slow is not None:
            done = len(rows)
            remaining = (time.perf_counter() - t0) * (n - done) / done
            if remaining > defaults.BUILD_NOTICE_SECONDS:
                on_slow(remaining)
    out.setflags(write=False)
    return out


class DistanceTable:
    """Rows of heat-method distances between mesh vertices.

    Parameters
    ----------
    heat : HeatSolver or None
        The prefactored solver of the mesh; may be None in ``matrix`` mode when ``matrix`` is given.
    mode : {"matrix", "rows"}
        Hold the (n, n) float32 matrix, or compute rows on demand.
    matrix : (n, n) float32, optional
        The matrix when it is already built (e.g. read from the disk cache);
        built with :func:`build_matrix` otherwise (``matrix`` mode only).
    max_bytes : int, optional
        Refuse to build a matrix larger than this (``defaults.DISTANCE_MATRIX_MAX_BYTES``).
    cache_rows : int, optional
        Capacity of the row cache in ``rows`` mode (``defaults.ROW_CACHE_SIZE``).
    name : str
        Surface label for messages.
    """

    def __init__(self, heat: HeatSolver | None, *, mode: str, matrix: np.ndarray | None = None,
                 max_bytes: int | None = None, cache_rows: int | None = None, name: str = "mesh"):
        self.mode = choice("mode", mode, ("matrix", "rows"))
        self.cache_rows = positive_int("cache_rows", defaults.ROW_CACHE_SIZE if cache_rows is None else cache_rows)
        if heat is None and (mode == "rows" or matrix is None):
            raise InputError(f"a {mode!r} distance table needs the heat solver; got heat=None")
        self.heat = heat
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self.matrix: np.ndarray | None = None
        if mode == "matrix":
            self.matrix = build_matrix(heat, max_bytes, name) if matrix is None else matrix
            if self.matrix.ndim != 2 or self.matrix.shape[0] != self.matrix.shape[1]:
                raise InputError(f"matrix must have shape (n, n); got {self.matrix.shape}")
        self.n = heat.n if heat is not None else self.matrix.shape[0]

    def block(self, rows, cols) -> np.ndarray:
        """Distances (len(rows), len(cols)) float64 from the vertices ``rows`` to ``cols``."""
        if self.matrix is not None:
            return self.matrix[np.asarray(rows)[:, None], np.asarray(cols)].astype(np.float64)
        return self.rows(rows)[:, cols].astype(np.float64)

    def rows(self, vertices) -> np.ndarray:
        """Distance rows (k, n) float32 from each vertex in ``vertices``."""
        idx = np.asarray(vertices, dtype=np.int64)
        if self.matrix is not None:
            return self.matrix[idx]
        missing = [int(i) for i in dict.fromkeys(idx.tolist()) if int(i) not in self._cache]
        for start, block in _batches(self.heat, np.array(missing, dtype=np.int64)):
            for i, row in zip(missing[start:start + len(block)], block):
                self._cache[i] = row.astype(np.float32)
                if len(self._cache) > self.cache_rows:
                    self._cache.popitem(last=False)
        out = np.empty((len(idx), self.n), dtype=np.float32)
        for j, i in enumerate(idx.tolist()):
            row = self._cache.get(i)
            if row is None:  # evicted while filling a request larger than the cache
                row = self.heat.distance(self.heat.vertex_source(i)).astype(np.float32)
            else:
                self._cache.move_to_end(i)
            out[j] = row
        return out


def _batches(heat: HeatSolver, vertices: np.ndarray):
    """Yield (offset, rows) with rows computed in batched heat solves."""
    size = max(1, defaults.DISTANCE_BATCH_BYTES // (8 * 3 * heat.m))
    for start in range(0, len(vertices), size):
        yield start, heat.vertex_distances(vertices[start:start + size])
