"""The global stage (wrapsim.wrap.global_stage): known shortest cables on hand-built meshes, the
analytic sphere, free moves outside the solid (winding numbers), bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import wrapsim
from wrapsim.errors import InputError
from wrapsim.wrap.global_stage import cable_candidates, polish, segments_clear, visibility_graph

from conftest import bone_path


def voxel_mesh(cells):
    """Closed surface of a union of unit voxels (integer (x, y, z) cells), outward normals."""
    cells = {tuple(c) for c in cells}
    verts: dict = {}
    faces = []

    def vid(p):
        return verts.setdefault(p, len(verts))

    for (x, y, z) in cells:
        for axis in range(3):
            for side in (0, 1):
                nb = [x, y, z]
                nb[axis] += 1 if side else -1
                if tuple(nb) in cells:
                    continue
                # the square of the voxel's face, counter-clockwise seen from outside
                u, v = (axis + 1) % 3, (axis + 2) % 3
                corners = []
                for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                    p = [x, y, z]
                    p[axis] += side
                    p[u] += du
                    p[v] += dv
                    corners.append(vid(tuple(p)))
                if not side:
                    corners = corners[::-1]
                a, b, c, d = corners
                faces += [(a, b, c), (a, c, d)]
    V = np.zeros((len(verts), 3))
    for p, i in verts.items():
        V[i] = p
    return wrapsim.Surface(V, np.array(faces), name="voxels")


def winding_number(V, F, x):
    """Generalized winding number of the closed mesh at points x (van Oosterom & Strackee 1983)."""
    x = np.atleast_2d(x)
    T = V[F][None] - x[:, None, None, :]                       # (p, m, 3, 3)
    a, b, c = T[:, :, 0], T[:, :, 1], T[:, :, 2]
    la, lb, lc = (np.linalg.norm(t, axis=-1) for t in (a, b, c))
    det = np.einsum("pmi,pmi->pm", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("pmi,pmi->pm", a, b) * lc + np.einsum("pmi,pmi->pm", b, c) * la
           + np.einsum("pmi,pmi->pm", c, a) * lb)
    return np.arctan2(det, den).sum(axis=1) / (2 * np.pi)


def free_moves(surface, cand):
    """The straight pieces of a candidate that are not on the surface, as (a, b) pairs."""
    pts = cand.points
    tri = surface.vertices[surface.faces]
    from wrapsim.mesh.locate import closest_on_triangles

    out = []
    for a, b in zip(pts[:-1], pts[1:]):
        mid = 0.5 * (a + b)
        _, _, d2 = closest_on_triangles(mid, tri[:, 0], tri[:, 1], tri[:, 2])
        if np.sqrt(d2.min()) > 1e-12 * surface.length_scale:
            out.append((a, b))
    return out


def assert_outside(surface, cand, depth_rtol=1e-3):
    """Every free move's interior samples are outside (winding number < 1/2), or within a tiny
    depth of the surface (a segment tangent to a face)."""
    for a, b in free_moves(surface, cand):
        t = np.linspace(0.02, 0.98, 25)[:, None]
        x = a + t * (b - a)
        w = winding_number(surface.vertices, surface.faces, x)
        inside = w > 0.5
        if inside.any():
            depth = [-surface.signed_distance(p) for p in x[inside]]
            assert max(depth) <= depth_rtol * surface.mean_edge_length, (a, b, max(depth))


@pytest.fixture(scope="module")
def cube():
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    return wrapsim.Surface(np.asarray(box.vertices), np.asarray(box.faces), name="cube")


def test_cube_over_an_edge(cube):
    # O in front of face y = -0.5, I above face z = +0.5: the segment O-I cuts the corner, the
    # cable bends over the edge y = -0.5, z = +0.5 at its midpoint (a Steiner point of the graph).
    O, I = np.array([0.0, -0.75, 0.0]), np.array([0.0, 0.0, 0.75])
    g = visibility_graph(cube.vertices, cube.faces)
    cands = cable_candidates(g, O, I)
    best = cands[0]
    assert_allclose(best.length, 2 * np.hypot(0.25, 0.5), rtol=1e-12)
    assert len(best.contacts) == 1
    (entry, exit_), = best.contacts
    assert entry[0] == exit_[0]
    assert_allclose(cube.point_xyz(*entry), [0.0, -0.5, 0.5], atol=1e-15)
    for c in cands:
        assert c.length >= np.linalg.norm(O - I)
        assert_outside(cube, c)


def test_no_contact_is_the_segment(cube):
    O, I = np.array([2.0, 0.0, 0.0]), np.array([0.0, 2.0, 0.0])
    (c,) = cable_candidates(visibility_graph(cube.vertices, cube.faces), O, I)
    assert c.contacts == () and c.length == np.linalg.norm(O - I)


def sphere_length(r, O, I):
    """Shortest path from O to I around a ball of radius r at the origin (tangent, arc, tangent)."""
    dO, dI = np.linalg.norm(O), np.linalg.norm(I)
    theta = np.arccos(O @ I / (dO * dI))
    arc = theta - np.arccos(r / dO) - np.arccos(r / dI)
    if arc <= 0:
        return np.linalg.norm(O - I)
    return np.sqrt(dO**2 - r**2) + np.sqrt(dI**2 - r**2) + r * arc


def test_sphere_against_the_analytic_path():
    s = wrapsim.load_surface("sphere-642")
    g = visibility_graph(s.vertices, s.faces)
    # the mesh holds the ball of radius r_in (its faces' smallest distance from the centre) and is
    # held by the unit ball: any path outside it is at least sphere_length(r_in), and the graph's
    # path should be close to sphere_length(1).
    r_in = float(np.min(np.einsum("ij,ij->i", s.face_normals, s.vertices[s.faces[:, 0]])))
    rng = np.random.default_rng(11)
    for _ in range(10):
        u, v = rng.normal(size=(2, 3))
        O = 1.5 * u / np.linalg.norm(u)
        I = 2.5 * v / np.linalg.norm(v)
        cands = cable_candidates(g, O, I)
        assert cands, (O, I)
        lower = sphere_length(r_in, O, I)
        assert cands[0].length >= lower
        # Steiner graph on a 642-vertex sphere: within 1 % of the smooth sphere's path
        assert cands[0].length <= 1.01 * sphere_length(1.0, O, I)
        for c in cands:
            assert c.length >= lower
            assert_outside(s, c)


def test_u_shape_touches_twice():
    # A U in the xy plane (arms x in [0,1] and [2,3], y in [0,3]; base y in [0,1]), 4 deep in z.
    cells = [(x, y, z) for z in range(4) for x in range(3) for y in range(3) if not (x == 1 and y >= 1)]
    s = voxel_mesh(cells)
    O, I = np.array([-1.0, 2.0, 2.0]), np.array([4.0, 2.0, 2.0])
    cands = cable_candidates(visibility_graph(s.vertices, s.faces), O, I)
    best = cands[0]
    # over the two arms' tops: sqrt 2 + 1 + 1 (free, over the gap) + 1 + sqrt 2
    assert_allclose(best.length, 3 + 2 * np.sqrt(2), rtol=1e-12)
    assert len(best.contacts) == 2
    ends = [[s.point_xyz(*p) for p in seg] for seg in best.contacts]
    assert_allclose(ends, [[[0, 3, 2], [1, 3, 2]], [[2, 3, 2], [3, 3, 2]]], atol=1e-12)
    # an alternative goes under the base (sqrt 5 + 3 + sqrt 5 = 7.47, within 25 % of 5.83? no)
    for c in cands:
        assert c.length >= np.linalg.norm(O - I)
        assert_outside(s, c)


BONES = ["femur_r", "pelvis_rv", "humerus_rv", "tibia_r"]


@pytest.fixture(scope="module", params=BONES)
def bone_graph(request):
    s = wrapsim.load_surface(bone_path(request.param))
    return s, visibility_graph(s.vertices, s.faces)


def muscle_endpoints(surface, rng):
    """O and I 0.5-4 cm off the surface, above random surface points."""
    f = rng.integers(0, surface.n_faces, 2)
    b = rng.dirichlet(np.ones(3), 2)
    x = np.einsum("ij,ijk->ik", b, surface.vertices[surface.faces[f]])
    return x + rng.uniform(0.005, 0.04, (2, 1)) * surface.face_normals[f]


def test_bone_candidates_are_valid_paths(bone_graph):
    s, g = bone_graph
    rng = np.random.default_rng(5)
    n_contact = 0
    for _ in range(12):
        O, I = muscle_endpoints(s, rng)
        if s.signed_distance(O) <= 0 or s.signed_distance(I) <= 0:
            continue
        cands = cable_candidates(g, O, I)
        assert cands
        assert all(a.length <= b.length for a, b in zip(cands, cands[1:]))
        for c in cands:
            assert c.length >= np.linalg.norm(O - I)
            assert_allclose(c.points[0], O) and assert_allclose(c.points[-1], I)
            assert_allclose(c.length, np.linalg.norm(np.diff(c.points, axis=0), axis=1).sum(), rtol=1e-12)
            assert_outside(s, c)
            for (fe, be), (fx, bx) in c.contacts:
                assert 0 <= fe < s.n_faces and 0 <= fx < s.n_faces
                assert_allclose([be.sum(), bx.sum()], 1.0) and be.min() >= 0 and bx.min() >= 0
            n_contact += bool(c.contacts)
    assert n_contact > 0


def test_segments_clear_against_winding_numbers(cube):
    rng = np.random.default_rng(2)
    A, B = rng.uniform(-1, 1, (2, 200, 3))
    V, F = np.array(cube.vertices), np.array(cube.faces)
    tri = V[F]
    cen = tri.mean(1)
    rad = np.linalg.norm(tri - cen[:, None], axis=2).max(1)
    clear = segments_clear(V, F, cen, rad, A, B)
    # a segment between two points outside the (convex) cube touches it iff some point of it is
    # inside: sample densely (the convex cube makes "inside" |x|_inf < 0.5)
    t = np.linspace(0, 1, 2001)[None, :, None]
    x = A[:, None] + t * (B - A)[:, None]
    inside = (np.abs(x).max(axis=2) < 0.5).any(axis=1)
    outside_ends = (np.abs(A).max(1) > 0.5) & (np.abs(B).max(1) > 0.5)
    sel = outside_ends
    assert sel.sum() > 50
    assert np.all(clear[sel] == ~inside[sel])
    assert not clear[~outside_ends].any()  # an end inside: the segment crosses the surface


def test_bad_inputs(cube):
    g = visibility_graph(cube.vertices, cube.faces)
    with pytest.raises(InputError, match=r"O must have shape \(3,\)"):
        cable_candidates(g, [0, 0], [1, 1, 1])
    with pytest.raises(InputError, match="I must be finite"):
        cable_candidates(g, [2, 0, 0], [np.nan, 1, 1])
    with pytest.raises(InputError, match="count must be a positive integer; got 0"):
        cable_candidates(g, [2, 0, 0], [-2, 0, 0], count=0)
    with pytest.raises(InputError, match="graph must be a VisibilityGraph"):
        cable_candidates(cube, [2, 0, 0], [-2, 0, 0])
    with pytest.raises(InputError, match="edge_points must be a positive integer; got -1"):
        visibility_graph(cube.vertices, cube.faces, edge_points=-1)
    with pytest.raises(InputError, match="closed edge-manifold"):
        visibility_graph(cube.vertices, cube.faces[:-1])
    with pytest.raises(InputError, match="faces must have shape"):
        visibility_graph(cube.vertices, cube.faces[:, :2])


def test_grazing_cables_stay_grazing(bone_graph):
    # A 10 cm segment tangent to the bone at a random point, lowered by 0.1 h into it and nowhere
    # deeper than 0.2 h: the shortest cable barely bends over the bone.  Going the long way round a
    # bone of radius r would add about pi r (> 30 % here).  The graph's path zigzags through Steiner
    # points h / 4 apart (7 mm on the tibia, h = 2.9 cm): measured up to 8.5 % over |O - I| there,
    # under 1 % on the finer bones; it must stay under 10 %.
    s, g = bone_graph
    rng = np.random.default_rng(9)
    done = 0
    while done < 8:
        f = int(rng.integers(0, s.n_faces))
        x = rng.dirichlet(np.ones(3)) @ s.vertices[s.faces[f]]
        n = s.face_normals[f]
        t = np.cross(n, rng.normal(size=3))
        t /= np.linalg.norm(t)
        O, I = x - 0.1 * s.mean_edge_length * n - 0.05 * t, x - 0.1 * s.mean_edge_length * n + 0.05 * t
        if s.signed_distance(O) <= 1e-3 or s.signed_distance(I) <= 1e-3:
            continue
        # grazing: the segment dips nowhere deeper than 0.2 h into the bone
        depth = -min(s.signed_distance(p) for p in np.linspace(O, I, 41))
        if not 0 < depth <= 0.2 * s.mean_edge_length:
            continue
        done += 1
        best = cable_candidates(g, O, I)[0]
        assert np.linalg.norm(O - I) <= best.length <= 1.10 * np.linalg.norm(O - I)
        assert_outside(s, best)


def test_inside_against_winding_numbers():
    from wrapsim.wrap.global_stage import inside

    cells = [(x, y, z) for z in range(2) for x in range(3) for y in range(3) if not (x == 1 and y >= 1)]
    s = voxel_mesh(cells)
    rng = np.random.default_rng(8)
    X = rng.uniform(-0.5, 3.5, (300, 3)) * [1, 1, 0.7]
    w = winding_number(s.vertices, s.faces, X)
    assert np.all(inside(np.array(s.vertices), np.array(s.faces), X) == (w > 0.5))
    assert 30 < np.sum(w > 0.5) < 270


# --- polish: the graph path pulled taut along its edges -----------------------------------------
def test_polish_reaches_the_shortest_bend_over_a_cube_edge(cube):
    # The cable bends over the edge y = -0.5, z = +0.5 at x = -0.05 (the unfolded straight line; both
    # endpoints are sqrt(0.3125) from the edge's line), not at a Steiner point (x = -0.25, 0, 0.25).
    O, I = np.array([0.1, -0.75, 0.0]), np.array([-0.2, 0.0, 0.75])
    g = visibility_graph(cube.vertices, cube.faces)
    best = cable_candidates(g, O, I, count=1)[0]
    taut = polish(g, O, I, best)
    exact = np.sqrt(0.3 ** 2 + 4 * 0.3125)
    assert best.length > exact * (1 + 1e-3)  # the graph's own path zigzags through a Steiner point
    assert_allclose(taut.length, exact, rtol=1e-7)
    (entry, exit_), = taut.contacts
    assert_allclose(cube.point_xyz(*entry), [-0.05, -0.5, 0.5], atol=1e-5)
    assert_allclose(taut.points[[0, -1]], [O, I])
    assert_outside(cube, taut)


def test_polished_bone_candidates_are_shorter_valid_paths(bone_graph):
    s, g = bone_graph
    rng = np.random.default_rng(11)
    polished = 0
    for _ in range(10):
        O, I = muscle_endpoints(s, rng)
        if s.signed_distance(O) <= 0 or s.signed_distance(I) <= 0:
            continue
        for c in cable_candidates(g, O, I, count=2):
            p = polish(g, O, I, c)
            assert p.length <= c.length * (1 + 1e-12)
            assert p.length >= np.linalg.norm(O - I) * (1 - 1e-12)
            assert_allclose(p.length, max(np.linalg.norm(np.diff(p.points, axis=0), axis=1).sum(),
                                          np.linalg.norm(O - I)), rtol=1e-12)
            assert_outside(s, p)
            for (fe, be), (fx, bx) in p.contacts:
                assert_allclose([be.sum(), bx.sum()], 1.0) and be.min() >= 0 and bx.min() >= 0
            polished += p.length < c.length * (1 - 1e-9)
    assert polished > 0


def test_polish_leaves_a_path_without_contact(cube):
    O, I = np.array([2.0, 0.0, 0.0]), np.array([0.0, 2.0, 0.0])
    g = visibility_graph(cube.vertices, cube.faces)
    (c,) = cable_candidates(g, O, I)
    assert polish(g, O, I, c) is c


def test_cold_solve_over_a_non_convex_block_is_the_shortest(tmp_path):
    """An L-shaped block of three voxels (non-convex): the cable from in front of the side y = 0 to
    above the top z = 1 bends over the edge (x, 0, 1); its length is the 1-D minimum over x, found
    here by scipy (independent of the solver).  The cold solve is ok, valid and no longer than that
    (it may be shorter: Newton's path is tangent to the interpolated normals, which round the 90
    degree edges, and may cut the edge within the sagitta allowance)."""
    from scipy.optimize import minimize_scalar

    from invariants import violations

    s = voxel_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    assert not s.is_convex
    O, I = np.array([0.3, -0.5, 0.5]), np.array([1.4, 0.5, 1.25])
    bend = minimize_scalar(lambda x: np.linalg.norm(O - [x, 0, 1]) + np.linalg.norm([x, 0, 1] - I),
                           bounds=(0.0, 2.0), method="bounded", options={"xatol": 1e-12})
    r = wrapsim.wrap(s, O, I)
    assert r.status.ok, r.failure
    assert violations(r, s) == []
    assert r.length <= bend.fun * (1 + 2e-3)  # defaults.COLD_TAUT_RTOL: Newton's path may be this much longer
    assert r.length >= np.linalg.norm(I - O)
