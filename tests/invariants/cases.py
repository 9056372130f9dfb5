"""Random wrapping cases and the paper's scripted motions, drawn with the checker's own geometry.

- :func:`shell_cases`: both endpoints uniform by volume in the shell
  ``inner R <= |x - c| <= outer R`` around the vertex centroid c (R the
  largest vertex distance from it; the ellipsoid's centre and largest
  radius), kept when the segment O-I crosses the obstacle.  The same
  distribution as the project's benchmarks (wrapsim.wrap.cases) but drawn
  here independently.
- :func:`muscle_cases`: muscle-like endpoints: two random surface points
  (uniform by area), each pushed off the surface along its normal by a
  distance uniform in ``offset`` (0.5-4 cm), kept when both are outside at
  least half that distance from the surface and O-I crosses the obstacle.
- :func:`motion_direction`, :func:`motion_endpoints`: the paper's tangent,
  normal and bitangent motions (§2.4) from a contact result.
"""

from __future__ import annotations

import numpy as np

from .obstacles import obstacle_model

INNER, OUTER = 1.2, 3.0
OFFSET = (0.005, 0.04)
MAX_DRAWS = 200_000


def _centre_radius(m) -> tuple[np.ndarray, float]:
    if m.kind == "mesh":
        c = m.V.mean(axis=0)
        return c, float(np.linalg.norm(m.V - c, axis=1).max())
    return m.centre, float(m.radii.max())


def shell_cases(obstacle, n: int, rng: np.random.Generator, inner: float = INNER,
                outer: float = OUTER) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` pairs (O, I) in the shell around the obstacle whose segment crosses it."""
    if n < 0 or not 1.0 < inner < outer:
        raise ValueError(f"need n >= 0 and 1 < inner < outer; got n={n}, inner={inner}, outer={outer}")
    m = obstacle_model(obstacle)
    c, R = _centre_radius(m)
    out, draws = [], 0
    while len(out) < n:
        draws += 1
        if draws > MAX_DRAWS:
            raise RuntimeError(f"{MAX_DRAWS} draws gave only {len(out)} crossing pairs")
        d = rng.normal(size=(2, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        P = c + d * (R * np.cbrt(rng.uniform(inner**3, outer**3, size=2)))[:, None]
        if m.crosses(P[0], P[1]):
            out.append((P[0], P[1]))
    return out


def surface_samples(obstacle, k: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``k`` random surface points (uniform by area on meshes) and their unit outward normals."""
    m = obstacle_model(obstacle)
    if m.kind == "mesh":
        area = 0.5 * np.linalg.norm(np.cross(m.T[:, 1] - m.T[:, 0], m.T[:, 2] - m.T[:, 0]), axis=1)
        f = rng.choice(len(m.F), size=k, p=area / area.sum())
        r1, r2 = np.sqrt(rng.uniform(size=k)), rng.uniform(size=k)
        bary = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], axis=1)
        return np.einsum("ki,kij->kj", bary, m.T[f]), m.face_normals[f]
    d = rng.normal(size=(k, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    local = d * m.radii
    normal = local / m.radii**2
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return m.centre + local @ m.R.T, normal @ m.R.T


def muscle_cases(obstacle, n: int, rng: np.random.Generator,
                 offset: tuple[float, float] = OFFSET) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` muscle-like pairs (O, I): surface points pushed off along their normals, crossing the obstacle."""
    lo, hi = offset
    if n < 0 or not 0 < lo <= hi:
        raise ValueError(f"need n >= 0 and 0 < offset[0] <= offset[1]; got n={n}, offset={offset}")
    m = obstacle_model(obstacle)
    out, draws = [], 0
    while len(out) < n:
        draws += 1
        if draws > MAX_DRAWS:
            raise RuntimeError(f"{MAX_DRAWS} draws gave only {len(out)} muscle-like pairs")
        x, normal = surface_samples(m, 2, rng)
        h = rng.uniform(lo, hi, size=2)
        P = x + h[:, None] * normal
        if np.any(m.depth(P) > 0) or np.any(m.surface_distance(P) < 0.5 * h):
            continue
        if m.crosses(P[0], P[1]):
            out.append((P[0], P[1]))
    return out


MOTIONS = ("tangent", "normal", "bitangent")


def motion_direction(result, kind: str, endpoint: str = "origin") -> np.ndarray:
    """Unit direction of a paper motion (§2.4) for an endpoint of a contact result.

    tangent: from the endpoint towards its contact point (shortens the free
    piece); normal: minus the contact point's normal; bitangent: T x N at
    the contact point.
    """
    if not result.segments:
        raise ValueError("motion directions need a result in contact")
    if endpoint not in ("origin", "insertion"):
        raise ValueError(f"endpoint must be 'origin' or 'insertion'; got {endpoint!r}")
    p = result.segments[0].entry if endpoint == "origin" else result.segments[-1].exit
    end = np.asarray(result.origin if endpoint == "origin" else result.insertion)
    N, T = np.asarray(p.normal, float), np.asarray(p.tangent, float)
    if kind == "tangent":
        d = np.asarray(p.xyz) - end
    elif kind == "normal":
        d = -N
    elif kind == "bitangent":
        d = np.cross(T, N)
    else:
        raise ValueError(f"kind must be one of {MOTIONS}; got {kind!r}")
    norm = float(np.linalg.norm(d))
    if norm == 0:
        raise ValueError(f"the {kind} direction is zero for this result")
    return d / norm


def motion_endpoints(obstacle, result, kind: str, steps: int, step_length: float,
                     endpoint: str = "origin", clearance: float | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Endpoint pairs along a straight paper motion, stopping before the moving endpoint nears the surface.

    Returns up to ``steps`` pairs after the start (the start itself excluded).
    ``clearance`` (default a quarter of the mean edge on meshes, 1e-3 of the
    smallest radius on shapes) is the closest the moving endpoint may come.
    """
    m = obstacle_model(obstacle)
    if clearance is None:
        clearance = 0.25 * m.mean_edge if m.kind == "mesh" else 1e-3 * m.r_min
    d = motion_direction(result, kind, endpoint) * float(step_length)
    O, I = np.asarray(result.origin, float), np.asarray(result.insertion, float)
    moving = O if endpoint == "origin" else I
    k = np.arange(1, int(steps) + 1)
    track = moving + k[:, None] * d
    bad = (m.depth(track) > 0) | (m.surface_distance(track) < clearance)
    if bad.any():
        track = track[: int(np.argmax(bad))]
    return [(x, I) if endpoint == "origin" else (O, x) for x in track]
