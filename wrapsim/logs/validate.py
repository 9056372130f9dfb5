"""Check a wrapsim log and list everything wrong with it.

:func:`validate_log` never raises for a damaged file; it returns a
:class:`ValidationReport` whose problems (:class:`~wrapsim.logs.problem.Problem`,
with a code from :data:`~wrapsim.logs.problem.CODES`) say what is wrong and where.
It checks that

- the file is MCAP, every record parses, every CRC matches, and the file was
  closed cleanly (summary, footer, closing magic);
- a schema named ``foxglove.SceneUpdate`` is Foxglove's official one (messages
  on it are checked against the official schema in any case);
- every channel has a ``jsonschema`` schema (compiled with ``fastjsonschema``) and
  ``json`` messages, and the three wrapsim channels exist with their schema names;
- every message decodes as JSON and matches the schema stored in the file;
- log times never decrease (in file order), and on ``/wrap/state`` and
  ``/wrap/action`` both log and publish time equal ``round(t * 1e9)``;
- each chunk's time range and message indexes match its messages; the
  summary statistics (message counts in total and per channel, time range,
  schema/channel/chunk/metadata counts) and the chunk index agree with what
  the file holds;
- the ``"wrapsim"`` metadata record exists, decodes, and has every required key.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..errors import LogError
from .encode import load_json
from .mcap_file import McapScan, scan_mcap
from .metadata import METADATA_NAME, REQUIRED_KEYS, decode_metadata
from .problem import Problem
from .schemas import ACTION_TOPIC, CHANNELS, SCENE_TOPIC, SCENE_UPDATE_SCHEMA, STATE_TOPIC, compiled

SCENE_UPDATE_NAME = CHANNELS[SCENE_TOPIC][0]
#: At most this many problems of one code are listed; the rest are summarised in one line.
MAX_PER_CODE = 10


@dataclass(frozen=True)
class ValidationReport:
    """The outcome of :func:`validate_log`.

    Attributes
    ----------
    path : pathlib.Path
        The file checked.
    problems : tuple of Problem
        Everything wrong, in the order found; empty for a good log.
    complete : bool
        True when the file has its summary and footer.
    counts : dict of str to int
        Messages per topic found in the file.
    """

    path: Path
    problems: tuple = ()
    complete: bool = False
    counts: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when no problem was found."""
        return not self.problems

    @property
    def codes(self) -> set[str]:
        """The distinct problem codes."""
        return {p.code for p in self.problems}

    def raise_if_invalid(self) -> None:
        """Raise :class:`wrapsim.LogError` listing the problems, unless there are none."""
        if self.problems:
            raise LogError(str(self))

    def __str__(self) -> str:
        if self.ok:
            return f"{self.path}: valid wrapsim log ({self.counts})"
        lines = [f"{self.path}: {len(self.problems)} problem(s)"] + [f"  {p}" for p in self.problems]
        return "\n".join(lines)


class _Problems:
    """Collects problems, listing at most MAX_PER_CODE of each code."""

    def __init__(self, initial: list[Problem]):
        self.items: list[Problem] = []
        self.seen: Counter = Counter()
        for p in initial:
            self.add(p.code, p.message, p.offset)

    def add(self, code: str, message: str, offset: int | None = None) -> None:
        self.seen[code] += 1
        if self.seen[code] <= MAX_PER_CODE:
            self.items.append(Problem(code, message, offset))

    def done(self) -> tuple[Problem, ...]:
        for code, n in self.seen.items():
            if n > MAX_PER_CODE:
                self.items.append(Problem(code, f"... and {n - MAX_PER_CODE} more {code!r} problems"))
        return tuple(self.items)


def _channel_schemas(scan: McapScan, out: _Problems) -> dict[int, Callable | None]:
    """Channel id -> the compiled check of the schema stored for it (None: cannot check)."""
    schemas = {**scan.summary_schemas, **scan.schemas}
    channels = {**scan.summary_channels, **scan.channels}
    checked: dict[int, Callable | None] = {}
    decoded: dict[int, Callable | None] = {}
    for schema_id, schema in schemas.items():
        if schema.encoding != "jsonschema":
            out.add("bad_schema", f"schema {schema.name!r} has encoding {schema.encoding!r}, expected 'jsonschema'")
            decoded[schema_id] = None
            continue
        try:
            body = load_json(schema.data)
            decoded[schema_id] = compiled(bytes(schema.data))
        except (ValueError, LogError) as e:
            out.add("bad_schema", f"schema {schema.name!r} cannot be used: {e}")
            decoded[schema_id] = None
            continue
        if schema.name == SCENE_UPDATE_NAME and body != SCENE_UPDATE_SCHEMA:
            # Foxglove checks scene messages against its own schema, whatever the file stores
            out.add("bad_schema", f"schema {SCENE_UPDATE_NAME!r} must be Foxglove's official schema; got a different "
                                  "one (messages are checked against the official schema)")
            decoded[schema_id] = compiled(SCENE_UPDATE_SCHEMA)
    by_topic = {}
    for channel_id, channel in channels.items():
        by_topic[channel.topic] = channel
        if channel.message_encoding != "json":
            out.add("bad_channel", f"channel {channel.topic!r} has message encoding {channel.message_encoding!r}, "
                                   "expected 'json'")
        if channel.schema_id not in schemas:
            out.add("unknown_channel", f"channel {channel.topic!r} refers to undefined schema {channel.schema_id}")
            checked[channel_id] = None
            continue
        checked[channel_id] = decoded[channel.schema_id]
    for topic, (name, _) in CHANNELS.items():
        channel = by_topic.get(topic)
        if channel is None:
            out.add("bad_channel", f"the wrapsim channel {topic!r} is missing")
        elif channel.schema_id in schemas and schemas[channel.schema_id].name != name:
            out.add("bad_channel", f"channel {topic!r} has schema {schemas[channel.schema_id].name!r}, "
                                   f"expected {name!r}")
    return checked


def _check_messages(scan: McapScan, checked: dict[int, Callable | None], out: _Problems) -> Counter:
    channels = {**scan.summary_channels, **scan.channels}
    counts: Counter = Counter()
    previous = None
    for message in scan.messages:
        channel = channels.get(message.channel_id)
        if channel is None:
            out.add("unknown_channel", f"message on undefined channel {message.channel_id}", message.offset)
            continue
        topic = channel.topic
        counts[topic] += 1
        label = f"{topic} message #{counts[topic] - 1}"
        if previous is not None and message.log_time < previous:
            out.add("time_backwards", f"{label} has log time {message.log_time} ns, earlier than the previous "
                                      f"message's {previous} ns", message.offset)
        previous = message.log_time
        try:
            record = load_json(message.data)
        except ValueError as e:
            out.add("decode", f"{label} is not JSON: {e}", message.offset)
            continue
        check = checked.get(message.channel_id)
        if check is not None:
            error = check(record)
            if error:
                out.add("schema", f"{label}: {error}", message.offset)
                continue
        if topic in (STATE_TOPIC, ACTION_TOPIC) and isinstance(record, dict) \
                and isinstance(record.get("t"), (int, float)) and not isinstance(record["t"], bool):
            expected = int(round(record["t"] * 1e9))
            if (message.log_time, message.publish_time) != (expected, expected):
                out.add("time_mismatch", f"{label} has t = {record['t']!r} s but log/publish time "
                                         f"{message.log_time}/{message.publish_time} ns (expected {expected})",
                        message.offset)
    return counts


def _check_summary(scan: McapScan, out: _Problems) -> None:
    stats = scan.statistics
    if stats is None:
        out.add("count_mismatch", "the summary has no statistics record")
        return
    channels = {**scan.summary_channels, **scan.channels}
    schemas = {**scan.summary_schemas, **scan.schemas}
    actual = Counter(m.channel_id for m in scan.messages)
    pairs = [("message count", stats.message_count, len(scan.messages)),
             ("channel count", stats.channel_count, len(channels)),
             ("schema count", stats.schema_count, len(schemas)),
             ("chunk count", stats.chunk_count, len(scan.chunks)),
             ("metadata count", stats.metadata_count, len(scan.metadata))]
    if scan.messages:
        times = [m.log_time for m in scan.messages]
        pairs += [("message start time", stats.message_start_time, min(times)),
                  ("message end time", stats.message_end_time, max(times))]
    for what, claimed, found in pairs:
        if claimed != found:
            out.add("count_mismatch", f"summary statistics give {what} {claimed}; the file has {found}")
    for channel_id in sorted(set(stats.channel_message_counts) | set(actual)):
        claimed, found = stats.channel_message_counts.get(channel_id, 0), actual.get(channel_id, 0)
        if claimed != found:
            topic = channels[channel_id].topic if channel_id in channels else f"channel {channel_id}"
            out.add("count_mismatch", f"summary statistics give {claimed} messages on {topic}; the file has {found}")
    _check_chunk_index(scan, out)
    _check_metadata_index(scan, out)


def _check_metadata_index(scan: McapScan, out: _Problems) -> None:
    found = {offset: m.name for offset, m in scan.metadata}
    for index in scan.metadata_indexes:
        if found.get(index.offset) != index.name:
            out.add("count_mismatch", f"the metadata index lists {index.name!r} at byte {index.offset}; the file has "
                                      f"{'no metadata record there' if index.offset not in found else repr(found[index.offset])}")
    if len(scan.metadata_indexes) != len(scan.metadata):
        out.add("count_mismatch", f"the metadata index lists {len(scan.metadata_indexes)} records; the file has "
                                  f"{len(scan.metadata)}")


def _check_chunk_index(scan: McapScan, out: _Problems) -> None:
    chunks = {c.offset: c for c in scan.chunks}
    indexed = {ci.chunk_start_offset: ci for ci in scan.chunk_indexes}
    for offset in sorted(set(chunks) - set(indexed)):
        out.add("count_mismatch", "the chunk index does not list this chunk", offset)
    for offset in sorted(set(indexed) - set(chunks)):
        out.add("count_mismatch", f"the chunk index lists a chunk at byte {offset}, where there is none")
    for offset in sorted(set(chunks) & set(indexed)):
        c, ci = chunks[offset], indexed[offset]
        claims = [("chunk length", ci.chunk_length, c.length),
                  ("compression", ci.compression, c.record.compression),
                  ("compressed size", ci.compressed_size, len(c.record.data)),
                  ("uncompressed size", ci.uncompressed_size, c.record.uncompressed_size),
                  ("message start time", ci.message_start_time, c.record.message_start_time),
                  ("message end time", ci.message_end_time, c.record.message_end_time),
                  ("message index offsets", ci.message_index_offsets,
                   {ch: o for ch, (o, _) in c.message_indexes.items()}),
                  ("message index length", ci.message_index_length, c.message_index_length)]
        for what, claimed, found in claims:
            if claimed != found:
                out.add("count_mismatch", f"the chunk index gives {what} {claimed}; the chunk has {found}", offset)


def _check_chunks(scan: McapScan, out: _Problems) -> None:
    """Each chunk's time range and message indexes against its messages."""
    for c in scan.chunks:
        if c.messages:
            times = [t for _, t, _ in c.messages]
            if (c.record.message_start_time, c.record.message_end_time) != (min(times), max(times)):
                out.add("count_mismatch", f"chunk claims times {c.record.message_start_time}.."
                                          f"{c.record.message_end_time} ns; its messages span {min(times)}..{max(times)}",
                        c.offset)
        by_channel: dict[int, list[tuple[int, int]]] = {}
        for channel_id, log_time, inner in c.messages:
            by_channel.setdefault(channel_id, []).append((log_time, inner))
        if not c.message_indexes:
            continue  # message indexes are optional in MCAP
        for channel_id in sorted(set(by_channel) | set(c.message_indexes)):
            entries = sorted(c.message_indexes.get(channel_id, (None, []))[1])
            if entries != sorted(by_channel.get(channel_id, [])):
                out.add("count_mismatch", f"the message index of channel {channel_id} lists {len(entries)} messages "
                                          "that do not match the chunk's", c.offset)


def _check_metadata(scan: McapScan, out: _Problems) -> None:
    records = [(offset, m) for offset, m in scan.metadata if m.name == METADATA_NAME]
    if not records:
        out.add("missing_metadata", f"no {METADATA_NAME!r} metadata record")
        return
    if len(records) > 1:
        out.add("bad_metadata", f"{len(records)} {METADATA_NAME!r} metadata records; expected one", records[1][0])
    offset, record = records[0]
    try:
        metadata = decode_metadata(record.metadata, source="metadata")
    except LogError as e:
        out.add("bad_metadata", str(e), offset)
        return
    missing = [k for k in REQUIRED_KEYS if k not in metadata]
    if missing:
        out.add("missing_metadata", f"the metadata record lacks required key(s) {missing}", offset)


def validate_log(path: str | os.PathLike) -> ValidationReport:
    """Check the wrapsim log at ``path`` (see the module docstring for the checks).

    Parameters
    ----------
    path : str or path-like
        The ``.mcap`` file.

    Returns
    -------
    ValidationReport
        ``report.ok`` is True for a good log; ``report.problems`` lists the rest.

    Raises
    ------
    OSError
        Only when the file cannot be read at all (missing, a directory, no permission).
    """
    path = Path(path)
    scan = scan_mcap(path)
    out = _Problems(scan.problems)
    if scan.fatal:
        return ValidationReport(path, out.done(), False, {})
    checked = _channel_schemas(scan, out)
    counts = _check_messages(scan, checked, out)
    _check_chunks(scan, out)
    if scan.complete:
        _check_summary(scan, out)
    _check_metadata(scan, out)
    counts = {topic: counts.get(topic, 0) for topic in [*CHANNELS, *sorted(set(counts) - set(CHANNELS))]}
    return ValidationReport(path, out.done(), scan.complete, counts)
