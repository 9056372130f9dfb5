"""wrapsim.mesh.locate against brute force over every face, computed here by other means:
closest points by plane projection and point-segment distances, signs by the winding number
(solid angles), segment hits by plane crossing plus trimesh's barycentric coordinates."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import wrapsim
from wrapsim import defaults
from wrapsim.mesh.locate import PointLocator, closest_on_triangles

from conftest import bone_path

N_POINTS = 700  # per mesh and kind (far, near the surface, near a vertex): 2100 queries per mesh
N_SEGMENTS = 1500


@pytest.fixture(scope="session", params=["femur_r", "pelvis_rv", "ellipsoid"])
def mesh(request) -> wrapsim.Surface:
    name = request.param
    return wrapsim.load_surface(name if name == "ellipsoid" else bone_path(name))


def _points(surface, rng) -> np.ndarray:
    """Points in the bounding box, points within ~1 % of the size off the surface, points near vertices."""
    V, F = surface.vertices, surface.faces
    lo, hi = V.min(0), V.max(0)
    size = float((hi - lo).max())
    box = (lo + hi) / 2 + rng.uniform(-0.8, 0.8, (N_POINTS, 3)) * (hi - lo)
    f = rng.integers(0, len(F), N_POINTS)
    on = np.einsum("ij,ijk->ik", rng.dirichlet([1, 1, 1], N_POINTS), V[F[f]])
    near = on + rng.normal(0, 0.01 * size, (N_POINTS, 1)) * surface.face_normals[f]
    corner = V[rng.integers(0, len(V), N_POINTS)] + rng.normal(0, 1e-3 * size, (N_POINTS, 3))
    return np.vstack([box, near, corner])


def brute_closest(x, V, F):
    """Distance from x to every face: interior by projection on the plane, else the nearest edge point.
    Returns (distances (m,), closest points (m, 3))."""
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    ab, ac, ap = B - A, C - A, x - A
    g11, g12, g22 = (ab * ab).sum(1), (ab * ac).sum(1), (ac * ac).sum(1)
    r1, r2 = (ab * ap).sum(1), (ac * ap).sum(1)
    det = g11 * g22 - g12 * g12
    s, t = (g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det
    inside = (s >= 0) & (t >= 0) & (s + t <= 1)
    best = A + s[:, None] * ab + t[:, None] * ac
    dist = np.where(inside, np.linalg.norm(best - x, axis=1), np.inf)
    for P, Q in ((A, B), (B, C), (C, A)):
        e = Q - P
        u = np.clip(((x - P) * e).sum(1) / (e * e).sum(1), 0.0, 1.0)
        pt = P + u[:, None] * e
        d = np.linalg.norm(pt - x, axis=1)
        better = d < dist
        dist = np.where(better, d, dist)
        best = np.where(better[:, None], pt, best)
    return dist, best


def winding(x, V, F) -> float:
    """Generalized winding number of the closed mesh around x (Van Oosterom & Strackee solid angles)."""
    a, b, c = V[F[:, 0]] - x, V[F[:, 1]] - x, V[F[:, 2]] - x
    la, lb, lc = (np.linalg.norm(v, axis=1) for v in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = la * lb * lc + (a * b).sum(1) * lc + (b * c).sum(1) * la + (c * a).sum(1) * lb
    return float(np.sum(2 * np.arctan2(num, den)) / (4 * np.pi))


def brute_crossings(a, b, V, F, margin=1e-9):
    """Faces the segment a-b crosses, and whether any face is too close to call (within ``margin`` of
    the segment's end on its plane or of the triangle's border)."""
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    n = np.cross(B - A, C - A)
    n /= np.linalg.norm(n, axis=1)[:, None]
    sa, sb = ((a - A) * n).sum(1), ((b - A) * n).sum(1)
    scale = float(np.linalg.norm(b - a))
    cut = (sa * sb <= 0) & (sa != sb)
    idx = np.flatnonzero(cut)
    t = sa[idx] / (sa[idx] - sb[idx])
    X = a + t[:, None] * (b - a)
    bary = trimesh.triangles.points_to_barycentric(V[F[idx]], X)
    inside = (bary >= 0).all(1)
    close = (np.abs(bary).min(1) < margin) | (np.minimum(np.abs(sa[idx]), np.abs(sb[idx])) < margin * scale)
    return np.sort(idx[inside]), bool(close.any())


def test_closest_and_signed_distance_match_brute_force(mesh):
    V, F = mesh.vertices, mesh.faces
    loc = mesh.locator
    rng = np.random.default_rng(7)
    size = float(np.ptp(V, axis=0).max())
    signs_checked = 0
    for k, x in enumerate(_points(mesh, rng)):
        p, d, region = loc.closest(x)
        dist, best = brute_closest(x, V, F)
        i = int(np.argmin(dist))
        assert d == pytest.approx(dist[i], abs=1e-12 * size)
        # the face is one of those at the least distance (several at a shared corner or edge)
        assert dist[p.face] <= dist[i] + 1e-12 * size
        assert np.abs(p.xyz - best[i]).max() < 1e-11 * size
        assert p.bary.sum() == pytest.approx(1.0, abs=1e-14) and p.bary.min() >= 0.0
        assert np.abs(p.bary @ V[F[p.face]] - best[i]).max() < 1e-11 * size
        # the region names the feature holding the point: zero weights exactly off it
        zero = p.bary == 0.0
        assert zero.sum() == {0: 0, 1: 1, 2: 1, 3: 1}.get(region, 2)
        if 1 <= region <= 3:
            assert zero[region - 1]
        elif region >= 4:
            assert p.bary[region - 4] == 1.0
        sd, q = loc.signed_distance(x)
        assert abs(sd) == d and q.face == p.face
        if k % 3 == 0 and d > 1e-6 * size:  # the winding number costs ~30x the rest: a third of the points
            w = winding(x, V, F)
            assert round(w) in (0, 1)
            assert (sd < 0) == (round(w) == 1)
            signs_checked += 1
    assert signs_checked > 0.6 * N_POINTS


def test_segment_crossings_match_brute_force(mesh):
    V, F = mesh.vertices, mesh.faces
    loc = mesh.locator
    rng = np.random.default_rng(11)
    X = _points(mesh, rng)
    A = X[rng.integers(0, len(X), N_SEGMENTS)]
    B = A + (X[rng.integers(0, len(X), N_SEGMENTS)] - A) * rng.uniform(0, 1, (N_SEGMENTS, 1)) ** 2
    compared = hits = 0
    for a, b in zip(A, B):
        faces, close = brute_crossings(a, b, V, F)
        if close:
            continue
        compared += 1
        got = loc.segment_crossings(a, b)
        assert got.dtype == np.int64
        np.testing.assert_array_equal(got, faces)
        assert loc.segment_hit_face(a, b) == (faces[0] if len(faces) else -1)
        assert loc.segment_hits(a, b) == bool(len(faces))
        hits += bool(len(faces))
    assert compared > 0.95 * N_SEGMENTS and 0.1 * compared < hits < 0.9 * compared


def test_segment_hit_face_first_try(ellipsoid):
    loc = ellipsoid.locator
    a, b = np.array([-2.0, 0.01, 0.02]), np.array([2.0, 0.01, 0.02])  # through the ellipsoid (1, 0.75, 0.5)
    crossed = loc.segment_crossings(a, b)
    assert len(crossed) == 2
    missed = np.setdiff1d(np.arange(20), crossed)
    # the first face of first_try that is hit, in first_try's order, not the lowest
    assert loc.segment_hit_face(a, b, first_try=[*missed, crossed[1], crossed[0]]) == crossed[1]
    # none of first_try hit: the whole mesh, lowest face
    assert loc.segment_hit_face(a, b, first_try=missed) == crossed[0]
    np.testing.assert_array_equal(loc._hit_faces(a, b - a, np.array([crossed[1], 3, crossed[0]])),
                                  [crossed[1], crossed[0]])
    assert loc._hits(a, b - a, missed) == -1
    assert loc.segment_hit_face(a, a, first_try=crossed) == -1
    assert len(loc.segment_crossings(a, a)) == 0
    # a segment ending exactly on a face (closed segment) touches it
    f = int(crossed[0])
    c = ellipsoid.vertices[ellipsoid.faces[f]].mean(0)
    assert f in loc.segment_crossings(c - 0.1 * ellipsoid.face_normals[f], c)


def test_faces_around(femur):
    loc, F = femur.locator, femur.faces
    for f in range(0, len(F), 7):
        np.testing.assert_array_equal(loc.faces_around(f), np.flatnonzero(np.isin(F, F[f]).any(1)))


def test_results_do_not_depend_on_leaf_size(femur, monkeypatch):
    rng = np.random.default_rng(3)
    X = _points(femur, rng)[::10]
    args = (femur.vertices, femur.faces, femur.face_normals, femur.vertex_normals, femur.face_adjacency)
    monkeypatch.setattr(defaults, "LOCATE_LEAF_FACES", 1)
    small = PointLocator(*args)
    monkeypatch.setattr(defaults, "LOCATE_LEAF_FACES", len(femur.faces))  # one leaf: every face tested
    flat = PointLocator(*args)
    for x, y in zip(X, X[::-1]):
        (p, d, r), (q, e, s) = small.closest(x), flat.closest(x)
        assert (p.face, d, r) == (q.face, e, s)
        np.testing.assert_array_equal(small.segment_crossings(x, y), flat.segment_crossings(x, y))


def test_closest_on_triangles_hand_computed():
    A, B, C = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    cases = [  # point, barycentric, region, squared distance
        ((0.25, 0.25, 2.0), (0.5, 0.25, 0.25), 0, 4.0),
        ((-1.0, -1.0, 0.0), (1, 0, 0), 4, 2.0),
        ((2.0, -0.5, 0.0), (0, 1, 0), 5, 1.25),
        ((0.0, 3.0, 1.0), (0, 0, 1), 6, 5.0),
        ((0.5, -2.0, 0.0), (0.5, 0.5, 0), 3, 4.0),
        ((-3.0, 0.25, 0.0), (0.75, 0, 0.25), 2, 9.0),
        ((1.0, 1.0, 0.0), (0, 0.5, 0.5), 1, 0.5),
    ]
    X = np.array([c[0] for c in cases])
    for x, bary, region, d2 in cases:
        b, r, e = closest_on_triangles(np.array(x), A, B, C)
        np.testing.assert_allclose(b[0], bary, atol=1e-15)
        assert r[0] == region and e[0] == pytest.approx(d2, abs=1e-15)
    # many triangles at once: row i is the same triangle, so every row answers alike
    b, r, e = closest_on_triangles(X[4], np.repeat(A, 3, 0), np.repeat(B, 3, 0), np.repeat(C, 3, 0))
    assert b.shape == (3, 3) and list(r) == [3, 3, 3] and np.all(e == 4.0)


def test_closest_on_triangles_one_point_per_triangle():
    rng = np.random.default_rng(5)
    A, B, C, X = (rng.normal(size=(50, 3)) for _ in range(4))
    b, r, e = closest_on_triangles(X, A, B, C)
    for i in range(50):
        dist, best = brute_closest(X[i], np.stack([A[i], B[i], C[i]]), np.array([[0, 1, 2]]))
        assert e[i] == pytest.approx(dist[0] ** 2, rel=1e-12)
        np.testing.assert_allclose(b[i] @ np.stack([A[i], B[i], C[i]]), best[0], atol=1e-12)


def test_pseudonormal_features(ellipsoid):
    loc, F = ellipsoid.locator, ellipsoid.faces
    fn, vn, adj = ellipsoid.face_normals, ellipsoid.vertex_normals, ellipsoid.face_adjacency
    for f in (0, 17, 999):
        np.testing.assert_array_equal(loc.pseudonormal(f, 0), fn[f])
        for k in range(3):
            n = fn[f] + fn[adj[f, k]]
            np.testing.assert_allclose(loc.pseudonormal(f, k + 1), n / np.linalg.norm(n), atol=1e-15)
            np.testing.assert_array_equal(loc.pseudonormal(f, k + 4), vn[F[f, k]])


def test_shared_corner_goes_to_the_nearest_centroid(ellipsoid):
    """Off a convex vertex along its pseudonormal, every face around the vertex holds the closest point
    (the vertex itself) at exactly the same distance: the face with the nearest centroid is returned."""
    loc, V, F = ellipsoid.locator, ellipsoid.vertices, ellipsoid.faces
    for v in (0, 100, 2000):
        x = V[v] + 0.1 * ellipsoid.vertex_normals[v]
        p, d, region = loc.closest(x)
        np.testing.assert_array_equal(p.xyz, V[v])
        assert region >= 4 and F[p.face, region - 4] == v
        around = np.flatnonzero((F == v).any(1))
        centroid_d2 = ((V[F[around]].mean(1) - x) ** 2).sum(1)
        assert p.face == around[np.argmin(centroid_d2)]


def test_signed_distances_of_many_points_are_each_points(mesh):
    """``signed_distances`` (one kernel call for all points) against ``signed_distance`` point by point,
    and its signs against the winding number (independent of the locator)."""
    loc = mesh.locator
    rng = np.random.default_rng(11)
    X = np.array(list(_points(mesh, rng)))
    many = loc.signed_distances(X)
    assert many.shape == (len(X),)
    np.testing.assert_array_equal(many, [loc.signed_distance(x)[0] for x in X])
    size = float(np.ptp(mesh.vertices, axis=0).max())
    for x, d in zip(X[::5], many[::5]):
        if abs(d) > 1e-6 * size:
            assert (d < 0) == (round(winding(x, mesh.vertices, mesh.faces)) == 1)
    assert (many < 0).any() and (many > 0).any()
    assert loc.signed_distances(np.zeros((0, 3))).shape == (0,)
