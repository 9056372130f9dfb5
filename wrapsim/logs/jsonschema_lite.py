"""A validator for the small subset of JSON Schema that wrapsim's log schemas use.

wrapsim's runtime dependencies do not include the ``jsonschema`` package, so
logs are validated here.  The supported keywords and their meaning follow JSON
Schema draft 2020-12:

- ``type``: a name or a list of names among ``null``, ``boolean``,
  ``integer``, ``number``, ``string``, ``array``, ``object``.  ``true`` and
  ``false`` are booleans, never numbers; ``1.0`` is an integer.
- ``properties``, ``required``, ``additionalProperties`` (a boolean or a
  schema) for objects; ``items``, ``minItems``, ``maxItems`` for arrays;
  ``minimum``, ``maximum`` for numbers; ``enum`` for any value.
- Keywords that only annotate (``title``, ``description``, ``$schema``,
  ``$comment``, ``$id``) are ignored.

Anything else (``$ref``, ``oneOf``, ``pattern``, ...) is refused by
:func:`check_supported` rather than silently ignored, so a schema that passes
that check is validated completely.  The test suite cross-checks
:func:`schema_errors` against ``jsonschema`` on valid and invalid messages.
"""

from __future__ import annotations

import math
from typing import Any

from ..errors import LogError

ANNOTATIONS = frozenset({"title", "description", "$schema", "$comment", "$id"})
KEYWORDS = frozenset({"type", "properties", "required", "additionalProperties", "items", "minItems", "maxItems",
                      "enum", "minimum", "maximum"})
TYPES = frozenset({"null", "boolean", "integer", "number", "string", "array", "object"})


def check_supported(schema: Any, where: str = "#") -> None:
    """Raise unless ``schema`` uses only the keywords this module implements.

    Parameters
    ----------
    schema : dict
        A JSON Schema (decoded JSON).
    where : str
        JSON-pointer-like location used in the message.

    Raises
    ------
    LogError
        Naming the first unsupported keyword or malformed keyword value.
    """
    if not isinstance(schema, dict):
        raise LogError(f"schema at {where} must be an object; got {type(schema).__name__}")
    unknown = sorted(set(schema) - KEYWORDS - ANNOTATIONS)
    if unknown:
        raise LogError(f"schema at {where} uses unsupported keyword(s) {unknown}; supported: {sorted(KEYWORDS)}")
    if "type" in schema:
        names = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        bad = [n for n in names if n not in TYPES]
        if bad or not names:
            raise LogError(f"schema at {where}: unknown type name(s) {bad or names}; expected some of {sorted(TYPES)}")
    for key in ("minItems", "maxItems"):
        if key in schema and (type(schema[key]) is not int or schema[key] < 0):
            raise LogError(f"schema at {where}: {key} must be a non-negative integer; got {schema[key]!r}")
    for key in ("minimum", "maximum"):
        if key in schema and (isinstance(schema[key], bool) or not isinstance(schema[key], (int, float))):
            raise LogError(f"schema at {where}: {key} must be a number; got {schema[key]!r}")
    if "enum" in schema and not isinstance(schema["enum"], list):
        raise LogError(f"schema at {where}: enum must be a list; got {schema['enum']!r}")
    if "required" in schema and not (isinstance(schema["required"], list)
                                     and all(isinstance(k, str) for k in schema["required"])):
        raise LogError(f"schema at {where}: required must be a list of strings; got {schema['required']!r}")
    if "properties" in schema:
        if not isinstance(schema["properties"], dict):
            raise LogError(f"schema at {where}: properties must be an object")
        for name, sub in schema["properties"].items():
            check_supported(sub, f"{where}/properties/{name}")
    if "items" in schema:
        check_supported(schema["items"], f"{where}/items")
    extra = schema.get("additionalProperties", True)
    if not isinstance(extra, bool):
        check_supported(extra, f"{where}/additionalProperties")


def _is_type(value: Any, name: str) -> bool:
    if name == "null":
        return value is None
    if name == "boolean":
        return isinstance(value, bool)
    if name == "string":
        return isinstance(value, str)
    if name == "array":
        return isinstance(value, list)
    if name == "object":
        return isinstance(value, dict)
    if isinstance(value, bool):
        return False
    if name == "number":
        return isinstance(value, (int, float))
    # integer: an int, or a float with no fractional part (draft 2020-12)
    return isinstance(value, int) or (isinstance(value, float) and math.isfinite(value) and value.is_integer())


def _equal(a: Any, b: Any) -> bool:
    """JSON equality: booleans never equal numbers; 1 equals 1.0."""
    if isinstance(a, bool) or isinstance(b, bool):
        return isinstance(a, bool) and isinstance(b, bool) and a == b
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a == b
    return type(a) is type(b) and a == b


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def schema_errors(instance: Any, schema: dict, where: str = "$", limit: int = 20) -> list[str]:
    """Every way ``instance`` fails ``schema``, as readable messages.

    Parameters
    ----------
    instance : object
        Decoded JSON (dicts, lists, str, int, float, bool, None).
    schema : dict
        A schema that passes :func:`check_supported`.
    where : str
        Name of the instance's root in the messages, e.g. ``"$"`` or ``"state"``.
    limit : int
        Stop after this many messages.

    Returns
    -------
    list of str
        Empty when the instance is valid; otherwise messages like
        ``"$.origin: expected at most 3 items; got 4"``.
    """
    errors: list[str] = []
    _collect(instance, schema, where, errors, limit)
    return errors


def is_valid(instance: Any, schema: dict) -> bool:
    """True when ``instance`` matches ``schema`` (see :func:`schema_errors`)."""
    return not schema_errors(instance, schema, limit=1)


def _collect(value: Any, schema: dict, where: str, errors: list[str], limit: int) -> None:
    if len(errors) >= limit:
        return
    if "type" in schema:
        names = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_is_type(value, n) for n in names):
            expected = " or ".join(names)
            errors.append(f"{where}: expected {expected}; got {_json_type(value)} {_short(value)}")
            return
    if "enum" in schema and not any(_equal(value, option) for option in schema["enum"]):
        errors.append(f"{where}: expected one of {schema['enum']}; got {_short(value)}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if "minimum" in schema and value < schema["minimum"]:
            errors.append(f"{where}: expected at least {schema['minimum']}; got {_short(value)}")
        if "maximum" in schema and value > schema["maximum"]:
            errors.append(f"{where}: expected at most {schema['maximum']}; got {_short(value)}")
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            errors.append(f"{where}: expected at least {schema['minItems']} items; got {len(value)}")
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            errors.append(f"{where}: expected at most {schema['maxItems']} items; got {len(value)}")
        if "items" in schema:
            for i, item in enumerate(value):
                _collect(item, schema["items"], f"{where}[{i}]", errors, limit)
    if isinstance(value, dict):
        properties = schema.get("properties", {})
        for key in schema.get("required", ()):
            if key not in value:
                errors.append(f"{where}: missing required field {key!r}")
        extra = schema.get("additionalProperties", True)
        for key, item in value.items():
            if key in properties:
                _collect(item, properties[key], f"{where}.{key}", errors, limit)
            elif extra is False:
                errors.append(f"{where}: unexpected field {key!r}; allowed: {sorted(properties)}")
            elif isinstance(extra, dict):
                _collect(item, extra, f"{where}.{key}", errors, limit)
    del errors[limit:]


def _json_type(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "array"
    if isinstance(value, dict):
        return "object"
    return type(value).__name__
