"""Wrapping a cable over triangle meshes: the paper's Newton method (§2.1) on a chain of
any number of contact segments (:mod:`wrapsim.wrap.chain`), over one mesh or several.

Pipeline of :func:`wrap_meshes` (and :func:`wrap_mesh`, its one-obstacle form):

1. check the endpoints (shape, finite, outside every surface);
2. if O and I coincide or the segment O-I misses every surface, the path is
   that segment (status ``no_contact``);
3. warm steps: seed the chain from the warm start (extrapolated from the last
   two steps when that lowers the residual) and settle it (below); if that
   fails, follow the branch from the warm start's endpoints in 2, 4, 8, ...
   sub-steps; only when the branch is lost that way fall back to a cold solve
   (a ``side_switch`` event);
4. cold solves: several starts (Marching from the closest points, the paper's
   start; the shortest silhouette pairs; the points where O-I crosses each
   surface), each settled; the shortest verified path wins;
5. settling a chain: Newton on all contact points jointly, then topology
   changes until none applies: a contact whose neighbours see each other
   past it is lifted off (always shorter), a free segment that enters an
   obstacle gets a new contact where it crosses (touch-down), a contact that
   folds back (D = -T) is dropped;
6. every path is verified (:mod:`wrapsim.wrap.verify`) before it is reported
   ok; a failed result says what failed.
"""

from __future__ import annotations

import time
from dataclasses import MISSING, dataclass, fields
from dataclasses import field as dataclass_field  # MeshWarmState has a field named "field"
from typing import Any, Sequence

import numpy as np

from .. import defaults
from ..checks import choice, endpoint, positive, positive_int
from ..errors import ConvergenceError, InputError
from ..mesh.locate import closest_on_triangles
from ..mesh.surface import Surface
from ..result import ContactPoint, ContactSegment, Event, Status, WrapResult
from .cache import graph_of, model_of, union_graph_of
from .global_stage import (cable_candidates, distance_field, field_bound, field_path, field_variants, polish,
                           polished_in_order, reroute)
from .chain import ChainEvaluation, Contact, chain_arrays, evaluate_chain, newton_chain, pack, position, unpack
from . import warm_kernel
from .contact_model import ContactModel
from .marching import march
from .silhouette import silhouette_starts
from .verify import clip_to_bounds, crossing_parameters, dip_allowance, free_segment_depth, path_failure

#: Names of the geodesic length interpolation; "hermite" is the old name of "gradient".
LENGTH_METHODS = {"gradient": "gradient", "hermite": "gradient", "linear": "linear"}


@dataclass(frozen=True)
class MeshOptions:
    """Validated options of the mesh solver (names as accepted by :func:`wrap_mesh`)."""

    tol: float = defaults.NEWTON_TOL
    max_iterations: int = defaults.NEWTON_MAX_ITERATIONS
    marching_step: float = defaults.MARCHING_STEP
    marching_tol: float = defaults.MARCHING_TOL
    marching_max_iterations: int = defaults.MARCHING_MAX_ITERATIONS
    length_interpolation: str = "gradient"
    raise_on_failure: bool = False
    max_contacts: int = defaults.MAX_CONTACTS
    max_substeps: int = defaults.WARM_MAX_SUBSTEPS

    @classmethod
    def from_options(cls, options: dict) -> "MeshOptions":
        """Check every option (:mod:`wrapsim.checks`) and fill in the defaults, read now.

        Without options, the options of the defaults as they are now (kept while they stay so).
        """
        if not options:
            key = (defaults.NEWTON_TOL, defaults.NEWTON_MAX_ITERATIONS, defaults.MARCHING_STEP, defaults.MARCHING_TOL,
                   defaults.MARCHING_MAX_ITERATIONS, defaults.MAX_CONTACTS, defaults.WARM_MAX_SUBSTEPS,
                   defaults.NEWTON_MIN_TOL)
            if _DEFAULT_OPTIONS[0] != key:
                _DEFAULT_OPTIONS[:] = [key, cls._checked({})]
            return _DEFAULT_OPTIONS[1]
        return cls._checked(options)

    @classmethod
    def _checked(cls, options: dict) -> "MeshOptions":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise InputError(f"unknown mesh solver option(s) {unknown}; expected some of {sorted(known)}")
        values = {
            "tol": defaults.NEWTON_TOL, "max_iterations": defaults.NEWTON_MAX_ITERATIONS,
            "marching_step": defaults.MARCHING_STEP, "marching_tol": defaults.MARCHING_TOL,
            "marching_max_iterations": defaults.MARCHING_MAX_ITERATIONS, "length_interpolation": "gradient",
            "raise_on_failure": False, "max_contacts": defaults.MAX_CONTACTS,
            "max_substeps": defaults.WARM_MAX_SUBSTEPS,
        }
        values.update(options)
        tol = positive("tol", values["tol"])
        if tol < defaults.NEWTON_MIN_TOL:
            raise InputError(f"tol too small: {tol!r} is below the residual's round-off ({defaults.NEWTON_MIN_TOL:g})")
        return cls(
            tol=tol,
            max_iterations=positive_int("max_iterations", values["max_iterations"]),
            marching_step=positive("marching_step", values["marching_step"]),
            marching_tol=positive("marching_tol", values["marching_tol"]),
            marching_max_iterations=positive_int("marching_max_iterations", values["marching_max_iterations"]),
            length_interpolation=LENGTH_METHODS[choice("length_interpolation", values["length_interpolation"],
                                                       LENGTH_METHODS)],
            raise_on_failure=bool(choice("raise_on_failure", values["raise_on_failure"], (True, False))),
            max_contacts=positive_int("max_contacts", values["max_contacts"]),
            max_substeps=positive_int("max_substeps", values["max_substeps"]),
        )


#: (defaults key, MeshOptions) of the last call without options.
_DEFAULT_OPTIONS: list = [None, None]


@dataclass(frozen=True)
class MeshWarmState:
    """What a mesh solve hands to the next step (``WrapResult.warm``).

    Attributes
    ----------
    surface_keys : tuple of str
        Content hashes of the surfaces solved on, in order; a warm start from others is refused.
    clearance : tuple of (float, float)
        Per surface, lower bounds on the distances of O and I to it (m): while
        an endpoint moves less than its clearance it is still outside.
    segment_hits : tuple of int
        Per surface, the face the segment O-I crossed (-1 if it missed), tried first next step.
    contacts : tuple of Contact or None
        The chain's contact segments (obstacle, P, Q as (face, bary)); None after a failed solve.
    previous_contacts : (2 m, 3) float array or None
        Positions of the contact points (P_1, Q_1, P_2, ...) of this solve's own warm start,
        for the next step's predictor (read-only).
    field : DistanceField or None
        One non-convex surface, or several surfaces (on their union graph):
        the graph distances from one endpoint
        (:func:`~wrapsim.wrap.global_stage.distance_field`) that the warm steps
        use to bound the shortest path every step; shared between steps while
        that endpoint stays near its source.
    taut : Candidate or None
        When the path is the global stage's graph path pulled taut (no Newton
        root): that graph path; the next warm step takes the taut path again
        instead of Newton, the shorter of the graph's shortest path and this
        one through the same nodes, both pulled taut.
    packed : (faces, barys, previous, evals, before) or None
        ``contacts`` and ``previous_contacts`` as the compiled warm step takes
        them, the chain's evaluation at ``contacts`` and the step's endpoints,
        length and clearances (read-only arrays, set by that step): the next
        compiled step copies them instead of packing the contacts again, and
        re-evaluates only what depends on the endpoints
        (:func:`~wrapsim.wrap.chain.chain_ends`).  Not compared.
    """

    surface_keys: tuple[str, ...]
    clearance: tuple[tuple[float, float], ...]
    segment_hits: tuple[int, ...] = ()
    contacts: tuple[Contact, ...] | None = None
    previous_contacts: np.ndarray | None = dataclass_field(default=None, compare=False)
    field: Any = None
    taut: Any = None
    packed: tuple | None = dataclass_field(default=None, compare=False, repr=False)

    @property
    def surface_key(self) -> str:
        """The first surface's content hash (one-obstacle solves)."""
        return self.surface_keys[0]


def check_outside(surface: Surface, name: str, x: np.ndarray, previous: tuple | None = None) -> float:
    """Raise :class:`InputError` if ``x`` is inside or on the surface; return a lower
    bound on its distance to the surface.

    ``previous`` = (point, clearance) from the last step: the distance to a
    surface is 1-Lipschitz, so while the point has moved less than its old
    clearance it is still outside, and the exact query is skipped.
    """
    margin = defaults.ON_SURFACE_RTOL * surface.mean_edge_length
    if previous is not None:
        bound = previous[1] - float(np.linalg.norm(x - previous[0]))
        if bound > max(margin, 0.25 * previous[1]):
            return bound
    d = surface.signed_distance(x)
    if d <= margin:
        where = "inside" if d < 0 else "on"
        raise InputError(
            f"{name} {np.round(x, 9).tolist()} is {where} the surface {surface.name!r} "
            f"(signed distance {d:.6g} m); endpoints must lie outside the obstacle"
        )
    return d


def straight_result(O: np.ndarray, I: np.ndarray, diagnostics: dict | None = None,
                    warm: MeshWarmState | None = None, events=()) -> WrapResult:
    """The path without contact: the segment O-I."""
    L = float(np.linalg.norm(I - O))
    return WrapResult(O, I, Status.NO_CONTACT, (), L, np.zeros(0), 0, True, events=events,
                      diagnostics=diagnostics or {}, warm=warm)


def wrap_mesh(surface: Surface, origin: Any, insertion: Any, *, warm_start: WrapResult | None = None,
              hint: Any = None, **options: Any) -> WrapResult:
    """Wrap a cable from O to I over a triangle-mesh surface (any number of contact segments).

    Parameters
    ----------
    surface : Surface
    origin, insertion : (3,) array_like
        Endpoints in metres, outside the surface.
    warm_start : WrapResult, optional
        A previous result on the same surface; its contact points seed Newton
        and Marching is skipped.  A result without contact seeds nothing.
    hint : None
        Not used on meshes (the starts find the side); must be None.
    tol : float
        Newton tolerance on |f| (default ``defaults.NEWTON_TOL``).
    max_iterations : int
        Newton iteration limit per settle (default ``defaults.NEWTON_MAX_ITERATIONS``).
    marching_step, marching_tol, marching_max_iterations
        Marching step k, tolerance on |e| and limit (paper §2.3).
    length_interpolation : {"gradient", "linear"}
        How the geodesic length is interpolated between vertices: with the
        gradient correction (default, see :mod:`wrapsim.wrap.contact_model`;
        ``"hermite"`` is an alias) or barycentrically as in the paper.
    max_contacts : int
        Most contact segments a path may have (default ``defaults.MAX_CONTACTS``).
    max_substeps : int
        A failed warm step is retried in up to this many sub-steps from the
        warm start's endpoints (default ``defaults.WARM_MAX_SUBSTEPS``).
    raise_on_failure : bool
        Raise :class:`~wrapsim.ConvergenceError` instead of returning a failed status.

    Returns
    -------
    WrapResult
        ``events`` lists topology changes since the warm start;
        ``diagnostics`` holds ``newton_iterations`` (per settle), ``fallbacks``
        (what was retried), ``starts`` (cold starts tried), ``substeps`` and
        ``seconds``; ``warm`` is a :class:`MeshWarmState`.

    Raises
    ------
    InputError
        Bad endpoints (wrong shape, non-finite, inside or on the surface),
        bad options, a hint, or a warm start from another surface.
    """
    if hint is not None:
        raise InputError("hint is only used by analytic shapes; on meshes the starts find the side; got "
                         f"{hint!r}")
    if not isinstance(surface, Surface):
        raise InputError(f"surface must be a wrapsim.Surface; got {type(surface).__name__}")
    return wrap_meshes([surface], origin, insertion, warm_start=warm_start, **options)


def wrap_meshes(surfaces: Sequence[Surface], origin: Any, insertion: Any, *,
                warm_start: WrapResult | None = None, **options: Any) -> WrapResult:
    """Wrap a cable from O to I over several meshes, met in any order (see :func:`wrap_mesh`).

    ``ContactSegment.obstacle`` indexes ``surfaces``.  A warm step on one smooth convex mesh
    (matrix mode) runs in one kernel (:mod:`wrapsim.wrap.warm_kernel`); what it does not settle
    (a topology change, a failed Newton, ...) goes through the Python path below from the same
    inputs, with ``diagnostics["compiled_step"]`` saying why.
    """
    start = time.perf_counter()
    opts = MeshOptions.from_options(options)
    surfaces = list(surfaces)
    if not surfaces or not all(isinstance(s, Surface) for s in surfaces):
        raise InputError(f"obstacles must be a non-empty list of wrapsim.Surface; got "
                         f"{[type(s).__name__ for s in surfaces]}")
    O = endpoint("origin", origin)
    I = endpoint("insertion", insertion)
    warm = _warm_state(surfaces, warm_start)
    compiled = None
    if warm is not None and warm.contacts is not None and len(surfaces) == 1 and surfaces[0].is_smooth_convex:
        compiled = _compiled_warm_step(surfaces[0], O, I, warm_start, warm, opts, start)
        if isinstance(compiled, WrapResult):
            return compiled
    clearance = tuple(
        (check_outside(s, "origin", O, warm and (warm_start.origin, warm.clearance[k][0])),
         check_outside(s, "insertion", I, warm and (warm_start.insertion, warm.clearance[k][1])))
        for k, s in enumerate(surfaces))
    hits = []
    for k, s in enumerate(surfaces):
        hit = -1
        clipped = None if np.array_equal(O, I) else clip_to_bounds(s, O, I)
        if clipped is not None:
            near = None if warm is None or warm.segment_hits[k] < 0 else s.locator.faces_around(warm.segment_hits[k])
            hit = s.locator.segment_hit_face(*clipped, first_try=near)
        hits.append(hit)
    hits = tuple(hits)
    keys = tuple(s.content_hash for s in surfaces)
    models = [model_of(s) for s in surfaces]
    diagnostics: dict[str, Any] = {"fallbacks": [], "newton_iterations": []}
    if compiled is not None:
        diagnostics["compiled_step"] = compiled  # why the compiled warm step handed over
    solver = _Solver(surfaces, models, opts, diagnostics)
    seed = warm.contacts if warm is not None else None
    events: tuple[Event, ...] = ()
    outcome = None
    if seed or (seed is not None and max(hits) >= 0 and warm_start.status.ok):
        outcome = solver.warm(seed, warm, warm_start, O, I)
        if outcome is None:
            diagnostics["fallbacks"].append("cold")
    if outcome is None and (max(hits) >= 0 or seed):
        outcome = solver.cold(O, I, hits)
        if outcome is not None and seed:
            events = (Event.SIDE_SWITCH,)
    if outcome is None and max(hits) < 0:
        outcome = _Settled((), None, "")
    diagnostics["seconds"] = time.perf_counter() - start
    if outcome is None:
        failure = solver.last_failure or "no start converged"
        status = solver.last_status
        if status is Status.NEWTON_FAILED and diagnostics.get("marching_converged") is False:
            status = Status.INIT_FAILED
        warm_out = MeshWarmState(keys, clearance, hits)
        result = WrapResult(O, I, status, (), float("nan"), solver.last_residual, sum(diagnostics["newton_iterations"]),
                            False, failure=f"{status.value}: {failure}", diagnostics=diagnostics, warm=warm_out)
        if opts.raise_on_failure:
            raise ConvergenceError(f"wrapping over {[s.name for s in surfaces]} ended with status "
                                   f"{status.value} ({failure})")
        return result
    before = len(seed) if seed else 0
    after = len(outcome.contacts)
    if not events:
        events = _events(before, after) if warm is not None else ()
        if "shortcut" in diagnostics or diagnostics.get("hand_over", {}).get("contacts_before"):
            events = events + (Event.SIDE_SWITCH,)  # the followed branch was left for another
    previous = None
    if seed and after == before:
        previous = np.array([x for c in seed for x in (position(models[c.obstacle], c.P),
                                                        position(models[c.obstacle], c.Q))])
        previous.setflags(write=False)
    warm_out = MeshWarmState(keys, clearance, hits, outcome.contacts if after else (), previous, solver.field,
                             outcome.taut)
    if after == 0:
        return straight_result(O, I, diagnostics, warm_out, events)
    return _result(O, I, outcome, sum(diagnostics["newton_iterations"]), diagnostics, warm_out, events, opts)


def _compiled_warm_step(surface: Surface, O: np.ndarray, I: np.ndarray, warm_start: WrapResult,
                        warm: MeshWarmState, opts: MeshOptions, start: float) -> WrapResult | str | None:
    """The common warm step on one convex surface in one kernel (:mod:`wrapsim.wrap.warm_kernel`):
    the result, or why the Python path must take over (then it runs from the same inputs), or
    None where the kernel does not apply (row-cache mode)."""
    step = warm_kernel.prepare(surface, opts)
    if step is None:
        return None
    before, previous, has_previous, seed_evals, faces, barys = _warm_arrays(warm_start, warm)
    previous, faces, barys = previous.copy(), faces.copy(), barys.copy()  # the kernel writes them
    out = step.run(O, I, before, previous, has_previous, seed_evals, warm.segment_hits[0], faces, barys)
    if isinstance(out, str):
        return out
    evals, inputs, geodesics, result, iresult = out
    previous.setflags(write=False)
    return _compiled_result(surface.content_hash, O, I, faces, barys, previous, evals, inputs, geodesics,
                            result.tolist(), iresult.tolist(), result, start)


class CompiledSteps:
    """The warm steps of a batch that one kernel call solved (:func:`compiled_warm_steps`).

    It keeps the kernel's read-only arrays; cable k's :class:`WrapResult` is
    built only when asked for (:meth:`result`), and the next batch step reads
    its warm start from the arrays directly (:meth:`warm_arrays`), so a batch
    whose cables nobody looks at one by one creates no per-cable objects.

    Attributes
    ----------
    done : (N,) bool
        The cables the kernel solved; the others are the Python path's.
    lengths : (N,) float
        Path lengths of the done cables (other rows undefined).
    in_contact : (N,) bool
        Done cables whose path touches the surface (the others are the segment O-I).
    directions : ((N, 3), (N, 3)) float
        e_O and e_I (:attr:`WrapResult.directions`) of the cables ``in_contact`` (other rows undefined).
    """

    def __init__(self, key: str, origins, insertions, faces, barys, previous, evals, inputs, geodesics, results,
                 iresults, bounds: list, done, seconds: float):
        self.key, self.origins, self.insertions = key, origins, insertions
        self._arrays = (faces, barys, previous, evals, inputs, geodesics, results, iresults)
        self._bounds, self._seconds = bounds, seconds
        self.done = done
        self.in_contact = done & (iresults[:, warm_kernel.IR_CODE] == warm_kernel.OK) & (np.diff(bounds) > 0)
        self.lengths = results[:, warm_kernel.R_LENGTH]
        self.directions = (results[:, warm_kernel.R_EO:warm_kernel.R_EO + 3],
                           results[:, warm_kernel.R_EI:warm_kernel.R_EI + 3])

    def result(self, k: int) -> WrapResult:
        """Cable k's result (a done cable), as :func:`wrapsim.wrap` gives it; its ``seconds`` is its
        share of the batch's packing and kernel call."""
        faces, barys, previous, evals, inputs, geodesics, results, iresults = self._arrays
        a, b = self._bounds[k], self._bounds[k + 1]
        return _compiled_result(self.key, self.origins[k], self.insertions[k], faces[2 * a:2 * b], barys[2 * a:2 * b],
                                previous[2 * a:2 * b], evals[a:b], inputs[a:b], geodesics[a:b], results[k].tolist(),
                                iresults[k].tolist(), results[k], 0.0, self._seconds)

    def warm_arrays(self, k: int) -> tuple:
        """Cable k's warm start for the next step, as :func:`_warm_arrays` makes it from the result,
        and the face its segment O-I met (a done cable)."""
        faces, barys, previous, evals, inputs, geodesics, results, iresults = self._arrays
        hit = int(iresults[k, warm_kernel.IR_HIT])
        before = results[k, :warm_kernel.B_SIZE]
        if not self.in_contact[k]:
            return (before, _NO_POINTS, False, None, _NO_FACES, _NO_POINTS), hit
        a, b = self._bounds[k], self._bounds[k + 1]
        return (before, previous[2 * a:2 * b], True, evals[a:b], faces[2 * a:2 * b], barys[2 * a:2 * b]), hit


_NO_FACES = np.zeros(0, np.int64)
_NO_POINTS = np.zeros((0, 3))
for _a in (_NO_FACES, _NO_POINTS):
    _a.setflags(write=False)


def compiled_warm_steps(surface: Surface, origins: np.ndarray, insertions: np.ndarray, warm_starts, options: dict,
                        previous: CompiledSteps | None = None) -> CompiledSteps | None:
    """The warm steps of many cables on one convex surface in one kernel call
    (:func:`wrapsim.wrap.warm_kernel.warm_steps_kernel`): the cables it solved, or None when the kernel
    does not apply (not one convex surface in matrix mode, bad options: the per-cable calls then say
    what is wrong).  A cable it does not solve (no contacts to follow, or anything but the plain
    case) is the Python path's.

    ``warm_starts[k]`` is cable k's warm start (a WrapResult or None); where ``previous`` (the last
    step's compiled steps) solved cable k, its arrays are read instead (``warm_starts[k]`` is not).
    """
    start = time.perf_counter()
    try:
        opts = MeshOptions.from_options(options)
    except InputError:
        return None
    step = warm_kernel.prepare(surface, opts) if surface.is_smooth_convex else None
    if step is None:
        return None
    key = surface.content_hash
    n = len(origins)
    reuse = previous.done if previous is not None and previous.key == key and len(previous.done) == n else None
    alive = np.zeros(n, np.bool_)
    has_previous = np.zeros(n, np.bool_)
    has_seed = np.zeros(n, np.bool_)
    hits = np.full(n, -1, np.int64)
    befores = np.zeros((n, warm_kernel.B_SIZE))
    starts, pieces = [0], []
    for k in range(n):  # the warm starts packed for the kernel in one go
        if reuse is not None and reuse[k]:
            arrays, hits[k] = previous.warm_arrays(k)
        else:
            w = warm_starts[k]
            warm = w.warm if isinstance(w, WrapResult) else None
            if not isinstance(warm, MeshWarmState) or warm.surface_keys != (key,) or warm.contacts is None:
                starts.append(starts[-1])
                continue
            arrays, hits[k] = _warm_arrays(w, warm), warm.segment_hits[0]
        before, previous_k, has_previous[k], seed_evals, faces, barys = arrays
        m = len(faces) // 2
        has_seed[k] = seed_evals is not None
        pieces.append((faces, barys, previous_k, seed_evals if has_seed[k] else np.zeros((m, warm_kernel.OUT_SIZE))))
        alive[k] = True
        befores[k] = before
        starts.append(starts[-1] + m)
    if not pieces:
        return None
    faces, barys, previous_points, seed_evals = (np.concatenate(parts) for parts in zip(*pieces))
    seed_evals.setflags(write=False)
    starts = np.array(starts, np.int64)
    evals, inputs, geodesics, results, iresults = step.run_many(alive, origins, insertions, befores, previous_points,
                                                                has_previous, seed_evals, has_seed, hits, starts,
                                                                faces, barys)
    origins, insertions = origins.copy(), insertions.copy()  # the results' endpoints: read-only rows of these
    for a in (faces, barys, previous_points, evals, inputs, geodesics, results, iresults, origins, insertions):
        a.setflags(write=False)
    codes = iresults[:, warm_kernel.IR_CODE]
    done = alive & ((codes == warm_kernel.OK) | (codes == warm_kernel.LIFTED))
    share = (time.perf_counter() - start) / n  # each cable's share of the packing and the kernel (its "seconds")
    return CompiledSteps(key, origins, insertions, faces, barys, previous_points, evals, inputs, geodesics, results,
                         iresults, starts.tolist(), done, share)


def _warm_arrays(warm_start: WrapResult, warm: MeshWarmState):
    """The warm start as the warm-step kernel takes it: (before, previous, has_previous, seed_evals,
    faces, barys).  A compiled step's own read-only arrays when it was one (``MeshWarmState.packed``),
    else made from the contacts (``seed_evals`` None)."""
    packed = warm.packed
    if packed is not None:
        faces, barys, previous, evals, before = packed
        return before, previous, True, evals, faces, barys
    before = np.array((*warm_start.origin.tolist(), *warm_start.insertion.tolist(), warm_start.length,
                       *warm.clearance[0]))
    before.setflags(write=False)  # as a compiled step's: one compiled signature
    seed = warm.contacts
    m = len(seed)
    faces = np.array([p[0] for c in seed for p in (c.P, c.Q)], np.int64)
    barys = np.array([p[1] for c in seed for p in (c.P, c.Q)], np.float64).reshape(2 * m, 3)
    previous = warm.previous_contacts
    has_previous = previous is not None and len(previous) == 2 * m
    previous = np.array(previous, np.float64) if has_previous else np.zeros((2 * m, 3))
    return before, previous, has_previous, None, faces, barys


def _compiled_result(key: str, O, I, faces, barys, previous, evals, inputs, geodesics, r: list, ir: list, result,
                     start: float, seconds: float | None = None) -> WrapResult:
    """The :class:`WrapResult` of one cable's compiled warm step (read-only kernel output), as
    :func:`wrap_meshes`'s Python path builds it for the same path; its segments and residual are
    built when first read (:func:`_compiled_segments`).  ``diagnostics["seconds"]`` is ``seconds``,
    or the time since ``start``."""
    clearance = ((r[warm_kernel.R_CLEAR], r[warm_kernel.R_CLEAR + 1]),)
    lifted = ir[warm_kernel.IR_CODE] == warm_kernel.LIFTED
    if not len(evals) or lifted:  # still straight, or the one contact lifted off
        warm_out = _warm_out(key, clearance, ir[warm_kernel.IR_HIT], (), None)
        diagnostics = {"fallbacks": [], "newton_iterations": [ir[warm_kernel.IR_ITERATIONS]] if lifted else []}
        if lifted and ir[warm_kernel.IR_STALLED]:
            diagnostics["kink_stall"] = r[warm_kernel.R_RESIDUAL]
        diagnostics["seconds"] = time.perf_counter() - start if seconds is None else seconds
        return straight_result(O, I, diagnostics, warm_out, (Event.LIFT_OFF,) if lifted else ())
    face_list = faces.tolist()
    contacts = tuple(Contact._unchecked(0, (face_list[2 * j], barys[2 * j]), (face_list[2 * j + 1], barys[2 * j + 1]))
                     for j in range(len(evals)))
    it = ir[warm_kernel.IR_ITERATIONS]
    diagnostics: dict[str, Any] = {"fallbacks": [], "newton_iterations": [it]}
    if ir[warm_kernel.IR_STALLED]:
        diagnostics["kink_stall"] = r[warm_kernel.R_RESIDUAL]
    warm_out = _warm_out(key, clearance, ir[warm_kernel.IR_HIT], contacts, previous,
                         (faces, barys, previous, evals, result[:warm_kernel.B_SIZE]))
    diagnostics["seconds"] = time.perf_counter() - start if seconds is None else seconds
    diagnostics["heat_weight"] = r[warm_kernel.R_WEIGHT]
    if O.flags.writeable:
        O.setflags(write=False)
        I.setflags(write=False)
    directions = (result[warm_kernel.R_EO:warm_kernel.R_EO + 3], result[warm_kernel.R_EI:warm_kernel.R_EI + 3])
    return WrapResult._unchecked(O, I, Status.CONVERGED, None, r[warm_kernel.R_LENGTH], None, it, True, diagnostics,
                                 warm_out, directions, lazy=(_compiled_segments, (face_list, evals, inputs, geodesics)))


def _compiled_segments(faces: list, evals, inputs, geodesics) -> tuple:
    """(segments, residual) of a compiled warm step's output (read-only arrays; ``faces`` as a list)."""
    x, n, t = warm_kernel.OUT_SIDES, warm_kernel.OUT_SIDES + 3, warm_kernel.OUT_SIDES + 6  # a side's x, N, T
    q = 21  # the exit's values follow the entry's
    g = geodesics.tolist()
    segments = []
    for j in range(len(evals)):
        e = evals[j]
        segments.append(ContactSegment._unchecked(
            0, ContactPoint._unchecked(e[x:x + 3], e[n:n + 3], e[t:t + 3], faces[2 * j], inputs[j, 0:3]),
            ContactPoint._unchecked(e[x + q:x + q + 3], e[n + q:n + q + 3], e[t + q:t + q + 3], faces[2 * j + 1],
                                    inputs[j, 3:6]),
            g[j]))
    residual = evals[:, warm_kernel.OUT_F:warm_kernel.OUT_F + 4].ravel()
    residual.setflags(write=False)
    return tuple(segments), residual


def _warm_out(key: str, clearance, hit: int, contacts, previous, packed=None) -> MeshWarmState:
    """``MeshWarmState((key,), clearance, (hit,), contacts, previous)`` (its other fields at their
    defaults: on a smooth convex mesh there is no distance field or taut path to hand on) without
    the frozen dataclass's per-field ``object.__setattr__`` (the same object; one per cable per step)."""
    obj = object.__new__(MeshWarmState)
    obj.__dict__.update(_WARM_DEFAULTS)
    obj.__dict__.update(surface_keys=(key,), clearance=clearance, segment_hits=(hit,), contacts=contacts,
                        previous_contacts=previous, packed=packed)
    return obj


_WARM_DEFAULTS = {f.name: f.default for f in fields(MeshWarmState) if f.default is not MISSING}


def _events(before: int, after: int) -> tuple[Event, ...]:
    if before == after:
        return ()
    if before == 0:
        return (Event.TOUCH_DOWN,)
    if after == 0:
        return (Event.LIFT_OFF,)
    return (Event.CONTACT_ADDED,) if after > before else (Event.CONTACT_REMOVED,)


@dataclass
class _Settled:
    """A chain that converged, changed topology until none applied, and passed verification."""

    contacts: tuple[Contact, ...]
    chain: ChainEvaluation | None
    failure: str
    length: float = 0.0
    segments: tuple = ()
    taut: Any = None  # a global-stage Candidate when the path is it pulled taut, not a Newton root


class _Solver:
    """The settle / warm / cold machinery for one call (holds the call's options and diagnostics)."""

    def __init__(self, surfaces, models, opts: MeshOptions, diagnostics: dict):
        self.surfaces, self.models, self.opts, self.diagnostics = surfaces, models, opts, diagnostics
        self.last_failure = ""
        self.last_status = Status.NEWTON_FAILED
        self.last_residual = np.zeros(0)
        self._taut = None  # the shortest verified taut global-stage path of a cold solve
        self.field = None  # the warm step's distance field, handed on in the warm state (_watch)
        self._watched = None  # a warm step's path that is already the watch's taut path

    # --- settling one chain -------------------------------------------------------------
    def settle(self, contacts, O, I, chain: ChainEvaluation | None = None, *, follow: bool = False
               ) -> _Settled | None:
        """Newton plus topology changes until none applies, then verification; None on failure.

        ``follow`` (warm steps): keep following each contact's branch; a contact
        lifts off only when its geodesic has shrunk below ``LIFT_OFF_PROBE`` mean
        edges (or it folds back), so the length stays continuous.  Cold solves
        drop any contact whose neighbours see each other past it.  A followed
        chain stuck at a kink of the residual is accepted up to
        ``WARM_STALL_TOL`` (its length must still pass the warm step's
        continuity test).
        """
        contacts = tuple(contacts)
        opts = self.opts
        seen = set()
        others = ()  # further seeds of the last touch-down, tried when Newton fails on the first
        for _ in range(defaults.MAX_TOPOLOGY_CHANGES):
            if not contacts:
                return self._verified((), None, O, I)
            out = newton_chain(self.models, contacts, O, I, tol=opts.tol, max_iterations=opts.max_iterations,
                               chain=chain, stall_tol=defaults.WARM_STALL_TOL if follow else None)
            self.diagnostics["newton_iterations"].append(out.iterations)
            if out.stalled:
                self.diagnostics["kink_stall"] = out.chain.residual_norm
            chain = out.chain
            contacts = chain.contacts
            if not out.converged:
                self._fail(Status.NEWTON_FAILED, f"|f| = {chain.residual_norm:.3g} after {out.iterations} "
                           f"iterations with {len(contacts)} contact(s)", chain.f)
                if not others:
                    return None
                contacts, chain, others = others[0], None, others[1:]  # the touch-down's next seed
                continue
            others = ()
            changed = self._lift_off(contacts, chain, O, I, follow)
            clean = False
            if changed is None:
                options, clean = self._touch_down(contacts, chain, O, I, opts.max_contacts)
                if options:
                    changed, others = options[0], tuple(options[1:])
            if changed is None:  # when clean, the touch-down scan has just passed every free segment
                return self._verified(contacts, chain, O, I, free_checked=clean)
            key = tuple((c.obstacle, c.P[0], c.Q[0]) for c in changed)
            if key in seen:
                break
            seen.add(key)
            contacts, chain = changed, None
        self._fail(Status.INVALID_PATH, "the contact topology did not settle", chain.f if chain else np.zeros(0))
        return None

    def _fail(self, status: Status, text: str, f) -> None:
        self.last_status, self.last_failure, self.last_residual = status, text, np.asarray(f)

    def _ends(self, contacts, O, I, j):
        """The points the free segments at contact j lead to (before P_j, after Q_j)."""
        m = self.models
        before = O if j == 0 else position(m[contacts[j - 1].obstacle], contacts[j - 1].Q)
        after = I if j == len(contacts) - 1 else position(m[contacts[j + 1].obstacle], contacts[j + 1].P)
        return before, after

    def _clear(self, a, b, a_outside: bool = False) -> bool:
        """Whether a straight bypass (not tangent anywhere) stays outside every obstacle: within
        the dip allowance, or, over one convex mesh, without touching a face (there the segment
        crosses the smooth surface too, and the paper's path wraps)."""
        for s in self.surfaces:
            if s.is_convex and len(self.surfaces) == 1:
                clipped = clip_to_bounds(s, a, b)
                if clipped is not None and s.locator.segment_hit_face(*clipped) >= 0:
                    return False
            else:
                crossings = crossing_parameters(s, a, b)
                if _shallow(s, a, b, False, False, a_outside, crossings):
                    continue
                if _deep_midpoint(s, a, b, a_outside, crossings):
                    return False
                depth, allowed = free_segment_depth(s, a, b, a_outside=a_outside)
                if depth > allowed:
                    return False
        return True

    def _lift_off(self, contacts, chain, O, I, follow: bool = False):
        """Drop a contact that folds back or whose neighbours see each other past it; None if none.

        A contact whose geodesic is longer than ``defaults.LIFT_OFF_PROBE`` mean
        edges and whose bypass crosses its surface at all is kept without measuring
        the bypass's depth: it wraps too far to be a dip.
        """
        for j, ev in enumerate(chain.evaluations):
            folds = ev.P.D @ ev.P.T <= 0.0 or ev.Q.D @ ev.Q.T <= 0.0
            before, after = self._ends(contacts, O, I, j)
            if folds:
                return contacts[:j] + contacts[j + 1:]
            surface = self.surfaces[contacts[j].obstacle]
            if ev.geodesic_length > defaults.LIFT_OFF_PROBE * surface.mean_edge_length:
                if follow:
                    continue
                clipped = clip_to_bounds(surface, before, after)
                if clipped is not None and surface.locator.segment_hit_face(
                        *clipped, first_try=surface.locator.faces_around(ev.P.face)) >= 0:
                    continue
            if self._clear(before, after, a_outside=j == 0):
                return contacts[:j] + contacts[j + 1:]
        return None

    def _touch_down(self, contacts, chain, O, I, max_contacts):
        """Insert a contact where a free segment enters an obstacle.

        Returns (candidate chains or None, clean): clean when every free
        segment stays within its dip allowance.  The candidates, tried in turn
        by :meth:`settle` while Newton fails on them: a new contact at the
        surface point closest to the segment's deepest sample; a new contact
        from where the segment first enters to where it last leaves; when the
        segment leaves (or reaches) a contact on the same obstacle, that
        contact extended to where the segment last leaves (first enters) it.
        """
        ends = [(O, None)] + [x for c, ev in zip(contacts, chain.evaluations)
                              for x in ((ev.P.x, c.obstacle), (ev.Q.x, c.obstacle))] + [(I, None)]
        clean = True
        last = len(ends) - 2
        for k in range(0, len(ends), 2):
            (a, on_a), (b, on_b) = ends[k], ends[k + 1]
            a0, b0, on_a0, on_b0 = a, b, on_a, on_b
            if k == last and k > 0:  # Q_m -> I as I -> Q_m: the outside endpoint first
                (a, on_a), (b, on_b) = (b, on_b), (a, on_a)
            for index, surface in enumerate(self.surfaces):
                if surface.is_smooth_convex and index in (on_a, on_b):
                    continue  # tangent at one end to a convex surface: cannot enter it
                outside = k == 0 or k == last
                if _shallow(surface, a, b, on_a == index, on_b == index, outside):
                    continue
                depth, allowed = free_segment_depth(surface, a, b, a_outside=outside)
                if depth <= allowed:
                    continue
                clean = False
                options = []
                if len(contacts) < max_contacts:
                    for deepest in (True, False):
                        new = _crossing_contact(surface, index, a0, b0, deepest=deepest)
                        if new is not None:
                            options.append(contacts[:k // 2] + (new,) + contacts[k // 2:])
                options += self._extended(contacts, surface, index, k // 2, a0, b0, on_a0, on_b0)
                if not options:
                    continue
                return options, False
        return None, clean

    @staticmethod
    def _extended(contacts, surface, index, j, a, b, on_a, on_b) -> list:
        """Free segment j (a to b) entering obstacle ``index``: the neighbouring contacts on it
        extended to where the segment last leaves it (Q_{j-1}) or first enters it (P_j)."""
        t, faces = crossing_parameters(surface, a, b)
        if len(t) == 0:
            return []
        out = []
        if on_a == index and j > 0:
            hi = int(np.argmax(t))
            c = contacts[j - 1]
            out.append(contacts[:j - 1] + (Contact(index, c.P, _on_face(surface, int(faces[hi]), a + t[hi] * (b - a))),)
                       + contacts[j:])
        if on_b == index and j < len(contacts):
            lo = int(np.argmin(t))
            c = contacts[j]
            out.append(contacts[:j] + (Contact(index, _on_face(surface, int(faces[lo]), a + t[lo] * (b - a)), c.Q),)
                       + contacts[j + 1:])
        return out

    def _verified(self, contacts, chain, O, I, free_checked: bool = False) -> _Settled | None:
        if not contacts:
            if not self._clear(O, I, a_outside=True):
                self._fail(Status.INVALID_PATH, "the straight segment O-I passes through an obstacle", np.zeros(0))
                return None
            return _Settled((), None, "", float(np.linalg.norm(I - O)))
        segments = _segments(chain, self.opts, self.surfaces)
        length = _length(O, I, segments)
        failure = path_failure(self.surfaces, O, I, segments, length, free_checked=free_checked)
        if failure:
            self._fail(Status.INVALID_PATH, failure, chain.f)
            return None
        return _Settled(contacts, chain, "", length, segments)

    # --- warm and cold ------------------------------------------------------------------
    def warm(self, seed, warm: MeshWarmState, warm_start: WrapResult, O, I) -> _Settled | None:
        """Follow the warm start's branch: directly, then in sub-steps from its endpoints.

        The cheap path is: predict, a few Newton iterations, the settle's
        checks, and a continuity test: a branch followed continuously has a
        1-Lipschitz length, so a settled path whose length moved more than
        ``|dO| + |dI|`` from the warm start's is another branch, and is
        refused.  A refused or failed step is retried in 2, 4, ... sub-steps
        from the warm start's endpoints, each sub-step settled (topology
        changes happen where they occur) and tested the same way.  When the
        branch ends at some sub-step (no continuous continuation), a cold
        solve there is taken if it continues the length continuously, and
        followed to the end (a side switch between branches of equal length).
        None when the branch is lost: the caller then solves cold.

        On one non-convex (or sharp) mesh, and over several meshes, every
        followed path is then compared with the shortest graph path
        (:meth:`_watch`, :meth:`_watches`): a followed branch that has become
        longer than another path is left for the shortest one as soon as it is
        (where their lengths meet), not when it ends.
        """
        got = self._branch(seed, warm, warm_start, O, I)
        if got is not None and got is not self._watched:
            got = self._watch(got, warm, warm_start, O, I)
        return got

    def _branch(self, seed, warm: MeshWarmState, warm_start: WrapResult, O, I) -> _Settled | None:
        """The warm start's branch followed to (O, I) (see :meth:`warm`), None when lost."""
        seed = tuple(seed)
        O0, I0, L0 = warm_start.origin, warm_start.insertion, warm_start.length
        reach = L0 + float(np.linalg.norm(O - O0) + np.linalg.norm(I - I0)) * (1.0 + defaults.WARM_LIPSCHITZ_RTOL)
        if seed and warm.taut is not None and self._watches():
            # A taut warm start (P = Q on edges: Newton's residual is degenerate there): the taut path
            # again, or the straight segment once O-I clears the obstacles.
            got = self.settle((), O, I) if not self._segment_hits(O, I) else None
            got = got or self._shortest(warm, warm_start, O, I, reach)
            if got is not None and _continuous(got.length, L0, O0, I0, O, I):
                if got.taut is not None:
                    self.diagnostics["taut"] = True
                self._watched = got
                return got
        if seed:
            predicted = _predict(self.models, warm, seed, O, I)
            got = self.settle(predicted[0], O, I, predicted[1], follow=True)
        else:  # a straight warm start whose segment now meets an obstacle: touch down where it enters
            got = self._sub_step((), O, I)
        if got is not None and _continuous(got.length, L0, O0, I0, O, I):
            return self._graze(got, L0, O0, I0, O, I)
        self.diagnostics["warm_refused"] = "failed" if got is None else f"jump {got.length - L0:+.3g} m"
        # Before sub-steps: the shortest graph path pulled taut (what the watch compares with), when it
        # continues the length (typically where Newton fails from a taut warm start: P = Q on an edge).
        taut = None if warm.taut is not None else self._shortest(warm, warm_start, O, I, reach)
        if taut is not None and _continuous(taut.length, L0, O0, I0, O, I):
            self.diagnostics["watch_taut"] = "newton failed" if got is None else "newton jumped"
            if seed:  # the followed branch is left for the shortest path: a side switch
                self.diagnostics["shortcut"] = 0.0 if got is None else got.length - taut.length
            self.diagnostics["taut"] = True
            self._watched = taut
            return taut
        n, reached = 2, None
        while n <= self.opts.max_substeps:
            done, last = self._follow(seed, L0, O0, I0, O, I, 0, n)
            self.diagnostics["substeps"] = n
            if done == n:
                return last
            if reached is None or done / n > reached[0] / reached[1]:
                reached = (done, n, last)
            n *= 2
        return self._hand_over(reached, O0, I0, O, I)

    def _watch(self, got: _Settled, warm: MeshWarmState, warm_start: WrapResult, O, I) -> _Settled:
        """The followed path, or a shorter path when the followed branch has become longer.

        A shortest path's length is 1-Lipschitz in the endpoints, but a
        followed (locally shortest) branch can become longer than another one
        as the endpoints move, and Newton's root on the heat-interpolated
        normals drifts up to ~0.1 % longer than the polyhedral shortest path
        on its own branch; switching only when the branch ends jumps by the
        accumulated difference.  So every warm step bounds the shortest length
        from above by the shortest path in the global stage's graph, found in
        a few segment tests from a distance field of one endpoint
        (:func:`~wrapsim.wrap.global_stage.field_bound`; the field is built
        once and kept in the warm state while its endpoint stays where it was
        computed).  When the followed path is longer than that bound by more
        than ``WATCH_STEP_RTOL`` of the step (|dO| + |dI|), the graph path is
        pulled taut (:func:`~wrapsim.wrap.global_stage.polish`) and, verified
        and shorter, it is the step's path: the switch happens at the first
        step where another path is shorter, so the length changes by less than
        the step's bound.
        """
        if not self._watches():
            return got
        step = float(np.linalg.norm(O - warm_start.origin) + np.linalg.norm(I - warm_start.insertion))
        lag = defaults.WATCH_STEP_RTOL * step + defaults.WATCH_LENGTH_RTOL * got.length
        if got.contacts and float(np.linalg.norm(I - O)) < got.length - lag and not self._segment_hits(O, I):
            # O-I clears the bones (a contact pinned at an edge can outlive that): the straight segment
            straight = self.settle((), O, I)
            if straight is not None:
                self.diagnostics["shortcut"] = got.length - straight.length
                return straight
        taut = self._shortest(warm, warm_start, O, I, got.length - lag)
        if taut is None or taut.length >= got.length - lag:
            return got
        self.diagnostics["watch_taut"] = got.length - taut.length
        self.diagnostics["taut"] = True
        if got.taut is None:  # the followed branch (a Newton root) is left for another: a side switch
            self.diagnostics["shortcut"] = got.length - taut.length
        return taut

    def _shortest(self, warm: MeshWarmState, warm_start: WrapResult, O, I, below: float) -> _Settled | None:
        """The shortest graph path from O to I pulled taut and verified, if the graph path is
        shorter than ``below`` (see :meth:`_watch`); None otherwise or where no watch runs
        (:meth:`_watches`).  Over several meshes the graph is their union's (as the cold solve's).

        Keeps the distance field in ``self.field`` (handed on in the warm state).
        """
        if not self._watches():
            return None
        graph, offsets = self._graph()
        if len(self.surfaces) > 1 and not all(s.is_smooth_convex for s in self.surfaces):
            return self._shortest_over_several(graph, offsets, warm, warm_start, O, I)
        step = float(np.linalg.norm(O - warm_start.origin) + np.linalg.norm(I - warm_start.insertion))
        field = warm.field
        moved = 0.0
        if field is not None:
            moved = float(np.linalg.norm((I if field.at_insertion else O) - field.source))
            if moved > defaults.WATCH_FIELD_SHARE * defaults.WATCH_STEP_RTOL * step:
                field = None
        if field is None:  # from the endpoint that moved less this step
            at_insertion = bool(np.linalg.norm(I - warm_start.insertion) <= np.linalg.norm(O - warm_start.origin))
            field = distance_field(graph, I if at_insertion else O, at_insertion=at_insertion)
            moved = 0.0
            self.diagnostics["watch_field"] = "I" if at_insertion else "O"
        self.field = field
        Y = O if field.at_insertion else I
        candidates = []
        bound = field_bound(graph, field, Y, below - moved)
        if bound is not None:
            self.diagnostics["watch"] = bound[0] + moved
            if moved > 0.0:  # the field's source is off the endpoint: the graph path ends elsewhere
                field = distance_field(graph, I if field.at_insertion else O, at_insertion=field.at_insertion)
                self.field = field
                bound = field_bound(graph, field, Y)
            if bound is not None:
                candidates.append(field_path(graph, field, Y, bound))
        previous = warm.taut
        if previous is not None and not (candidates and np.array_equal(candidates[0].nodes, previous.nodes)):
            again = reroute(graph, O, I, previous.nodes)  # the last taut path's nodes: a variant kept warm
            if again is not None:
                candidates.append(again)
        return self._tautest(graph, offsets, candidates, O, I)

    def _tautest(self, graph, offsets, candidates, O, I) -> _Settled | None:
        """The shortest of the graph paths ``candidates`` pulled taut that verifies, or None."""
        for cand in polished_in_order(graph, O, I, candidates):
            got = self._taut_path(cand, offsets, O=O, I=I)
            if got is not None:
                return got
        return None

    def _shortest_over_several(self, graph, offsets, warm: MeshWarmState, warm_start: WrapResult, O, I
                               ) -> _Settled | None:
        """:meth:`_shortest` over several meshes: the cold solve's candidates every step.

        Over two bones the shortest graph path is often not the one that pulls taut shortest
        (the Steiner zigzag ranks paths by their discretization; measured at the knee: the graph's
        shortest path polished 0.9 % over a local variant 0.1 % longer in the graph), and a
        variant the warm step misses is taken later by a jump.  So each step pulls taut the
        shortest graph path and its local variants (as :meth:`cold` does), with the last taut
        path's nodes rerouted to the new endpoints: cold and warm results then agree.  While one
        endpoint stays put, its distance field (built once, kept in the warm state) spares half
        of the search (:func:`~wrapsim.wrap.global_stage.field_variants`).
        """
        n = defaults.MULTIWATCH_VARIANTS
        field = warm.field
        if field is not None and not np.array_equal(I if field.at_insertion else O, field.source):
            field = None
        if field is None:
            still_o, still_i = np.array_equal(O, warm_start.origin), np.array_equal(I, warm_start.insertion)
            if still_o != still_i:  # one endpoint moves: a field of the other (kept while it stays)
                field = distance_field(graph, I if still_i else O, at_insertion=still_i)
                self.diagnostics["watch_field"] = "I" if still_i else "O"
        if field is not None:
            self.field = field
            candidates = field_variants(graph, field, O if field.at_insertion else I, n)
        else:
            candidates = cable_candidates(graph, O, I, count=1, variants=n)
        candidates = [c for c in candidates if c.contacts]
        if candidates:
            self.diagnostics["watch"] = candidates[0].length
        previous = warm.taut
        if previous is not None:
            again = reroute(graph, O, I, previous.nodes)
            if again is not None:
                candidates.append(again)
        return self._tautest(graph, offsets, _distinct_edges(graph, candidates), O, I)

    def _watches(self) -> bool:
        """Whether warm steps compare their path with the shortest graph path (:meth:`_watch`): on one
        mesh unless it is smooth and convex (one locally shortest path per side), over several meshes
        always (a cable's branches over two bodies can swap, convex or not)."""
        return len(self.surfaces) > 1 or not self.surfaces[0].is_smooth_convex

    def _graph(self):
        """The global stage's visibility graph over the surfaces, and where each surface's faces
        start in it: the surface's own graph on one mesh, their union's over several."""
        if len(self.surfaces) == 1:
            return graph_of(self.surfaces[0]), (0,)
        return union_graph_of(self.surfaces)

    def _segment_hits(self, O, I) -> bool:
        """Whether the segment O-I meets a face of any surface."""
        return any(_segment_hit(s, O, I) >= 0 for s in self.surfaces)

    def _follow(self, contacts, L, O0, I0, O, I, k0: int, n: int):
        """Sub-steps k0 + 1 .. n of n from (O0, I0) to (O, I), from ``contacts`` (length L at sub-step k0).

        Returns (the last sub-step reached continuously, its settled path or None).
        """
        last = None
        Oa, Ia = O0 + k0 / n * (O - O0), I0 + k0 / n * (I - I0)
        for k in range(k0 + 1, n + 1):
            Ok, Ik = O0 + k / n * (O - O0), I0 + k / n * (I - I0)
            step = self._sub_step(contacts, Ok, Ik)
            if step is None or not _continuous(step.length, L, Oa, Ia, Ok, Ik):
                return k - 1, last
            contacts, L, Oa, Ia, last = step.contacts, step.length, Ok, Ik, step
        return n, last

    def _sub_step(self, contacts, O, I) -> _Settled | None:
        """One sub-step of a followed branch; without contact, the straight path or a touch-down."""
        if contacts:
            return self.settle(contacts, O, I, follow=True)
        straight = self.settle((), O, I)
        if straight is not None:
            return straight
        for index, surface in enumerate(self.surfaces):
            # From O-I's deepest sample, from its entry to its exit, from Marching (paper §2.3).
            for start in ("deepest", "crossing", "marching"):
                if start == "marching":
                    m = self._march(index, O, I)
                    new = Contact(index, m.P, m.Q)
                else:
                    new = _crossing_contact(surface, index, O, I, deepest=start == "deepest")
                if new is not None:
                    got = self.settle((new,), O, I, follow=True)
                    if got is not None:
                        return got
        return None

    def _hand_over(self, reached, O0, I0, O, I) -> _Settled | None:
        """Where the followed branch ended (sub-step k of n), a cold solve that continues its length.

        A branch of the discrete problem can end (its Newton root vanishes at
        a kink) while another branch of about the same length exists there;
        taking that one where the lengths meet keeps the length continuous.
        The handed-over branch is then followed to (O, I).  None when no cold
        path there continues the length (the caller solves cold at (O, I)).
        """
        if reached is None:
            return None
        k, n, last = reached
        if last is None:  # the branch ended in the first sub-step: the warm start is the last state
            return None
        L = last.length
        Oa, Ia = O0 + k / n * (O - O0), I0 + k / n * (I - I0)
        Ob, Ib = O0 + (k + 1) / n * (O - O0), I0 + (k + 1) / n * (I - I0)
        hits = tuple(_segment_hit(s, Ob, Ib) for s in self.surfaces)
        other = self.cold(Ob, Ib, hits) if max(hits) >= 0 else self.settle((), Ob, Ib)
        if other is None or not _continuous(other.length, L, Oa, Ia, Ob, Ib):
            return None
        if k + 1 < n:
            done, other = self._follow(other.contacts, other.length, O0, I0, O, I, k + 1, n)
            if done < n:
                return None
        self.diagnostics["hand_over"] = {"substep": (k + 1, n), "contacts_before": len(last.contacts)}
        return other

    def _graze(self, got: _Settled, L0, O0, I0, O, I) -> _Settled:
        """The grazing-chain probe (:meth:`_shortcut`), only where a switch can be continuous.

        The probe settles up to two more chains, so it runs only while the
        followed path is within ``WARM_SHORTCUT_STEPS`` step bounds of |O - I|
        (a grazing path is at least |O - I| long, so from further away the
        switch would be a jump) and has a contact longer than
        ``LIFT_OFF_PROBE`` mean edges (the only contacts a followed branch
        keeps when its neighbours see each other); a switch is kept only if
        continuous.
        """
        bound = float(np.linalg.norm(O - O0) + np.linalg.norm(I - I0))
        if got.length - float(np.linalg.norm(I - O)) > defaults.WARM_SHORTCUT_STEPS * bound:
            return got
        if all(seg.geodesic_length <= defaults.LIFT_OFF_PROBE * self.surfaces[seg.obstacle].mean_edge_length
               for seg in got.segments):
            return got  # short contacts lift off by the ordinary rule (settle): no long way round to leave
        other = self._shortcut(got, O, I)
        if other is not got and not _continuous(other.length, L0, O0, I0, O, I):
            self.diagnostics.pop("shortcut", None)
            return got
        return other

    def _shortcut(self, got: _Settled, O, I) -> _Settled:
        """A grazing branch, when the followed one has grown long while O-I barely dips in.

        A warm branch can keep wrapping round while the straight segment O-I
        enters the obstacle only a little (a cable that should graze); then a
        chain touching down at O-I's deepest point is settled too and kept when
        it is verified and shorter.  The switch changes the length by less than
        the followed path's excess over |O - I|, which is small exactly then.
        """
        chord = float(np.linalg.norm(I - O))
        if got.length <= chord * (1.0 + defaults.WARM_SHORTCUT_RTOL):
            return got
        for index, surface in enumerate(self.surfaces):
            if surface.is_smooth_convex:  # one locally shortest path per side: nothing to graze past
                continue
            depth, _ = free_segment_depth(surface, O, I, a_outside=True)
            if depth <= 0.0 or depth > defaults.WARM_SHORTCUT_DEPTH * surface.mean_edge_length:
                continue
            for deepest in (False, True):
                new = _crossing_contact(surface, index, O, I, deepest=deepest)
                if new is None:
                    continue
                other = self.settle((new,), O, I)
                if other is not None and other.length < got.length * (1.0 - defaults.WARM_SHORTCUT_RTOL):
                    self.diagnostics["shortcut"] = got.length - other.length
                    got = other
                    break
        return got

    def cold(self, O, I, hits) -> _Settled | None:
        """Every start settled; the shortest verified path.

        On one smooth convex surface the first verified path is taken
        (Marching's, as in the paper): a convex obstacle has one locally
        shortest path per side and Marching finds the side; the other starts
        are fallbacks there, and when none verifies the global stage's taut
        path (below) is the answer.

        On a non-convex surface the global stage's candidates, pulled taut
        along their edges (:func:`~wrapsim.wrap.global_stage.polish`), bound
        the answer: the starts are settled in turn until one verifies within
        ``COLD_TAUT_RTOL`` of the shortest taut candidate (or
        ``COLD_MAX_STARTS`` have been tried).  The taut
        candidate itself is a verified path outside the bone (an exact
        polyhedral one: straight moves on faces and tangent free moves), so it
        is the answer when every Newton path is longer or none verifies
        (``diagnostics["taut"]``; the shorter of the two, as a warm step's watch
        takes it, :meth:`_watch`, so that cold and warm results agree): the
        heat residual's discrete kinks and degenerate contact points (a cable
        grazing one edge) need not have a root near the shortest path.
        """
        best = None
        tried = []
        first_wins = len(self.surfaces) == 1 and self.surfaces[0].is_smooth_convex
        self._taut = None
        for label, contacts in self._starts(O, I, hits):
            if tried and best is None:
                self.diagnostics["fallbacks"].append(label)
            tried.append(label)
            got = self.settle(contacts, O, I)
            if got is not None and (best is None or got.length < best.length - 1e-12):
                best = got
            if best is not None and first_wins:
                break
            if self._taut is not None and ((best is not None and best.length <= self._taut.length * (
                    1.0 + defaults.COLD_TAUT_RTOL)) or len(tried) >= defaults.COLD_MAX_STARTS):
                break
        self.diagnostics["starts"] = tried
        if best is None and self._taut is None and first_wins:
            # No start verified on a smooth convex mesh (a coarse icosphere: a Newton path whose free
            # piece dips below a face): the global stage's taut path is a verified polyhedral cable.
            self._global_taut(self.surfaces[0], O, I)
        taut = self._taut
        if taut is not None and (best is None or best.length > taut.length):
            self.diagnostics["taut"] = True
            best = taut
        return best

    def _taut_path(self, candidate, offsets=(0,), O=None, I=None) -> _Settled | None:
        """A polished global-stage candidate as a verified path (None when it fails verification).

        ``offsets``: over several meshes, where each surface's faces start in the union graph's;
        ``O``, ``I``: the endpoints as the caller has them (default: the candidate's own ends).
        """
        contacts = _candidate_contacts(candidate, offsets)
        if O is None:
            O, I = candidate.points[0], candidate.points[-1]
        if not contacts:
            return None
        chain = evaluate_chain(self.models, contacts, O, I)
        segments = _segments(chain, self.opts, self.surfaces)
        length = _length(O, I, segments)
        # The free moves were tested against every face (global_stage.segments_clear): outside exactly.
        if path_failure(self.surfaces, O, I, segments, length, free_checked=True):
            return None
        return _Settled(contacts, chain, "", length, segments, taut=candidate)

    def _march(self, index, O, I):
        """Marching on one obstacle from the surface points closest to O and I (paper §2.3)."""
        surface, opts = self.surfaces[index], self.opts
        P0, Q0 = surface.closest_point(O), surface.closest_point(I)
        m = march(self.models[index], O, I, (P0.face, P0.bary), (Q0.face, Q0.bary), step=opts.marching_step,
                  tol=opts.marching_tol, max_iterations=opts.marching_max_iterations)
        self.diagnostics["marching_iterations"] = self.diagnostics.get("marching_iterations", 0) + m.iterations
        self.diagnostics["marching_converged"] = self.diagnostics.get("marching_converged", True) and m.converged
        return m

    def _global_taut(self, surface: Surface, O, I) -> list:
        """The global stage on one surface: its candidates pulled taut, shortest first; the shortest
        that verifies becomes ``self._taut``.  Returns up to ``GLOBAL_STARTS`` of them from that one on
        (Newton starts)."""
        return self._taut_starts(graph_of(surface), (0,), O, I)

    def _taut_starts(self, graph, offsets, O, I) -> list:
        """:meth:`_global_taut` on a graph over the surfaces (a union graph: ``offsets`` as in
        :meth:`_taut_path`): the shortest graph path and its local variants pulled taut."""
        cands = cable_candidates(graph, O, I, count=defaults.GLOBAL_STARTS, variants=defaults.GLOBAL_VARIANTS)
        taut = sorted((polish(graph, O, I, c) for c in cands if c.contacts), key=lambda c: c.length)
        for k, cand in enumerate(taut):  # the shortest that verifies is the taut path
            path = self._taut_path(cand, offsets)
            if path is not None:
                self._taut = path
                return taut[k:k + defaults.GLOBAL_STARTS]
        return taut[:defaults.GLOBAL_STARTS]

    def _starts(self, O, I, hits):
        """Cold starts: (label, contacts)."""
        surfaces = self.surfaces

        def crossing_chain():
            """From where O-I enters each surface to where it leaves it, in the order O-I meets them."""
            found = []
            for index, surface in enumerate(surfaces):
                c = _crossing_contact(surface, index, O, I)
                if c is not None:
                    t, _ = crossing_parameters(surface, O, I)
                    found.append((float(t.min()), c))
            return [c for _, c in sorted(found, key=lambda x: x[0])]

        if len(surfaces) == 1:
            surface = surfaces[0]
            silhouette = None
            if not surface.is_smooth_convex:
                # The global stage: the shortest visibility-graph paths, pulled taut (each a chain of
                # contacts), bound what the Newton starts must reach.  The silhouette start (tangent to the
                # interpolated normals, as Newton's residual) goes first: it converges most often.
                taut = self._global_taut(surface, O, I)
                silhouette = silhouette_starts(surface, O, I)
                if silhouette:
                    yield "silhouette", (Contact(0, *silhouette.pop(0)),)
                for cand in taut:
                    yield "global", _candidate_contacts(cand)
                # Then the cheap starts (Marching takes up to MARCHING_MAX_ITERATIONS evaluations).
                if silhouette:
                    yield "silhouette", (Contact(0, *silhouette.pop(0)),)
                crossing = crossing_chain()
                if crossing:
                    yield "crossing", tuple(crossing)
            m = self._march(0, O, I)
            yield "marching", (Contact(0, m.P, m.Q),)
            for P, Q in silhouette_starts(surface, O, I) if silhouette is None else silhouette:
                yield "silhouette", (Contact(0, P, Q),)
            if surface.is_smooth_convex:
                crossing = crossing_chain()
                if crossing:
                    yield "crossing", tuple(crossing)
            return
        # The global stage over all the meshes at once (one visibility graph over their union: its free
        # moves also run from one mesh to the next); its taut paths, local variants included, bound the
        # answer as on one mesh (a warm step's watch compares with them: cold and warm results agree).
        graph, offsets = union_graph_of(surfaces)
        for cand in self._taut_starts(graph, offsets, O, I):
            yield "global", _candidate_contacts(cand, offsets)
        crossing = crossing_chain()
        if crossing:
            # Marching on each crossed obstacle alone, chained in the order O-I meets them.
            chained = []
            for c in crossing:
                m = self._march(c.obstacle, O, I)
                chained.append(Contact(c.obstacle, m.P, m.Q))
            yield "marching", tuple(chained)
            yield "crossing", tuple(crossing)


def _distinct_edges(graph, candidates) -> list:
    """The candidates through distinct sequences of mesh edges (the first of each): pulled taut
    (:func:`~wrapsim.wrap.global_stage.polish`, each node sliding along its edge) those through the
    same edges give the same path, whichever Steiner points they passed."""
    seen, out = set(), []
    for c in candidates:
        key = graph.node_ends[np.asarray(c.nodes, np.int64)].tobytes()
        if key not in seen:
            seen.add(key)
            out.append(c)
    return out


def _candidate_contacts(candidate, offsets=(0,)) -> tuple[Contact, ...]:
    """A global-stage candidate's contact segments as chain contacts; over several meshes the graph's
    faces are the surfaces' faces stacked, surface k's first at ``offsets[k]``."""
    out = []
    for P, Q in candidate.contacts:
        k = int(np.searchsorted(offsets, int(P[0]), side="right")) - 1
        out.append(Contact(k, (int(P[0]) - offsets[k], np.asarray(P[1], float)),
                           (int(Q[0]) - offsets[k], np.asarray(Q[1], float))))
    return tuple(out)


def _continuous(L: float, L_prev: float, O_prev, I_prev, O, I) -> bool:
    """Whether a length L after moving the endpoints from (O_prev, I_prev) to (O, I) continues
    L_prev: |L - L_prev| <= |dO| + |dI| (1-Lipschitz), with ``WARM_LIPSCHITZ_*`` slack."""
    bound = float(np.linalg.norm(O - O_prev) + np.linalg.norm(I - I_prev))
    return abs(L - L_prev) <= bound * (1.0 + defaults.WARM_LIPSCHITZ_RTOL) + defaults.WARM_LIPSCHITZ_LTOL * L_prev


def _shallow(surface: Surface, a, b, a_on: bool, b_on: bool, a_outside: bool, crossings=None) -> bool:
    """A cheap sufficient test that segment a-b is no deeper in ``surface`` than its dip allowance.

    Cut at its face crossings, every stretch of the segment ends on the
    surface (at a crossing, or at a contact point on this surface: ``a_on``,
    ``b_on``).  A point's depth is at most its distance to any one face, so
    the distance to the faces around the crossings, at the verifier's
    ``FREE_SEGMENT_SAMPLES`` points of every stretch but an outside first one
    (``a_outside``), bounds the depth without a closest-point query over the
    mesh.  True when every bound is within the smallest dip allowance of those
    faces; otherwise the caller measures (:func:`free_segment_depth`).
    ``crossings``: ``crossing_parameters(surface, a, b)`` when the caller has it.
    """
    t, faces = crossing_parameters(surface, a, b) if crossings is None else crossings
    if len(t) == 0:
        return True
    if not (a_outside or a_on) or not b_on and t.max() < 1.0:
        return False  # a stretch with an end of unknown side: measure
    order = np.argsort(t)
    cuts = np.concatenate([[0.0], t[order], [1.0]])
    locator = surface.locator
    near = np.unique(np.concatenate([locator.faces_around(int(f)) for f in np.unique(faces)]))
    allowed = dip_allowance(surface, near)
    A, B, C = surface.vertices[surface.faces[near]].transpose(1, 0, 2)
    length = float(np.linalg.norm(b - a))
    fractions = (np.arange(defaults.FREE_SEGMENT_SAMPLES) + 0.5) / defaults.FREE_SEGMENT_SAMPLES
    lo, hi = cuts[:-1], cuts[1:]
    # Every point of a stretch is within half its length of one of its ends, on the surface.
    sample = 0.5 * (hi - lo) * length > allowed
    if a_outside:
        sample[0] = False
    if not sample.any():
        return True
    params = (lo[sample, None] + fractions[None, :] * (hi - lo)[sample, None]).ravel()
    X = np.repeat(a + params[:, None] * (b - a), len(A), axis=0)
    k = len(params)
    d2 = closest_on_triangles(X, np.tile(A, (k, 1)), np.tile(B, (k, 1)), np.tile(C, (k, 1)))[2]
    return bool(d2.reshape(k, len(A)).min(axis=1).max() <= allowed * allowed)


def _deep_midpoint(surface: Surface, a, b, a_outside: bool, crossings=None) -> bool:
    """A cheap sufficient test that segment a-b is deeper in ``surface`` than allowed: the middle
    of one of its two longest stretches between crossings that can be inside (one of the
    verifier's samples) is deeper than the dip allowance of its nearest face."""
    t, _ = crossing_parameters(surface, a, b) if crossings is None else crossings
    if len(t) == 0:
        return False
    cuts = np.concatenate([[0.0], np.sort(t), [1.0]])
    widths = np.diff(cuts)
    if a_outside:
        widths[0::2] = -1.0  # from an outside endpoint, the inside stretches are every second one
    for k in np.argsort(-widths)[:2]:
        if widths[k] <= 0.0:
            break
        sd, nearest = surface.locator.signed_distance(a + 0.5 * (cuts[k] + cuts[k + 1]) * (b - a))
        if -sd > dip_allowance(surface, [nearest.face]):
            return True
    return False


def _segment_hit(surface: Surface, a: np.ndarray, b: np.ndarray) -> int:
    """A face the segment a-b meets (clipped to the surface's bounds first), or -1."""
    clipped = None if np.array_equal(a, b) else clip_to_bounds(surface, a, b)
    return -1 if clipped is None else surface.locator.segment_hit_face(*clipped)


def _crossing_contact(surface: Surface, index: int, a: np.ndarray, b: np.ndarray,
                      deepest: bool = False) -> Contact | None:
    """A contact from where segment a-b first enters the surface to where it last leaves it.

    With one crossing only (the segment reaches a contact point from inside),
    or with ``deepest``, the contact starts at the surface point closest to the
    deepest sample of the segment, so that it does not sit on the neighbouring contact.
    """
    t, faces = crossing_parameters(surface, a, b)
    if len(t) == 0:
        return None
    if deepest or len(t) == 1:
        samples = a + np.linspace(0.0, 1.0, defaults.TOUCH_DOWN_SAMPLES)[1:-1, None] * (b - a)
        depth = np.maximum(-surface.locator.signed_distances(samples), 0.0)  # how far inside (0 outside)
        k = int(np.argmax(depth))
        if depth[k] <= 0.0:
            return None
        p = surface.closest_point(samples[k])
        return Contact(index, (p.face, p.bary), (p.face, p.bary))
    lo, hi = int(np.argmin(t)), int(np.argmax(t))
    return Contact(index, _on_face(surface, int(faces[lo]), a + t[lo] * (b - a)),
                   _on_face(surface, int(faces[hi]), a + t[hi] * (b - a)))


def _on_face(surface: Surface, face: int, x: np.ndarray):
    """(face, bary) of a point on (or near) the plane of ``face``, clipped into the face."""
    tri = surface.vertices[surface.faces[face]]
    E = np.stack([tri[0] - tri[2], tri[1] - tri[2]], axis=1)
    uv = np.linalg.lstsq(E, x - tri[2], rcond=None)[0]
    bary = np.maximum(np.array([uv[0], uv[1], 1.0 - uv.sum()]), 0.0)
    return face, bary / bary.sum()


def _segments(chain: ChainEvaluation, opts: MeshOptions, surfaces) -> tuple[ContactSegment, ...]:
    """The contact segments with their geodesic lengths.

    ``gradient``: the gradient-corrected heat interpolation on convex
    surfaces; on non-convex ones the exact polyhedral geodesic between the
    contact points (:mod:`wrapsim.geometry.strip_geodesic`), because there the
    heat field of a coarse bone misses it by up to 12 % (measured on the
    humerus as shipped) and can undercut the chord.  ``linear``: the paper's
    barycentric interpolation.

    A geodesic is never shorter than its chord, but the heat estimate on a
    convex mesh can be (by up to ~1 % on the 2562-vertex ellipsoid, where short
    contact arcs exceed their chord by less than that).  The reported length is
    therefore ``max(estimate, chord)``: continuous in the contact points, and
    never further from the true geodesic than the estimate was (the chord is a
    lower bound of it).
    """
    out = []
    for c, ev in zip(chain.contacts, chain.evaluations):
        surface = surfaces[c.obstacle]
        if opts.length_interpolation == "linear":
            g = ev.linear_length
        elif surface.is_smooth_convex:
            g = ev.geodesic_length
        else:
            g = surface.strip_geodesics.shortest((ev.P.face, ev.P.bary), (ev.Q.face, ev.Q.bary)).length
        P, Q = ev.P, ev.Q
        g = max(g, float(np.linalg.norm(Q.x - P.x)))
        out.append(ContactSegment(c.obstacle, ContactPoint(P.x, P.N, P.T, P.face, P.bary),
                                  ContactPoint(Q.x, Q.N, Q.T, Q.face, Q.bary), g))
    return tuple(out)


def _length(O, I, segments) -> float:
    ends = [O] + [x for s in segments for x in (s.entry.xyz, s.exit.xyz)] + [I]
    free = sum(float(np.linalg.norm(ends[k + 1] - ends[k])) for k in range(0, len(ends), 2))
    return free + sum(s.geodesic_length for s in segments)


def _warm_state(surfaces: list[Surface], warm_start: WrapResult | None) -> MeshWarmState | None:
    """The warm start's mesh state, or None; refuse a warm start made on other obstacles."""
    if warm_start is None:
        return None
    if not isinstance(warm_start, WrapResult):
        raise InputError(f"warm_start must be a WrapResult or None; got {type(warm_start).__name__}")
    warm = warm_start.warm
    keys = tuple(s.content_hash for s in surfaces)
    if not isinstance(warm, MeshWarmState) or warm.surface_keys != keys:
        made_on = (f"surface(s) {[k[:12] for k in warm.surface_keys]}" if isinstance(warm, MeshWarmState)
                   else type(warm).__name__)
        raise InputError(f"warm_start must come from a solve on this surface {[s.name for s in surfaces]} "
                         f"({[k[:12] for k in keys]}); got one from {made_on}")
    return warm


def _predict(models: list[ContactModel], warm: MeshWarmState, seed, O, I):
    """Extrapolate the contact points from the last two steps, when that lowers the residual;
    returns (contacts, evaluation at them or None).

    A warm start remembers the contact points of its own warm start; under a
    steady motion they move by about the same displacement again, so walking
    them on by it leaves an O(dt**2) residual instead of O(dt), which saves
    about one Newton iteration a step.  When the motion changes, the
    prediction is kept only if its residual is smaller than the warm start's.
    The work is :func:`~wrapsim.wrap.warm_kernel.predict_kernel` (the compiled
    warm step runs the same kernel).
    """
    before = warm.previous_contacts
    if before is None or len(before) != 2 * len(seed):
        return seed, None
    arrays = chain_arrays(list(models))
    surf, faces0, barys0 = pack(arrays, seed)
    previous = np.array(before, np.float64)
    extra = np.zeros(0, np.int64)
    m = len(seed)
    while True:
        faces, barys = faces0.copy(), barys0.copy()
        evals, inputs = np.empty((m, warm_kernel.OUT_SIZE)), np.empty((m, warm_kernel.IN_SIZE))
        dists, row_of = arrays.distances(faces, surf, extra)
        code = warm_kernel.predict_kernel(
            arrays.V, arrays.F, arrays.vertex_normals, arrays.face_normals, arrays.adjacency, arrays.bary_inverse,
            arrays.gv_ptr, arrays.gv_idx, arrays.gv_val, dists, row_of, arrays.vertex_base, arrays.blend, surf, faces,
            barys, previous.copy(), True, warm_kernel.NO_SEED, False, np.array(O, np.float64),
            np.array(I, np.float64), int(defaults.WALK_MAX_CROSSINGS), warm_kernel.NEVER, evals, inputs)
        if code >= 0:
            break
        j = -1 - code  # row-cache mode: the rows of both chains' faces at contact j, then again
        extra = np.concatenate([extra, faces0[2 * j:2 * j + 2], faces[2 * j:2 * j + 2]])
    if code == 0:
        return seed, None
    ev = unpack(arrays, surf, faces, barys, evals, inputs)
    return (ev.contacts, ev) if code == 1 else (seed, ev)


def _result(O, I, settled: _Settled, iterations: int, diagnostics: dict, warm: MeshWarmState, events,
            opts: MeshOptions) -> WrapResult:
    chain = settled.chain
    diagnostics["heat_weight"] = min(ev.heat_weight for ev in chain.evaluations)
    return WrapResult(O, I, Status.CONVERGED, settled.segments, settled.length, chain.f, iterations, True,
                      events=events, diagnostics=diagnostics, warm=warm)
