"""Argument checks, in one place: coerce once at the public boundary, or raise
:class:`~wrapsim.errors.InputError` saying what, what was expected and what came.

Every public function of wrapsim checks its arguments with these; no other
module writes its own version of a check that is here.
"""

from __future__ import annotations

import math
from typing import Any, Iterable

import numpy as np

from . import defaults
from .errors import InputError


def point(name: str, value: Any) -> np.ndarray:
    """``value`` as a finite (3,) float64 array (a copy)."""
    return _point(name, value)[0]


def _point(name: str, value: Any) -> tuple[np.ndarray, list]:
    """:func:`point`, and its coordinates as Python floats."""
    if type(value) is np.ndarray and value.dtype == _FLOAT64 and value.shape == (3,):
        a = value.copy()  # the common case, a third of np.array's time
    else:
        try:
            a = np.array(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name} must be a (3,) array of numbers; got {value!r}") from exc
        if a.shape != (3,):
            raise InputError(f"{name} must have shape (3,); got {a.shape}")
    xyz = a.tolist()
    x, y, z = xyz
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):  # a tenth of np.isfinite's time here
        raise InputError(f"{name} must be finite; got {xyz}")
    return a, xyz


_FLOAT64 = np.dtype(np.float64)


def points(name: str, value: Any, *, min_rows: int = 0) -> np.ndarray:
    """``value`` as a finite (n, 3) float64 array (a copy) with at least ``min_rows`` rows."""
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be an (n, 3) array of numbers; got {type(value).__name__}") from exc
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"{name} must have shape (n, 3); got {a.shape}")
    if a.shape[0] < min_rows:
        raise InputError(f"{name} must have at least {min_rows} rows; got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))[: defaults.MAX_REPORTED]
        raise InputError(f"{name} must be finite; rows {bad.tolist()} are not")
    return a


def number(name: str, value: Any) -> float:
    """``value`` as a finite float (bools refused)."""
    if isinstance(value, bool):
        raise InputError(f"{name} must be a number; got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a number; got {value!r}") from exc
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite; got {value!r}")
    return v


def positive(name: str, value: Any) -> float:
    """``value`` as a positive finite float."""
    if isinstance(value, bool):
        raise InputError(f"{name} must be a positive number; got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a positive number; got {value!r}") from exc
    if not math.isfinite(v) or v <= 0.0:
        raise InputError(f"{name} must be positive and finite; got {value!r}")
    return v


def non_negative(name: str, value: Any) -> float:
    """``value`` as a finite float >= 0."""
    v = number(name, value)
    if v < 0.0:
        raise InputError(f"{name} must be >= 0; got {value!r}")
    return v


def positive_int(name: str, value: Any) -> int:
    """``value`` as an int >= 1 (bools and non-integral floats refused)."""
    if isinstance(value, bool):
        raise InputError(f"{name} must be a positive integer; got {value!r}")
    try:
        v = int(value)
        integral = v == value
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{name} must be a positive integer; got {value!r}") from exc
    if not integral or v < 1:
        raise InputError(f"{name} must be a positive integer; got {value!r}")
    return v


def choice(name: str, value: Any, allowed: Iterable[Any]) -> Any:
    """``value`` if it is one of ``allowed``."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise InputError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")
    return value


def rotation(name: str, value: Any) -> np.ndarray:
    """``value`` as a (3, 3) proper rotation matrix (orthonormal, det +1, finite); None is the identity."""
    if value is None:
        return np.eye(3)
    try:
        R = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a (3, 3) rotation matrix; got {value!r}") from exc
    if R.shape != (3, 3):
        raise InputError(f"{name} must have shape (3, 3); got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise InputError(f"{name} must be finite; got {R.tolist()}")
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    limit = defaults.ANALYTIC_ROTATION_TOL
    if err > limit:
        raise InputError(
            f"{name} must be orthonormal (|R^T R - I| <= {limit:g}); got {R.tolist()} with |R^T R - I| = {err:.3g}")
    det = float(np.linalg.det(R))
    if det < 0.0:
        raise InputError(f"{name} must be a rotation (det +1), not a reflection; got det {det:.6g} for {R.tolist()}")
    return R


def option(name: str, value: Any, *, integer: bool = False) -> float:
    """A solver option: positive and finite (and an integer when asked)."""
    return positive_int(name, value) if integer else positive(name, value)


# --- non_negative_int ---
def non_negative_int(name: str, value: Any) -> int:
    """``value`` as an int >= 0 (bools and non-integral floats refused)."""
    if isinstance(value, bool):
        raise InputError(f"{name} must be a non-negative integer; got {value!r}")
    try:
        v = int(value)
        integral = v == value
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{name} must be a non-negative integer; got {value!r}") from exc
    if not integral or v < 0:
        raise InputError(f"{name} must be a non-negative integer; got {value!r}")
    return v


# --- endpoint ---
def endpoint(name: str, value: Any) -> np.ndarray:
    """A cable endpoint: :func:`point`, and no further than ``defaults.MAX_COORDINATE`` metres from the
    world origin (beyond it squared distances overflow and the scene is not in metres)."""
    x, xyz = _point(name, value)
    if max(abs(xyz[0]), abs(xyz[1]), abs(xyz[2])) > defaults.MAX_COORDINATE:
        raise InputError(f"{name} must lie within {defaults.MAX_COORDINATE:g} m of the world origin "
                         f"(coordinates in metres); got {x.tolist()}")
    return x
