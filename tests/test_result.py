"""wrapsim.result: the chain of segments, the rate, failed results, pickling, drawing."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import wrapsim
from wrapsim import defaults
from wrapsim.result import ContactPoint, ContactSegment, Event, Status, WrapResult

Z = np.zeros(3)


def _point(x, y, z):
    return ContactPoint((x, y, z), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))


def _two_contacts() -> WrapResult:
    # O=(0,0,0) -> (1,0,0)~(2,0,0) -> (3,4,0)~(6,4,0) -> I=(6,8,0), geodesics 1.5 and 3.5
    s1 = ContactSegment(0, _point(1, 0, 0), _point(2, 0, 0), 1.5)
    s2 = ContactSegment(1, _point(3, 4, 0), _point(6, 4, 0), 3.5)
    length = 1.0 + 1.5 + math.hypot(1, 4) + 3.5 + 4.0
    return WrapResult(Z, (6.0, 8.0, 0.0), Status.CONVERGED, (s1, s2), length, np.zeros(8), 3, True,
                      events=("contact_added",))


def test_chain_of_free_and_contact_segments():
    r = _two_contacts()
    assert r.in_contact and r.entry.xyz.tolist() == [1, 0, 0] and r.exit.xyz.tolist() == [6, 4, 0]
    assert r.geodesic_length == 5.0
    np.testing.assert_allclose(r.straight_lengths, [1.0, math.hypot(1, 4), 4.0], rtol=1e-15)
    assert r.length == pytest.approx(r.straight_lengths.sum() + r.geodesic_length, rel=1e-15)
    assert [tuple(a) + tuple(b) for a, b in r.free_segments()] == [
        (0, 0, 0, 1, 0, 0), (2, 0, 0, 3, 4, 0), (6, 4, 0, 6, 8, 0)]
    assert r.events == (Event.CONTACT_ADDED,)


def test_rate_uses_only_the_end_directions():
    r = _two_contacts()
    vo, vi = np.array([0.3, -0.2, 0.5]), np.array([0.1, 0.7, -0.4])
    # e_O = (1,0,0) (O -> first entry), e_I = (0,1,0) (last exit -> I): -0.3 + 0.7
    assert r.rate(vo, vi) == pytest.approx(0.4, abs=1e-15)
    with pytest.raises(wrapsim.InputError, match="v_origin must have shape"):
        r.rate([1.0, 2.0])


def test_a_failed_result_claims_no_path():
    r = WrapResult(Z, (1.0, 0.0, 0.0), Status.NEWTON_FAILED, (), 0.7, np.ones(4), 9, False)
    assert math.isnan(r.length) and math.isnan(r.geodesic_length) and math.isnan(r.rate())
    assert r.failure == "newton failed" and not r.in_contact and r.entry is None
    with pytest.raises(wrapsim.InputError, match="claims no contact segments"):
        WrapResult(Z, (1.0, 0.0, 0.0), "invalid_path", _two_contacts().segments, 1.0, np.ones(8), 1, False)


def test_an_ok_result_must_have_a_finite_length_and_no_failure():
    with pytest.raises(wrapsim.InputError, match="finite length; got nan"):
        WrapResult(Z, (1.0, 0.0, 0.0), "no_contact", (), float("nan"), np.zeros(0), 0, True)
    with pytest.raises(wrapsim.InputError, match="carries no failure"):
        WrapResult(Z, (1.0, 0.0, 0.0), "no_contact", (), 1.0, np.zeros(0), 0, True, failure="x")
    with pytest.raises(ValueError):  # not a Status value
        WrapResult(Z, (1.0, 0.0, 0.0), "fine", (), 1.0, np.zeros(0), 0, True)


def test_results_are_read_only():
    r = _two_contacts()
    with pytest.raises(ValueError):
        r.origin[0] = 1.0
    with pytest.raises(TypeError):
        r.diagnostics["x"] = 1
    with pytest.raises(AttributeError):
        r.length = 2.0


def test_drawing_needs_every_obstacle_of_the_result():
    with pytest.raises(IndexError, match="contact on obstacle 1; got 1 obstacle"):
        _two_contacts().geodesic_points(wrapsim.Sphere(1.0))


def test_pickled_warm_start_on_the_2562_vertex_ellipsoid_is_small(ellipsoid):
    O, I = np.array([-1.8, 0.4, 0.3]), np.array([1.9, -0.2, 0.5])
    cold = wrapsim.wrap(ellipsoid, O, I)
    warm = wrapsim.wrap(ellipsoid, O + [0.0, 0.0, -0.01], I, warm_start=cold)
    assert warm.status is Status.CONVERGED
    blob = pickle.dumps(warm)
    assert len(blob) < 20_000, len(blob)  # issue 8: well under 20 kB; the mesh alone is ~184 kB
    again = pickle.loads(blob)
    assert again.length == warm.length and np.array_equal(again.entry.xyz, warm.entry.xyz)
    follow = wrapsim.wrap(ellipsoid, O + [0.0, 0.0, -0.02], I, warm_start=again)
    assert follow.status is Status.CONVERGED
    (line,) = again.geodesic_points(ellipsoid, 16)
    np.testing.assert_allclose(line[0], warm.entry.xyz, atol=1e-12)


def test_a_warm_steps_segments_are_built_when_first_read(ellipsoid):
    """The compiled warm step hands over its kernel's arrays; the segments and the residual are made
    from them on first read (the rate and the length need neither) and are those of an eager result."""
    O, I = np.array([-1.8, 0.4, 0.3]), np.array([1.9, -0.2, 0.5])
    r = wrapsim.wrap(ellipsoid, O, I)
    steps = [r]
    for k in range(1, 4):
        steps.append(wrapsim.wrap(ellipsoid, O + [0.0, 0.0, -0.01 * k], I, warm_start=steps[-1]))
    lazy = steps[-1]
    assert "segments" not in lazy.__dict__ and "residual" not in lazy.__dict__
    rate = lazy.rate([0.0, 0.0, -0.5])
    assert "segments" not in lazy.__dict__  # the rate needs only the directions
    blob = pickle.dumps(lazy)  # pickling builds them first
    assert "segments" in lazy.__dict__ and "_lazy" not in lazy.__dict__
    again = pickle.loads(blob)
    assert again.length == lazy.length and again.rate([0.0, 0.0, -0.5]) == rate
    assert [s.entry.xyz.tolist() + s.exit.tangent.tolist() for s in again.segments] == [
        s.entry.xyz.tolist() + s.exit.tangent.tolist() for s in lazy.segments]
    # The same values as the eager constructor checks and keeps.
    eager = WrapResult(lazy.origin, lazy.insertion, lazy.status, lazy.segments, lazy.length, lazy.residual,
                       lazy.iterations, lazy.converged, diagnostics=lazy.diagnostics)
    assert eager.rate([0.0, 0.0, -0.5]) == rate and eager.straight_lengths.tolist() == lazy.straight_lengths.tolist()
    assert len(lazy.residual) == 4 * len(lazy.segments) == 4 and not lazy.residual.flags.writeable
    assert np.abs(lazy.residual).max() < defaults.NEWTON_TOL
    assert lazy.segments[0].entry.face == lazy.warm.contacts[0].P[0]
    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        lazy.nonsense  # noqa: B018
