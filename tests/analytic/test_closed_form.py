"""Closed-form sphere and cylinder wraps: against a brute-force search, and the Newton solver against them."""

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from wrapsim.analytic import Cylinder, Sphere, cylinder_wrap, sphere_wrap, wrap_shape
from wrapsim.errors import InputError


def _random_cases(rng, n, radius, hits):
    out = []
    while len(out) < n:
        O, I = rng.uniform(-3, 3, size=(2, 3))
        if min(np.linalg.norm(O), np.linalg.norm(I)) < 1.3 * radius:
            continue
        d = I - O
        s = np.clip(-(O @ d) / (d @ d), 0, 1)
        if (np.linalg.norm(O + s * d) < 0.9 * radius) == hits:
            out.append((O, I))
    return out


def _brute_sphere(O, I, r):
    """Shortest O -> circle -> I over the great circle in the plane of O, I and the centre.

    Straight parts must stay outside the sphere (O above the tangent plane at P, I at Q).

    A dense grid of the two tangent-point angles, then Nelder-Mead from the best cell.
    """
    e1 = O / np.linalg.norm(O)
    e2 = I - (I @ e1) * e1
    e2 /= np.linalg.norm(e2)

    def length(ab):
        P = r * (np.cos(ab[0]) * e1 + np.sin(ab[0]) * e2)
        Q = r * (np.cos(ab[1]) * e1 + np.sin(ab[1]) * e2)
        if (O - P) @ P < 0 or (I - Q) @ Q < 0:  # a straight part would cut through the sphere
            return np.inf
        arc = np.arccos(np.clip(P @ Q / r**2, -1, 1)) * r
        return np.linalg.norm(P - O) + arc + np.linalg.norm(I - Q)

    grid = np.linspace(0, 2 * np.pi, 181)
    best = min(((a, b) for a in grid for b in grid), key=length)
    res = minimize(length, best, method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-15, "maxiter": 4000})
    return res.fun


def test_sphere_matches_brute_force():
    rng = np.random.default_rng(3)
    for O, I in _random_cases(rng, 12, 1.0, hits=True):
        result = sphere_wrap((0, 0, 0), 1.0, O, I)
        assert result.status.value == "converged"
        # the optimum sits on the constraint boundary (tangency), where Nelder-Mead stalls near 1e-7
        # relative; the closed form must never be longer, and the residual shows it is exact
        brute = _brute_sphere(O, I, 1.0)
        assert result.length <= brute * (1 + 1e-12)
        np.testing.assert_allclose(result.length, brute, rtol=1e-6)
        assert np.max(np.abs(result.residual)) < 1e-14


def _brute_cylinder(O, I, r):
    """Shortest O -> cylinder -> I over contact points (phi, z), with the helix between them."""
    def point(phi, z):
        return np.array([r * np.cos(phi), r * np.sin(phi), z])

    def length(x):
        P, Q = point(x[0], x[1]), point(x[2], x[3])
        dphi = np.abs((x[2] - x[0] + np.pi) % (2 * np.pi) - np.pi)
        nP, nQ = P * [1, 1, 0], Q * [1, 1, 0]
        if (O - P) @ nP < 0 or (I - Q) @ nQ < 0:  # a straight part would cut through the cylinder
            return np.inf
        return np.linalg.norm(P - O) + np.hypot(r * dphi, x[3] - x[1]) + np.linalg.norm(I - Q)

    zs = np.linspace(min(O[2], I[2]), max(O[2], I[2]), 7)
    phis = np.linspace(0, 2 * np.pi, 37)
    starts = [(a, z1, b, z2) for a in phis for b in phis for z1 in zs[::3] for z2 in zs[::3]]
    best = min(starts, key=length)
    res = minimize(length, best, method="Nelder-Mead",
                   options={"xatol": 1e-12, "fatol": 1e-15, "maxiter": 20000, "maxfev": 20000})
    return res.fun


def test_cylinder_matches_brute_force():
    rng = np.random.default_rng(4)
    cases = 0
    while cases < 6:
        O, I = rng.uniform(-3, 3, size=(2, 3))
        c = Cylinder(1.0)
        if c.value(O) < 0.3 or c.value(I) < 0.3 or c._deepest_local(O, I)[1] > -0.1:
            continue
        cases += 1
        result = cylinder_wrap(c, O, I)
        assert result.status.value == "converged"
        brute = _brute_cylinder(O, I, 1.0)  # as for the sphere: a boundary optimum
        assert result.length <= brute * (1 + 1e-12)
        np.testing.assert_allclose(result.length, brute, rtol=1e-6)


def test_no_contact_is_the_straight_line():
    O, I = np.array([-2.0, 1.5, 0.0]), np.array([2.0, 1.5, 0.0])
    for result in (sphere_wrap((0, 0, 0), 1.0, O, I), cylinder_wrap(Cylinder(1.0), O, I)):
        assert result.status.value == "no_contact" and result.entry is None
        assert result.length == 4.0 and tuple(result.straight_lengths) == (4.0,)


def test_collinear_sphere_is_deterministic_and_flagged():
    O, I = np.array([-2.0, 0.0, 0.0]), np.array([3.0, 0.0, 0.0])
    a = sphere_wrap((0, 0, 0), 1.0, O, I)
    b = sphere_wrap((0, 0, 0), 1.0, O, I)
    assert a.diagnostics["ambiguous_side"] and a.length == b.length
    np.testing.assert_array_equal(a.entry.xyz, b.entry.xyz)
    # every plane through the axis gives the same length: compare with a hint-chosen one
    c = sphere_wrap((0, 0, 0), 1.0, O, I, hint=(0.0, 0.3, 0.8))
    np.testing.assert_allclose(a.length, c.length, rtol=1e-14)
    assert not c.diagnostics["ambiguous_side"]


def test_hint_on_far_side_takes_the_long_way():
    O, I = np.array([-2.0, 0.5, 0.0]), np.array([2.0, 0.5, 0.0])
    short = sphere_wrap((0, 0, 0), 1.0, O, I)
    long_ = sphere_wrap((0, 0, 0), 1.0, O, I, hint=(0.0, -1.0, 0.0))
    assert long_.length > short.length and long_.status.value == "converged"
    assert short.entry.xyz[1] > 0 > long_.entry.xyz[1]
    assert np.max(np.abs(long_.residual)) < 1e-14


def test_bad_inputs():
    with pytest.raises(InputError, match=r"origin must be outside the shape; got \[0.1, 0.0, 0.0\]"):
        sphere_wrap((0, 0, 0), 1.0, (0.1, 0, 0), (3, 0, 0))
    with pytest.raises(InputError, match="insertion must be finite"):
        sphere_wrap((0, 0, 0), 1.0, (2, 0, 0), (np.nan, 0, 0))
    with pytest.raises(InputError, match="radius"):
        sphere_wrap((0, 0, 0), -1.0, (2, 0, 0), (3, 0, 0))
    with pytest.raises(InputError, match="hint must not lie on the line"):
        sphere_wrap((0, 0, 0), 1.0, (-2, 0.5, 0), (2, 0.5, 0), hint=(0, 0.5, 0))
    with pytest.raises(InputError, match="Cylinder"):
        cylinder_wrap(Sphere(1.0), (2, 0, 0), (-2, 0, 0))


def _motion(shape, O0, v, I, reference, steps=50, dt=0.02):
    worst_length = worst_rate = 0.0
    result = None
    for k in range(steps):
        O = O0 + v * k * dt
        result = wrap_shape(shape, O, I, warm_start=result)
        ref = reference(O)
        assert result.status == ref.status
        worst_length = max(worst_length, abs(result.length - ref.length) / ref.length)
        worst_rate = max(worst_rate, abs(result.rate(v) - ref.rate(v)) / np.linalg.norm(v))
    return worst_length, worst_rate


def test_newton_on_sphere_matches_closed_form_along_a_motion():
    R = Rotation.from_euler("XYZ", (0.2, 0.5, -0.1)).as_matrix()
    shape = Sphere(0.8, (0.1, 0.2, -0.3), R)
    O0, v, I = np.array([-2.0, 0.6, 0.2]), np.array([0.3, -0.4, 0.5]), np.array([1.8, 0.5, -0.4])
    wl, wr = _motion(shape, O0, v, I, lambda O: sphere_wrap(shape.centre, 0.8, O, I))
    # issue target 1e-12: Newton stops at max|f| < 1e-10 and then one more step makes it ~1e-16
    assert wl < 1e-12 and wr < 1e-12, (wl, wr)


def test_newton_on_cylinder_matches_closed_form_along_a_motion():
    R = Rotation.from_euler("XYZ", (0.4, -0.3, 0.2)).as_matrix()
    shape = Cylinder(0.6, (0.0, 0.1, 0.2), R)
    O0, v, I = np.array([-2.0, 0.5, 0.8]), np.array([0.2, -0.3, 0.6]), np.array([1.9, 0.3, -0.7])
    wl, wr = _motion(shape, O0, v, I, lambda O: cylinder_wrap(shape, O, I))
    assert wl < 1e-12 and wr < 1e-12, (wl, wr)
