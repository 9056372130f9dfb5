"""The contact model's kernel (wrapsim.wrap.contact_model): its Jacobian against central finite
differences of its residual on many random evaluations, its frames and lengths against the
exact sphere, the two distance-table modes, and the kernel's single compiled signature."""

import numpy as np
import pytest

import wrapsim
from finite_differences import fd_jacobian
from wrapsim.wrap.contact_model import OUT_F, OUT_J, OUT_SIDES, OUT_WEIGHT, ContactModel, contact_ends, contact_kernel
from wrapsim.wrap.walker import SurfaceWalker


def _model(surface):
    return ContactModel(surface, SurfaceWalker(surface))


def _random_cases(surface, rng, count):
    """(P, Q, O, I): far pairs, neighbouring faces (the chord blend) and one face (no heat at all)."""
    centre, R = surface.vertices.mean(axis=0), surface.length_scale
    for k in range(count):
        fP = int(rng.integers(surface.n_faces))
        fQ = (int(surface.face_adjacency[fP, rng.integers(3)]) if k % 4 == 0 else fP if k % 4 == 1
              else int(rng.integers(surface.n_faces)))
        P, Q = (fP, rng.dirichlet([3, 3, 3])), (fQ, rng.dirichlet([3, 3, 3]))
        yield P, Q, centre + 3 * R * rng.normal(size=3), centre + 3 * R * rng.normal(size=3)


@pytest.mark.parametrize("name", ["ellipsoid", "sphere-642", "femur"])
def test_jacobian_matches_finite_differences_on_random_evaluations(name, request):
    surface = request.getfixturevalue("femur") if name == "femur" else wrapsim.load_surface(name)
    model = _model(surface)
    rng = np.random.default_rng(11)
    eps = 1e-6 * surface.mean_edge_length
    weights, checked = [], 0
    for P, Q, O, I in _random_cases(surface, rng, 60):
        ev = model.evaluate(P, Q, O, I)
        weights.append(ev.heat_weight)
        fd = fd_jacobian(model, P, Q, O, I, ev, eps)
        scale = max(1.0, np.abs(ev.J).max())
        # A walk that crosses an edge changes the interpolation's formula (a kink): skip those
        # columns, where the central difference straddles two smooth pieces.
        same_face = [model.walker.walk(*(P if c < 2 else Q), s * eps * Z)[0] == (P if c < 2 else Q)[0]
                     for c, Z in enumerate((ev.P.Zu, ev.P.Zv, ev.Q.Zu, ev.Q.Zv)) for s in (1.0, -1.0)]
        cols = [c for c in range(4) if same_face[2 * c] and same_face[2 * c + 1]]
        # Truncation O(eps^2 |f'''|) and round-off O(1e-16 / eps) with eps ~ 1e-7 of unit-scale fields.
        np.testing.assert_allclose(ev.J[:, cols], fd[:, cols], atol=2e-6 * scale, rtol=0)
        checked += len(cols)
    weights = np.array(weights)
    assert checked > 150 and (weights == 1.0).any() and (weights == 0.0).any()


def test_the_blend_with_the_chord_is_differentiated():
    s = wrapsim.load_surface("sphere-642")
    model = _model(s)
    rng = np.random.default_rng(2)
    O, I = np.array([2.5, 0.5, 0.3]), np.array([-2.5, 0.2, -0.4])
    centroids = s.vertices[s.faces].mean(axis=1)
    found = 0
    for face in rng.integers(s.n_faces, size=200):
        # 2.5 to 4.5 mean edges apart: the heat distance is inside the smoothstep, 0 < w < 1.
        gap = np.linalg.norm(centroids - centroids[face], axis=1) / s.mean_edge_length
        near = np.flatnonzero((gap > 2.5) & (gap < 4.5))
        P, Q = (int(face), rng.dirichlet([3, 3, 3])), (int(rng.choice(near)), rng.dirichlet([3, 3, 3]))
        ev = model.evaluate(P, Q, O, I)
        if not 0.0 < ev.heat_weight < 1.0:
            continue
        found += 1
        fd = fd_jacobian(model, P, Q, O, I, ev, 1e-6 * s.mean_edge_length)
        np.testing.assert_allclose(ev.J, fd, atol=2e-6 * max(1.0, np.abs(ev.J).max()), rtol=0)
        if found == 10:
            break
    assert found == 10


def test_frames_and_lengths_against_the_exact_sphere():
    s = wrapsim.load_surface("sphere-2562")
    model = _model(s)
    rng = np.random.default_rng(7)
    O, I = np.array([0.0, 0.0, 3.0]), np.array([0.0, 3.0, 0.0])
    for _ in range(40):
        fP, fQ = (int(f) for f in rng.integers(s.n_faces, size=2))
        P, Q = (fP, rng.dirichlet([3, 3, 3])), (fQ, rng.dirichlet([3, 3, 3]))
        ev = model.evaluate(P, Q, O, I)
        x, y = ev.P.x, ev.Q.x
        np.testing.assert_allclose(x, P[1] @ s.vertices[s.faces[fP]], atol=1e-15)
        u, v = x / np.linalg.norm(x), y / np.linalg.norm(y)
        angle = np.arccos(np.clip(u @ v, -1, 1))
        if angle < 0.5 or angle > np.pi - 0.3:  # short (chord blend) or nearly antipodal (no unique geodesic)
            continue
        assert ev.heat_weight == 1.0
        # The great circle: length and the tangent at P towards Q.
        assert ev.geodesic_length == pytest.approx(angle, rel=0.01)
        assert ev.linear_length == pytest.approx(angle, rel=0.01)
        t = v - (v @ u) * u
        t /= np.linalg.norm(t)
        assert np.degrees(np.arccos(np.clip(ev.P.T @ t, -1, 1))) < 3.0
        for side in (ev.P, ev.Q):
            assert side.N @ (side.x / np.linalg.norm(side.x)) > np.cos(np.radians(2.0))
            frame = np.array([side.T, side.B, side.N])
            np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-14)
            np.testing.assert_allclose(np.cross(side.T, side.N), side.B, atol=1e-15)
            n = s.face_normals[side.face]
            np.testing.assert_allclose([side.Zu @ n, side.Zv @ n], 0.0, atol=1e-15)
        D = (x - O) / np.linalg.norm(x - O)
        np.testing.assert_allclose(ev.P.D, D, atol=1e-15)
        np.testing.assert_allclose(ev.f[:2], [D @ ev.P.N, D @ ev.P.B], atol=1e-15)


def test_coincident_points_keep_a_unit_tangent_in_the_face():
    s = wrapsim.load_surface("ellipsoid")
    model = _model(s)
    P = (17, np.array([0.2, 0.3, 0.5]))
    ev = model.evaluate(P, P, np.array([2.0, 0.0, 0.0]), np.array([-2.0, 0.0, 0.0]))
    assert ev.heat_weight == 0.0 and ev.geodesic_length == 0.0
    for side in (ev.P, ev.Q):
        assert np.linalg.norm(side.T) == pytest.approx(1.0, abs=1e-15)
        assert abs(side.T @ s.face_normals[17]) < 1e-15
    assert np.all(np.isfinite(ev.f)) and np.all(np.isfinite(ev.J))


def test_row_cache_and_matrix_give_the_same_evaluations():
    matrix = wrapsim.load_surface("ellipsoid")
    rows = wrapsim.load_surface("ellipsoid", distance_mode="rows")
    assert matrix.distance_table.mode == "matrix" and rows.distance_table.mode == "rows"
    a, b = _model(matrix), _model(rows)
    rng = np.random.default_rng(5)
    for P, Q, O, I in _random_cases(matrix, rng, 12):
        ea, eb = a.evaluate(P, Q, O, I), b.evaluate(P, Q, O, I)
        # The same float32 distances either way; only their storage differs.
        np.testing.assert_array_equal(ea.f, eb.f)
        np.testing.assert_array_equal(ea.J, eb.J)
        assert ea.geodesic_length == eb.geodesic_length
    assert len(contact_kernel.signatures) == 1  # one compiled signature serves both modes


def test_jacobian_of_an_evaluation_made_without_it():
    s = wrapsim.load_surface("ellipsoid")
    model = _model(s)
    P, Q = (100, np.array([0.2, 0.3, 0.5])), (2000, np.array([0.6, 0.3, 0.1]))
    O, I = np.array([2.5, 0.5, 0.3]), np.array([-2.5, 0.2, -0.4])
    plain = model.evaluate(P, Q, O, I, jacobian=False)
    full = model.evaluate(P, Q, O, I)
    assert plain.J is None
    np.testing.assert_array_equal(model.jacobian(plain), full.J)
    np.testing.assert_array_equal(plain.f, full.f)
    with pytest.raises(ValueError, match="read-only"):  # the sides are views of one output buffer
        full.P.T[0] = 1.0


def test_new_endpoints_cost_only_the_terms_that_depend_on_them():
    """``contact_ends`` turns an evaluation for some endpoints into the one for others (same P, Q):
    the numbers of a whole evaluation there, bit for bit, whether the tangents come from the heat
    field, the chord or a blend of both."""
    s = wrapsim.load_surface("ellipsoid")
    model = _model(s)
    dist, row_of = model.matrix_rows()
    rng = np.random.default_rng(8)
    weights = set()
    for P, Q, O, I in _random_cases(s, rng, 24):
        O2, I2 = O + rng.normal(size=3), I + rng.normal(size=3)
        out = model._run((P[0], Q[0]), np.concatenate((P[1], Q[1], O, I)), False)
        moved = np.concatenate((P[1], Q[1], O2, I2))
        contact_ends(moved, out)
        whole = model._run((P[0], Q[0]), moved, False)
        np.testing.assert_array_equal(out[OUT_F:OUT_J], whole[OUT_F:OUT_J])
        np.testing.assert_array_equal(out[OUT_SIDES:], whole[OUT_SIDES:])
        weights.add(float(whole[OUT_WEIGHT]))
        assert np.any(out[OUT_F:OUT_J] != model._run((P[0], Q[0]), np.concatenate((P[1], Q[1], O, I)), False)[OUT_F:OUT_J])
    assert 0.0 in weights and 1.0 in weights
