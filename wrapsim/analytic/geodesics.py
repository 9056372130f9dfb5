"""Geodesics on the analytic shapes, shot from a point in a direction for a length.

Everything here works in a shape's *local* frame (centre at the origin, the
shape's axes along x, y, z).  :func:`shot` is the compiled kernel the solver
calls; :func:`shoot` is its Python face, returning a :class:`Shot`.

A shot returns the end point ``Q``, the forward unit tangent ``t_end`` at Q
and the two scalar Jacobi fields along the geodesic, the solutions of
``j'' + K j = 0`` (K the Gaussian curvature) with ``j(0)=1, j'(0)=0`` (a
sideways shift of the start) and ``j(0)=0, j'(0)=1`` (a turn of the start
direction), evaluated at the end (Scholz et al. 2016, §3.3: the natural
geodesic variations).

- Sphere and cylinder: closed forms (great circles, helices).
- Ellipsoid and torus: the geodesic equation of an implicit surface
  ``x' = t, t' = -kappa_n(t) n`` with the Jacobi equations, integrated by an
  adaptive Dormand-Prince 5(4) Runge-Kutta pair with error control on the
  position (relative to the shape's length scale) and on the tangent.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import defaults
from ..compiled import kernel
from .implicit import CYLINDER, ELLIPSOID, SPHERE


class Shot(NamedTuple):
    """The end of a geodesic shot (local frame)."""

    #: End point (3,).
    Q: tuple
    #: Forward unit tangent at Q (3,).
    t_end: tuple
    #: Jacobi field of a sideways shift of the start, and its derivative, at the end.
    j1: float
    dj1: float
    #: Jacobi field of a turn of the start direction, and its derivative, at the end.
    j2: float
    dj2: float
    #: Accepted and rejected integrator steps (0 for the closed forms).
    steps: int
    rejected: int
    #: The integrator's next step size (0.0 for the closed forms: no integrator).
    h: float
    #: False when the integrator gave up (more than ``ANALYTIC_GEODESIC_MAX_STEPS`` steps; all else NaN).
    ok: bool


# --- closed forms -------------------------------------------------------------
@kernel
def sphere_shot(radius, P, t, length):
    """Great circle of a sphere of ``radius`` about the origin: K = 1/R^2, j1 = cos(s/R), j2 = R sin(s/R)."""
    a = length / radius
    c, s = math.cos(a), math.sin(a)
    Q = (P[0] * c + radius * t[0] * s, P[1] * c + radius * t[1] * s, P[2] * c + radius * t[2] * s)
    te = (-P[0] * s / radius + t[0] * c, -P[1] * s / radius + t[1] * c, -P[2] * s / radius + t[2] * c)
    return Shot(Q, te, c, -s / radius, radius * s, c, 0, 0, 0.0, True)


@kernel
def cylinder_shot(radius, P, t, length):
    """Helix on the infinite cylinder of axis z: the tangent is ``alpha e_phi + beta e_z``,
    the azimuth grows by ``alpha s / R`` and the height by ``beta s``; K = 0, j1 = 1, j2 = s."""
    phi0 = math.atan2(P[1], P[0])
    cp, sp = math.cos(phi0), math.sin(phi0)
    alpha = -t[0] * sp + t[1] * cp
    beta = t[2]
    phi = phi0 + alpha * length / radius
    c, s = math.cos(phi), math.sin(phi)
    return Shot((radius * c, radius * s, P[2] + beta * length), (-alpha * s, alpha * c, beta),
                1.0, 0.0, length, 1.0, 0, 0, 0.0, True)


# --- right-hand sides of the geodesic + Jacobi system ---------------------------
# State y = (x, y, z, tx, ty, tz, j1, j1', j2, j2').
@kernel
def rhs(kind, prm, y, out):
    """Geodesic + Jacobi equations at state ``y``, written into ``out`` (10,).

    Ellipsoid ``sum(x_i^2/a_i^2) = 1``: with ``g = (x/a^2, y/b^2, z/c^2)``,
    ``t' = -(t.H t / |g|^2) g`` and ``K = 1 / (a^2 b^2 c^2 |g|^4)``.

    Torus of axis z: with rho the distance from the axis, ``q = rho - R``
    and ``d = sqrt(q^2 + z^2)``, the unit normal is
    ``n = (q x/(rho d), q y/(rho d), z/d)``, the principal curvatures are
    ``1/d`` (meridian) and ``q/(rho d)`` (parallel), and ``K = q / (rho d^2)``.
    """
    x0, x1, x2, t0, t1, t2, j1, d1, j2, d2 = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9]
    if kind == ELLIPSOID:
        ia, ib, ic, iabc = prm[3], prm[4], prm[5], prm[6]
        g0 = x0 * ia
        g1 = x1 * ib
        g2 = x2 * ic
        gg = g0 * g0 + g1 * g1 + g2 * g2
        k = (t0 * t0 * ia + t1 * t1 * ib + t2 * t2 * ic) / gg
        K = iabc / (gg * gg)
        n0, n1, n2 = g0, g1, g2
    else:
        R = prm[0]
        rho = math.sqrt(x0 * x0 + x1 * x1)
        q = rho - R
        d = math.sqrt(q * q + x2 * x2)
        ex = x0 / rho
        ey = x1 / rho
        n0 = q * ex / d
        n1 = q * ey / d
        n2 = x2 / d
        tphi = -t0 * ey + t1 * ex
        tn = t0 * n0 + t1 * n1 + t2 * n2
        tp2 = tphi * tphi
        k = (t0 * t0 + t1 * t1 + t2 * t2 - tp2 - tn * tn) / d + q * tp2 / (rho * d)
        K = q / (rho * d * d)
    out[0], out[1], out[2] = t0, t1, t2
    out[3], out[4], out[5] = -k * n0, -k * n1, -k * n2
    out[6], out[7], out[8], out[9] = d1, -K * j1, d2, -K * j2


# --- Dormand-Prince 5(4) ---------------------------------------------------------
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
_E1, _E3, _E4, _E5, _E6, _E7 = (71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)
# The standard step-size controller (Hairer, Norsett & Wanner, Solving ODEs I, §II.4):
# h *= min(_FAC_MAX, max(_FAC_MIN, _SAFETY * (tol / err) ** (1/5))).
_SAFETY, _FAC_MIN, _FAC_MAX = 0.9, 0.2, 5.0


@kernel
def integrate(kind, prm, y0, length, tol, scale, h0, first_step, max_steps):
    """Integrate the geodesic + Jacobi system (:func:`rhs`) from s = 0 to ``length``.

    Dormand-Prince 5(4) with the FSAL property and the standard step-size
    controller.  The error of a step is the largest of the position errors
    divided by ``scale`` and the tangent errors (components 0-5); the Jacobi
    fields ride along without error control (they only feed Newton's
    Jacobian).

    Parameters
    ----------
    kind, prm : int, (k,) float
        The shape (:mod:`wrapsim.analytic.implicit`).
    y0 : (10,) float
        Initial state; not modified.
    length : float
        Arc length to integrate (negative integrates backwards).
    tol : float
        Local error per step.
    scale : float
        Length scale of the shape (metres).
    h0 : float
        First step size to try (e.g. the last accepted step of a previous
        solve); 0 for ``first_step * scale``.
    first_step : float
        The first step without ``h0``, relative to ``scale``.
    max_steps : int
        Give up after this many accepted steps.

    Returns
    -------
    y : (10,) float
        The state at s = ``length`` (NaN when the integrator gave up).
    steps, rejected : int
    h : float
        The last proposed step size (> 0; for ``length == 0``, ``h0`` or
        twice the first step).
    ok : bool
    """
    y = y0.copy()
    if length == 0.0:
        return y, 0, 0, (h0 if h0 != 0.0 else 2.0 * first_step * scale), True
    direction = 1.0 if length > 0 else -1.0
    total = abs(length)
    h = min(abs(h0) if h0 != 0.0 else first_step * scale, total)
    inv_scale = 1.0 / scale
    s = 0.0
    ks = np.empty((8, 10))  # k1..k7 and the stage state
    k1, k2, k3, k4, k5, k6, k7, ys = ks[0], ks[1], ks[2], ks[3], ks[4], ks[5], ks[6], ks[7]
    yn = np.empty(10)
    rhs(kind, prm, y, k1)
    steps = rejected = 0
    h_next = h
    while s < total:
        last = s + h >= total * (1.0 - 1e-15)
        if last:
            h = total - s
        hs = direction * h
        for m in range(10):
            ys[m] = y[m] + hs * _A21 * k1[m]
        rhs(kind, prm, ys, k2)
        for m in range(10):
            ys[m] = y[m] + hs * (_A31 * k1[m] + _A32 * k2[m])
        rhs(kind, prm, ys, k3)
        for m in range(10):
            ys[m] = y[m] + hs * (_A41 * k1[m] + _A42 * k2[m] + _A43 * k3[m])
        rhs(kind, prm, ys, k4)
        for m in range(10):
            ys[m] = y[m] + hs * (_A51 * k1[m] + _A52 * k2[m] + _A53 * k3[m] + _A54 * k4[m])
        rhs(kind, prm, ys, k5)
        for m in range(10):
            ys[m] = y[m] + hs * (_A61 * k1[m] + _A62 * k2[m] + _A63 * k3[m] + _A64 * k4[m] + _A65 * k5[m])
        rhs(kind, prm, ys, k6)
        for m in range(10):
            yn[m] = y[m] + hs * (_B1 * k1[m] + _B3 * k3[m] + _B4 * k4[m] + _B5 * k5[m] + _B6 * k6[m])
        rhs(kind, prm, yn, k7)
        err = 0.0
        for m in range(6):
            e = hs * (_E1 * k1[m] + _E3 * k3[m] + _E4 * k4[m] + _E5 * k5[m] + _E6 * k6[m] + _E7 * k7[m])
            if m < 3:
                e *= inv_scale
            e = abs(e)
            if e > err:
                err = e
        accepted = err <= tol
        if accepted:
            s = total if last else s + h
            y[:] = yn
            k1[:] = k7
            steps += 1
            if steps > max_steps:
                y[:] = np.nan
                return y, steps, rejected, h, False
        else:
            rejected += 1
        fac = _FAC_MAX if err == 0.0 else min(_FAC_MAX, max(_FAC_MIN, _SAFETY * (tol / err) ** 0.2))
        if not (last and accepted):
            h *= fac
        else:
            h_next = h * fac
        if not (err == err):  # NaN: a state off the surface's domain (e.g. on the torus axis)
            y[:] = np.nan
            return y, steps, rejected, h_next, False
    return y, steps, rejected, (h_next if steps else h), True


@kernel
def shot(kind, prm, scale, P, t, length, tol, h0, first_step, max_steps):
    """The geodesic from P (local) along unit tangent t for arc ``length``: a :class:`Shot`.

    ``tol``, ``h0``, ``first_step`` and ``max_steps`` are :func:`integrate`'s
    (unused by the closed forms of sphere and cylinder).
    """
    if kind == SPHERE:
        return sphere_shot(prm[0], P, t, length)
    if kind == CYLINDER:
        return cylinder_shot(prm[0], P, t, length)
    y0 = np.empty(10)
    y0[0], y0[1], y0[2], y0[3], y0[4], y0[5] = P[0], P[1], P[2], t[0], t[1], t[2]
    y0[6], y0[7], y0[8], y0[9] = 1.0, 0.0, 0.0, 1.0
    y, steps, rejected, h, ok = integrate(kind, prm, y0, length, tol, scale, h0, first_step, max_steps)
    return Shot((y[0], y[1], y[2]), (y[3], y[4], y[5]), y[6], y[7], y[8], y[9], steps, rejected, h, ok)


def shoot(shape, P, t, length: float, tol: float | None = None, h0: float | None = None) -> Shot:
    """Shoot a geodesic on ``shape`` from local point P along local unit tangent t (Python face of :func:`shot`).

    ``tol`` defaults to ``defaults.ANALYTIC_GEODESIC_TOL``; ``h0`` (None: the
    default first step) is the integrator's first step size.
    """
    tol = defaults.ANALYTIC_GEODESIC_TOL if tol is None else float(tol)
    return shot(shape._kind, shape._prm, shape.length_scale, (float(P[0]), float(P[1]), float(P[2])),
                (float(t[0]), float(t[1]), float(t[2])), float(length), tol, 0.0 if h0 is None else float(h0),
                defaults.ANALYTIC_GEODESIC_FIRST_STEP, defaults.ANALYTIC_GEODESIC_MAX_STEPS)


def geodesic_points(shape, P: np.ndarray, t: np.ndarray, length: float, n: int) -> np.ndarray:
    """``n`` points (world frame) of the geodesic shot from P along t, first P, last the end.

    ``P`` and ``t`` are in the shape's local frame; the geodesic is shot in
    ``n - 1`` equal pieces, the tangent renormalised after each.
    """
    n = max(int(n), 2)
    out = np.empty((n, 3))
    Pk, tk = tuple(map(float, P)), tuple(map(float, t))
    out[0] = Pk
    ds = float(length) / (n - 1)
    for k in range(1, n):
        s = shoot(shape, Pk, tk, ds)
        Pk = s.Q
        nt = math.sqrt(s.t_end[0] ** 2 + s.t_end[1] ** 2 + s.t_end[2] ** 2)
        tk = tuple(c / nt for c in s.t_end)
        out[k] = Pk
    return shape._to_world(out)
