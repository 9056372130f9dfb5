"""Drawing the surface segment P-Q (paper §2.2).

Two polylines are traced by walking along the negative gradient of a
distance field, one from P towards Q (on Q's field) and one from Q towards P
(on P's field); they are resampled at equal fractions of their length and
blended, P's trace weighted near P and Q's near Q, then put back on the
surface (onto the face plane of the nearer trace point).  Only for display:
lengths come from the distance fields.  Steps are one (n-1)-th of the chord,
at most one edge.
"""

from __future__ import annotations

import numpy as np

from ..mesh.surface import Surface
from .cache import model_of


def _trace(surface: Surface, start, target: tuple[int, np.ndarray], step: float,
           max_steps: int) -> tuple[np.ndarray, list[int]]:
    """Walk from ``start`` along the tangent field of the distance from ``target``.

    The field is evaluated face by face from the distance rows of the
    target's corners (the same stencils as the solver's tangents).
    """
    model = model_of(surface)
    walker, stencils, table = model.walker, model.stencils, model.table
    F, V = surface.faces, surface.vertices
    target_corners, target_bary = F[target[0]], target[1]
    target_xyz = target_bary @ V[target_corners]
    face, bary = start
    points, faces = [bary @ V[F[face]]], [face]
    for _ in range(max_steps):
        if np.linalg.norm(target_xyz - points[-1]) <= step:
            break
        cols, W = stencils[face]
        g = W @ (target_bary @ table.block(target_corners, cols))
        gn = np.linalg.norm(g, axis=1)
        T = walker.in_plane(face, -(bary / np.where(gn > 0, gn, np.inf)) @ g)
        n = np.linalg.norm(T)
        if n == 0:
            break
        face, bary, _ = walker.walk(face, bary, step * T / n)
        points.append(bary @ V[F[face]])
        faces.append(face)
    points.append(target_xyz)
    faces.append(faces[-1])
    return np.array(points), faces


def _resample(polyline: np.ndarray, fractions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points at the given fractions of arc length, and the index of the vertex before each."""
    seg = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0:
        return np.repeat(polyline[:1], len(fractions), axis=0), np.zeros(len(fractions), np.int64)
    points = np.stack([np.interp(fractions * s[-1], s, polyline[:, c]) for c in range(3)], axis=1)
    return points, np.clip(np.searchsorted(s, fractions * s[-1]), 0, len(polyline) - 1)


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
        return xP + fractions[:, None] * (xQ - xP)
    step = min(h, chord / (n - 1))
    max_steps = int(8 * chord / step) + 10
    A, faces_A = _trace(surface, P, Q, step, max_steps)
    B, faces_B = _trace(surface, Q, P, step, max_steps)
    A_pts, A_idx = _resample(A, fractions)
    B_pts, B_idx = _resample(B[::-1], fractions)
    faces_B = faces_B[::-1]
    blended = (1.0 - fractions)[:, None] * A_pts + fractions[:, None] * B_pts
    # Back onto the surface: the face plane of the trace that weighs more at each point.
    V, F, N = surface.vertices, surface.faces, surface.face_normals
    out = blended.copy()
    for k in range(1, n - 1):
        face = faces_A[A_idx[k]] if fractions[k] < 0.5 else faces_B[B_idx[k]]
        out[k] -= ((out[k] - V[F[face, 0]]) @ N[face]) * N[face]
    out[0], out[-1] = xP, xQ
    return out
