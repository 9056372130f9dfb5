"""Random wrapping cases (paper §2.4); the scripted motions are in :mod:`wrapsim.wrap.motions`.

The paper draws endpoints "such that the line segment connecting them
intersects" the obstacle; it does not give the distribution.  wrapsim draws
both endpoints uniformly by volume in the spherical shell between
``inner * R`` and ``outer * R`` around the surface's vertex centroid (R the
largest vertex distance from it) and keeps the pair when the segment
crosses the surface.  Every benchmark and the environment's reset use this.
"""

from __future__ import annotations

import numpy as np

from .. import defaults
from ..checks import positive_int
from ..errors import ConvergenceError, InputError


def bounding_sphere(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Vertex centroid and the largest vertex distance from it."""
    c = vertices.mean(axis=0)
    return c, float(np.linalg.norm(vertices - c, axis=1).max())


def shell_points(rng: np.random.Generator, centre: np.ndarray, radius: float, size: int,
                 inner: float | None = None, outer: float | None = None) -> np.ndarray:
    """``size`` points uniform by volume in the shell inner*radius <= r <= outer*radius
    (defaults ``defaults.CASE_SHELL``)."""
    inner = defaults.CASE_SHELL[0] if inner is None else inner
    outer = defaults.CASE_SHELL[1] if outer is None else outer
    d = rng.normal(size=(size, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u = rng.uniform(inner**3, outer**3, size=size)
    return centre + d * (radius * np.cbrt(u))[:, None]


def random_cases(obstacle, n: int, rng: np.random.Generator, *, inner: float | None = None,
                 outer: float | None = None, max_draws: int | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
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
    inner, outer : float, optional
        Shell radii in units of the bounding radius (default ``defaults.CASE_SHELL``).
    max_draws : int, optional
        Give up after this many pairs (default ``defaults.CASE_MAX_DRAWS``).

    Raises
    ------
    InputError
        Bad n or shell radii.
    ConvergenceError
        ``max_draws`` pairs drawn and fewer than ``n`` crossed the obstacle.
    """
    inner = defaults.CASE_SHELL[0] if inner is None else inner
    outer = defaults.CASE_SHELL[1] if outer is None else outer
    max_draws = positive_int("max_draws", defaults.CASE_MAX_DRAWS if max_draws is None else max_draws)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise InputError(f"n must be a non-negative integer; got {n!r}")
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
            raise ConvergenceError(f"random_cases needs {n} pairs crossing the obstacle; "
                                   f"got {len(out)} in {max_draws} draws")
    return out
