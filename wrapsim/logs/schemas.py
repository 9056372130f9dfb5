"""The channels of a wrapsim log: topics, schema names and JSON Schemas.

Every message of a log is a JSON object (MCAP message encoding ``json``)
described by its channel's schema (MCAP schema encoding ``jsonschema``):

===================  =======================  ==============================================
topic                schema name              messages
===================  =======================  ==============================================
``/wrap/state``      ``wrapsim.WrapState``    one per step: the fields of
                                              :data:`wrapsim.logs.state.STATE_FIELDS`
``/wrap/action``     ``wrapsim.WrapAction``   one per step after reset: the applied
                                              endpoint velocities
``/wrap/scene``      ``foxglove.SceneUpdate`` one per step given ``path_points``: the cable
                                              polyline and its contact points
``/wrap/obstacles``  ``foxglove.SceneUpdate`` at the first step and then once per
                                              ``obstacle_period`` of simulation time: every
                                              obstacle the cable wraps
===================  =======================  ==============================================

:data:`STATE_SCHEMA` is derived from the field list
(:func:`wrapsim.logs.state.state_schema`); :data:`SCENE_UPDATE_SCHEMA` is
Foxglove's official schema (:mod:`wrapsim.logs.foxglove_scene_update`), so
Foxglove shows both scene topics in its 3D panel.  Units: seconds, metres,
metres per second.

Messages are checked with ``fastjsonschema``: :func:`compiled` turns a schema
into a check function once per process (compiling the Foxglove schema takes
about 0.2 s; checking a message then takes microseconds).
"""

from __future__ import annotations

import json
from typing import Any, Callable

import fastjsonschema

from ..errors import LogError
from .foxglove_scene_update import SCENE_UPDATE_JSON
from .state import state_schema

STATE_TOPIC = "/wrap/state"
ACTION_TOPIC = "/wrap/action"
SCENE_TOPIC = "/wrap/scene"
OBSTACLES_TOPIC = "/wrap/obstacles"

STATE_SCHEMA: dict = state_schema()


def _vec3(description: str) -> dict:
    return {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3, "description": description}


ACTION_SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "wrapsim.WrapAction",
    "description": "The endpoint velocities applied over the step ending at t; replaying them reproduces the episode",
    "type": "object",
    "properties": {
        "t": {"type": "number", "minimum": 0, "description": "Simulation time at the end of the step (s)"},
        "step": {"type": "integer", "minimum": 0, "description": "Step index within the episode"},
        "v_origin": _vec3("Velocity of the origin (m/s)"),
        "v_insertion": _vec3("Velocity of the insertion (m/s)"),
    },
    "required": ["t", "step", "v_origin", "v_insertion"],
    "additionalProperties": False,
}

#: The official ``foxglove.SceneUpdate`` JSON Schema (see :mod:`wrapsim.logs.foxglove_scene_update`).
SCENE_UPDATE_SCHEMA: dict = json.loads(SCENE_UPDATE_JSON)

#: Topic -> (schema name, schema) of every channel a wrapsim log has.
CHANNELS: dict[str, tuple[str, dict]] = {
    STATE_TOPIC: ("wrapsim.WrapState", STATE_SCHEMA),
    ACTION_TOPIC: ("wrapsim.WrapAction", ACTION_SCHEMA),
    SCENE_TOPIC: ("foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA),
    OBSTACLES_TOPIC: ("foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA),
}


def schema_bytes(schema: dict) -> bytes:
    """The schema as stored in an MCAP Schema record (compact UTF-8 JSON, keys in their given order)."""
    return json.dumps(schema, indent=None, separators=(",", ":")).encode()


_COMPILED: dict[bytes, Callable[[Any], str]] = {}


def compiled(schema: dict | bytes) -> Callable[[Any], str]:
    """A function ``check(value) -> ""`` (valid) or the first violation in words, for ``schema``.

    Compiled once per distinct schema text (``fastjsonschema``) and reused.

    Raises
    ------
    LogError
        When ``schema`` is not a usable JSON Schema.
    """
    key = schema if isinstance(schema, bytes) else schema_bytes(schema)
    check = _COMPILED.get(key)
    if check is None:
        try:
            body = json.loads(key) if isinstance(schema, bytes) else schema
            validate = fastjsonschema.compile(body)
        except (ValueError, TypeError, fastjsonschema.JsonSchemaDefinitionException) as e:
            raise LogError(f"a schema must be a usable JSON Schema; got {type(e).__name__}: {e}") from None

        def check(value: Any, _validate=validate) -> str:
            try:
                _validate(value)
            except fastjsonschema.JsonSchemaValueException as e:
                return e.message
            return ""

        _COMPILED[key] = check
    return check


def validator(topic: str) -> Callable[[Any], str]:
    """The compiled check of the schema wrapsim writes for ``topic`` (see :func:`compiled`)."""
    return compiled(CHANNELS[topic][1])
