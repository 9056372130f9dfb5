"""One thing wrong with a log file, as found by the scanner or the validator."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import LogError

#: Every problem code, with what it means.
CODES = {
    "empty": "the file has no bytes",
    "not_mcap": "the file does not start with the MCAP magic",
    "truncated": "the file ends before the footer (the writer did not close it, e.g. it was killed)",
    "malformed": "a record cannot be parsed, or sits where the format does not allow it",
    "crc": "a CRC does not match the bytes it protects",
    "bad_chunk": "a chunk cannot be decompressed or its size is wrong",
    "bad_footer": "the footer, closing magic or summary offsets are inconsistent",
    "unknown_channel": "a message refers to a channel (or a channel to a schema) never defined",
    "bad_schema": "a schema is not JSON, not jsonschema-encoded, or not a usable JSON Schema",
    "bad_channel": "a channel has the wrong message encoding or schema, or a wrapsim channel is missing",
    "decode": "a message is not valid UTF-8 JSON",
    "schema": "a message does not match its channel's schema",
    "time_backwards": "a message's log time is earlier than the one before it",
    "time_mismatch": "a message's log or publish time differs from round(t * 1e9) of its t field",
    "count_mismatch": "the summary statistics or indexes disagree with the messages in the file",
    "missing_metadata": "the wrapsim metadata record, or one of its required keys, is missing",
    "bad_metadata": "the wrapsim metadata record cannot be decoded",
}


@dataclass(frozen=True)
class Problem:
    """A problem found in a log.

    Attributes
    ----------
    code : str
        One of :data:`CODES`.
    message : str
        What is wrong, with the values involved.
    offset : int or None
        Byte offset in the file of the record concerned, when there is one.
    """

    code: str
    message: str
    offset: int | None = None

    def __post_init__(self) -> None:
        if self.code not in CODES:
            raise LogError(f"unknown problem code {self.code!r}; expected one of {sorted(CODES)}")

    def __str__(self) -> str:
        where = f" (byte {self.offset})" if self.offset is not None else ""
        return f"[{self.code}]{where} {self.message}"
