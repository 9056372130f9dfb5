"""The sparse Cholesky factor: solves A x = b (hand-computed, dense numpy, SuperLU), its symbolic
analysis matches a dense factor's pattern, one analysis serves every matrix on its pattern, and the
heat method on it gives SuperLU's distances."""

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import bone_path
from scipy.sparse.linalg import splu

import wrapsim
from wrapsim import defaults
from wrapsim.geometry.factor import CholeskyAnalysis, CholeskyFactor, cholesky
from wrapsim.geometry.heat import HeatSolver


def superlu(A):
    return splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options=dict(SymmetricMode=True))


def test_solves_one_and_many_right_hand_sides():
    rng = np.random.default_rng(0)
    A = random_spd(60, 0.05, 1)
    f = cholesky(A)
    b = rng.standard_normal(60)
    B = rng.standard_normal((60, 7))
    b0 = b.copy()
    np.testing.assert_allclose(A @ f.solve(b), b, atol=1e-12)
    np.testing.assert_allclose(A @ f.solve(B), B, atol=1e-12)
    np.testing.assert_array_equal(b, b0)  # input untouched
    assert f.solve(np.zeros((60, 0))).shape == (60, 0)
    with pytest.raises(wrapsim.InputError, match=r"right-hand side must have shape \(60,\) or \(60, k\); got \(59,\)"):
        f.solve(np.zeros(59))
    with pytest.raises(wrapsim.InputError, match=r"square matrix; got shape \(3, 4\)"):
        cholesky(sp.csr_matrix((3, 4)))


def random_spd(n, density, seed):
    R = sp.random(n, n, density=density, random_state=seed)
    return (R @ R.T + sp.identity(n)).tocsr()


def test_hand_computed_two_by_two():
    # [[4, 2], [2, 3]] x = [2, 1]: det 8, x = [[3, -2], [-2, 4]] / 8 @ [2, 1] = [0.5, 0].
    f = cholesky(sp.csr_matrix(np.array([[4.0, 2.0], [2.0, 3.0]])))
    np.testing.assert_allclose(f.solve(np.array([2.0, 1.0])), [0.5, 0.0], atol=1e-15)
    assert f.analysis.nnz == 3  # L = [[2, 0], [1, sqrt 2]]


@pytest.mark.parametrize("relaxed", [True, False])
def test_symbolic_pattern_equals_a_dense_factor(relaxed, monkeypatch):
    """Column counts from the elimination tree against numpy's dense Cholesky of P A P^T (random
    values: no entry of L cancels to zero), with and without relaxed supernodes; the solve agrees
    with numpy's dense solve."""
    if not relaxed:
        monkeypatch.setattr(defaults, "CHOLESKY_RELAX_COLUMNS", (1, 1, 1))
        monkeypatch.setattr(defaults, "CHOLESKY_RELAX_ZEROS", (0.0, 0.0, 0.0))
    A = random_spd(200, 0.01, 3)
    analysis = CholeskyAnalysis(A)
    P = analysis.order
    dense = np.linalg.cholesky(A.toarray()[np.ix_(P, P)])
    np.testing.assert_array_equal(analysis.column_counts, np.count_nonzero(np.abs(dense) > 1e-300, axis=0))
    assert analysis.stored >= analysis.nnz
    if not relaxed:
        assert analysis.stored == analysis.nnz
    b = np.random.default_rng(4).standard_normal(200)
    np.testing.assert_allclose(cholesky(A, analysis).solve(b), np.linalg.solve(A.toarray(), b), rtol=1e-10, atol=1e-12)


def test_one_analysis_serves_every_matrix_on_its_pattern():
    A = random_spd(80, 0.04, 5)
    analysis = CholeskyAnalysis(A)
    B = sp.csr_matrix((A.data * 2.0 + 0.0, A.indices, A.indptr), shape=A.shape)  # 2A: same pattern
    b = np.random.default_rng(6).standard_normal(80)
    xa, xb = CholeskyFactor(A, analysis).solve(b), CholeskyFactor(B, analysis).solve(b)
    np.testing.assert_allclose(A @ xa, b, atol=1e-12)
    np.testing.assert_allclose(xb, xa / 2.0, rtol=1e-13)
    with pytest.raises(wrapsim.InputError, match=r"must have the analysed sparsity pattern \(80 x 80, "):
        CholeskyFactor(sp.identity(80, format="csr"), analysis)


def test_many_right_hand_sides_equal_one_at_a_time():
    A = random_spd(150, 0.02, 7)
    f = cholesky(A)
    B = np.random.default_rng(8).standard_normal((150, 5))
    one = np.column_stack([f.solve(B[:, j]) for j in range(5)])
    np.testing.assert_allclose(f.solve(B), one, rtol=1e-12, atol=1e-14)  # other loop order, same sums
    np.testing.assert_allclose(f.solve(np.asfortranarray(B)), one, rtol=1e-12, atol=1e-14)


def test_not_positive_definite_is_refused():
    A = sp.csr_matrix(np.array([[1.0, 2.0], [2.0, 1.0]]))  # eigenvalues 3 and -1
    with pytest.raises(wrapsim.InputError, match=r"symmetric positive definite matrix; got a pivot that is not "
                                                 r"positive at row \d"):
        cholesky(A)


def test_block_diagonal_matrix_of_several_pieces():
    A = sp.block_diag([random_spd(30, 0.1, 9), random_spd(50, 0.05, 10), sp.identity(3)]).tocsr()
    b = np.random.default_rng(11).standard_normal(83)
    np.testing.assert_allclose(A @ cholesky(A).solve(b), b, atol=1e-12)


@pytest.mark.parametrize("name", ["ellipsoid", "femur_r"])
def test_heat_method_on_cholesky_equals_superlu(name):
    """Same algorithm, other factorization: distances agree to round-off (issue 10: ~1e-12)."""
    s = wrapsim.load_surface(bone_path(name) if name == "femur_r" else name)
    ours = HeatSolver(s.vertices, s.faces)
    theirs = HeatSolver(s.vertices, s.faces, factor=superlu)
    for i in (0, s.n_vertices // 3, s.n_vertices - 1):
        a, b = ours.distance(ours.vertex_source(i)), theirs.distance(theirs.vertex_source(i))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * b.max())
    rows = [0, 5, s.n_vertices // 2]
    np.testing.assert_allclose(ours.vertex_distances(rows), theirs.vertex_distances(rows), rtol=0,
                               atol=1e-12 * b.max())
