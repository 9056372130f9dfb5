"""The Newton solver: Jacobian, lift-off / touch-down, sides, covariance, failures, pickling, bad input."""

import pickle

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import wrapsim
from wrapsim.analytic import Cylinder, Ellipsoid, Sphere, Torus, path, wrap_shape
from wrapsim.analytic.geodesics import geodesic_points
from wrapsim.errors import ConvergenceError, InputError
from wrapsim.api import wrap

ROT = Rotation.from_euler("XYZ", (0.3, -0.4, 0.5)).as_matrix()
O0, I0 = np.array([-2.0, 0.5, 0.1]), np.array([2.0, 0.3, -0.1])
SCENES = [  # shape, origin, insertion, hint
    (Sphere(1.0), O0, I0, (0, 1, 0)),
    (Cylinder(1.0), O0, I0, (0, 1, 0)),
    (Ellipsoid((1.0, 0.75, 0.5)), O0, I0, (0, 1, 0)),
    (Torus(1.0, 0.4), np.array([1.2, -2.0, 0.2]), np.array([1.15, 2.0, -0.1]), (1.5, 0, 0)),
]
IDS = ["sphere", "cylinder", "ellipsoid", "torus"]


@pytest.mark.parametrize("scene", SCENES, ids=IDS)
def test_jacobian_matches_finite_differences(scene):
    shape, O, I, hint = scene
    res = wrap_shape(shape, O, I, hint=hint)
    o, i = shape._to_local(O), shape._to_local(I)
    P, t, L = path.update_at(shape, shape._to_local(res.entry.xyz), res.entry.tangent @ shape.rotation,
                             res.geodesic_length, np.array([0.01, -0.02, 0.03, 0.01]))
    ev = path.evaluate_at(shape, o, i, P, t, L, 1e-13)
    J = path.jacobian(ev)
    h = 1e-6
    for k in range(4):
        d = np.zeros(4)
        d[k] = h
        fp = np.array(path.evaluate_at(shape, o, i, *path.update_at(shape, P, t, L, d), 1e-13).f)
        fm = np.array(path.evaluate_at(shape, o, i, *path.update_at(shape, P, t, L, -d), 1e-13).f)
        # central difference: truncation ~ h^2 ~ 1e-12; integration noise 1e-13 / h ~ 1e-7
        np.testing.assert_allclose(J[:, k], (fp - fm) / (2 * h), atol=1e-6)


def _lift_off_motion(shape, O_of, I, hint, steps=60):
    """Statuses and lengths along O(k); asserts the length is 1-Lipschitz in O (no jumps)."""
    result, statuses, lengths, Os = None, [], [], []
    for k in range(steps):
        O = O_of(k)
        result = wrap_shape(shape, O, I, warm_start=result, hint=hint)
        assert result.status.ok, (k, result.status, result.diagnostics)
        statuses.append(result.status.value)
        lengths.append(result.length)
        Os.append(O)
    dL = np.abs(np.diff(lengths))
    dO = np.linalg.norm(np.diff(Os, axis=0), axis=1)
    # a shortest path's length moves no faster than its endpoint: |dL| <= |dO| (+ round-off)
    assert np.all(dL <= dO * (1 + 1e-9) + 1e-12), np.max(dL / dO)
    return statuses


@pytest.mark.parametrize("scene", SCENES, ids=IDS)
def test_lift_off_and_touch_down_keep_the_length_continuous(scene):
    shape, O, I, hint = scene
    # the origin rises until the segment clears the shape, then comes back down
    up = np.array([1.0, 0.0, 0.0]) if isinstance(shape, Torus) else np.array([0.0, 1.0, 0.0])
    amplitude = 1.0 if isinstance(shape, Torus) else 2.0

    def O_of(k):
        return O + amplitude * (1 - np.cos(2 * np.pi * k / 60)) / 2 * up

    statuses = _lift_off_motion(shape, O_of, I, hint)
    s = "".join("c" if x == "converged" else "n" for x in statuses)
    assert "cn" in s and "nc" in s, s  # both lift-off and touch-down happen


def test_geodesic_shrinks_to_zero_at_lift_off():
    shape = Ellipsoid((1.0, 0.75, 0.5))
    I = np.array([2.0, 0.3, 0.0])
    # bisect the origin height where the segment becomes tangent
    lo, hi = 0.3, 2.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        s, v = shape._deepest_local(np.array([-2.0, mid, 0.0]), I)
        lo, hi = (mid, hi) if v < 0 else (lo, mid)
    res = wrap_shape(shape, (-2.0, lo, 0.0), I)
    straight = np.linalg.norm(I - np.array([-2.0, lo, 0.0]))
    assert res.geodesic_length < 1e-6
    np.testing.assert_allclose(res.length, straight, rtol=1e-12)


def test_warm_start_keeps_the_long_way_round():
    shape = Sphere(1.0)
    O, I = np.array([-2.0, 0.5, 0.0]), np.array([2.0, 0.5, 0.0])
    res = wrap_shape(shape, O, I, hint=(0, -1, 0))
    short = wrap_shape(shape, O, I).length
    assert res.length > short
    for k in range(10):
        res = wrap_shape(shape, O + [0, 0.01 * k, 0], I, warm_start=res)
        assert res.entry.xyz[1] < 0 and res.status.value == "converged"


def test_hint_picks_mirrored_sides_on_the_ellipsoid():
    shape = Ellipsoid((1.0, 0.75, 0.5))
    O, I = np.array([-2.0, 0.0, 0.1]), np.array([2.0, 0.0, -0.1])
    a = wrap_shape(shape, O, I, hint=(0, 1, 0))
    b = wrap_shape(shape, O, I, hint=(0, -1, 0))
    np.testing.assert_allclose(a.length, b.length, rtol=1e-10)
    np.testing.assert_allclose(a.entry.xyz * [1, -1, 1], b.entry.xyz, atol=1e-8)
    assert a.entry.xyz[1] > 0 > b.entry.xyz[1]


@pytest.mark.parametrize("scene", SCENES[2:], ids=IDS[2:])
def test_scale_and_rotation_covariance(scene):
    shape, O, I, hint = scene
    base = wrap_shape(shape, O, I, hint=hint)
    s, c = 0.01, np.array([0.3, -0.2, 0.5])
    if isinstance(shape, Ellipsoid):
        moved = Ellipsoid(shape.radii * s, c, ROT)
    else:
        moved = Torus(shape.major * s, shape.minor * s, c, ROT)
    to = lambda x: c + ROT @ (s * np.asarray(x, float))  # noqa: E731
    res = wrap_shape(moved, to(O), to(I), hint=to(hint))
    # integration error ~ 1e-9 of the length in both solves
    np.testing.assert_allclose(res.length, s * base.length, rtol=1e-8)
    np.testing.assert_allclose(res.entry.xyz, to(base.entry.xyz), atol=1e-7 * s)


@pytest.mark.parametrize("scene", SCENES, ids=IDS)
def test_result_pickles_and_draws_on_the_surface(scene):
    shape, O, I, hint = scene
    res = wrap(shape, O, I, hint=hint)  # through the common entry point
    again = pickle.loads(pickle.dumps(res))
    pts, = again.geodesic_points(shape, 20)  # the obstacle is an argument: results hold no mesh or shape
    assert pts.shape == (20, 3)
    np.testing.assert_allclose(pts[0], res.entry.xyz, atol=1e-12)
    np.testing.assert_allclose(pts[-1], res.exit.xyz, atol=1e-8)  # a re-integration in 19 pieces
    scale = 1.0 if isinstance(shape, Ellipsoid) else shape.length_scale
    assert np.max(np.abs(shape.value(pts))) < 1e-8 * scale
    np.testing.assert_allclose(again.length, res.length)
    # the rate formula of section 3.5 with the contact points' directions
    v = np.array([0.1, 0.2, -0.3])
    assert again.rate(v) == res.rate(v)


def test_failure_is_reported_not_silent():
    shape = Ellipsoid((1.0, 0.75, 0.5))
    res = wrap_shape(shape, O0, I0, hint=(0, 1, 0), max_iterations=1)
    assert res.status.value == "newton_failed" and not res.converged
    assert np.all(np.isfinite(res.residual)) and res.diagnostics["attempts"]
    with pytest.raises(ConvergenceError, match="Newton did not reach"):
        wrap_shape(shape, O0, I0, hint=(0, 1, 0), max_iterations=1, raise_on_failure=True)


@pytest.mark.parametrize("kwargs, message", [
    (dict(origin=(0.1, 0.0, 0.0)), r"origin must be outside the shape; got \[0.1, 0.0, 0.0\]"),
    (dict(insertion=(0.0, 0.2, 0.0)), r"insertion must be outside the shape; got \[0.0, 0.2, 0.0\]"),
    (dict(origin=(np.nan, 0.0, 0.0)), "origin must be finite"),
    (dict(insertion=(1.0, 2.0)), r"insertion must have shape \(3,\)"),
    (dict(origin=I0), "origin and insertion must differ"),
    (dict(hint=(0.0, np.inf, 0.0)), "hint must be finite"),
    (dict(hint=(0.0, 0.4, 0.0)), "hint must not lie on the line"),
    (dict(warm_start="previous"), "warm_start must be a WrapResult"),
    (dict(tol_newton=-1.0), "tol_newton must be positive"),
    (dict(max_iterations=2.5), "max_iterations must be a positive integer"),
    (dict(geodesic_tol=np.nan), "geodesic_tol must be positive"),
    (dict(tol=1e-8), r"unknown analytic solver option\(s\) \['tol'\]; expected some of \['tol_newton'"),
    (dict(origin=(1e300, 0.0, 0.0)), r"origin must lie within 1e\+09 m of the world origin"),
    (dict(insertion=(0.0, -2e9, 0.0)), r"insertion must lie within 1e\+09 m"),
])
@pytest.mark.parametrize("shape", [Ellipsoid((1.0, 0.75, 0.5)), Sphere(1.0)], ids=["ellipsoid", "sphere"])
def test_bad_input(shape, kwargs, message):
    args = dict(origin=O0, insertion=I0)
    args.update(kwargs)
    if "hint" in kwargs and "line" in message:
        args.update(origin=(-2.0, 0.4, 0.0), insertion=(2.0, 0.4, 0.0))
    O, I = args.pop("origin"), args.pop("insertion")
    with pytest.raises(InputError, match=message):
        wrap_shape(shape, O, I, **args)


SHAPES = [Sphere(1.0), Cylinder(1.0), Ellipsoid((1.0, 0.75, 0.5)), Torus(1.0, 0.4)]
SHAPE_IDS = ["sphere", "cylinder", "ellipsoid", "torus"]


def _surface_point(shape) -> np.ndarray:
    """A point on the surface, on the local -x axis."""
    return np.array([-(1.4 if isinstance(shape, Torus) else 1.0), 0.0, 0.0])


@pytest.mark.parametrize("shape", SHAPES, ids=SHAPE_IDS)
def test_an_endpoint_on_the_surface_is_refused(shape):
    """On the surface the free segment has no direction (the solve used to end in NaN)."""
    for x in (_surface_point(shape), _surface_point(shape) * (1 + 1e-14)):
        with pytest.raises(InputError, match="origin must be outside the shape.*which is inside or on"):
            wrap_shape(shape, x, (2.0, 0.3, 0.1))
        with pytest.raises(InputError, match="insertion must be outside the shape.*inside or on"):
            wrap_shape(shape, (2.0, 0.3, 0.1), x)


@pytest.mark.parametrize("shape", SHAPES, ids=SHAPE_IDS)
def test_endpoints_just_off_the_surface_converge(shape):
    """Micrometres off the surface f's round-off is ~1e-13: Newton must stop at that floor (within its
    tolerance) instead of failing; the length approaches the on-surface limit like the distance."""
    I = np.array([2.0, 0.3, 0.1])
    lengths = []
    for eps in (1e-9, 1e-8, 1e-7, 3e-7, 1e-6, 3e-6, 1e-5, 1e-4):
        res = wrap_shape(shape, _surface_point(shape) * (1 + eps), I)
        assert res.status.value == "converged", (eps, res.failure)
        assert np.max(np.abs(res.residual)) < 1e-10
        lengths.append(res.length)
    # moving the origin out by d changes the length by at most d (1-Lipschitz), and not less than 0
    steps = np.diff(lengths)
    moved = np.diff([1e-9, 1e-8, 1e-7, 3e-7, 1e-6, 3e-6, 1e-5, 1e-4]) * np.linalg.norm(_surface_point(shape))
    assert np.all(np.abs(steps) <= moved * (1 + 1e-6) + 1e-12)
    if isinstance(shape, Sphere):
        exact = wrapsim.sphere_wrap(shape.centre, shape.radius, _surface_point(shape) * (1 + 1e-6), I)
        assert lengths[4] == pytest.approx(exact.length, rel=1e-12)


def test_a_warm_start_from_far_away_falls_back_to_the_cold_solve():
    """The endpoints jump to the other side: the warm Newton converges to a path that folds back,
    which is not reported; the cold guesses give the same path as a cold solve."""
    shape = Sphere(1.0)
    first = wrap_shape(shape, (-2.0, 0.5, 0.1), (2.0, 0.3, -0.1))
    O, I = (2.0, -0.5, -0.1), (-2.0, -0.3, 0.1)
    warm = wrap_shape(shape, O, I, warm_start=first)
    cold = wrap_shape(shape, O, I)
    assert warm.status.value == "converged" and warm.diagnostics["attempts"][0] == ("warm", warm.diagnostics[
        "attempts"][0][1], True)
    assert warm.diagnostics["init"] != "warm"
    assert warm.length == pytest.approx(cold.length, rel=1e-12)


#: Ellipsoid cases whose default side (the outward normal at O-I's deepest point) was 0.6-3.2 % longer
#: than the shortest path: cold solves without hint must take the shortest side.
LONG_WAY_CASES = [
    ([-0.9699585138806008, -1.426478856643861, -1.0349811182016049], [1.140945135692121, 2.13749477310759, 1.5117862952320165]),
    ([0.49347313854434854, 1.7552487209500152, -1.9972112629938132], [-0.8419411653638097, -0.8645443880103169, 0.9901219665913713]),
    ([-0.7770519175990719, -0.13707896331350955, 2.393253509902957], [0.6812711534754348, 0.09116847806741707, -1.8163844414504131]),
]


@pytest.fixture(scope="module")
def ellipsoid_bound():
    """The Steiner-graph upper bound over the ellipsoid's 2562-vertex mesh scaled to lie outside it
    (tests/invariants: every graph path is a path outside the smooth ellipsoid)."""
    from invariants import SteinerBound, circumscribed_mesh

    mesh = wrapsim.load_surface("ellipsoid")
    return mesh, SteinerBound(circumscribed_mesh(mesh.vertices, mesh.faces, wrapsim.ELLIPSOID_RADII))


def test_cold_solves_without_hint_take_the_shortest_side(ellipsoid_bound):
    from invariants import shell_cases

    mesh, bound = ellipsoid_bound
    shape = Ellipsoid(wrapsim.ELLIPSOID_RADII)
    cases = LONG_WAY_CASES + shell_cases(mesh, 40, np.random.default_rng(17))
    for O, I in cases:
        O, I = np.asarray(O), np.asarray(I)
        res = wrap_shape(shape, O, I)
        assert res.status.value in ("converged", "no_contact")
        assert res.length <= bound(O, I).length * (1 + 1e-3)  # the bound is 0.1 % over the smooth path at most
        u = (I - O) / np.linalg.norm(I - O)
        e1 = np.cross(u, [0.3, 1.0, 0.2])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u, e1)
        for a in np.linspace(0.0, 2 * np.pi, 8, endpoint=False):  # any side asked for is no shorter
            hinted = wrap_shape(shape, O, I, hint=0.5 * (O + I) + 3.0 * (np.cos(a) * e1 + np.sin(a) * e2))
            if hinted.status.ok:
                assert res.length <= hinted.length * (1 + 1e-9)


#: Torus cases whose default side was 3.8-6.7 % longer than a path on a hinted side (the torus is not
#: convex: paths through the hole and round the tube compete).
TORUS_LONG_WAY_CASES = [
    ([0.9035284155892481, -2.6010868366676076, -1.4622884552784854], [-0.8038783583064328, 2.70048011338859, 2.07379799042923]),
    ([3.2998467889785292, 0.47626546836201517, 2.0112536037403004], [-1.91272963134584, 0.2109945684150355, -1.3625170919388212]),
    ([-1.7381353169625287, -2.750431874851077, -1.6185398631769004], [0.9026073861313395, 1.5306123039303166, 0.35424618499397204]),
    ([-2.507650904861945, -1.1977713153998206, 0.029162713313575388], [2.0850974010490915, 2.161333368036305, -0.035183964740878856]),
]


def test_torus_cold_solves_without_hint_are_no_longer_than_any_hinted_side():
    shape = Torus(1.0, 0.4)
    for O, I in TORUS_LONG_WAY_CASES:
        O, I = np.asarray(O), np.asarray(I)
        res = wrap_shape(shape, O, I)
        assert res.status.value == "converged"
        u = (I - O) / np.linalg.norm(I - O)
        e1 = np.cross(u, [0.2, 0.3, 1.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u, e1)
        hinted = [wrap_shape(shape, O, I, hint=0.5 * (O + I) + 3.0 * (np.cos(a) * e1 + np.sin(a) * e2))
                  for a in np.linspace(0.0, 2 * np.pi, 8, endpoint=False)]
        assert res.length <= min(h.length for h in hinted if h.status.ok) * (1 + 1e-9)


def test_top_level_package_exposes_analytic():
    assert wrapsim.analytic.Sphere is Sphere
