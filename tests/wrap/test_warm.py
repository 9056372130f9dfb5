"""Warm steps follow the cable's branch (issue 9 §4): continuity test, touch-down from a
straight warm start, the cheap path, and the cheap free-segment tests of settling.

Lengths are judged against closed forms (``wrapsim.sphere_wrap``), the analytic
ellipsoid (Scholz et al. 2016's solver, independent of the mesh code) and the
1-Lipschitz bound of a shortest path (tests/invariants); the cheap free-segment
tests are judged against the verifier's own measurement (``free_segment_depth``).
"""

import numpy as np
import pytest

import wrapsim
from wrapsim import Event
from wrapsim.wrap import solver
from wrapsim.wrap.solver import wrap_mesh
from wrapsim.wrap.verify import free_segment_depth

from invariants import lipschitz_violations, muscle_cases, shell_cases, violations, warm_motion


@pytest.fixture(scope="module")
def sphere():
    return wrapsim.load_surface("sphere-642")


def test_continuity_test_is_the_lipschitz_bound():
    O0, I0 = np.zeros(3), np.array([3.0, 0.0, 0.0])
    O1 = O0 + [0.0, 0.01, 0.0]  # |dO| + |dI| = 0.01
    # Within (|dO| + |dI|)(1 + 1 %) + 1e-7 L: 0.0101 + 1e-7 * 2.
    assert solver._continuous(2.0101, 2.0, O0, I0, O1, I0)
    assert solver._continuous(1.9899, 2.0, O0, I0, O1, I0)
    assert not solver._continuous(2.0102, 2.0, O0, I0, O1, I0)
    assert not solver._continuous(2.0, 2.0 + 0.0102, O0, I0, O1, I0)
    # Endpoints still: only round-off may change the length.
    assert solver._continuous(2.0 + 1e-7, 2.0, O0, I0, O0, I0)
    assert not solver._continuous(2.0 + 1e-6, 2.0, O0, I0, O0, I0)


def test_touch_down_from_a_straight_warm_start(sphere):
    """Lowering a cable onto the sphere: one touch_down, no side switch, the closed-form length."""
    r, lengths, events = None, [], []
    for z in np.linspace(1.3, 0.6, 15):
        O, I = np.array([-2.0, 0.1, z]), np.array([2.0, -0.1, z])
        r = wrap_mesh(sphere, O, I, warm_start=r)
        assert r.status.ok and violations(r, sphere) == []
        exact = wrapsim.sphere_wrap(np.zeros(3), 1.0, O, I).length
        # sphere-642's faces lie inside the unit sphere (circumradius 1): its cable is shorter,
        # by less than Table 2's largest length error on this mesh (0.3 %).
        assert r.length == pytest.approx(exact, rel=3e-3)
        lengths.append(r.length)
        events += r.events
    assert events == [Event.TOUCH_DOWN]
    assert np.abs(np.diff(lengths)).max() <= 0.05 + 1e-9  # 1-Lipschitz: |dO| + |dI| = 0.05


def test_smooth_motion_takes_the_cheap_path(sphere):
    """Sliding the origin round the sphere: every step predicts, converges in a few Newton
    iterations and verifies, without sub-steps or fallbacks."""
    O, I = np.array([-2.0, 0.0, 0.5]), np.array([2.0, 0.3, 0.6])  # over the top, one side
    r = wrap_mesh(sphere, O, I)
    iterations = []
    for k in range(1, 21):
        angle = 0.005 * k
        Ok = np.array([-2.0 * np.cos(angle), 2.0 * np.sin(angle), 0.5])
        r = wrap_mesh(sphere, Ok, I, warm_start=r)
        assert r.status.ok and r.segments and r.events == ()
        assert "substeps" not in r.diagnostics and r.diagnostics["fallbacks"] == []
        iterations.append(sum(r.diagnostics["newton_iterations"]))
    assert max(iterations) <= 4


def test_ellipsoid_twin_follows_a_lifting_contact(ellipsoid):
    """The normal motion that lost its branch on the 2562-vertex twin (a long, nearly straight
    contact whose heat geodesic fell below its chord): every step ok, 1-Lipschitz, valid, and
    within 0.5 % of the analytic ellipsoid's length."""
    analytic = wrapsim.Ellipsoid(wrapsim.ELLIPSOID_RADII)
    O, I = shell_cases(analytic, 4, np.random.default_rng(31))[1]
    first = wrapsim.wrap(ellipsoid, O, I)
    results, _ = warm_motion(ellipsoid, first, "normal", 25, 0.01)
    assert len(results) == 26
    assert all(isinstance(r, wrapsim.WrapResult) and r.status.ok for r in results)
    assert lipschitz_violations(results) == []
    for r in results[::4]:
        assert violations(r, ellipsoid) == []
        reference = wrapsim.wrap(analytic, r.origin, r.insertion)
        assert r.length == pytest.approx(reference.length, rel=5e-3)
    for r in results:
        for s in r.segments:
            assert s.geodesic_length >= np.linalg.norm(s.exit.xyz - s.entry.xyz)


def _random_segments(surface, n, rng):
    """Segments from a point off the surface to a surface point, tangent-ish and crossing."""
    V, F = surface.vertices, surface.faces
    h = surface.mean_edge_length
    out = []
    for _ in range(n):
        f = int(rng.integers(len(F)))
        bary = rng.dirichlet([1.0, 1.0, 1.0])
        b = bary @ V[F[f]]
        n_f = surface.face_normals[f]
        tangent = np.cross(n_f, rng.normal(size=3))
        tangent /= np.linalg.norm(tangent)
        lift = rng.uniform(-0.3, 0.5)  # some dip into the surface, some leave it
        a = b + rng.uniform(2, 20) * h * (tangent + lift * n_f) / np.linalg.norm(tangent + lift * n_f)
        out.append((a, b))
    return out


def test_cheap_free_segment_tests_agree_with_the_verifier(femur):
    """_shallow (clean without a closest-point query) and _deep_midpoint (deep after one) are
    sufficient tests: whenever they decide, free_segment_depth decides the same."""
    rng = np.random.default_rng(7)
    decided = {"shallow": 0, "deep": 0}
    for a, b in _random_segments(femur, 120, rng):
        outside = femur.signed_distance(a) > 0
        depth, allowed = free_segment_depth(femur, a, b, a_outside=outside)
        if solver._shallow(femur, a, b, False, True, outside):
            decided["shallow"] += 1
            assert depth <= allowed
        if solver._deep_midpoint(femur, a, b, outside):
            decided["deep"] += 1
            assert depth > allowed
    assert decided["shallow"] >= 10 and decided["deep"] >= 10  # both tests decide real cases


def test_warm_steps_on_the_femur_are_continuous(femur):
    """Three motions from a muscle-like cable on the femur: every step ok and 1-Lipschitz."""
    cases = muscle_cases(femur, 6, np.random.default_rng(11))
    r = next(x for x in (wrap_mesh(femur, O, I) for O, I in cases) if x.status.ok and x.segments)
    for kind in ("tangent", "normal", "bitangent"):
        results, _ = warm_motion(femur, r, kind, 10, 0.01)
        assert all(isinstance(x, wrapsim.WrapResult) and x.status.ok for x in results), kind
        assert lipschitz_violations(results) == [], kind


def test_newton_step_without_a_solution_is_nan_not_an_error():
    """A non-finite Jacobian or residual (a contact point on its neighbour) gives no step (NaN),
    which Newton stops on, instead of LAPACK's 'SVD did not converge' escaping wrap()."""
    from wrapsim.wrap.chain import _solve
    assert np.all(np.isnan(_solve(np.array([[np.nan, 0.0], [0.0, 1.0]]), np.ones(2))))
    assert np.all(np.isnan(_solve(np.eye(2), np.array([np.inf, 0.0]))))
    # Singular but finite: the least-squares step (here the minimum-norm solution of x1 = -1).
    np.testing.assert_allclose(_solve(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([1.0, 0.0])), [0.0, -1.0])
