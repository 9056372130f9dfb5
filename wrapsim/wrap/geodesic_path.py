"""Drawing the surface segment P-Q (paper §2.2).

Two polylines are traced by walking along the negative gradient of a
distance field, one from P towards Q (on Q's field) and one from Q towards P
(on P's field); they are resampled at equal fractions of their length and
blended, P's trace weighted near P and Q's near Q, then put back on the
surface.  Only for display: lengths come from the distance fields.
"""

from __future__ import annotations

import numpy as np

from ..mesh.surface import Surface


def _field_tangents(surface: Surface, face: int, bary: np.ndarray) -> np.ndarray:
    """Vertex tangents (n, 3) pointing towards the point (face, bary)."""
    rows = surface.distance_table.rows(surface.faces[face]).astype(np.float64)
    return surface.tangents_of(bary @ rows)


def _trace(surface: Surface, start, target_xyz: np.ndarray, tangents: np.ndarray, step: float,
           max_steps: int) -> np.ndarray:
    from .walk import frames_of

    frames = frames_of(surface)
    face, bary = start
    points = [bary @ surface.vertices[surface.faces[face]]]
    for _ in range(max_steps):
        if np.linalg.norm(target_xyz - points[-1]) <= step:
            break
        T = bary @ tangents[surface.faces[face]]
        T = frames.in_plane(face, T)
        n = np.linalg.norm(T)
        if n == 0:
            break
        face, bary, _ = frames.walk(face, bary, step * T / n)
        points.append(bary @ surface.vertices[surface.faces[face]])
    points.append(target_xyz)
    return np.array(points)


def _resample(polyline: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    seg = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0:
        return np.repeat(polyline[:1], len(fractions), axis=0)
    return np.stack([np.interp(fractions * s[-1], s, polyline[:, c]) for c in range(3)], axis=1)


def trace_geodesic(surface: Surface, P: tuple[int, np.ndarray], Q: tuple[int, np.ndarray], n: int = 32) -> np.ndarray:
    """Polyline (n, 3) on the surface from P to Q, first point P, last point Q.

    Parameters
    ----------
    surface : Surface
    P, Q : (face, bary)
        The contact points.
    n : int
        Number of points, at least 2.
    """
    n = max(int(n), 2)
    xP = P[1] @ surface.vertices[surface.faces[P[0]]]
    xQ = Q[1] @ surface.vertices[surface.faces[Q[0]]]
    chord = float(np.linalg.norm(xQ - xP))
    fractions = np.linspace(0.0, 1.0, n)
    h = surface.mean_edge_length
    if chord <= 2.0 * h:
        blended = xP + fractions[:, None] * (xQ - xP)
    else:
        step = min(0.5 * h, chord / 8.0)
        max_steps = int(8 * chord / step) + 10
        from_P = _trace(surface, P, xQ, _field_tangents(surface, *Q), step, max_steps)
        from_Q = _trace(surface, Q, xP, _field_tangents(surface, *P), step, max_steps)[::-1]
        A, B = _resample(from_P, fractions), _resample(from_Q, fractions)
        blended = (1.0 - fractions)[:, None] * A + fractions[:, None] * B
    out = np.array([surface.closest_point(x).xyz for x in blended[1:-1]]).reshape(-1, 3)
    return np.vstack([xP, out, xQ])
