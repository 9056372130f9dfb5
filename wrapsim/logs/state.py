"""The one list of the fields of a wrapsim step's state.

The environment's ``info`` dict, the ``/wrap/state`` log message and that
message's JSON schema are all derived from :data:`STATE_FIELDS`; no other
module spells the field list out.

Kinds and how a missing value is written:

=========  ========================  ===================  ==================
kind       Python value in ``info``  JSON in the log      missing value
=========  ========================  ===================  ==================
float      float                     number               NaN / ``null``
int        int                       integer              (never missing)
bool       bool                      boolean              (never missing)
str        str                       string               ``""``
vec3       (3,) float64 array        [x, y, z]            NaN x 3 / ``null``
str_list   str, comma-separated      array of strings     ``""`` / ``[]``
=========  ========================  ===================  ==================

Every key is present on every step with one type (Gymnasium's vector envs
stack ``info`` values across sub-envs); where a value does not exist the
``has_*`` flag beside it says so.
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
    #: A float or vec3 that may be missing (NaN in ``info``, null in the log).
    nullable: bool = False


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
    Field("events", "str_list", "", "Topology events since the last step (wrapsim.Event values)"),
    Field("contacts", "int", "", "Number of contact segments of the path"),
    Field("entry", "vec3", "m", "First contact point; missing without contact", nullable=True),
    Field("exit", "vec3", "m", "Last contact point; missing without contact", nullable=True),
    Field("length", "float", "m", "Path length L; missing when the solve failed", nullable=True),
    Field("geodesic_length", "float", "m", "Total length of the contact segments; missing when the solve failed",
          nullable=True),
    Field("length_rate_fd", "float", "m/s", "Finite-difference rate (L_k - L_{k-1}) / dt; missing at reset",
          nullable=True),
    Field("has_length_rate_fd", "bool", "", "True when length_rate_fd exists"),
    Field("length_rate_scholz", "float", "m/s", "Analytic rate -e_O.v_O + e_I.v_I (Scholz et al. 2016)",
          nullable=True),
    Field("length_ref", "float", "m", "Length of the reference (analytic) solution", nullable=True),
    Field("length_rate_ref", "float", "m/s", "Rate of the reference solution", nullable=True),
    Field("reference_status", "str", "", "Status of the reference solve; empty without a reference"),
    Field("has_reference", "bool", "", "True when the reference fields exist"),
    Field("target_length", "float", "m", "The tracking task's target length L*(t)", nullable=True),
    Field("target_rate", "float", "m/s", "The rate dL*/dt of the target length", nullable=True),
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
    missing = "; null when missing" if f.nullable else ""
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


def missing_state() -> dict:
    """A state with every field at its "missing" value (NaN, NaN x 3, "", 0, False): a template for ``info``."""
    fill = {"float": lambda: float("nan"), "int": lambda: 0, "bool": lambda: False, "str": lambda: "",
            "vec3": lambda: np.full(3, np.nan), "str_list": lambda: ""}
    return {f.name: fill[f.kind]() for f in STATE_FIELDS}
