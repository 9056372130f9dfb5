"""Input checks shared by the analytic shapes and solvers.

Every public argument is coerced here once; a bad one raises
:class:`~wrapsim.errors.InputError` naming the argument and the value.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import tolerances as tol
from ..checks import point  # noqa: F401  (re-exported: the analytic code's point check)
from ..errors import InputError


def positive(name: str, value: Any) -> float:
    """``value`` as a positive finite float."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a positive number; got {value!r}") from exc
    if not np.isfinite(v) or v <= 0.0:
        raise InputError(f"{name} must be positive and finite; got {value!r}")
    return v


def rotation(name: str, value: Any) -> np.ndarray:
    """``value`` as a (3, 3) proper rotation matrix (orthonormal, det +1, finite)."""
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
    if err > tol.ANALYTIC_ROTATION_TOL:
        raise InputError(
            f"{name} must be orthonormal (|R^T R - I| <= {tol.ANALYTIC_ROTATION_TOL:g}); got {R.tolist()} "
            f"with |R^T R - I| = {err:.3g}")
    det = float(np.linalg.det(R))
    if det < 0.0:
        raise InputError(f"{name} must be a rotation (det +1), not a reflection; got det {det:.6g} for {R.tolist()}")
    return R


def option(name: str, value: Any, *, integer: bool = False) -> float:
    """A solver option: positive and finite (and an integer when asked)."""
    v = positive(name, value)
    if integer:
        if v != int(v):
            raise InputError(f"{name} must be a positive integer; got {value!r}")
        return int(v)
    return v
