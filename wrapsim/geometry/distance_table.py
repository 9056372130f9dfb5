"""Distance rows served to the wrapping solver: an all-pairs matrix or an on-demand cache.

The paper's §5 notes that precomputing every distance field (an "affinity"
matrix) makes wrapping about 100x faster at a modest memory cost for small
meshes.  :class:`DistanceTable` gives the solver rows ``D[i, :]`` (distances
from vertex i to all vertices) either from that float32 matrix, built once in
batches, or from a bounded LRU cache of rows computed on first use, for
meshes whose matrix would not fit.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import TYPE_CHECKING

import numpy as np

from .. import defaults
from ..errors import InputError, MemoryLimitError

if TYPE_CHECKING:  # pragma: no cover
    from ..mesh.surface import Surface

#: Columns per batched heat solve are chosen to keep the gradient block under this.
_BATCH_BYTES = 64 * 1024**2


class DistanceTable:
    """Rows of heat-method distances between mesh vertices.

    Parameters
    ----------
    surface : Surface
    mode : {"matrix", "rows"}
        Build the (n, n) float32 matrix at once, or compute rows on demand.
    max_bytes : int
        Refuse to build a matrix larger than this.
    cache_rows : int
        Capacity of the row cache in ``rows`` mode.
    """

    def __init__(self, surface: "Surface", *, mode: str, max_bytes: int = defaults.DISTANCE_MATRIX_MAX_BYTES,
                 cache_rows: int = defaults.ROW_CACHE_SIZE):
        if mode not in ("matrix", "rows"):
            raise InputError(f"mode must be 'matrix' or 'rows'; got {mode!r}")
        if cache_rows < 1:
            raise InputError(f"cache_rows must be at least 1; got {cache_rows}")
        self.surface = surface
        self.mode = mode
        self.cache_rows = int(cache_rows)
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self.matrix: np.ndarray | None = None
        if mode == "matrix":
            self.matrix = self.build_matrix(surface, max_bytes)

    @staticmethod
    def matrix_bytes(n_vertices: int) -> int:
        """Memory of the all-pairs float32 matrix for ``n_vertices`` vertices."""
        return 4 * int(n_vertices) ** 2

    @staticmethod
    def build_matrix(surface: "Surface", max_bytes: int) -> np.ndarray:
        """All-pairs distances (n, n) float32, refusing above ``max_bytes``."""
        n = surface.n_vertices
        need = DistanceTable.matrix_bytes(n)
        if need > max_bytes:
            raise MemoryLimitError(
                f"the all-pairs distance matrix of {surface.name!r} ({n} vertices) needs "
                f"{need / 1024**2:.1f} MiB, above the limit of {max_bytes / 1024**2:.1f} MiB; "
                "raise matrix_max_bytes or use distance_mode='rows'"
            )
        out = np.empty((n, n), dtype=np.float32)
        for start, rows in _batches(surface, np.arange(n)):
            out[start:start + len(rows)] = rows
        out.setflags(write=False)
        return out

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
        for start, block in _batches(self.surface, np.array(missing, dtype=np.int64)):
            for i, row in zip(missing[start:start + len(block)], block):
                self._cache[i] = row.astype(np.float32)
                if len(self._cache) > self.cache_rows:
                    self._cache.popitem(last=False)
        out = np.empty((len(idx), self.surface.n_vertices), dtype=np.float32)
        for j, i in enumerate(idx.tolist()):
            row = self._cache.get(i)
            if row is None:  # evicted while filling a request larger than the cache
                row = self.surface.distance(i).astype(np.float32)
            else:
                self._cache.move_to_end(i)
            out[j] = row
        return out


def _batches(surface: "Surface", vertices: np.ndarray):
    """Yield (offset, rows) with rows computed in batched heat solves."""
    size = max(1, _BATCH_BYTES // (8 * 3 * surface.n_faces))
    heat = surface.heat
    for start in range(0, len(vertices), size):
        chunk = vertices[start:start + size]
        sources = [surface.heat_source(int(v)) for v in chunk]
        yield start, heat.vertex_distances(sources)
