"""Fill-reducing elimination order for sparse Cholesky: nested dissection on the matrix graph.

George's (1973) automatic nested dissection, with no coordinates: a
connected part of the graph larger than a leaf is cut by a level set of a
breadth-first search from a pseudo-peripheral vertex (the level where half
of the part's vertices lie below), thinned to the vertices of that level
that touch the level above; the two sides are ordered first (recursively),
the separator last.  Disconnected parts are ordered one after the other.
On a triangle mesh a level set is a closed ring around the start vertex, so
each cut is a short cycle of vertices (a great circle of a sphere), which
keeps the factor's fill near that of METIS' nested dissection.

It is computed once per sparsity pattern and shared by every matrix on it
(:class:`wrapsim.geometry.factor.CholeskyAnalysis`).
"""

from __future__ import annotations

import numpy as np

from .. import defaults
from ..checks import number, positive_int
from ..compiled import kernel
from ..errors import InputError


@kernel
def _nested_dissection(indptr, indices, leaf, balance):  # pragma: no cover (compiled)
    """Elimination order (n,) int64, new -> old, of the symmetric pattern (indptr, indices)
    (CSR, both triangles; the diagonal is ignored); parts of at most ``leaf`` vertices keep
    their breadth-first order; a cut leaves at least ``balance`` of a part on either side."""
    n = indptr.shape[0] - 1
    order = np.empty(n, np.int64)
    verts = np.arange(n).astype(np.int64)  # the vertices of every pending part, part by part
    scratch = np.empty(n, np.int64)
    owner = np.full(n, -1, np.int64)  # which part a vertex is in (the part's stamp)
    level = np.full(n, -1, np.int64)
    queue = np.empty(n, np.int64)
    # Pending parts: (first index in verts, size, first output position).
    stack = np.empty((2 * n + 2, 3), np.int64)
    top = 0
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, n, 0
    top = 1
    stamp = 0
    while top > 0:
        top -= 1
        start, size, out = stack[top, 0], stack[top, 1], stack[top, 2]
        if size == 0:
            continue
        stamp += 1
        for q in range(start, start + size):
            owner[verts[q]] = stamp
        # Breadth-first search from the first vertex, then again from the farthest vertex of
        # least degree when that lengthens the search (a pseudo-peripheral start; a third search
        # cost 40 % more time for 1-2 % less fill on the spheres and 4-6 % more on the femur).
        root = verts[start]
        depth = -1
        reached = 0
        for sweep in range(2):
            queue[0] = root
            level[root] = 0
            head, tail = 0, 1
            while head < tail:
                v = queue[head]
                head += 1
                for p in range(indptr[v], indptr[v + 1]):
                    w = indices[p]
                    if owner[w] == stamp and level[w] < 0:
                        level[w] = level[v] + 1
                        queue[tail] = w
                        tail += 1
            reached = tail
            new_depth = level[queue[tail - 1]]
            if reached < size or sweep == 1 or new_depth <= depth:
                depth = new_depth
                break
            depth = new_depth
            best = queue[tail - 1]
            q = tail - 1
            while q >= 0 and level[queue[q]] == new_depth:
                w = queue[q]
                if indptr[w + 1] - indptr[w] < indptr[best + 1] - indptr[best]:
                    best = w
                q -= 1
            for q in range(tail):
                level[queue[q]] = -1
            root = best
        if reached < size:
            # Disconnected: the reached component first, the rest after it (split again later).
            for q in range(reached):
                level[queue[q]] = -1
                owner[queue[q]] = -1
            rest = 0
            for q in range(start, start + size):
                v = verts[q]
                if owner[v] == stamp:
                    scratch[rest] = v
                    rest += 1
            for q in range(reached):
                verts[start + q] = queue[q]
            for q in range(rest):
                verts[start + reached + q] = scratch[q]
            stack[top, 0], stack[top, 1], stack[top, 2] = start + reached, rest, out + reached
            top += 1
            stack[top, 0], stack[top, 1], stack[top, 2] = start, reached, out
            top += 1
            continue
        if size <= leaf or depth < 2:
            for q in range(size):
                order[out + q] = queue[q]
                level[queue[q]] = -1
                owner[queue[q]] = -1
            continue
        # The narrowest level with at least ``balance`` of the part on either side (else the level
        # where half the part lies below): its vertices that touch the level above separate the sides.
        half = size // 2
        mid = level[queue[half]]
        if mid == 0:
            mid = 1
        if mid >= depth:
            mid = depth - 1
        for q in range(depth + 2):
            scratch[q] = 0
        for q in range(size):  # scratch[l + 1] = vertices at level l, then where level l starts
            scratch[level[queue[q]] + 1] += 1
        for q in range(1, depth + 2):
            scratch[q] += scratch[q - 1]
        least = scratch[mid + 1] - scratch[mid]
        for lv in range(1, depth):
            width = scratch[lv + 1] - scratch[lv]
            if (width < least and scratch[lv] >= balance * size
                    and size - scratch[lv + 1] >= balance * size):
                least = width
                mid = lv
        low, high = 0, 0
        for q in range(size):
            v = queue[q]
            lv = level[v]
            if lv < mid:
                low += 1
            elif lv > mid:
                high += 1
            else:
                touches = False
                for p in range(indptr[v], indptr[v + 1]):
                    w = indices[p]
                    if owner[w] == stamp and level[w] > mid:
                        touches = True
                        break
                if touches:
                    level[v] = -2  # separator mark
                else:
                    low += 1
        a, b, c = 0, low, low + high
        for q in range(size):
            v = queue[q]
            lv = level[v]
            if lv == -2:
                order[out + c] = v
                c += 1
            elif lv <= mid:
                verts[start + a] = v
                a += 1
            else:
                verts[start + b] = v
                b += 1
            level[v] = -1
            owner[v] = -1
        stack[top, 0], stack[top, 1], stack[top, 2] = start + low, high, out + low
        top += 1
        stack[top, 0], stack[top, 1], stack[top, 2] = start, low, out
        top += 1
    return order


def nested_dissection(indptr: np.ndarray, indices: np.ndarray, leaf: int | None = None,
                      balance: float | None = None) -> np.ndarray:
    """Fill-reducing elimination order of a symmetric sparsity pattern (module docstring).

    Parameters
    ----------
    indptr : (n + 1,) int
    indices : (nnz,) int
        The pattern in CSR (or CSC) form with both triangles stored.
    leaf : int, optional
        Parts of at most this many vertices are not cut further
        (``defaults.ORDERING_LEAF_SIZE`` when omitted).
    balance : float, optional
        A cut is the narrowest level set with at least this fraction of the part on either side
        (``defaults.ORDERING_BALANCE`` when omitted; 0.5 cuts at the median level).

    Returns
    -------
    (n,) int64
        ``order[k]`` is the original index of the k-th row and column eliminated.
    """
    leaf = positive_int("leaf", defaults.ORDERING_LEAF_SIZE if leaf is None else leaf)
    balance = number("balance", defaults.ORDERING_BALANCE if balance is None else balance)
    if not 0.0 <= balance <= 0.5:
        raise InputError(f"balance must be between 0 and 0.5; got {balance!r}")
    return _nested_dissection(np.ascontiguousarray(indptr, dtype=np.int64),
                              np.ascontiguousarray(indices, dtype=np.int64), leaf, balance)
