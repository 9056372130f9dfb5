"""Write an episode, read it back: every field exactly, with wrapsim's reader and with the mcap package's."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from log_helpers import METADATA, one_step_log, write_episode
from mcap.reader import NonSeekingReader, SeekingReader

from wrapsim import Sphere, __version__
from wrapsim.errors import LogError
from wrapsim.logs import (ACTION_TOPIC, OBSTACLES_TOPIC, SCENE_TOPIC, STATE_FIELDS, STATE_TOPIC, LogWriter, read_log,
                          validate_log)


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "episode.mcap"
    states, actions = write_episode(path, 30, seed=3, obstacles=[Sphere(1.0)])
    return path, states, actions


def test_every_state_field_round_trips_exactly(episode):
    path, states, _ = episode
    log = read_log(path)
    assert log.complete and log.problem == ""
    assert len(log) == len(states) == 31
    assert list(log.state) == [f.name for f in STATE_FIELDS]
    for f in STATE_FIELDS:
        got, expected = log.state[f.name], [s[f.name] for s in states]
        if f.nullable:  # missing (flag False: the fill value in info) reads as NaN
            expected = [x if s[f.flag] else np.full(np.shape(x), np.nan) for x, s in zip(expected, states)]
        if f.kind == "vec3":
            assert got.shape == (31, 3) and got.dtype == np.float64
            # exact, bit for bit; NaN rows (missing) compare equal with array_equal's equal_nan
            np.testing.assert_array_equal(got, np.array(expected), err_msg=f.name)
        elif f.kind == "float":
            assert got.dtype == np.float64
            np.testing.assert_array_equal(got, np.array(expected, dtype=float), err_msg=f.name)
        else:
            assert got.dtype == {"int": np.int64, "bool": bool, "str": object, "str_list": object}[f.kind]
            assert got.tolist() == expected, f.name
    assert np.isnan(log.state["length_rate_fd"][0]) and not np.isnan(log.state["length_rate_fd"][1:]).any()
    assert np.isnan(log.state["entry"][3]).all() and not np.isnan(log.state["entry"][2]).any()
    assert log.state["events"][2] == "lift_off,contact_added"
    np.testing.assert_array_equal(log.times, log.state["t"])


def test_the_state_message_is_json_with_null_and_lists(episode):
    path, states, _ = episode
    with open(path, "rb") as f:
        records = [json.loads(m.data) for _, _, m in SeekingReader(f).iter_messages(topics=[STATE_TOPIC])]
    assert records[0]["length_rate_fd"] is None and records[1]["length_rate_fd"] == states[1]["length_rate_fd"]
    assert records[3]["entry"] is None and records[3]["exit"] is None and len(records[2]["entry"]) == 3
    assert records[2]["events"] == ["lift_off", "contact_added"] and records[0]["events"] == []
    assert records[2]["length_ref"] is None and records[2]["reference_status"] == ""


def test_actions_round_trip_bit_for_bit(episode):
    path, _, actions = episode
    log = read_log(path)
    assert log.actions["t"].tolist() == [a[0] for a in actions]
    for i, key in ((1, "v_origin"), (2, "v_insertion")):
        expected = np.array([a[i] for a in actions])
        assert log.actions[key].shape == (30, 3)
        assert (log.actions[key].view(np.int64) == expected.view(np.int64)).all()
    assert log.actions["step"].tolist() == list(range(1, 31))


def test_metadata_and_counts(episode):
    path, _, _ = episode
    log = read_log(path)
    assert log.metadata == {"wrapsim_version": __version__, **METADATA}
    assert log.counts == {STATE_TOPIC: 31, ACTION_TOPIC: 30, SCENE_TOPIC: 31, OBSTACLES_TOPIC: 1}
    report = validate_log(path)
    assert report.ok, str(report)
    assert report.complete and report.counts == log.counts


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=6, max_size=6))
def test_any_finite_float_survives(tmp_path_factory, values):
    path = tmp_path_factory.mktemp("floats") / "a.mcap"
    with LogWriter(path, METADATA) as w:
        w.write_action(0.0, 1, values[:3], values[3:])
    with open(path, "rb") as f:
        (record,) = [json.loads(m.data) for _, _, m in SeekingReader(f).iter_messages()]
    got = np.array(record["v_origin"] + record["v_insertion"])
    assert got.view(np.int64).tolist() == np.array(values).view(np.int64).tolist()


def _topics_and_payloads(reader):
    out = []
    for schema, channel, message in reader.iter_messages(log_time_order=False):
        assert message.log_time == message.publish_time
        out.append((channel.topic, schema.name, schema.encoding, channel.message_encoding, json.loads(message.data)))
    return out


def test_the_mcap_package_reads_the_same_messages(episode):
    path, states, _ = episode
    with open(path, "rb") as f:
        seeking = SeekingReader(f, validate_crcs=True)
        summary = seeking.get_summary()
        via_index = _topics_and_payloads(seeking)
        metadata = list(seeking.iter_metadata())
    with open(path, "rb") as f:
        streamed = _topics_and_payloads(NonSeekingReader(f, validate_crcs=True))
    assert via_index == streamed
    assert summary.statistics.message_count == len(via_index) == 93
    assert {(t, n, e, m) for t, n, e, m, _ in via_index} == {
        (STATE_TOPIC, "wrapsim.WrapState", "jsonschema", "json"),
        (ACTION_TOPIC, "wrapsim.WrapAction", "jsonschema", "json"),
        (SCENE_TOPIC, "foxglove.SceneUpdate", "jsonschema", "json"),
        (OBSTACLES_TOPIC, "foxglove.SceneUpdate", "jsonschema", "json")}
    assert len(summary.schemas) == 3  # the two scene channels share one schema record
    lengths = [p["length"] for t, *_, p in via_index if t == STATE_TOPIC]
    assert lengths == [s["length"] for s in states]
    assert [m.name for m in metadata] == ["wrapsim"]
    with open(path, "rb") as f:  # topic filtering goes through the message indexes
        only_actions = list(SeekingReader(f).iter_messages(topics=[ACTION_TOPIC]))
    assert len(only_actions) == 30


@pytest.mark.parametrize("compression", ["none", "lz4", "zstd"])
@pytest.mark.parametrize("flush_every", [None, 1, 7])
def test_compression_and_flush_options_give_equivalent_files(tmp_path, compression, flush_every, ellipsoid):
    path = tmp_path / "ep.mcap"
    states, _ = write_episode(path, 20, obstacles=[ellipsoid], compression=compression, flush_every=flush_every,
                              chunk_size=20_000)
    with open(path, "rb") as f:
        reader = SeekingReader(f, validate_crcs=True)
        chunks = reader.get_summary().chunk_indexes
        messages = list(reader.iter_messages())
    assert len(messages) == 21 + 20 + 21 + 1
    big = [c for c in chunks if c.uncompressed_size >= 8192]
    assert big and all(c.compression == ("" if compression == "none" else compression) for c in big)
    assert all(c.compression == "" for c in chunks if c.uncompressed_size < 8192)
    assert validate_log(path).ok
    assert read_log(path).state["length"].tolist() == [s["length"] for s in states]


def test_an_episode_closed_without_steps_says_so(tmp_path):
    path = tmp_path / "ep.mcap"
    LogWriter(path, METADATA).close()
    with pytest.raises(LogError, match=r"at least one /wrap/state message.*closed before its first step"):
        read_log(path)
    assert validate_log(path).ok  # a valid file, just an empty episode


def test_one_step(tmp_path):
    log = read_log(one_step_log(tmp_path / "ep.mcap", METADATA))
    assert len(log) == 1 and log.actions["v_origin"].shape == (0, 3) and log.actions["step"].dtype == np.int64


def test_every_written_message_matches_its_stored_schema_per_jsonschema(episode):
    path, _, _ = episode
    checked, validators = 0, {}
    with open(path, "rb") as f:
        for schema, _, message in SeekingReader(f).iter_messages():
            if schema.id not in validators:  # the standard validator, built once per stored schema
                body = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(body)
                validators[schema.id] = jsonschema.Draft202012Validator(body)
            validators[schema.id].validate(json.loads(message.data))
            checked += 1
    assert checked == 93
