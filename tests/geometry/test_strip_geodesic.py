"""Exact polyhedral geodesics (wrapsim.geometry.strip_geodesic): hand-computed unfoldings, the
edge-flip geodesics of potpourri3d on the shipped bones, invariants, bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import wrapsim
from wrapsim.errors import InputError
from wrapsim.geometry.strip_geodesic import StripGeodesicSolver, polyhedral_geodesic, strip_geodesic
from wrapsim.mesh.locate import closest_on_triangles

from conftest import bone_path

# Two triangles folded at a right angle along the edge A-B (the y axis).
A, B = (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)


def folded(c, d):
    return np.array([A, B, c, d], float), np.array([[0, 1, 2], [1, 0, 3]])


def test_folded_pair_straight_unfolding():
    # C in the plane z = 0, D in the plane x = 0: unfolded D lands at (1, 0.5, 0), so the
    # path is the straight segment of length 2 crossing the fold at (0, 0.5, 0).
    V, F = folded((-1.0, 0.5, 0.0), (0.0, 0.5, 1.0))
    r = strip_geodesic(V, F, [0, 1], [0, 0, 1], [0, 0, 1])
    assert_allclose(r.length, 2.0, rtol=1e-15)
    assert_allclose(r.points, [[-1, 0.5, 0], [0, 0.5, 0], [0, 0.5, 1]], atol=1e-15)
    assert len(r.bend_vertices) == 0


def test_folded_pair_bends_at_the_vertex():
    # Unfolded, the segment from C = (-1, 0.9) to D' = (1, 2) crosses x = 0 at y = 1.45, beyond B:
    # the taut string turns around B, length |CB| + |BD|.
    V, F = folded((-1.0, 0.9, 0.0), (0.0, 2.0, 1.0))
    r = strip_geodesic(V, F, [0, 1], [0, 0, 1], [0, 0, 1])
    assert_allclose(r.length, np.sqrt(1.01) + np.sqrt(2.0), rtol=1e-14)
    assert r.bend_vertices.tolist() == [1]
    assert_allclose(r.points[1], B, atol=0)


@pytest.fixture(scope="module")
def cube():
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    return wrapsim.Surface(np.asarray(box.vertices), np.asarray(box.faces), name="cube")


def surface_point(surface, x):
    """(face, bary) of a point x on the surface, found by brute force."""
    tri = surface.vertices[surface.faces]
    bary, _, d2 = closest_on_triangles(np.asarray(x, float), tri[:, 0], tri[:, 1], tri[:, 2])
    f = int(np.argmin(d2))
    assert d2[f] < 1e-24
    return f, bary[f]


@pytest.mark.parametrize("p, q", [
    ((0.5, -0.1, 0.2), (0.3, 0.5, -0.15)),   # across the edge x = y = 0.5
    ((0.5, 0.2, 0.35), (-0.1, 0.5, 0.1)),
])
def test_cube_across_an_edge(cube, p, q):
    # Unfold the face y = 0.5 about the edge x = y = 0.5 into the plane x = 0.5.
    expected = np.hypot((0.5 - p[1]) + (0.5 - q[0]), p[2] - q[2])
    solver = StripGeodesicSolver(cube.vertices, cube.faces, cube.face_adjacency)
    r = solver.shortest(surface_point(cube, p), surface_point(cube, q))
    assert_allclose(r.length, expected, rtol=1e-13)
    assert_allclose(r.points[0], p, atol=1e-15)
    assert_allclose(r.points[-1], q, atol=1e-15)


def test_cube_opposite_faces(cube):
    # From the middle of face x = +0.5 (a point on a triangle's diagonal edge) to the middle of
    # face x = -0.5, offset along z: over the face z = +0.5 or either side face; the shortest
    # unfolding is over z = +0.5 when both points are high: 0.5 - z + 1 + 0.5 - z.
    z = 0.3
    solver = StripGeodesicSolver(cube.vertices, cube.faces)
    r = solver.shortest(surface_point(cube, (0.5, 0.0, z)), surface_point(cube, (-0.5, 0.0, z)))
    assert_allclose(r.length, 2 * (0.5 - z) + 1.0, rtol=1e-13)
    assert_on_surface(cube, r.points)


def assert_on_surface(surface, pts, atol=1e-12):
    """Every point and every segment midpoint of the polyline lies on a face (independent check)."""
    tri = surface.vertices[surface.faces]
    probes = np.r_[pts, 0.5 * (pts[1:] + pts[:-1]), 0.25 * pts[1:] + 0.75 * pts[:-1]]
    for x in probes:
        _, _, d2 = closest_on_triangles(x, tri[:, 0], tri[:, 1], tri[:, 2])
        assert np.sqrt(d2.min()) <= atol * max(1.0, surface.length_scale)


BONE_NAMES = ["femur_r", "pelvis_rv", "humerus_rv", "tibia_r"]


@pytest.fixture(scope="module", params=BONE_NAMES)
def bone(request):
    return wrapsim.load_surface(bone_path(request.param))


def vertex_point(surface, v):
    f = int(np.flatnonzero((surface.faces == v).any(1))[0])
    return f, (surface.faces[f] == v).astype(float)


def test_agrees_with_edge_flip_geodesics(bone):
    pp = pytest.importorskip("potpourri3d")
    V, F = bone.vertices, bone.faces
    flip = pp.EdgeFlipGeodesicSolver(V, F)
    solver = StripGeodesicSolver(V, F, bone.face_adjacency)
    rng = np.random.default_rng(7)
    rel = []
    while len(rel) < 40:
        a, b = (int(x) for x in rng.integers(0, len(V), 2))
        # contact-segment scale: endpoints up to 6 cm apart
        if a == b or np.linalg.norm(V[a] - V[b]) > 0.06:
            continue
        peer = flip.find_geodesic_path(a, b)
        peer_length = np.linalg.norm(np.diff(peer, axis=0), axis=1).sum()
        r = solver.shortest(vertex_point(bone, a), vertex_point(bone, b))
        assert r.length >= np.linalg.norm(V[a] - V[b]) * (1 - 1e-14)
        rel.append(r.length / peer_length - 1)
    rel = np.array(rel)
    # Both are locally shortest paths.  On these coarse meshes a few pairs have two local minima of
    # different lengths; the solver tries three strips (dual graph, both sides of the shortest edge
    # path) and keeps the shortest, so it is never more than 1 % longer than edge flips, and agrees
    # to 1 % on most pairs (it is shorter on the rest).
    assert np.all(rel <= 0.01), rel
    assert np.mean(np.abs(rel) <= 0.01) >= 0.9, rel


def test_random_paths_are_surface_paths_at_least_the_chord(bone):
    V, F = bone.vertices, bone.faces
    solver = StripGeodesicSolver(V, F, bone.face_adjacency)
    rng = np.random.default_rng(3)
    for _ in range(8):
        fa, fb = (int(x) for x in rng.integers(0, len(F), 2))
        ba, bb = rng.dirichlet(np.ones(3)), rng.dirichlet(np.ones(3))
        r = solver.shortest((fa, ba), (fb, bb))
        p, q = ba @ V[F[fa]], bb @ V[F[fb]]
        assert r.length >= np.linalg.norm(p - q)
        assert_allclose(r.points[0], p, atol=1e-15)
        assert_allclose(r.points[-1], q, atol=1e-15)
        assert_allclose(r.length, np.linalg.norm(np.diff(r.points, axis=0), axis=1).sum(), rtol=1e-14)
        assert_on_surface(bone, r.points)


def test_one_shot_matches_solver(cube):
    p, q = surface_point(cube, (0.5, -0.1, 0.2)), surface_point(cube, (0.3, 0.5, -0.15))
    assert_allclose(polyhedral_geodesic(cube.vertices, cube.faces, p, q).length,
                    StripGeodesicSolver(cube.vertices, cube.faces).shortest(p, q).length, rtol=1e-15)


def test_same_face():
    V, F = folded((-1.0, 0.5, 0.0), (0.0, 0.5, 1.0))
    r = strip_geodesic(V, F, [0], [1, 0, 0], [0, 1, 0])
    assert_allclose(r.length, 1.0)


# --- bad inputs -----------------------------------------------------------------
def test_bad_inputs():
    V, F = folded((-1.0, 0.5, 0.0), (0.0, 0.5, 1.0))
    with pytest.raises(InputError, match="vertices must have shape"):
        strip_geodesic(V[:, :2], F, [0, 1], [1, 0, 0], [1, 0, 0])
    with pytest.raises(InputError, match="vertices must be finite"):
        strip_geodesic(np.where(V == 1.0, np.nan, V), F, [0, 1], [1, 0, 0], [1, 0, 0])
    with pytest.raises(InputError, match="faces must have shape"):
        strip_geodesic(V, F[:, :2], [0, 1], [1, 0, 0], [1, 0, 0])
    with pytest.raises(InputError, match="faces must hold integers"):
        strip_geodesic(V, F.astype(float), [0, 1], [1, 0, 0], [1, 0, 0])
    with pytest.raises(InputError, match="faces must index vertices"):
        strip_geodesic(V, F + 1, [0, 1], [1, 0, 0], [1, 0, 0])
    with pytest.raises(InputError, match="strip must be a non-empty"):
        strip_geodesic(V, F, [], [1, 0, 0], [1, 0, 0])
    with pytest.raises(InputError, match=r"strip faces must be in \[0, 1\]; got \[2\]"):
        strip_geodesic(V, F, [0, 2], [1, 0, 0], [1, 0, 0])
    with pytest.raises(InputError, match="p_bary must be barycentric.*-0.5"):
        strip_geodesic(V, F, [0, 1], [-0.5, 1.0, 0.5], [1, 0, 0])
    with pytest.raises(InputError, match=r"q_bary must have shape \(3,\); got \(2,\)"):
        strip_geodesic(V, F, [0, 1], [1, 0, 0], [1, 0])


def test_non_adjacent_strip():
    # three triangles: 0 and 2 share only vertex 0
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4]])
    with pytest.raises(InputError, match="faces 0 and 2 at positions 0, 1 share 1"):
        strip_geodesic(V, F, [0, 2], [1, 0, 0], [1, 0, 0])


def test_solver_bad_inputs(cube):
    solver = StripGeodesicSolver(cube.vertices, cube.faces)
    with pytest.raises(InputError, match="source must be"):
        solver.shortest(3, (0, [1, 0, 0]))
    with pytest.raises(InputError, match=r"target face must be in \[0, 11\]; got 12"):
        solver.shortest((0, [1, 0, 0]), (12, [1, 0, 0]))
    with pytest.raises(InputError, match="source face must be a face index"):
        solver.shortest((0.5, [1, 0, 0]), (1, [1, 0, 0]))
    with pytest.raises(InputError, match="target bary must be barycentric"):
        solver.shortest((0, [1, 0, 0]), (1, [0.7, 0.7, 0.0]))
    with pytest.raises(InputError, match=r"guide faces must be in \[0, 11\]; got \[-1\]"):
        solver.shortest((0, [1, 0, 0]), (5, [1, 0, 0]), guide=[-1])
    with pytest.raises(InputError, match="face_adjacency must be"):
        StripGeodesicSolver(cube.vertices, cube.faces, np.zeros((3, 3), int))
    with pytest.raises(InputError, match="closed edge-manifold"):
        StripGeodesicSolver(cube.vertices, cube.faces[:-1])


def test_guide_gives_the_same_path(cube):
    p, q = surface_point(cube, (0.5, -0.1, 0.2)), surface_point(cube, (0.3, 0.5, -0.15))
    solver = StripGeodesicSolver(cube.vertices, cube.faces)
    plain = solver.shortest(p, q)
    guided = solver.shortest(p, q, guide=[p[0], q[0]])  # gap filled by the solver
    assert_allclose(guided.length, plain.length, rtol=1e-14)


def test_points_on_different_components():
    import trimesh

    a = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    V = np.r_[a.vertices, a.vertices + 3.0]
    F = np.r_[a.faces, a.faces + len(a.vertices)]
    solver = StripGeodesicSolver(V, F)
    with pytest.raises(InputError, match="different connected components"):
        solver.shortest((0, [1 / 3] * 3), (12, [1 / 3] * 3))


def test_bounded_dijkstra_against_scipy():
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    from wrapsim.geometry.strip_geodesic import bounded_dijkstra

    rng = np.random.default_rng(4)
    n = 300
    i, j = rng.integers(0, n, (2, 1500))
    w = rng.uniform(0.1, 1.0, 1500)
    G = sp.csr_matrix((np.r_[w, w], (np.r_[i, j], np.r_[j, i])), shape=(n, n))
    G.sum_duplicates()
    G.sort_indices()
    src, src_d = np.array([3, 17]), np.array([0.5, 0.0])
    dst, dst_d = np.array([40, 41]), np.array([0.2, 0.7])
    # scipy on the graph with a super-source S = node n and a super-target T = node n + 1
    H = sp.lil_matrix((n + 2, n + 2))
    H[:n, :n] = G
    for v, d in zip(src, src_d):
        H[n, v] = d if d > 0 else 1e-300
    for v, d in zip(dst, dst_d):
        H[v, n + 1] = d
    ref = dijkstra(H.tocsr(), directed=True, indices=n)
    dist, pred, best, last = bounded_dijkstra(G.indptr.astype(np.int64), G.indices.astype(np.int64), G.data,
                                              src, src_d, dst, dst_d, 1e9)
    finite = np.isfinite(ref[:n])
    assert_allclose(dist[finite], ref[:n][finite], rtol=1e-12, atol=1e-12)
    assert_allclose(best, ref[n + 1], rtol=1e-12)
    # the path found ends at `last` and its edge weights add up to its distance
    path = [last]
    while pred[path[-1]] >= 0:
        path.append(pred[path[-1]])
    assert path[-1] in src
    steps = sum(G[a, b] for a, b in zip(path[1:], path[:-1]))
    assert_allclose(src_d[list(src).index(path[-1])] + steps, dist[last], rtol=1e-12)
    # bounded: with excess 0 only nodes up to the target's distance are settled
    d0 = bounded_dijkstra(G.indptr.astype(np.int64), G.indices.astype(np.int64), G.data, src, src_d, dst, dst_d, 0.0)[0]
    assert np.all(d0[np.isfinite(d0)] <= best * (1 + 1e-12))
    assert_allclose(d0[np.isfinite(d0)], ref[:n][np.isfinite(d0)], rtol=1e-12, atol=1e-12)
