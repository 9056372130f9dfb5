"""The JSON Schemas of the three channels of a wrapsim log, and their topic names.

Every message of a log is a JSON object (MCAP message encoding ``json``)
described by one of the schemas below (MCAP schema encoding ``jsonschema``):

================  =======================  ==========================================
topic             schema name              one message per
================  =======================  ==========================================
``/wrap/state``   ``wrapsim.WrapState``    step: endpoints, contact points, length,
                                           rates, reference, solver diagnostics
``/wrap/action``  ``wrapsim.WrapAction``   step: the applied endpoint velocities
``/wrap/scene``   ``foxglove.SceneUpdate`` step: the path polyline and contact points
                                           (plus the surface mesh in the first one)
================  =======================  ==========================================

The schemas use only the keywords that :mod:`wrapsim.logs.jsonschema_lite`
implements (``type``, ``properties``, ``required``, ``additionalProperties``,
``items``, ``minItems``, ``maxItems``, ``enum``, ``minimum``, ``maximum``), so
logs can be validated without the ``jsonschema`` package.

Units: seconds, metres, metres per second.  ``null`` stands for "not
available": ``entry``/``exit`` without contact, ``length_rate_fd`` at the first
step, the ``*_ref`` fields without a reference solution.

:data:`SCENE_UPDATE_SCHEMA` describes the subset of Foxglove's
``foxglove.SceneUpdate`` that wrapsim writes (entities with line, sphere and
triangle-list primitives), with Foxglove's field names and JSON conventions:
times and durations as ``{sec, nsec}``, poses as ``{position: {x, y, z},
orientation: {x, y, z, w}}``, colours as ``{r, g, b, a}``, points as a list of
``{x, y, z}``.  Every message valid against it is valid against Foxglove's
schema; Foxglove recognises the channel by the schema name.
"""

from __future__ import annotations

import json
from typing import Any

from ..result import Status

STATE_TOPIC = "/wrap/state"
ACTION_TOPIC = "/wrap/action"
SCENE_TOPIC = "/wrap/scene"

#: The values of the ``status`` field, as :class:`wrapsim.Status` spells them.
STATUS_VALUES: tuple[str, ...] = tuple(s.value for s in Status)

_DRAFT = "https://json-schema.org/draft/2020-12/schema"


def _number(description: str, *, nullable: bool = False, minimum: float | None = None) -> dict:
    s: dict[str, Any] = {"type": ["number", "null"] if nullable else "number", "description": description}
    if minimum is not None:
        s["minimum"] = minimum
    return s


def _vec3(description: str, *, nullable: bool = False) -> dict:
    return {
        "type": ["array", "null"] if nullable else "array",
        "items": {"type": "number"},
        "minItems": 3,
        "maxItems": 3,
        "description": description,
    }


def _object(title: str, description: str, properties: dict, required: list[str] | None = None) -> dict:
    return {
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": list(properties) if required is None else required,
        "additionalProperties": False,
    }


_STEP = {"type": "integer", "minimum": 0, "description": "Step index within the episode (0 = after reset)"}

STATE_SCHEMA: dict = {
    "$schema": _DRAFT,
    **_object(
        "wrapsim.WrapState",
        "One wrapping solve of a cable O -> P ~ Q -> I at simulation time t",
        {
            "t": _number("Simulation time (s)", minimum=0),
            "step": _STEP,
            "origin": _vec3("Origin O (m)"),
            "insertion": _vec3("Insertion I (m)"),
            "entry": _vec3("Entry contact point P (m); null without contact", nullable=True),
            "exit": _vec3("Exit contact point Q (m); null without contact", nullable=True),
            "length": _number("Path length L (m)"),
            "length_rate_fd": _number("Finite-difference rate (L_k - L_{k-1}) / dt (m/s); null at the first step",
                                      nullable=True),
            "length_rate_scholz": _number("Analytic rate dL/dt of Scholz et al. 2016 (m/s)"),
            "length_ref": _number("Length of the reference solution (m); null without a reference",
                                  nullable=True),
            "length_rate_ref": _number("Rate of the reference solution (m/s); null without a reference",
                                       nullable=True),
            "reference_status": {
                "type": ["string", "null"],
                "enum": [*STATUS_VALUES, None],
                "description": "Status of the reference solve; null without a reference",
            },
            "iterations": {"type": "integer", "minimum": 0, "description": "Newton iterations"},
            "residual": _number("Norm of the residual f(P, Q) (m)", minimum=0),
            "converged": {"type": "boolean", "description": "True when the residual reached the tolerance"},
            "status": {"type": "string", "enum": list(STATUS_VALUES), "description": "How the solve ended"},
            "fallbacks": {
                "type": "array",
                "items": {"type": "string"},
                "description": "Names of the solver fallbacks taken, in order",
            },
        },
        required=["t", "origin", "insertion", "entry", "exit", "length", "length_rate_fd", "length_rate_scholz",
                  "length_ref", "length_rate_ref", "iterations", "residual", "converged", "status"],
    ),
}

ACTION_SCHEMA: dict = {
    "$schema": _DRAFT,
    **_object(
        "wrapsim.WrapAction",
        "The endpoint velocities applied at simulation time t; replaying them reproduces the episode",
        {
            "t": _number("Simulation time (s)", minimum=0),
            "step": _STEP,
            "v_origin": _vec3("Velocity of the origin (m/s)"),
            "v_insertion": _vec3("Velocity of the insertion (m/s)"),
        },
        required=["t", "v_origin", "v_insertion"],
    ),
}


# --- foxglove.SceneUpdate (the subset wrapsim writes) ------------------------------------------------------------

def _xyz(title: str, description: str, keys: str = "xyz") -> dict:
    return _object(title, description, {k: {"type": "number"} for k in keys})


def _time(title: str, description: str, *, signed: bool = False) -> dict:
    sec: dict[str, Any] = {"type": "integer"} if signed else {"type": "integer", "minimum": 0}
    return _object(title, description, {"sec": sec, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}})


_POINT3 = _xyz("foxglove.Point3", "A position in 3D space (m)")
_COLOR = _xyz("foxglove.Color", "RGBA colour, each value between 0 and 1", "rgba")
_POSE = _object("foxglove.Pose", "Position and orientation", {
    "position": _xyz("foxglove.Vector3", "Position (m)"),
    "orientation": _xyz("foxglove.Quaternion", "Orientation quaternion", "xyzw"),
})
_POINTS = {"type": "array", "items": _POINT3}
_INDICES = {"type": "array", "items": {"type": "integer", "minimum": 0}}

_LINE = _object("foxglove.LinePrimitive", "A series of points connected by lines", {
    "type": {"type": "integer", "enum": [0, 1, 2], "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
    "pose": _POSE,
    "thickness": {"type": "number", "minimum": 0},
    "scale_invariant": {"type": "boolean"},
    "points": _POINTS,
    "color": _COLOR,
    "colors": {"type": "array", "items": _COLOR},
    "indices": _INDICES,
})
_SPHERE = _object("foxglove.SpherePrimitive", "A sphere or ellipsoid", {
    "pose": _POSE,
    "size": _xyz("foxglove.Vector3", "Diameter along each axis (m)"),
    "color": _COLOR,
})
_TRIANGLES = _object("foxglove.TriangleListPrimitive", "Triangles given by triples of point indices", {
    "pose": _POSE,
    "points": _POINTS,
    "color": _COLOR,
    "colors": {"type": "array", "items": _COLOR},
    "indices": _INDICES,
})
_ENTITY = _object(
    "foxglove.SceneEntity",
    "A visual element; it replaces any earlier entity with the same id on the topic",
    {
        "timestamp": _time("time", "Timestamp of the entity"),
        "frame_id": {"type": "string"},
        "id": {"type": "string"},
        "lifetime": _time("duration", "Zero: visible until replaced or deleted", signed=True),
        "frame_locked": {"type": "boolean"},
        "metadata": {"type": "array", "items": _object("foxglove.KeyValuePair", "A key and its value", {
            "key": {"type": "string"}, "value": {"type": "string"}})},
        "lines": {"type": "array", "items": _LINE},
        "spheres": {"type": "array", "items": _SPHERE},
        "triangles": {"type": "array", "items": _TRIANGLES},
    },
    required=["timestamp", "frame_id", "id", "lifetime", "frame_locked"],
)

SCENE_UPDATE_SCHEMA: dict = {
    "$schema": _DRAFT,
    **_object(
        "foxglove.SceneUpdate",
        "An update to the entities displayed in a 3D scene (the subset of foxglove.SceneUpdate wrapsim writes)",
        {
            "deletions": {"type": "array", "items": _object(
                "foxglove.SceneEntityDeletion", "Removes earlier entities", {
                    "timestamp": _time("time", "Only matching entities earlier than this are deleted"),
                    "type": {"type": "integer", "enum": [0, 1], "description": "0 MATCHING_ID, 1 ALL"},
                    "id": {"type": "string"},
                })},
            "entities": {"type": "array", "items": _ENTITY},
        },
    ),
}

#: Topic -> (schema name, schema) of every channel a wrapsim log has.
CHANNELS: dict[str, tuple[str, dict]] = {
    STATE_TOPIC: ("wrapsim.WrapState", STATE_SCHEMA),
    ACTION_TOPIC: ("wrapsim.WrapAction", ACTION_SCHEMA),
    SCENE_TOPIC: ("foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA),
}


def schema_bytes(schema: dict) -> bytes:
    """The schema as stored in an MCAP Schema record (UTF-8 JSON, keys in a fixed order)."""
    return json.dumps(schema, indent=None, separators=(",", ":")).encode()
