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
   ``max(FREE_SEGMENT_DIP_FLOOR * h, FREE_SEGMENT_DIP * s)`` deep at a
   sample point, s the smallest of s(f) over the face nearest to it, the
   faces where its stretch of the segment enters and leaves the solid, and
   the faces sharing a vertex with those, s(f)
   the largest l theta / 8 over f's edges and h the mean edge length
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
from ..compiled import frozen, kernel
from ..mesh.surface import Surface
from .global_stage import inside


@kernel
def _norm(a):
    """|a| as ``np.linalg.norm`` computes it for a vector (sqrt of the BLAS dot: the same bits)."""
    return np.sqrt(np.dot(a, a))


@kernel
def clip_kernel(bounds, a, b):
    """The parameters (lo, hi) of the part of segment a-b inside the sphere ``bounds`` (centre, radius),
    or (1, 0) when none is (or a = b); with numpy's products, so the same bits as numpy's formulas."""
    c, R = bounds[0:3], bounds[3]
    d = b - a
    dd = np.dot(d, d)
    if dd == 0.0:
        return 1.0, 0.0
    t0 = np.dot(-(a - c), d) / dd
    closest = a + min(max(t0, 0.0), 1.0) * d
    if _norm(closest - c) > R:
        return 1.0, 0.0
    half = np.sqrt(max(R * R - _norm(a + t0 * d - c) ** 2, 0.0) / dd)
    return max(0.0, t0 - half), min(1.0, t0 + half)


def clip_to_bounds(surface: Surface, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of segment a-b inside the surface's bounding sphere (slightly enlarged), or None.

    Intersection tests sample the segment at the face scale; clipping first
    keeps them prompt for endpoints at any distance.
    """
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    lo, hi = clip_kernel(bounds(surface), a, b)
    if lo > hi:
        return None
    d = b - a
    return a + lo * d, a + hi * d


_BOUNDS: "weakref.WeakKeyDictionary[Surface, np.ndarray]" = weakref.WeakKeyDictionary()


def bounds(surface: Surface) -> np.ndarray:
    """(c0, c1, c2, R): the surface's bounding sphere about its vertex mean, enlarged by
    ``BOUNDS_MARGIN`` and one mean edge length; computed once per surface (read-only)."""
    hit = _BOUNDS.get(surface)
    if hit is None:
        V = surface.vertices
        c = V.mean(axis=0)
        R = float(np.linalg.norm(V - c, axis=1).max()) * (1.0 + defaults.BOUNDS_MARGIN) + surface.mean_edge_length
        hit = _BOUNDS[surface] = frozen(np.append(c, R), np.float64)
    return hit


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


_RING_SAGITTA: "weakref.WeakKeyDictionary[Surface, np.ndarray]" = weakref.WeakKeyDictionary()


def ring_sagitta(surface: Surface) -> np.ndarray:
    """Per face (m,), the smallest :func:`face_sagitta` over the faces sharing a vertex with it.

    Which face is nearest to a point deep under a sharp ridge is a tie between
    the ridge's two sides (and their neighbours), so the dip allowed there is
    the smallest over that neighbourhood, not the sagitta of whichever face
    wins the tie.
    """
    hit = _RING_SAGITTA.get(surface)
    if hit is None:
        F, s = surface.faces, face_sagitta(surface)
        at_vertex = np.full(surface.n_vertices, np.inf)
        for c in range(3):
            np.minimum.at(at_vertex, F[:, c], s)
        hit = _RING_SAGITTA[surface] = at_vertex[F].min(axis=1)
    return hit


def dip_allowance(surface: Surface, faces) -> float:
    """How deep (m) a free segment tangent to the interpolated surface may dip below these
    faces (the smallest sagitta over them and the faces sharing a vertex with them)."""
    s = float(ring_sagitta(surface)[np.asarray(faces)].min())
    return max(defaults.FREE_SEGMENT_DIP_FLOOR * surface.mean_edge_length, defaults.FREE_SEGMENT_DIP * s)


@kernel
def _nearest_face_kernel(V, F, centroids, radii, X):  # pragma: no cover - compiled
    """Unsigned distance of each point X[k] to the closed mesh and the face where it is attained.

    Faces whose bounding sphere is farther than the best distance so far are
    skipped; the others get the exact point-triangle distance (Ericson,
    Real-Time Collision Detection, 5.1.5).
    """
    out_d = np.empty(X.shape[0])
    out_f = np.empty(X.shape[0], np.int64)
    for k in range(X.shape[0]):
        px, py, pz = X[k, 0], X[k, 1], X[k, 2]
        best, best_f = np.inf, -1
        for f in range(F.shape[0]):
            cx, cy, cz = centroids[f, 0] - px, centroids[f, 1] - py, centroids[f, 2] - pz
            lower = np.sqrt(cx * cx + cy * cy + cz * cz) - radii[f]
            if lower >= best:
                continue
            a, b, c = F[f, 0], F[f, 1], F[f, 2]
            abx, aby, abz = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
            acx, acy, acz = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
            apx, apy, apz = px - V[a, 0], py - V[a, 1], pz - V[a, 2]
            d1 = abx * apx + aby * apy + abz * apz
            d2 = acx * apx + acy * apy + acz * apz
            bpx, bpy, bpz = px - V[b, 0], py - V[b, 1], pz - V[b, 2]
            d3 = abx * bpx + aby * bpy + abz * bpz
            d4 = acx * bpx + acy * bpy + acz * bpz
            cpx, cpy, cpz = px - V[c, 0], py - V[c, 1], pz - V[c, 2]
            d5 = abx * cpx + aby * cpy + abz * cpz
            d6 = acx * cpx + acy * cpy + acz * cpz
            va = d3 * d6 - d5 * d4
            vb = d5 * d2 - d1 * d6
            vc = d1 * d4 - d3 * d2
            if d1 <= 0.0 and d2 <= 0.0:
                u, v = 0.0, 0.0
            elif d3 >= 0.0 and d4 <= d3:
                u, v = 1.0, 0.0
            elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
                u, v = d1 / (d1 - d3), 0.0
            elif d6 >= 0.0 and d5 <= d6:
                u, v = 0.0, 1.0
            elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
                u, v = 0.0, d2 / (d2 - d6)
            elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
                w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
                u, v = 1.0 - w, w
            else:
                denom = 1.0 / (va + vb + vc)
                u, v = vb * denom, vc * denom
            qx = V[a, 0] + u * abx + v * acx - px
            qy = V[a, 1] + u * aby + v * acy - py
            qz = V[a, 2] + u * abz + v * acz - pz
            dist = np.sqrt(qx * qx + qy * qy + qz * qz)
            if dist < best:
                best, best_f = dist, f
        out_d[k] = best
        out_f[k] = best_f
    return out_d, out_f


_SPHERES: "weakref.WeakKeyDictionary[Surface, tuple]" = weakref.WeakKeyDictionary()


def face_spheres(surface: Surface) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(V, F, centroids, radii): the mesh as contiguous arrays and its faces' bounding spheres
    (what the compiled segment and distance tests take), built once per surface."""
    hit = _SPHERES.get(surface)
    if hit is None:
        # Writable copies: a read-only array is another numba type, i.e. another compile of the kernels
        # the global stage already compiled for its own (writable) copies.
        V = np.array(surface.vertices, dtype=np.float64, order="C")
        F = np.array(surface.faces, dtype=np.int64, order="C")
        tri = V[F]
        cen = tri.mean(axis=1)
        hit = _SPHERES[surface] = (V, F, cen, np.linalg.norm(tri - cen[:, None], axis=2).max(axis=1))
    return hit


def nearest_faces(surface: Surface, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unsigned distances (k,) of points X (k, 3) to the surface and the nearest faces (k,)."""
    return _nearest_face_kernel(*face_spheres(surface), np.ascontiguousarray(X, dtype=np.float64))


def free_segment_depth(surface: Surface, a: np.ndarray, b: np.ndarray, *, a_outside: bool = False) -> tuple[float, float]:
    """(depth, allowance): how deep segment a-b goes inside the surface (m, 0 if it stays out)
    and the dip it may have there (the stretch with the largest depth over allowance wins).

    The segment is cut at its face crossings; the first stretch is outside
    when ``a_outside`` (a is an endpoint), else one signed distance at its
    middle decides, as for every other stretch.  Each inside stretch is
    sampled at ``defaults.FREE_SEGMENT_SAMPLES`` evenly spaced points.  A
    stretch whose points are all within the dip floor of a crossing (a point
    on the surface) cannot be deeper than that: it is not sampled, and its
    depth is reported as that bound.
    """
    t, faces = crossing_parameters(surface, a, b)
    if len(t) == 0:
        return 0.0, 0.0
    order = np.argsort(t)
    t, faces = t[order], faces[order]
    length = float(np.linalg.norm(b - a))
    h = surface.mean_edge_length
    gap = defaults.ON_SURFACE_RTOL * h / max(length, 1e-300)
    keep = np.concatenate([[True], np.diff(t) > gap])  # one crossing where a segment meets an edge or vertex
    t, faces = t[keep], faces[keep]
    # Stretches: [0, t0], [t0, t1], ..., [t_last, 1].
    bounds = np.concatenate([[0.0], t, [1.0]])
    many = (np.arange(defaults.FREE_SEGMENT_SAMPLES) + 0.5) / defaults.FREE_SEGMENT_SAMPLES
    floor = defaults.FREE_SEGMENT_DIP_FLOOR * h
    depth, allowance, worst = 0.0, 0.0, -np.inf
    for k in range(len(bounds) - 1):
        lo, hi = bounds[k], bounds[k + 1]
        if hi - lo <= gap or (k == 0 and a_outside):
            continue
        # A point of the stretch is no deeper than its distance to a crossing (a surface point):
        # a stretch too short to reach below the dip floor needs no distance query.
        reach = (hi - lo) * length * (0.5 if 0 < k < len(bounds) - 2 else 1.0)
        if reach <= floor:
            if reach - floor > worst:
                depth, allowance, worst = reach, floor, reach - floor
            continue
        # The stretch meets no face between its ends: it is all inside or all outside, and a ray from
        # its middle in a generic direction tells which (counting the segment's own crossings would
        # miscount where it passes an edge or a vertex).
        V, F = face_spheres(surface)[:2]
        if inside(V, F, (a + 0.5 * (lo + hi) * (b - a))[None])[0]:
            # The faces the stretch enters and leaves by bound its dip too: deep inside a thin ridge the
            # nearest face is ambiguous (either side), and its sagitta may be the ridge's large one.
            crossed = [int(faces[j]) for j in (k - 1, k) if 0 <= j < len(faces)]
            dist, nearest = nearest_faces(surface, a + (lo + many[:, None] * (hi - lo)) * (b - a))
            for d, face in zip(dist, nearest):
                allowed = dip_allowance(surface, [int(face)] + crossed)
                if d - allowed > worst:
                    depth, allowance, worst = float(d), allowed, float(d) - allowed
    return depth, allowance


def free_segments(O, I, segments) -> list[tuple[np.ndarray, np.ndarray, set]]:
    """The free segments (start, end, obstacles they are tangent to at a contact end) of a chain.

    Tangent: the segment's direction is orthogonal to the contact point's
    normal within ``defaults.NEWTON_STALL_TOL``.
    """
    ends = [(O, None)] + [x for s in segments for x in ((s.entry, s.obstacle), (s.exit, s.obstacle))] + [(I, None)]
    out = []
    for k in range(0, len(ends), 2):
        (p, i), (q, j) = ends[k], ends[k + 1]
        a = p if i is None else p.xyz
        b = q if j is None else q.xyz
        d = b - a
        n = float(np.linalg.norm(d))
        tangent = set()
        for point, index in ((p, i), (q, j)):
            if index is not None and n > 0 and abs(d @ point.normal) / n <= defaults.NEWTON_STALL_TOL:
                tangent.add(index)
        out.append((a, b, tangent))
    return out


def path_failure(surfaces: list[Surface], O: np.ndarray, I: np.ndarray, segments, length: float, *,
                 free_checked: bool = False) -> str:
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
    free_checked : bool
        The caller has just measured every free segment against every
        obstacle with :func:`free_segment_depth` (the solver's touch-down
        scan does); check 3 is skipped.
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
    for k, (a, b, on) in enumerate(() if free_checked else free_segments(O, I, segments)):
        for index, surface in enumerate(surfaces):
            if surface.is_smooth_convex and index in on:
                continue  # a segment tangent to a convex surface at one end does not enter it
            depth, allowed = free_segment_depth(surface, a, b, a_outside=k == 0)
            if depth > allowed:
                return (f"free segment {k} ({np.round(a, 6).tolist()} to {np.round(b, 6).tolist()}) "
                        f"is {depth:.3g} m inside obstacle {index} (allowed dip {allowed:.3g} m)")
    chord = float(np.linalg.norm(I - O))
    if length < chord * (1.0 - rtol):
        return f"length {length:.9g} m is shorter than |O - I| = {chord:.9g} m"
    return ""
