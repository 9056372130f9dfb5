"""Prefactored sparse Cholesky solves for the heat method's symmetric positive definite systems.

Both systems of the heat method, ``M + t L`` and ``L + eps M`` (and the
underflow guard's ``M + t' L``), are symmetric positive definite on one
sparsity pattern, that of the cotan Laplacian.  wrapsim factors them with its
own supernodal Cholesky ``P A P^T = L L^T`` (numba kernels, this module) in two
stages:

*Analysis* (:class:`CholeskyAnalysis`, once per pattern): a fill-reducing
order (nested dissection, :mod:`wrapsim.geometry.ordering`), postordered along
the elimination tree; the column counts of L from the row subtrees; supernodes
(runs of columns ``j, j + 1`` with ``parent(j) = j + 1`` and the same rows
below), relaxed by CHOLMOD's rule (a supernode merges into its parent when the
merged block stays narrow or holds few explicit zeros,
``defaults.CHOLESKY_RELAX_COLUMNS``); each supernode's row indices; and where
each entry of A lands in the factor.  Every matrix on the pattern shares it.

*Numeric factor* (:class:`CholeskyFactor`): each supernode is a dense
column-major block (its rows x its columns); the blocks are factored in order
(a dense Cholesky of the block's columns), each sending its rank-k update to
the ancestor supernodes it touches (right-looking, relative row indices by a
merge of the two sorted row lists).

*Solves* walk the supernodes once forward and once backward; within a
supernode the row indices are gathered (or scattered) once per row, not once
per non-zero, which is what makes a supernodal solve faster than a column by
column one.  Several right-hand sides run together (innermost loop), which the
distance table's batched solves use.

Why not CHOLMOD (through cholespy, wrapsim's factorization before): it redoes
its ordering in every factorization (about half of its 10 ms per matrix on the
2562-vertex sphere) and cannot share it between matrices of one pattern.  Here
the analysis is ~3 ms and each numeric factorization ~1.2 ms there; solves are
1.2-1.3x CHOLMOD's, distances the same to 1e-14 (docs/results.md, bench_factor).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .. import defaults
from ..compiled import kernel
from ..errors import InputError
from .ordering import nested_dissection


# -- analysis ---------------------------------------------------------------------------------------
@kernel
def _symbolic(indptr, indices, order, relax_cols, relax_zeros):  # pragma: no cover (compiled)
    """Symbolic Cholesky of the symmetric pattern (indptr, indices) eliminated in ``order``
    (new -> old), with supernodes relaxed by ``relax_cols`` (3,) and ``relax_zeros`` (3,)
    (``defaults.CHOLESKY_RELAX_COLUMNS``, ``CHOLESKY_RELAX_ZEROS``).  Returns (order postordered,
    supernode first columns (ns + 1,), supernode of each column (n,), row pointers (ns + 1,), row
    indices, block pointers (ns + 1,), position of each CSR entry of the pattern in the factor's
    values (-1: strictly upper), non-zeros of each column of L (n,))."""
    n = order.shape[0]
    inverse = np.empty(n, np.int64)
    for k in range(n):
        inverse[order[k]] = k
    # Elimination tree (Liu's algorithm with path compression).
    parent = np.full(n, -1, np.int64)
    ancestor = np.full(n, -1, np.int64)
    for k in range(n):
        old = order[k]
        for p in range(indptr[old], indptr[old + 1]):
            i = inverse[indices[p]]
            while i != -1 and i < k:
                nxt = ancestor[i]
                ancestor[i] = k
                if nxt == -1:
                    parent[i] = k
                i = nxt
    # Postorder: children before parents, each subtree contiguous.
    head = np.full(n, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    for j in range(n - 1, -1, -1):
        if parent[j] != -1:
            nxt[j] = head[parent[j]]
            head[parent[j]] = j
    post = np.empty(n, np.int64)
    stack = np.empty(n, np.int64)
    k = 0
    for root in range(n):
        if parent[root] != -1:
            continue
        top = 0
        stack[0] = root
        while top >= 0:
            v = stack[top]
            child = head[v]
            if child == -1:
                top -= 1
                post[k] = v
                k += 1
            else:
                head[v] = nxt[child]
                top += 1
                stack[top] = child
    relabel = np.empty(n, np.int64)
    for k in range(n):
        relabel[post[k]] = k
    order2 = np.empty(n, np.int64)
    parent2 = np.full(n, -1, np.int64)
    for k in range(n):
        order2[k] = order[post[k]]
        if parent[post[k]] != -1:
            parent2[k] = relabel[parent[post[k]]]
    for k in range(n):
        inverse[order2[k]] = k
    # Column counts from the row subtrees: L(i, k) != 0 for every k on the tree paths from the
    # columns of row i's lower entries up to i.
    count = np.ones(n, np.int64)
    mark = np.full(n, -1, np.int64)
    for i in range(n):
        mark[i] = i
        old = order2[i]
        for p in range(indptr[old], indptr[old + 1]):
            k = inverse[indices[p]]
            if k >= i:
                continue
            while mark[k] != i:
                count[k] += 1
                mark[k] = i
                k = parent2[k]
    # Fundamental supernodes: column j joins j - 1's when it is j - 1's parent with the same rows below.
    head[:] = -1  # reused: the fundamental supernode of each column
    ffirst = np.empty(n + 1, np.int64)
    nf = 0
    for j in range(n):
        if j > 0 and parent2[j - 1] == j and count[j - 1] == count[j] + 1:
            head[j] = nf - 1
        else:
            ffirst[nf] = j
            head[j] = nf
            nf += 1
    ffirst[nf] = n
    # Relaxed amalgamation (CHOLMOD's rule): a supernode whose last column's parent is the first
    # column of the next one merges into it when the merged block stays small or holds few zeros.
    group_first = np.empty(nf, np.int64)  # per group (named by its top fundamental supernode)
    group_true = np.empty(nf, np.int64)  # non-zeros of L in the group's columns
    group = np.empty(nf, np.int64)
    for g in range(nf - 1, -1, -1):
        f, last = ffirst[g], ffirst[g + 1] - 1
        true = 0
        for j in range(f, last + 1):
            true += count[j]
        top = g
        if parent2[last] == last + 1:
            top = group[head[last + 1]]
            if group_first[top] == last + 1:
                cols = ffirst[top + 1] - f
                nrows = cols + count[ffirst[top + 1] - 1] - 1
                dense = cols * nrows - cols * (cols - 1) // 2
                zeros = (dense - true - group_true[top]) / dense
                if not (cols <= relax_cols[0] or (cols <= relax_cols[1] and zeros <= relax_zeros[0])
                        or (cols <= relax_cols[2] and zeros <= relax_zeros[1]) or zeros <= relax_zeros[2]):
                    top = g
            else:
                top = g
        group[g] = top
        if top == g:
            group_first[g] = f
            group_true[g] = true
        else:
            group_first[top] = f
            group_true[top] += true
    snode = np.empty(n, np.int64)
    first = np.empty(nf + 1, np.int64)
    ns = 0
    for g in range(nf):
        if group[g] == g:
            first[ns] = group_first[g]
            for j in range(group_first[g], ffirst[g + 1]):
                snode[j] = ns
            ns += 1
    first[ns] = n
    first = first[:ns + 1].copy()
    rowptr = np.zeros(ns + 1, np.int64)
    blockptr = np.zeros(ns + 1, np.int64)
    for s in range(ns):
        nr = first[s + 1] - first[s] + count[first[s + 1] - 1] - 1
        rowptr[s + 1] = rowptr[s] + nr
        blockptr[s + 1] = blockptr[s] + nr * (first[s + 1] - first[s])
    rows = np.empty(rowptr[ns], np.int64)
    fill = np.empty(ns, np.int64)
    for s in range(ns):
        nc = first[s + 1] - first[s]
        for c in range(nc):
            rows[rowptr[s] + c] = first[s] + c
        fill[s] = rowptr[s] + nc
    # The rows below each supernode, in increasing order: row i is below supernode s when its
    # row subtree passes s (whose columns form a path of the tree: the walk jumps to s's last).
    mark[:] = -1
    for i in range(n):
        old = order2[i]
        for p in range(indptr[old], indptr[old + 1]):
            k = inverse[indices[p]]
            if k >= i:
                continue
            while True:
                s = snode[k]
                last = first[s + 1] - 1
                if last >= i or mark[last] == i:  # i's own supernode, or walked already
                    break
                mark[last] = i
                rows[fill[s]] = i
                fill[s] += 1
                k = parent2[last]
    # Where every lower entry of the pattern goes in the blocks.
    where = np.full(indices.shape[0], -1, np.int64)
    for old in range(n):
        i = inverse[old]
        for p in range(indptr[old], indptr[old + 1]):
            j = inverse[indices[p]]
            if i < j:
                continue
            s = snode[j]
            lo, hi = rowptr[s], rowptr[s + 1]
            while lo < hi:  # binary search of i among s's rows
                mid = (lo + hi) // 2
                if rows[mid] < i:
                    lo = mid + 1
                else:
                    hi = mid
            nr = rowptr[s + 1] - rowptr[s]
            where[p] = blockptr[s] + (j - first[s]) * nr + (lo - rowptr[s])
    return order2, first, snode, rowptr, rows, blockptr, where, count


# -- numeric factor ---------------------------------------------------------------------------------
# The inner loops index with unsigned integers (``U``): with signed ones numba adds the check for a
# negative (wrap-around) index to every access, which keeps LLVM from vectorizing the loop (measured
# 0.9 against 0.2 ns per entry on a dense column update).
U = np.uint64


@kernel
def _factor(data, where, first, snode, rowptr, rows, blockptr, values):  # pragma: no cover (compiled)
    """Supernodal right-looking Cholesky into ``values`` (the blocks, zero on entry) of the matrix
    whose pattern entries are ``data``.  Returns -1, or the first column with a pivot that is not
    positive (not positive definite)."""
    for p in range(data.shape[0]):
        if where[p] >= 0:
            values[where[p]] += data[p]
    ns = first.shape[0] - 1
    maxrows = 0
    for s in range(ns):
        maxrows = max(maxrows, rowptr[s + 1] - rowptr[s])
    w = np.empty(maxrows)
    rel = np.empty(maxrows, np.uint64)
    for s in range(ns):
        f = first[s]
        nc = first[s + 1] - f
        r0 = rowptr[s]
        nr = rowptr[s + 1] - r0
        unr = U(nr)
        base = blockptr[s]
        # Dense Cholesky of the block's columns (its diagonal block and the rows below).
        for c in range(nc):
            col = U(base + c * nr)
            uc = U(c)
            d = values[col + uc]
            if not d > 0.0:
                return f + c
            d = np.sqrt(d)
            values[col + uc] = d
            inv = 1.0 / d
            for r in range(uc + U(1), unr):
                values[col + r] *= inv
            for c2 in range(c + 1, nc):
                a = values[col + U(c2)]
                if a != 0.0:
                    col2 = U(base + c2 * nr)
                    for r in range(U(c2), unr):
                        values[col2 + r] -= values[col + r] * a
        # Rank-nc update of the ancestors: rows nc.. grouped by the supernode they are columns of.
        b = nc
        while b < nr:
            t = snode[rows[r0 + b]]
            tlast = first[t + 1]
            e = b
            while e < nr and rows[r0 + e] < tlast:
                e += 1
            t0 = rowptr[t]
            tnr = rowptr[t + 1] - t0
            q = 0
            for a in range(b, nr):  # relative indices: s's rows are among t's
                row = rows[r0 + a]
                while rows[t0 + q] < row:
                    q += 1
                rel[a] = U(q)
            for cc in range(b, e):
                ucc = U(cc)
                for a in range(ucc, unr):
                    w[a] = 0.0
                for k in range(nc):
                    col = U(base + k * nr)
                    lk = values[col + ucc]
                    if lk != 0.0:
                        for a in range(ucc, unr):
                            w[a] += values[col + a] * lk
                dst = U(blockptr[t] + (rows[r0 + cc] - first[t]) * tnr)
                for a in range(ucc, unr):
                    values[dst + rel[a]] -= w[a]
            b = e
    return -1


# -- solves -----------------------------------------------------------------------------------------
@kernel
def _solve_one(values, first, rowptr, rows, blockptr, order, b):  # pragma: no cover (compiled)
    """``A^{-1} b`` for one right-hand side b (n,): ``P^T L^-T L^-1 P b``, one forward sweep over
    the supernodes and one backward, the loops over a block's rows innermost (the loop nest of
    :func:`_solve_many` for k = 1 with the right-hand side loop dropped: 2.5x faster than with it)."""
    n = b.shape[0]
    ns = first.shape[0] - 1
    y = np.empty(n)
    for i in range(n):
        y[i] = b[order[i]]
    maxrows = 0
    for s in range(ns):
        maxrows = max(maxrows, rowptr[s + 1] - rowptr[s])
    w = np.empty(maxrows)
    for s in range(ns):  # L y = P b
        f = first[s]
        nc = first[s + 1] - f
        r0 = rowptr[s]
        nr = rowptr[s + 1] - r0
        unr = U(nr)
        base = blockptr[s]
        for c in range(nc):
            w[c] = y[f + c]
        for r in range(nc, nr):
            w[r] = 0.0
        for c in range(nc):
            col = U(base + c * nr)
            wc = w[c] / values[col + U(c)]
            w[c] = wc
            for r in range(U(c + 1), unr):
                w[r] -= values[col + r] * wc
        for c in range(nc):
            y[f + c] = w[c]
        for r in range(nc, nr):
            y[rows[r0 + r]] += w[r]
    for s in range(ns - 1, -1, -1):  # L^T x = y
        f = first[s]
        nc = first[s + 1] - f
        r0 = rowptr[s]
        nr = rowptr[s + 1] - r0
        unr = U(nr)
        base = blockptr[s]
        for r in range(nr):
            w[r] = y[rows[r0 + r]]
        for c in range(nc - 1, -1, -1):
            col = U(base + c * nr)
            # four partial sums: the additions of one dot product do not wait on each other
            a0, a1, a2, a3 = 0.0, 0.0, 0.0, 0.0
            r = U(c + 1)
            while r + U(3) < unr:
                a0 += values[col + r] * w[r]
                a1 += values[col + r + U(1)] * w[r + U(1)]
                a2 += values[col + r + U(2)] * w[r + U(2)]
                a3 += values[col + r + U(3)] * w[r + U(3)]
                r += U(4)
            while r < unr:
                a0 += values[col + r] * w[r]
                r += U(1)
            w[c] = (w[c] - ((a0 + a1) + (a2 + a3))) / values[col + U(c)]
        for c in range(nc):
            y[f + c] = w[c]
    x = np.empty(n)
    for i in range(n):
        x[order[i]] = y[i]
    return x


@kernel
def _solve_many(values, first, rowptr, rows, blockptr, order, B):  # pragma: no cover (compiled)
    """``A^{-1} B`` for B (n, k): ``P^T L^-T L^-1 P B``, one forward sweep over the supernodes and
    one backward, the loops over the k right-hand sides innermost (rows of B contiguous)."""
    n, k = B.shape
    uk = U(k)
    ns = first.shape[0] - 1
    Y = np.empty(n * k)
    for i in range(n):
        src = order[i]
        for t in range(k):
            Y[i * k + t] = B[src, t]
    maxrows = 0
    for s in range(ns):
        maxrows = max(maxrows, rowptr[s + 1] - rowptr[s])
    W = np.empty(maxrows * k)
    for s in range(ns):  # L y = P b
        f = first[s]
        nc = first[s + 1] - f
        r0 = rowptr[s]
        nr = rowptr[s + 1] - r0
        base = blockptr[s]
        for i in range(nc * k):
            W[i] = Y[f * k + i]
        for i in range(nc * k, nr * k):
            W[i] = 0.0
        for c in range(nc):
            col = base + c * nr
            ck = U(c * k)
            inv = 1.0 / values[col + c]
            for t in range(uk):
                W[ck + t] *= inv
            for r in range(c + 1, nr):
                lv = values[col + r]
                rk = U(r * k)
                for t in range(uk):
                    W[rk + t] -= lv * W[ck + t]
        for i in range(nc * k):
            Y[f * k + i] = W[i]
        for r in range(nc, nr):
            yk = U(rows[r0 + r] * k)
            rk = U(r * k)
            for t in range(uk):
                Y[yk + t] += W[rk + t]
    for s in range(ns - 1, -1, -1):  # L^T x = y
        f = first[s]
        nc = first[s + 1] - f
        r0 = rowptr[s]
        nr = rowptr[s + 1] - r0
        base = blockptr[s]
        for r in range(nr):
            yk = U(rows[r0 + r] * k)
            rk = U(r * k)
            for t in range(uk):
                W[rk + t] = Y[yk + t]
        for c in range(nc - 1, -1, -1):
            col = base + c * nr
            ck = U(c * k)
            for r in range(c + 1, nr):
                lv = values[col + r]
                rk = U(r * k)
                for t in range(uk):
                    W[ck + t] -= lv * W[rk + t]
            inv = 1.0 / values[col + c]
            for t in range(uk):
                W[ck + t] *= inv
        for i in range(nc * k):
            Y[f * k + i] = W[i]
    X = np.empty((n, k))
    for i in range(n):
        dst = order[i]
        for t in range(k):
            X[dst, t] = Y[i * k + t]
    return X


# -- the classes ------------------------------------------------------------------------------------
def _canonical(A: sp.spmatrix) -> sp.spmatrix:
    """A as CSR or CSC with sorted, summed indices (A is symmetric: either form's arrays are the other's)."""
    if A.shape[0] != A.shape[1]:
        raise InputError(f"a Cholesky factor needs a square matrix; got shape {A.shape}")
    C = A if sp.isspmatrix_csr(A) or sp.isspmatrix_csc(A) else sp.csr_matrix(A)
    if not C.has_canonical_format:
        C = C.copy()
        C.sum_duplicates()
    return C


class CholeskyAnalysis:
    """The symbolic half of a sparse Cholesky factorization, shared by every matrix on one pattern.

    Parameters
    ----------
    A : (n, n) scipy.sparse matrix
        Its sparsity pattern (both triangles stored) is analysed; the values are not read.

    Attributes
    ----------
    n : int
    order : (n,) int64
        Elimination order (new -> old): nested dissection, postordered.
    supernodes : int
        How many supernodes (dense column blocks) the factor has.
    column_counts : (n,) int64
        Non-zeros of each column of L (with the diagonal), from the elimination tree.
    nnz : int
        Non-zeros of L (lower triangle with the diagonal): ``column_counts.sum()``.
    stored : int
        Entries the supernodal blocks hold: ``nnz`` and the explicit zeros of the relaxed supernodes.
    """

    def __init__(self, A: sp.spmatrix):
        C = _canonical(A)
        self.n = int(C.shape[0])
        self.indptr, self.indices = C.indptr, C.indices
        indptr = np.ascontiguousarray(C.indptr, dtype=np.int64)
        indices = np.ascontiguousarray(C.indices, dtype=np.int64)
        relax_cols = np.array(defaults.CHOLESKY_RELAX_COLUMNS, dtype=np.int64)
        relax_zeros = np.array(defaults.CHOLESKY_RELAX_ZEROS, dtype=np.float64)
        (self.order, self._first, self._snode, self._rowptr, self._rows, self._blockptr, self._where,
         self.column_counts) = _symbolic(indptr, indices, nested_dissection(indptr, indices), relax_cols, relax_zeros)
        widths = np.diff(self._first)
        self.supernodes = len(widths)
        self.nnz = int(self.column_counts.sum())
        self.stored = int(np.sum(np.diff(self._rowptr) * widths - widths * (widths - 1) // 2))

    def matches(self, A: sp.spmatrix) -> bool:
        """Whether ``A`` (CSR or CSC, canonical) has the analysed pattern."""
        if A.shape != (self.n, self.n):
            return False
        if A.indices is self.indices and A.indptr is self.indptr:
            return True
        return bool(np.array_equal(A.indptr, self.indptr) and np.array_equal(A.indices, self.indices))


class CholeskyFactor:
    """``P A P^T = L L^T`` of a sparse symmetric positive definite matrix, factored once.

    Parameters
    ----------
    A : (n, n) scipy.sparse matrix
        Symmetric positive definite; both triangles must be stored (symmetry is
        assumed, not checked: the lower triangle is read).
    analysis : CholeskyAnalysis, optional
        The analysis of A's pattern, when it is shared with other matrices (made here when omitted).

    Notes
    -----
    :meth:`solve` takes one right-hand side ``(n,)`` or several ``(n, k)``
    and returns a new array of the same shape; the input is never modified.
    """

    def __init__(self, A: sp.spmatrix, analysis: CholeskyAnalysis | None = None):
        C = _canonical(A)
        if analysis is None:
            analysis = CholeskyAnalysis(C)
        elif not analysis.matches(C):
            raise InputError(f"the matrix must have the analysed sparsity pattern ({analysis.n} x {analysis.n}, "
                             f"{len(analysis.indices)} entries); got {C.shape}, {C.nnz} entries")
        self.analysis = analysis
        self.n = analysis.n
        a = analysis
        self._values = np.zeros(a._blockptr[-1])
        bad = _factor(np.ascontiguousarray(C.data, dtype=np.float64), a._where, a._first, a._snode,
                      a._rowptr, a._rows, a._blockptr, self._values)
        if bad >= 0:
            raise InputError("a Cholesky factor needs a symmetric positive definite matrix; got a pivot that "
                             f"is not positive at row {int(a.order[bad])}")

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``A^{-1} b`` for ``b`` of shape (n,) or (n, k)."""
        b = np.ascontiguousarray(b, dtype=np.float64)  # one compiled specialization per kernel
        if b.shape[0] != self.n or b.ndim not in (1, 2):
            raise InputError(f"right-hand side must have shape ({self.n},) or ({self.n}, k); got {b.shape}")
        a = self.analysis
        if b.ndim == 1:
            return _solve_one(self._values, a._first, a._rowptr, a._rows, a._blockptr, a.order, b)
        return _solve_many(self._values, a._first, a._rowptr, a._rows, a._blockptr, a.order, b)


def cholesky(A: sp.spmatrix, analysis: CholeskyAnalysis | None = None) -> CholeskyFactor:
    """The :class:`CholeskyFactor` of ``A``, on ``analysis`` when given (else on its own analysis)."""
    return CholeskyFactor(A, analysis)
