"""The checkers checked: hand-computed cases on a unit cube, a tetrahedron and a sphere, and bad inputs."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import minimize

import wrapsim
from wrapsim import ContactPoint, ContactSegment, Status, WrapResult

from invariants import (EllipsoidModel, contact_jumps, warm_motion, MeshModel, SteinerBound, circumscribed_mesh, exact_geodesic,
                        largest_jump, lipschitz_violations, motion_direction, motion_endpoints, muscle_cases,
                        rate_errors, shell_cases, shortest_allowance, violations)
from invariants.geometry import (TriangleSet, polyline_length, segment_crossings, segments_blocked,
                                 triangle_distance, winding_number)

MESHES = Path(__file__).resolve().parents[1] / "data" / "meshes"


def cube(size: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The cube [0, size]^3 as 12 outward-oriented triangles."""
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float) * size
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    F = []
    for a, b, c, d in quads:
        F += [(a, b, c), (a, c, d)]
    F = np.array(F)
    # orient outwards: each face normal points away from the centre
    T = V[F]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    flip = np.einsum("ij,ij->i", n, T.mean(axis=1) - 0.5 * size) < 0
    F[flip] = F[flip][:, ::-1]
    return V, F


def tetrahedron() -> tuple[np.ndarray, np.ndarray]:
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return V, F


@pytest.fixture(scope="module")
def unit_cube() -> MeshModel:
    return MeshModel(*cube())


def point(xyz, normal, tangent, face=None, bary=None) -> ContactPoint:
    return ContactPoint(np.asarray(xyz, float), np.asarray(normal, float), np.asarray(tangent, float), face, bary)


def face_and_bary(model: MeshModel, x) -> tuple[int, np.ndarray]:
    """The face of a hand-made mesh holding x, and x's barycentric coordinates (test helper)."""
    x = np.asarray(x, float)
    best = None
    for f, (A, B, C) in enumerate(model.T):
        M = np.column_stack([B - A, C - A])
        uv, *_ = np.linalg.lstsq(M, x - A, rcond=None)
        bary = np.array([1 - uv.sum(), *uv])
        off = np.linalg.norm(bary @ model.T[f] - x)
        score = min(bary.min(), 0) - off
        if best is None or score > best[0]:
            best = (score, f, bary)
    return best[1], best[2]


def over_the_top(model: MeshModel, geodesic=None, entry=None, **kw) -> WrapResult:
    """The shortest cable from (-0.5, .5, .5) to (1.5, .5, .5) over the unit cube: length 1 + sqrt 2."""
    O, I = np.array([-0.5, 0.5, 0.5]), np.array([1.5, 0.5, 0.5])
    P = np.array([0.0, 0.5, 1.0]) if entry is None else np.asarray(entry, float)
    Q = np.array([1.0, 0.5, 1.0])
    fp, bp = face_and_bary(model, P)
    fq, bq = face_and_bary(model, Q)
    g = float(np.linalg.norm(Q - P)) if geodesic is None else geodesic
    seg = ContactSegment(0, point(P, (0, 0, 1), (1, 0, 0), fp, bp), point(Q, (0, 0, 1), (-1, 0, 0), fq, bq), g)
    length = kw.pop("length", np.linalg.norm(P - O) + g + np.linalg.norm(I - Q))
    return WrapResult(O, I, Status.CONVERGED, (seg,), length, np.zeros(4), 3, True, **kw)


# --- geometry --------------------------------------------------------------------------------
def test_winding_number_cube_and_tetrahedron():
    for V, F in (cube(), tetrahedron()):
        T = V[F]
        inside = V.mean(axis=0)[None] * 0.9 + 0.01
        outside = np.array([[2.0, 0.3, 0.2], [-1, -1, -1], [0.5, 0.5, 5.0]])
        assert_allclose(winding_number(inside, T), 1.0, atol=1e-12)
        assert_allclose(winding_number(outside, T), 0.0, atol=1e-12)
        assert_allclose(winding_number(inside, V[F[:, ::-1]]), -1.0, atol=1e-12)  # reversed orientation


def test_triangle_distance_hand_values_and_pruned_version_agree():
    T = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], dtype=float)
    pts = np.array([[0.2, 0.2, 0.3],  # above the interior: the height
                    [2.0, 0.0, 0.0],  # beyond corner 1 along x: 1
                    [0.5, 0.5, 0.0] + np.array([1, 1, 0]) / np.sqrt(2) * 0.5,  # beyond the hypotenuse: 0.5
                    [-1.0, -1.0, 1.0]])  # beyond corner 0: sqrt 3
    assert_allclose(triangle_distance(pts, T), [0.3, 1.0, 0.5, math.sqrt(3)], atol=1e-12)
    V, F = cube()
    rng = np.random.default_rng(1)
    P = rng.uniform(-1, 2, size=(300, 3))
    d_brute, f_brute = triangle_distance(P, V[F], return_face=True)
    d_fast, f_fast = TriangleSet(V[F]).distance(P, return_face=True)
    assert_allclose(d_fast, d_brute, atol=1e-12)
    assert_allclose([triangle_distance(p[None], V[F][[f]])[0] for p, f in zip(P, f_fast)], d_brute, atol=1e-12)
    # a point inside the cube: its distance is to the nearest face
    assert_allclose(TriangleSet(V[F]).distance([[0.3, 0.5, 0.6]]), [0.3], atol=1e-12)


def test_segment_crossings_and_blocking_on_the_cube():
    V, F = cube()
    T = V[F]
    t = segment_crossings([-1, 0.3, 0.4], [2, 0.3, 0.4], T)
    assert_allclose(t, [1 / 3, 2 / 3], atol=1e-12)
    assert len(segment_crossings([-1, 2, 0.4], [2, 2, 0.4], T)) == 0
    ends = np.array([[2, 0.3, 0.4], [2, 3.0, 0.4], [0.0, 0.3, 0.4]])
    starts = np.repeat([[-1.0, 0.3, 0.4]], 3, axis=0)
    brute = segments_blocked(starts, ends, T, 1 - 1e-9)
    fast = TriangleSet(T).blocked_from(starts[0], ends, 1 - 1e-9)
    assert brute.tolist() == fast.tolist() == [True, False, False]  # the last one arrives at a face


def test_polyline_length():
    assert polyline_length([[0, 0, 0], [3, 4, 0], [3, 4, 12]]) == pytest.approx(17.0)
    assert polyline_length([[1, 2, 3]]) == 0.0


# --- obstacle models ---------------------------------------------------------------------------
def test_mesh_model_rejects_bad_meshes():
    V, F = cube()
    with pytest.raises(ValueError, match="vertices"):
        MeshModel(V[:, :2], F)
    with pytest.raises(ValueError, match="vertices"):
        MeshModel(np.where(V == 1, np.nan, V), F)
    with pytest.raises(ValueError, match="faces must have shape"):
        MeshModel(V, F[:, :2])
    with pytest.raises(ValueError, match="integers"):
        MeshModel(V, F.astype(float))
    with pytest.raises(ValueError, match="indices"):
        MeshModel(V, F + 1)
    with pytest.raises(ValueError, match="closed"):
        MeshModel(V, F[1:])


def test_segment_depth_cube(unit_cube):
    depth, excess = unit_cube.segment_depth([-1, 0.5, 0.5], [2, 0.5, 0.5])
    assert depth == pytest.approx(0.5, abs=unit_cube.mean_edge * 0.01)  # deepest at the centre
    assert excess > 0
    depth, excess = unit_cube.segment_depth([-1, 1.5, 0.5], [2, 1.5, 0.5])  # misses the cube
    assert depth == 0 and excess < 0
    depth, excess = unit_cube.segment_depth([-1, 0.5, 1.0], [2, 0.5, 1.0])  # along the top face
    assert excess < 0
    # skimming 1 cm under the top face: caught with a 5 mm tolerance, not with the default (0.1 h)
    skim = ([-1, 0.5, 0.99], [2, 0.5, 0.99])
    assert unit_cube.segment_depth(*skim)[0] == pytest.approx(0.01, abs=1e-3)
    assert MeshModel(*cube(), inside_tol=0.005).segment_depth(*skim)[1] > 0
    assert unit_cube.segment_depth(*skim)[1] < 0
    # a segment ending on the surface from outside is not inside
    assert unit_cube.segment_depth([-1, 0.5, 0.5], [0, 0.5, 0.5])[1] < 0


def test_inside_tolerance_follows_the_sagitta_rule(unit_cube):
    # every cube edge turns by 90 degrees or 0 (diagonals): the largest sagitta is l (pi/2) / 8
    assert unit_cube.edge_sagitta.max() == pytest.approx(1.0 * (math.pi / 2) / 8)
    tol = unit_cube.inside_tol([[0.5, 0.5, 0.9]])
    assert tol[0] == pytest.approx(max(0.1 * unit_cube.mean_edge, 1.5 * math.pi / 16))


def test_ellipsoid_model():
    m = EllipsoidModel((1.0, 1.0, 1.0))
    assert m.segment_depth([-2, 0, 0], [2, 0, 0])[0] == pytest.approx(1.0)
    assert m.segment_depth([-2, 1, 0], [2, 1, 0])[1] < 0  # tangent
    assert m.segment_depth([-2, 0.999, 0], [2, 0.999, 0])[1] > 0
    e = EllipsoidModel((2.0, 1.0, 0.5), centre=(1, 2, 3))
    assert_allclose(e.rho([[3.0, 2, 3], [1, 2, 3.5], [1, 2, 3]]), [1, 1, 0], atol=1e-12)
    with pytest.raises(ValueError, match="radii"):
        EllipsoidModel((1.0, -1.0, 1.0))


def test_circumscribed_mesh_lies_outside_the_ellipsoid():
    surface = wrapsim.load_surface("ellipsoid")
    radii = np.array(wrapsim.ELLIPSOID_RADII)
    outer = circumscribed_mesh(surface.vertices, surface.faces, radii)
    rng = np.random.default_rng(0)
    bary = rng.dirichlet((1, 1, 1), size=(len(outer.F),))
    samples = np.einsum("fi,fij->fj", bary, outer.T)
    rho = np.linalg.norm(samples / radii, axis=1)
    assert rho.min() >= 1.0 - 1e-12
    assert rho.max() < 1.01  # and only just outside


# --- result validity ------------------------------------------------------------------------------
def test_a_correct_cable_over_the_cube_is_valid(unit_cube):
    r = over_the_top(unit_cube)
    assert r.length == pytest.approx(1 + math.sqrt(2))
    assert violations(r, unit_cube, check_polylines=False) == []


def kinds(result, model, **kw):
    return {v.kind for v in violations(result, model, check_polylines=False, **kw)}


def test_bad_results_are_caught(unit_cube):
    assert kinds(over_the_top(unit_cube, geodesic=0.9, length=1 + math.sqrt(2) - 0.1), unit_cube) == {
        "geodesic_below_chord"}
    assert kinds(over_the_top(unit_cube, length=3.0), unit_cube) == {"length_sum"}
    # entry 40 cm above the top face (the surface tolerance is 1.5 sagittas of a 90-degree edge, 29 cm here)
    assert "contact_off_surface" in kinds(over_the_top(unit_cube, entry=(0.0, 0.5, 1.4)), unit_cube)
    # the straight segment through the cube reported as a free path
    O, I = np.array([-0.5, 0.5, 0.5]), np.array([1.5, 0.5, 0.5])
    through = WrapResult(O, I, Status.NO_CONTACT, (), 2.0, np.zeros(0), 0, True)
    assert kinds(through, unit_cube) == {"free_inside"}
    # shorter than |O - I| (and so inconsistent) as the pelvis case of issue 9
    short = over_the_top(unit_cube, geodesic=0.0, length=1.9)
    assert {"below_straight", "geodesic_below_chord", "length_sum"} <= kinds(short, unit_cube)
    # an endpoint inside
    inside = WrapResult(np.array([0.5, 0.5, 0.5]), I, Status.NO_CONTACT, (), 1.0, np.zeros(0), 0, True)
    assert "endpoint_inside" in kinds(inside, unit_cube)
    # a failed result with a length (WrapResult forbids it; a stand-in shows the check works)
    failed = SimpleNamespace(status=Status.NEWTON_FAILED, length=1.5, segments=())
    assert kinds(failed, unit_cube) == {"failed_with_length"}
    real_failed = WrapResult(O, I, Status.NEWTON_FAILED, (), 1.5, np.zeros(0), 40, False)
    assert violations(real_failed, unit_cube) == []


class DrawnCube:
    """A stand-in obstacle: the unit cube's data and a fixed drawn geodesic."""

    def __init__(self, line):
        self.vertices, self.faces = cube()
        self.line = np.asarray(line, float)

    def geodesic_polyline(self, segment, n):
        return self.line


def test_drawn_geodesics_are_checked():
    P, Q = [0.0, 0.5, 1.0], [1.0, 0.5, 1.0]
    good = DrawnCube(np.linspace(P, Q, 9))
    r = over_the_top(MeshModel(good.vertices, good.faces))
    assert violations(r, good) == []
    bump = np.linspace(P, Q, 9)
    bump[4, 2] += 0.4  # 40 cm above the top face: 64 % longer
    assert {v.kind for v in violations(r, DrawnCube(bump))} == {"polyline_off_surface", "polyline_length"}
    assert {v.kind for v in violations(r, DrawnCube(np.linspace(P, [0.6, 0.5, 1.0], 9)))} == {
        "polyline_ends", "polyline_length"}


# --- Steiner bound ------------------------------------------------------------------------------
def over_one_edge(O, I) -> float:
    """Shortest path from O (in front, y < 0) to I (above, z > 1) over the cube edge y = 0, z = 1."""
    f = lambda x: np.linalg.norm(O - [x[0], 0, 1]) + np.linalg.norm(I - [x[0], 0, 1])  # noqa: E731
    return float(minimize(f, [0.5], bounds=[(0, 1)]).fun)


def test_steiner_bound_equals_the_unfolded_length_within_the_spacing(unit_cube):
    bound = SteinerBound(unit_cube, per_edge=3)
    rng = np.random.default_rng(4)
    tried, first = 0, None
    while tried < 10:
        O = np.array([rng.uniform(0.2, 0.8), -rng.uniform(0.3, 1.0), rng.uniform(0.0, 0.6)])
        I = np.array([rng.uniform(0.2, 0.8), rng.uniform(0.3, 0.9), 1 + rng.uniform(0.3, 1.0)])
        if not unit_cube.crosses(O, I):
            continue
        tried += 1
        first = first if tried > 1 else (O, I)
        exact = over_one_edge(O, I)
        b = bound(O, I)
        assert exact - 1e-9 <= b.length <= exact + bound.spacing
        assert_allclose(polyline_length(b.path), b.length)
        assert_allclose(b.path[[0, -1]], [O, I])
    # the cable over the top of the cube: 1 + sqrt 2, Steiner points land on it exactly
    assert bound([-0.5, 0.5, 0.5], [1.5, 0.5, 0.5]).length == pytest.approx(1 + math.sqrt(2), abs=1e-12)
    # more Steiner points, tighter bound
    O, I = first
    gaps = [SteinerBound(unit_cube, k)(O, I).length - over_one_edge(O, I) for k in (1, 3, 7)]
    assert gaps[0] >= gaps[1] >= gaps[2] >= -1e-9


def test_steiner_bound_without_contact_and_bad_inputs(unit_cube):
    bound = SteinerBound(unit_cube)
    b = bound([-1, 2, 0], [2, 2, 1])
    assert b.free_direct and b.length == pytest.approx(math.sqrt(10))
    with pytest.raises(ValueError, match="outside"):
        bound([0.5, 0.5, 0.5], [2, 2, 2])
    with pytest.raises(ValueError, match="per_edge"):
        SteinerBound(unit_cube, per_edge=-1)
    with pytest.raises(TypeError, match="mesh"):
        SteinerBound(EllipsoidModel((1, 1, 1)))


def test_silhouette_free_moves_agree_with_all_free_moves(unit_cube):
    rng = np.random.default_rng(2)
    few, every = SteinerBound(unit_cube, 2), SteinerBound(unit_cube, 2, all_free=True)
    for _ in range(10):
        O, I = rng.normal(size=(2, 3))
        O, I = 0.5 + 1.5 * O / np.linalg.norm(O), 0.5 + 1.5 * I / np.linalg.norm(I)
        assert few(O, I).length == pytest.approx(every(O, I).length, abs=1e-12)


def test_every_bound_path_on_a_bone_stays_outside():
    femur = wrapsim.load_surface(MESHES / "femur_r.vtp")
    bound = SteinerBound(femur)
    model = bound.model
    for O, I in shell_cases(femur, 4, np.random.default_rng(5)) + muscle_cases(femur, 4, np.random.default_rng(6)):
        b = bound(O, I)
        assert np.linalg.norm(I - O) <= b.length < np.inf
        for a, c in zip(b.path[:-1], b.path[1:]):
            assert model.segment_depth(a, c)[0] < 1e-9  # on faces or outside: nowhere inside


# --- exact geodesics --------------------------------------------------------------------------
def test_exact_geodesic_on_the_cube(unit_cube):
    # top centre to the middle of the side x = 1: across the edge, 0.5 + 0.5
    a = face_and_bary(unit_cube, [0.5, 0.5, 1.0])
    b = face_and_bary(unit_cube, [1.0, 0.5, 0.5])
    length, path = exact_geodesic(unit_cube, a, b)
    assert length == pytest.approx(1.0, abs=1e-9)
    assert_allclose(path[[0, -1]], [[0.5, 0.5, 1.0], [1.0, 0.5, 0.5]], atol=1e-9)
    # from an edge point and from a corner: the unfolded distances
    c = face_and_bary(unit_cube, [0.0, 0.5, 1.0])  # on the edge x = 0 of the top face
    assert exact_geodesic(unit_cube, c, b)[0] == pytest.approx(1.5, abs=1e-9)
    corner = face_and_bary(unit_cube, [1.0, 1.0, 1.0])
    assert exact_geodesic(unit_cube, a, corner)[0] == pytest.approx(math.sqrt(0.5), abs=1e-9)
    assert exact_geodesic(unit_cube, a, a)[0] == 0.0
    # two points on one face: the straight distance
    d = face_and_bary(unit_cube, [0.9, 0.2, 1.0])
    assert exact_geodesic(unit_cube, a, d)[0] == pytest.approx(math.hypot(0.4, 0.3), abs=1e-9)


def test_exact_geodesic_is_the_shortest_where_the_edge_flip_path_is_not():
    """Two femur points (a contact segment of a random muscle-like case) where potpourri3d's
    edge-flip geodesic keeps its Dijkstra path's side of a ridge; the exact (MMP) geodesic is
    2.3 % shorter, and the reference is that one: a path on the surface between the two points."""
    import potpourri3d as pp3d

    from invariants.exact import _insert, _locate

    femur = wrapsim.load_surface(MESHES / "femur_r.vtp")
    V, F = femur.vertices, femur.faces
    P = (686, np.array([0.15289147476270848, 0.28135764781859407, 0.5657508774186975]))
    Q = (564, np.array([0.16026250705317038, 0.12387350764001501, 0.7158639853068147]))
    length, path = exact_geodesic(femur, P, Q)
    assert_allclose(path[[0, -1]], [P[1] @ V[F[P[0]]], Q[1] @ V[F[Q[0]]]], atol=1e-12)
    assert length == pytest.approx(np.linalg.norm(np.diff(path, axis=0), axis=1).sum(), rel=1e-12)
    assert MeshModel(V, F).surface_distance(path).max() < 1e-9  # on the surface
    # potpourri3d's edge flips alone, on the same refined mesh
    Vr, Fr, parent, va = _insert(V.copy(), F.copy(), np.arange(len(F)), *P)
    face, bary = _locate(Vr, Fr, parent, Q[0], Q[1] @ V[F[Q[0]]])
    Vr, Fr, parent, vb = _insert(Vr, Fr, parent, face, bary)
    flipped = pp3d.EdgeFlipGeodesicSolver(Vr, Fr).find_geodesic_path(va, vb)
    assert np.linalg.norm(np.diff(flipped, axis=0), axis=1).sum() > 1.02 * length


def test_exact_geodesic_rejects_bad_points(unit_cube):
    with pytest.raises(ValueError, match="face"):
        exact_geodesic(unit_cube, (99, [1, 0, 0]), (0, [1, 0, 0]))
    with pytest.raises(ValueError, match="bary"):
        exact_geodesic(unit_cube, (0, [0.5, 0.6, 0.2]), (1, [1, 0, 0]))
    with pytest.raises(ValueError, match="mesh contact"):
        exact_geodesic(unit_cube, point([1, 0, 0], [1, 0, 0], [0, 1, 0]), (0, [1, 0, 0]))


def test_exact_geodesic_matches_potpourri_distance_on_the_sphere():
    """On the 642-vertex sphere the edge-flip geodesic is within 0.5 % of the great-circle distance."""
    s = wrapsim.load_surface("sphere-642")
    m = MeshModel(s.vertices, s.faces)
    a, b = (0, np.array([0.2, 0.3, 0.5])), (400, np.array([0.6, 0.2, 0.2]))
    xa, xb = a[1] @ m.T[a[0]], b[1] @ m.T[b[0]]
    great = math.acos(np.clip(xa @ xb / np.linalg.norm(xa) / np.linalg.norm(xb), -1, 1))
    assert exact_geodesic(m, a, b)[0] == pytest.approx(great, rel=0.005)


# --- motions -----------------------------------------------------------------------------------
def fake_motion(lengths, steps):
    """Results along x with origins advancing by ``steps`` and the given lengths."""
    x = np.concatenate([[0.0], np.cumsum(steps)])
    return [WrapResult([xk, 0, 0], [5, 0, 0], Status.NO_CONTACT, (), L, np.zeros(0), 0, True)
            for xk, L in zip(x, lengths)]


def test_lipschitz_violations():
    ok = fake_motion([5.0, 4.99, 4.98, 4.985], [0.01, 0.01, 0.01])
    assert lipschitz_violations(ok) == []
    jumpy = fake_motion([5.0, 4.99, 4.95, 4.94], [0.01, 0.01, 0.01])  # 4 cm drop on a 1 cm step
    (j,) = lipschitz_violations(jumpy)
    assert j.step == 1 and j.dL == pytest.approx(-0.04) and j.excess == pytest.approx(0.03)
    assert largest_jump(jumpy)[0] == pytest.approx(4.0)
    # within the stated slack (2 % of the step): not a violation
    assert lipschitz_violations(fake_motion([5.0, 4.9898], [0.01])) == []
    # a failed step is skipped: its neighbours are compared over the whole displacement (2 cm)
    failed = WrapResult([0.01, 0, 0], [5, 0, 0], Status.NEWTON_FAILED, (), math.nan, np.zeros(0), 40, False)
    assert lipschitz_violations([ok[0], failed, ok[2]]) == []
    # ...so a 5 cm drop hidden behind a failure is caught over the 2 cm between the ok results
    before = WrapResult([0.01, 0, 0], [5, 0, 0], Status.NO_CONTACT, (), 4.99, np.zeros(0), 0, True)
    after = WrapResult([0.03, 0, 0], [5, 0, 0], Status.NO_CONTACT, (), 4.94, np.zeros(0), 0, True)
    (j,) = lipschitz_violations([before, failed, after])
    assert j.step == 0 and j.bound == pytest.approx(0.02) and j.dL == pytest.approx(-0.05)


def test_rate_errors_on_a_straight_cable():
    dt, v = 0.1, np.array([0.2, 0, 0])
    x = 0.02 * np.arange(5)
    results = [WrapResult([xk, 0, 0], [5, 0, 0], Status.NO_CONTACT, (), 5 - xk, np.zeros(0), 0, True) for xk in x]
    assert_allclose(rate_errors(results, dt, v), 0.0, atol=1e-12)  # dL/dt = -0.2 both ways
    assert_allclose(rate_errors(results, dt, -v), 0.4, atol=1e-12)
    with pytest.raises(ValueError, match="dt"):
        rate_errors(results, 0.0, v)


def test_cases_and_motions(unit_cube):
    rng = np.random.default_rng(3)
    for O, I in shell_cases(unit_cube, 5, rng):
        assert unit_cube.crosses(O, I) and unit_cube.depth(np.array([O, I])).max() == 0
        assert np.linalg.norm(O - 0.5) >= 1.2 * math.sqrt(0.75) - 1e-12
    for O, I in muscle_cases(unit_cube, 5, rng, offset=(0.05, 0.2)):
        d = unit_cube.surface_distance(np.array([O, I]))
        assert unit_cube.crosses(O, I) and np.all((d >= 0.025) & (d <= 0.2 + 1e-12))
    with pytest.raises(ValueError):
        shell_cases(unit_cube, 1, rng, inner=0.5)
    with pytest.raises(ValueError):
        muscle_cases(unit_cube, 1, rng, offset=(0.0, 0.1))
    r = over_the_top(unit_cube)
    assert_allclose(motion_direction(r, "tangent"), np.array([0.5, 0, 0.5]) / math.sqrt(0.5))
    assert_allclose(motion_direction(r, "normal"), [0, 0, -1])
    assert_allclose(motion_direction(r, "bitangent"), np.cross([1, 0, 0], [0, 0, 1]))
    assert_allclose(motion_direction(r, "tangent", "insertion"), np.array([-0.5, 0, 0.5]) / math.sqrt(0.5))
    with pytest.raises(ValueError, match="kind"):
        motion_direction(r, "sideways")
    with pytest.raises(ValueError, match="endpoint"):
        motion_direction(r, "normal", "middle")
    with pytest.raises(ValueError, match="contact"):
        motion_direction(WrapResult([0, 0, 0], [1, 1, 1], Status.NO_CONTACT, (), math.sqrt(3), [], 0, True), "normal")
    # the tangent motion stops before the origin comes within a quarter edge of the cube
    track = motion_endpoints(unit_cube, r, "tangent", 100, 0.01)
    assert 0 < len(track) < 100
    assert unit_cube.surface_distance(np.array([o for o, _ in track])).min() >= 0.25 * unit_cube.mean_edge
    assert all(np.array_equal(i, r.insertion) for _, i in track)


def test_shortest_allowance(unit_cube):
    r = over_the_top(unit_cube)
    assert shortest_allowance(r, 2.0) == pytest.approx(2.0 * 1.005 + 0.01 * 1.0)


def test_fast_visibility_matches_the_brute_force_test_on_a_bone():
    femur = wrapsim.load_surface(MESHES / "femur_r.vtp")
    model = MeshModel(femur.vertices, femur.faces)
    rng = np.random.default_rng(8)
    for O, _ in shell_cases(model, 3, rng):
        ends = model.V[rng.choice(len(model.V), 200, replace=False)]
        brute = segments_blocked(np.repeat(O[None], len(ends), axis=0), ends, model.T, 1 - 1e-9)
        fast = model.triangles.blocked_from(O, ends, 1 - 1e-9)
        assert fast.tolist() == brute.tolist()
        assert 0 < brute.sum() < len(ends)  # both kinds occur


def test_contact_jumps(unit_cube):
    a = over_the_top(unit_cube)
    near = over_the_top(unit_cube, entry=(0.0, 0.52, 1.0), length=a.length)
    far = over_the_top(unit_cube, entry=(0.0, 0.1, 1.0), length=a.length)
    assert contact_jumps([a, near], scale=1.0) == []
    assert contact_jumps([a, far], scale=1.0) == [0]  # 0.4 moved with the endpoints still
    assert contact_jumps([a, far], scale=1.0, floor=0.5) == []


def test_warm_motion_on_the_analytic_sphere():
    """The runner steps the origin along the motion and warm-starts; on a sphere the length is exact."""
    sphere = wrapsim.Sphere(1.0)
    O, I = np.array([-2.0, 0.1, 0.0]), np.array([2.0, 0.0, 0.1])
    first = wrapsim.wrap(sphere, O, I)
    results, seconds = warm_motion(sphere, first, "normal", 10, 0.01)
    assert len(results) == 11 and len(seconds) == 10
    for r in results:
        exact = wrapsim.sphere_wrap(np.zeros(3), 1.0, r.origin, r.insertion)
        assert r.length == pytest.approx(exact.length, rel=1e-6)
    assert_allclose(results[-1].origin, O + 0.1 * motion_direction(first, "normal"), atol=1e-12)
    assert lipschitz_violations(results) == []


def test_surface_tolerance_on_a_fine_mesh():
    """On the 642-vertex unit sphere the tolerance is the floor 0.1 h: a point 5 cm off is caught."""
    s = wrapsim.load_surface("sphere-642")
    m = MeshModel(s.vertices, s.faces)
    x = m.T[7].mean(axis=0)
    tol = m.inside_tol([x])[0]
    assert tol == pytest.approx(max(0.1 * m.mean_edge, 1.5 * m.face_sagitta[7]))
    assert 0.01 < tol < 0.02  # mean edge ~0.15, sagitta ~ h^2 / 8 ~ 0.003
    assert m.surface_distance([x + 0.05 * m.face_normals[7]])[0] == pytest.approx(0.05)
    O = x + 0.3 * m.face_normals[7]
    on = WrapResult(O, [3.0, 0, 0], Status.CONVERGED,
                    (ContactSegment(0, point(x, m.face_normals[7], [0, 1, 0], 7, [1 / 3] * 3),
                                    point(x, m.face_normals[7], [0, 1, 0], 7, [1 / 3] * 3), 0.0),),
                    0.3 + np.linalg.norm(x - [3.0, 0, 0]), np.zeros(4), 1, True)
    off = WrapResult(O, [3.0, 0, 0], Status.CONVERGED,
                     (ContactSegment(0, point(x + 0.05 * m.face_normals[7], m.face_normals[7], [0, 1, 0], 7,
                                              [1 / 3] * 3),
                                     point(x, m.face_normals[7], [0, 1, 0], 7, [1 / 3] * 3), 0.05),),
                     0.25 + 0.05 + np.linalg.norm(x - [3.0, 0, 0]), np.zeros(4), 1, True)
    assert "contact_off_surface" not in kinds(on, m)
    assert "contact_off_surface" in kinds(off, m)


def test_other_bad_inputs(unit_cube, monkeypatch):
    import invariants.cases

    with pytest.raises(TypeError, match="no independent model"):
        SteinerBound(object())
    r = over_the_top(unit_cube)
    bad_index = WrapResult(r.origin, r.insertion, r.status,
                           (ContactSegment(3, r.segments[0].entry, r.segments[0].exit, 1.0),), r.length,
                           np.zeros(4), 1, True)
    assert "bad_obstacle_index" in kinds(bad_index, unit_cube)

    class Broken(DrawnCube):
        def geodesic_polyline(self, segment, n):
            raise RuntimeError("cannot draw")

    assert {v.kind for v in violations(r, Broken([]))} == {"polyline_error"}
    assert {v.kind for v in violations(r, DrawnCube(np.zeros((1, 3))))} == {"polyline_ends"}
    monkeypatch.setattr(invariants.cases, "MAX_DRAWS", 0)
    with pytest.raises(RuntimeError, match="draws"):
        shell_cases(unit_cube, 1, np.random.default_rng(0))
    with pytest.raises(RuntimeError, match="draws"):
        muscle_cases(unit_cube, 1, np.random.default_rng(0))
