"""Shapes: validation, implicit functions against finite differences, curvatures, meshes, pickling."""

import pickle

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wrapsim.analytic import Cylinder, Ellipsoid, Sphere, Torus, twin
from wrapsim.errors import InputError

ROT = Rotation.from_euler("XYZ", (0.3, -0.4, 0.5)).as_matrix()
SHAPES = [
    Sphere(0.7, (0.1, -0.2, 0.3), ROT),
    Cylinder(0.4, (0.2, 0.1, 0.0), ROT),
    Ellipsoid((1.0, 0.75, 0.5), (0.1, 0.0, -0.2), ROT),
    Torus(1.0, 0.3, (0.0, 0.5, 0.0), ROT),
]
IDS = ["sphere", "cylinder", "ellipsoid", "torus"]


@pytest.mark.parametrize("make", [
    lambda v: Sphere(v), lambda v: Cylinder(v), lambda v: Ellipsoid((1.0, v, 1.0)),
    lambda v: Torus(v, 0.1), lambda v: Torus(2.0, v)])
@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf, "abc", None])
def test_bad_radius(make, bad):
    with pytest.raises(InputError, match="must be"):
        make(bad)


def test_bad_radii_shape_and_torus_minor():
    with pytest.raises(InputError, match=r"radii must have shape \(3,\); got \(2,\)"):
        Ellipsoid((1.0, 2.0))
    with pytest.raises(InputError, match="minor must be smaller than major"):
        Torus(1.0, 1.0)


@pytest.mark.parametrize("bad, message", [
    (np.diag([1.0, 1.0, 2.0]), "orthonormal"),
    (np.diag([1.0, 1.0, -1.0]), "reflection"),
    (np.full((3, 3), np.nan), "finite"),
    (np.eye(2), r"shape \(3, 3\)"),
    ("x", "rotation matrix"),
])
@pytest.mark.parametrize("cls", [lambda R: Sphere(1.0, rotation=R), lambda R: Ellipsoid((1, 2, 3), rotation=R),
                                 lambda R: Cylinder(1.0, rotation=R), lambda R: Torus(2.0, 1.0, rotation=R)])
def test_bad_rotation(cls, bad, message):
    with pytest.raises(InputError, match=message):
        cls(bad)


@pytest.mark.parametrize("bad", [(0.0, np.nan, 0.0), (0.0, 1.0), "abc"])
def test_bad_centre(bad):
    with pytest.raises(InputError, match="centre"):
        Sphere(1.0, bad)


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_gradient_and_hessian_match_finite_differences(shape):
    rng = np.random.default_rng(0)
    x = shape.project(shape.centre + rng.normal(size=(5, 3))) + 0.05 * rng.normal(size=(5, 3))
    h = 1e-6
    g = shape.gradient(x)
    H = shape.hessian(x)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        # central differences: truncation ~ h^2 * (third derivative ~ 1/r^2) ~ 1e-11,
        # round-off ~ 1e-16 / h ~ 1e-10
        np.testing.assert_allclose((shape.value(x + e) - shape.value(x - e)) / (2 * h), g[:, k], atol=1e-8)
        np.testing.assert_allclose((shape.gradient(x + e) - shape.gradient(x - e)) / (2 * h), H[:, :, k], atol=1e-6)


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_project_lands_on_surface(shape):
    rng = np.random.default_rng(1)
    p = shape.project(shape.centre + 2 * rng.normal(size=(20, 3)))
    scale = 1.0 if isinstance(shape, Ellipsoid) else shape.length_scale
    assert np.max(np.abs(shape.value(p))) < 1e-13 * scale


def test_curvatures_hand_computed():
    # sphere: K = 1/r^2, H = 1/r; cylinder: K = 0, H = 1/(2r); ellipsoid tip (a,0,0): K = a^2/(b^2 c^2);
    # torus outer equator: K = 1/(r (R + r)), H = (1/r + 1/(R + r)) / 2.  Exact up to round-off.
    K, H = Sphere(2.0).curvatures((0.0, 0.0, 2.0))
    np.testing.assert_allclose((K, H), (0.25, 0.5), rtol=1e-14)
    K, H = Cylinder(0.5).curvatures((0.5, 0.0, 3.0))
    np.testing.assert_allclose((K, H), (0.0, 1.0), atol=1e-14)
    K, _ = Ellipsoid((2.0, 1.0, 0.5)).curvatures((2.0, 0.0, 0.0))
    np.testing.assert_allclose(K, 4.0 / 0.25, rtol=1e-14)
    K, H = Torus(1.0, 0.25).curvatures((1.25, 0.0, 0.0))
    np.testing.assert_allclose((K, H), (1 / (0.25 * 1.25), (4 + 0.8) / 2), rtol=1e-14)


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_world_frame_normal_is_rotated(shape):
    p = shape.project(shape.centre + np.array([0.3, 0.9, 0.2]))
    n = shape.normal(p)
    np.testing.assert_allclose(np.linalg.norm(n), 1.0, rtol=1e-15)
    assert shape.value(p + 1e-4 * n) > 0 > shape.value(p - 1e-4 * n)


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_to_mesh_is_closed_outward_and_on_the_surface(shape):
    surface = shape.to_mesh(2)  # the Surface constructor rejects open or inconsistently wound meshes
    assert twin(surface) == shape  # the surface keeps a plain description of its twin
    V, F = surface.vertices, surface.faces
    volume = np.einsum("ij,ij->i", V[F[:, 0]] - shape.centre, np.cross(V[F[:, 1]] - shape.centre,
                                                                       V[F[:, 2]] - shape.centre)).sum() / 6
    assert volume > 0  # outward winding
    on = np.abs(shape.value(V)) < 1e-12
    if isinstance(shape, Cylinder):
        assert on.sum() == len(V) - 2  # all but the two cap centres
    else:
        assert on.all()


def test_mesh_volumes_approach_the_shape():
    # inscribed polyhedra: volume deficit ~ h^2 / r^2, below 2 % at these resolutions
    s = Sphere(1.0).to_mesh(4)
    V, F = s.vertices, s.faces
    vol = np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6
    np.testing.assert_allclose(vol, 4 / 3 * np.pi, rtol=2e-2)
    t = Torus(1.0, 0.3).to_mesh(2)
    V, F = t.vertices, t.faces
    vol = np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6
    np.testing.assert_allclose(vol, 2 * np.pi**2 * 1.0 * 0.09, rtol=2e-2)


def test_cylinder_mesh_length_and_bad_arguments():
    surface = Cylinder(0.5).to_mesh(1, length=3.0)
    np.testing.assert_allclose(np.ptp(surface.vertices[:, 2]), 3.0)
    with pytest.raises(InputError, match="length"):
        Cylinder(0.5).to_mesh(1, length=-1.0)
    with pytest.raises(InputError, match="unknown to_mesh argument"):
        Sphere(1.0).to_mesh(1, length=2.0)
    with pytest.raises(InputError, match="subdivisions"):
        Sphere(1.0).to_mesh(-1)


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_pickle_round_trip(shape):
    again = pickle.loads(pickle.dumps(shape))
    assert again == shape and hash(again) == hash(shape)
    x = shape.centre + np.array([2.0, 0.1, 0.3])
    assert again.value(x) == shape.value(x)


@pytest.mark.parametrize("bad", [(0.0, np.nan, 0.0), np.zeros((2, 3, 1))])
def test_bad_points(bad):
    with pytest.raises(InputError, match="points"):
        Sphere(1.0).value(bad)
