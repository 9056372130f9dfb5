"""Argument checks shared across wrapsim: coerce once at the public boundary, or raise
:class:`~wrapsim.errors.InputError` naming the argument and the value."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import InputError


def point(name: str, value: Any) -> np.ndarray:
    """``value`` as a finite (3,) float64 array (a copy)."""
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a (3,) array of numbers; got {value!r}") from exc
    if a.shape != (3,):
        raise InputError(f"{name} must have shape (3,); got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite; got {a.tolist()}")
    return a
