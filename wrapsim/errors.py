"""The exceptions wrapsim raises.

One small hierarchy: everything derives from :class:`WrapsimError`, and each
class also derives from the built-in exception a caller would expect
(``ValueError`` for bad input, ``RuntimeError`` for a solver that gave up).
"""

from __future__ import annotations


class WrapsimError(Exception):
    """Base class of every exception raised by wrapsim."""


class MeshError(WrapsimError, ValueError):
    """A triangle mesh is malformed: bad arrays, degenerate or non-manifold faces, holes."""


class InputError(WrapsimError, ValueError):
    """An argument has the wrong shape, a non-finite value or is out of range."""


class ConvergenceError(WrapsimError, RuntimeError):
    """An iterative solver did not reach its tolerance and the caller asked for an exception."""


class MemoryLimitError(WrapsimError, MemoryError):
    """A precomputation would need more memory than the configured limit allows."""


class LogError(WrapsimError, ValueError):
    """An MCAP log is corrupt, truncated or does not match the wrapsim schema."""
