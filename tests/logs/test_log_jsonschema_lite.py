"""The built-in JSON Schema subset validator: hand-made cases, and agreement with the jsonschema package."""

from __future__ import annotations

import copy
import json

import jsonschema
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from log_helpers import state_json

from wrapsim.errors import LogError
from wrapsim.logs import (ACTION_SCHEMA, CHANNELS, SCENE_UPDATE_SCHEMA, STATE_SCHEMA, check_supported, is_valid,
                          schema_errors)
from wrapsim.logs import scene as sc

SCHEMAS = {name: schema for name, schema in CHANNELS.values()}


def reference_valid(instance, schema) -> bool:
    return jsonschema.Draft202012Validator(schema).is_valid(instance)


@pytest.mark.parametrize("name", sorted(SCHEMAS))
def test_channel_schemas_are_supported_and_valid_json_schema(name):
    schema = SCHEMAS[name]
    check_supported(schema)
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["title"] == name


@pytest.mark.parametrize("schema, fragment", [
    ({"$ref": "#/x"}, "$ref"),
    ({"oneOf": [{"type": "integer"}]}, "oneOf"),
    ({"type": "float"}, "float"),
    ({"type": []}, "type"),
    ({"minItems": -1}, "minItems"),
    ({"maxItems": 1.5}, "maxItems"),
    ({"minimum": "0"}, "minimum"),
    ({"enum": "abc"}, "enum"),
    ({"required": "a"}, "required"),
    ({"properties": {"a": {"const": 1}}}, "#/properties/a"),
    ({"items": {"pattern": "x"}}, "#/items"),
    ({"additionalProperties": {"format": "date"}}, "#/additionalProperties"),
    ([], "must be an object"),
])
def test_check_supported_refuses_what_it_cannot_check(schema, fragment):
    with pytest.raises(LogError, match=fragment.replace("$", r"\$")):
        check_supported(schema)


@pytest.mark.parametrize("schema, good, bad", [
    ({"type": ["number", "null"]}, [None, 1.5, 1, -0.0, 1e308], ["1", True, [], {}]),
    ({"type": "integer"}, [0, -3, 2.0, 10**30], [1.5, True, "1", None]),
    ({"type": "number"}, [0, 2.5], [False, None, "2.5"]),
    ({"type": "boolean"}, [True, False], [0, 1, None, "true"]),
    ({"type": "string"}, ["", "a"], [1, None, ["a"]]),
    ({"type": "array"}, [[], [1]], [(), {}, "[]"]),
    ({"type": "object"}, [{}, {"a": 1}], [[], None]),
    ({"enum": [1, "a", None]}, [1, 1.0, "a", None], [True, "b", 2, [1]]),
    ({"enum": [False]}, [False], [0, None]),
    ({"minimum": 0, "maximum": 1}, [0, 1, 0.5, "not a number"], [-1e-300, 1.0000001]),
    ({"minItems": 2, "maxItems": 3}, [[1, 2], [1, 2, 3], "not an array"], [[1], [1, 2, 3, 4]]),
    ({"items": {"type": "integer"}}, [[], [1, 2]], [[1, "2"], [None]]),
    ({"required": ["a"], "properties": {"a": {"type": "string"}}}, [{"a": "x"}, {"a": "x", "b": 1}],
     [{}, {"a": 1}, {"b": "x"}]),
    ({"properties": {"a": {}}, "additionalProperties": False}, [{}, {"a": [1, {}]}], [{"b": 1}]),
    ({"additionalProperties": {"type": "number"}}, [{"x": 1}], [{"x": "1"}]),
])
def test_keywords_match_draft_2020_12(schema, good, bad):
    for value in good:
        assert is_valid(value, schema), value
        assert reference_valid(value, schema), value
    for value in bad:
        assert not is_valid(value, schema), value
        assert not reference_valid(value, schema), value


def test_messages_name_the_field_and_the_problem():
    record = state_json(3, origin=[1.0, 2.0], status="sideways", iterations=2.5, bogus=1, length=...)
    errors = schema_errors(record, STATE_SCHEMA, where="state")
    text = "\n".join(errors)
    assert "state.origin: expected at least 3 items; got 2" in text
    assert "state.status: expected one of" in text and "'sideways'" in text
    assert "state.iterations: expected integer; got number 2.5" in text
    assert "unexpected field 'bogus'" in text
    assert "missing required field 'length'" in text
    assert len(errors) == 5


def test_limit_caps_the_number_of_messages():
    record = {"entities": [{"id": i} for i in range(50)]}
    assert len(schema_errors(record, SCENE_UPDATE_SCHEMA, limit=7)) == 7


def _scene_message(with_mesh: bool) -> dict:
    rng = np.random.default_rng(5)
    entities = []
    if with_mesh:
        V = rng.normal(size=(6, 3))
        F = np.array([[0, 1, 2], [2, 3, 4], [4, 5, 0]])
        entities.append(sc.surface_entity(V, F, 5))
    P = rng.normal(size=(7, 3))
    entities.append(sc.path_entity(P, P[1].tolist(), None, 1_500_000_000, 0.01))
    return json.loads(sc.scene_update(entities))


def valid_records():
    return [("state", state_json(0)), ("state", state_json(4, entry=None, exit=None, length_ref=None)),
            ("action", {"t": 0.5, "step": 3, "v_origin": [0.0, 1.0, -2.5], "v_insertion": [1e-300, 0, 3]}),
            ("scene", _scene_message(True)), ("scene", _scene_message(False))]


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=False, allow_infinity=False)
    | st.sampled_from(["", "converged", "x"]),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.sampled_from(["x", "t", "id", "q"]),
                                                                      children, max_size=3),
    max_leaves=8)


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated(draw):
    name, record = draw(st.sampled_from(valid_records()))
    record = copy.deepcopy(record)
    for _ in range(draw(st.integers(0, 3))):
        paths = list(_paths(record))
        where = draw(st.sampled_from(paths))
        action = draw(st.sampled_from(["replace", "delete", "add", "shorten", "extend"]))
        if not where:
            if action == "replace":
                record = draw(json_values)
            continue
        parent = record
        for key in where[:-1]:
            parent = parent[key]
        key = where[-1]
        target = parent[key]
        if action == "replace":
            parent[key] = draw(json_values)
        elif action == "delete" and isinstance(parent, dict):
            del parent[key]
        elif action == "add" and isinstance(target, dict):
            target[draw(st.sampled_from(["x", "t", "bogus"]))] = draw(json_values)
        elif action == "shorten" and isinstance(target, list) and target:
            target.pop()
        elif action == "extend" and isinstance(target, list):
            target.append(draw(json_values))
    return name, record


@settings(max_examples=400, deadline=None)
@given(mutated())
def test_agrees_with_jsonschema_on_valid_and_mutated_messages(case):
    name, record = case
    schema = {"state": STATE_SCHEMA, "action": ACTION_SCHEMA, "scene": SCENE_UPDATE_SCHEMA}[name]
    assert is_valid(record, schema) == reference_valid(record, schema)


def test_unmutated_records_are_valid():
    for name, record in valid_records():
        schema = {"state": STATE_SCHEMA, "action": ACTION_SCHEMA, "scene": SCENE_UPDATE_SCHEMA}[name]
        assert schema_errors(record, schema) == []
        assert reference_valid(record, schema)
