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


def test_bad_leaf_size_and_balance_are_refused():
    with pytest.raises(wrapsim.InputError, match=r"leaf must be a positive integer; got 0"):
        nested_dissection(*path_graph(4), leaf=0)
    with pytest.raises(wrapsim.InputError, match=r"balance must be between 0 and 0.5; got 0.6"):
        nested_dissection(*path_graph(4), balance=0.6)
    with pytest.raises(wrapsim.InputError, match=r"balance must be finite; got nan"):
        nested_dissection(*path_graph(4), balance=float("nan"))


def test_a_cut_takes_the_narrowest_balanced_level():
    """A 12 x 12 and a 12 x 16 grid joined corner to corner by a path of 3 vertices: a median cut
    crosses the larger grid (a diagonal of several vertices), the narrowest level with 30 % on
    either side is one vertex of the path or a corner it joins: removing the last vertex eliminated
    splits the graph there."""
    from scipy.sparse.csgraph import connected_components

    def grid(rows, cols):
        idx = np.arange(rows * cols).reshape(rows, cols)
        edges = [(idx[i, j], idx[i, j + 1]) for i in range(rows) for j in range(cols - 1)]
        edges += [(idx[i, j], idx[i + 1, j]) for i in range(rows - 1) for j in range(cols)]
        return edges, idx

    left, a = grid(12, 12)
    right, b = grid(12, 16)
    b = b + a.size
    path = np.arange(3) + a.size + b.size
    edges = left + [(u + a.size, v + a.size) for u, v in right]
    edges += [(a[11, 11], path[0]), (path[0], path[1]), (path[1], path[2]), (path[2], b[0, 0])]
    n = a.size + b.size + 3
    i, j = np.array(edges).T
    A = sp.coo_matrix((np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])), shape=(n, n)).tocsr()

    def pieces_without(vertices):
        keep = np.setdiff1d(np.arange(n), vertices)
        count, labels = connected_components(A[keep][:, keep], directed=False)
        return np.bincount(labels)

    narrow = nested_dissection(A.indptr, A.indices, leaf=4, balance=0.3)
    median = nested_dissection(A.indptr, A.indices, leaf=4, balance=0.5)
    assert is_permutation(narrow, n) and is_permutation(median, n)
    sizes = pieces_without(narrow[-1:])
    assert len(sizes) == 2 and sizes.min() >= 0.3 * n
    assert len(pieces_without(median[-1:])) == 1


@pytest.mark.parametrize("name", ["sphere-2562", "sphere-10242"])
def test_fill_below_superlu_minimum_degree(name):
    """An independent ordering as the yardstick: SuperLU's multiple minimum degree on A^T + A (its L
    holds the unit diagonal, as our count holds the diagonal).  Measured: 74,181 against 88,087 on
    sphere-2562, 373,413 against 467,137 on sphere-10242."""
    s = wrapsim.load_surface(name)
    A = (sp.diags(s.heat.M) + s.heat.t * s.heat.L).tocsc()
    ours = CholeskyAnalysis(A)
    assert is_permutation(ours.order, A.shape[0])
    lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    assert ours.nnz < lu.L.nnz
