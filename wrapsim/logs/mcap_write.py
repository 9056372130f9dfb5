"""A small chunked MCAP writer that can close its chunk at any moment, cheaply.

Why not ``mcap.writer.Writer``?  Two reasons, both measured in
``benchmarks/bench_logs.py``:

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
by the ``mcap`` package's record classes; only Message, Chunk and MessageIndex
records are packed here.  The test suite reads every file this module writes
with ``mcap``'s seeking and streaming readers, and
:func:`wrapsim.logs.validate_log` checks the indexes against the data.
"""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, ChunkIndex, DataEnd, Footer, Header, McapRecord, Metadata, MetadataIndex, Schema,
                          Statistics, SummaryOffset)

from ..errors import InputError

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct("<BQQQQI")  # opcode, record length, start, end, uncompressed size, uncompressed crc
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel id, byte length of the entries
COMPRESSIONS = ("", "lz4", "zstd")
#: Chunks smaller than this are stored uncompressed: for the few-kilobyte chunk of one step,
#: compressing costs more time than it saves space (benchmarks/bench_logs.py).
MIN_COMPRESSED_CHUNK = 8192


def _record(record: McapRecord) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


def _compressor(compression: str):
    if compression == "":
        return lambda data: data
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdCompressor().compress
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
