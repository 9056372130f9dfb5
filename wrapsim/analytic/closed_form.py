"""Closed-form wrapping on a sphere and on an infinite cylinder.

Sphere: the path lies in the plane through O, I and the centre.  Its
straight parts are tangent to the great circle of that plane: from a point
at distance ``d`` from the centre the tangent points are
``(r^2/d^2) o +- r sqrt(1 - r^2/d^2) u`` (u the in-plane unit normal to o);
the side picks the sign, and the geodesic is the arc from P to Q in the
direction the cable travels.

Cylinder: project along the axis.  In the cross-section the path is the
circle case above; unrolled, the whole path is a straight line, so the
axial coordinate grows linearly with the projected arc length and the
geodesic is a helix.

Both work in the shape's local frame and return the geodesic parameters
(P, t, length) that :mod:`wrapsim.analytic.path` turns into a result.  The
public :func:`sphere_wrap` and :func:`cylinder_wrap` are the reference
solutions the mesh solver and the Newton solver are measured against.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import checks as _checks
from ..errors import InputError
from ..result import Status, WrapResult
from . import path as _path
from .shapes import Cylinder, Sphere
from .side import perpendicular, side_direction


def _tangent_point(o: np.ndarray, r: float, side: np.ndarray) -> np.ndarray:
    """Tangent point from o to the circle of radius r about 0 in the plane of o and side."""
    dd = o @ o
    u = perpendicular(side, o / math.sqrt(dd))
    u /= math.sqrt(u @ u)
    return (r * r / dd) * o + r * math.sqrt(max(0.0, 1.0 - r * r / dd)) * u


def _arc_angle(P: np.ndarray, T: np.ndarray, Q: np.ndarray) -> float:
    """Angle from P to Q about 0, travelling from P along T, in [0, 2 pi)."""
    k = np.cross(P, T)
    phi = math.atan2(k @ np.cross(P, Q) / math.sqrt(k @ k), P @ Q)
    return phi if phi >= 0.0 else phi + 2 * math.pi


def _sphere_side(o: np.ndarray, i: np.ndarray, side: np.ndarray) -> np.ndarray:
    """The in-plane side direction sigma of the sphere solution chosen by ``side``."""
    u = (i - o) / np.linalg.norm(i - o)
    x = perpendicular(o, u)  # closest point of the line to the centre
    nx = np.linalg.norm(x)
    if nx == 0.0 or abs(side @ x) <= 1e-12 * nx:
        return side if nx == 0.0 else x / nx
    return np.sign(side @ x) * x / nx


def sphere_params(radius: float, o: np.ndarray, i: np.ndarray, side: np.ndarray):
    """Geodesic parameters (P, t, length) of the sphere wrap on ``side`` (local frame)."""
    sigma = _sphere_side(o, i, side)
    P = _tangent_point(o, radius, sigma)
    Q = _tangent_point(i, radius, sigma)
    t = (P - o) / np.linalg.norm(P - o)
    return P, t, radius * _arc_angle(P, t, Q)


def cylinder_params(radius: float, o: np.ndarray, i: np.ndarray, side: np.ndarray):
    """Geodesic parameters (P, t, length) of the cylinder wrap on ``side`` (local frame, axis z)."""
    o2 = np.array([o[0], o[1], 0.0])
    i2 = np.array([i[0], i[1], 0.0])
    s2 = np.array([side[0], side[1], 0.0])
    if s2 @ s2 == 0.0:
        s2 = perpendicular(np.array([1.0, 0.0, 0.0]), (i2 - o2) / np.linalg.norm(i2 - o2))
    sigma = _sphere_side(o2, i2, s2)
    P2 = _tangent_point(o2, radius, sigma)
    Q2 = _tangent_point(i2, radius, sigma)
    a = np.linalg.norm(P2 - o2)
    T2 = (P2 - o2) / a
    arc = radius * _arc_angle(P2, T2, Q2)
    c = np.linalg.norm(i2 - Q2)
    S = a + arc + c
    dz = i[2] - o[2]
    P = np.array([P2[0], P2[1], o[2] + dz * a / S])
    t = np.array([T2[0] * S, T2[1] * S, dz]) / math.hypot(S, dz)
    return P, t, arc * math.hypot(S, dz) / S


def _closed_form(shape, params, origin: Any, insertion: Any, hint: Any) -> WrapResult:
    O, I, o, i = _path.check_endpoints(shape, origin, insertion)
    h = None if hint is None else shape._to_local(_checks.point("hint", hint))
    s, v = shape._deepest_local(o, i)
    if v >= 0.0:
        return _path.no_contact(shape, O, I, {"method": "closed_form"})
    side, ambiguous = side_direction(shape, o, i, h, s)
    P, t, length = params(shape.radius, o, i, side)
    ev = _path.evaluate_at(shape, o, i, P, t, length)
    out = np.empty(_path.OUT_SIZE)
    valid = _path.summary(ev, shape.centre, shape.rotation, O, I, out)
    return _path.to_result(shape, O, I, out, Status.CONVERGED if valid else Status.INVALID_PATH, 0, valid,
                           {"method": "closed_form", "ambiguous_side": ambiguous})


def sphere_wrap(centre: Any, radius: float, origin: Any, insertion: Any, *, hint: Any = None) -> WrapResult:
    """Closed-form wrapping over a sphere: the reference solution.

    Parameters
    ----------
    centre : (3,) float
        Sphere centre (metres).
    radius : float
        Radius (metres), > 0.
    origin, insertion : (3,) float
        Endpoints O and I (metres), outside the sphere.
    hint : (3,) float, optional
        A point on the side to wrap.  Without it the result is the shortest
        path: the shorter arc of the great circle in the plane of O, I and the
        centre.  With it, the arc on the hint's side of the line O-I (the long
        way round when the hint is on the far side).

    Returns
    -------
    WrapResult
        Status CONVERGED (0 iterations; ``residual`` evaluated at the returned
        P and Q) or NO_CONTACT.  When O, I and the centre are collinear the
        shortest path is not unique: without a hint the plane is picked
        deterministically (see :mod:`wrapsim.analytic.side`) and
        ``diagnostics["ambiguous_side"]`` is True.

    Raises
    ------
    InputError
        For a bad radius, centre, endpoint (non-finite or inside) or hint.
    """
    return _closed_form(Sphere(radius, centre), sphere_params, origin, insertion, hint)


def cylinder_wrap(cylinder, origin: Any, insertion: Any, *, hint: Any = None) -> WrapResult:
    """Closed-form wrapping over an infinite :class:`~wrapsim.analytic.Cylinder` (a helix).

    Without a hint the side is the one the segment O-I passes on (seen along
    the axis), which gives the shorter way round; otherwise as for
    :func:`sphere_wrap`.
    """
    if not isinstance(cylinder, Cylinder):
        raise InputError(f"cylinder must be a wrapsim.analytic.Cylinder; got {type(cylinder).__name__}")
    return _closed_form(cylinder, cylinder_params, origin, insertion, hint)
