"""Random wrapping cases and scripted endpoint motions (paper §2.4).

The paper draws endpoints "such that the line segment connecting them
intersects" the obstacle; it does not give the distribution.  wrapsim draws
both endpoints uniformly by volume in the spherical shell between
``inner * R`` and ``outer * R`` around the surface's vertex centroid (R the
largest vertex distance from it) and keeps the pair when the segment
crosses the surface.  Every benchmark and the environment's reset use this.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

#: Shell radii, in units of the bounding radius R.
INNER, OUTER = 1.2, 3.0


def bounding_sphere(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Vertex centroid and the largest vertex distance from it."""
    c = vertices.mean(axis=0)
    return c, float(np.linalg.norm(vertices - c, axis=1).max())


def shell_points(rng: np.random.Generator, centre: np.ndarray, radius: float, size: int,
                 inner: float = INNER, outer: float = OUTER) -> np.ndarray:
    """``size`` points uniform by volume in the shell inner*radius <= r <= outer*radius."""
    d = rng.normal(size=(size, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u = rng.uniform(inner**3, outer**3, size=size)
    return centre + d * (radius * np.cbrt(u))[:, None]


def random_cases(obstacle, n: int, rng: np.random.Generator, *, inner: float = INNER, outer: float = OUTER,
                 max_draws: int = 1_000_000) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` endpoint pairs (O, I) whose segment crosses the obstacle.

    Parameters
    ----------
    obstacle : Surface or analytic shape
        Anything with ``segment_hits(a, b)`` and a bounding sphere
        (``vertices`` for meshes, ``bounding_sphere()`` for shapes).
    n : int
        Number of cases.
    rng : numpy.random.Generator
        Source of randomness (seed it for reproducible suites).
    """
    if n < 0:
        raise InputError(f"n must be non-negative; got {n}")
    if inner <= 1.0 or outer <= inner:
        raise InputError(f"the shell needs 1 < inner < outer; got inner={inner}, outer={outer}")
    if hasattr(obstacle, "vertices"):
        centre, radius = bounding_sphere(obstacle.vertices)
        hits = obstacle.locator.segment_hits
    else:
        centre, radius = obstacle.bounding_sphere()
        hits = obstacle.segment_hits
    out: list[tuple[np.ndarray, np.ndarray]] = []
    draws = 0
    while len(out) < n:
        O, I = shell_points(rng, centre, radius, 2, inner, outer)
        draws += 1
        if hits(O, I):
            out.append((O, I))
        if draws > max_draws:
            raise RuntimeError(f"drew {max_draws} pairs and found only {len(out)} crossing the obstacle")
    return out


def motion_direction(result, kind: str, endpoint: str = "origin") -> np.ndarray:
    """Unit direction of the paper's scripted motions (§2.4), from a contact result.

    ``tangent``: along the cable towards the surface, e_O = (P - O)/|P - O| for
    the origin (the straight segment shortens, the surface segment does
    not change); ``normal``: minus the surface normal at the nearer contact
    point (bends the path around the surface); ``bitangent``: the binormal
    B = T x N there (slides the path along the surface).  For the insertion
    the same with Q, I.
    """
    if not result.in_contact:
        raise InputError("motion directions need a path in contact with the surface")
    if endpoint not in ("origin", "insertion"):
        raise InputError(f"endpoint must be 'origin' or 'insertion'; got {endpoint!r}")
    point = result.entry if endpoint == "origin" else result.exit
    end = result.origin if endpoint == "origin" else result.insertion
    if kind == "tangent":
        d = point.xyz - end
    elif kind == "normal":
        d = -point.normal
    elif kind == "bitangent":
        d = point.binormal
    else:
        raise InputError(f"motion must be 'tangent', 'normal' or 'bitangent'; got {kind!r}")
    return d / np.linalg.norm(d)
