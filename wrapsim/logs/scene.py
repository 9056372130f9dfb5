"""``foxglove.SceneUpdate`` messages: the obstacles, the cable polyline and its contact points.

Every entity is in frame :data:`FRAME_ID` and carries every primitive array
Foxglove's official schema requires (empty where unused), so every message
validates against :data:`wrapsim.logs.schemas.SCENE_UPDATE_SCHEMA`.

- ``/wrap/obstacles``: one entity ``"obstacle-<i>"`` per obstacle, drawn
  as Foxglove primitives where one fits exactly (a :class:`~wrapsim.Sphere`
  or :class:`~wrapsim.Ellipsoid` is a ``SpherePrimitive`` with its semi-axes
  and rotation; a :class:`~wrapsim.Cylinder` is a ``CylinderPrimitive``
  :data:`CYLINDER_LENGTH_RADII` radii long, the part a cable can touch) and
  as a ``TriangleListPrimitive`` otherwise (a :class:`~wrapsim.Surface`'s own
  faces; a :class:`~wrapsim.Torus` through ``to_mesh(TORUS_SUBDIVISIONS)``).
  Its metadata names the obstacle (``kind``, ``name``).  The entity text is
  built once per log (:func:`obstacle_entities`); each message only stamps it.
- ``/wrap/scene``: the entity ``"path"``, a ``LinePrimitive`` line strip
  O, P, geodesic..., Q, I and one ``SpherePrimitive`` at each contact point
  (none without contact); each message replaces the previous one.

Lifetimes are zero (an entity stays until replaced).  A viewer that seeks
shows the last message of each topic before the seek time (Foxglove's
backfill), which on both topics is a complete picture.

Coordinates in scene messages are rounded to :data:`SCENE_QUANTUM` (0.1 µm)
and written as integer mantissas (``62865e-7``), which is valid JSON and
formats several times faster than the shortest float repr (see
``benchmarks/bench_logs.py``).  The scene is a picture; the exact values are
in ``/wrap/state``.
"""

from __future__ import annotations

import functools
import json
from typing import Any

import numpy as np

from ..analytic.shapes import Cylinder, Ellipsoid, Shape, Sphere
from ..errors import InputError

FRAME_ID = "world"
#: Scene coordinates are written as integer multiples of this many metres.
SCENE_QUANTUM = 1e-7
_EXPONENT = "e-7"
_MAX_COORDINATE = 2.0**62 * SCENE_QUANTUM

SURFACE_COLOR = (0.89, 0.86, 0.79, 0.55)
#: A Cylinder (infinite) is drawn this many radii long, centred on its centre: where cables touch it.
CYLINDER_LENGTH_RADII = 4.0
#: A Torus is drawn as its to_mesh(TORUS_SUBDIVISIONS) (32 vertices around the tube).
TORUS_SUBDIVISIONS = 2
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


_PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


def _entity_body(entity_id: str, frame_id: str, metadata: dict[str, str], **primitives: list[str]) -> str:
    """An entity's JSON without its leading ``{"timestamp":...,`` (see :func:`stamped`)."""
    unknown = set(primitives) - set(_PRIMITIVES)
    if unknown:  # a programming error, not a user input
        raise InputError(f"unknown primitive kinds {sorted(unknown)}; expected some of {_PRIMITIVES}")
    meta = ",".join(f'{{"key":{json.dumps(k)},"value":{json.dumps(v)}}}' for k, v in metadata.items())
    arrays = ",".join(f'"{kind}":[{",".join(primitives.get(kind, ()))}]' for kind in _PRIMITIVES)
    return (f'"frame_id":{json.dumps(frame_id)},"id":{json.dumps(entity_id)},"lifetime":{_ZERO_DURATION},'
            f'"frame_locked":false,"metadata":[{meta}],{arrays}}}')


def stamped(body: str, t_ns: int) -> str:
    """The entity JSON of ``body`` (from :func:`_entity_body`) with timestamp ``t_ns``."""
    return f'{{"timestamp":{stamp(t_ns)},{body}'


_SURFACE_COLOR, _PATH_COLOR, _ENTRY_COLOR, _EXIT_COLOR = map(_color, (SURFACE_COLOR, PATH_COLOR, ENTRY_COLOR,
                                                                     EXIT_COLOR))


def triangle_list(V: np.ndarray, F: np.ndarray, color: str | None = None) -> str:
    """A ``TriangleListPrimitive`` of the mesh (V, F): vertices as points, faces as indices."""
    indices = "[" + ",".join(map(str, F.ravel().tolist())) + "]"
    return (f'{{"pose":{_IDENTITY_POSE},"points":{_points(V)},"color":{color or _SURFACE_COLOR},'
            f'"colors":[],"indices":{indices}}}')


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
    head, middle, tail = _path_parts(frame_id)
    return f'{{"timestamp":{stamp(t_ns)},{head}{",".join(spheres)}{middle}{line}{tail}'


@functools.lru_cache(maxsize=8)
def _path_parts(frame_id: str) -> tuple[str, str, str]:
    """The path entity's text around its spheres and line (built once per frame id; a step only fills them in)."""
    text = _entity_body("path", frame_id, {}, lines=["\0L"], spheres=["\0S"])
    head, rest = text.split("\0S")
    middle, tail = rest.split("\0L")
    return head, middle, tail


def scene_update(entities: list[str]) -> bytes:
    """A ``foxglove.SceneUpdate`` message (UTF-8 JSON) from entity JSON texts."""
    return ('{"deletions":[],"entities":[' + ",".join(entities) + "]}").encode()


def default_contact_diameter(points: np.ndarray) -> float:
    """:data:`CONTACT_DIAMETER_FRACTION` of the bounding-box diagonal of ``points`` (k, 3); 1e-3 if degenerate."""
    if len(points) == 0:
        return 1e-3
    diagonal = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    return CONTACT_DIAMETER_FRACTION * diagonal if diagonal > 0 else 1e-3


def quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of the proper rotation matrix ``R`` (3, 3) (Shepperd's method)."""
    m = np.asarray(R, dtype=np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = (0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif m[1, 1] >= m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s)
    q = np.array(q)
    q /= np.linalg.norm(q)
    return tuple(float(v) for v in (q if q[3] >= 0 else -q))


def _pose(centre: np.ndarray, R: np.ndarray) -> str:
    x, y, z, w = quaternion(R)
    return (f'{{"position":{_point(points_array("centre", np.reshape(centre, (1, 3)))[0].tolist())},'
            f'"orientation":{{"x":{x!r},"y":{y!r},"z":{z!r},"w":{w!r}}}}}')


def _size(x: float, y: float, z: float) -> str:
    return f'{{"x":{float(x)!r},"y":{float(y)!r},"z":{float(z)!r}}}'


def obstacle_primitives(obstacle: Any) -> tuple[str, dict[str, list[str]]]:
    """(kind name, primitives by array name) drawing ``obstacle`` (see the module docstring).

    Raises
    ------
    InputError
        When ``obstacle`` is neither an analytic shape nor a mesh (``.vertices`` and ``.faces``).
    """
    if isinstance(obstacle, Sphere):
        d = 2.0 * obstacle.radius
        return "Sphere", {"spheres": [f'{{"pose":{_pose(obstacle.centre, obstacle.rotation)},"size":{_size(d, d, d)},'
                                      f'"color":{_SURFACE_COLOR}}}']}
    if isinstance(obstacle, Ellipsoid):
        size = _size(*(2.0 * np.asarray(obstacle.radii)))
        return "Ellipsoid", {"spheres": [f'{{"pose":{_pose(obstacle.centre, obstacle.rotation)},"size":{size},'
                                         f'"color":{_SURFACE_COLOR}}}']}
    if isinstance(obstacle, Cylinder):
        d = 2.0 * obstacle.radius
        size = _size(d, d, CYLINDER_LENGTH_RADII * obstacle.radius)
        return "Cylinder", {"cylinders": [f'{{"pose":{_pose(obstacle.centre, obstacle.rotation)},"size":{size},'
                                          f'"bottom_scale":1.0,"top_scale":1.0,"color":{_SURFACE_COLOR}}}']}
    if isinstance(obstacle, Shape):
        mesh = obstacle.to_mesh(TORUS_SUBDIVISIONS)
        return type(obstacle).__name__, {"triangles": [triangle_list(mesh.vertices, mesh.faces)]}
    if hasattr(obstacle, "vertices") and hasattr(obstacle, "faces"):
        V = points_array("obstacle vertices", obstacle.vertices, min_points=3)
        return type(obstacle).__name__, {"triangles": [triangle_list(V, faces_array(obstacle.faces, len(V)))]}
    raise InputError("each obstacle must be a wrapsim.Surface (or have .vertices and .faces) or an analytic shape "
                     f"(Sphere, Cylinder, Ellipsoid, Torus); got {type(obstacle).__name__}")


def obstacle_entities(obstacles: Any, frame_id: str = FRAME_ID) -> list[str]:
    """The entity bodies ``"obstacle-<i>"`` of ``obstacles`` (stamp them with :func:`stamped`)."""
    bodies = []
    for i, obstacle in enumerate(obstacles):
        kind, primitives = obstacle_primitives(obstacle)
        name = getattr(obstacle, "name", None)
        metadata = {"kind": kind, "name": name if isinstance(name, str) and name else kind}
        bodies.append(_entity_body(f"obstacle-{i}", frame_id, metadata, **primitives))
    return bodies


def obstacle_extent(obstacles: Any) -> np.ndarray:
    """Corner points (k, 3) bounding the drawn obstacles, for the default contact-sphere size."""
    corners = []
    for obstacle in obstacles:
        if hasattr(obstacle, "vertices"):
            V = np.asarray(obstacle.vertices, dtype=np.float64)
            corners += [V.min(axis=0), V.max(axis=0)]
        elif hasattr(obstacle, "bounding_sphere"):
            c, r = obstacle.bounding_sphere()
            corners += [np.asarray(c) - r, np.asarray(c) + r]
    return np.array(corners, dtype=np.float64).reshape(-1, 3)
