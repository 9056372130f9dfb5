"""Is a result a physically possible cable?  Checks of one WrapResult against the obstacles.

:func:`violations` returns a list of :class:`Violation` (empty: valid).  It
reads only the result's public API (status, length, segments with their
entry/exit points, geodesic lengths and obstacle indices, free_segments(),
geodesic_points()) and the checker's own obstacle models.

Checks (names are the ``kind`` of a violation):

- ``failed_with_length``: a failed result (not status.ok) carries a finite
  length or contact segments.
- ``length_not_finite``: an ok result without a finite length.
- ``endpoint_inside``: O or I deeper than the inside tolerance.
- ``free_inside``: a straight piece enters an obstacle (depth beyond the
  tolerance of :mod:`.obstacles`); every obstacle is tested, not only the
  one the neighbouring contacts lie on.
- ``contact_off_surface``: an entry/exit point farther from its obstacle
  than the surface tolerance (meshes: the sagitta rule of :mod:`.obstacles`,
  since a solver may work on the interpolated surface), or (meshes) farther
  than that from where its face and barycentric coordinates put it.
- ``geodesic_below_chord``: a contact segment's geodesic_length shorter than
  the straight distance between its ends (impossible for any surface curve).
- ``polyline_off_surface``, ``polyline_ends``, ``polyline_length``: the drawn
  geodesic (geodesic_points) leaves the surface, does not run from entry to
  exit, or its length differs from geodesic_length by more than
  ``polyline_rtol`` (or is below its chord).
- ``below_straight``: the total is shorter than |O - I|.
- ``length_sum``: length differs from the free pieces plus the geodesics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import polyline_length
from .obstacles import obstacle_model

#: Relative slack of exact identities (length sum, chord comparisons): rounding only.
RTOL = 1e-9
#: Distance from the surface allowed for contact points and drawn geodesics on analytic shapes, as a
#: fraction of the smallest radius (meshes: see _surface_tol).
SURFACE_FRACTION_ANALYTIC = 1e-4
#: Drawn polyline length vs geodesic_length: the polyline samples the same curve, so it agrees
#: within the drawing's own resolution; 2 % is a generous bound (issue 9 saw 3x).
POLYLINE_RTOL = 0.02


@dataclass(frozen=True)
class Violation:
    """One failed check: what, by how much, against which limit, where."""

    kind: str
    value: float
    limit: float
    where: str = ""

    def __str__(self) -> str:
        return f"{self.kind} {self.where}: {self.value:.6g} (limit {self.limit:.6g})"


def models(obstacles) -> list:
    """The checker's models for an obstacle or a list of obstacles."""
    items = list(obstacles) if isinstance(obstacles, (list, tuple)) else [obstacles]
    return [obstacle_model(o) for o in items]


def _surface_tol(model, points) -> np.ndarray:
    """How far from the flat faces a point "on the surface" may be (m), per point.

    Meshes: the inside tolerance of :mod:`.obstacles` (max of 0.1 mean edge
    and 1.5 local sagittas): a solver may put contact points and geodesics
    on the interpolated smooth surface (e.g. Nagata patches, issue 9 §5),
    which departs from the flat faces by at most the sagitta.  Analytic
    shapes: SURFACE_FRACTION_ANALYTIC of the smallest radius.
    """
    points = np.atleast_2d(points)
    if model.kind == "mesh":
        return model.inside_tol(points)
    return np.full(len(points), SURFACE_FRACTION_ANALYTIC * model.r_min)


def violations(result, obstacles, *, check_polylines: bool = True, n: int = 64,
               polyline_rtol: float = POLYLINE_RTOL, originals=None) -> list[Violation]:
    """Every invariant the result breaks (empty list: a possible cable).

    Parameters
    ----------
    result : wrapsim.WrapResult
    obstacles : obstacle or list of obstacles
        What the result was solved over (wrapsim objects or checker models).
    check_polylines : bool
        Also check ``result.geodesic_points(obstacles, n)`` (needs the
        wrapsim obstacles themselves, given in ``originals`` when
        ``obstacles`` are models).
    n : int
        Points per drawn geodesic.
    polyline_rtol : float
        Allowed relative difference between a drawn geodesic's length and geodesic_length.
    originals : obstacle or list, optional
        The wrapsim obstacles for drawing, when ``obstacles`` are models.
    """
    ms = models(obstacles)
    out: list[Violation] = []
    if not result.status.ok:
        if math.isfinite(result.length) or result.segments:
            out.append(Violation("failed_with_length", float(result.length), math.nan,
                                 f"status {result.status.value}, {len(result.segments)} segments"))
        return out
    L = float(result.length)
    if not math.isfinite(L):
        return [Violation("length_not_finite", L, math.nan)]
    O, I = np.asarray(result.origin, float), np.asarray(result.insertion, float)
    for name, x in (("O", O), ("I", I)):
        for j, m in enumerate(ms):
            d = float(m.depth(x[None])[0])
            tol = float(m.inside_tol(x[None])[0])
            if d > tol:
                out.append(Violation("endpoint_inside", d, tol, f"{name} in obstacle {j}"))
    for k, (a, b) in enumerate(result.free_segments()):
        for j, m in enumerate(ms):
            depth, excess = m.segment_depth(a, b)
            if excess > 0:
                out.append(Violation("free_inside", depth, depth - excess, f"free segment {k}, obstacle {j}"))
    geodesics = 0.0
    for k, s in enumerate(result.segments):
        if not 0 <= s.obstacle < len(ms):
            out.append(Violation("bad_obstacle_index", s.obstacle, len(ms), f"segment {k}"))
            continue
        m = ms[s.obstacle]
        for end, p in (("entry", s.entry), ("exit", s.exit)):
            x = np.asarray(p.xyz, float)
            tol = float(_surface_tol(m, x)[0])
            d = float(m.surface_distance(x[None])[0])
            if d > tol:
                out.append(Violation("contact_off_surface", d, tol, f"segment {k} {end}"))
            if m.kind == "mesh" and p.face is not None and p.bary is not None:
                if not 0 <= p.face < len(m.F):
                    out.append(Violation("contact_off_surface", p.face, len(m.F), f"segment {k} {end}: face index"))
                else:
                    mismatch = float(np.linalg.norm(np.asarray(p.bary) @ m.T[p.face] - x))
                    if mismatch > tol:
                        out.append(Violation("contact_off_surface", mismatch, tol,
                                             f"segment {k} {end}: xyz vs face/bary"))
        chord = float(np.linalg.norm(np.asarray(s.exit.xyz) - np.asarray(s.entry.xyz)))
        g = float(s.geodesic_length)
        if not math.isfinite(g) or g < chord * (1 - RTOL) - 1e-15:
            out.append(Violation("geodesic_below_chord", g, chord, f"segment {k}"))
        geodesics += g
    straight = float(sum(np.linalg.norm(np.asarray(b) - np.asarray(a)) for a, b in result.free_segments()))
    total = straight + geodesics
    if abs(L - total) > RTOL * max(L, total) + 1e-15:
        out.append(Violation("length_sum", L, total, "length vs free pieces + geodesics"))
    chord = float(np.linalg.norm(I - O))
    if L < chord * (1 - RTOL) - 1e-15:
        out.append(Violation("below_straight", L, chord, "|O - I|"))
    if check_polylines and result.segments:
        draw = originals if originals is not None else obstacles
        try:
            lines = result.geodesic_points(draw, n)
        except Exception as e:  # noqa: BLE001 - any failure to draw is a finding
            out.append(Violation("polyline_error", math.nan, math.nan, f"{type(e).__name__}: {e}"[:200]))
            lines = []
        for k, (s, line) in enumerate(zip(result.segments, lines)):
            m = ms[s.obstacle]
            line = np.asarray(line, float)
            if line.ndim != 2 or line.shape[1] != 3 or len(line) < 2:
                out.append(Violation("polyline_ends", math.nan, math.nan, f"segment {k}: shape {line.shape}"))
                continue
            excess = m.surface_distance(line) - _surface_tol(m, line)
            worst = int(np.argmax(excess))
            if excess[worst] > 0:
                tol = float(_surface_tol(m, line[worst])[0])
                out.append(Violation("polyline_off_surface", float(excess[worst]) + tol, tol, f"segment {k}"))
            tol = float(_surface_tol(m, line[[0, -1]]).min())
            ends = max(float(np.linalg.norm(line[0] - s.entry.xyz)), float(np.linalg.norm(line[-1] - s.exit.xyz)))
            if ends > tol:
                out.append(Violation("polyline_ends", ends, tol, f"segment {k}"))
            pl = polyline_length(line)
            g = float(s.geodesic_length)
            if abs(pl - g) > polyline_rtol * max(g, 1e-12) + tol:
                out.append(Violation("polyline_length", pl, g, f"segment {k} (polyline vs geodesic_length)"))
    return out


def is_valid(result, obstacles, **kw) -> bool:
    """True when :func:`violations` finds nothing."""
    return not violations(result, obstacles, **kw)
