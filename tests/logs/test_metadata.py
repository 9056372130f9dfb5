"""The metadata record: str -> str in the file, the original values back in the reader."""

from __future__ import annotations

import math

import pytest
from log_helpers import METADATA, one_step_log

from wrapsim import __version__
from wrapsim.errors import InputError, LogError
from wrapsim.logs import decode_metadata, encode_metadata, read_log
from wrapsim.logs.metadata import FORMAT, FORMAT_KEY, JSON_KEYS_KEY

AWKWARD = {
    "name": "ellipsoid",
    "looks_like_a_number": "3",
    "looks_like_null": "null",
    "looks_like_json": '{"a": 1}',
    "empty": "",
    "unicode": "Oberschenkelknochen – µm ✓",
    "int": 3,
    "float": 0.1 + 0.2,
    "tiny": 5e-324,
    "big": 1.7976931348623157e308,
    "negative_zero": -0.0,
    "none": None,
    "bool": False,
    "list": [1, "a", None, [2.5]],
    "nested": {"surface": {"n_vertices": 2562, "hash": "ab" * 32}, "": []},
}


def test_round_trip_is_exact():
    encoded = encode_metadata(AWKWARD)
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in encoded.items())
    assert encoded["looks_like_a_number"] == "3" and encoded["int"] == "3"  # same text, told apart by json_keys
    assert encoded[FORMAT_KEY] == FORMAT
    decoded = decode_metadata(encoded)
    assert decoded == AWKWARD
    assert type(decoded["int"]) is int and type(decoded["looks_like_a_number"]) is str
    assert math.copysign(1.0, decoded["negative_zero"]) == -1.0


def test_round_trip_through_a_file(tmp_path):
    path = tmp_path / "ep.mcap"
    one_step_log(path, {**METADATA, **AWKWARD})
    metadata = read_log(path).metadata
    assert metadata == {"wrapsim_version": __version__, **METADATA, **AWKWARD}


def test_caller_may_set_the_version(tmp_path):
    path = tmp_path / "ep.mcap"
    one_step_log(path, {**METADATA, "wrapsim_version": "0.0.dev"})
    assert read_log(path).metadata["wrapsim_version"] == "0.0.dev"


def test_numpy_values_are_stored_as_python_numbers_and_lists():
    import numpy as np

    decoded = decode_metadata(encode_metadata({"seed": np.int64(7), "radii": np.array([0.1, 0.2]),
                                               "dt": np.float32(0.5), "flag": np.bool_(True)}))
    assert decoded == {"seed": 7, "radii": [0.1, 0.2], "dt": 0.5, "flag": True}
    assert type(decoded["seed"]) is int
    with pytest.raises(InputError, match="finite"):
        encode_metadata({"radii": np.array([0.1, np.nan])})


@pytest.mark.parametrize("metadata, message", [
    ({"x": math.nan}, r"metadata\['x'\] must be JSON-able with finite numbers"),
    ({"x": [1.0, math.inf]}, r"metadata\['x'\]"),
    ({"x": object()}, r"metadata\['x'\]"),
    ({"x": {1, 2}}, r"metadata\['x'\]"),
    ({1: "a"}, "keys must be non-empty strings"),
    ({"": "a"}, "keys must be non-empty strings"),
    ({JSON_KEYS_KEY: "[]"}, "reserved"),
    ({FORMAT_KEY: "x"}, "reserved"),
    ({"x": "\udcff"}, "UTF-8"),
])
def test_bad_metadata_is_refused(metadata, message):
    with pytest.raises(InputError, match=message):
        encode_metadata(metadata)


@pytest.mark.parametrize("record, message", [
    ({"a": "1"}, "no 'json_keys' key"),
    ({JSON_KEYS_KEY: "not json"}, "is not JSON"),
    ({JSON_KEYS_KEY: '{"a": 1}'}, "list of strings"),
    ({JSON_KEYS_KEY: '["a"]'}, r"JSON keys \['a'\] that are not in the record"),
    ({JSON_KEYS_KEY: '["a"]', "a": "{broken"}, r"metadata\['a'\] is not valid JSON"),
    ({JSON_KEYS_KEY: '["a"]', "a": "NaN"}, r"metadata\['a'\] is not valid JSON"),
])
def test_bad_records_raise_log_errors_naming_the_source(record, message):
    with pytest.raises(LogError, match=message) as info:
        decode_metadata(record, source="some.mcap")
    assert "some.mcap" in str(info.value)
