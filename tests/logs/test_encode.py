"""state_message: the info conventions (NaN, "", comma-separated) become the JSON message; bad values are named."""

from __future__ import annotations

import numpy as np
import pytest
from log_helpers import make_state

from wrapsim import Event, Status
from wrapsim.errors import InputError
from wrapsim.logs.encode import action_message, dumps, state_message
from wrapsim.logs.state import STATE_FIELDS

KIND = {f.name: f for f in STATE_FIELDS}
NULLABLE_FLOATS = [f.name for f in STATE_FIELDS if f.kind == "float" and f.nullable]
FLOATS = [f.name for f in STATE_FIELDS if f.kind == "float" and not f.nullable]
NULLABLE_VECS = [f.name for f in STATE_FIELDS if f.kind == "vec3" and f.nullable]
VECS = [f.name for f in STATE_FIELDS if f.kind == "vec3" and not f.nullable]


@pytest.fixture
def state():
    return make_state(np.random.default_rng(0), 1)


def test_the_kinds_under_test_exist():
    # the parametrisations below must not be empty, or they would test nothing
    assert NULLABLE_FLOATS and FLOATS and NULLABLE_VECS and VECS


def test_missing_values_become_null_and_lists_become_arrays(state):
    state.update({name: np.nan for name in NULLABLE_FLOATS})
    state.update({name: np.full(3, np.nan) for name in NULLABLE_VECS})
    state.update(events="touch_down, contact_added", fallbacks="", reference_status="")
    message = state_message(state)
    assert all(message[name] is None for name in NULLABLE_FLOATS + NULLABLE_VECS)
    assert message["events"] == ["touch_down", "contact_added"] and message["fallbacks"] == []
    assert message["reference_status"] == ""
    assert list(message) == [f.name for f in STATE_FIELDS]
    assert b"NaN" not in dumps(message)


def test_a_false_flag_writes_null_whatever_the_fill_value(state):
    state.update(has_contact=False, has_length=False, has_length_rate_fd=False, has_reference=False)
    message = state_message(state)  # make_state's values are finite: only the flags say "missing"
    assert all(message[f.name] is None for f in STATE_FIELDS if f.nullable)
    state.update(has_contact=True, has_length=True, has_length_rate_fd=True, has_reference=True)
    message = state_message(state)
    assert all(message[f.name] is not None for f in STATE_FIELDS if f.nullable)
    assert message["length"] == state["length"] and message["entry"] == state["entry"].tolist()


def test_none_is_accepted_for_a_nullable_value(state):
    state.update(entry=None, length_ref=None)
    message = state_message(state)
    assert message["entry"] is None and message["length_ref"] is None


def test_numpy_scalars_enums_and_sequences_are_accepted(state):
    state.update(length=np.float32(0.25), iterations=np.int64(7), converged=np.bool_(True), status=Status.CONVERGED,
                 origin=tuple(float(x) for x in state["origin"]), insertion=list(np.float32([1, 2, 3])),
                 residual=np.array(0.5), events=[Event.TOUCH_DOWN, "lift_off"], fallbacks=("restart",))
    message = state_message(state)
    assert message["length"] == 0.25 and type(message["iterations"]) is int and message["converged"] is True
    assert message["status"] == "converged" and message["insertion"] == [1.0, 2.0, 3.0]
    assert message["residual"] == 0.5 and message["events"] == ["touch_down", "lift_off"]
    assert message["fallbacks"] == ["restart"]


@pytest.mark.parametrize("field", FLOATS)
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_is_refused_where_the_field_is_not_nullable(state, field, bad):
    state[field] = bad
    with pytest.raises(InputError, match=rf"state\.{field} must be finite \(the field is not nullable\); got "):
        state_message(state)


@pytest.mark.parametrize("field", NULLABLE_FLOATS)
@pytest.mark.parametrize("bad", [np.inf, -np.inf])
def test_infinity_is_refused_everywhere(state, field, bad):
    state[field] = bad
    with pytest.raises(InputError, match=rf"state\.{field} must be finite; NaN marks a missing value; got -?inf"):
        state_message(state)


@pytest.mark.parametrize("field", VECS)
def test_nan_vector_is_refused_where_not_nullable(state, field):
    state[field] = np.full(3, np.nan)
    with pytest.raises(InputError, match=rf"state\.{field} must be finite \(the field is not nullable\)"):
        state_message(state)


@pytest.mark.parametrize("field", NULLABLE_VECS)
def test_partly_nan_vector_is_refused(state, field):
    state[field] = np.array([0.0, np.nan, 1.0])
    with pytest.raises(InputError, match=rf"state\.{field} must be finite, or all NaN for a missing value"):
        state_message(state)


@pytest.mark.parametrize("field, value, message", [
    ("origin", [1.0, 2.0], r"state\.origin must be a \(3,\) array of numbers"),
    ("origin", np.zeros((1, 3)), r"state\.origin must be a \(3,\) array of numbers"),
    ("insertion", ["a", "b", "c"], r"state\.insertion must be a \(3,\) array of numbers"),
    ("entry", [1.0, None, 2.0], r"state\.entry must be a \(3,\) array of numbers"),
    ("length", "0.1", r"state\.length must be a number; got str"),
    ("length", True, r"state\.length must be a number; got bool"),
    ("residual", None, r"state\.residual must be a number; got NoneType"),
    ("iterations", 2.0, r"state\.iterations must be an integer; got float"),
    ("step", True, r"state\.step must be an integer; got bool"),
    ("converged", 1, r"state\.converged must be a boolean; got int"),
    ("status", 3, r"state\.status must be a string; got int"),
    ("events", 3, r"state\.events must be a comma-separated string \(or a list of strings\); got int"),
    ("fallbacks", ["restart", 2], r"state\.fallbacks must be a comma-separated string"),
])
def test_wrong_types_and_shapes_are_refused(state, field, value, message):
    state[field] = value
    with pytest.raises(InputError, match=message):
        state_message(state)


def test_missing_and_unknown_fields_are_refused(state):
    del state["length"]
    with pytest.raises(InputError, match=r"exactly the fields of .*STATE_FIELDS; missing \['length'\], unknown \[\]"):
        state_message(state)
    state["length"] = 0.1
    state["lenght_ref"] = 0.1
    with pytest.raises(InputError, match=r"missing \[\], unknown \['lenght_ref'\]"):
        state_message(state)
    with pytest.raises(InputError, match=r"state must be a mapping"):
        state_message([1, 2, 3])


def test_action_message():
    assert action_message(0.02, 1, np.array([1.0, 2.0, 3.0]), [0, 0, 1]) == {
        "t": 0.02, "step": 1, "v_origin": [1.0, 2.0, 3.0], "v_insertion": [0.0, 0.0, 1.0]}
    with pytest.raises(InputError, match=r"v_insertion must be finite \(the field is not nullable\)"):
        action_message(0.0, 1, [0, 0, 0], [0, np.inf, 0])
