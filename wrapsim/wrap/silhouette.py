"""A global starting guess for P and Q: the shortest path through silhouette points.

At a valid wrap the straight segment O-P is tangent to the surface, so P lies
on the silhouette of the surface seen from O: where ``(x - O) . n`` changes
sign.  Sampling that curve on the mesh edges (and likewise Q on I's
silhouette) and picking the pair that minimizes

    |P - O| + d(P, Q) + |I - Q|

with d read from the distance table gives a guess near the globally shortest
path, whose straight segments are also checked not to pass through the
surface.  Marching started there converges in a few steps.  It is the
fallback when Marching from the closest points fails (thin, non-convex
bones); the paper's closest-point start stays the default.
"""

from __future__ import annotations

import numpy as np

from .. import defaults
from ..mesh.surface import Surface
from .global_stage import segments_clear
from .verify import face_spheres


def _silhouette(surface: Surface, eye: np.ndarray):
    """Points (face, bary, xyz) where the silhouette seen from ``eye`` crosses mesh edges."""
    V, N = surface.vertices, surface.vertex_normals
    s = np.einsum("ij,ij->i", V - eye, N)
    e = surface.edges
    cross = np.flatnonzero(s[e[:, 0]] * s[e[:, 1]] < 0)
    i, j = e[cross, 0], e[cross, 1]
    t = s[i] / (s[i] - s[j])
    xyz = V[i] + t[:, None] * (V[j] - V[i])
    return i, j, t, xyz


def silhouette_starts(surface: Surface, O: np.ndarray, I: np.ndarray, count: int | None = None) -> list:
    """Up to ``count`` starting pairs ((face, bary), (face, bary)) for P and Q, shortest first,
    whose straight segments stay outside the surface; empty when none is visible.

    Several, because near-degenerate cables (O-I passing close to a sphere's
    centre) have competing paths of nearly equal length, and Newton from the
    best-ranked pair may fold back."""
    count = defaults.SILHOUETTE_STARTS if count is None else count
    iP, jP, tP, xP = _silhouette(surface, O)
    iQ, jQ, tQ, xQ = _silhouette(surface, I)
    if len(tP) == 0 or len(tQ) == 0:
        return []
    table = surface.distance_table
    rows, r_inv = np.unique(np.concatenate([iP, jP]), return_inverse=True)
    cols, c_inv = np.unique(np.concatenate([iQ, jQ]), return_inverse=True)
    block = table.block(rows, cols)
    ri, rj = r_inv[:len(iP)], r_inv[len(iP):]
    ci, cj = c_inv[:len(iQ)], c_inv[len(iQ):]
    rows_P = (1 - tP)[:, None] * block[ri] + tP[:, None] * block[rj]   # rows interpolated first
    d = (1 - tQ)[None, :] * rows_P[:, ci] + tQ[None, :] * rows_P[:, cj]
    total = np.linalg.norm(xP - O, axis=1)[:, None] + d + np.linalg.norm(I - xQ, axis=1)[None, :]
    # Only the first SILHOUETTE_MAX_CHECKS pairs in the order are ever looked at.
    first = min(defaults.SILHOUETTE_MAX_CHECKS, total.size)
    order = np.argpartition(total, first - 1, axis=None)[:first]
    order = order[np.argsort(total.ravel()[order])]
    h = surface.mean_edge_length
    checked, found, used = 0, [], set()
    for flat in order:
        p, q = np.unravel_index(flat, total.shape)
        # The straight segments must stay outside: stop them a little short of the surface.
        a_end = xP[p] - 0.5 * h * (xP[p] - O) / np.linalg.norm(xP[p] - O)
        b_end = xQ[q] - 0.5 * h * (xQ[q] - I) / np.linalg.norm(xQ[q] - I)
        # Distinct candidates: skip pairs sharing a silhouette edge point with one already taken.
        if p not in used and q + len(tP) not in used and not _hits(surface, O, a_end) \
                and not _hits(surface, I, b_end):
            found.append((_on_face(surface, iP[p], jP[p], tP[p]), _on_face(surface, iQ[q], jQ[q], tQ[q])))
            used.update((p, q + len(tP)))
            if len(found) >= count:
                break
        checked += 1
        if checked >= defaults.SILHOUETTE_MAX_CHECKS:
            break
    return found


def _hits(surface: Surface, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether segment a-b touches the surface (the global stage's compiled segment test, over the
    faces' bounding spheres; exact at any distance)."""
    return not segments_clear(*face_spheres(surface), a[None], b[None])[0]


def _on_face(surface: Surface, i: int, j: int, t: float):
    """The point (1 - t) v_i + t v_j as (face, bary) in a face holding the edge."""
    F = surface.faces
    face = int(np.flatnonzero(np.any(F == i, axis=1) & np.any(F == j, axis=1))[0])
    bary = np.zeros(3)
    bary[int(np.flatnonzero(F[face] == i)[0])] = 1.0 - t
    bary[int(np.flatnonzero(F[face] == j)[0])] = t
    return face, bary
