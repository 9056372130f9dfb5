"""Read a wrapsim episode log back into numpy arrays, one per field.

Usage::

    log = read_log("logs/tangent_....mcap")
    log.metadata["dt"]                     # 0.02
    log.times                              # (k,) s, one per /wrap/state message
    log.state["length"]                    # (k,)
    log.state["entry"]                     # (k, 3), NaN rows where there was no contact
    log.actions["v_origin"]                # (j, 3), exactly the floats that were written
    log.complete                           # False when the writer died before close()

Conversion of ``/wrap/state`` and ``/wrap/action`` fields (in schema order):

- 3-vectors (``origin``, ``entry``, ``v_origin``...): (k, 3) float64, a row of
  NaN where the value was null;
- numbers (``t``, ``length``, ``length_rate_fd``...): (k,) float64, NaN where null;
- integers (``iterations``, ``step``): (k,) int64, or float64 with NaN when some
  record lacks the field;
- booleans (``converged``): (k,) bool;
- strings (``status``, ``reference_status``): (k,) object array of str, None where null;
- lists of strings (``fallbacks``): (k,) object array of tuples, None where absent.

Optional fields that no record has are left out of the dict.  A file cut short
(its writer was killed) reads up to the last complete chunk with
``complete=False``; any other damage raises :class:`wrapsim.LogError` naming
the file, the byte offset and what is wrong.  Use
:func:`wrapsim.logs.validate_log` for a full report instead of an exception.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import LogError
from .jsonschema_lite import schema_errors
from .mcap_scan import RawMessage, scan_mcap
from .metadata import METADATA_NAME, decode_metadata
from .problem import Problem
from .schemas import ACTION_SCHEMA, ACTION_TOPIC, CHANNELS, STATE_SCHEMA, STATE_TOPIC

#: How many problems a LogError message lists.
MAX_LISTED = 5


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
        One array per ``/wrap/state`` field, k rows (see the module docstring).
    actions : dict of str to numpy.ndarray
        One array per ``/wrap/action`` field (``t`` (j,), ``v_origin`` (j, 3), ``v_insertion`` (j, 3), ...).
    times : (k,) float
        Simulation time of each state (s); the same as ``state["t"]``.
    counts : dict of str to int
        Messages per topic.
    complete : bool
        True when the file was closed cleanly (it has its summary and footer).
    problems : tuple of Problem
        Why the file is incomplete (empty when ``complete``).
    """

    path: Path
    metadata: dict
    state: dict
    actions: dict
    times: np.ndarray
    counts: dict
    complete: bool
    problems: tuple = field(default=())

    def __len__(self) -> int:
        return len(self.times)


def load_json(data: bytes) -> Any:
    """Decode a JSON message strictly (UTF-8, no NaN/Infinity tokens)."""
    return json.loads(data.decode("utf-8"), parse_constant=_reject_constant)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON")


def _kind(schema: dict) -> str:
    names = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
    kind = next(n for n in names if n != "null")
    if kind == "array":
        return "vec3" if schema.get("items", {}).get("type") == "number" else "list"
    return kind


def columns(records: list[dict], schema: dict) -> dict[str, np.ndarray]:
    """Turn decoded records into one array per schema property (see the module docstring).

    Parameters
    ----------
    records : list of dict
        Records valid under ``schema``.
    schema : dict
        An object schema of :mod:`wrapsim.logs.schemas`.
    """
    out: dict[str, np.ndarray] = {}
    required = set(schema.get("required", ()))
    k = len(records)
    for name, prop in schema["properties"].items():
        values = [r.get(name) for r in records]
        present = sum(name in r for r in records)
        if present == 0 and name not in required:
            continue
        kind = _kind(prop)
        if kind == "vec3":
            a = np.full((k, 3), np.nan)
            for i, v in enumerate(values):
                if v is not None:
                    a[i] = v
        elif kind == "number":
            a = np.array([np.nan if v is None else v for v in values], dtype=np.float64).reshape(k)
        elif kind == "integer":
            if present == k and all(v is not None for v in values):
                a = np.array(values, dtype=np.int64).reshape(k)
            else:
                a = np.array([np.nan if v is None else v for v in values], dtype=np.float64).reshape(k)
        elif kind == "boolean" and present == k:
            a = np.array(values, dtype=bool).reshape(k)
        else:
            a = np.empty(k, dtype=object)
            for i, v in enumerate(values):
                a[i] = tuple(v) if isinstance(v, list) else v
        out[name] = a
    return out


def _fail(path: Path, problems: list[Problem]) -> LogError:
    listed = "; ".join(str(p) for p in problems[:MAX_LISTED])
    more = f"; and {len(problems) - MAX_LISTED} more" if len(problems) > MAX_LISTED else ""
    return LogError(f"{path}: not a readable wrapsim log: {listed}{more}")


def _decode(path: Path, message: RawMessage, topic: str, schema: dict) -> dict:
    try:
        record = load_json(message.data)
    except ValueError as e:
        raise _fail(path, [Problem("decode", f"{topic} message #{message.sequence} is not JSON: {e}",
                                   message.offset)]) from None
    errors = schema_errors(record, schema, where=topic, limit=3)
    if errors:
        raise _fail(path, [Problem("schema", "; ".join(errors), message.offset)])
    return record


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
        short, has no ``"wrapsim"`` metadata record, or holds a state or action
        message that does not decode or match its schema.
    OSError
        When the file cannot be read at all.
    """
    path = Path(path)
    scan = scan_mcap(path)
    fatal = [p for p in scan.problems if p.code != "truncated"]
    if fatal:
        raise _fail(path, fatal)
    records = [m for _, m in scan.metadata if m.name == METADATA_NAME]
    if not records:
        raise _fail(path, [Problem("missing_metadata", f"no {METADATA_NAME!r} metadata record"
                                   + (" (the file was cut short before it)" if scan.problems else ""))])
    metadata = decode_metadata(records[0].metadata, source=str(path))
    channels = {**scan.summary_channels, **scan.channels}
    schemas = {STATE_TOPIC: STATE_SCHEMA, ACTION_TOPIC: ACTION_SCHEMA}
    decoded: dict[str, list[dict]] = {STATE_TOPIC: [], ACTION_TOPIC: []}
    counts = {topic: 0 for topic in CHANNELS}
    for message in scan.messages:
        channel = channels.get(message.channel_id)
        if channel is None:
            raise _fail(path, [Problem("unknown_channel", f"message on undefined channel {message.channel_id}",
                                       message.offset)])
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic in decoded:
            decoded[channel.topic].append(_decode(path, message, channel.topic, schemas[channel.topic]))
    state = columns(decoded[STATE_TOPIC], STATE_SCHEMA)
    return EpisodeLog(path=path, metadata=metadata, state=state, actions=columns(decoded[ACTION_TOPIC], ACTION_SCHEMA),
                      times=state["t"], counts=counts, complete=scan.complete, problems=tuple(scan.problems))
