"""The cable as a taut string (issue 9): verification of every ok result, several obstacles,
topology events, far endpoints, the known-bad bone cases, the solver cache.

Validity and geodesic accuracy are judged by tests/invariants (independent of the solver)."""

import gc
import math
import weakref

import numpy as np
import pytest

import wrapsim
from wrapsim import Event, Status
from wrapsim.result import ContactPoint, ContactSegment
from wrapsim.wrap import cache
from wrapsim.wrap.solver import wrap_mesh
from wrapsim.wrap.verify import path_failure

from conftest import bone_path
from invariants import exact_geodesic, violations

PELVIS_O = np.array([0.036900656008575033, 0.15053606961741828, 0.1518149893974983])
PELVIS_I = np.array([-0.29025995750680844, -0.20801780050098384, -0.06205767383816246])
HUMERUS_O = np.array([0.16660211069023625, -0.5679971115226548, -0.13024581712243538])
HUMERUS_I = np.array([-0.12280753007211508, 0.3833187143294563, 0.0982393818691729])


@pytest.fixture(scope="module")
def sphere():
    return wrapsim.load_surface("sphere-642")


@pytest.fixture(scope="module")
def two_spheres(sphere):
    a = wrapsim.Surface(sphere.vertices + [-2.0, 0.0, 0.0], sphere.faces, name="left")
    b = wrapsim.Surface(sphere.vertices + [2.0, 0.0, 0.0], sphere.faces, name="right")
    return a, b


@pytest.mark.parametrize("bone, O, I", [("pelvis_rv", PELVIS_O, PELVIS_I), ("humerus_rv", HUMERUS_O, HUMERUS_I)])
def test_known_bad_bone_cases_are_never_impossible(bone, O, I):
    """Issue 9 reported L < |O - I| on the pelvis and a geodesic 11 % below its chord on the
    humerus.  Whatever the status now, an ok result is a possible cable with its geodesics within
    1 % of an exact polyhedral geodesic, and a failed one carries no length."""
    s = wrapsim.load_surface(bone_path(bone))
    r = wrap_mesh(s, O, I)
    assert violations(r, s) == []
    if r.status.ok:
        assert r.length >= np.linalg.norm(I - O)
        for seg in r.segments:
            exact, _ = exact_geodesic(s, seg.entry, seg.exit)
            assert seg.geodesic_length == pytest.approx(exact, rel=0.01)
            assert seg.geodesic_length >= np.linalg.norm(seg.exit.xyz - seg.entry.xyz)
    else:
        assert math.isnan(r.length) and r.failure and not r.segments
    if bone == "humerus_rv":  # reached: the cable grazes the humerus
        assert r.status is Status.CONVERGED


def _planar_two_circles(O, I):
    """Length of the cable under two unit circles centred at (-2, 0) and (2, 0) (z = 0 plane),
    O left of the left circle and I right of the right one, both below the axis: tangent from O,
    arc to the bottom point, the bridge y = -1, arc, tangent to I."""
    total = 4.0  # the bridge from (-2, -1) to (2, -1)
    for end, c in ((O[:2], np.array([-2.0, 0.0])), (I[:2], np.array([2.0, 0.0]))):
        r = end - c
        d = np.linalg.norm(r)
        base = np.arctan2(r[1], r[0])
        tangents = [base + s * np.arccos(1.0 / d) for s in (1.0, -1.0)]
        lower = min(tangents, key=lambda a: np.sin(a))
        arc = abs((lower - (-np.pi / 2) + np.pi) % (2 * np.pi) - np.pi)
        total += np.sqrt(d * d - 1.0) + arc
    return total


def test_two_obstacles_in_the_order_the_cable_meets_them(two_spheres):
    O, I = np.array([-4.5, -0.6, 0.0]), np.array([4.5, -0.6, 0.0])
    r = wrapsim.wrap(list(two_spheres), O, I)
    assert r.status is Status.CONVERGED
    assert [s.obstacle for s in r.segments] == [0, 1]
    assert violations(r, list(two_spheres)) == []
    # Planar ground truth (by symmetry the path lies in z = 0); the 642-vertex spheres are within
    # 0.1 % of the closed form for one sphere, so 0.3 % bounds two arcs and the bridge.
    assert r.length == pytest.approx(_planar_two_circles(O, I), rel=3e-3)
    # The bridge is the common tangent y = -1 between the two contacts.
    bridge = r.free_segments()[1]
    np.testing.assert_allclose([bridge[0][1], bridge[1][1]], [-1.0, -1.0], atol=0.02)
    # A warm step keeps both contacts.
    again = wrapsim.wrap(list(two_spheres), O + [0.0, -0.01, 0.0], I, warm_start=r)
    assert again.status is Status.CONVERGED and len(again.segments) == 2 and again.events == ()


def test_touch_down_on_the_second_obstacle_is_an_event(two_spheres):
    # Lower I from above the right sphere's top until the cable touches it.
    O = np.array([-4.5, -0.6, 0.0])
    r = None
    events, counts, lengths = [], [], []
    for y in np.linspace(2.5, 0.4, 22):
        I = np.array([4.5, y, 0.0])
        r = wrapsim.wrap(list(two_spheres), O, I, warm_start=r)
        assert r.status.ok and violations(r, list(two_spheres)) == []
        events += list(r.events)
        counts.append(len(r.segments))
        lengths.append(r.length)
    assert counts[0] == 1 and counts[-1] == 2
    assert Event.CONTACT_ADDED in events
    # |dL| <= |dI| (1-Lipschitz): the step is 0.1 m.
    assert np.abs(np.diff(lengths)).max() <= 0.1 + 1e-9


def test_lift_off_and_touch_down_events(sphere):
    O, I = np.array([-2.0, 0.0, 0.7]), np.array([2.0, 0.0, 0.7])
    r = wrap_mesh(sphere, O, I)
    events = []
    for z in np.concatenate([np.linspace(0.7, 1.2, 26), np.linspace(1.2, 0.7, 26)]):
        r = wrap_mesh(sphere, [-2.0, 0.0, z], [2.0, 0.0, z], warm_start=r)
        events += list(r.events)
    assert events == [Event.LIFT_OFF, Event.TOUCH_DOWN]


def test_far_endpoints_return(sphere):
    far = np.array([1e6, 3.0, 2.0])
    r = wrap_mesh(sphere, far, [-1e6, -3.0, -1.0])
    assert r.status.ok
    assert r.length >= np.linalg.norm(far - [-1e6, -3.0, -1.0]) * (1 - 1e-12)


def _segment(P, Q, g):
    return ContactSegment(0, ContactPoint(P.xyz, [0, 0, 1], [1, 0, 0], P.face, P.bary),
                          ContactPoint(Q.xyz, [0, 0, 1], [1, 0, 0], Q.face, Q.bary), g)


def test_verification_names_what_failed(sphere):
    O, I = np.array([-2.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0])
    top, bottom = sphere.closest_point([0, 0, 2.0]), sphere.closest_point([0, 0, -2.0])
    left = sphere.closest_point([-2.0, 0.0, 0.3])
    right = sphere.closest_point([2.0, 0.0, 0.3])
    # A geodesic shorter than its chord.
    seg = _segment(left, right, 0.5 * np.linalg.norm(right.xyz - left.xyz))
    assert "shorter than its chord" in path_failure([sphere], O, I, [seg], 10.0)
    # Free segments through the sphere: O to the far side.
    seg = _segment(right, right, 0.0)
    assert "inside obstacle 0" in path_failure([sphere], O, I, [seg], 10.0)
    # A total below |O - I|.
    seg = _segment(top, top, 0.0)
    high = np.array([0.0, 0.0, top.xyz[2]])
    assert "shorter than |O - I|" in path_failure([sphere], O + high, I + high, [seg], 3.0)
    # A contact point that is not where its face and barycentric coordinates put it.
    moved = ContactSegment(0, ContactPoint(top.xyz + 0.1, [0, 0, 1], [1, 0, 0], top.face, top.bary),
                           ContactPoint(top.xyz, [0, 0, 1], [1, 0, 0], top.face, top.bary), 0.2)
    assert "is not on obstacle 0" in path_failure([sphere], O, I, [moved], 10.0)
    # And the real path passes.
    r = wrap_mesh(sphere, [-2.0, 0.1, 0.3], [2.0, -0.1, 0.2])
    assert path_failure([sphere], r.origin, r.insertion, r.segments, r.length) == ""
    assert bottom.face >= 0


def test_solver_cache_is_weak_and_outside_the_surface():
    s = wrapsim.load_surface("ellipsoid")
    r = wrap_mesh(s, [1.6, 0.9, 0.4], [-1.7, -0.3, 0.5])
    assert r.status is Status.CONVERGED
    assert not any(k.startswith("_frames") or k.startswith("_wrap_model") for k in s.__dict__)
    assert cache._CACHE.get(s) is not None
    ref = weakref.ref(s)
    del s
    gc.collect()
    assert ref() is None


def test_bad_obstacle_lists(sphere):
    with pytest.raises(wrapsim.InputError, match="several obstacles must all be wrapsim.Surface"):
        wrapsim.wrap([sphere, "bone"], [-2, 0, 0], [2, 0, 0])
    with pytest.raises(wrapsim.InputError, match="warm_start must come from a solve on this surface"):
        wrapsim.wrap([sphere, sphere], [-2, 0, 0.1], [2, 0, 0.1], warm_start=wrap_mesh(sphere, [-2, 0, 0.1], [2, 0, 0.1]))
