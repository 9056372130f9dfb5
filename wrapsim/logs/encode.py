"""Turn a step's state (``info`` conventions) and action into the JSON messages of the log.

One converter per field kind of :data:`wrapsim.logs.state.STATE_FIELDS`, built
once from that list (no field name is spelled here):

=========  ============================================  =========================
kind       accepted                                      written
=========  ============================================  =========================
float      int / float / numpy number (not bool)         number; NaN -> ``null``
                                                         when the field is nullable
int        int / numpy integer (not bool, not 3.0)       integer
bool       bool / numpy.bool_                            boolean
str        str, or a str-valued Enum (wrapsim.Status)    string (``""`` stays)
vec3       (3,) array_like of numbers                    [x, y, z]; all-NaN ->
                                                         ``null`` when nullable
str_list   str, comma-separated ("" is empty), or a      array of strings
           list/tuple of str
=========  ============================================  =========================

A nullable field (one with a ``flag``, see :mod:`wrapsim.logs.state`) is
written ``null`` whenever its flag is False, whatever its fill value.
``None`` is accepted for a nullable float or vec3 as well.  Infinity is never
accepted, NaN only where the field is nullable (JSON has neither), and a vec3
with some but not all components NaN is refused: the log must not hold a
value the environment did not mean.  A violation raises
:class:`wrapsim.InputError` naming the field, e.g.
``state.length must be finite (the field is not nullable); got nan``.
"""

from __future__ import annotations

import enum
import json
from collections.abc import Mapping
from typing import Any, Callable

import numpy as np

from ..errors import InputError
from .state import STATE_FIELD_NAMES, STATE_FIELDS, Field

Converter = Callable[[Any, str], Any]
_FLOAT64 = np.dtype(np.float64)

#: Compact JSON that refuses NaN and infinity (a second line of defence behind the converters).
JSON_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=False)


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _scalar(value: Any) -> Any:
    return value.item() if isinstance(value, np.ndarray) and value.ndim == 0 else value


def _float(nullable: bool) -> Converter:
    def convert(value: Any, where: str) -> float | None:
        if type(value) is float:
            x = value
        elif value is None and nullable:
            return None
        else:
            value = _scalar(value)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise InputError(f"{where} must be a number; got {type(value).__name__} {_short(value)}")
            x = float(value)
        if x - x == 0.0:  # finite
            return x
        if x != x and nullable:
            return None
        rule = "finite; NaN marks a missing value" if nullable else "finite (the field is not nullable)"
        raise InputError(f"{where} must be {rule}; got {x!r}")

    return convert


def _int(nullable: bool) -> Converter:
    def convert(value: Any, where: str) -> int:
        value = _scalar(value)
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise InputError(f"{where} must be an integer; got {type(value).__name__} {_short(value)}")
        return int(value)

    return convert


def _bool(nullable: bool) -> Converter:
    def convert(value: Any, where: str) -> bool:
        value = _scalar(value)
        if not isinstance(value, (bool, np.bool_)):
            raise InputError(f"{where} must be a boolean; got {type(value).__name__} {_short(value)}")
        return bool(value)

    return convert


def _str(nullable: bool) -> Converter:
    def convert(value: Any, where: str) -> str:
        if isinstance(value, enum.Enum):
            value = value.value
        if not isinstance(value, str):
            raise InputError(f"{where} must be a string; got {type(value).__name__} {_short(value)}")
        return str(value)

    return convert


def vec3(value: Any, where: str, nullable: bool) -> list[float] | None:
    """``value`` as 3 finite floats, or None for a missing (all-NaN or None) nullable value."""
    if value is None and nullable:
        return None
    if type(value) is np.ndarray and value.dtype is _FLOAT64 and value.shape == (3,):
        out = value.tolist()
    else:
        a = np.asarray(value) if value is not None else np.asarray(np.nan)
        if a.dtype.kind not in "fiu" or a.shape != (3,):
            raise InputError(f"{where} must be a (3,) array of numbers; got {_short(value)}")
        out = a.astype(np.float64).tolist()
    x, y, z = out
    if x - x == 0.0 and y - y == 0.0 and z - z == 0.0:
        return out
    if nullable and x != x and y != y and z != z:
        return None
    expected = "finite, or all NaN for a missing value" if nullable else "finite (the field is not nullable)"
    raise InputError(f"{where} must be {expected}; got {out}")


def _vec3(nullable: bool) -> Converter:
    return lambda value, where: vec3(value, where, nullable)


def _str_list(nullable: bool) -> Converter:
    def convert(value: Any, where: str) -> list[str]:
        if isinstance(value, str):
            return [part.strip() for part in value.split(",") if part.strip()]
        if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
            return [v.value if isinstance(v, enum.Enum) else str(v) for v in value]
        raise InputError(f"{where} must be a comma-separated string (or a list of strings); "
                         f"got {type(value).__name__} {_short(value)}")

    return convert


_CONVERTERS = {"float": _float, "int": _int, "bool": _bool, "str": _str, "vec3": _vec3, "str_list": _str_list}


def converters(fields: tuple[Field, ...]) -> tuple[tuple[str, Converter], ...]:
    """(name, convert(value, where)) for each field, from its kind and ``nullable``."""
    return tuple((f.name, _CONVERTERS[f.kind](f.nullable)) for f in fields)


_STATE = converters(STATE_FIELDS)
_STATE_NAMES = frozenset(STATE_FIELD_NAMES)
_FLAGS = {f.name: f.flag for f in STATE_FIELDS}
_STATE_WHERE = tuple((name, f"state.{name}", convert, _FLAGS[name]) for name, convert in _STATE)


def state_message(state: Any) -> dict:
    """The ``/wrap/state`` JSON object of a step's ``state`` (a mapping with exactly the STATE_FIELDS names).

    Raises
    ------
    InputError
        For a missing or unknown field or a bad value (see the module docstring).
    """
    if not isinstance(state, Mapping):
        raise InputError(f"state must be a mapping with the fields of STATE_FIELDS; got {type(state).__name__}")
    if len(state) != len(_STATE) or not _STATE_NAMES.issuperset(state):
        missing = [n for n in STATE_FIELD_NAMES if n not in state]
        unknown = [k for k in state if k not in _STATE_NAMES]
        raise InputError(f"state must have exactly the fields of wrapsim.logs.state.STATE_FIELDS; "
                         f"missing {missing}, unknown {unknown}")
    return {name: None if flag and not state[flag] else convert(state[name], where)
            for name, where, convert, flag in _STATE_WHERE}


def action_message(t: float, step: int, v_origin: Any, v_insertion: Any) -> dict:
    """The ``/wrap/action`` JSON object: the endpoint velocities (m/s) applied over the step ending at ``t``."""
    return {"t": t, "step": step, "v_origin": vec3(v_origin, "v_origin", False),
            "v_insertion": vec3(v_insertion, "v_insertion", False)}


def dumps(obj: Any) -> bytes:
    """Compact UTF-8 JSON of checked values (refuses NaN and infinity)."""
    return JSON_ENCODER.encode(obj).encode()



def load_json(data: bytes | str) -> Any:
    """Decode JSON strictly (UTF-8, no NaN/Infinity tokens); ValueError otherwise (json's own protocol)."""
    return json.loads(data.decode("utf-8") if isinstance(data, (bytes, bytearray)) else data,
                      parse_constant=_reject_constant)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON")  # caught by the callers, which raise LogError or add a Problem
