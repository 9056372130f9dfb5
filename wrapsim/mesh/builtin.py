"""Built-in surfaces: unit icospheres and the stretched-icosphere ellipsoid.

- ``sphere-162``, ``sphere-642``, ``sphere-2562``, ``sphere-10242``,
  ``sphere-40962``: unit icospheres of 2 to 6 subdivisions (``n`` vertices,
  ``2n - 4`` faces).
- ``ellipsoid``: ``sphere-2562`` scaled by :data:`ELLIPSOID_RADII`
  (2562 vertices, 5120 faces).

The paper's ellipsoid (§2.4) is an icosahedral sphere of 2562 vertices
stretched along its axes; the paper does not give the radii, wrapsim uses
:data:`ELLIPSOID_RADII` (metres, along x, y, z).
"""

from __future__ import annotations

import numpy as np

from ..checks import non_negative_int
from ..errors import InputError

#: Semi-axes of the built-in ``ellipsoid`` along x, y and z, in metres.
ELLIPSOID_RADII = (1.0, 0.75, 0.5)

_SPHERE_LEVELS = {162: 2, 642: 3, 2562: 4, 10242: 5, 40962: 6}


def icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit icosphere made by repeated 4-to-1 subdivision of an icosahedron.

    Parameters
    ----------
    subdivisions : int
        Number of subdivisions, >= 0; gives ``10 * 4**s + 2`` vertices.

    Returns
    -------
    V : (n, 3) float64
        Vertices on the unit sphere.
    F : (m, 3) int64
        Faces, counter-clockwise seen from outside (outward normals).
    """
    subdivisions = non_negative_int("subdivisions", subdivisions)
    g = (1.0 + 5.0**0.5) / 2.0
    V = np.array(
        [[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0],
         [0, -1, g], [0, 1, g], [0, -1, -g], [0, 1, -g],
         [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]],
        dtype=np.float64,
    )
    F = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
         [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
         [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
         [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]],
        dtype=np.int64,
    )
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    for _ in range(subdivisions):
        V, F = _subdivide_on_sphere(V, F)
    return V, F


def _subdivide_on_sphere(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split every face in four through its edge midpoints, projected to the unit sphere."""
    edges = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    unique, inverse = np.unique(key, axis=0, return_inverse=True)
    mid = V[unique[:, 0]] + V[unique[:, 1]]
    mid /= np.linalg.norm(mid, axis=1, keepdims=True)
    m = len(F)
    e01, e12, e20 = (inverse.reshape(3, m) + len(V))
    a, b, c = F.T
    F_new = np.concatenate([
        np.stack([a, e01, e20], axis=1),
        np.stack([b, e12, e01], axis=1),
        np.stack([c, e20, e12], axis=1),
        np.stack([e01, e12, e20], axis=1),
    ])
    return np.vstack([V, mid]), F_new


def builtin_names() -> list[str]:
    """Names accepted by :func:`builtin_arrays`."""
    return [f"sphere-{n}" for n in _SPHERE_LEVELS] + ["ellipsoid"]


def builtin_arrays(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a built-in surface (see the module table)."""
    if name == "ellipsoid":
        V, F = icosphere(4)
        return V * np.asarray(ELLIPSOID_RADII), F
    if name.startswith("sphere-"):
        count = name.removeprefix("sphere-")
        if count.isdigit() and int(count) in _SPHERE_LEVELS:
            return icosphere(_SPHERE_LEVELS[int(count)])
    raise InputError(f"unknown built-in surface {name!r}; expected one of {builtin_names()}")


def builtin_shape(name: str, scale: float = 1.0) -> dict:
    """A plain description of the smooth shape a built-in surface approximates, scaled like the mesh.

    ``{"kind": "sphere", "radius": scale}`` or ``{"kind": "ellipsoid", "radii": scale * ELLIPSOID_RADII}``,
    centred at the origin; :func:`wrapsim.analytic.twin` turns a surface's description into the shape.
    """
    if name == "ellipsoid":
        return {"kind": "ellipsoid", "radii": tuple(scale * r for r in ELLIPSOID_RADII)}
    if name in builtin_names():
        return {"kind": "sphere", "radius": float(scale)}
    raise InputError(f"unknown built-in surface {name!r}; expected one of {builtin_names()}")
