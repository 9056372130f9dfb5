"""validate_log on good and bad files; read_log on damaged files gives LogError, never reader internals."""

from __future__ import annotations

import json

import numpy as np
import pytest
from log_helpers import METADATA, craft, state_json, write_episode

from wrapsim.errors import LogError
from wrapsim.logs import CODES, Problem, read_log, validate_log
from wrapsim.logs.mcap_file import scan_mcap
from wrapsim.logs.metadata import encode_metadata
from wrapsim.logs.schemas import CHANNELS, schema_bytes

S, A, SC, OB = "/wrap/state", "/wrap/action", "/wrap/scene", "/wrap/obstacles"


def ns(t: float) -> int:
    return int(round(t * 1e9))


def good_messages(n: int = 3) -> list:
    out = []
    for k in range(n):
        t = 0.02 * k
        out.append((S, ns(t), state_json(k)))
        out.append((A, ns(t), {"t": t, "step": k, "v_origin": [0.0, 0.0, 1.0], "v_insertion": [0.0, 0.0, 0.0]}))
    return out


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("good") / "good.mcap"
    write_episode(path, 12, seed=9)
    return path


def test_a_good_file(good):
    report = validate_log(good)
    assert report.ok and report.problems == () and report.complete
    assert report.counts == {S: 13, A: 12, SC: 13, OB: 0}
    assert "valid wrapsim log" in str(report)
    report.raise_if_invalid()


def test_a_crafted_good_file_is_good(tmp_path):
    """The crafting helper itself makes valid files, so each bad case below differs by its defect only."""
    assert validate_log(craft(tmp_path / "a.mcap", good_messages())).ok


@pytest.mark.parametrize("name, messages, options, codes, fragment", [
    ("backwards", [(S, ns(0.04), state_json(2, t=0.04)), (S, ns(0.02), state_json(1, t=0.02))], {},
     {"time_backwards"}, "/wrap/state message #1 has log time 20000000 ns, earlier than the previous message's"),
    ("schema", [(S, 0, state_json(0, t=0.0)), (S, ns(0.02), state_json(1, origin=[1.0, 2.0]))], {},
     {"schema"}, "/wrap/state message #1: data.origin must contain at least 3 items"),
    ("schema_status", [(S, 0, state_json(0, t=0.0, status=3))], {}, {"schema"}, "data.status must be string"),
    ("schema_scene", [(SC, 0, {"entities": [{"id": "path"}], "deletions": []})], {}, {"schema"},
     "data.entities[0] must contain ['arrows', 'cubes', 'cylinders', 'frame_id', 'frame_locked', 'lifetime',"),
    ("not_json", [(A, 0, b"{not json")], {}, {"decode"}, "/wrap/action message #0 is not JSON"),
    ("nan_token", [(A, 0, b'{"t": NaN, "v_origin": [0,0,0], "v_insertion": [0,0,0]}')], {}, {"decode"},
     "NaN is not valid JSON"),
    ("not_utf8", [(A, 0, b'{"t": "\xff"}')], {}, {"decode"}, "is not JSON"),
    ("count", good_messages(), {"message_count_delta": 1}, {"count_mismatch"},
     "summary statistics give message count 7; the file has 6"),
    ("no_metadata", good_messages(), {"metadata": None}, {"missing_metadata"}, "no 'wrapsim' metadata record"),
    ("metadata_key", good_messages(), {"metadata": {k: v for k, v in METADATA.items() if k != "seed"}},
     {"missing_metadata"}, "lacks required key(s) ['seed']"),
    ("time_mismatch", [(S, ns(0.02) + 5, state_json(1, t=0.02))], {}, {"time_mismatch"},
     "has t = 0.02 s but log/publish time 20000005/20000005 ns"),
])
def test_each_defect_is_reported_alone(tmp_path, name, messages, options, codes, fragment):
    path = craft(tmp_path / f"{name}.mcap", messages, **options)
    report = validate_log(path)
    assert report.codes == codes, str(report)
    assert fragment in str(report)
    assert all(p.code in CODES for p in report.problems)
    with pytest.raises(LogError, match=str(path).replace("\\", "\\\\")):
        report.raise_if_invalid()


def test_read_log_refuses_what_it_cannot_trust(tmp_path):
    cases = {
        "no_metadata": (good_messages(), {"metadata": None}, "must have its 'wrapsim' metadata record; got none"),
        "schema": ([(S, 0, state_json(0, t=0.0, length="long"))], {},
                   r"/wrap/state message #0 must match the /wrap/state schema; got data\.length must be number"),
        "not_json": (good_messages(1) + [(A, 0, b"[1,")], {}, r"/wrap/action message #1 must be UTF-8 JSON"),
    }
    for name, (messages, options, message) in cases.items():
        path = craft(tmp_path / f"{name}.mcap", messages, **options)
        with pytest.raises(LogError, match=message) as info:
            read_log(path)
        assert str(path) in str(info.value)


def test_schema_stored_in_the_file_is_what_messages_are_checked_against(tmp_path):
    from log_helpers import McapFileWriter
    from wrapsim.logs.metadata import METADATA_NAME

    path = tmp_path / "ref.mcap"
    with open(path, "xb") as f:
        w = McapFileWriter(f, library="test")
        w.add_metadata(METADATA_NAME, encode_metadata({"wrapsim_version": "x", **METADATA}))
        for topic, (name, schema) in CHANNELS.items():
            body = {"$ref": "#/other"} if topic == S else schema
            w.add_channel(topic, "json" if topic != A else "cbor", w.add_schema(name, "jsonschema", schema_bytes(body)))
        w.add_channel("/extra", "json", 0)  # no schema: allowed, messages only need to be JSON
        w.add_message(5, 0, 0, 0, b'{"anything": [1, 2]}')
        w.finish()
    report = validate_log(path)
    assert report.codes == {"bad_schema", "bad_channel", "unknown_channel"}, str(report)
    text = str(report)
    assert "Unresolvable ref: other" in text
    assert "message encoding 'cbor'" in text
    assert "'/extra' refers to undefined schema 0" in text


@pytest.mark.parametrize("chunked", [True, False])
def test_a_file_from_the_mcap_package_writer_validates(tmp_path, chunked):
    from mcap.writer import Writer

    path = tmp_path / "mcap.mcap"
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=200, use_chunking=chunked, enable_data_crcs=True)
        w.start()
        w.add_metadata("wrapsim", encode_metadata({"wrapsim_version": "x", **METADATA}))
        ids = {topic: w.register_channel(topic, "json", w.register_schema(name, "jsonschema", schema_bytes(schema)))
               for topic, (name, schema) in CHANNELS.items()}
        for topic, t_ns, payload in good_messages(5):
            w.add_message(ids[topic], log_time=t_ns, data=json.dumps(payload).encode(), publish_time=t_ns)
        w.finish()
    report = validate_log(path)
    assert report.ok, str(report)
    assert len(read_log(path)) == 5


@pytest.mark.parametrize("content, code", [
    (b"", "empty"),
    (b"hello, this is a text file\n" * 3, "not_mcap"),
    (b"\x89PNG\r\n\x1a\n" + bytes(100), "not_mcap"),
    (json.dumps({"t": 0}).encode(), "not_mcap"),
    (b"\x89MCAP0\r", "not_mcap"),
])
def test_empty_and_non_mcap_files(tmp_path, content, code):
    path = tmp_path / "x.mcap"
    path.write_bytes(content)
    report = validate_log(path)
    assert report.codes == {code} and not report.complete
    expected = "must be a wrapsim MCAP log; got an empty file" if code == "empty" else \
        "must start with the 8-byte MCAP magic"
    with pytest.raises(LogError, match=rf"{path.name}: {expected}"):
        read_log(path)


def test_random_garbage(tmp_path):
    rng = np.random.default_rng(4)
    magic = bytes([137, 77, 67, 65, 80, 48, 13, 10])
    for i in range(40):
        body = rng.bytes(int(rng.integers(1, 3000)))
        path = tmp_path / f"g{i}.mcap"
        path.write_bytes(magic + body if i % 2 else body)
        report = validate_log(path)
        assert not report.ok
        with pytest.raises(LogError):
            read_log(path)


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        validate_log(tmp_path / "nope.mcap")
    with pytest.raises(FileNotFoundError):
        read_log(tmp_path / "nope.mcap")


def _cut(good, tmp_path, n):
    path = tmp_path / f"cut{n}.mcap"
    path.write_bytes(good.read_bytes()[:n])
    return path


def test_truncated_files_read_what_precedes_the_cut(good, tmp_path):
    data = good.read_bytes()
    full = read_log(good)
    metadata_end = data.index(b"log_format") + 40  # the metadata record ends shortly after its last key
    first_chunk = scan_mcap(good).chunks[0].offset  # schemas and channels come before it
    cuts = [8, 9, 20, metadata_end + 300, first_chunk + 5, len(data) // 3, len(data) // 2, len(data) - 200, len(data) - 30,
            len(data) - 9, len(data) - 1]
    previous = -1
    for n in cuts:
        path = _cut(good, tmp_path, n)
        report = validate_log(path)
        assert "truncated" in report.codes and not report.complete, (n, str(report))
        allowed = ({"truncated"} | ({"bad_channel"} if n < first_chunk else set())
                   | ({"missing_metadata"} if n < metadata_end else set()))
        assert report.codes <= allowed, (n, str(report))
        if n < metadata_end:
            with pytest.raises(LogError, match="must have its 'wrapsim' metadata record; got none .*without a footer"):
                read_log(path)
            continue
        first = scan_mcap(good).chunks[0]
        if n < first.offset + first.length:  # no complete chunk: no step to read, and the error says so
            with pytest.raises(LogError, match=r"at least one /wrap/state message .* got none in .* the log was cut before its first step"):
                read_log(path)
            continue
        log = read_log(path)
        assert not log.complete and "without a footer; it was not closed cleanly" in log.problem
        k = len(log)
        assert previous <= k <= len(full)
        previous = k
        np.testing.assert_array_equal(log.state["length"], full.state["length"][:k])
        assert log.metadata == full.metadata
    assert previous == len(full)  # cut inside the summary: every message is still there


def test_every_cut_gives_a_report_or_a_log_error(good, tmp_path):
    data = good.read_bytes()
    path = tmp_path / "cut.mcap"
    for n in range(0, len(data), 97):
        path.write_bytes(data[:n])
        assert not validate_log(path).ok
        try:
            read_log(path)
        except LogError:
            pass


def test_every_single_byte_flip_is_detected(good, tmp_path):
    data = good.read_bytes()
    full = read_log(good)
    path = tmp_path / "flip.mcap"
    rng = np.random.default_rng(0)
    positions = sorted(set(rng.integers(0, len(data), 300).tolist()) | {0, 8, 9, len(data) - 1, len(data) - 9})
    for i in positions:
        damaged = bytearray(data)
        damaged[i] ^= 1 << int(rng.integers(0, 8))
        path.write_bytes(bytes(damaged))
        report = validate_log(path)
        assert not report.ok, f"flip at byte {i} went unnoticed"
        try:
            log = read_log(path)
        except LogError:
            continue
        # the reader (mcap's stream reader, CRCs checked) never returns wrong data: a flip it does not see is in
        # the summary section, which it does not need; validate_log reports those
        np.testing.assert_array_equal(log.state["length"], full.state["length"][:len(log)])
        np.testing.assert_array_equal(log.actions["v_origin"], full.actions["v_origin"][:len(log.actions["t"])])


def test_problem_codes_are_checked():
    with pytest.raises(LogError, match="unknown problem code"):
        Problem("oops", "x")
    assert str(Problem("crc", "bad", 12)) == "[crc] (byte 12) bad"


def test_reports_cap_repeated_problems(tmp_path):
    messages = [(A, 0, b"nope") for _ in range(25)]
    report = validate_log(craft(tmp_path / "many.mcap", messages))
    decode = [p for p in report.problems if p.code == "decode"]
    assert len(decode) == 11 and "and 15 more 'decode' problems" in decode[-1].message


def _refresh_summary_crc(data: bytearray) -> None:
    import struct
    import zlib

    footer = len(data) - 8 - 29
    summary_start = struct.unpack_from("<Q", data, footer + 9)[0]
    struct.pack_into("<I", data, footer + 25, zlib.crc32(bytes(data[summary_start:footer + 25])))


def test_summary_offsets_and_footer_pointers_are_checked(tmp_path):
    import struct

    from wrapsim.logs.mcap_file import scan_bytes

    good = bytearray(craft(tmp_path / "a.mcap", good_messages()).read_bytes())
    footer = len(good) - 8 - 29
    offsets_start = struct.unpack_from("<Q", good, footer + 17)[0]
    assert validate_log(tmp_path / "a.mcap").ok
    damaged = bytearray(good)
    struct.pack_into("<Q", damaged, offsets_start + 9 + 1 + 8, 3)  # first group's length
    _refresh_summary_crc(damaged)
    (tmp_path / "b.mcap").write_bytes(bytes(damaged))
    report = validate_log(tmp_path / "b.mcap")
    assert report.codes == {"bad_footer"} and "does not span exactly those records" in str(report)
    damaged = bytearray(good)
    struct.pack_into("<Q", damaged, footer + 17, offsets_start + 1)  # footer -> summary offsets
    _refresh_summary_crc(damaged)
    scan = scan_bytes(bytes(damaged), tmp_path / "c.mcap")
    assert {p.code for p in scan.problems} == {"bad_footer"}
    assert "summary offsets start at byte" in scan.problems[0].message


def test_chunk_and_message_indexes_are_checked(tmp_path, monkeypatch):
    from wrapsim.logs.mcap_file import McapFileWriter

    original = McapFileWriter.close_chunk

    def drop_first_entry(self):  # the message index then lists one message fewer than the chunk holds
        first = min(self._indexes)
        self._indexes[first] = self._indexes[first][2:]
        original(self)

    monkeypatch.setattr(McapFileWriter, "close_chunk", drop_first_entry)
    report = validate_log(craft(tmp_path / "a.mcap", good_messages()))
    assert report.codes == {"count_mismatch"} and "message index of channel 1 lists 2 messages" in str(report)
    monkeypatch.setattr(McapFileWriter, "close_chunk", original)

    original_finish = McapFileWriter.finish

    def forget_a_chunk(self):
        self.close_chunk()
        del self._chunk_indexes[0]
        original_finish(self)

    monkeypatch.setattr(McapFileWriter, "finish", forget_a_chunk)
    report = validate_log(craft(tmp_path / "b.mcap", good_messages()))
    assert report.codes == {"count_mismatch"}
    assert "the chunk index does not list this chunk" in str(report)
    assert "chunk count 0; the file has 1" in str(report)


def test_the_metadata_index_is_checked(tmp_path):
    from log_helpers import McapFileWriter
    from mcap.records import MetadataIndex

    from wrapsim.logs.metadata import METADATA_NAME

    path = tmp_path / "mi.mcap"
    with open(path, "xb") as f:
        w = McapFileWriter(f, library="test")
        w.add_metadata(METADATA_NAME, encode_metadata({"wrapsim_version": "x", **METADATA}))
        good = w._metadata_indexes[0]
        w._metadata_indexes = [MetadataIndex(offset=good.offset + 1, length=good.length, name=good.name), good]
        w.finish()
    text = str(validate_log(path))
    assert "the metadata index lists 'wrapsim' at byte" in text and "no metadata record there" in text
    assert "the metadata index lists 2 records; the file has 1" in text


def test_a_cut_down_scene_schema_is_reported_and_the_official_one_applied(tmp_path):
    from log_helpers import McapFileWriter

    from wrapsim.logs.metadata import METADATA_NAME

    # the old writer's cut-down schema: entities without the arrays Foxglove requires
    lite = {"type": "object", "properties": {"entities": {"type": "array"}, "deletions": {"type": "array"}}}
    entity = {"timestamp": {"sec": 0, "nsec": 0}, "frame_id": "world", "id": "path", "lifetime": {"sec": 0, "nsec": 0},
              "frame_locked": False, "metadata": [], "lines": [], "spheres": [], "triangles": []}
    path = tmp_path / "lite.mcap"
    with open(path, "xb") as f:
        w = McapFileWriter(f, library="test")
        w.add_metadata(METADATA_NAME, encode_metadata({"wrapsim_version": "x", **METADATA}))
        ids = {}
        for topic, (name, schema) in CHANNELS.items():
            body = lite if name == "foxglove.SceneUpdate" else schema
            ids[topic] = w.add_channel(topic, "json", w.add_schema(name, "jsonschema", schema_bytes(body)))
        w.add_message(ids[SC], 0, 0, 0, json.dumps({"deletions": [], "entities": [entity]}).encode())
        w.finish()
    report = validate_log(path)
    assert report.codes == {"bad_schema", "schema"}, str(report)
    assert "must be Foxglove's official schema; got a different one" in str(report)
    assert "/wrap/scene message #0: data.entities[0] must contain" in str(report)
