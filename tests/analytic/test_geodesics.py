"""Geodesic shots: the integrator against closed forms, a conserved quantity and a tight reference."""

import math

import numpy as np

from wrapsim.analytic import Ellipsoid, Torus, geodesics


def _start(shape, p, v):
    P = shape._project_local(np.asarray(p, float))
    n = shape.normal(shape._to_world(P)) @ shape.rotation
    t = np.asarray(v, float) - (np.asarray(v, float) @ n) * n
    return P.tolist(), (t / np.linalg.norm(t)).tolist()


def test_round_ellipsoid_matches_the_great_circle():
    shape = Ellipsoid((0.8, 0.8, 0.8))
    P, t = _start(shape, (0.3, 0.5, 0.2), (0.2, -0.1, 1.0))
    got = shape._shot(P, t, 2.0)
    # the great circle of radius R, written out here: j1 = cos(s/R), j2 = R sin(s/R)
    R, a = 0.8, 2.0 / 0.8
    P, t = np.array(P), np.array(t)
    Q = P * np.cos(a) + R * t * np.sin(a)
    te = -P * np.sin(a) / R + t * np.cos(a)
    # local tol 1e-10 per step over ~50 steps: ~1e-9 global
    np.testing.assert_allclose(got.Q, Q, atol=5e-9)
    np.testing.assert_allclose(got.t_end, te, atol=5e-9)
    # Jacobi fields ride without error control
    np.testing.assert_allclose([got.j1, got.dj1, got.j2, got.dj2],
                               [np.cos(a), -np.sin(a) / R, R * np.sin(a), np.cos(a)], atol=1e-7)
    assert got.steps > 0 and got.ok


def test_torus_keeps_clairauts_invariant():
    shape = Torus(1.0, 0.4)
    P, t = _start(shape, (1.3, 0.1, 0.2), (0.3, 1.0, 0.4))

    def clairaut(x, v):  # rho * (t . e_phi) is constant along geodesics of a surface of revolution
        rho = math.hypot(x[0], x[1])
        return (-v[0] * x[1] + v[1] * x[0]) / rho * rho

    c0 = clairaut(P, t)
    for length in (0.5, 1.5, 3.0):
        Q, te, *_ = shape._shot(P, t, length)
        assert abs(clairaut(Q, te) - c0) < 1e-8
        assert abs(shape._value_local(np.array([Q]))[0]) < 1e-8


def test_default_tolerance_global_error():
    # The figure quoted in wrapsim/defaults.py: ~1e-9 global error at ANALYTIC_GEODESIC_TOL.
    shape = Ellipsoid((1.0, 0.75, 0.5))
    P, t = _start(shape, (0.6, 0.4, 0.2), (0.3, -0.2, 1.0))
    default = shape._shot(P, t, 2.0)
    tight = shape._shot(P, t, 2.0, tol_geodesic=1e-14)
    err = max(np.max(np.abs(np.subtract(default[0], tight[0]))), np.max(np.abs(np.subtract(default[1], tight[1]))))
    assert err < 1e-8, err
    assert default.steps < tight.steps


def test_negative_length_shoots_backwards():
    shape = Ellipsoid((1.0, 0.75, 0.5))
    P, t = _start(shape, (0.6, 0.4, 0.2), (0.3, -0.2, 1.0))
    Q, te, *_ = shape._shot(P, t, 0.7)
    back, tb, *_ = shape._shot(Q, te, -0.7)
    np.testing.assert_allclose(back, P, atol=1e-9)
    np.testing.assert_allclose(tb, t, atol=1e-9)
