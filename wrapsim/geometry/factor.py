"""Prefactored sparse Cholesky solves for the heat method's symmetric positive definite systems.

Both systems of the heat method, ``M + t L`` and ``L + eps M``, are symmetric
positive definite, so a Cholesky factor (CHOLMOD through ``cholespy``) holds
half the non-zeros of an LU factor and solves 1.5-1.9x faster than SuperLU
with identical results to round-off (docs/results.md, bench_factor).
"""

from __future__ import annotations

import cholespy
import numpy as np
import scipy.sparse as sp

from ..errors import InputError


class CholeskyFactor:
    """``A = L L^T`` of a sparse symmetric positive definite matrix, factored once.

    Parameters
    ----------
    A : (n, n) scipy.sparse matrix
        Symmetric positive definite; both triangles must be stored (symmetry is
        assumed, not checked: a CSR matrix is passed on as its own transpose).

    Notes
    -----
    :meth:`solve` takes one right-hand side ``(n,)`` or several ``(n, k)``
    and returns a new array of the same shape; the input is never modified.
    """

    def __init__(self, A: sp.spmatrix):
        if A.shape[0] != A.shape[1]:
            raise InputError(f"a Cholesky factor needs a square matrix; got shape {A.shape}")
        # A is symmetric: the arrays of its CSR form are those of its CSC form (no conversion).
        C = A if sp.isspmatrix_csr(A) or sp.isspmatrix_csc(A) else sp.csc_matrix(A)
        if C.dtype != np.float64:
            C = C.astype(np.float64)
        if not C.has_canonical_format:
            C = C.copy()
            C.sum_duplicates()
        self.n = int(C.shape[0])
        # The arrays handed to cholespy live as long as the solver: with temporaries, glibc's
        # MALLOC_CHECK_=3 aborted the test suite after a factorization of a voxel mesh (3 runs in 3;
        # 0 in 3 with them kept), so cholespy evidently uses them after construction.
        self._arrays = (C.indptr.astype(np.int32), C.indices.astype(np.int32), np.array(C.data, dtype=np.float64))
        self._solver = cholespy.CholeskySolverD(self.n, *self._arrays, cholespy.MatrixType.CSC)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``A^{-1} b`` for ``b`` of shape (n,) or (n, k)."""
        b = np.ascontiguousarray(b, dtype=np.float64)
        if b.shape[0] != self.n or b.ndim not in (1, 2):
            raise InputError(f"right-hand side must have shape ({self.n},) or ({self.n}, k); got {b.shape}")
        x = np.empty_like(b)
        if b.ndim == 2 and b.shape[1] == 0:
            return x
        self._solver.solve(b, x)
        return x


def cholesky(A: sp.spmatrix) -> CholeskyFactor:
    """The :class:`CholeskyFactor` of ``A`` (the default factorization of :class:`~wrapsim.geometry.heat.HeatSolver`)."""
    return CholeskyFactor(A)
