"""Turn Python and numpy values into the JSON a schema describes, refusing anything else.

:func:`compile_encoder` walks a schema once (the same keyword subset as
:mod:`wrapsim.logs.jsonschema_lite`) and returns a function that converts a
value to plain JSON types while checking it:

- numbers: Python or numpy ints and floats (never booleans), within
  ``minimum``/``maximum``; written as floats, so their ``repr`` round-trips
  exactly through JSON.  They must be finite: the encoder of
  :func:`compile_encoder` refuses NaN and infinity in one pass over the whole
  record (JSON's ``allow_nan=False``) and then names the first offending field;
- integers: Python or numpy integers (a float such as ``3.0`` is refused);
- booleans: ``bool`` or ``numpy.bool_``;
- strings: ``str`` or a ``str``-valued :class:`enum.Enum` (e.g. :class:`wrapsim.Status`);
- arrays: lists, tuples or numpy arrays, with ``minItems``/``maxItems``;
  an array of numbers may be any numeric array_like of the right length;
- objects: mappings with every ``required`` key and no key outside
  ``properties`` (these schemas set ``additionalProperties`` to false).

A violation raises :class:`wrapsim.InputError` naming the field, e.g.
``state.entry[1] must be finite; got nan``.  JSON has no NaN or infinity, and
the log must not hold a value the environment did not mean, so nothing is
coerced silently.
"""

from __future__ import annotations

import enum
import json
import math
from collections.abc import Mapping
from typing import Any, Callable

import numpy as np

from ..errors import InputError, LogError

Converter = Callable[[Any, str], Any]
_FLOAT64 = np.dtype(np.float64)

#: Compact JSON that refuses NaN and infinity (a second line of defence behind the converters).
JSON_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=False)


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _scalar(value: Any) -> Any:
    return value.item() if isinstance(value, np.ndarray) and value.ndim == 0 else value


def _number(schema: dict) -> Converter:
    lo, hi = schema.get("minimum"), schema.get("maximum")

    def convert(value: Any, where: str) -> float:
        # Finiteness is checked once per record by the JSON encoder (see compile_encoder).
        if type(value) is float:
            x = value
        else:
            value = _scalar(value)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise InputError(f"{where} must be a number; got {type(value).__name__} {_short(value)}")
            x = float(value)
        if lo is not None and x < lo and x != -math.inf:
            raise InputError(f"{where} must be at least {lo}; got {x!r}")
        if hi is not None and x > hi and x != math.inf:
            raise InputError(f"{where} must be at most {hi}; got {x!r}")
        return x

    return convert


def _integer(schema: dict) -> Converter:
    lo, hi = schema.get("minimum"), schema.get("maximum")

    def convert(value: Any, where: str) -> int:
        value = _scalar(value)
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise InputError(f"{where} must be an integer; got {type(value).__name__} {_short(value)}")
        n = int(value)
        if lo is not None and n < lo:
            raise InputError(f"{where} must be at least {lo}; got {n}")
        if hi is not None and n > hi:
            raise InputError(f"{where} must be at most {hi}; got {n}")
        return n

    return convert


def _boolean(schema: dict) -> Converter:
    def convert(value: Any, where: str) -> bool:
        value = _scalar(value)
        if not isinstance(value, (bool, np.bool_)):
            raise InputError(f"{where} must be a boolean; got {type(value).__name__} {_short(value)}")
        return bool(value)

    return convert


def _string(schema: dict) -> Converter:
    def convert(value: Any, where: str) -> str:
        if isinstance(value, enum.Enum):
            value = value.value
        if not isinstance(value, str):
            raise InputError(f"{where} must be a string; got {type(value).__name__} {_short(value)}")
        return str(value)

    return convert


def _length_check(n: int, lo: int | None, hi: int | None, where: str) -> None:
    if lo is not None and n < lo or hi is not None and n > hi:
        expected = f"exactly {lo}" if lo == hi else f"between {lo or 0} and {hi}" if hi is not None else f"at least {lo}"
        raise InputError(f"{where} must have {expected} items; got {n}")


def _array(schema: dict) -> Converter:
    lo, hi = schema.get("minItems"), schema.get("maxItems")
    items = schema.get("items", {})
    if set(items) - {"description"} == {"type"} and items["type"] == "number":
        def numeric(value: Any, where: str) -> list:
            if type(value) is np.ndarray and value.dtype is _FLOAT64 and value.ndim == 1:
                out = value.tolist()
            elif type(value) in (list, tuple) and all(type(x) is float for x in value):
                out = list(value)
            else:
                a = np.asarray(value)
                if a.dtype.kind not in "fiu" or a.ndim != 1:
                    raise InputError(f"{where} must be a 1-d array of numbers; got {_short(value)}")
                out = a.astype(np.float64).tolist()
            _length_check(len(out), lo, hi, where)
            return out

        return numeric

    item = compile_converter(items)

    def general(value: Any, where: str) -> list:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)):
            raise InputError(f"{where} must be a list; got {type(value).__name__} {_short(value)}")
        _length_check(len(value), lo, hi, where)
        return [item(x, f"{where}[{i}]") for i, x in enumerate(value)]

    return general


def _object(schema: dict) -> Converter:
    if schema.get("additionalProperties", True) is not False:
        raise LogError("encoders need object schemas with additionalProperties: false")
    fields = {k: compile_converter(s) for k, s in schema.get("properties", {}).items()}
    required = list(schema.get("required", ()))
    required_set = frozenset(required)

    def convert(value: Any, where: str) -> dict:
        if not isinstance(value, Mapping):
            raise InputError(f"{where} must be a mapping; got {type(value).__name__} {_short(value)}")
        out = {}
        for key, field in fields.items():
            if key in value:
                out[key] = field(value[key], f"{where}.{key}")
        if len(out) != len(value):
            unknown = [k for k in value if k not in fields]
            raise InputError(f"{where} has unknown field(s) {unknown}; allowed: {list(fields)}")
        if not required_set <= out.keys():
            missing = [k for k in required if k not in out]
            raise InputError(f"{where} is missing required field(s) {missing}")
        return out

    return convert


_KINDS = {"number": _number, "integer": _integer, "boolean": _boolean, "string": _string,
          "array": _array, "object": _object}


def compile_converter(schema: dict) -> Converter:
    """A function ``convert(value, where)`` that returns ``value`` as JSON types valid under ``schema``.

    Parameters
    ----------
    schema : dict
        A schema with one non-null ``type`` per node (optionally with
        ``"null"`` added), as in :mod:`wrapsim.logs.schemas`.

    Returns
    -------
    callable
        ``convert(value, where) -> JSON value``; ``where`` names the value in
        error messages.  Raises :class:`wrapsim.InputError` on a bad value.
    """
    names = schema.get("type")
    names = names if isinstance(names, list) else [names]
    nullable = "null" in names
    kinds = [n for n in names if n != "null"]
    if len(kinds) != 1 or kinds[0] not in _KINDS:
        raise LogError(f"cannot build an encoder for type {schema.get('type')!r}: need one of {sorted(_KINDS)}"
                       " (optionally with 'null')")
    convert = _KINDS[kinds[0]](schema)
    options = [o for o in schema.get("enum", ()) if o is not None]
    if options:
        inner = convert

        def convert(value: Any, where: str) -> Any:
            out = inner(value, where)
            if out not in options:
                raise InputError(f"{where} must be one of {options}; got {_short(out)}")
            return out

    if nullable:
        not_null = convert

        def convert(value: Any, where: str) -> Any:
            return None if value is None else not_null(value, where)
    else:
        required_value = convert

        def convert(value: Any, where: str) -> Any:
            if value is None:
                raise InputError(f"{where} must not be null")
            return required_value(value, where)

    return convert


def compile_encoder(schema: dict, name: str) -> Callable[[Any], tuple[dict, bytes]]:
    """A function ``encode(record) -> (json_dict, utf8_bytes)`` for one channel.

    Parameters
    ----------
    schema : dict
        An object schema of :mod:`wrapsim.logs.schemas`.
    name : str
        What the record is called in error messages (``"state"``, ``"action"``).
    """
    convert = compile_converter(schema)

    def encode(record: Any) -> tuple[dict, bytes]:
        obj = convert(record, name)
        try:
            text = JSON_ENCODER.encode(obj)
        except ValueError:  # NaN or infinity somewhere: say where
            where, value = first_nonfinite(obj, name)
            raise InputError(f"{where} must be finite; got {value!r}") from None
        return obj, text.encode()

    return encode


def first_nonfinite(value: Any, where: str) -> tuple[str, float] | tuple[None, None]:
    """The location and value of the first NaN or infinity in decoded-JSON-like ``value``."""
    if isinstance(value, float) and not math.isfinite(value):
        return where, value
    if isinstance(value, dict):
        items = ((f"{where}.{k}", v) for k, v in value.items())
    elif isinstance(value, list):
        items = ((f"{where}[{i}]", v) for i, v in enumerate(value))
    else:
        return None, None
    for sub_where, sub in items:
        found = first_nonfinite(sub, sub_where)
        if found[0] is not None:
            return found
    return None, None
