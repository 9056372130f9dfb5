"""Cotan Laplacian, mass, gradient and divergence: a hand-computed tetrahedron and identities."""

import numpy as np
import pytest
from conftest import bone_path

import wrapsim
from wrapsim.geometry import operators as ops

# The corner tetrahedron: three right isosceles faces and one equilateral face of side sqrt(2).
V_TET = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
F_TET = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_hand_computed_laplacian_on_the_corner_tetrahedron():
    # Edges at vertex 0: opposite angles are 45 deg in both right faces, cot = 1, so L_0j = -(1+1)/2.
    # Edges of the equilateral face: 90 deg (cot 0) in the right face, 60 deg (cot 1/sqrt 3) in the other.
    a = -1.0
    b = -0.5 / np.sqrt(3)
    expected = np.array([
        [3.0, a, a, a],
        [a, -a - 2 * b, b, b],
        [a, b, -a - 2 * b, b],
        [a, b, b, -a - 2 * b],
    ])
    np.testing.assert_allclose(ops.cotangent_laplacian(V_TET, F_TET).toarray(), expected, rtol=1e-14, atol=1e-15)


def test_hand_computed_mass_on_the_corner_tetrahedron():
    right, equilateral = 0.5, np.sqrt(3) / 2
    expected = np.array([3 * right, 2 * right + equilateral, 2 * right + equilateral, 2 * right + equilateral]) / 3
    np.testing.assert_allclose(ops.lumped_mass(V_TET, F_TET), expected, rtol=1e-14)
    np.testing.assert_allclose(ops.face_areas(V_TET, F_TET), [right, right, right, equilateral], rtol=1e-14)


@pytest.fixture(scope="module", params=["femur_r", "ellipsoid"])
def mesh(request):
    source = bone_path(request.param) if request.param == "femur_r" else request.param
    s = wrapsim.load_surface(source)
    return s.vertices, s.faces


def test_laplacian_invariants(mesh):
    V, F = mesh
    L = ops.cotangent_laplacian(V, F)
    assert abs(L - L.T).max() < 1e-12 * abs(L).max()  # symmetric
    np.testing.assert_allclose(np.asarray(L.sum(axis=1)).ravel(), 0.0, atol=1e-12 * abs(L).max())
    # Positive semi-definite: the quadratic form of random vectors is non-negative.
    x = np.random.default_rng(0).normal(size=(len(V), 20))
    assert np.all(np.einsum("ij,ij->j", x, L @ x) > 0)
    # The constant is in the kernel.
    np.testing.assert_allclose(L @ np.ones(len(V)), 0.0, atol=1e-12 * abs(L).max())


def test_mass_sums_to_area(mesh):
    V, F = mesh
    M = ops.lumped_mass(V, F)
    assert np.all(M > 0)
    np.testing.assert_allclose(M.sum(), ops.face_areas(V, F).sum(), rtol=1e-14)


def test_gradient_of_a_linear_function_is_exact(mesh):
    V, F = mesh
    a = np.array([0.3, -1.2, 2.0])
    g = (ops.gradient_operator(V, F) @ (V @ a)).reshape(-1, 3)
    N = ops.face_normals(V, F)
    tangential = a - (N @ a)[:, None] * N  # grad of a.x on a face is a's in-plane part
    np.testing.assert_allclose(g, tangential, atol=1e-9 * np.linalg.norm(a))


def test_laplacian_is_divergence_of_gradient(mesh):
    V, F = mesh
    L = ops.cotangent_laplacian(V, F)
    DG = ops.divergence_operator(V, F) @ ops.gradient_operator(V, F)
    assert abs(L - DG).max() < 1e-10 * abs(L).max()


def test_vertex_gradient_is_tangent_and_exact_for_linear_functions(mesh):
    V, F = mesh
    Nv = ops.vertex_normals(V, F)
    Gv = ops.vertex_gradient_operator(V, F, Nv)
    a = np.array([1.0, 2.0, -0.5])
    g = (Gv @ (V @ a)).reshape(-1, 3)
    np.testing.assert_allclose(np.einsum("ij,ij->i", g, Nv), 0.0, atol=1e-12)
    # Each face gradient is a's in-plane part, so on a smooth surface the vertex gradient
    # approaches a's projection on the vertex tangent plane, to O(h) (coarse bones are not smooth).
    if len(V) == 2562:
        tangential = a - (Nv @ a)[:, None] * Nv
        err = np.linalg.norm(g - tangential, axis=1) / np.linalg.norm(a)
        assert np.max(err) < 0.05


def test_vertex_normals_of_the_tetrahedron_corner():
    N = ops.vertex_normals(V_TET, F_TET)
    # At the corner (0,0,0) three right angles weight the three outward axis normals equally.
    np.testing.assert_allclose(N[0], -np.ones(3) / np.sqrt(3), rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(N, axis=1), 1.0, rtol=1e-14)


@pytest.mark.parametrize("name", ["sphere-162", "femur_r"])
def test_fused_heat_operators_equal_the_single_ones(name):
    s = wrapsim.load_surface(bone_path(name) if name == "femur_r" else name)
    V, F = s.vertices, s.faces
    fused = ops.heat_operators(V, F)
    # Same formulas, summed in another order: equal to round-off of the largest entry.
    for key, single in (("L", ops.cotangent_laplacian(V, F)), ("G", ops.gradient_operator(V, F)),
                        ("D", ops.divergence_operator(V, F))):
        diff = abs(fused[key] - single).max()
        assert diff <= 1e-12 * abs(single).max(), key
    np.testing.assert_allclose(fused["M"], ops.lumped_mass(V, F), rtol=1e-13)
    np.testing.assert_allclose(fused["areas"], ops.face_areas(V, F), rtol=1e-13)
    np.testing.assert_allclose(fused["basis"], ops.gradient_basis(V, F), rtol=1e-12, atol=1e-12 * abs(fused["basis"]).max())
