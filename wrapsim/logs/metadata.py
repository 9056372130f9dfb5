"""The episode's metadata record: wrapsim version, surface, solver options, dt, motion, seed.

MCAP metadata maps strings to strings.  :func:`encode_metadata` stores string
values as they are (so they read naturally in Foxglove's metadata panel) and
every other value as compact JSON, listing the JSON-encoded keys under the
reserved key :data:`JSON_KEYS_KEY`; :func:`decode_metadata` reverses that
exactly: ``"3"`` stays a string, ``3`` comes back an int, nested dicts and
lists come back as they were, floats bit for bit.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import InputError, LogError
from .encode import load_json

#: Name of the MCAP Metadata record wrapsim writes.
METADATA_NAME = "wrapsim"
#: Reserved key: JSON list of the keys whose values are JSON-encoded.
JSON_KEYS_KEY = "json_keys"
#: Reserved key: the log format, so future readers can tell versions apart.
FORMAT_KEY = "log_format"
FORMAT = "wrapsim-mcap/1"
#: Keys every wrapsim log's metadata must have (the writer adds ``wrapsim_version`` itself).
REQUIRED_KEYS = ("wrapsim_version", "surface", "solver", "dt", "motion", "seed")


def encode_metadata(metadata: Mapping[str, Any]) -> dict[str, str]:
    """Metadata as MCAP's str -> str map.

    Parameters
    ----------
    metadata : mapping of str to JSON-able values
        Strings, numbers, booleans, None, and lists/dicts of those; numpy
        scalars and arrays are stored as Python numbers and lists.  Numbers
        must be finite.

    Returns
    -------
    dict of str to str
        Strings unchanged, everything else JSON, plus :data:`JSON_KEYS_KEY`
        and :data:`FORMAT_KEY`.

    Raises
    ------
    InputError
        For a non-string key, a reserved key, a value JSON cannot hold
        (NaN, infinity, arbitrary objects) or a string that is not valid UTF-8.
    """
    if not isinstance(metadata, Mapping):
        raise InputError(f"metadata must be a mapping of str to JSON-able values; got {type(metadata).__name__}")
    out: dict[str, str] = {}
    json_keys: list[str] = []
    for key, value in metadata.items():
        if not isinstance(key, str) or not key:
            raise InputError(f"metadata keys must be non-empty strings; got {key!r}")
        if key in (JSON_KEYS_KEY, FORMAT_KEY):
            raise InputError(f"metadata key {key!r} is reserved by the log format")
        if isinstance(value, str):
            out[key] = value
            continue
        try:
            out[key] = json.dumps(value, allow_nan=False, separators=(",", ":"), default=_numpy_to_json)
        except (TypeError, ValueError) as e:
            raise InputError(f"metadata[{key!r}] must be JSON-able with finite numbers; got {value!r} ({e})") from None
        json_keys.append(key)
    for key, value in out.items():
        try:
            key.encode("utf-8"), value.encode("utf-8")
        except UnicodeEncodeError:
            raise InputError(f"metadata[{key!r}] is not encodable as UTF-8: {value[:80]!r}") from None
    out[JSON_KEYS_KEY] = json.dumps(json_keys, separators=(",", ":"))
    out[FORMAT_KEY] = FORMAT
    return out


def _numpy_to_json(value: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists (anything else is not JSON-able)."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON-able")  # json.dumps protocol; encode_metadata raises InputError


def decode_metadata(record: Mapping[str, str], source: str = "metadata") -> dict[str, Any]:
    """Invert :func:`encode_metadata`.

    Parameters
    ----------
    record : mapping of str to str
        The MCAP metadata map.
    source : str
        Named in error messages (usually the file).

    Returns
    -------
    dict
        The original values, without the reserved keys.

    Raises
    ------
    LogError
        When the reserved key is missing or malformed, or a listed value is not valid JSON.
    """
    if JSON_KEYS_KEY not in record:
        raise LogError(f"{source}: metadata record has no {JSON_KEYS_KEY!r} key; was it written by wrapsim?")
    try:
        json_keys = json.loads(record[JSON_KEYS_KEY])
    except ValueError as e:
        raise LogError(f"{source}: metadata {JSON_KEYS_KEY!r} is not JSON: {e}") from None
    if not isinstance(json_keys, list) or not all(isinstance(k, str) for k in json_keys):
        raise LogError(f"{source}: metadata {JSON_KEYS_KEY!r} must be a JSON list of strings; got {json_keys!r}")
    missing = [k for k in json_keys if k not in record]
    if missing:
        raise LogError(f"{source}: metadata lists JSON keys {missing} that are not in the record")
    out: dict[str, Any] = {}
    for key, value in record.items():
        if key in (JSON_KEYS_KEY, FORMAT_KEY):
            continue
        if key in json_keys:
            try:
                out[key] = load_json(value)
            except ValueError as e:
                raise LogError(f"{source}: metadata[{key!r}] is not valid JSON ({e}): {value[:80]!r}") from None
        else:
            out[key] = value
    return out

