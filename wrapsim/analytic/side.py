"""Which side of a shape a cable wraps on, as a direction perpendicular to the line O-I.

- With a ``hint`` (a point near the side to wrap, as OpenSim's contact hint):
  the direction from the line O-I to the hint.
- Without: the outward normal at the deepest point of the segment O-I (the
  point where the implicit function is smallest), made perpendicular to
  O-I.  On a sphere that is the direction from the centre to the line, so
  the cable takes the shorter arc of the great circle through O, I and the
  centre.
- When that is undefined (O, I and the centre collinear on a sphere or an
  ellipsoid; the segment through the axis of a cylinder) the path is not
  unique.  wrapsim then picks, deterministically, the local axis of the
  shape (x, then y, then z) least aligned with O-I, made perpendicular to
  it, and flags ``diagnostics["ambiguous_side"] = True``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import defaults
from ..errors import InputError
from .implicit import CYLINDER, TORUS


def perpendicular(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Component of v perpendicular to the unit vector ``axis``."""
    return v - (v @ axis) * axis


def side_direction(shape, o: np.ndarray, i: np.ndarray, hint_local: np.ndarray | None,
                   s_deep: float) -> tuple[np.ndarray, bool]:
    """Unit side direction (local frame, perpendicular to i - o) and whether it was ambiguous.

    Raises
    ------
    InputError
        When the hint lies on the line through the origin and the insertion.
    """
    u = i - o
    u = u / math.sqrt(u @ u)
    scale = shape.length_scale
    if hint_local is not None:
        d = perpendicular(hint_local - o, u)
        nd = math.sqrt(d @ d)
        if nd <= defaults.ANALYTIC_COLLINEAR_RTOL * scale:
            raise InputError(
                f"hint must not lie on the line through origin and insertion (it cannot pick a side); "
                f"got {shape._to_world(hint_local).tolist()}")
        return d / nd, False
    x = o + s_deep * (i - o)
    g = shape._gradient_local(x[None])[0]  # NaN on a centre or axis point: the kernels do not raise
    d = perpendicular(g, u) if np.all(np.isfinite(g)) else np.zeros(3)
    nd = math.sqrt(d @ d)
    if nd > 0.0 and _offset(shape, x, u) > defaults.ANALYTIC_COLLINEAR_RTOL * scale:
        return d / nd, False
    k = int(np.argmin(np.abs(u)))
    d = perpendicular(np.eye(3)[k], u)
    return d / math.sqrt(d @ d), True


def _offset(shape, x: np.ndarray, u: np.ndarray) -> float:
    """Distance of the deepest point from the shape's centre (its axis for a cylinder), across O-I.

    Where this vanishes, a centred shape offers no preferred side.  A torus
    has no such point on a segment that enters it, so it never counts.
    """
    if shape._kind == TORUS:
        return math.inf
    if shape._kind == CYLINDER:
        return math.hypot(x[0], x[1])
    w = perpendicular(x, u)
    return math.sqrt(w @ w)
