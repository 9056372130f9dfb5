"""The surface walk (wrapsim.wrap.walker): hand-computed walks over a cube, identities of the
barycentric maps, and the kernel's single compiled signature."""

import numpy as np
import pytest

import wrapsim
from wrapsim import defaults
from wrapsim.wrap.walker import SurfaceWalker, walk_kernel


@pytest.fixture(scope="module")
def cube():
    """The unit cube [0, 1]^3, two outward triangles per side."""
    V = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    F = []
    for a, b, c, d in quads:
        F += [(a, b, c), (a, c, d)]
    F = np.array(F)
    # Orient each triangle outward (its normal along its centroid minus the cube's centre).
    for k, (a, b, c) in enumerate(F):
        n = np.cross(V[b] - V[a], V[c] - V[a])
        if n @ (V[[a, b, c]].mean(axis=0) - 0.5) < 0:
            F[k] = (a, c, b)
    surface = wrapsim.load_surface((V, F))
    return surface, SurfaceWalker(surface)


def _point(surface, x):
    p = surface.closest_point(x)
    return p.face, p.bary


def _xyz(surface, face, bary):
    return bary @ surface.vertices[surface.faces[face]]


def test_walk_over_an_edge_unfolds_onto_the_next_side(cube):
    surface, walker = cube
    face, bary = _point(surface, [0.5, 0.5, 1.0])  # top side
    # 0.5 to the edge x = 1, then 0.3 down the side x = 1 (the path unfolded is straight).
    f, b, travelled = walker.walk(face, bary, np.array([0.8, 0.0, 0.0]))
    np.testing.assert_allclose(_xyz(surface, f, b), [1.0, 0.5, 0.7], atol=1e-12)
    assert travelled == pytest.approx(0.8, abs=1e-12)
    assert np.all(b >= 0) and b.sum() == pytest.approx(1.0, abs=1e-15)
    # Over two edges: 0.5 to the edge y = 1, 1.0 down the side y = 1, 0.2 on the bottom.
    f, b, travelled = walker.walk(face, bary, np.array([0.0, 1.7, 0.0]))
    np.testing.assert_allclose(_xyz(surface, f, b), [0.5, 0.8, 0.0], atol=1e-12)
    assert travelled == pytest.approx(1.7, abs=1e-12)


def test_walk_ignores_the_normal_component_and_walks_back(cube):
    surface, walker = cube
    face, bary = _point(surface, [0.3, 0.6, 1.0])
    f, b, travelled = walker.walk(face, bary, np.array([0.1, -0.2, 5.0]))  # z is along the top's normal
    np.testing.assert_allclose(_xyz(surface, f, b), [0.4, 0.4, 1.0], atol=1e-12)
    assert travelled == pytest.approx(np.hypot(0.1, 0.2), abs=1e-12)
    # Over the edge x = 1 and back: the unfolded reverse walk returns to the start.
    f, b, _ = walker.walk(face, bary, np.array([0.9, 0.0, 0.0]))  # ends at (1, 0.6, 0.8)
    np.testing.assert_allclose(_xyz(surface, f, b), [1.0, 0.6, 0.8], atol=1e-12)
    f, b, _ = walker.walk(f, b, np.array([0.0, 0.0, 0.9]))
    np.testing.assert_allclose(_xyz(surface, f, b), [0.3, 0.6, 1.0], atol=1e-12)


def test_walk_stops_after_the_crossing_limit(cube, monkeypatch):
    surface, walker = cube
    face, bary = _point(surface, [0.5, 0.5, 1.0])
    monkeypatch.setattr(defaults, "WALK_MAX_CROSSINGS", 2)  # read at call time
    f, b, travelled = walker.walk(face, bary, np.array([10.0, 0.0, 0.0]))
    # Two steps: to the diagonal of the top side's triangles or its edge, then on; far short of 10.
    assert 0.0 < travelled < 1.5
    np.testing.assert_allclose(_xyz(surface, f, b)[[1]], [0.5], atol=1e-12)


def test_walk_inside_a_face_is_the_straight_move(rng=np.random.default_rng(3)):
    s = wrapsim.load_surface("sphere-642")
    walker = SurfaceWalker(s)
    for _ in range(50):
        face = int(rng.integers(s.n_faces))
        bary = rng.dirichlet([5, 5, 5])
        x = _xyz(s, face, bary)
        Z = walker.in_plane(face, rng.normal(size=3)) * 1e-3 * s.mean_edge_length
        f, b, travelled = walker.walk(face, bary, Z)
        assert f == face
        np.testing.assert_allclose(_xyz(s, f, b), x + Z, atol=1e-15)
        assert travelled == pytest.approx(np.linalg.norm(Z), rel=1e-12)


def test_long_walks_travel_their_length_on_the_surface(rng=np.random.default_rng(4)):
    s = wrapsim.load_surface("ellipsoid")
    walker = SurfaceWalker(s)
    for _ in range(100):
        face = int(rng.integers(s.n_faces))
        Z = walker.in_plane(face, rng.normal(size=3)) * rng.uniform(0.1, 1.0)
        f, b, travelled = walker.walk(face, rng.dirichlet([1, 1, 1]), Z)
        assert travelled == pytest.approx(np.linalg.norm(Z), rel=1e-12)
        assert np.all(b >= 0) and b.sum() == pytest.approx(1.0, abs=1e-15)
        assert abs(s.signed_distance(_xyz(s, f, b))) < 1e-12  # on the surface


def test_bary_rate_and_in_plane_identities(rng=np.random.default_rng(5)):
    s = wrapsim.load_surface("ellipsoid")
    walker = SurfaceWalker(s)
    for face in rng.integers(s.n_faces, size=20):
        tri = s.vertices[s.faces[face]]
        Z = walker.in_plane(int(face), rng.normal(size=(4, 3)))
        np.testing.assert_allclose(Z @ s.face_normals[face], 0.0, atol=1e-15)
        np.testing.assert_allclose(walker.in_plane(int(face), Z), Z, atol=1e-15)  # a projection
        rate = walker.bary_rate(int(face), Z)
        np.testing.assert_allclose(rate.sum(axis=1), 0.0, atol=1e-12)
        np.testing.assert_allclose(rate @ tri, Z, atol=1e-12)  # the rates reproduce the move (eq. 5)
    assert walker.in_plane(0, np.ones(3)).shape == (3,)


def test_walk_kernel_has_one_signature_whatever_the_inputs():
    s = wrapsim.load_surface("sphere-162")
    walker = SurfaceWalker(s)
    frozen = np.array([0.2, 0.3, 0.5])
    frozen.setflags(write=False)
    walker.walk(3, frozen, [0.01, 0.0, 0.0])
    walker.walk(np.int32(3), [0.2, 0.3, 0.5], np.array([0, 1, 0]))  # ints and lists
    walker.walk(3, np.array([0.2, 0.3, 0.5], np.float32), np.zeros(3))
    assert len(walk_kernel.signatures) == 1
