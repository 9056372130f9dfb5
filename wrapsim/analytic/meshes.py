"""Triangle-mesh twins of the analytic shapes, in the shape's local frame.

- Sphere and ellipsoid: the unit icosphere of ``subdivisions`` levels,
  scaled by the radius / semi-axes (``10 * 4**s + 2`` vertices).
- Cylinder: the infinite cylinder is cut to ``length`` (default 4 radii)
  centred on ``centre`` and closed by two flat caps (fans around a centre
  vertex); ``8 * 2**s`` vertices around, rings spaced about one
  circumferential edge apart.
- Torus: a regular grid of ``8 * 2**s`` vertices around the tube and about
  ``major / minor`` times as many around the axis.

All are closed, counter-clockwise seen from outside (outward normals).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import checks as _checks
from ..errors import InputError
from ..mesh.builtin import icosphere
from .implicit import CYLINDER, ELLIPSOID, SPHERE, TORUS


def mesh_of(shape, subdivisions: int, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
    """Local-frame vertices (n, 3) and faces (m, 3) of ``shape`` (see the module docstring)."""
    kind = shape._kind
    if isinstance(subdivisions, bool) or int(subdivisions) != subdivisions or subdivisions < 0:
        raise InputError(f"subdivisions must be a non-negative integer; got {subdivisions!r}")
    s = int(subdivisions)
    allowed = {"length"} if kind == CYLINDER else set()
    extra = set(kwargs) - allowed
    if extra:
        raise InputError(f"unknown to_mesh argument(s) for {type(shape).__name__}: {sorted(extra)}")
    if kind == SPHERE:
        V, F = icosphere(s)
        return V * shape.radius, F
    if kind == ELLIPSOID:
        V, F = icosphere(s)
        return V * shape.radii, F
    if kind == CYLINDER:
        length = kwargs.get("length")
        length = 4.0 * shape.radius if length is None else _checks.positive("length", length)
        return capped_cylinder(shape.radius, length, 8 * 2**s)
    if kind == TORUS:
        n_minor = 8 * 2**s
        n_major = max(3, int(math.ceil(n_minor * shape.major / shape.minor)))
        return torus_grid(shape.major, shape.minor, n_major, n_minor)
    raise InputError(f"no mesh for {type(shape).__name__}; expected a sphere, cylinder, ellipsoid or torus")


def capped_cylinder(radius: float, length: float, n_around: int) -> tuple[np.ndarray, np.ndarray]:
    """Closed cylinder of axis z from -length/2 to length/2 with flat caps."""
    h = 2 * math.pi * radius / n_around
    n_rings = max(2, int(math.ceil(length / h)) + 1)
    phi = 2 * math.pi * np.arange(n_around) / n_around
    z = np.linspace(-length / 2, length / 2, n_rings)
    ring = np.stack([radius * np.cos(phi), radius * np.sin(phi)], axis=1)
    V = np.concatenate([np.column_stack([ring, np.full(n_around, zk)]) for zk in z])
    bottom, top = len(V), len(V) + 1
    V = np.vstack([V, [0.0, 0.0, z[0]], [0.0, 0.0, z[-1]]])
    F = []
    for k in range(n_rings - 1):
        for j in range(n_around):
            a, b = k * n_around + j, k * n_around + (j + 1) % n_around
            c, d = a + n_around, b + n_around
            F += [[a, b, d], [a, d, c]]
    last = (n_rings - 1) * n_around
    for j in range(n_around):
        jn = (j + 1) % n_around
        F.append([bottom, jn, j])
        F.append([top, last + j, last + jn])
    return V, np.array(F, dtype=np.int64)


def torus_grid(major: float, minor: float, n_major: int, n_minor: int) -> tuple[np.ndarray, np.ndarray]:
    """Regular (n_major x n_minor) grid on the torus of axis z."""
    u = 2 * math.pi * np.arange(n_major) / n_major
    v = 2 * math.pi * np.arange(n_minor) / n_minor
    U, W = np.meshgrid(u, v, indexing="ij")
    rho = major + minor * np.cos(W)
    V = np.stack([rho * np.cos(U), rho * np.sin(U), minor * np.sin(W)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return V, F.astype(np.int64)
