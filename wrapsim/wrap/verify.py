"""Verification of a wrapping path before it is reported ``ok``.

A converged residual is not enough: f = 0 also holds on paths that fold back,
pass through the bone or whose heat-method geodesic undercuts its own chord.
:func:`path_failure` checks a finished chain with plain geometry (segment and
triangle intersections, signed distances), sharing nothing with the Newton
solver but the points it produced:

1. every contact point lies on its surface (barycentric coordinates >= 0,
   summing to 1);
2. every geodesic is at least as long as its chord;
3. every free segment stays outside every obstacle, except that a segment
   tangent to the *interpolated* surface (the paper's smooth normals, eq. 4)
   may dip into the flat faces.  That dip is bounded by the sagitta between
   the faces and the smooth surface through their corners: a chord of
   length l on a circle of curvature kappa is l**2 kappa / 8 = l theta / 8
   inside it (theta the turning angle between the faces at the chord), and a
   line tangent to the circle through a point of the chord is at most that
   deep below the chords.  A free segment may be
   ``max(FREE_SEGMENT_DIP_FLOOR * h, FREE_SEGMENT_DIP * s(f))`` deep at face f,
   s(f) the largest l theta / 8 over f's edges and h the mean edge length
   (the floor absorbs the heat method's slightly tilted tangents: measured
   dips of converged tangent segments on the shipped bones are below 0.07 h);
   depth is sampled at ``defaults.FREE_SEGMENT_SAMPLES`` points of every
   stretch between two crossings;
4. the total length is at least |O - I|.

It returns what failed in words, or an empty string.
"""

from __future__ import annotations

import weakref

import numpy as np

from .. import defaults
from ..mesh.surface import Surface


def clip_to_bounds(surface: Surface, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of segment a-b inside the surface's bounding sphere (slightly enlarged), or None.

    Intersection tests sample the segment at the face scale; clipping first
    keeps them prompt for endpoints at any distance.
    """
    c, R = _bounds(surface)
    d = b - a
    dd = float(d @ d)
    if dd == 0.0:
        return None
    t0 = float(-(a - c) @ d / dd)
    closest = a + min(max(t0, 0.0), 1.0) * d
    if np.linalg.norm(closest - c) > R:
        return None
    half = np.sqrt(max(R * R - float(np.linalg.norm(a + t0 * d - c)) ** 2, 0.0) / dd)
    lo, hi = max(0.0, t0 - half), min(1.0, t0 + half)
    return a + lo * d, a + hi * d


def _bounds(surface: Surface) -> tuple[np.ndarray, float]:
    V = surface.vertices
    c = V.mean(axis=0)
    return c, float(np.linalg.norm(V - c, axis=1).max()) * (1.0 + defaults.BOUNDS_MARGIN) \
        + surface.mean_edge_length


def crossing_parameters(surface: Surface, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parameters t in [0, 1] where segment a-b meets faces of the surface, and those faces."""
    clipped = clip_to_bounds(surface, a, b)
    if clipped is None:
        return np.zeros(0), np.zeros(0, np.int64)
    faces = surface.locator.segment_crossings(*clipped)
    if len(faces) == 0:
        return np.zeros(0), faces
    tri = surface.vertices[surface.faces[faces]]
    d = b - a
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    n = np.cross(e1, e2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.einsum("ij,ij->i", tri[:, 0] - a, n) / (n @ d)
    keep = np.isfinite(t)
    return np.clip(t[keep], 0.0, 1.0), faces[keep]


_SAGITTA: "weakref.WeakKeyDictionary[Surface, np.ndarray]" = weakref.WeakKeyDictionary()


def face_sagitta(surface: Surface) -> np.ndarray:
    """Per face (m,), the largest ``l theta / 8`` over its edges (edge length l, turning angle theta)."""
    hit = _SAGITTA.get(surface)
    if hit is None:
        V, F, N, adj = surface.vertices, surface.faces, surface.face_normals, surface.face_adjacency
        a, b = V[np.roll(F, -1, axis=1)], V[np.roll(F, -2, axis=1)]   # edge opposite corner k
        lengths = np.linalg.norm(b - a, axis=2)                        # (m, 3)
        n1, n2 = N[:, None, :], N[adj]
        turning = np.arctan2(np.linalg.norm(np.cross(n1, n2), axis=2), np.einsum("mkc,mkc->mk", n1, n2))
        hit = _SAGITTA[surface] = (lengths * turning / 8.0).max(axis=1)
    return hit


def dip_allowance(surface: Surface, faces: np.ndarray) -> float:
    """How deep (m) a free segment tangent to the interpolated surface may dip at these faces."""
    s = float(face_sagitta(surface)[np.asarray(faces)].max())
    return max(defaults.FREE_SEGMENT_DIP_FLOOR * surface.mean_edge_length, defaults.FREE_SEGMENT_DIP * s)


def free_segment_depth(surface: Surface, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(depth, allowance): how deep segment a-b goes inside the surface (m, 0 if it stays out),
    sampled in each stretch between crossings, and the dip it may have there (the largest
    depth over allowance wins)."""
    t, faces = crossing_parameters(surface, a, b)
    if len(t) < 2:
        return 0.0, 0.0
    order = np.argsort(t)
    t, faces = t[order], faces[order]
    length = float(np.linalg.norm(b - a))
    gap = defaults.ON_SURFACE_RTOL * surface.mean_edge_length / max(length, 1e-300)
    depth, allowance, worst = 0.0, 0.0, -np.inf
    fractions = (np.arange(defaults.FREE_SEGMENT_SAMPLES) + 0.5) / defaults.FREE_SEGMENT_SAMPLES
    for k in range(len(t) - 1):
        if t[k + 1] - t[k] <= gap:
            continue
        d = max(-surface.signed_distance(a + (t[k] + s * (t[k + 1] - t[k])) * (b - a)) for s in fractions)
        if d <= 0.0:
            continue
        allowed = dip_allowance(surface, faces[k:k + 2])
        if d - allowed > worst:
            depth, allowance, worst = d, allowed, d - allowed
    return depth, allowance


def path_failure(surfaces: list[Surface], O: np.ndarray, I: np.ndarray, segments, length: float) -> str:
    """What is wrong with the path, or "" when it passes every check (module docstring).

    Parameters
    ----------
    surfaces : list of Surface
        The obstacles, indexed by ``segment.obstacle``.
    O, I : (3,) float
    segments : sequence of wrapsim.result.ContactSegment
        The contact segments in order.
    length : float
        The total length the solver would report.
    """
    rtol = defaults.VERIFY_RTOL
    for j, s in enumerate(segments):
        surface = surfaces[s.obstacle]
        for name, p in (("entry", s.entry), ("exit", s.exit)):
            b = p.bary
            on = b is not None and np.all(b >= -rtol) and abs(b.sum() - 1.0) <= rtol and \
                np.linalg.norm(b @ surface.vertices[surface.faces[p.face]] - p.xyz) <= rtol * surface.length_scale
            if not on:
                return f"contact {j} {name} {np.round(p.xyz, 6).tolist()} is not on obstacle {s.obstacle}"
        chord = float(np.linalg.norm(s.exit.xyz - s.entry.xyz))
        if s.geodesic_length < chord * (1.0 - rtol):
            return (f"contact {j}: geodesic {s.geodesic_length:.6g} m is shorter than its chord "
                    f"{chord:.6g} m")
    ends = [O] + [x for s in segments for x in (s.entry.xyz, s.exit.xyz)] + [I]
    for k in range(0, len(ends), 2):
        a, b = ends[k], ends[k + 1]
        for index, surface in enumerate(surfaces):
            depth, allowed = free_segment_depth(surface, a, b)
            if depth > allowed:
                return (f"free segment {k // 2} ({np.round(a, 6).tolist()} to {np.round(b, 6).tolist()}) "
                        f"is {depth:.3g} m inside obstacle {index} (allowed dip {allowed:.3g} m)")
    chord = float(np.linalg.norm(I - O))
    if length < chord * (1.0 - rtol):
        return f"length {length:.9g} m is shorter than |O - I| = {chord:.9g} m"
    return ""
