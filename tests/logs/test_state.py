"""STATE_FIELDS is the one field list: the message schema and the reader's columns follow it."""

from __future__ import annotations

import ast
from pathlib import Path

import jsonschema
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from log_helpers import METADATA  # noqa: F401 (also moves hypothesis' cache out of the checkout)

from wrapsim.logs import STATE_SCHEMA
from wrapsim.logs.encode import state_message
from wrapsim.logs.schemas import validator
from wrapsim.logs.state import KINDS, STATE_FIELD_NAMES, STATE_FIELDS, missing_state, state_schema

PACKAGE = Path(__file__).resolve().parents[2] / "wrapsim" / "logs"


def test_fields_are_unique_and_of_known_kinds():
    assert len(set(STATE_FIELD_NAMES)) == len(STATE_FIELDS)
    assert {f.kind for f in STATE_FIELDS} <= set(KINDS)
    assert all(f.nullable in (True, False) and (not f.nullable or f.kind in ("float", "vec3")) for f in STATE_FIELDS)


def test_every_nullable_field_names_a_bool_flag_field():
    kinds = {f.name: f.kind for f in STATE_FIELDS}
    flagged = [f for f in STATE_FIELDS if f.nullable]
    assert flagged and all(kinds.get(f.flag) == "bool" for f in flagged)
    assert {f.flag for f in flagged} == {"has_contact", "has_length", "has_length_rate_fd", "has_reference"}


def test_missing_values_in_info_are_never_nan():
    # Gymnasium's check_env compares infos with ==; NaN != NaN would fail it
    for value in missing_state().values():
        assert np.all(np.asarray(value) == np.asarray(value))


def test_schema_is_derived_from_the_field_list():
    schema = state_schema()
    assert schema == STATE_SCHEMA
    assert list(schema["properties"]) == list(STATE_FIELD_NAMES) == schema["required"]
    assert schema["additionalProperties"] is False
    for f in STATE_FIELDS:
        types = schema["properties"][f.name]["type"]
        assert ("null" in types) == f.nullable, f.name


def test_no_module_of_the_package_spells_the_field_list():
    # a second copy would be a tuple/list/dict literal holding many of the 28 field names (the action message's
    # own four, t, step, v_origin, v_insertion, share names with the state)
    names = set(STATE_FIELD_NAMES)
    for path in PACKAGE.glob("*.py"):
        if path.name == "state.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.Tuple, ast.List, ast.Set, ast.Dict)):
                items = node.keys if isinstance(node, ast.Dict) else node.elts
                spelled = {n.value for n in items if isinstance(n, ast.Constant) and n.value in names}
                assert len(spelled) <= 4, (path.name, sorted(spelled))


def test_missing_state_is_a_valid_state_with_every_value_missing():
    state = missing_state()
    assert list(state) == list(STATE_FIELD_NAMES)
    state.update(t=0.0, residual=0.0, length_rate_scholz=0.0, origin=np.zeros(3), insertion=np.ones(3),
                 v_origin=np.zeros(3), v_insertion=np.zeros(3), target_length=1.0, target_rate=0.0)
    message = state_message(state)
    jsonschema.validate(message, STATE_SCHEMA)
    assert message["length"] is None and message["entry"] is None and message["events"] == []


finite = st.floats(allow_nan=False, allow_infinity=False)
missing_or_finite = st.one_of(st.just(float("nan")), finite)


def _value(f):
    if f.kind == "float":
        return missing_or_finite if f.nullable else finite
    if f.kind == "vec3":
        vec = st.lists(finite, min_size=3, max_size=3).map(np.array)
        return st.one_of(st.just(np.full(3, np.nan)), vec) if f.nullable else vec
    if f.kind == "int":
        return st.integers(0, 2**40)
    if f.kind == "bool":
        return st.booleans()
    if f.kind == "str":
        return st.text(max_size=10)
    return st.lists(st.text(alphabet="abc_", min_size=1, max_size=5), max_size=3).map(",".join)


@settings(max_examples=80, deadline=None)
@given(st.fixed_dictionaries({f.name: _value(f) for f in STATE_FIELDS}))
def test_every_message_validates_with_jsonschema_and_fastjsonschema(state):
    message = state_message(state)
    jsonschema.validate(message, STATE_SCHEMA)  # the standard validator, independent of the writer
    assert validator("/wrap/state")(message) == ""
    for f in STATE_FIELDS:
        if f.nullable and f.kind == "float":  # null where the flag says missing, or where NaN marks it
            assert (message[f.name] is None) == (not state[f.flag] or bool(np.isnan(state[f.name])))


def test_the_compiled_validator_reports_violations():
    message = state_message({**missing_state(), "t": 0.0, "residual": 0.0, "length_rate_scholz": 0.0,
                             "origin": np.zeros(3), "insertion": np.zeros(3), "v_origin": np.zeros(3),
                             "v_insertion": np.zeros(3), "target_length": 0.0, "target_rate": 0.0})
    check = validator("/wrap/state")
    assert check(message) == ""
    assert check({**message, "step": 1.5}) == "data.step must be integer"
    assert "must not contain" in check({**message, "extra": 1})
    assert "must contain" in check({k: v for k, v in message.items() if k != "length"})
