"""Wrapping a cable over several obstacles, meshes and analytic shapes mixed, in list order.

The cable runs O -> obstacle 1 -> obstacle 2 -> ... -> I and may touch or
miss each obstacle; it meets them in the order of the list (the OpenSim
convention).  The obstacles are cut into *groups*: each run of consecutive
meshes is one group, solved jointly by :func:`wrapsim.wrap.solver.wrap_meshes`
(any number of contacts, joint Newton), and each analytic shape is a group of
its own, solved by :func:`wrapsim.analytic.solver.wrap_shape`.  The groups are
coupled only through the free segments between them, so the chain is solved
by block Gauss-Seidel:

1. every group is solved in turn with its "endpoints" the last contact point
   before it (the exit of the nearest earlier group in contact, or O) and the
   first one after it (the entry of the nearest later group in contact, or
   I), warm-started from its own previous solution;
2. the sweeps (forward, from O to I) stop when, at every group's first
   entry and last exit, the unit direction to the neighbouring contact point
   changed by less than ``MULTI_TOL`` in the sweep, with the same groups in
   contact (``MULTI_MAX_SWEEPS`` at most): then every group is tangent to the
   free segments that really join it to its neighbours.  Directions, not
   points: a grazing contact slides far along the cable while hardly turning
   it.  Plain Gauss-Seidel contracts slowly when the cable grazes (two grazed
   spheres: 38-64 sweeps); Anderson acceleration of the sweep map on the
   groups' end points (``MULTI_ANDERSON_DEPTH`` sweeps mixed; history
   restarted when the contact pattern changes or the residual grows, dropped
   when an extrapolated start fails) takes 9;
3. the whole chain is verified: every part ok, every free segment clear of
   every obstacle (analytic shapes: the exact deepest point of the segment;
   meshes: the dip allowance of :mod:`wrapsim.wrap.verify`), every geodesic
   at least its chord, the total at least |O - I|.

Cold solves start every group cold in the first sweep (the later groups see
I as their far end until they have a contact), then try each analytic shape
without a user hint on its other side (when that side is not much longer
locally); the shortest verified chain wins.  Warm steps start every group
from its part of the warm start's :class:`MultiWarmState`, the first sweep's
end points extrapolated from the last two steps.  A warm step that fails, or
whose length changes faster than its endpoints move (a shortest path's
length is 1-Lipschitz), is retried in sub-steps from the warm start's
endpoints; a jump that remains is a branch that ended (``side_switch``), a
failure falls back to a cold solve (``side_switch``).  A group whose warm
solve fails is solved cold once more before the start fails; a start whose
contact pattern keeps changing is given up.

The result's ``ContactSegment.obstacle`` indexes the user's list; the rate
``-e_O . v_O + e_I . v_I`` holds as for one obstacle (the inner contact points
move along the path, which leaves the length stationary).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .. import defaults
from ..analytic.path import inside_limit
from ..analytic.shapes import Shape
from ..analytic.solver import wrap_shape
from ..checks import point, positive, positive_int
from ..errors import ConvergenceError, InputError
from ..mesh.surface import Surface
from ..result import ContactSegment, Event, Status, WrapResult
from .solver import MeshOptions, check_outside, wrap_meshes
from .verify import free_segment_depth

#: Options of :func:`wrap_obstacles` (beyond warm_start and hint).
OPTION_NAMES = ("tol", "max_sweeps", "raise_on_failure", "mesh_options", "shape_options")
#: What ``shape_options`` may hold (passed to :func:`wrapsim.analytic.solver.wrap_shape`).
SHAPE_OPTION_NAMES = ("tol_newton", "max_iterations", "geodesic_tol")


@dataclass(frozen=True)
class Group:
    """Consecutive obstacles solved together: a run of meshes, or one analytic shape.

    ``indices`` are the obstacles' positions in the user's list.
    """

    indices: tuple[int, ...]
    obstacles: tuple
    is_shape: bool

    @property
    def scale(self) -> float:
        """The smallest length scale of the group's obstacles (m)."""
        return min(float(o.length_scale) for o in self.obstacles)


@dataclass(frozen=True)
class MultiWarmState:
    """What a several-obstacle solve hands to the next step (``WrapResult.warm``).

    Attributes
    ----------
    obstacle_keys : tuple
        Per obstacle of the list, ``("mesh", content hash)`` or ``("shape", shape.key)``;
        a warm start from another list is refused.
    parts : tuple of (WrapResult or None)
        Per group (see :func:`groups_of`), its last solution, each carrying its
        own solver's warm state (``MeshWarmState`` or ``ShapeWarmState``); None
        where the group has no usable solution (it starts cold).
    previous_ends : tuple or None
        Per group, the (first entry, last exit) of this solve's own warm start (None where it had
        no contact), for the next step's predictor.
    """

    obstacle_keys: tuple
    parts: tuple
    previous_ends: tuple | None = None


def obstacle_key(obstacle: Any) -> tuple:
    """The identity of one obstacle as warm states record it."""
    if isinstance(obstacle, Surface):
        return ("mesh", obstacle.content_hash)
    return ("shape", obstacle.key)


def groups_of(obstacles: Sequence[Any]) -> list[Group]:
    """The obstacles cut into groups: each run of consecutive Surfaces, each Shape alone."""
    groups: list[Group] = []
    run: list[int] = []
    for k, o in enumerate(obstacles):
        if isinstance(o, Surface):
            run.append(k)
            continue
        if run:
            groups.append(Group(tuple(run), tuple(obstacles[j] for j in run), False))
            run = []
        groups.append(Group((k,), (o,), True))
    if run:
        groups.append(Group(tuple(run), tuple(obstacles[j] for j in run), False))
    return groups


@dataclass(frozen=True)
class MultiOptions:
    """Validated options of :func:`wrap_obstacles`."""

    tol: float
    max_sweeps: int
    raise_on_failure: bool
    mesh_options: dict
    shape_options: dict

    @classmethod
    def from_options(cls, options: dict, has_meshes: bool) -> "MultiOptions":
        """Check every option and fill in the defaults (read now from :mod:`wrapsim.defaults`)."""
        unknown = sorted(set(options) - set(OPTION_NAMES))
        if unknown:
            raise InputError(f"unknown option(s) {unknown} for several obstacles; expected some of "
                             f"{list(OPTION_NAMES)} (per-solver options go in mesh_options / shape_options)")
        tol = positive("tol", options.get("tol", defaults.MULTI_TOL))
        max_sweeps = positive_int("max_sweeps", options.get("max_sweeps", defaults.MULTI_MAX_SWEEPS))
        raise_on_failure = options.get("raise_on_failure", False)
        if raise_on_failure not in (True, False):
            raise InputError(f"raise_on_failure must be True or False; got {raise_on_failure!r}")
        mesh_options = _option_dict("mesh_options", options.get("mesh_options"))
        shape_options = _option_dict("shape_options", options.get("shape_options"))
        if "raise_on_failure" in mesh_options:
            raise InputError("raise_on_failure goes to wrap() itself, not in mesh_options; got it in mesh_options")
        if has_meshes:
            MeshOptions.from_options(mesh_options)  # raises InputError on a bad mesh option
        bad = sorted(set(shape_options) - set(SHAPE_OPTION_NAMES))
        if bad:
            raise InputError(f"unknown shape option(s) {bad}; expected some of {list(SHAPE_OPTION_NAMES)}")
        return cls(tol, max_sweeps, bool(raise_on_failure), mesh_options, shape_options)


def _option_dict(name: str, value: Any) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise InputError(f"{name} must be a dict of solver options or None; got {type(value).__name__}")
    return dict(value)


def wrap_obstacles(obstacles: Sequence[Any], origin: Any, insertion: Any, *,
                   warm_start: WrapResult | None = None, hint: Any = None, **options: Any) -> WrapResult:
    """Wrap a cable from O to I over several obstacles (meshes and analytic shapes), in list order.

    Parameters
    ----------
    obstacles : sequence of Surface and wrapsim.analytic.Shape
        The obstacles in the order the cable meets them; it may miss any of them.
    origin, insertion : (3,) array_like
        Endpoints in metres, outside every obstacle.
    warm_start : WrapResult, optional
        The previous step's result over the same list.
    hint : None or sequence
        One entry per obstacle: a (3,) point near the side to wrap on for an
        analytic shape (used by its cold starts), None for a mesh (or for a
        shape without a preference).
    tol : float
        The sweeps stop when, at every group's first entry and last exit, the
        unit direction to the neighbouring contact point changed by less than
        this in the last sweep, with the same groups in contact (default
        ``defaults.MULTI_TOL``).
    max_sweeps : int
        Most Gauss-Seidel sweeps (default ``defaults.MULTI_MAX_SWEEPS``).
    mesh_options, shape_options : dict, optional
        Options of :func:`wrapsim.wrap.solver.wrap_mesh` and of
        :func:`wrapsim.analytic.solver.wrap_shape` (``tol_newton``,
        ``max_iterations``, ``geodesic_tol``) for the groups.
    raise_on_failure : bool
        Raise :class:`~wrapsim.ConvergenceError` instead of returning a failed result.

    Returns
    -------
    WrapResult
        ``ContactSegment.obstacle`` indexes ``obstacles``; ``warm`` is a
        :class:`MultiWarmState`; ``diagnostics`` holds ``sweeps``,
        ``residuals`` (each sweep's junction mismatch, inf when the contact
        pattern changed),
        ``inner_iterations``, ``cold_retries``, ``groups`` and ``seconds``.

    Raises
    ------
    InputError
        An empty list or an element that is no obstacle, bad endpoints (inside
        or on an obstacle, equal), a bad hint or option, or a warm start made
        over another list.
    """
    start = time.perf_counter()
    obstacles = list(obstacles)
    if not obstacles or not all(isinstance(o, (Surface, Shape)) for o in obstacles):
        raise InputError("several obstacles must all be wrapsim.Surface meshes or wrapsim.analytic shapes (a "
                         f"non-empty list); got {[type(o).__name__ for o in obstacles]}")
    groups = groups_of(obstacles)
    opts = MultiOptions.from_options(options, any(not g.is_shape for g in groups))
    O = point("origin", origin)
    I = point("insertion", insertion)
    if np.array_equal(O, I):
        raise InputError(f"origin and insertion must differ; got both {O.tolist()}")
    for k, o in enumerate(obstacles):
        for name, x in (("origin", O), ("insertion", I)):
            _check_outside(o, k, name, x)
    hints = _hints(hint, obstacles)
    keys = tuple(obstacle_key(o) for o in obstacles)
    warm_parts = _warm_parts(warm_start, keys, len(groups))
    diagnostics: dict[str, Any] = {"groups": [list(g.indices) for g in groups], "residuals": [], "sweeps": 0,
                                   "inner_iterations": 0, "cold_retries": 0, "starts": [], "fallbacks": []}
    run = _Run(obstacles, groups, O, I, opts, diagnostics)
    best = None
    side_switch = False
    if any(p is not None for p in warm_parts):
        best = run.attempt("warm", warm_parts, hints, points=_predicted(warm_start.warm, warm_parts))
        if best.failure or _jumped(warm_start, best, O, I):
            stepped = run.substeps(warm_start, warm_parts, hints)
            if stepped is not None:
                best = stepped
            elif best.failure:
                diagnostics["fallbacks"].append("cold")
                side_switch = True
            else:  # the branch ends within the step: the sweeps found another one
                side_switch = True
    if best is None or best.failure:
        best = run.cold(hints, best)
    diagnostics["seconds"] = time.perf_counter() - start
    iterations = diagnostics["inner_iterations"]
    if best.failure:
        warm = MultiWarmState(keys, tuple(p if p is not None and p.status.ok else None for p in warm_parts))
        if opts.raise_on_failure:
            raise ConvergenceError(f"wrapping over {len(obstacles)} obstacles failed: {best.failure}")
        return WrapResult(O, I, best.status, (), math.nan, best.residual, iterations, False,
                          failure=f"{best.status.value}: {best.failure}", diagnostics=diagnostics, warm=warm)
    events: tuple[Event, ...] = ()
    if warm_start is not None:
        events = _events(warm_start, best.segments, len(obstacles))
        if side_switch or Event.SIDE_SWITCH in best.sub_events:
            events = events + (Event.SIDE_SWITCH,)
    warm = MultiWarmState(keys, tuple(best.parts), tuple(_ends_of(p) for p in warm_parts) if warm_parts else None)
    status = Status.CONVERGED if best.segments else Status.NO_CONTACT
    return WrapResult(O, I, status, best.segments, best.length, best.residual, iterations, True, events=events,
                      diagnostics=diagnostics, warm=warm)


@dataclass
class _Attempt:
    """One run of the sweeps from one start: its parts and, when it converged, the verified chain."""

    parts: list
    used: list
    failure: str
    status: Status
    segments: tuple = ()
    length: float = math.nan
    residual: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sub_events: frozenset = frozenset()


class _Run:
    """The sweeps (:meth:`attempt`) and the cold starts (:meth:`cold`) of one call."""

    def __init__(self, obstacles, groups, O, I, opts: MultiOptions, diagnostics: dict):
        self.obstacles, self.groups, self.O, self.I = obstacles, groups, O, I
        self.opts, self.diagnostics = opts, diagnostics

    def attempt(self, label: str, parts, hints: list, max_sweeps: int | None = None, points=None) -> _Attempt:
        """Block Gauss-Seidel sweeps from ``parts`` (module docstring, steps 1-3); the first sweep's
        end points are ``points`` when given (the predictor), else the parts' own."""
        groups, O, I, opts, diagnostics = self.groups, self.O, self.I, self.opts, self.diagnostics
        parts = list(parts)
        points = [_ends_of(p) for p in parts] if points is None else list(points)
        used: list = [None] * len(groups)
        accel = _Anderson(defaults.MULTI_ANDERSON_DEPTH)
        sub_events: set[Event] = set()
        failure = ""
        converged = False
        changes = 0
        max_sweeps = opts.max_sweeps if max_sweeps is None else max_sweeps
        for _ in range(max_sweeps):
            diagnostics["sweeps"] += 1
            start_points = list(points)
            failure = ""
            for g in range(len(groups)):
                A = _before(points, g, O)
                B = _after(points, g, I)
                got, failure = _solve_group(groups[g], A, B, parts[g], hints, opts, diagnostics)
                if got is None:
                    break
                sub_events.update(got.events)
                parts[g] = got
                points[g] = _ends_of(got)
                used[g] = (A, B)
            if failure:
                if accel.used:  # an extrapolated start failed: sweep again from the last plain sweep's points
                    diagnostics["accel_resets"] = diagnostics.get("accel_resets", 0) + 1
                    points = accel.reset()
                    continue
                break
            residual = _junction_residual(points, used, O, I)
            stable = _pattern(points) == _pattern(start_points)
            diagnostics["residuals"].append(residual if stable else math.inf)
            if stable and residual <= opts.tol:
                converged = True
                break
            if not stable and None not in used:
                changes += 1
                if changes > defaults.MULTI_MAX_PATTERN_CHANGES:
                    failure = (f"the contact pattern changed {changes} times (the branch ends here: a contact "
                               "lifts off onto a path that enters its obstacle)")
                    break
            points = accel.next(start_points, points, residual if stable else math.inf)
        status = Status.NEWTON_FAILED
        if not failure and not converged:
            last = diagnostics["residuals"][-1]
            failure = (f"the groups' junctions did not settle in {max_sweeps} sweeps: "
                       + (f"tangent mismatch {last:.3g} (tolerance {opts.tol:g})" if math.isfinite(last)
                          else "the contact pattern still changed in the last sweep"))
        residual = np.concatenate([np.asarray(p.residual, float) for p in parts if p is not None and p.status.ok]
                                  or [np.zeros(0)])
        out = _Attempt(parts, used, failure, status, residual=residual, sub_events=frozenset(sub_events))
        if not failure:
            out.segments = _assemble(groups, parts)
            out.length = _length(O, I, out.segments)
            out.failure = chain_failure(self.obstacles, O, I, out.segments, out.length)
            if out.failure:
                out.status = Status.INVALID_PATH
        diagnostics["starts"].append((label, out.status.value if out.failure else "ok", out.length))
        return out

    def substeps(self, warm_start: WrapResult, warm_parts, hints: list) -> _Attempt | None:
        """Follow the warm start's branch from its endpoints in 2, 4, ... sub-steps (at most
        ``MULTI_WARM_MAX_SUBSTEPS``); the last sub-step's attempt, or None when every division
        fails or jumps somewhere (the branch ends within the step)."""
        O1, I1 = self.O, self.I
        O0, I0 = np.asarray(warm_start.origin), np.asarray(warm_start.insertion)
        n = 2
        try:
            while n <= defaults.MULTI_WARM_MAX_SUBSTEPS:
                self.diagnostics["substeps"] = n
                parts, previous, got = warm_parts, warm_start, None
                for k in range(1, n + 1):
                    self.O, self.I = O0 + (k / n) * (O1 - O0), I0 + (k / n) * (I1 - I0)
                    got = self.attempt(f"substep {k}/{n}", parts, hints)
                    if got.failure or _jumped(previous, got, self.O, self.I):
                        got = None
                        break
                    parts = got.parts
                    previous = _Previous(self.O, self.I, got.length, got.segments)
                if got is not None:
                    return got
                n *= 2
            return None
        finally:
            self.O, self.I = O1, I1

    def _worth_trying(self, group: Group, first: _Attempt, g: int, hint: np.ndarray) -> bool:
        return _side_screen(group.obstacles[0], first.parts[g], first.used[g], hint, self.opts)

    def cold(self, hints: list, previous: _Attempt | None) -> _Attempt:
        """Cold starts: every group cold (the first sweep sees I as the far end of the groups not yet in
        contact); then, for each analytic shape without a user hint, the same with that shape started on
        the other side.  The shortest verified chain wins; else the first start's failure."""
        first = self.attempt("cold", [None] * len(self.groups), hints)
        best = None if first.failure else first
        for g, group in enumerate(self.groups):
            if not group.is_shape or hints[group.indices[0]] is not None:
                continue
            flipped = _other_side(group.obstacles[0], first, g, self.O, self.I)
            if flipped is None or not self._worth_trying(group, first, g, flipped):
                continue
            trial_hints = list(hints)
            trial_hints[group.indices[0]] = flipped
            # the meshes keep the first start's solutions (their own cold starts already search widely)
            parts = [None if h.is_shape or first.parts[k] is None or not first.parts[k].status.ok
                     else first.parts[k] for k, h in enumerate(self.groups)]
            got = self.attempt(f"other side of obstacle {group.indices[0]}", parts, trial_hints,
                               max_sweeps=min(self.opts.max_sweeps, defaults.MULTI_SIDE_MAX_SWEEPS))
            if not got.failure and (best is None or got.length < best.length - defaults.MULTI_SHORTER_RTOL
                                    * best.length):
                best = got
        return best if best is not None else first


def _predicted(warm: MultiWarmState, parts) -> list | None:
    """The groups' end points walked on by their last step's displacement (when the contact pattern held),
    for the first sweep's neighbours: under a steady motion that leaves an O(dt**2) mismatch instead of
    O(dt).  None when there is nothing to extrapolate from."""
    before = warm.previous_ends
    now = [_ends_of(p) for p in parts]
    if before is None or len(before) != len(now) or _pattern(before) != _pattern(now):
        return None
    return [None if p is None else (2.0 * p[0] - q[0], 2.0 * p[1] - q[1]) for p, q in zip(now, before)]


@dataclass
class _Previous:
    """What :func:`_jumped` reads of the step before: endpoints, length, segments (a WrapResult has them too)."""

    origin: np.ndarray
    insertion: np.ndarray
    length: float
    segments: tuple


def _jumped(previous: Any, got: _Attempt, O: np.ndarray, I: np.ndarray) -> bool:
    """Whether the length changed faster than the endpoints moved: a shortest path's length is
    1-Lipschitz in each endpoint, so a change beyond |dO| + |dI| (plus ``MULTI_JUMP_RTOL`` of it and
    of the length) means the sweeps left the warm start's branch for another."""
    if got.failure or previous is None or not math.isfinite(previous.length):
        return False
    step = float(np.linalg.norm(O - np.asarray(previous.origin)) + np.linalg.norm(I - np.asarray(previous.insertion)))
    slack = defaults.MULTI_JUMP_RTOL * (step + max(got.length, previous.length))
    return abs(got.length - previous.length) > step + slack


def _side_screen(shape: Shape, part: WrapResult | None, span, hint: np.ndarray, opts: MultiOptions) -> bool:
    """Whether the other side is worth a whole start: over the span the first start's solve saw, the shape
    alone wrapped on the hinted side is at most ``MULTI_SIDE_SCREEN_RTOL`` longer than the first start's part
    (a side much longer locally does not become the shorter one through its neighbours)."""
    if part is None or not part.status.ok or not part.segments or span is None:
        return True
    try:
        other = wrap_shape(shape, span[0], span[1], hint=hint, **opts.shape_options)
    except InputError:
        return False
    return other.status.ok and other.length <= part.length * (1.0 + defaults.MULTI_SIDE_SCREEN_RTOL)


def _other_side(shape: Shape, first: _Attempt, g: int, O: np.ndarray, I: np.ndarray):
    """A hint on the far side of the shape from where the first start put the cable, or None.

    With a contact: its midpoint mirrored across the line between the points the group's solve saw
    as its ends.  Without: the surface point under the deepest point of O-I, mirrored through the
    shape's centre (a shape the segment O-I misses is not tried).
    """
    part = first.parts[g]
    if part is not None and part.status.ok and part.segments:
        A, B = first.used[g]
        s = part.segments[0]
        M = 0.5 * (np.asarray(s.entry.xyz) + np.asarray(s.exit.xyz))
        u = _unit(B - A)
        w = (M - A) - ((M - A) @ u) * u
        return M - 2.0 * w
    o, i = shape._to_local(O), shape._to_local(I)
    t, v = shape._deepest_local(o, i)
    if v >= 0.0:
        return None
    return shape._to_world(-shape._project_local(o + t * (i - o)))


# --- inputs ---------------------------------------------------------------------------------
def _check_outside(obstacle: Any, index: int, name: str, x: np.ndarray) -> None:
    if isinstance(obstacle, Surface):
        check_outside(obstacle, f"{name} (obstacle {index})", x)
        return
    if float(obstacle._value_local(obstacle._to_local(x)[None])[0]) < inside_limit(obstacle):
        raise InputError(f"{name} must be outside every obstacle; got {x.tolist()}, which is inside obstacle "
                         f"{index} {obstacle!r}")


def _hints(hint: Any, obstacles: list) -> list:
    """One hint per obstacle (None or a (3,) point; meshes take None)."""
    if hint is None:
        return [None] * len(obstacles)
    if not isinstance(hint, (list, tuple)) or len(hint) != len(obstacles):
        raise InputError(f"hint over several obstacles must be a list with one entry (None or a point) per "
                         f"obstacle, {len(obstacles)} here; got {hint!r}")
    out = []
    for k, (h, o) in enumerate(zip(hint, obstacles)):
        if h is None:
            out.append(None)
        elif isinstance(o, Surface):
            raise InputError(f"hint {k} is for a mesh, where the starts find the side; expected None, got {h!r}")
        else:
            out.append(point(f"hint {k}", h))
    return out


def _warm_parts(warm_start: Any, keys: tuple, n_groups: int) -> tuple:
    if warm_start is None:
        return (None,) * n_groups
    if not isinstance(warm_start, WrapResult):
        raise InputError(f"warm_start must be a WrapResult or None; got {type(warm_start).__name__}")
    warm = warm_start.warm
    if not isinstance(warm, MultiWarmState) or warm.obstacle_keys != keys:
        made = ("another list of obstacles" if isinstance(warm, MultiWarmState)
                else f"a single-solver state {type(warm).__name__}")
        raise InputError(f"warm_start must come from a solve over this list of {len(keys)} obstacles; got one "
                         f"made with {made}")
    return warm.parts


# --- the sweeps ------------------------------------------------------------------------------
def _ends_of(part: WrapResult | None):
    """(first entry, last exit) of a group's solution, or None without contact (or without a solution)."""
    if part is None or not part.status.ok or not part.segments:
        return None
    return (np.asarray(part.segments[0].entry.xyz, dtype=np.float64),
            np.asarray(part.segments[-1].exit.xyz, dtype=np.float64))


def _before(points: list, g: int, O: np.ndarray) -> np.ndarray:
    """The last contact point before group g: the exit of the nearest earlier group in contact, or O."""
    for p in reversed(points[:g]):
        if p is not None:
            return p[1]
    return O


def _after(points: list, g: int, I: np.ndarray) -> np.ndarray:
    """The first contact point after group g: the entry of the nearest later group in contact, or I."""
    for p in points[g + 1:]:
        if p is not None:
            return p[0]
    return I


def _pattern(points: list) -> tuple:
    return tuple(p is not None for p in points)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / math.sqrt(float(v @ v))


def _turn(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """|unit(p - a) - unit(p - b)|."""
    d = _unit(p - a) - _unit(p - b)
    return math.sqrt(float(d @ d))


def _junction_residual(points: list, used: list, O: np.ndarray, I: np.ndarray) -> float:
    """How far the sweep is from a consistent chain: the largest change, at a group's first entry P
    (last exit Q), of the unit direction from the end point its solve used to the end point it
    has now, |D_used - D_now|.

    The directions, not the points, decide a group's solution: moving its end point along the
    free segment through P leaves P tangent, so a grazing neighbour whose contact slides far
    along the cable counts only by how much it turns the cable.
    """
    worst = 0.0
    for g, p in enumerate(points):
        if p is None:
            continue
        A_now, B_now = _before(points, g, O), _after(points, g, I)
        A_used, B_used = used[g]
        worst = max(worst, _turn(p[0], A_used, A_now), _turn(p[1], B_used, B_now))
    return worst


class _Anderson:
    """Anderson acceleration of the sweeps (type II, ``depth`` last steps) on the groups' end points.

    A sweep maps the points x it starts from to G(x); the next sweep starts
    from the least-squares combination of the recent G(x) that cancels the
    recent residuals G(x) - x.  The history restarts (the next sweep starts
    from G(x) itself) when the contact topology (which groups touch) changes
    or when the residual grew over the last sweep.
    """

    def __init__(self, depth: int):
        self.depth = depth
        self.xs: list[np.ndarray] = []
        self.gs: list[np.ndarray] = []
        self.pattern = None
        self.used = False
        self.plain = None
        self.last_move = math.inf

    def next(self, start: list, swept: list, move: float) -> list:
        pattern = tuple(p is not None for p in swept)
        self.plain, self.used = list(swept), False
        grew = move > self.last_move
        self.last_move = move
        if pattern != self.pattern or grew:  # a new topology, or the residual grew: restart from G(x)
            self.xs, self.gs, self.pattern = [], [], pattern
            return list(swept)
        if pattern != tuple(p is not None for p in start) or not any(pattern) or self.depth == 0:
            self.xs, self.gs = [], []
            return list(swept)
        x, gx = _flat(start), _flat(swept)
        self.xs.append(x)
        self.gs.append(gx)
        self.xs, self.gs = self.xs[-(self.depth + 1):], self.gs[-(self.depth + 1):]
        if len(self.xs) < 2:
            return list(swept)
        F = np.stack([g - x for x, g in zip(self.xs, self.gs)], axis=1)
        G = np.stack(self.gs, axis=1)
        dF, dG = F[:, 1:] - F[:, :-1], G[:, 1:] - G[:, :-1]
        # least squares by the normal equations (a few columns), regularized for nearly parallel columns
        M = dF.T @ dF
        M.flat[::len(M) + 1] += defaults.MULTI_ANDERSON_REGULARIZATION * float(M.trace()) + 1e-300
        try:
            gamma = np.linalg.solve(M, dF.T @ F[:, -1])
        except np.linalg.LinAlgError:
            return list(swept)
        out = G[:, -1] - dG @ gamma
        if not np.all(np.isfinite(out)):
            return list(swept)
        self.used = True
        return _unflat(out, swept)

    def reset(self) -> list:
        self.xs, self.gs, self.used = [], [], False
        return self.plain


def _flat(points: list) -> np.ndarray:
    return np.concatenate([np.concatenate(p) for p in points if p is not None])


def _unflat(x: np.ndarray, like: list) -> list:
    out, k = [], 0
    for p in like:
        if p is None:
            out.append(None)
        else:
            out.append((x[k:k + 3].copy(), x[k + 3:k + 6].copy()))
            k += 6
    return out


def _solve_group(group: Group, A: np.ndarray, B: np.ndarray, previous: WrapResult | None, hints: list,
                 opts: MultiOptions, diagnostics: dict) -> tuple[WrapResult | None, str]:
    """One group between A and B, warm from ``previous`` (cold once more if that fails).

    Returns (ok result, "") or (None, what failed).
    """
    where = f"obstacle(s) {list(group.indices)}"
    if (A == B).all():
        return None, f"{where}: the neighbouring contact points coincide at {np.round(A, 9).tolist()}"
    text = ""
    for attempt in ((previous,) if previous is None else (previous, None)):
        if attempt is None and previous is not None:
            diagnostics["cold_retries"] += 1
        try:
            if group.is_shape:
                r = wrap_shape(group.obstacles[0], A, B, warm_start=attempt, hint=hints[group.indices[0]],
                               **opts.shape_options)
            else:
                r = wrap_meshes(list(group.obstacles), A, B, warm_start=attempt, **opts.mesh_options)
        except InputError as e:  # a neighbour's contact point inside this obstacle: the obstacles overlap
            return None, f"{where}: {e}"
        diagnostics["inner_iterations"] += r.iterations
        if r.status.ok:
            return r, ""
        text = f"{where}: {r.failure}"
    return None, text


def _assemble(groups: list[Group], parts: list) -> tuple[ContactSegment, ...]:
    """The groups' contact segments in order, re-indexed to the user's list."""
    out = []
    for g, p in zip(groups, parts):
        for s in p.segments:
            out.append(ContactSegment(g.indices[s.obstacle], s.entry, s.exit, s.geodesic_length))
    return tuple(out)


def _length(O: np.ndarray, I: np.ndarray, segments) -> float:
    ends = [O] + [x for s in segments for x in (np.asarray(s.entry.xyz), np.asarray(s.exit.xyz))] + [I]
    free = sum(float(np.linalg.norm(ends[k + 1] - ends[k])) for k in range(0, len(ends), 2))
    return free + sum(float(s.geodesic_length) for s in segments)


# --- verification ---------------------------------------------------------------------------
def chain_failure(obstacles: list, O: np.ndarray, I: np.ndarray, segments, length: float) -> str:
    """What is wrong with the assembled chain, or "" (module docstring, step 3).

    Every free segment is tested against every obstacle: an analytic shape by
    the exact deepest point of the segment (the segment may touch the surface
    within ``MULTI_SHAPE_CLEAR_RTOL`` of its length scale: its tangent end),
    a mesh by :func:`wrapsim.wrap.verify.free_segment_depth` and its dip
    allowance (a segment tangent at one end to a convex mesh is not tested
    against it, as in :func:`wrapsim.wrap.verify.path_failure`).
    """
    rtol = defaults.VERIFY_RTOL
    if not math.isfinite(length):
        return f"length {length} is not finite"
    for j, s in enumerate(segments):
        chord = float(np.linalg.norm(np.asarray(s.exit.xyz) - s.entry.xyz))
        if not s.geodesic_length >= chord * (1.0 - rtol):
            return f"contact {j}: geodesic {s.geodesic_length:.6g} m is shorter than its chord {chord:.6g} m"
    ends = [(O, None)] + [x for s in segments for x in ((np.asarray(s.entry.xyz), s.obstacle),
                                                        (np.asarray(s.exit.xyz), s.obstacle))] + [(I, None)]
    for k in range(0, len(ends), 2):
        (a, on_a), (b, on_b) = ends[k], ends[k + 1]
        for index, o in enumerate(obstacles):
            if isinstance(o, Surface):
                if o.is_smooth_convex and index in (on_a, on_b):
                    continue
                depth, allowed = free_segment_depth(o, a, b, a_outside=k == 0)
                if depth > allowed:
                    return (f"free segment {k // 2} ({np.round(a, 6).tolist()} to {np.round(b, 6).tolist()}) is "
                            f"{depth:.3g} m inside obstacle {index} (allowed dip {allowed:.3g} m)")
            else:
                _, v = o._deepest_local(o._to_local(a), o._to_local(b))
                limit = defaults.MULTI_SHAPE_CLEAR_RTOL * (o.length_scale if o._value_is_distance else 1.0)
                if v < -limit:
                    return (f"free segment {k // 2} ({np.round(a, 6).tolist()} to {np.round(b, 6).tolist()}) enters "
                            f"obstacle {index} {o!r} (implicit value {v:.3g} at its deepest point)")
    chord = float(np.linalg.norm(I - O))
    if length < chord * (1.0 - rtol):
        return f"length {length:.9g} m is shorter than |O - I| = {chord:.9g} m"
    return ""


def _events(warm_start: WrapResult, segments, n: int) -> tuple[Event, ...]:
    """Topology changes per obstacle between the warm start and this result."""
    before = np.bincount([s.obstacle for s in warm_start.segments], minlength=n)
    after = np.bincount([s.obstacle for s in segments], minlength=n)
    if before.sum() == 0:
        return (Event.TOUCH_DOWN,) if after.sum() else ()
    if after.sum() == 0:
        return (Event.LIFT_OFF,)
    out = []
    if np.any(after > before):
        out.append(Event.CONTACT_ADDED)
    if np.any(after < before):
        out.append(Event.CONTACT_REMOVED)
    return tuple(out)
