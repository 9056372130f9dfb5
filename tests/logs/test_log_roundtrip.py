"""Write an episode, read it back: every field exactly, with wrapsim's reader and with the mcap package's."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from log_helpers import METADATA, write_episode
from mcap.reader import NonSeekingReader, SeekingReader

from wrapsim import __version__
from wrapsim.logs import (ACTION_TOPIC, SCENE_TOPIC, STATE_SCHEMA, STATE_TOPIC, LogWriter, read_log, validate_log)


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "episode.mcap"
    states, actions = write_episode(path, 30, seed=3)
    return path, states, actions


def _expected(states, field):
    values = [s.get(field) for s in states]
    if field in ("origin", "insertion", "entry", "exit"):
        return np.array([np.full(3, np.nan) if v is None else np.asarray(v, float) for v in values])
    return values


def test_every_state_field_round_trips_exactly(episode):
    path, states, _ = episode
    log = read_log(path)
    assert log.complete and log.problems == ()
    assert len(log) == len(states) == 31
    assert set(log.state) == set(STATE_SCHEMA["properties"]) - {"fallbacks"}  # no record has fallbacks
    for field in ("origin", "insertion", "entry", "exit"):
        got = log.state[field]
        assert got.shape == (31, 3) and got.dtype == np.float64
        # exact: equal_nan compares the NaN rows written for null
        np.testing.assert_array_equal(got, _expected(states, field), err_msg=field)
    for field in ("t", "length", "length_rate_fd", "length_rate_scholz", "length_ref", "length_rate_ref", "residual"):
        expected = np.array([np.nan if v is None else v for v in _expected(states, field)])
        np.testing.assert_array_equal(log.state[field], expected, err_msg=field)
        assert log.state[field].dtype == np.float64
    assert np.isnan(log.state["length_rate_fd"][0]) and not np.isnan(log.state["length_rate_fd"][1:]).any()
    assert np.isnan(log.state["entry"][3]).all() and not np.isnan(log.state["entry"][2]).any()
    assert log.state["iterations"].tolist() == [s["iterations"] for s in states]
    assert log.state["iterations"].dtype == np.int64 and log.state["step"].tolist() == list(range(31))
    assert log.state["converged"].dtype == bool and log.state["converged"].tolist() == [s["converged"] for s in states]
    assert log.state["status"].tolist() == [s["status"] for s in states]
    assert log.state["reference_status"].tolist() == [s.get("reference_status") for s in states]
    np.testing.assert_array_equal(log.times, log.state["t"])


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
    assert log.counts == {STATE_TOPIC: 31, ACTION_TOPIC: 30, SCENE_TOPIC: 31}
    report = validate_log(path)
    assert report.ok, str(report)
    assert report.complete and report.counts == log.counts


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=6, max_size=6))
def test_any_finite_float_survives(tmp_path_factory, values):
    path = tmp_path_factory.mktemp("floats") / "a.mcap"
    with LogWriter(path, METADATA) as w:
        w.write_action(0.0, values[:3], values[3:])
    log = read_log(path)
    got = np.concatenate([log.actions["v_origin"][0], log.actions["v_insertion"][0]])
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
    assert summary.statistics.message_count == len(via_index) == 92
    assert {(t, n, e, m) for t, n, e, m, _ in via_index} == {
        (STATE_TOPIC, "wrapsim.WrapState", "jsonschema", "json"),
        (ACTION_TOPIC, "wrapsim.WrapAction", "jsonschema", "json"),
        (SCENE_TOPIC, "foxglove.SceneUpdate", "jsonschema", "json")}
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
    rng = np.random.default_rng(0)
    with LogWriter(path, METADATA, compression=compression, flush_every=flush_every, chunk_size=20_000) as w:
        w.write_scene(0.0, path_points=rng.normal(size=(5, 3)), mesh=ellipsoid)
        for k in range(1, 21):
            w.write_action(0.02 * k, rng.normal(size=3), rng.normal(size=3))
    with open(path, "rb") as f:
        reader = SeekingReader(f, validate_crcs=True)
        chunks = reader.get_summary().chunk_indexes
        messages = list(reader.iter_messages())
    assert len(messages) == 21
    big = [c for c in chunks if c.uncompressed_size >= 8192]
    assert big and all(c.compression == ("" if compression == "none" else compression) for c in big)
    assert all(c.compression == "" for c in chunks if c.uncompressed_size < 8192)
    assert validate_log(path).ok
    assert len(read_log(path).actions["t"]) == 20


def test_an_episode_without_steps(tmp_path):
    path = tmp_path / "ep.mcap"
    LogWriter(path, METADATA).close()
    log = read_log(path)
    assert len(log) == 0 and log.complete
    assert log.state["origin"].shape == (0, 3) and log.state["length"].shape == (0,)
    assert log.actions["v_origin"].shape == (0, 3)
    assert validate_log(path).ok


def test_optional_fields_missing_in_some_records(tmp_path):
    path = tmp_path / "ep.mcap"
    from log_helpers import make_state

    rng = np.random.default_rng(1)
    with LogWriter(path, METADATA) as w:
        a = make_state(rng, 0, reference=False)
        del a["step"]
        b = make_state(rng, 1)
        b["fallbacks"] = ["restart"]
        w.write_state(a)
        w.write_state(b)
    log = read_log(path)
    assert log.state["step"].dtype == np.float64 and np.isnan(log.state["step"][0]) and log.state["step"][1] == 1
    assert log.state["fallbacks"].tolist() == [None, ("restart",)]
    assert log.state["reference_status"].tolist() == [None, "converged"]


def test_every_written_message_matches_its_stored_schema_per_jsonschema(episode, tmp_path, ellipsoid):
    import jsonschema

    path, _, _ = episode
    with_mesh = tmp_path / "mesh.mcap"
    with LogWriter(with_mesh, METADATA) as w:
        w.write_scene(0.0, path_points=np.zeros((2, 3)), mesh=ellipsoid)
    checked = 0
    for file in (path, with_mesh):
        with open(file, "rb") as f:
            for schema, _, message in SeekingReader(f).iter_messages():
                jsonschema.validate(json.loads(message.data), json.loads(schema.data))
                checked += 1
    assert checked == 93
