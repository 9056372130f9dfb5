"""Geodesics on the analytic shapes, shot from a point in a direction for a length.

Everything here works in a shape's *local* frame (centre at the origin, the
shape's axes along x, y, z) on plain floats: these functions sit on the warm
path of the solver, where numpy's per-call overhead on 3-vectors would cost
more than the arithmetic.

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
from typing import Callable, Sequence

import numpy as np

Vec = Sequence[float]
Shot = tuple  # (Q, t_end, j1, dj1, j2, dj2, info)


# --- closed forms -------------------------------------------------------------
def sphere_shot(radius: float, P: Vec, t: Vec, length: float) -> Shot:
    """Great circle of a sphere centred at the origin.

    Parameters
    ----------
    radius : float
        Sphere radius R (metres).
    P : (3,) float
        Start point on the sphere.
    t : (3,) float
        Unit tangent at P.
    length : float
        Arc length (may be negative: shoots backwards).

    Returns
    -------
    tuple
        ``(Q, t_end, j1, dj1, j2, dj2, info)`` with K = 1/R**2, so
        ``j1 = cos(s/R)`` and ``j2 = R sin(s/R)``.
    """
    a = length / radius
    c, s = math.cos(a), math.sin(a)
    Q = [P[k] * c + radius * t[k] * s for k in range(3)]
    te = [-P[k] * s / radius + t[k] * c for k in range(3)]
    return Q, te, c, -s / radius, radius * s, c, {"steps": 0}


def cylinder_shot(radius: float, P: Vec, t: Vec, length: float) -> Shot:
    """Helix on an infinite cylinder of axis z through the origin.

    The tangent splits into ``alpha e_phi + beta e_z``; the azimuth grows by
    ``alpha s / R`` and the height by ``beta s``.  K = 0, so ``j1 = 1`` and
    ``j2 = s``.
    """
    phi0 = math.atan2(P[1], P[0])
    cp, sp = math.cos(phi0), math.sin(phi0)
    alpha = -t[0] * sp + t[1] * cp
    beta = t[2]
    phi = phi0 + alpha * length / radius
    c, s = math.cos(phi), math.sin(phi)
    Q = [radius * c, radius * s, P[2] + beta * length]
    te = [-alpha * s, alpha * c, beta]
    return Q, te, 1.0, 0.0, float(length), 1.0, {"steps": 0}


# --- right-hand sides of the geodesic + Jacobi system ---------------------------
# State y = (x, y, z, tx, ty, tz, j1, j1', j2, j2').

def ellipsoid_rhs(y: Vec, p: tuple) -> tuple:
    """Geodesic + Jacobi equations on the ellipsoid sum(x_i^2/a_i^2) = 1.

    With ``g = (x/a^2, y/b^2, z/c^2)`` (the gradient of half the quadric),
    ``t' = -(t.H t / |g|^2) g`` and ``K = 1 / (a^2 b^2 c^2 |g|^4)``.
    ``p = (1/a^2, 1/b^2, 1/c^2, 1/(a^2 b^2 c^2))``.
    """
    x0, x1, x2, t0, t1, t2, j1, d1, j2, d2 = y
    ia, ib, ic, iabc = p
    g0 = x0 * ia
    g1 = x1 * ib
    g2 = x2 * ic
    gg = g0 * g0 + g1 * g1 + g2 * g2
    k = (t0 * t0 * ia + t1 * t1 * ib + t2 * t2 * ic) / gg
    K = iabc / (gg * gg)
    return (t0, t1, t2, -k * g0, -k * g1, -k * g2, d1, -K * j1, d2, -K * j2)


def torus_rhs(y: Vec, p: tuple) -> tuple:
    """Geodesic + Jacobi equations on the torus of axis z, ``p = (R, r)``.

    With rho the distance from the axis, ``q = rho - R`` and
    ``d = sqrt(q^2 + z^2)`` (the distance from the core circle), the unit
    normal is ``n = (q x/(rho d), q y/(rho d), z/d)``, the principal
    curvatures are ``1/d`` (meridian) and ``q/(rho d)`` (parallel), and
    ``K = q / (rho d^2)``.
    """
    x0, x1, x2, t0, t1, t2, j1, d1, j2, d2 = y
    R = p[0]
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
    kappa = (t0 * t0 + t1 * t1 + t2 * t2 - tp2 - tn * tn) / d + q * tp2 / (rho * d)
    K = q / (rho * d * d)
    return (t0, t1, t2, -kappa * n0, -kappa * n1, -kappa * n2, d1, -K * j1, d2, -K * j2)


# --- Dormand-Prince 5(4) ---------------------------------------------------------
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
_E1, _E3, _E4, _E5, _E6, _E7 = (71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)


def integrate(rhs: Callable, params: tuple, y0: Vec, length: float, tol: float, scale: float,
              h0: float | None = None, max_steps: int = 100000) -> tuple[list, dict]:
    """Integrate the autonomous system ``y' = rhs(y, params)`` from s = 0 to ``length``.

    Dormand-Prince 5(4) with the FSAL property and a standard step-size
    controller.  The error of a step is the largest of the position errors
    divided by ``scale`` and the tangent errors (components 0-5); the Jacobi
    fields ride along without error control (they only feed Newton's
    Jacobian).

    Parameters
    ----------
    rhs : callable
        ``rhs(y, params) -> tuple`` of the same length as ``y``.
    params : tuple
        Passed to ``rhs``.
    y0 : (10,) float
        Initial state.
    length : float
        Arc length to integrate (negative integrates backwards).
    tol : float
        Local error per step.
    scale : float
        Length scale of the shape (metres).
    h0 : float, optional
        First step size to try (e.g. the last accepted step of a previous solve).
    max_steps : int
        Refuse to take more steps than this (raises RuntimeError).

    Returns
    -------
    y : list of float
        The state at s = ``length``.
    info : dict
        ``steps`` (accepted), ``rejected`` and ``h`` (the last proposed step size, > 0).
    """
    y = list(y0)
    if length == 0.0:
        return y, {"steps": 0, "rejected": 0, "h": h0 or 0.1 * scale}
    direction = 1.0 if length > 0 else -1.0
    total = abs(length)
    h = min(abs(h0) if h0 else 0.05 * scale, total)
    inv_scale = 1.0 / scale
    s = 0.0
    k1 = rhs(y, params)
    steps = rejected = 0
    while s < total:
        last = s + h >= total * (1.0 - 1e-15)
        if last:
            h = total - s
        hs = direction * h
        y2 = [a + hs * _A21 * b for a, b in zip(y, k1)]
        k2 = rhs(y2, params)
        y3 = [a + hs * (_A31 * b + _A32 * c) for a, b, c in zip(y, k1, k2)]
        k3 = rhs(y3, params)
        y4 = [a + hs * (_A41 * b + _A42 * c + _A43 * d) for a, b, c, d in zip(y, k1, k2, k3)]
        k4 = rhs(y4, params)
        y5 = [a + hs * (_A51 * b + _A52 * c + _A53 * d + _A54 * e) for a, b, c, d, e in zip(y, k1, k2, k3, k4)]
        k5 = rhs(y5, params)
        y6 = [a + hs * (_A61 * b + _A62 * c + _A63 * d + _A64 * e + _A65 * f)
              for a, b, c, d, e, f in zip(y, k1, k2, k3, k4, k5)]
        k6 = rhs(y6, params)
        yn = [a + hs * (_B1 * b + _B3 * d + _B4 * e + _B5 * f + _B6 * g)
              for a, b, d, e, f, g in zip(y, k1, k3, k4, k5, k6)]
        k7 = rhs(yn, params)
        err = 0.0
        for m in range(6):
            e = hs * (_E1 * k1[m] + _E3 * k3[m] + _E4 * k4[m] + _E5 * k5[m] + _E6 * k6[m] + _E7 * k7[m])
            if m < 3:
                e *= inv_scale
            e = abs(e)
            if e > err:
                err = e
        if err <= tol:
            s = total if last else s + h
            y = yn
            k1 = k7
            steps += 1
            if steps > max_steps:
                raise RuntimeError(f"geodesic integration took more than {max_steps} steps")
        else:
            rejected += 1
        fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * (tol / err) ** 0.2))
        if not (last and err <= tol):
            h *= fac
        else:
            h_next = h * fac
    return y, {"steps": steps, "rejected": rejected, "h": h_next if steps else h}


def numeric_shot(rhs: Callable, params: tuple, P: Vec, t: Vec, length: float, tol: float, scale: float,
                 h0: float | None = None) -> Shot:
    """Shoot a geodesic with :func:`integrate`; returns like :func:`sphere_shot`."""
    y, info = integrate(rhs, params, (P[0], P[1], P[2], t[0], t[1], t[2], 1.0, 0.0, 0.0, 1.0), length, tol, scale, h0)
    return y[0:3], y[3:6], y[6], y[7], y[8], y[9], info


def geodesic_points(shape, P: np.ndarray, t: np.ndarray, length: float, n: int) -> np.ndarray:
    """``n`` points (world frame) of the geodesic shot from P along t, first P, last the end.

    ``P`` and ``t`` are in the shape's local frame.  Module-level so that
    ``functools.partial(geodesic_points, shape, P, t, length)`` pickles
    (it is a :class:`~wrapsim.WrapResult`'s ``_draw_geodesic``).
    """
    n = max(int(n), 2)
    out = np.empty((n, 3))
    Pk, tk = list(map(float, P)), list(map(float, t))
    out[0] = Pk
    ds = float(length) / (n - 1)
    for k in range(1, n):
        Pk, tk, *_ = shape._shot(Pk, tk, ds)
        nt = math.sqrt(tk[0] ** 2 + tk[1] ** 2 + tk[2] ** 2)
        tk = [c / nt for c in tk]
        out[k] = Pk
    return shape._to_world(out)
