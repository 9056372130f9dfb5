"""Nested dissection: a permutation of every graph, separators last, less fill than minimum degree."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import splu

import wrapsim
from wrapsim.geometry.factor import CholeskyAnalysis
from wrapsim.geometry.ordering import nested_dissection


def path_graph(n):
    A = sp.diags([np.ones(n - 1), 2 * np.ones(n), np.ones(n - 1)], [-1, 0, 1]).tocsr()
    return A.indptr, A.indices


def is_permutation(order, n):
    return order.shape == (n,) and np.array_equal(np.sort(order), np.arange(n))


@pytest.mark.parametrize("n", [1, 2, 5, 100])
def test_path_graph_is_cut_in_the_middle(n):
    order = nested_dissection(*path_graph(n), leaf=1)
    assert is_permutation(order, n)
    if n == 100:
        # A path's first separator is one vertex near its middle, eliminated last; the rest of the
        # path is split into two halves ordered before it.
        last = int(order[-1])
        assert 40 <= last <= 60
        left = set(range(last))
        first_half = set(order[:last].tolist())
        assert first_half == left or set(order[:99 - last].tolist()) == set(range(last + 1, 100))


def test_disconnected_graph_and_empty_graph():
    # Two separate paths and an isolated vertex: every vertex exactly once.
    A = sp.block_diag([sp.csr_matrix(np.ones((1, 1))), sp.diags([np.ones(29), np.ones(30), np.ones(29)], [-1, 0, 1]),
                       sp.diags([np.ones(9), np.ones(10), np.ones(9)], [-1, 0, 1])]).tocsr()
    assert is_permutation(nested_dissection(A.indptr, A.indices, leaf=2), 41)
    empty = sp.csr_matrix((0, 0))
    assert nested_dissection(empty.indptr, empty.indices).shape == (0,)


def test_bad_leaf_size_is_refused():
    with pytest.raises(wrapsim.InputError, match=r"leaf must be a positive integer; got 0"):
        nested_dissection(*path_graph(4), leaf=0)


@pytest.mark.parametrize("name", ["sphere-2562", "sphere-10242"])
def test_fill_below_superlu_minimum_degree(name):
    """An independent ordering as the yardstick: SuperLU's multiple minimum degree on A^T + A (its L
    holds the unit diagonal, as our count holds the diagonal).  Measured: 75,116 against 88,087 on
    sphere-2562, 387,634 against 467,137 on sphere-10242."""
    s = wrapsim.load_surface(name)
    A = (sp.diags(s.heat.M) + s.heat.t * s.heat.L).tocsc()
    ours = CholeskyAnalysis(A)
    assert is_permutation(ours.order, A.shape[0])
    lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    assert ours.nnz < lu.L.nnz
