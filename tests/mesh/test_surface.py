"""Surface: loading from files, names and arrays; geometry; point location; pickling."""

import pickle

import numpy as np
import pytest
from conftest import bone_path

import wrapsim
from wrapsim.mesh.builtin import ELLIPSOID_RADII, builtin_names, icosphere
from wrapsim.mesh.locate import closest_on_triangles


@pytest.mark.parametrize("name, n", [("sphere-162", 162), ("sphere-642", 642), ("sphere-2562", 2562),
                                     ("sphere-10242", 10242), ("ellipsoid", 2562)])
def test_builtin_counts(name, n):
    s = wrapsim.load_surface(name)
    assert s.n_vertices == n and s.n_faces == 2 * n - 4 and s.name == name


def test_builtin_shapes():
    s = wrapsim.load_surface("sphere-642")
    np.testing.assert_allclose(np.linalg.norm(s.vertices, axis=1), 1.0, rtol=1e-15)
    e = wrapsim.load_surface("ellipsoid")
    a, b, c = ELLIPSOID_RADII
    x, y, z = e.vertices.T
    np.testing.assert_allclose((x / a) ** 2 + (y / b) ** 2 + (z / c) ** 2, 1.0, rtol=1e-14)
    from wrapsim.mesh.builtin import builtin_arrays, builtin_shape

    with pytest.raises(wrapsim.InputError, match="unknown built-in surface"):
        builtin_arrays("sphere-7")
    with pytest.raises(wrapsim.InputError, match="unknown built-in surface 'cube'"):
        builtin_shape("cube")
    assert builtin_shape("ellipsoid", 2.0) == {"kind": "ellipsoid", "radii": tuple(2.0 * r for r in ELLIPSOID_RADII)}
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(wrapsim.InputError, match="subdivisions must be a non-negative integer"):
            icosphere(bad)


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply", ".off", ".glb"])
def test_trimesh_formats_round_trip(tmp_path, suffix):
    import trimesh

    V, F = icosphere(2)
    path = tmp_path / f"ball{suffix}"
    trimesh.Trimesh(V, F, process=False).export(path)
    s = wrapsim.load_surface(path)  # STL stores unshared corners: welded on load, no repair needed
    assert s.n_faces == len(F) and s.n_vertices == len(V)
    if suffix == ".stl":  # 3 corners per face, each vertex shared by 5 or 6 faces
        assert s.repair_report.welded_vertices == 3 * len(F) - len(V)
        assert f"welded {3 * len(F) - len(V)} coincident vertices on load" in str(s.repair_report)
    else:
        assert s.repair_report is None
    np.testing.assert_allclose(s.area, wrapsim.Surface(V, F).area, rtol=1e-6)


def test_load_errors(tmp_path):
    with pytest.raises(wrapsim.InputError, match="neither a file nor a built-in surface"):
        wrapsim.load_surface("no-such-mesh")
    bad = tmp_path / "mesh.xyz"
    bad.write_text("1 2 3")
    with pytest.raises(wrapsim.MeshError, match="unsupported file type '.xyz'"):
        wrapsim.load_surface(bad)
    garbage = tmp_path / "mesh.ply"
    garbage.write_bytes(b"\x00\x01garbage")
    with pytest.raises(wrapsim.MeshError, match="trimesh cannot read it|no triangles"):
        wrapsim.load_surface(garbage)
    with pytest.raises(wrapsim.MeshError, match="scale must be a positive finite number"):
        wrapsim.load_surface("sphere-162", scale=0.0)
    with pytest.raises(wrapsim.MeshError, match="scale must be a positive finite number"):
        wrapsim.load_surface("sphere-162", scale=float("nan"))
    with pytest.raises(wrapsim.MeshError, match="source must be a path"):
        wrapsim.load_surface(42)
    with pytest.raises(wrapsim.InputError, match="distance_mode"):
        wrapsim.load_surface("sphere-162", distance_mode="fast")
    with pytest.raises(wrapsim.InputError, match="heat_time_factor"):
        wrapsim.load_surface("sphere-162", heat_time_factor=-1.0)


def test_from_arrays_copies_and_freezes():
    V, F = icosphere(1)
    V0 = V.copy()
    s = wrapsim.load_surface((V, F), scale=2.0)
    np.testing.assert_array_equal(V, V0)  # input untouched
    np.testing.assert_allclose(s.vertices, 2 * V0)
    with pytest.raises(ValueError):
        s.vertices[0, 0] = 1.0
    assert wrapsim.load_surface(s) is s


def test_geometry_on_the_sphere(sphere_2562):
    s = sphere_2562
    # Angle-weighted normals point along the position, up to the tilt of the icosphere's
    # uneven vertex fans (O(h**2): 2.6e-3 rad at most here, 0 at the 12 symmetric vertices).
    cos = np.einsum("ij,ij->i", s.vertex_normals, s.vertices)
    assert cos.min() > np.cos(5e-3)
    assert cos[:12].min() > 1 - 1e-15
    np.testing.assert_allclose(np.linalg.norm(s.face_normals, axis=1), 1.0, rtol=1e-14)
    # Inscribed polyhedron: area below 4 pi by about the h**2 discretization error.
    assert 4 * np.pi * 0.99 < s.area < 4 * np.pi
    assert abs(s.length_scale - 1.0) < 1e-15
    # Mean edge length of the 4-times subdivided icosahedron (about 0.0752 rad).
    assert 0.07 < s.mean_edge_length < 0.08
    # Face adjacency is symmetric: the neighbour across each edge points back.
    adj = s.face_adjacency
    assert np.all(np.any(adj[adj] == np.arange(s.n_faces)[:, None, None], axis=2))


def test_closest_point_matches_brute_force(femur):
    rng = np.random.default_rng(3)
    lo, hi = femur.vertices.min(0) - 0.02, femur.vertices.max(0) + 0.02
    tri = femur.vertices[femur.faces]
    for x in rng.uniform(lo, hi, size=(40, 3)):
        p = femur.closest_point(x)
        bary, _, d2 = closest_on_triangles(x, tri[:, 0], tri[:, 1], tri[:, 2])
        i = int(np.argmin(d2))
        np.testing.assert_allclose(np.linalg.norm(p.xyz - x), np.sqrt(d2[i]), rtol=1e-12)
        np.testing.assert_allclose(p.bary.sum(), 1.0, rtol=1e-14)
        assert np.all(p.bary >= -1e-14)
        np.testing.assert_allclose(femur.point_xyz(p.face, p.bary), p.xyz, atol=1e-15)


def test_closest_on_triangles_regions():
    A, B, C = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    cases = {  # query -> (expected bary, region)
        (0.2, 0.2, 1.0): ([0.6, 0.2, 0.2], 0),
        (-1.0, -1.0, 0.0): ([1, 0, 0], 4),
        (2.0, -0.5, 0.0): ([0, 1, 0], 5),
        (-0.5, 2.0, 0.0): ([0, 0, 1], 6),
        (0.5, -1.0, 0.0): ([0.5, 0.5, 0], 3),
        (-1.0, 0.5, 0.0): ([0.5, 0, 0.5], 2),
        (1.0, 1.0, 0.0): ([0, 0.5, 0.5], 1),
    }
    for x, (bary, region) in cases.items():
        b, r, _ = closest_on_triangles(np.array(x), A, B, C)
        np.testing.assert_allclose(b[0], bary, atol=1e-15)
        assert r[0] == region


def test_signed_distance(sphere_2562):
    s = sphere_2562
    assert s.signed_distance([0, 0, 2]) == pytest.approx(1.0, abs=2e-3)
    assert s.signed_distance([0, 0, 0]) == pytest.approx(-1.0, abs=2e-3)
    rng = np.random.default_rng(0)
    for x in rng.normal(size=(30, 3)):
        r = np.linalg.norm(x)
        if abs(r - 1) > 0.01:
            assert np.sign(s.signed_distance(x)) == np.sign(r - 1)
    with pytest.raises(wrapsim.InputError, match="xyz must have shape"):
        s.closest_point([1, 2])
    with pytest.raises(wrapsim.InputError, match="xyz must be finite"):
        s.signed_distance([np.nan, 0, 0])


def test_segment_hits(sphere_2562):
    loc = sphere_2562.locator
    assert loc.segment_hits(np.array([-2.0, 0, 0]), np.array([2.0, 0, 0]))
    assert not loc.segment_hits(np.array([-2.0, 1.5, 0]), np.array([2.0, 1.5, 0]))
    assert not loc.segment_hits(np.array([2.0, 0, 0]), np.array([3.0, 0, 0]))
    assert not loc.segment_hits(np.array([2.0, 0, 0]), np.array([2.0, 0, 0]))


def test_pickle_drops_caches_and_rebuilds(sphere_2562):
    s = wrapsim.load_surface("sphere-642")
    d = s.distance(3)
    clone = pickle.loads(pickle.dumps(s))
    assert "heat" not in clone.__dict__
    np.testing.assert_array_equal(clone.distance(3), d)
    assert clone.content_hash == s.content_hash


def test_content_hash_tracks_geometry():
    a = wrapsim.load_surface("sphere-162")
    b = wrapsim.load_surface("sphere-162", scale=1.0 + 1e-12)
    assert a.content_hash == wrapsim.load_surface("sphere-162").content_hash
    assert a.content_hash != b.content_hash and len(a.content_hash) == 64


def test_builtin_names_listed():
    assert set(builtin_names()) >= {"sphere-162", "sphere-642", "sphere-2562", "sphere-10242", "ellipsoid"}
    assert bone_path("femur_r").exists()


def test_subdivided_keeps_the_polyhedron():
    s = wrapsim.load_surface("sphere-162")
    t = s.subdivided(2)
    assert t.n_faces == 16 * s.n_faces and t.name == "sphere-162-x16"
    assert t.area == pytest.approx(s.area, rel=1e-12)  # flat subdivision: same faces, split
    assert s.subdivided(0).n_faces == s.n_faces
    with pytest.raises(wrapsim.InputError, match="levels must be a non-negative integer"):
        s.subdivided(-1)


def test_turning_angles_of_a_cube_and_an_icosphere():
    """Across each cube edge the normals turn by 90 degrees, across a face diagonal by 0;
    on an icosphere of s subdivisions by about the central angle of an edge."""
    V = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
    import trimesh

    cube = trimesh.convex.convex_hull(V)
    s = wrapsim.Surface(cube.vertices, cube.faces)
    angles = s.measures.turning_angles
    assert angles.shape == (12, 3)
    # each face has one diagonal (to its coplanar twin) and two cube edges
    np.testing.assert_allclose(np.sort(angles, axis=1), np.tile([0.0, np.pi / 2, np.pi / 2], (12, 1)), atol=1e-12)
    assert s.max_turning_angle == pytest.approx(np.pi / 2, abs=1e-12)
    V, F = icosphere(3)
    ico = wrapsim.Surface(V, F)
    edge = np.linalg.norm(V[F[:, 1]] - V[F[:, 0]], axis=1).max()
    assert 0.5 * edge < ico.max_turning_angle < 1.5 * edge  # unit sphere: the angle is about the edge length
