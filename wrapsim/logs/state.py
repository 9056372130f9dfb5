"""The one list of the fields of a wrapsim step's state.

The environment's ``info`` dict, the ``/wrap/state`` log message and that
message's JSON schema are all derived from :data:`STATE_FIELDS`; no other
module spells the field list out.

Kinds and how a missing value is written:

=========  ========================  ===================  ============================
kind       Python value in ``info``  JSON in the log      missing: info / log / reader
=========  ========================  ===================  ============================
float      float                     number               0.0 / ``null`` / NaN
int        int                       integer              (never missing)
bool       bool                      boolean              (never missing)
str        str                       string               ``""``
vec3       (3,) float64 array        [x, y, z]            zeros / ``null`` / NaN x 3
str_list   str, comma-separated      array of strings     ``""`` / ``[]`` / ``""``
=========  ========================  ===================  ============================

Every key is present on every step with one type (Gymnasium's vector envs
stack ``info`` values across sub-envs).  A float or vec3 that may not exist
names its ``flag``, a bool field (``has_contact``, ``has_length``,
``has_length_rate_fd``, ``has_reference``) that says whether it does.  Where
it does not, ``info`` holds the fill value 0.0 (zeros for a vec3), never NaN:
Gymnasium compares infos with ``==`` (``check_env``'s determinism check), and
NaN is unequal to itself.  The log writes ``null`` whenever the flag is False
(NaN, from callers that use it for "missing", is written as ``null`` too),
and :func:`wrapsim.logs.read_log` gives NaN there, ready for plotting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Field:
    """One field of the state: its name, kind (see the module docstring), unit and meaning."""

    name: str
    kind: str
    unit: str
    description: str
    #: For a float or vec3 that may be missing: the bool field that says whether it exists
    #: (the value is the fill 0.0 in ``info`` and null in the log when the flag is False).
    flag: str = ""

    @property
    def nullable(self) -> bool:
        """True for a float or vec3 that may be missing (null in the log)."""
        return bool(self.flag)


STATE_FIELDS: tuple[Field, ...] = (
    Field("t", "float", "s", "Simulation time"),
    Field("step", "int", "", "Step index within the episode (0 = after reset)"),
    Field("origin", "vec3", "m", "Origin O"),
    Field("insertion", "vec3", "m", "Insertion I"),
    Field("v_origin", "vec3", "m/s", "Velocity of O over the step that led here (zero at reset)"),
    Field("v_insertion", "vec3", "m/s", "Velocity of I over the step that led here (zero at reset)"),
    Field("status", "str", "", "How this step's solve ended (a wrapsim.Status value)"),
    Field("converged", "bool", "", "True when the solver reached its tolerance on a verified path"),
    Field("failure", "str", "", "What failed, in words; empty when the solve is ok"),
    Field("has_length", "bool", "", "True when the solve is ok: length, geodesic_length and length_rate_scholz exist"),
    Field("events", "str_list", "", "Topology events since the last step (wrapsim.Event values)"),
    Field("contacts", "int", "", "Number of contact segments of the path"),
    Field("has_contact", "bool", "", "True when the path touches an obstacle: entry and exit exist"),
    Field("entry", "vec3", "m", "First contact point; missing without contact", flag="has_contact"),
    Field("exit", "vec3", "m", "Last contact point; missing without contact", flag="has_contact"),
    Field("length", "float", "m", "Path length L; missing when the solve failed", flag="has_length"),
    Field("geodesic_length", "float", "m", "Total length of the contact segments; missing when the solve failed",
          flag="has_length"),
    Field("length_rate_fd", "float", "m/s", "Finite-difference rate (L_k - L_{k-1}) / dt; missing at reset "
          "and after a failed solve", flag="has_length_rate_fd"),
    Field("has_length_rate_fd", "bool", "", "True when length_rate_fd exists"),
    Field("length_rate_scholz", "float", "m/s", "Analytic rate -e_O.v_O + e_I.v_I (Scholz et al. 2016); missing "
          "when the solve failed", flag="has_length"),
    Field("length_ref", "float", "m", "Length of the reference (analytic) solution", flag="has_reference"),
    Field("length_rate_ref", "float", "m/s", "Rate of the reference solution", flag="has_reference"),
    Field("reference_status", "str", "", "Status of the reference solve; empty without a reference"),
    Field("has_reference", "bool", "", "True when the reference fields exist"),
    Field("target_length", "float", "m", "The tracking task's target length L*(t)"),
    Field("target_rate", "float", "m/s", "The rate dL*/dt of the target length"),
    Field("iterations", "int", "", "Newton iterations of this step's solve"),
    Field("marching_iterations", "int", "", "Marching iterations of this step's solve (0 if none ran)"),
    Field("residual", "float", "", "Norm of the solver's residual (paper eq. 2)"),
    Field("fallbacks", "str_list", "", "Solver fallbacks taken, in order"),
)

#: Field names in order.
STATE_FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in STATE_FIELDS)

#: The kinds a field can have (see the module docstring).
KINDS: tuple[str, ...] = ("float", "int", "bool", "str", "vec3", "str_list")


# --- derivations: the message, its schema, the reader's columns ---------------------------------------------------
# Everything below is computed from STATE_FIELDS; nothing spells a field name.

def _description(f: Field) -> str:
    unit = f" ({f.unit})" if f.unit else ""
    missing = f"; null when {f.flag} is false" if f.nullable else ""
    return f"{f.description}{unit}{missing}"


def _field_schema(f: Field) -> dict:
    if f.kind == "vec3":
        s: dict = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
    elif f.kind == "str_list":
        s = {"type": "array", "items": {"type": "string"}}
    else:
        s = {"type": {"float": "number", "int": "integer", "bool": "boolean", "str": "string"}[f.kind]}
    if f.nullable:
        s["type"] = [s["type"], "null"]
    s["description"] = _description(f)
    return s


def state_schema() -> dict:
    """The JSON Schema (draft 2020-12) of the ``/wrap/state`` message, derived from :data:`STATE_FIELDS`.

    Every field is required; no other field is allowed; a nullable float or
    vec3 may be ``null``.
    """
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "wrapsim.WrapState",
        "description": "The state of a wrapsim environment after one step (fields: wrapsim.logs.state.STATE_FIELDS)",
        "type": "object",
        "properties": {f.name: _field_schema(f) for f in STATE_FIELDS},
        "required": list(STATE_FIELD_NAMES),
        "additionalProperties": False,
    }


#: The value ``info`` holds for a missing field of each kind (never NaN: see the module docstring).
FILL = {"float": 0.0, "int": 0, "bool": False, "str": "", "str_list": ""}


def fill_value(kind: str):
    """A fresh missing value of ``kind`` in the ``info`` conventions (0.0, zeros, 0, False, "")."""
    return np.zeros(3) if kind == "vec3" else FILL[kind]


def missing_state() -> dict:
    """A state with every field at its "missing" value (0.0, zeros, "", 0, False; every flag False):
    a template for ``info``."""
    return {f.name: fill_value(f.kind) for f in STATE_FIELDS}
