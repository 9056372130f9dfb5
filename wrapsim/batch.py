"""Many cables over the same obstacle(s) at once: :func:`wrap_many` and its :class:`BatchResult`.

The paper's motivation is many cables sharing one surface's precomputation
(238 muscle elements of a lumbar spine, 40 muscles on three knee surfaces).
:func:`wrap_many` solves N cables from ``origins[k]`` to ``insertions[k]``
over one obstacle (anything :func:`wrapsim.wrap` accepts), each warm-started
from the same cable of the previous batch, and returns them as one
:class:`BatchResult`.

Sharing
    Every per-surface precompute (distance table, contact model, walker,
    locator, strip solver, visibility graph) is cached on the
    :class:`~wrapsim.Surface` itself (:mod:`wrapsim.wrap.cache`), so it is
    built once, by the first cable that needs it, and read by all the others.

Equality with ``wrap``
    Cable k of a batch is exactly ``wrapsim.wrap(obstacle, origins[k],
    insertions[k], warm_start=previous[k], **options)``: the batch calls the
    same dispatcher (:func:`wrapsim.api.wrap`), so every obstacle kind it
    accepts works here too.

Failures
    A cable whose solve fails has NaN in :attr:`BatchResult.lengths` and its
    status in :attr:`BatchResult.statuses`; the other cables are solved as
    usual.  Bad input (a wrong shape, a non-finite row, an endpoint inside
    the obstacle, a bad option) raises :class:`~wrapsim.InputError` naming the
    cable, as ``wrap`` would for that cable alone.

The loop
    :func:`solve_cable` is the one per-cable step and :func:`solve_cables`
    the loop over it.  On one convex mesh, the warm steps of all cables run in
    one kernel call (:func:`wrapsim.wrap.solver.compiled_warm_steps`), and only
    the cables it hands back go through :func:`solve_cable`: the result of each
    is the one ``wrap`` gives (``wrap`` runs the same kernel for one cable).
    The batch then keeps the kernel's arrays: the lengths, statuses and
    directions come from them, a compiled cable's :class:`~wrapsim.WrapResult`
    is built when first read (``batch[k]``, iteration, :attr:`BatchResult.results`),
    and the next step reads its warm starts from the arrays.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Iterator, Sequence

import numpy as np

from . import defaults
from .analytic.shapes import Shape
from .api import wrap
from .checks import points
from .errors import ConvergenceError, InputError
from .mesh.surface import Surface
from .result import Status, WrapResult
from .wrap.solver import CompiledSteps, compiled_warm_steps


#: Characters of the longest status value (the dtype of :attr:`BatchResult.statuses`).
_STATUS_CHARS = max(len(s.value) for s in Status)


def obstacle_key(obstacle: Any) -> tuple:
    """The identity of an obstacle as plain values, to match a warm start to its obstacle.

    A Surface is its content hash, a Shape its ``key``; a list or tuple is
    the tuple of its elements' keys (one element: that element's key, as
    :func:`wrapsim.wrap` treats ``[x]`` as ``x``).

    Raises
    ------
    InputError
        ``obstacle`` is none of a Surface, a Shape or a non-empty list of them.
    """
    if isinstance(obstacle, Surface):
        return ("surface", obstacle.content_hash)
    if isinstance(obstacle, Shape):
        return ("shape", obstacle.key)
    if isinstance(obstacle, (list, tuple)) and obstacle:
        keys = tuple(obstacle_key(o) for o in obstacle)
        return keys[0] if len(keys) == 1 else ("list", keys)
    raise InputError("obstacle must be a wrapsim.Surface, a wrapsim.analytic shape or a non-empty list of them; "
                     f"got {type(obstacle).__name__}")


@dataclass(frozen=True, eq=False)
class BatchResult:
    """The results of :func:`wrap_many`: one :class:`~wrapsim.WrapResult` per cable.

    ``batch[k]`` is cable k's result (negative indices count from the end),
    ``len(batch)`` the number of cables, and iterating gives the results in
    order.  Pass the whole batch as the next :func:`wrap_many` call's
    ``warm_start``.

    Attributes
    ----------
    results : tuple of WrapResult
        The per-cable results, in the order of ``origins`` (of a batch the
        compiled warm step solved, built when first read).
    obstacle_key : tuple
        :func:`obstacle_key` of the obstacle solved on; a warm start on another one is refused.
    lengths : (N,) float
        Path lengths (m), read-only; NaN where a cable's solve failed.
    statuses : (N,) str
        Each cable's status value, read-only, as logs record it
        (``batch.statuses == "converged"`` compares elementwise;
        ``batch[k].status`` is the :class:`~wrapsim.Status` itself).
    ok : (N,) bool
        True where the cable's path is usable (``status.ok``).
    seconds : float
        Wall time of the :func:`wrap_many` call (validation and all cables).
    """

    results: tuple[WrapResult, ...]
    obstacle_key: tuple
    seconds: float = 0.0
    lengths: np.ndarray = field(init=False, repr=False)
    statuses: np.ndarray = field(init=False, repr=False)
    ok: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        results = tuple(self.results)
        bad = [type(r).__name__ for r in results if not isinstance(r, WrapResult)]
        if bad:
            raise InputError(f"a BatchResult holds WrapResults; got {sorted(set(bad))}")
        object.__setattr__(self, "results", results)
        lengths = np.fromiter((r.length for r in results), dtype=np.float64, count=len(results))
        statuses = np.array([r.status.value for r in results], dtype=f"<U{_STATUS_CHARS}")
        ok = np.fromiter((r.status.ok for r in results), dtype=bool, count=len(results))
        self._set_arrays(lengths, statuses, ok)

    def _set_arrays(self, lengths: np.ndarray, statuses: np.ndarray, ok: np.ndarray) -> None:
        for name, value in (("lengths", lengths), ("statuses", statuses), ("ok", ok)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def _of(cls, parts: list, compiled: CompiledSteps | None, key: tuple, seconds: float) -> "BatchResult":
        """A batch whose cable k is ``parts[k]``, or, where that is None, the compiled steps' cable k,
        built when first read (:attr:`results`, indexing, iteration): the lengths, statuses and
        directions come from the kernel's arrays."""
        obj = object.__new__(cls)
        object.__setattr__(obj, "obstacle_key", key)
        object.__setattr__(obj, "seconds", seconds)
        object.__setattr__(obj, "_parts", parts)
        object.__setattr__(obj, "_compiled", compiled)
        n = len(parts)
        lengths = np.empty(n)
        statuses = np.empty(n, dtype=f"<U{_STATUS_CHARS}")
        ok = np.ones(n, dtype=bool)
        if compiled is not None:
            done = compiled.done
            lengths[done] = compiled.lengths[done]
            statuses[done] = np.where(compiled.in_contact[done], Status.CONVERGED.value, Status.NO_CONTACT.value)
        for k, r in enumerate(parts):
            if r is not None:
                lengths[k], statuses[k], ok[k] = r.length, r.status.value, r.status.ok
        obj._set_arrays(lengths, statuses, ok)
        return obj

    def __getattr__(self, name: str) -> Any:
        # Reached only for attributes missing from the instance: the results of a batch made by _of.
        parts = self.__dict__.get("_parts") if name == "results" else None
        if parts is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        results = tuple(self[k] for k in range(len(parts)))
        object.__setattr__(self, "results", results)
        return results

    def __getstate__(self) -> dict:
        self.results  # noqa: B018 (builds the lazy results, if any)
        return {k: v for k, v in self.__dict__.items() if k not in ("_parts", "_compiled")}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    def __len__(self) -> int:
        return len(self.lengths)

    def __iter__(self) -> Iterator[WrapResult]:
        return iter(self.results)

    def __getitem__(self, index: Any) -> WrapResult:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
            raise InputError(f"a batch is indexed by a cable number (int); got {type(index).__name__}")
        n = len(self)
        if not -n <= index < n:
            raise IndexError(f"cable index {int(index)} is out of range for a batch of {n} cables")
        results = self.__dict__.get("results")
        if results is not None:
            return results[index]
        k = int(index) % n
        parts = self.__dict__["_parts"]
        if parts[k] is None:  # built once: batch[k] is batch[k]
            parts[k] = self.__dict__["_compiled"].result(k)
        return parts[k]

    def _warm_parts(self) -> tuple[Sequence[WrapResult | None], CompiledSteps | None]:
        """(per-cable warm starts, compiled steps) for the next batch step: a compiled cable's warm
        start is read from the kernel's arrays, so its result need not be built."""
        compiled = self.__dict__.get("_compiled")
        if compiled is None or "results" in self.__dict__:
            return self.results, compiled
        return self.__dict__["_parts"], compiled

    def __repr__(self) -> str:
        counts: dict = {}
        for value in self.statuses.tolist():
            counts[value] = counts.get(value, 0) + 1
        return f"BatchResult({len(self)} cables: {', '.join(f'{k} {v}' for k, v in counts.items()) or 'none'})"

    @property
    def failed(self) -> np.ndarray:
        """Indices of the cables whose solve failed (NaN length)."""
        return np.flatnonzero(~self.ok)

    @property
    def directions(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) unit vectors e_O and e_I of every cable (:attr:`WrapResult.directions`); NaN rows where a cable failed."""
        cached = self.__dict__.get("_directions")
        if cached is None:
            n = len(self)
            e_o = np.full((n, 3), math.nan)
            e_i = np.full((n, 3), math.nan)
            compiled = self.__dict__.get("_compiled")
            from_kernel = compiled.in_contact if compiled is not None else np.zeros(n, bool)
            if from_kernel.any():
                e_o[from_kernel] = compiled.directions[0][from_kernel]
                e_i[from_kernel] = compiled.directions[1][from_kernel]
            for k in np.flatnonzero(self.ok & ~from_kernel).tolist():
                e_o[k], e_i[k] = self[k].directions
            e_o.setflags(write=False)
            e_i.setflags(write=False)
            cached = (e_o, e_i)
            object.__setattr__(self, "_directions", cached)
        return cached

    def rates(self, v_origins: Any = None, v_insertions: Any = None) -> np.ndarray:
        """Analytic rates of length change dL/dt of every cable (Scholz et al. 2016, §3.5).

        Cable k's rate is ``batch[k].rate(v_origins[k], v_insertions[k])``:
        ``-e_O . v_O + e_I . v_I``, and ``|v_I - v_O|`` for a cable whose O
        and I coincide.

        Parameters
        ----------
        v_origins, v_insertions : (N, 3) float, optional
            Velocities of the origins and insertions in m/s (None: at rest).

        Returns
        -------
        (N,) float
            dL/dt in m/s; NaN where a cable's solve failed.

        Raises
        ------
        InputError
            A velocity array of another shape than (N, 3), or with a non-finite row.
        """
        vo = self._velocities("v_origins", v_origins)
        vi = self._velocities("v_insertions", v_insertions)
        e_o, e_i = self.directions
        out = -(e_o[:, 0] * vo[:, 0] + e_o[:, 1] * vo[:, 1] + e_o[:, 2] * vo[:, 2]) \
            + (e_i[:, 0] * vi[:, 0] + e_i[:, 1] * vi[:, 1] + e_i[:, 2] * vi[:, 2])
        # O = I without contact: the length can only grow (WrapResult.rate)
        for k in np.flatnonzero(self.ok & ~np.any(e_o, axis=1)):
            out[k] = float(np.linalg.norm(vi[k] - vo[k]))
        return out

    def _velocities(self, name: str, value: Any) -> np.ndarray:
        n = len(self)
        if value is None:
            return np.zeros((n, 3))
        v = points(name, value)
        if v.shape[0] != n:
            raise InputError(f"{name} must have one row per cable, shape ({n}, 3); got {v.shape}")
        return v


def _endpoints(origins: Any, insertions: Any) -> tuple[np.ndarray, np.ndarray]:
    O = points("origins", origins)
    I = points("insertions", insertions)
    if O.shape != I.shape:
        raise InputError(f"origins and insertions must have the same number of rows; got {O.shape[0]} origins "
                         f"and {I.shape[0]} insertions")
    for name, X in (("origins", O), ("insertions", I)):
        far = np.flatnonzero(np.abs(X).max(axis=1) > defaults.MAX_COORDINATE) if len(X) else []
        if len(far):  # as checks.endpoint says of one cable
            raise InputError(f"{name} must lie within {defaults.MAX_COORDINATE:g} m of the world origin "
                             f"(coordinates in metres); rows {far[:defaults.MAX_REPORTED].tolist()} do not")
    return O, I


def _warm_starts(warm_start: Any, key: tuple, n: int) -> tuple[Sequence[WrapResult | None], CompiledSteps | None]:
    if warm_start is None:
        return (None,) * n, None
    if not isinstance(warm_start, BatchResult):
        hint = " (for one cable use wrapsim.wrap)" if isinstance(warm_start, WrapResult) else ""
        raise InputError(f"warm_start must be a BatchResult from wrap_many or None{hint}; "
                         f"got {type(warm_start).__name__}")
    if warm_start.obstacle_key != key:
        raise InputError("warm_start must come from a batch on this obstacle; got one made on another "
                         f"({_describe(warm_start.obstacle_key)} instead of {_describe(key)})")
    if len(warm_start) != n:
        raise InputError(f"warm_start must have one result per cable ({n}); got a batch of {len(warm_start)}")
    return warm_start._warm_parts()


def _describe(key: tuple) -> str:
    if key[0] == "surface":
        return f"surface {key[1][:12]}"
    if key[0] == "shape":
        return f"{key[1][0]} {key[1][1]}"
    return "[" + ", ".join(_describe(k) for k in key[1]) + "]"


def _hints(hint: Any, n: int) -> Sequence[Any]:
    """Per-cable hints: None, one (3,) point for all cables, or an (N, 3) array."""
    if hint is None:
        return (None,) * n
    a = np.asarray(hint, dtype=object)
    if a.shape == (3,):
        return (hint,) * n
    h = points("hint", hint)
    if h.shape[0] != n:
        raise InputError(f"hint must be one point (3,) or one per cable ({n}, 3); got {h.shape}")
    return h


def solve_cable(obstacle: Any, index: int, origin: np.ndarray, insertion: np.ndarray,
                warm_start: WrapResult | None, hint: Any, options: dict) -> WrapResult:
    """Cable ``index`` of a batch: :func:`wrapsim.wrap` with its errors naming the cable."""
    try:
        return wrap(obstacle, origin, insertion, warm_start=warm_start, hint=hint, **options)
    except (InputError, ConvergenceError) as exc:
        raise type(exc)(f"cable {index}: {exc}") from exc


def solve_cables(obstacle: Any, origins: np.ndarray, insertions: np.ndarray,
                 warm_starts: Sequence[WrapResult | None], hints: Sequence[Any], options: dict,
                 compiled: CompiledSteps | None = None) -> tuple[list, CompiledSteps | None]:
    """The batch loop: (parts, compiled steps), cable k's result being ``parts[k]`` or, where that is
    None, the compiled steps' cable k.

    Warm steps on one convex mesh run in one compiled call for all cables
    (:func:`wrapsim.wrap.solver.compiled_warm_steps`, the same kernel a single
    warm :func:`wrapsim.wrap` runs; ``compiled``, the last step's, gives the
    warm starts of the cables it solved); a cable it hands back (no contacts
    to follow, a topology change, a failed Newton, ...) is solved by
    :func:`solve_cable`, as every cable is on other obstacles.  ``warm_starts[k]``
    is None where ``compiled`` solved cable k.
    """
    surface = obstacle[0] if isinstance(obstacle, (list, tuple)) and len(obstacle) == 1 else obstacle
    n = len(origins)
    steps = None
    if isinstance(surface, Surface) and (compiled is not None or any(w is not None for w in warm_starts)) \
            and all(h is None for h in hints):
        steps = compiled_warm_steps(surface, origins, insertions, warm_starts, options, compiled)
    done = steps.done if steps is not None else np.zeros(n, bool)
    parts = [None if done[k] else
             solve_cable(obstacle, k, origins[k], insertions[k], _warm_start(warm_starts, compiled, k), hints[k],
                         options)
             for k in range(n)]
    return parts, steps


def _warm_start(warm_starts, compiled: CompiledSteps | None, k: int) -> WrapResult | None:
    """Cable k's warm start as a WrapResult (built from the compiled steps where they solved it)."""
    w = warm_starts[k]
    if w is None and compiled is not None and compiled.done[k]:
        return compiled.result(k)
    return w


def wrap_many(obstacle: Any, origins: Any, insertions: Any, *, warm_start: BatchResult | None = None,
              hint: Any = None, **options: Any) -> BatchResult:
    """Wrap N cables, ``origins[k]`` to ``insertions[k]``, over the same obstacle(s).

    Parameters
    ----------
    obstacle : Surface, wrapsim.analytic.Shape, or a list of them
        Anything :func:`wrapsim.wrap` accepts; shared by every cable (its
        precomputation is built once).
    origins, insertions : (N, 3) array_like
        Endpoints in metres, one row per cable, outside the obstacle.
        N = 0 is allowed and gives an empty batch (a model may have no cable
        on some surface); the obstacle is still checked.
    warm_start : BatchResult, optional
        The previous call's batch, on the same obstacle with the same N:
        cable k is warm-started from its cable k.
    hint : (3,) or (N, 3) array_like, optional
        A point near the side to wrap on (analytic shapes), shared by all
        cables or one per cable.
    **options
        Solver options, passed to :func:`wrapsim.wrap` for every cable.

    Returns
    -------
    BatchResult
        Cable k's result equals ``wrapsim.wrap(obstacle, origins[k],
        insertions[k], warm_start=warm_start[k], hint=..., **options)``.  A
        failed cable has NaN length and its status; it does not stop the batch.

    Raises
    ------
    InputError
        origins or insertions not (N, 3), of different N, or with a
        non-finite row (named); an obstacle ``wrap`` does not accept; a warm
        start that is not a BatchResult, is from another obstacle or has
        another N; a bad hint; and, naming the cable, whatever ``wrap``
        refuses for it (an endpoint inside the obstacle, a bad option).
    ConvergenceError
        With ``raise_on_failure=True``, at the first cable that fails (named).
    """
    start = time.perf_counter()
    O, I = _endpoints(origins, insertions)
    key = obstacle_key(obstacle)
    n = O.shape[0]
    warms, compiled = _warm_starts(warm_start, key, n)
    hints = _hints(hint, n)
    parts, steps = solve_cables(obstacle, O, I, warms, hints, options, compiled)
    return BatchResult._of(parts, steps, key, time.perf_counter() - start)
