"""``foxglove.SceneUpdate`` messages: the surface mesh, the path polyline and the contact points.

A wrapsim scene has two entities in frame :data:`FRAME_ID`:

- ``"surface"``: one ``TriangleListPrimitive`` holding the mesh (vertices as
  ``points``, faces as ``indices``), sent once with the first scene message;
  its lifetime is zero, so Foxglove keeps it until it is replaced.
- ``"path"``: a ``LinePrimitive`` line strip O, P, geodesic..., Q, I and one
  ``SpherePrimitive`` at each contact point (none without contact), replaced
  by every later message.

Coordinates in scene messages are rounded to :data:`SCENE_QUANTUM` (0.1 µm)
and written as integer mantissas (``62865e-7``), which is valid JSON and
formats several times faster than the shortest float repr (see
``benchmarks/bench_logs.py``).  The scene is a picture; the exact values are
in ``/wrap/state``.

The builders take validated float64 arrays (see :func:`points_array`) and
return JSON text; they are what :class:`wrapsim.logs.LogWriter` uses.
"""

from __future__ import annotations

from typing import Any

import json

import numpy as np

from ..errors import InputError

FRAME_ID = "world"
#: Scene coordinates are written as integer multiples of this many metres.
SCENE_QUANTUM = 1e-7
_EXPONENT = "e-7"
_MAX_COORDINATE = 2.0**62 * SCENE_QUANTUM

SURFACE_COLOR = (0.89, 0.86, 0.79, 0.55)
PATH_COLOR = (0.85, 0.1, 0.1, 1.0)
ENTRY_COLOR = (0.1, 0.35, 0.9, 1.0)
EXIT_COLOR = (0.1, 0.7, 0.2, 1.0)
#: Line width of the path in screen pixels (scale-invariant, so it reads at any mesh size).
PATH_THICKNESS_PX = 3.0
#: Contact spheres have this fraction of the scene's bounding-box diagonal as diameter by default.
CONTACT_DIAMETER_FRACTION = 0.02

_IDENTITY_POSE = '{"position":{"x":0,"y":0,"z":0},"orientation":{"x":0,"y":0,"z":0,"w":1}}'
_ZERO_DURATION = '{"sec":0,"nsec":0}'


def points_array(name: str, points: Any, *, min_points: int = 0) -> np.ndarray:
    """``points`` as a finite (k, 3) float64 array, or an InputError naming ``name``.

    Coordinates must also be below ``2**62 * SCENE_QUANTUM`` (4.6e11 m) in
    magnitude, so that they fit the integer mantissas of the scene JSON.
    """
    a = np.asarray(points)
    if a.dtype.kind not in "fiu":
        raise InputError(f"{name} must be numeric with shape (k, 3); got dtype {a.dtype}")
    a = a.astype(np.float64, copy=False)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < min_points:
        raise InputError(f"{name} must have shape (k, 3) with k >= {min_points}; got {a.shape}")
    if a.size and not np.abs(a).max() < _MAX_COORDINATE:  # one pass: also False for NaN
        bad = ~(np.abs(a) < _MAX_COORDINATE).all(axis=1)
        row = int(np.flatnonzero(bad)[0])
        raise InputError(f"{name}[{row}] must be finite and below {_MAX_COORDINATE:.3g} m in magnitude; "
                         f"got {a[row].tolist()}")
    return a


def point_list(name: str, point: Any) -> list[float] | None:
    """A contact point as a list of 3 finite floats (None stays None), or an InputError naming ``name``."""
    if point is None:
        return None
    if type(point) is np.ndarray and point.dtype == np.float64 and point.shape == (3,):
        xyz = point.tolist()
    elif type(point) is list and len(point) == 3 and all(type(v) is float for v in point):
        xyz = point
    elif np.shape(point) == (3,):
        xyz = points_array(name, np.reshape(point, (1, 3)))[0].tolist()
    else:
        raise InputError(f"{name} must be None or have shape (3,); got shape {np.shape(point)}")
    if not all(abs(v) < _MAX_COORDINATE for v in xyz):
        raise InputError(f"{name} must be finite and below {_MAX_COORDINATE:.3g} m in magnitude; got {xyz}")
    return xyz


def faces_array(faces: Any, n_vertices: int) -> np.ndarray:
    """``faces`` as an (m, 3) int64 array of indices into ``n_vertices`` vertices."""
    F = np.asarray(faces)
    if F.dtype.kind not in "iu" or F.ndim != 2 or F.shape[1] != 3:
        raise InputError(f"mesh faces must be an integer array of shape (m, 3); got {F.dtype} {F.shape}")
    F = F.astype(np.int64, copy=False)
    if F.size and (F.min() < 0 or F.max() >= n_vertices):
        raise InputError(f"mesh faces must index vertices 0..{n_vertices - 1}; got indices {F.min()}..{F.max()}")
    return F


def stamp(t_ns: int) -> str:
    """A Foxglove time ``{"sec":..,"nsec":..}`` for ``t_ns`` nanoseconds."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return f'{{"sec":{sec},"nsec":{nsec}}}'


def _color(rgba: tuple[float, float, float, float]) -> str:
    return '{{"r":{!r},"g":{!r},"b":{!r},"a":{!r}}}'.format(*map(float, rgba))


_POINT = f'{{"x":%d{_EXPONENT},"y":%d{_EXPONENT},"z":%d{_EXPONENT}}}'


def _points(P: np.ndarray) -> str:
    """``[{"x":..,"y":..,"z":..},...]`` with coordinates rounded to SCENE_QUANTUM (P checked by points_array)."""
    if len(P) == 0:
        return "[]"
    q = np.rint(P * (1.0 / SCENE_QUANTUM)).astype(np.int64).ravel().tolist()
    return "[" + ((_POINT + ",") * len(P) % tuple(q))[:-1] + "]"


def _point(xyz: list[float]) -> str:
    """One ``{"x":..,"y":..,"z":..}`` (xyz checked by point_list)."""
    x, y, z = xyz
    return _POINT % (round(x / SCENE_QUANTUM), round(y / SCENE_QUANTUM), round(z / SCENE_QUANTUM))


def _entity(entity_id: str, t_ns: int, frame_id: str, primitives: str) -> str:
    return (f'{{"timestamp":{stamp(t_ns)},"frame_id":{json.dumps(frame_id)},"id":{json.dumps(entity_id)},'
            f'"lifetime":{_ZERO_DURATION},"frame_locked":false,"metadata":[],{primitives}}}')


_SURFACE_COLOR, _PATH_COLOR, _ENTRY_COLOR, _EXIT_COLOR = map(_color, (SURFACE_COLOR, PATH_COLOR, ENTRY_COLOR,
                                                                     EXIT_COLOR))


def surface_entity(V: np.ndarray, F: np.ndarray, t_ns: int, frame_id: str = FRAME_ID) -> str:
    """The ``"surface"`` entity: the mesh as one indexed triangle list.

    Parameters
    ----------
    V : (n, 3) float
        Vertex positions (m), finite.
    F : (m, 3) int
        Faces, zero-based indices into ``V``.
    t_ns : int
        Timestamp in nanoseconds.
    """
    indices = "[" + ",".join(map(str, F.ravel().tolist())) + "]"
    triangle = (f'{{"pose":{_IDENTITY_POSE},"points":{_points(V)},"color":{_SURFACE_COLOR},'
                f'"colors":[],"indices":{indices}}}')
    return _entity("surface", t_ns, frame_id, f'"lines":[],"spheres":[],"triangles":[{triangle}]')


def path_entity(path_points: np.ndarray, entry: list[float] | None, exit: list[float] | None, t_ns: int,
                contact_diameter: float, frame_id: str = FRAME_ID) -> str:
    """The ``"path"`` entity: the polyline and a sphere at each contact point.

    Parameters
    ----------
    path_points : (k, 3) float
        The path O, P, geodesic..., Q, I (m).
    entry, exit : list of 3 float or None
        Contact points P and Q (see :func:`point_list`); None without contact.
    t_ns : int
        Timestamp in nanoseconds.
    contact_diameter : float
        Diameter of the contact spheres (m).
    """
    line = (f'{{"type":0,"pose":{_IDENTITY_POSE},"thickness":{PATH_THICKNESS_PX!r},"scale_invariant":true,'
            f'"points":{_points(path_points)},"color":{_PATH_COLOR},"colors":[],"indices":[]}}')
    d = repr(float(contact_diameter))
    spheres = []
    for point, color in ((entry, _ENTRY_COLOR), (exit, _EXIT_COLOR)):
        if point is not None:
            spheres.append(f'{{"pose":{{"position":{_point(point)},"orientation":{{"x":0,"y":0,"z":0,"w":1}}}},'
                           f'"size":{{"x":{d},"y":{d},"z":{d}}},"color":{color}}}')
    return _entity("path", t_ns, frame_id, f'"lines":[{line}],"spheres":[{",".join(spheres)}],"triangles":[]')


def scene_update(entities: list[str]) -> bytes:
    """A ``foxglove.SceneUpdate`` message (UTF-8 JSON) from entity JSON texts."""
    return ('{"deletions":[],"entities":[' + ",".join(entities) + "]}").encode()


def default_contact_diameter(points: np.ndarray) -> float:
    """:data:`CONTACT_DIAMETER_FRACTION` of the bounding-box diagonal of ``points`` (k, 3); 1e-3 if degenerate."""
    if len(points) == 0:
        return 1e-3
    diagonal = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    return CONTACT_DIAMETER_FRACTION * diagonal if diagonal > 0 else 1e-3
