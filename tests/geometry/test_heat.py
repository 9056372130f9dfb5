"""Heat-method distance: sphere ground truth, potpourri3d agreement, scale covariance,
the underflow guard on a 30k-vertex femur, sources of every kind, and the distance table."""

import numpy as np
import potpourri3d as pp3d
import pytest
from conftest import bone_path, subdivided

import wrapsim
from wrapsim.geometry.heat import HeatSolver


def great_circle(V, x):
    return np.arccos(np.clip(V @ (x / np.linalg.norm(x)), -1.0, 1.0))


def sphere_mae(surface, sources):
    return np.mean([np.abs(surface.distance(int(i)) - great_circle(surface.vertices, surface.vertices[i])).mean()
                    for i in sources])


def test_sphere_accuracy_meets_the_goal(sphere_2562):
    # Issue 2: <= 1.5e-2 required (potpourri3d's level), goal <= 5e-3; the offset correction gets 1.5e-3.
    sources = np.random.default_rng(0).choice(2562, 20, replace=False)
    assert sphere_mae(sphere_2562, sources) < 2.5e-3


def test_sphere_accuracy_improves_under_refinement():
    errors = []
    for name in ["sphere-162", "sphere-642", "sphere-2562"]:
        s = wrapsim.load_surface(name)
        errors.append(sphere_mae(s, range(0, s.n_vertices, max(1, s.n_vertices // 10))))
    assert errors[0] > errors[1] > errors[2]


def test_without_correction_the_error_is_a_near_constant_offset(sphere_2562):
    s = sphere_2562
    plain = HeatSolver(s.vertices, s.faces, correct_offset=False)
    for i in (0, 1000):
        err = plain.distance(s.heat_source(i)) - great_circle(s.vertices, s.vertices[i])
        far = great_circle(s.vertices, s.vertices[i]) > 0.3
        assert np.median(err[far]) < -5e-3  # too short by a constant ...
        assert np.std(err[far]) < 0.5 * abs(np.median(err[far]))  # ... that varies little


@pytest.mark.parametrize("name", ["ellipsoid", "femur_r"])
def test_same_method_as_potpourri3d(name):
    """With Crane et al.'s settings (t = h**2, no correction) our field is potpourri3d's to 1e-3 relative."""
    s = wrapsim.load_surface(bone_path(name) if name == "femur_r" else name)
    ours = HeatSolver(s.vertices, s.faces, time_factor=1.0, correct_offset=False)
    theirs = pp3d.MeshHeatMethodDistanceSolver(s.vertices, s.faces, use_robust=False)
    for i in (0, s.n_vertices // 2):
        a, b = ours.distance(s.heat_source(i)), theirs.compute_distance(i)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-3 * b.max())


@pytest.mark.parametrize("name, mean_rtol", [("ellipsoid", 0.02), ("femur_r", 0.05)])
def test_defaults_agree_with_potpourri3d_robust(name, mean_rtol):
    # Our defaults (t = 2h**2, offset correction) differ from potpourri3d's intrinsic-Delaunay solver
    # by 1.2 % (ellipsoid) and 4 % (femur) of the mean distance at most; the correlation is ~1.
    s = wrapsim.load_surface(bone_path(name) if name == "femur_r" else name)
    theirs = pp3d.MeshHeatMethodDistanceSolver(s.vertices, s.faces, use_robust=True)
    for i in (3, s.n_vertices // 3):
        a, b = s.distance(i), theirs.compute_distance(i)
        assert np.abs(a - b).mean() < mean_rtol * b.mean()
        assert np.corrcoef(a, b)[0, 1] > 0.999


def test_scale_covariance():
    s = wrapsim.load_surface("ellipsoid")
    for scale in (1e-3, 250.0):
        t = wrapsim.load_surface("ellipsoid", scale=scale)
        np.testing.assert_allclose(t.distance(17), scale * s.distance(17), rtol=1e-9, atol=1e-12 * scale)
        np.testing.assert_allclose(t.distance((5, [0.2, 0.3, 0.5])), scale * s.distance((5, [0.2, 0.3, 0.5])),
                                   rtol=1e-9, atol=1e-12 * scale)
        np.testing.assert_allclose(t.tangent_field(17), s.tangent_field(17), atol=1e-9)
        assert t.mean_edge_length == pytest.approx(scale * s.mean_edge_length, rel=1e-12)
        assert t.length_scale == pytest.approx(scale * s.length_scale, rel=1e-12)


def test_femur_30k_is_guarded(femur, femur_30k):
    """The subdivided femur's obtuse triangles make the heat step change sign (and a small t
    underflows): wrapsim must detect it and still return distances close to an exact reference."""
    s = femur_30k
    assert s.n_vertices > 29000
    source = int(np.argmax(s.vertices[:, 1]))
    plain = pp3d.MeshHeatMethodDistanceSolver(s.vertices, s.faces, use_robust=False).compute_distance(source)
    robust = pp3d.MeshHeatMethodDistanceSolver(s.vertices, s.faces, use_robust=True).compute_distance(source)
    ours = s.distance(source)
    assert s.heat.fallbacks_used >= 1
    assert np.all(np.isfinite(ours)) and ours.min() == 0.0
    # Without the guard the same method is off by 6 % of the mean (potpourri3d without its
    # intrinsic-Delaunay remedy); with it we stay within 3.5 % of the robust solver.
    assert np.abs(plain - robust).mean() > 0.05 * robust.mean()
    assert np.abs(ours - robust).mean() < 0.035 * robust.mean()
    # A heat time 100x smaller underflows on this bone: the kernel's exp(-d/sqrt(t)) falls below
    # float64's range, so part of the heat field is exactly zero.
    small = HeatSolver(s.vertices, s.faces, time_factor=0.02)
    b = np.zeros(s.n_vertices)
    b[source] = 1.0
    assert np.sum(small._heat_factor(0).solve(b) == 0.0) > 1000
    d = small.distance(s.heat_source(source))
    assert small.fallbacks_used == 1 and len(small._heat) > 2
    # Every fallback heat matrix is factored on the one symbolic analysis of L's pattern.
    assert all(f.analysis is small._poisson.analysis for f in small._heat.values())
    # Guarded: finite and not astronomically wrong (a small t is less accurate on this mesh:
    # 14 % mean deviation measured, against 2.8 % at the default t).
    assert np.all(np.isfinite(d)) and np.abs(d - robust).mean() < 0.2 * robust.mean()
    assert 0.8 * robust.max() < d.max() < 1.2 * robust.max()


def test_source_kinds(sphere_2562):
    s = sphere_2562
    V = s.vertices
    d = s.distance(7)
    assert d[7] == 0.0 and np.all(d >= 0)
    np.testing.assert_array_equal(s.distance(np.int32(7)), d)
    # A point source at a face's centroid, against the great circle from its projection.
    face = 123
    x = V[s.faces[face]].mean(axis=0)
    dp = s.distance((face, [1 / 3, 1 / 3, 1 / 3]))
    assert np.abs(dp - great_circle(V, x)).mean() < 6e-3
    # Several vertices: the distance to the nearest of them.
    both = s.distance([7, 2000])
    nearest = np.minimum(d, s.distance(2000))
    assert both[7] == 0 and both[2000] == 0
    # Close to each source the two agree; near the bisector the heat method rounds the
    # ridge of the min, which costs 0.025 rad on average over the sphere.
    near = nearest < 0.5
    assert np.abs(both - nearest)[near].mean() < 0.01
    assert np.abs(both - nearest).mean() < 0.04


@pytest.fixture(scope="module")
def two_pieces():
    """sphere-642 and a half-size copy 3 m away, in one mesh: two pieces of different edge lengths."""
    s = wrapsim.load_surface("sphere-642")
    V, F = np.array(s.vertices), np.array(s.faces)
    small = wrapsim.Surface(0.5 * V + [3.0, 0.0, 0.0], F)
    both = wrapsim.Surface(np.vstack([V, small.vertices]), np.vstack([F, F + len(V)]))
    return s, small, both


def test_two_pieces_each_as_if_alone(two_pieces):
    """Each piece gets the distances of the piece alone; across pieces the distance is +inf."""
    big, small, both = two_pieces
    n = big.n_vertices
    assert both.heat.pieces[0] == 2 and np.all(both.heat.pieces[1][:n] != both.heat.pieces[1][n:])
    # Same matrices block by block (own t and Poisson shift per piece): equal to round-off
    # (the factor's ordering differs); 1e-9 of the largest distance bounds it.
    d = both.distance(5)
    np.testing.assert_allclose(d[:n], big.distance(5), rtol=0, atol=1e-9 * np.pi)
    assert np.all(np.isposinf(d[n:]))
    d = both.distance((big.n_faces + 100, [0.2, 0.3, 0.5]))  # a point inside a face of the small piece
    np.testing.assert_allclose(d[n:], small.distance((100, [0.2, 0.3, 0.5])), rtol=0, atol=1e-9)
    assert np.all(np.isposinf(d[:n]))
    # A source on each piece: both finite, each its own piece's distances (own constant each).
    d = both.distance([5, n + 7])
    np.testing.assert_allclose(d[:n], big.distance(5), rtol=0, atol=1e-9 * np.pi)
    np.testing.assert_allclose(d[n:], small.distance(7), rtol=0, atol=1e-9)
    # The batched rows say the same.
    rows = both.heat.vertex_distances(np.array([5, n + 7]))
    np.testing.assert_array_equal(rows[0], both.distance(5))
    np.testing.assert_array_equal(rows[1], both.distance(n + 7))


def test_two_pieces_refuse_a_distance_table(two_pieces):
    _, _, both = two_pieces
    with pytest.raises(wrapsim.MeshError, match="one connected surface; got 2 pieces"):
        both.distance_matrix()
    with pytest.raises(wrapsim.MeshError, match="2 pieces"):
        wrapsim.Surface(both.vertices, both.faces, distance_mode="rows").distance_table
    with pytest.raises(wrapsim.MeshError, match="2 pieces"):
        wrapsim.wrap(both, (-2.0, 0.3, 0.1), (2.0, 0.2, -0.1))


def test_tangent_field_points_towards_the_source(sphere_2562):
    s = sphere_2562
    T = s.tangent_field(0)
    x0 = s.vertices[0]
    # On a sphere the geodesic tangent towards x0 is x0's projection on the tangent plane.
    expected = x0 - (s.vertices @ x0)[:, None] * s.vertices
    n = np.linalg.norm(expected, axis=1)
    ok = (n > 0.3) & (s.vertices @ x0 > -0.9)  # away from the source and its antipode
    cos = np.einsum("ij,ij->i", T[ok], expected[ok] / n[ok, None])
    assert cos.min() > np.cos(np.radians(3))
    np.testing.assert_allclose(np.linalg.norm(T[ok], axis=1), 1.0, rtol=1e-12)


@pytest.mark.parametrize(
    "source, message",
    [
        (-1, r"source vertices must be in \[0, 2561\]"),
        (2562, r"source vertices must be in \[0, 2561\]"),
        ([], "source must be a vertex index"),
        (1.5, "source must be a vertex index"),
        ((5120, [1, 0, 0]), r"source face must be in \[0, 5119\]"),
        ((3, [0.5, 0.6, -0.1]), "barycentric coordinates must be >= 0 and sum to 1"),
        ((3, [0.5, 0.6, 0.1]), "barycentric coordinates must be >= 0 and sum to 1"),
        ((3, [np.nan, 0.5, 0.5]), "barycentric coordinates must be >= 0 and sum to 1"),
    ],
)
def test_bad_sources(sphere_2562, source, message):
    with pytest.raises(wrapsim.InputError, match=message):
        sphere_2562.distance(source)


def test_bad_time_factor():
    V, F = wrapsim.load_surface("sphere-162").vertices, wrapsim.load_surface("sphere-162").faces
    with pytest.raises(wrapsim.InputError, match="time_factor must be positive and finite"):
        HeatSolver(V, F, time_factor=0.0)


def test_a_vertex_in_no_face_is_refused():
    s = wrapsim.load_surface("sphere-162")
    V = np.vstack([s.vertices, [[5.0, 0.0, 0.0]]])
    with pytest.raises(wrapsim.MeshError, match=r"every vertex must belong to a face; got 1 of 163 vertices in none"):
        HeatSolver(V, s.faces)


def test_distance_matrix_matches_single_queries():
    s = wrapsim.load_surface("sphere-642")
    D = s.distance_matrix()
    assert D.shape == (642, 642) and D.dtype == np.float32
    for i in (0, 321, 641):
        np.testing.assert_allclose(D[i], s.distance(i), rtol=1e-6, atol=1e-7)
    # Heat distances are nearly symmetric (exactly only in the limit).
    assert np.abs(D - D.T).max() < 0.02
    assert s.distance_table.mode == "matrix" and s.distance_matrix() is D


def test_distance_matrix_cap():
    s = wrapsim.load_surface("sphere-642", matrix_max_bytes=1_000_000)
    with pytest.raises(wrapsim.MemoryLimitError, match=r"needs 1.6 MiB, above the limit of 1.0 MiB"):
        s.distance_matrix()
    # In auto mode the solver falls back to the row cache instead of refusing.
    assert s.distance_table.mode == "rows"


def test_row_cache_serves_and_evicts():
    from wrapsim.geometry.distance_table import DistanceTable

    s = wrapsim.load_surface("sphere-162", distance_mode="rows")
    table = DistanceTable(s.heat, mode="rows", cache_rows=4)
    rows = table.rows([3, 5, 3])
    np.testing.assert_allclose(rows[0], s.distance(3), rtol=1e-6)
    np.testing.assert_array_equal(rows[0], rows[2])
    table.rows([10, 11, 12, 13])
    assert list(table._cache) == [10, 11, 12, 13]  # 3 and 5 were evicted, least recently used first
    big = table.rows(list(range(8)))  # a request larger than the cache still works
    np.testing.assert_allclose(big[7], s.distance(7), rtol=1e-6)
    with pytest.raises(wrapsim.InputError, match="cache_rows must be a positive integer"):
        DistanceTable(s.heat, mode="rows", cache_rows=0)
    with pytest.raises(wrapsim.InputError, match="mode must be one of 'matrix', 'rows'"):
        DistanceTable(s.heat, mode="dense")
    with pytest.raises(wrapsim.InputError, match="needs the heat solver; got heat=None"):
        DistanceTable(None, mode="rows")
    with pytest.raises(wrapsim.InputError, match=r"matrix must have shape \(n, n\); got \(3, 4\)"):
        DistanceTable(None, mode="matrix", matrix=np.zeros((3, 4), np.float32))
