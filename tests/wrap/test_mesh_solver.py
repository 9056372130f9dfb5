"""The mesh wrapping solver: sphere ground truth, every status, warm starts, the Jacobian,
the rate formula against finite differences, options and bad input."""

import pickle

import numpy as np
import pytest

import wrapsim
from finite_differences import fd_jacobian
from wrapsim import Status
from wrapsim.analytic.closed_form import sphere_wrap
from wrapsim.wrap import solver
from wrapsim.wrap.cache import model_of
from wrapsim.wrap.chain import Contact, newton_chain
from wrapsim.wrap.cases import random_cases
from wrapsim.wrap.motions import motion_direction
from wrapsim.wrap.solver import wrap_mesh
from invariants import violations

O0 = np.array([-1.8, 0.4, 0.3])
I0 = np.array([1.9, -0.2, 0.5])


@pytest.fixture(scope="module")
def sphere():
    return wrapsim.load_surface("sphere-642")


@pytest.fixture(scope="module")
def solved(sphere):
    return wrap_mesh(sphere, O0, I0)


def test_sphere_matches_the_closed_form(sphere):
    errors = []
    for O, I in random_cases(sphere, 25, np.random.default_rng(11)):
        r = wrap_mesh(sphere, O, I)
        ref = sphere_wrap(np.zeros(3), 1.0, O, I)
        assert r.status is Status.CONVERGED and r.converged
        assert np.linalg.norm(r.residual) < 1e-8
        errors.append(abs(r.length - ref.length) / ref.length)
        # Contact points within the 642-vertex sphere's discretization (edge 0.15).
        assert np.linalg.norm(r.entry.xyz - ref.entry.xyz) < 0.06
        assert np.degrees(np.arccos(min(1.0, r.entry.tangent @ ref.entry.tangent))) < 2.0
    # The paper reports 0.47 % on this mesh; wrapsim measures 0.05 % (docs/results.md).
    assert np.mean(errors) < 1e-3


def test_result_is_consistent(solved):
    r = solved
    P, Q = r.entry, r.exit
    np.testing.assert_allclose(r.straight_lengths, [np.linalg.norm(P.xyz - O0), np.linalg.norm(I0 - Q.xyz)])
    assert r.length == pytest.approx(r.straight_lengths.sum() + r.geodesic_length, rel=1e-15)
    # Tangent continuity: D_P = T_P and D_Q = T_Q (to the residual).
    np.testing.assert_allclose(P.tangent, (P.xyz - O0) / np.linalg.norm(P.xyz - O0), atol=1e-7)
    np.testing.assert_allclose(Q.tangent, (Q.xyz - I0) / np.linalg.norm(Q.xyz - I0), atol=1e-7)
    for point in (P, Q):
        assert abs(point.tangent @ point.normal) < 1e-12
        np.testing.assert_allclose(np.linalg.norm(point.binormal), 1.0, rtol=1e-12)
        assert 0 <= point.face < 1280 and point.bary.sum() == pytest.approx(1.0)
    assert r.diagnostics["marching_converged"] and r.diagnostics["marching_iterations"] > 0
    with pytest.raises(AttributeError):
        r.length = 1.0
    with pytest.raises(ValueError):
        r.entry.xyz[0] = 0.0


def test_geodesic_points_lie_on_the_surface(sphere, solved):
    pts, = solved.geodesic_points(sphere, 40)
    np.testing.assert_allclose(pts[0], solved.entry.xyz)
    np.testing.assert_allclose(pts[-1], solved.exit.xyz)
    # Put back on a face plane near each point: off the surface by far less than an edge.
    assert np.abs([sphere.signed_distance(p) for p in pts[1:-1]]).max() < 0.01 * sphere.mean_edge_length
    polyline = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    assert polyline == pytest.approx(solved.geodesic_length, rel=0.02)
    path = solved.path_points(sphere, 10)
    np.testing.assert_allclose(path[0], O0)
    np.testing.assert_allclose(path[-1], I0)


def test_results_pickle(sphere, solved):
    blob = pickle.dumps(solved)
    assert len(blob) < 20_000  # no mesh inside: the obstacle is an argument when drawing
    clone = pickle.loads(blob)
    assert clone.length == solved.length and clone.status is Status.CONVERGED
    np.testing.assert_allclose(clone.geodesic_points(sphere, 8)[0], solved.geodesic_points(sphere, 8)[0])
    again = wrap_mesh(sphere, O0 + [0.0, 0.0, -0.01], I0, warm_start=clone)  # a pickled warm start still works
    assert again.status is Status.CONVERGED


def test_no_contact_is_the_straight_segment(sphere):
    O, I = np.array([-2.0, 1.5, 0.0]), np.array([2.0, 1.5, 0.3])
    r = wrap_mesh(sphere, O, I)
    assert r.status is Status.NO_CONTACT and not r.in_contact and r.converged
    assert r.length == np.linalg.norm(I - O) and r.geodesic_length == 0.0
    np.testing.assert_array_equal(r.straight_lengths, [np.linalg.norm(I - O)])
    vo, vi = np.array([0.1, 0.2, -0.3]), np.array([-0.4, 0.0, 0.5])
    e = (I - O) / np.linalg.norm(I - O)
    assert r.rate(vo, vi) == pytest.approx(e @ (vi - vo), rel=1e-15)
    assert r.geodesic_points(sphere) == [] and r.path_points(sphere).shape == (2, 3)


def test_coincident_endpoints(sphere):
    O = np.array([0.0, 0.0, 2.0])
    r = wrap_mesh(sphere, O, O.copy())
    assert r.status is Status.NO_CONTACT and r.length == 0.0
    # One-sided derivative of |I - O| at zero: the speed of separation.
    assert r.rate([0, 0, 1.0], [0, 3.0, 0]) == pytest.approx(np.sqrt(10.0))


@pytest.mark.parametrize("name, point, where", [
    ("origin", [0.1, 0.2, 0.0], "inside"),
    ("insertion", [0.0, 0.0, 0.5], "inside"),
])
def test_endpoint_inside_raises(sphere, name, point, where):
    args = {"origin": O0, "insertion": I0, name: np.array(point)}
    with pytest.raises(wrapsim.InputError, match=rf"{name} \[.*\] is {where} the surface 'sphere-642'"):
        wrap_mesh(sphere, args["origin"], args["insertion"])


def test_endpoint_on_the_surface_raises(sphere):
    vertex = sphere.vertices[10]
    with pytest.raises(wrapsim.InputError, match="origin .* is on the surface"):
        wrap_mesh(sphere, vertex, I0)


@pytest.mark.parametrize("value, message", [
    ([1.0, 2.0], r"origin must have shape \(3,\); got \(2,\)"),
    ([np.nan, 2.0, 3.0], "origin must be finite"),
    ([np.inf, 2.0, 3.0], "origin must be finite"),
    ([1e300, 0.0, 0.0], r"origin must lie within 1e\+09 m of the world origin"),
])
def test_bad_endpoints(sphere, value, message):
    with pytest.raises(wrapsim.InputError, match=message):
        wrap_mesh(sphere, value, I0)


@pytest.mark.parametrize("options, message", [
    ({"tol": 0.0}, "tol must be positive and finite"),
    ({"tol": np.nan}, "tol must be positive and finite"),
    ({"tol": 1e-16}, "tol too small"),
    ({"max_iterations": 0}, "max_iterations must be a positive integer"),
    ({"max_iterations": 2.5}, "max_iterations must be a positive integer"),
    ({"max_iterations": True}, "max_iterations must be a positive integer"),
    ({"marching_max_iterations": -3}, "marching_max_iterations must be a positive integer"),
    ({"marching_step": 0.0}, "marching_step must be positive and finite"),
    ({"marching_tol": np.inf}, "marching_tol must be positive and finite"),
    ({"length_interpolation": "cubic"}, "length_interpolation must be one of 'gradient', 'hermite', 'linear'"),
    ({"max_contacts": 0}, "max_contacts must be a positive integer"),
    ({"max_substeps": 1.5}, "max_substeps must be a positive integer"),
    ({"raise_on_failure": "yes"}, "raise_on_failure must be one of True, False"),
    ({"newton_tolerance": 1e-8}, r"unknown mesh solver option\(s\) \['newton_tolerance'\]"),
])
def test_bad_options(sphere, options, message):
    with pytest.raises(wrapsim.InputError, match=message):
        wrap_mesh(sphere, O0, I0, **options)


def test_hermite_is_an_alias_of_gradient(sphere, solved):
    r = wrap_mesh(sphere, O0, I0, length_interpolation="hermite")
    assert r.length == solved.length
    linear = wrap_mesh(sphere, O0, I0, length_interpolation="linear")
    assert linear.length != solved.length


def test_hint_and_bad_warm_starts(sphere, solved):
    with pytest.raises(wrapsim.InputError, match="hint is only used by analytic shapes"):
        wrap_mesh(sphere, O0, I0, hint=[0, 0, 1])
    with pytest.raises(wrapsim.InputError, match="warm_start must be a WrapResult"):
        wrap_mesh(sphere, O0, I0, warm_start=(1, 2))
    analytic = sphere_wrap(np.zeros(3), 1.0, O0, I0)
    with pytest.raises(wrapsim.InputError, match="warm_start must come from a solve on this surface"):
        wrap_mesh(sphere, O0, I0, warm_start=analytic)


def test_warm_start_skips_marching_and_converges_fast(sphere, solved):
    r = wrap_mesh(sphere, O0 + [0.0, 0.0, -0.01], I0, warm_start=solved)
    assert r.status is Status.CONVERGED and "marching_iterations" not in r.diagnostics
    assert r.iterations <= 3
    cold = wrap_mesh(sphere, O0 + [0.0, 0.0, -0.01], I0)
    assert r.length == pytest.approx(cold.length, rel=1e-9)


def test_newton_failure_falls_back_then_reports(sphere, solved, request):
    # One Newton iteration is not enough from any cold start: the global stage's taut path is the answer ...
    rescued = wrap_mesh(sphere, O0, I0, max_iterations=1)
    assert rescued.status is Status.CONVERGED and rescued.diagnostics["taut"]
    assert rescued.length == pytest.approx(wrap_mesh(sphere, O0, I0).length, rel=1e-3)
    # ... and without it the failure is reported.
    request.getfixturevalue("no_taut_fallback")
    r = wrap_mesh(sphere, O0, I0, max_iterations=1)
    assert r.status is Status.NEWTON_FAILED and not r.converged
    assert r.diagnostics["starts"] == ["marching", "silhouette", "silhouette", "silhouette", "crossing"]
    assert r.diagnostics["fallbacks"] == ["silhouette", "silhouette", "silhouette", "crossing"]
    assert len(r.diagnostics["newton_iterations"]) == 5
    # A failed result claims no path: no length that could pass for one, and it says what failed.
    assert np.isnan(r.length) and not r.in_contact and "newton_failed" in r.failure and "|f| =" in r.failure
    assert np.all(np.isfinite(r.residual))
    # From a warm start: the step, then sub-steps from the warm start's endpoints, then cold.
    far = O0 + [0.0, 0.9, 0.9]
    r = wrap_mesh(sphere, far, I0, warm_start=solved, max_iterations=1)
    assert r.status is Status.NEWTON_FAILED and r.diagnostics["fallbacks"][0] == "cold"
    assert r.diagnostics["substeps"] == 16
    assert r.warm.contacts is None  # a failed solve hands no contact points on: the caller keeps the last valid path
    with pytest.raises(wrapsim.ConvergenceError, match="status newton_failed"):
        wrap_mesh(sphere, O0, I0, max_iterations=1, raise_on_failure=True)


def test_silhouette_start_is_tangent_and_visible(sphere):
    from wrapsim.wrap.silhouette import silhouette_starts

    starts = silhouette_starts(sphere, O0, I0)
    assert 1 <= len(starts) <= 3
    (fP, bP), (fQ, bQ) = starts[0]
    P, Q = sphere.point_xyz(fP, bP), sphere.point_xyz(fQ, bQ)
    ref = sphere_wrap(np.zeros(3), 1.0, O0, I0)
    # On the silhouette edges seen from O and I, near the exact tangent points.
    assert np.linalg.norm(P - ref.entry.xyz) < 0.1 and np.linalg.norm(Q - ref.exit.xyz) < 0.1
    r = wrap_mesh(sphere, O0, I0)
    assert r.status is Status.CONVERGED


def test_marching_failure_is_init_failed(sphere, no_taut_fallback):
    r = wrap_mesh(sphere, O0, I0, marching_max_iterations=1, max_iterations=1)
    assert r.status is Status.INIT_FAILED
    assert r.diagnostics["marching_converged"] is False


def test_folded_path_is_rejected_as_invalid(sphere):
    # P at the tangent point on the far side: the geodesic to Q leaves P backwards (D_P = -T_P).
    model = model_of(sphere)
    r = wrap_mesh(sphere, O0, I0)
    ref = sphere_wrap(np.zeros(3), 1.0, O0, I0)
    n = np.cross(O0, I0)
    n /= np.linalg.norm(n)
    # Reflect the exit point through the plane of O, I and the centre's normal: the other tangent point from I.
    q_other = ref.exit.xyz - 2 * (ref.exit.xyz @ np.cross(n, I0 / np.linalg.norm(I0))) * np.cross(n, I0 / np.linalg.norm(I0))
    P = sphere.closest_point(ref.entry.xyz)
    Q = sphere.closest_point(q_other)
    out = newton_chain([model], (Contact(0, (P.face, P.bary), (Q.face, Q.bary)),), O0, I0, tol=1e-8,
                       max_iterations=100)
    ev, = out.chain.evaluations
    assert out.converged and ev.Q.D @ ev.Q.T < 0 and np.linalg.norm(ev.f) < 1e-8
    assert r.status is Status.CONVERGED  # the public solve drops the fold and finds the valid path
    assert r.entry.tangent @ (r.entry.xyz - O0) > 0 and r.exit.tangent @ (r.exit.xyz - I0) > 0


@pytest.mark.parametrize("name", ["ellipsoid", "sphere-642"])
def test_jacobian_against_full_finite_differences(name):
    s = wrapsim.load_surface(name)
    model = model_of(s)
    rng = np.random.default_rng(4)
    for _ in range(6):
        fP, fQ = rng.choice(s.n_faces, 2, replace=False)
        P = (int(fP), rng.dirichlet([2, 2, 2]))
        Q = (int(fQ), rng.dirichlet([2, 2, 2]))
        O, I = np.array([2.5, 0.5, 0.3]), np.array([-2.5, 0.2, -0.4])
        ev = model.evaluate(P, Q, O, I)
        # Central differences with eps = 1e-7 on functions of unit scale: ~1e-8 truncation and round-off.
        np.testing.assert_allclose(ev.J, fd_jacobian(model, P, Q, O, I, ev, 1e-7), atol=2e-7 * max(1, np.abs(ev.J).max()))
    # The short-geodesic blend with the chord is differentiated too: neighbouring faces.
    P = (100, np.array([0.2, 0.3, 0.5]))
    Q = (int(s.face_adjacency[100, 0]), np.array([0.6, 0.3, 0.1]))
    ev = model.evaluate(P, Q, O, I)
    assert ev.heat_weight < 1.0
    np.testing.assert_allclose(ev.J, fd_jacobian(model, P, Q, O, I, ev, 1e-7), atol=2e-7 * np.abs(ev.J).max())


@pytest.mark.parametrize("kind, bound", [("tangent", 1e-9), ("normal", 0.01), ("bitangent", 0.03)])
def test_rate_against_central_differences(kind, bound):
    """Along a 0.5 m/s motion of the origin (0.02 s steps) on the 2562-vertex sphere, the central
    difference of the length matches the analytic Scholz rate.  Tangent motion moves no contact
    point, so they agree to round-off.  Normal and bitangent motion slide P across faces; the
    discrete length then follows the interpolated tangents only to O(h**2): measured 0.5 % and
    0.9 % of the speed with the gradient-corrected length (1.3 % and 6.4 % with the paper's
    linear interpolation)."""
    s = wrapsim.load_surface("sphere-2562")
    r = wrap_mesh(s, O0, I0)
    v, dt = 0.5 * motion_direction(r, kind), 0.02
    lengths, rates = [], []
    for k in range(31):
        r = wrap_mesh(s, O0 + v * dt * k, I0, warm_start=r)
        assert r.status is Status.CONVERGED
        lengths.append(r.length)
        rates.append(r.rate(v, np.zeros(3)))
    fd = (np.array(lengths[2:]) - np.array(lengths[:-2])) / (2 * dt)
    error = np.abs(fd - np.array(rates[1:-1])) / 0.5
    assert error.max() < bound


def test_scale_covariance():
    a = wrapsim.load_surface("ellipsoid")
    b = wrapsim.load_surface("ellipsoid", scale=0.01)
    O, I = np.array([1.6, 0.9, 0.4]), np.array([-1.7, -0.3, 0.5])
    ra, rb = wrap_mesh(a, O, I), wrap_mesh(b, 0.01 * O, 0.01 * I)
    assert rb.status is Status.CONVERGED
    assert rb.length == pytest.approx(0.01 * ra.length, rel=1e-7)
    np.testing.assert_allclose(rb.entry.xyz, 0.01 * ra.entry.xyz, atol=1e-8)
    assert rb.diagnostics["marching_iterations"] == ra.diagnostics["marching_iterations"]


def test_lift_off_and_touch_down_keep_the_length_continuous(sphere):
    # Raise the origin until the segment clears the sphere, then lower it again.
    O, I = np.array([-2.0, 0.0, 0.7]), np.array([2.0, 0.0, 0.7])
    r = wrap_mesh(sphere, O, I)
    heights = np.concatenate([np.linspace(0.7, 1.2, 26), np.linspace(1.2, 0.7, 26)])
    lengths, statuses = [], []
    for z in heights:
        Oz, Iz = np.array([-2.0, 0.0, z]), np.array([2.0, 0.0, z])
        r = wrap_mesh(sphere, Oz, Iz, warm_start=r)
        assert r.status.ok
        lengths.append(r.length)
        statuses.append(r.status)
    assert Status.NO_CONTACT in statuses and statuses[0] is Status.CONVERGED and statuses[-1] is Status.CONVERGED
    # Steps of 0.02 m in height change the length by at most a few mm, with no jump at lift-off.
    assert np.abs(np.diff(lengths)).max() < 0.02


@pytest.mark.parametrize("O, I", [
    # Short contact arcs on the convex 2562-vertex ellipsoid, where the heat
    # estimate of the geodesic undercut the chord by 1.0 % and 0.6 %.
    ([0.8583, 0.1305, 0.687], [-0.4985, 0.9757, -0.6256]),
    ([0.2854, 0.2595, -1.1664], [-0.9101, 0.4939, 0.5332])])
def test_a_geodesic_is_never_shorter_than_its_chord(ellipsoid, O, I):
    r = wrap_mesh(ellipsoid, O, I)
    assert r.status.ok, r.failure
    assert len(r.segments) == 1
    s = r.segments[0]
    assert s.geodesic_length >= np.linalg.norm(s.exit.xyz - s.entry.xyz)
    assert not violations(r, [ellipsoid])


def test_a_cold_solve_no_newton_start_verifies_takes_the_taut_path():
    """sphere-162, a random case where every Newton start ends with a free piece below a face (it used to
    be reported invalid_path): the global stage's taut path is a verified cable, a little shorter than
    the circumscribed unit sphere's great-circle path (the icosphere lies inside the sphere)."""
    from invariants import violations

    s = wrapsim.load_surface("sphere-162")
    O = np.array([-1.561020048995186, -0.44788814947281597, -1.899167603737586])
    I = np.array([-0.29598654295999755, 1.2011579393588097, 1.773200077226909])
    r = wrap_mesh(s, O, I)
    assert r.status.ok and r.diagnostics.get("taut") and violations(r, s) == []
    exact = wrapsim.sphere_wrap((0.0, 0.0, 0.0), 1.0, O, I).length
    assert np.linalg.norm(I - O) < r.length <= exact and r.length == pytest.approx(exact, rel=1e-4)
