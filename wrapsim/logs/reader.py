"""Read a wrapsim episode log back into numpy arrays, one per field.

Usage::

    log = read_log("logs/ellipsoid-tangent_....mcap")
    log.metadata["dt"]                     # 0.02
    log.times                              # (k,) s, one per /wrap/state message
    log.state["length"]                    # (k,)
    log.state["entry"]                     # (k, 3), NaN rows where there was no contact
    log.actions["v_origin"]                # (j, 3), exactly the floats that were written
    log.complete                           # False when the writer died before close()

``log.state`` has one array per field of :data:`wrapsim.logs.state.STATE_FIELDS`,
by kind, in the ``info`` conventions except for missing values, which read
as NaN (``info`` holds the fill 0.0 and a False ``has_*`` flag): float (k,)
float64 with NaN where null;
vec3 (k, 3) float64 with NaN rows where null; int (k,) int64; bool (k,) bool;
str (k,) object array of str; str_list (k,) object array of str,
comma-separated (as in ``info``).  ``log.actions`` has ``t`` (j,),
``step`` (j,) int64, ``v_origin`` and ``v_insertion`` (j, 3).

The file is read through the ``mcap`` package's stream reader
(``mcap.stream_reader.StreamReader``, chunk CRCs checked), which yields every
record before the end of a file cut short (a killed writer): such a file reads
with ``complete=False``.  A log with no ``/wrap/state`` message at all (cut
before its first step), any other damage, or a message that does not match
its schema raises :class:`wrapsim.LogError` naming the file and what is
missing or wrong.  Use :func:`wrapsim.logs.validate_log` for a full report
instead of an exception.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.exceptions import EndOfFile, McapError, RecordLengthLimitExceeded
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from ..errors import LogError
from .encode import load_json
from .mcap_file import MAGIC
from .metadata import METADATA_NAME, decode_metadata
from .schemas import ACTION_TOPIC, CHANNELS, STATE_TOPIC, validator
from .state import STATE_FIELDS


@dataclass(frozen=True)
class EpisodeLog:
    """One episode read back from its MCAP file.

    Attributes
    ----------
    path : pathlib.Path
        The file.
    metadata : dict
        The decoded ``"wrapsim"`` metadata record (wrapsim_version, surface, solver, dt, motion, seed, ...).
    state : dict of str to numpy.ndarray
        One array per field of STATE_FIELDS, k rows (see the module docstring).
    actions : dict of str to numpy.ndarray
        ``t`` (j,), ``step`` (j,), ``v_origin`` (j, 3), ``v_insertion`` (j, 3).
    times : (k,) float
        Simulation time of each state (s); the same as ``state["t"]``.
    counts : dict of str to int
        Messages per topic.
    complete : bool
        True when the file was closed cleanly (it has its footer).
    problem : str
        Why the file is incomplete ("" when ``complete``).
    """

    path: Path
    metadata: dict
    state: dict
    actions: dict
    times: np.ndarray
    counts: dict
    complete: bool
    problem: str = field(default="")

    def __len__(self) -> int:
        return len(self.times)


def _column(kind: str, values: list) -> np.ndarray:
    k = len(values)
    if kind == "vec3":
        a = np.full((k, 3), np.nan)
        for i, v in enumerate(values):
            if v is not None:
                a[i] = v
        return a
    if kind == "float":
        return np.array([np.nan if v is None else v for v in values], dtype=np.float64).reshape(k)
    if kind == "int":
        return np.array(values, dtype=np.int64).reshape(k)
    if kind == "bool":
        return np.array(values, dtype=bool).reshape(k)
    a = np.empty(k, dtype=object)
    a[:] = [",".join(v) for v in values] if kind == "str_list" else values
    return a


def state_columns(records: list[dict]) -> dict[str, np.ndarray]:
    """One array per field of STATE_FIELDS from decoded ``/wrap/state`` records (see the module docstring)."""
    return {f.name: _column(f.kind, [r[f.name] for r in records]) for f in STATE_FIELDS}


def action_columns(records: list[dict]) -> dict[str, np.ndarray]:
    """``t``, ``step``, ``v_origin``, ``v_insertion`` arrays from decoded ``/wrap/action`` records."""
    return {"t": _column("float", [r["t"] for r in records]), "step": _column("int", [r["step"] for r in records]),
            "v_origin": _column("vec3", [r["v_origin"] for r in records]),
            "v_insertion": _column("vec3", [r["v_insertion"] for r in records])}


def _records(path: Path, size: int):
    """Yield the records of the file in order, then (None, why it is incomplete or "")."""
    with open(path, "rb") as f:
        head = f.read(len(MAGIC))
        if head != MAGIC:
            raise LogError(f"{path}: must start with the 8-byte MCAP magic {MAGIC!r}; got {head!r}"
                           + (" (the file is shorter than the magic)" if len(head) < len(MAGIC) else ""))
        f.seek(0)
        try:
            # record_size_limit: a damaged length field must not make the reader allocate more than the file holds
            for record in StreamReader(f, validate_crcs=True, record_size_limit=size).records:
                yield record  # after the footer, the reader checks the closing magic
            yield None, ""
            return
        except (EndOfFile, RecordLengthLimitExceeded, struct.error, McapError, ValueError, MemoryError) as e:
            # A record cut by the end of the file: the stream ran dry, or its length exceeds the file.
            if isinstance(e, (EndOfFile, RecordLengthLimitExceeded)) or f.tell() >= size:
                yield None, f"the file ends after {size} bytes without a footer; it was not closed cleanly"
                return
            raise LogError(f"{path}: must be an MCAP file readable to its end or to a cut; got "  # CRC, damaged bytes
                           f"{type(e).__name__}: {e}") from None


def read_log(path: str | os.PathLike) -> EpisodeLog:
    """Read a wrapsim MCAP log.

    Parameters
    ----------
    path : str or path-like
        The ``.mcap`` file.

    Returns
    -------
    EpisodeLog
        Arrays per field, the metadata and whether the file was closed cleanly.

    Raises
    ------
    LogError
        When the file is empty, not MCAP, damaged other than by being cut
        short, has no ``"wrapsim"`` metadata record, has no ``/wrap/state``
        message (a log cut before its first step), or holds a state or
        action message that does not decode or match its schema.
    OSError
        When the file cannot be read at all.
    """
    path = Path(path)
    size = path.stat().st_size
    if size == 0:
        raise LogError(f"{path}: must be a wrapsim MCAP log; got an empty file (0 bytes; was its writer killed "
                       "before it wrote the header?)")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    metadata = None
    decoded: dict[str, list[dict]] = {STATE_TOPIC: [], ACTION_TOPIC: []}
    counts = {topic: 0 for topic in CHANNELS}
    check = {STATE_TOPIC: validator(STATE_TOPIC), ACTION_TOPIC: validator(ACTION_TOPIC)}
    problem = ""
    for record in _records(path, size):
        if isinstance(record, tuple):
            problem = record[1]
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise LogError(f"{path}: every message must be on a defined channel; got one on channel "
                               f"{record.channel_id} at log time {record.log_time} ns")
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic in decoded:
                decoded[channel.topic].append(_decode(path, record, channel.topic, check[channel.topic]))
        elif isinstance(record, Channel):
            channels.setdefault(record.id, record)
        elif isinstance(record, Schema):
            schemas.setdefault(record.id, record)
        elif isinstance(record, Metadata) and record.name == METADATA_NAME and metadata is None:
            metadata = decode_metadata(record.metadata, source=str(path))
    cut = f" ({problem})" if problem else ""
    if metadata is None:
        raise LogError(f"{path}: a wrapsim log must have its {METADATA_NAME!r} metadata record; got none{cut}")
    if not decoded[STATE_TOPIC]:
        why = "the log was cut before its first step" if problem else "the episode was closed before its first step"
        raise LogError(f"{path}: a wrapsim log must have at least one {STATE_TOPIC} message (the state after "
                       f"reset); got none in {size} bytes{cut}; {why}")
    state = state_columns(decoded[STATE_TOPIC])
    return EpisodeLog(path=path, metadata=metadata, state=state, actions=action_columns(decoded[ACTION_TOPIC]),
                      times=state["t"], counts=counts, complete=not problem, problem=problem)


def _decode(path: Path, message: Message, topic: str, check) -> dict:
    try:
        record = load_json(message.data)
    except ValueError as e:
        raise LogError(f"{path}: {topic} message #{message.sequence} must be UTF-8 JSON; got {e}") from None
    error = check(record)
    if error:
        raise LogError(f"{path}: {topic} message #{message.sequence} must match the {topic} schema; got {error}")
    return record
