"""MCAP framing, in one place: the file writer wrapsim logs with, and the tolerant scanner the validator reads with.

Writing: :class:`McapFileWriter`, a small chunked writer that can close its
chunk at any moment, cheaply.  Why not ``mcap.writer.Writer``?  Two reasons,
both measured in ``benchmarks/bench_logs.py``:

- wrapsim flushes after every environment step, so every chunk is small and
  the per-record cost dominates; the ``mcap`` writer spent about half of the
  logging time of a step building message and message-index records field by
  field.  Here a message record is one ``struct.pack`` and a chunk's message
  indexes a few more.
- closing the open chunk on demand (``Writer.flush``) only exists in recent
  ``mcap`` releases.

The file layout follows the MCAP specification (https://mcap.dev/spec):
magic, Header, then in the data section the Metadata, Schema and Channel
records (outside chunks, so a file cut short still defines its channels) and
Chunks, each followed by one MessageIndex per channel; then DataEnd with the
data-section CRC; the summary section (Schema, Channel, Statistics,
ChunkIndex, MetadataIndex records, then SummaryOffset records); the Footer with
the summary CRC; the closing magic.  The rarely written records are serialized
by the ``mcap`` package's record classes (``mcap.data_stream``,
``mcap.opcode``, ``mcap.records``, stable within ``mcap`` 1.x, the range
pinned in pyproject.toml); only Message, Chunk and MessageIndex records are
packed here.  The test suite reads every file this module writes with
``mcap``'s seeking and streaming readers.

Scanning: :func:`scan_mcap` frames the file itself (opcode, length, body;
MCAP spec "Records"), parses each body with the record classes of the
``mcap`` package and opens the chunks, keeping what
:func:`wrapsim.logs.validate_log` checks (byte offsets, chunk and message
index contents, summary records), so that

- a file cut anywhere (a killed writer) yields every record before the cut
  and one ``truncated`` problem, never an exception;
- any other damage becomes a :class:`~wrapsim.logs.problem.Problem` with the
  byte offset of the record concerned;
- nothing from the ``mcap`` package's internals escapes as an exception.

The whole file is read into memory; episode logs are small (kilobytes per
step, plus the obstacles once per second).  :func:`wrapsim.logs.read_log`
does not use the scanner: it reads through ``mcap``'s own stream reader.
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, McapRecord,
                          Message, MessageIndex, Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)

from ..errors import InputError
from .problem import Problem

#: The 8 bytes an MCAP file starts and ends with.
MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_RECORD_HEADER = 9  # opcode (1) + length (8)
_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct("<BQQQQI")  # opcode, record length, start, end, uncompressed size, uncompressed crc
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel id, byte length of the entries
COMPRESSIONS = ("", "lz4", "zstd")
#: Chunks smaller than this are stored uncompressed: for the few-kilobyte chunk of one step,
#: compressing costs more time than it saves space (benchmarks/bench_logs.py).
MIN_COMPRESSED_CHUNK = 8192
#: zstd level 1: on the 2562-vertex obstacle message (193 kB of JSON) it is twice as fast as the default
#: level 3 and compresses better (39.6 vs 45.5 kB), measured with zstandard 0.26 (benchmarks/bench_logs.py file sizes).
ZSTD_LEVEL = 1


def _record(record: McapRecord) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


def _compressor(compression: str):
    if compression == "":
        return lambda data: data
    if compression == "lz4":
        import lz4.frame  # on first use: a file needs only its own codec (lz4 and zstandard come with mcap)

        return lz4.frame.compress
    if compression == "zstd":
        import zstandard  # on first use, as lz4 above

        return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
    raise InputError(f"compression must be one of {COMPRESSIONS}; got {compression!r}")


class McapFileWriter:
    """Writes an MCAP file to a binary stream.

    Parameters
    ----------
    stream : binary file object
        Written from its current position, which must be the start of the file.
    library : str
        The Header's library field.
    compression : {"", "lz4", "zstd"}
        Compression of chunks of at least :data:`MIN_COMPRESSED_CHUNK` bytes ("" for none).
    chunk_size : int
        A chunk is closed when its uncompressed records reach this many bytes.
    """

    def __init__(self, stream: BinaryIO, *, library: str, compression: str = "", chunk_size: int = 1 << 20):
        self._compress = _compressor(compression)
        self._compression = compression
        self._chunk_size = int(chunk_size)
        self._stream = stream
        self._offset = 0
        self._data_crc = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._message_count = 0
        self._channel_counts: dict[int, int] = {}
        self._start = self._end = None
        self._reset_chunk()
        self._write(MAGIC + _record(Header(profile="", library=library)))

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._data_crc = zlib.crc32(data, self._data_crc)
        self._offset += len(data)

    def _reset_chunk(self) -> None:
        self._records: list[bytes] = []
        self._size = 0
        self._indexes: dict[int, list[int]] = {}
        self._chunk_start = self._chunk_end = 0

    # -- definitions (written straight into the data section) ---------------------------------------------------
    def add_metadata(self, name: str, metadata: dict[str, str]) -> None:
        """Write a Metadata record (and remember it for the metadata index)."""
        data = _record(Metadata(name=name, metadata=metadata))
        self._metadata_indexes.append(MetadataIndex(offset=self._offset, length=len(data), name=name))
        self._write(data)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Write a Schema record; returns its id (1, 2, ...)."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._write(_record(schema))
        return schema.id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        """Write a Channel record; returns its id (1, 2, ...)."""
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata={})
        self._channels.append(channel)
        self._write(_record(channel))
        return channel.id

    # -- messages -------------------------------------------------------------------------------------------------
    def add_message(self, channel_id: int, sequence: int, log_time: int, publish_time: int, data: bytes) -> None:
        """Append a Message record to the open chunk (closing it when it reaches ``chunk_size``)."""
        record = _MESSAGE.pack(Opcode.MESSAGE, 22 + len(data), channel_id, sequence, log_time, publish_time) + data
        if not self._records:
            self._chunk_start = self._chunk_end = log_time
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        elif log_time > self._chunk_end:
            self._chunk_end = log_time
        index = self._indexes.get(channel_id)
        if index is None:
            index = self._indexes[channel_id] = []
        index += (log_time, self._size)
        self._records.append(record)
        self._size += len(record)
        self._message_count += 1
        self._channel_counts[channel_id] = self._channel_counts.get(channel_id, 0) + 1
        if self._start is None or log_time < self._start:
            self._start = log_time
        if self._end is None or log_time > self._end:
            self._end = log_time
        if self._size >= self._chunk_size:
            self.close_chunk()

    def close_chunk(self) -> None:
        """Write the open chunk and its message indexes (nothing when it holds no message)."""
        if not self._records:
            return
        raw = b"".join(self._records)
        if self._compression and len(raw) >= MIN_COMPRESSED_CHUNK:
            compression, compressed = self._compression.encode(), self._compress(raw)
        else:
            compression, compressed = b"", raw
        tail = struct.pack("<I", len(compression)) + compression + struct.pack("<Q", len(compressed))
        length = 8 + 8 + 8 + 4 + len(tail) + len(compressed)
        chunk = _CHUNK_HEAD.pack(Opcode.CHUNK, length, self._chunk_start, self._chunk_end, len(raw),
                                 zlib.crc32(raw)) + tail + compressed
        chunk_offset = self._offset
        index_offset = chunk_offset + len(chunk)
        offsets: dict[int, int] = {}
        parts = [chunk]
        position = index_offset
        for channel_id in sorted(self._indexes):
            entries = self._indexes[channel_id]
            body = struct.pack(f"<{len(entries)}Q", *entries)
            offsets[channel_id] = position
            parts.append(_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(body), channel_id, len(body)) + body)
            position += _INDEX_HEAD.size + len(body)
        self._write(b"".join(parts))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end, chunk_start_offset=chunk_offset,
            chunk_length=len(chunk), message_index_offsets=offsets, message_index_length=position - index_offset,
            compression=compression.decode(), compressed_size=len(compressed), uncompressed_size=len(raw)))
        self._reset_chunk()

    def flush(self) -> None:
        """Close the open chunk and flush the stream: everything added so far is in the file."""
        self.close_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """Close the open chunk and write DataEnd, the summary, the footer and the closing magic."""
        self.close_chunk()
        self._write(_record(DataEnd(data_section_crc=self._data_crc)))
        summary_start = self._offset
        groups: list[tuple[int, list[McapRecord]]] = [
            (Opcode.SCHEMA, list(self._schemas)),
            (Opcode.CHANNEL, list(self._channels)),
            (Opcode.STATISTICS, [Statistics(
                message_count=self._message_count, schema_count=len(self._schemas),
                channel_count=len(self._channels), attachment_count=0,
                metadata_count=len(self._metadata_indexes), chunk_count=len(self._chunk_indexes),
                message_start_time=self._start or 0, message_end_time=self._end or 0,
                channel_message_counts=dict(sorted(self._channel_counts.items())))]),
            (Opcode.CHUNK_INDEX, list(self._chunk_indexes)),
            (Opcode.METADATA_INDEX, list(self._metadata_indexes)),
        ]
        summary = b""
        offsets = []
        for opcode, records in groups:
            if records:
                group = b"".join(_record(r) for r in records)
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + len(summary),
                                             group_length=len(group)))
                summary += group
        summary_offset_start = summary_start + len(summary)
        summary += b"".join(_record(o) for o in offsets)
        footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        footer = _record(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                                summary_crc=crc))
        self._stream.write(summary + footer + MAGIC)
        self._stream.flush()


# --- scanning -------------------------------------------------------------------------------------------------------

#: A chunk may not claim to decompress to more than this (guards against corrupt sizes).
MAX_CHUNK_BYTES = 1 << 31

_PARSERS = {
    Opcode.HEADER: Header.read, Opcode.FOOTER: Footer.read, Opcode.SCHEMA: Schema.read,
    Opcode.CHANNEL: Channel.read, Opcode.CHUNK: Chunk.read, Opcode.MESSAGE_INDEX: MessageIndex.read,
    Opcode.CHUNK_INDEX: ChunkIndex.read, Opcode.ATTACHMENT: Attachment.read,
    Opcode.ATTACHMENT_INDEX: AttachmentIndex.read, Opcode.STATISTICS: Statistics.read,
    Opcode.METADATA: Metadata.read, Opcode.METADATA_INDEX: MetadataIndex.read,
    Opcode.SUMMARY_OFFSET: SummaryOffset.read, Opcode.DATA_END: DataEnd.read,
}
_DATA_ONLY = {Opcode.HEADER, Opcode.CHUNK, Opcode.MESSAGE, Opcode.MESSAGE_INDEX, Opcode.ATTACHMENT,
              Opcode.METADATA, Opcode.DATA_END}
_IN_CHUNK = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE}


@dataclass(frozen=True)
class RawMessage:
    """A message record as found in the file.

    Attributes
    ----------
    channel_id, sequence, log_time, publish_time : int
        The record's fields (times in ns).
    data : bytes
        The payload.
    offset : int
        Byte offset of the record, or of the chunk that holds it.
    """

    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes
    offset: int


@dataclass
class ChunkInfo:
    """A chunk as found in the file, for checking the indexes against it.

    ``messages`` holds (channel id, log time, offset inside the uncompressed
    chunk) of each message; ``message_indexes`` maps a channel id to the file
    offset and (log time, offset) entries of the MessageIndex records that follow the chunk.
    """

    offset: int
    length: int
    record: Chunk
    messages: list[tuple[int, int, int]] = field(default_factory=list)
    message_indexes: dict[int, tuple[int, list[tuple[int, int]]]] = field(default_factory=dict)
    message_index_length: int = 0


@dataclass
class McapScan:
    """Everything :func:`scan_mcap` found, in file order.

    ``schemas`` and ``channels`` are those of the data section (by id),
    ``summary_*`` those repeated in the summary section.  ``complete`` is True
    when the file ends with a footer and the closing magic.
    """

    path: Path
    size: int = 0
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[RawMessage] = field(default_factory=list)
    metadata: list[tuple[int, Metadata]] = field(default_factory=list)
    chunks: list[ChunkInfo] = field(default_factory=list)
    data_end: DataEnd | None = None
    summary_schemas: dict[int, Schema] = field(default_factory=dict)
    summary_channels: dict[int, Channel] = field(default_factory=dict)
    statistics: Statistics | None = None
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)
    summary_offsets: list[SummaryOffset] = field(default_factory=list)
    #: (offset, opcode, total length) of every record after DATA_END, the footer excluded
    summary_records: list[tuple[int, int, int]] = field(default_factory=list)
    footer: Footer | None = None
    complete: bool = False
    fatal: bool = False
    problems: list[Problem] = field(default_factory=list)

    def add(self, code: str, message: str, offset: int | None = None) -> None:
        self.problems.append(Problem(code, message, offset))


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name
    except ValueError:
        return f"opcode 0x{opcode:02x}"


def _parse(opcode: int, body: bytes) -> Any:
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.MESSAGE:
        if len(body) < 22:
            raise ValueError(f"a message record needs at least 22 bytes; has {len(body)}")
        return Message.read(stream, len(body))
    return _PARSERS[opcode](stream)


def _frames(data: bytes, start: int, end: int):
    """Yield (offset, opcode, body) of each record in data[start:end]; stop with (offset, None, reason)."""
    pos = start
    while pos < end:
        if end - pos < _RECORD_HEADER:
            yield pos, None, f"{end - pos} bytes left where a record header needs {_RECORD_HEADER}"
            return
        opcode = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        body_start = pos + _RECORD_HEADER
        if length > end - body_start:
            yield pos, None, (f"{_name(opcode)} record declares {length} bytes but only {end - body_start} "
                              "remain")
            return
        yield pos, opcode, data[body_start:body_start + length]
        pos = body_start + length


def _open_chunk(scan: McapScan, info: ChunkInfo) -> None:
    """Decompress a chunk and add its schemas, channels and messages to ``scan``."""
    offset, chunk = info.offset, info.record
    if chunk.uncompressed_size > MAX_CHUNK_BYTES:
        scan.add("bad_chunk", f"chunk claims {chunk.uncompressed_size} uncompressed bytes", offset)
        return
    try:
        if chunk.compression == "":
            raw = chunk.data
        elif chunk.compression == "zstd":
            import zstandard  # on first use: only compressed chunks need a codec
            raw = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "lz4":
            import lz4.frame  # on first use, as zstandard above
            raw = lz4.frame.decompress(chunk.data)
        else:
            scan.add("bad_chunk", f"unsupported chunk compression {chunk.compression!r}", offset)
            return
    except Exception as e:  # any decompressor failure means damaged bytes
        scan.add("bad_chunk", f"{chunk.compression} chunk does not decompress: {e}", offset)
        return
    if len(raw) != chunk.uncompressed_size:
        scan.add("bad_chunk", f"chunk holds {len(raw)} bytes but declares {chunk.uncompressed_size}", offset)
        return
    if chunk.uncompressed_crc != 0 and zlib.crc32(raw) != chunk.uncompressed_crc:
        scan.add("crc", f"chunk CRC is {zlib.crc32(raw):#010x}, expected {chunk.uncompressed_crc:#010x}", offset)
        return
    for inner, opcode, body in _frames(raw, 0, len(raw)):
        if opcode is None:
            scan.add("malformed", f"chunk contents end inside a record: {body}", offset)
            return
        if opcode not in _IN_CHUNK:
            if opcode < 0x80:
                scan.add("malformed", f"{_name(opcode)} record inside a chunk (at chunk byte {inner})", offset)
            continue
        try:
            record = _parse(opcode, body)
        except Exception as e:  # damaged record bytes
            scan.add("malformed", f"{_name(opcode)} record at chunk byte {inner} cannot be parsed: {e!r}", offset)
            continue
        if isinstance(record, Message):
            info.messages.append((record.channel_id, record.log_time, inner))
        _add_definition_or_message(scan, record, offset)


def _add_definition_or_message(scan: McapScan, record: Any, offset: int) -> None:
    if isinstance(record, Message):
        scan.messages.append(RawMessage(record.channel_id, record.sequence, record.log_time, record.publish_time,
                                        record.data, offset))
        return
    table, kind = (scan.schemas, "schema") if isinstance(record, Schema) else (scan.channels, "channel")
    previous = table.get(record.id)
    if previous is not None and previous != record:
        scan.add("malformed", f"{kind} id {record.id} is defined twice, differently", offset)
    elif isinstance(record, Schema) and record.id == 0:
        scan.add("malformed", "schema id 0 is reserved for 'no schema'", offset)
    table[record.id] = record


def scan_bytes(data: bytes, path: Path) -> McapScan:
    """Scan an MCAP file held in memory (see :func:`scan_mcap`)."""
    scan = McapScan(path=path, size=len(data))
    if not data:
        scan.add("empty", "the file is empty")
        scan.fatal = True
        return scan
    if not data.startswith(MAGIC):
        scan.add("not_mcap", f"the file does not start with the MCAP magic; it starts with {data[:8]!r}", 0)
        scan.fatal = True
        return scan
    in_summary = False
    summary_start: int | None = None
    for offset, opcode, body in _frames(data, len(MAGIC), len(data)):
        if opcode is None:
            scan.add("truncated", f"the file ends inside a record: {body}; it was not closed cleanly", offset)
            return scan
        if offset == len(MAGIC) and opcode != Opcode.HEADER:
            scan.add("malformed", f"the first record is {_name(opcode)}, not HEADER", offset)
        if opcode not in _PARSERS and opcode != Opcode.MESSAGE:
            if opcode < 0x80:  # 0x80-0xff are user records, which readers skip
                scan.add("malformed", f"{_name(opcode)} is not an MCAP record type", offset)
            continue
        if in_summary and opcode != Opcode.FOOTER:
            scan.summary_records.append((offset, opcode, _RECORD_HEADER + len(body)))
        if in_summary and opcode in _DATA_ONLY:
            scan.add("malformed", f"{_name(opcode)} record in the summary section", offset)
        try:
            record = _parse(opcode, body)
        except Exception as e:  # damaged record bytes
            scan.add("malformed", f"{_name(opcode)} record cannot be parsed: {e!r}", offset)
            continue
        if isinstance(record, Header):
            if scan.header is not None:
                scan.add("malformed", "second HEADER record", offset)
            scan.header = record
        elif isinstance(record, Chunk):
            scan.chunks.append(ChunkInfo(offset, _RECORD_HEADER + len(body), record))
            _open_chunk(scan, scan.chunks[-1])
        elif isinstance(record, MessageIndex):
            if not scan.chunks or record.channel_id in scan.chunks[-1].message_indexes:
                scan.add("malformed", f"MESSAGE_INDEX record for channel {record.channel_id} does not follow a chunk",
                         offset)
            else:
                scan.chunks[-1].message_indexes[record.channel_id] = (offset, record.records)
                scan.chunks[-1].message_index_length += _RECORD_HEADER + len(body)
        elif isinstance(record, Message):  # an unchunked file
            _add_definition_or_message(scan, record, offset)
        elif isinstance(record, (Schema, Channel)):
            if in_summary:
                (scan.summary_schemas if isinstance(record, Schema) else scan.summary_channels)[record.id] = record
            else:
                _add_definition_or_message(scan, record, offset)
        elif isinstance(record, Metadata):
            scan.metadata.append((offset, record))
        elif isinstance(record, DataEnd):
            scan.data_end = record
            in_summary = True
            if record.data_section_crc != 0:
                actual = zlib.crc32(data[:offset])
                if actual != record.data_section_crc:
                    scan.add("crc", f"data section CRC is {actual:#010x}, expected {record.data_section_crc:#010x}",
                             offset)
        elif isinstance(record, Statistics):
            scan.statistics = record
        elif isinstance(record, ChunkIndex):
            scan.chunk_indexes.append(record)
        elif isinstance(record, MetadataIndex):
            scan.metadata_indexes.append(record)
        elif isinstance(record, SummaryOffset):
            scan.summary_offsets.append(record)
        elif isinstance(record, Footer):
            scan.footer = record
            _check_footer(scan, data, offset, body, summary_start)
            return scan
        if in_summary and summary_start is None and not isinstance(record, DataEnd):
            summary_start = offset
    scan.add("truncated", f"the file ends after {len(data)} bytes without a footer; it was not closed cleanly",
             len(data))
    return scan


def _check_footer(scan: McapScan, data: bytes, offset: int, body: bytes, summary_start: int | None) -> None:
    footer = scan.footer
    end = offset + _RECORD_HEADER + len(body)
    tail = data[end:]
    if len(tail) < 8 and MAGIC.startswith(tail):
        scan.add("truncated", f"the file ends inside the closing magic ({len(tail)} of 8 bytes)", end)
        return
    if tail[:8] != MAGIC:
        scan.add("bad_footer", f"the footer is not followed by the closing MCAP magic; found {tail[:8]!r}", end)
        return
    if len(tail) > 8:
        scan.add("bad_footer", f"{len(tail) - 8} unexpected bytes after the closing magic", end + 8)
    scan.complete = True
    if scan.data_end is None:
        scan.add("malformed", "the file has a footer but no DATA_END record", offset)
    if footer.summary_start != (summary_start or 0):
        scan.add("bad_footer", f"footer says the summary starts at byte {footer.summary_start}; it starts at "
                               f"{summary_start or 0}", offset)
    elif footer.summary_crc != 0:
        start = footer.summary_start or offset
        actual = zlib.crc32(data[start:offset + _RECORD_HEADER + 16])
        if actual != footer.summary_crc:
            scan.add("crc", f"summary CRC is {actual:#010x}, expected {footer.summary_crc:#010x}", offset)
    _check_summary_offsets(scan, offset)


def _check_summary_offsets(scan: McapScan, footer_offset: int) -> None:
    """Each SummaryOffset must span exactly the summary records of its opcode, and the footer must point at them."""
    first = next((o for o, opcode, _ in scan.summary_records if opcode == Opcode.SUMMARY_OFFSET), 0)
    if scan.footer.summary_offset_start != first:
        scan.add("bad_footer", f"footer says the summary offsets start at byte {scan.footer.summary_offset_start}; "
                               f"they start at {first}", footer_offset)
    for group in scan.summary_offsets:
        inside = [(o, op, n) for o, op, n in scan.summary_records
                  if group.group_start <= o < group.group_start + group.group_length]
        of_kind = [(o, op, n) for o, op, n in scan.summary_records if op == group.group_opcode]
        if group.group_length == 0:  # an empty group, as the mcap package writes for absent record kinds
            spans = True
        else:
            spans = bool(inside) and inside[0][0] == group.group_start and \
                inside[-1][0] + inside[-1][2] == group.group_start + group.group_length
        if inside != of_kind or not spans:
            scan.add("bad_footer", f"the summary offset of {_name(group.group_opcode)} records (bytes "
                                   f"{group.group_start}+{group.group_length}) does not span exactly those records")


def scan_mcap(path: str | Path) -> McapScan:
    """Scan the MCAP file at ``path``.

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    McapScan
        Records found and problems noted; ``fatal`` is True when nothing could
        be read (empty file, not MCAP).

    Raises
    ------
    OSError
        When the file cannot be read (missing, a directory, no permission).
    """
    path = Path(path)
    return scan_bytes(path.read_bytes(), path)
