"""The sparse Cholesky factor: solves A x = b, and the heat method on it gives SuperLU's distances."""

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import bone_path
from scipy.sparse.linalg import splu

import wrapsim
from wrapsim.geometry.factor import cholesky
from wrapsim.geometry.heat import HeatSolver


def superlu(A):
    return splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options=dict(SymmetricMode=True))


def test_solves_one_and_many_right_hand_sides():
    rng = np.random.default_rng(0)
    R = sp.random(60, 60, density=0.05, random_state=1)
    A = (R @ R.T + sp.identity(60)).tocsr()  # SPD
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
