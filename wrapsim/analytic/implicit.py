"""The implicit functions of the four shapes, as compiled kernels in the shape's local frame.

A shape is a ``kind`` code and a float64 parameter array ``prm``:

==========  ====  =====================================================================
shape       kind  prm
==========  ====  =====================================================================
sphere      0     ``(r,)``: ``|p| - r``
cylinder    1     ``(r,)``: ``hypot(p_x, p_y) - r`` (axis z)
ellipsoid   2     ``(a, b, c, 1/a^2, 1/b^2, 1/c^2, 1/(a^2 b^2 c^2))``:
                  ``(p_x^2/a^2 + p_y^2/b^2 + p_z^2/c^2 - 1) / 2``
torus       3     ``(R, r)``: ``hypot(hypot(p_x, p_y) - R, p_z) - r`` (axis z)
==========  ====  =====================================================================

Points and vectors are 3-tuples of floats (no heap allocation inside the
solver); 3 x 3 matrices are 9-tuples, row-major.  The vectorised public
methods of :class:`~wrapsim.analytic.Shape` (``value``, ``gradient``,
``hessian``, ``project``) loop these kernels over rows.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import kernel

SPHERE, CYLINDER, ELLIPSOID, TORUS = 0, 1, 2, 3
#: kind code -> name, as in :attr:`Shape.description`.
KIND_NAMES = ("sphere", "cylinder", "ellipsoid", "torus")


# --- 3-vector helpers --------------------------------------------------------------------
@kernel
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@kernel
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@kernel
def axpy(s, a, b):
    """b + s a."""
    return (b[0] + s * a[0], b[1] + s * a[1], b[2] + s * a[2])


@kernel
def scaled(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@kernel
def divided(a, s):
    return (a[0] / s, a[1] / s, a[2] / s)


@kernel
def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@kernel
def matvec(M, a):
    """M a for a row-major 9-tuple M."""
    return (M[0] * a[0] + M[1] * a[1] + M[2] * a[2],
            M[3] * a[0] + M[4] * a[1] + M[5] * a[2],
            M[6] * a[0] + M[7] * a[1] + M[8] * a[2])


# --- value, gradient, Hessian -------------------------------------------------------------
@kernel
def value(kind, prm, p):
    """Implicit function at local point p (negative inside)."""
    x, y, z = p
    if kind == SPHERE:
        return math.sqrt(x * x + y * y + z * z) - prm[0]
    if kind == CYLINDER:
        return math.hypot(x, y) - prm[0]
    if kind == ELLIPSOID:
        u, v, w = x / prm[0], y / prm[1], z / prm[2]
        return 0.5 * (u * u + v * v + w * w - 1.0)
    return math.hypot(math.hypot(x, y) - prm[0], z) - prm[1]


@kernel
def gradient(kind, prm, p):
    """Gradient of :func:`value` at p (3-tuple)."""
    x, y, z = p
    if kind == SPHERE:
        r = math.sqrt(x * x + y * y + z * z)
        return (x / r, y / r, z / r)
    if kind == CYLINDER:
        r = math.hypot(x, y)
        return (x / r, y / r, 0.0)
    if kind == ELLIPSOID:
        return (x / (prm[0] * prm[0]), y / (prm[1] * prm[1]), z / (prm[2] * prm[2]))
    rho = math.hypot(x, y)
    q = rho - prm[0]
    d = math.hypot(q, z)
    return (q * x / (rho * d), q * y / (rho * d), z / d)


@kernel
def hessian(kind, prm, p):
    """Hessian of :func:`value` at p (row-major 9-tuple)."""
    x, y, z = p
    if kind == SPHERE:
        r = math.sqrt(x * x + y * y + z * z)
        n0, n1, n2 = x / r, y / r, z / r
        return ((1.0 - n0 * n0) / r, -n0 * n1 / r, -n0 * n2 / r,
                -n1 * n0 / r, (1.0 - n1 * n1) / r, -n1 * n2 / r,
                -n2 * n0 / r, -n2 * n1 / r, (1.0 - n2 * n2) / r)
    if kind == CYLINDER:
        r = math.hypot(x, y)
        e0, e1 = -y / r, x / r
        return (e0 * e0 / r, e0 * e1 / r, 0.0, e1 * e0 / r, e1 * e1 / r, 0.0, 0.0, 0.0, 0.0)
    if kind == ELLIPSOID:
        return (1.0 / (prm[0] * prm[0]), 0.0, 0.0, 0.0, 1.0 / (prm[1] * prm[1]), 0.0,
                0.0, 0.0, 1.0 / (prm[2] * prm[2]))
    rho = math.hypot(x, y)
    q = rho - prm[0]
    d = math.hypot(q, z)
    er0, er1 = x / rho, y / rho
    ep0, ep1 = -y / rho, x / rho
    m0, m1, m2 = -z / d * er0, -z / d * er1, q / d  # the meridian direction
    k = q / (rho * d)
    return (m0 * m0 / d + k * ep0 * ep0, m0 * m1 / d + k * ep0 * ep1, m0 * m2 / d,
            m1 * m0 / d + k * ep1 * ep0, m1 * m1 / d + k * ep1 * ep1, m1 * m2 / d,
            m2 * m0 / d, m2 * m1 / d, m2 * m2 / d)


@kernel
def normal(kind, prm, p):
    """Unit outward normal g / |g| at p."""
    g = gradient(kind, prm, p)
    return divided(g, norm(g))


@kernel
def frame(kind, prm, p):
    """Unit normal n and shape operator S = P H P / |g| (P = I - n n^T, row-major 9-tuple) at p."""
    g = gradient(kind, prm, p)
    H = hessian(kind, prm, p)
    gn = norm(g)
    n = divided(g, gn)
    # Pt = I - n n^T;  S = Pt H Pt / gn
    P0 = (1.0 - n[0] * n[0], -n[0] * n[1], -n[0] * n[2])
    P1 = (-n[1] * n[0], 1.0 - n[1] * n[1], -n[1] * n[2])
    P2 = (-n[2] * n[0], -n[2] * n[1], 1.0 - n[2] * n[2])
    c0 = matvec(H, (P0[0], P1[0], P2[0]))  # H Pt, column by column (Pt is symmetric)
    c1 = matvec(H, (P0[1], P1[1], P2[1]))
    c2 = matvec(H, (P0[2], P1[2], P2[2]))
    S = (dot(P0, (c0[0], c0[1], c0[2])) / gn, dot(P0, c1) / gn, dot(P0, c2) / gn,
         dot(P1, c0) / gn, dot(P1, c1) / gn, dot(P1, c2) / gn,
         dot(P2, c0) / gn, dot(P2, c1) / gn, dot(P2, c2) / gn)
    return n, S


@kernel
def tangent_at(kind, prm, p, v):
    """The unit tangent at p closest to direction v (v minus its normal part, normalised)."""
    n = normal(kind, prm, p)
    w = axpy(-dot(v, n), n, v)
    return divided(w, norm(w))


# --- projection and the deepest point of a segment ------------------------------------------
@kernel
def project(kind, prm, scale, p, rtol, max_iterations):
    """A surface point near p: the closest one on sphere, cylinder and torus.

    The ellipsoid uses Newton on the level set along the gradient
    (``max_iterations`` steps at most, stopping when a step is below
    ``rtol * scale``), then a radial polish in scaled coordinates (exactly on
    the quadric up to round-off).
    """
    x, y, z = p
    if kind == SPHERE:
        r = norm(p)
        if r > 0.0:
            return scaled(p, prm[0] / r)
        return (0.0, 0.0, prm[0])
    if kind == CYLINDER:
        r = math.hypot(x, y)
        if r == 0.0:
            return (prm[0], 0.0, z)
        return (x * prm[0] / r, y * prm[0] / r, z)
    if kind == ELLIPSOID:
        a, b, c = prm[0], prm[1], prm[2]
        if x / a == 0.0 and y / b == 0.0 and z / c == 0.0:
            return (0.0, 0.0, c)
        a2, b2, c2 = a * a, b * b, c * c
        for _ in range(max_iterations):
            g = (x / a2, y / b2, z / c2)
            u, v, w = x / a, y / b, z / c
            f = 0.5 * (u * u + v * v + w * w - 1.0)
            k = f / dot(g, g)
            s0, s1, s2 = k * g[0], k * g[1], k * g[2]
            x, y, z = x - s0, y - s1, z - s2
            if math.sqrt(s0 * s0 + s1 * s1 + s2 * s2) < rtol * scale:
                break
        m = norm((x / a, y / b, z / c))
        return (x / m, y / m, z / m)
    rho = math.hypot(x, y)
    if rho > 0.0:
        er = (x / rho, y / rho, 0.0)
    else:
        er = (1.0, 0.0, 0.0)
    core = scaled(er, prm[0])
    v = sub(p, core)
    nv = norm(v)
    if nv == 0.0:
        v, nv = er, 1.0
    return axpy(prm[1] / nv, v, core)


@kernel
def _deepest_sphere(o, i, radius):
    """Closest point of segment o-i to the origin: parameter s and |x| - radius."""
    D = sub(i, o)
    dd = dot(D, D)
    s = 0.0 if dd == 0.0 else min(1.0, max(0.0, -dot(o, D) / dd))
    return s, norm(axpy(s, D, o)) - radius


@kernel
def _polyval(c, x):
    """Horner's rule, highest coefficient first."""
    y = 0.0
    for k in range(len(c)):
        y = y * x + c[k]
    return y


@kernel
def _cubic_real_roots(c3, c2, c1, c0):
    """Real roots of c3 s^3 + c2 s^2 + c1 s + c0 (c3 != 0), three or one (the rest NaN).

    Trigonometric or Cardano form, each root polished by two Newton steps on
    the cubic.  A double root may come out once or as a near pair; the
    caller only needs the sign changes of the derivative, which they keep.
    """
    A, B, C = c2 / c3, c1 / c3, c0 / c3
    Q = (A * A - 3.0 * B) / 9.0
    R = (2.0 * A * A * A - 9.0 * A * B + 27.0 * C) / 54.0
    roots = np.full(3, np.nan)
    if R * R < Q * Q * Q:
        theta = math.acos(max(-1.0, min(1.0, R / math.sqrt(Q * Q * Q))))
        sq = -2.0 * math.sqrt(Q)
        for k in range(3):
            roots[k] = sq * math.cos((theta + 2.0 * math.pi * k) / 3.0) - A / 3.0
    else:
        a = -math.copysign(1.0, R) * (abs(R) + math.sqrt(R * R - Q * Q * Q)) ** (1.0 / 3.0)
        b = Q / a if a != 0.0 else 0.0
        roots[0] = (a + b) - A / 3.0
    for k in range(3):
        s = roots[k]
        if s == s:
            for _ in range(2):
                d = (3.0 * s + 2.0 * A) * s + B
                if d == 0.0:
                    break
                s -= (((s + A) * s + B) * s + C) / d
            roots[k] = s
    return roots


@kernel
def deepest(kind, prm, o, i):
    """Segment parameter s in [0, 1] and the implicit value there; the value is < 0 iff o-i enters.

    Sphere, cylinder and ellipsoid: the closest point to the centre (axis)
    in scaled coordinates.  Torus: the minimum over [0, 1] of the quartic
    ``F(s) = (|x|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2)``, which has the sign
    of the tube value, among the ends and the real roots of F' inside.
    """
    if kind == SPHERE:
        return _deepest_sphere(o, i, prm[0])
    if kind == CYLINDER:
        return _deepest_sphere((o[0], o[1], 0.0), (i[0], i[1], 0.0), prm[0])
    if kind == ELLIPSOID:
        uo = (o[0] / prm[0], o[1] / prm[1], o[2] / prm[2])
        ui = (i[0] / prm[0], i[1] / prm[1], i[2] / prm[2])
        s, _ = _deepest_sphere(uo, ui, 1.0)
        u = axpy(s, sub(ui, uo), uo)
        return s, 0.5 * (dot(u, u) - 1.0)
    R, r = prm[0], prm[1]
    D = sub(i, o)
    a2, a1, a0 = dot(D, D), 2 * dot(o, D), dot(o, o) + R * R - r * r
    b2, b1, b0 = D[0] ** 2 + D[1] ** 2, 2 * (o[0] * D[0] + o[1] * D[1]), o[0] ** 2 + o[1] ** 2
    q4 = np.empty(5)  # (a2 s^2 + a1 s + a0)^2 - 4 R^2 (b2 s^2 + b1 s + b0), highest first
    q4[0] = a2 * a2
    q4[1] = a2 * a1 + a1 * a2
    q4[2] = a2 * a0 + a1 * a1 + a0 * a2 - 4 * R * R * b2
    q4[3] = a1 * a0 + a0 * a1 - 4 * R * R * b1
    q4[4] = a0 * a0 - 4 * R * R * b0
    best, fbest = 0.0, _polyval(q4, 0.0)
    f1 = _polyval(q4, 1.0)
    if f1 < fbest:
        best, fbest = 1.0, f1
    for root in _cubic_real_roots(4.0 * q4[0], 3.0 * q4[1], 2.0 * q4[2], q4[3]):
        if 0.0 < root < 1.0:
            fr = _polyval(q4, root)
            if fr < fbest:
                best, fbest = root, fr
    return best, value(kind, prm, axpy(best, D, o))


# --- vectorised, for the public Shape methods -------------------------------------------------
@kernel
def values(kind, prm, P):
    out = np.empty(P.shape[0])
    for k in range(P.shape[0]):
        out[k] = value(kind, prm, (P[k, 0], P[k, 1], P[k, 2]))
    return out


@kernel
def gradients(kind, prm, P):
    out = np.empty((P.shape[0], 3))
    for k in range(P.shape[0]):
        g = gradient(kind, prm, (P[k, 0], P[k, 1], P[k, 2]))
        out[k, 0], out[k, 1], out[k, 2] = g
    return out


@kernel
def hessians(kind, prm, P):
    out = np.empty((P.shape[0], 3, 3))
    for k in range(P.shape[0]):
        H = hessian(kind, prm, (P[k, 0], P[k, 1], P[k, 2]))
        for m in range(9):
            out[k, m // 3, m % 3] = H[m]
    return out


@kernel
def projections(kind, prm, scale, P, rtol, max_iterations):
    out = np.empty((P.shape[0], 3))
    for k in range(P.shape[0]):
        q = project(kind, prm, scale, (P[k, 0], P[k, 1], P[k, 2]), rtol, max_iterations)
        out[k, 0], out[k, 1], out[k, 2] = q
    return out
