"""Wrapping a cable over a triangle mesh: the paper's Newton method (§2.1) with
Marching initialization (§2.3) and warm starts.

Pipeline of :func:`wrap_mesh`:

1. check the endpoints (shape, finite, outside the surface);
2. if O and I coincide or the segment O-I misses the surface, the path is
   that segment (status ``no_contact``);
3. seed P and Q from the warm start (extrapolated from the last two steps
   when that lowers the residual), or else run Marching from the surface
   points closest to O and I;
4. Newton on f(P, Q) = 0 with the exact Jacobian of the discrete residual and
   a backtracking line search on |f|; points move by walking the surface;
5. accept only a valid, tangent-continuous path: f = 0 also holds when the
   cable folds back (D = -T), which is rejected as ``invalid_path``;
6. on failure retry: from Marching (after a failed warm start), then from the
   shortest silhouette pair (see :mod:`wrapsim.wrap.silhouette`); then report
   the status of the best attempt (a failed result claims no path).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import defaults
from ..checks import point
from ..errors import ConvergenceError, InputError
from ..mesh.surface import Surface
from .marching import march
from .residual import Evaluation, WrapModel, model_of
from .silhouette import silhouette_starts
from ..result import ContactPoint, ContactSegment, Status, WrapResult

#: Backtracking halves the Newton step at most this many times.
_MAX_BACKTRACKS = 8


@dataclass(frozen=True)
class MeshOptions:
    """Validated options of the mesh solver (names as accepted by :func:`wrap_mesh`)."""

    tol: float = defaults.NEWTON_TOL
    max_iterations: int = defaults.NEWTON_MAX_ITERATIONS
    marching_step: float = defaults.MARCHING_STEP
    marching_tol: float = defaults.MARCHING_TOL
    marching_max_iterations: int = defaults.MARCHING_MAX_ITERATIONS
    length_interpolation: str = "hermite"
    raise_on_failure: bool = False

    def __post_init__(self) -> None:
        if self.length_interpolation not in ("hermite", "linear"):
            raise InputError(f"length_interpolation must be 'hermite' or 'linear'; got {self.length_interpolation!r}")
        if not (np.isfinite(self.tol) and self.tol > 0):
            raise InputError(f"tol must be a positive finite number; got {self.tol!r}")
        if self.tol < 1e-14:
            raise InputError(f"tol too small: {self.tol!r} is below the residual's round-off (1e-14)")
        for name in ("max_iterations", "marching_max_iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise InputError(f"{name} must be a positive integer; got {value!r}")
        for name in ("marching_step", "marching_tol"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a positive finite number; got {value!r}")


@dataclass(frozen=True)
class MeshWarmState:
    """What a mesh solve hands to the next step (``WrapResult.warm``).

    Attributes
    ----------
    surface_key : str
        Content hash of the surface solved on; a warm start from another surface is refused.
    clearance : (2,) float
        Lower bounds on the distances of O and I to the surface (m): while an
        endpoint moves less than its clearance it is still outside.
    segment_hit : int
        The face the segment O-I crossed (-1 if it missed), tried first at the next step.
    contacts : ((int, (3,) float), (int, (3,) float)) or None
        P and Q as (face, barycentric coordinates); None without contact.
    previous_contacts : ((3,) float, (3,) float) or None
        P and Q of this solve's own warm start, for the next step's predictor.
    """

    surface_key: str
    clearance: tuple[float, float]
    segment_hit: int = -1
    contacts: tuple | None = None
    previous_contacts: tuple | None = None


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
                    warm: MeshWarmState | None = None) -> WrapResult:
    """The path without contact: the segment O-I."""
    L = float(np.linalg.norm(I - O))
    return WrapResult(O, I, Status.NO_CONTACT, (), L, np.zeros(0), 0, True, diagnostics=diagnostics or {},
                      warm=warm)


def wrap_mesh(surface: Surface, origin: Any, insertion: Any, *, warm_start: WrapResult | None = None,
              hint: Any = None, **options: Any) -> WrapResult:
    """Wrap a cable O -> P ~ Q -> I over a triangle-mesh surface.

    Parameters
    ----------
    surface : Surface
    origin, insertion : (3,) array_like
        Endpoints in metres, outside the surface.
    warm_start : WrapResult, optional
        A previous result on the same surface; its P and Q seed Newton and
        Marching is skipped.  A result without contact seeds nothing.
    hint : None
        Not used on meshes (Marching finds the side); must be None.
    tol : float
        Newton tolerance on |f| (default 1e-8).
    max_iterations : int
        Newton iteration limit (default 100).
    marching_step, marching_tol, marching_max_iterations
        Marching step k (0.2), tolerance on |e| (0.05) and limit (200).
    length_interpolation : {"hermite", "linear"}
        How the geodesic length is interpolated between vertices: with the
        gradient correction (default, see :mod:`wrapsim.wrap.residual`) or
        barycentrically as in the paper.
    raise_on_failure : bool
        Raise :class:`~wrapsim.ConvergenceError` instead of returning a
        failed status.

    Returns
    -------
    WrapResult
        ``diagnostics`` holds ``marching_iterations``, ``marching_converged``,
        ``newton_iterations`` (per attempt), ``fallbacks`` (list of what was
        retried) and ``seconds``; ``warm`` is a :class:`MeshWarmState`.

    Raises
    ------
    InputError
        Bad endpoints (wrong shape, non-finite, inside or on the surface),
        bad options, a hint, or a warm start from another surface.
    """
    start = time.perf_counter()
    opts = MeshOptions(**options)
    O = point("origin", origin)
    I = point("insertion", insertion)
    if hint is not None:
        raise InputError("hint is only used by analytic shapes; on meshes Marching starts from the closest points")
    warm = _warm_state(surface, warm_start)
    seed = warm.contacts if warm is not None else None
    clearance = (
        check_outside(surface, "origin", O, warm and (warm_start.origin, warm.clearance[0])),
        check_outside(surface, "insertion", I, warm and (warm_start.insertion, warm.clearance[1])),
    )
    hit = -1
    if not np.array_equal(O, I):
        near = None if warm is None or warm.segment_hit < 0 else surface.locator.faces_around(warm.segment_hit)
        hit = surface.locator.segment_hit_face(O, I, first_try=near)
    if hit < 0:
        return straight_result(O, I, {"seconds": time.perf_counter() - start},
                               MeshWarmState(surface.content_hash, clearance, hit))

    model = model_of(surface)
    diagnostics: dict[str, Any] = {"fallbacks": [], "newton_iterations": []}
    previous_contacts = None
    if seed is not None:
        seed = _predict(model, warm, seed, O, I)
        previous_contacts = (warm_start.entry.xyz, warm_start.exit.xyz)
    attempts: list[tuple[str, Any]] = [("warm_start", seed)] if seed is not None else []
    attempts += [("marching", "closest"), ("silhouette", "silhouette")]
    best = None
    for label, init in attempts:
        if best is not None:
            diagnostics["fallbacks"].append(label)
        starts = [init] if not isinstance(init, str) else _starts(surface, model, O, I, init, opts, diagnostics)
        for P0, Q0, *evaluated in starts:
            outcome = _newton(model, O, I, P0, Q0, opts, *evaluated)
            diagnostics["newton_iterations"].append(outcome.iterations)
            if best is None or outcome.status is Status.CONVERGED or (
                    best.status is not Status.CONVERGED and np.linalg.norm(outcome.ev.f) < np.linalg.norm(best.ev.f)):
                best = outcome
            if outcome.status is Status.CONVERGED:
                break
        if best is not None and best.status is Status.CONVERGED:
            break

    status = best.status
    if status is Status.NEWTON_FAILED and not diagnostics.get("marching_converged", True):
        status = Status.INIT_FAILED
    diagnostics["heat_weight"] = best.ev.heat_weight
    diagnostics["seconds"] = time.perf_counter() - start
    ev = best.ev
    warm_out = MeshWarmState(surface.content_hash, clearance, hit,
                             ((ev.P.face, ev.P.bary), (ev.Q.face, ev.Q.bary)) if status.ok else None,
                             previous_contacts if status.ok else None)
    result = _result(O, I, ev, status, sum(diagnostics["newton_iterations"]), diagnostics,
                     opts.length_interpolation, warm_out)
    if opts.raise_on_failure and not status.ok:
        raise ConvergenceError(
            f"wrapping over {surface.name!r} ended with status {status.value} "
            f"(|f| = {np.linalg.norm(best.ev.f):.3g} after {result.iterations} iterations)"
        )
    return result


def _warm_state(surface: Surface, warm_start: WrapResult | None) -> MeshWarmState | None:
    """The warm start's mesh state, or None; refuse a warm start made on another obstacle."""
    if warm_start is None:
        return None
    if not isinstance(warm_start, WrapResult):
        raise InputError(f"warm_start must be a WrapResult or None; got {type(warm_start).__name__}")
    warm = warm_start.warm
    if not isinstance(warm, MeshWarmState) or warm.surface_key != surface.content_hash:
        made_on = (f"surface {warm.surface_key[:12]}" if isinstance(warm, MeshWarmState)
                   else type(warm).__name__)
        raise InputError(f"warm_start must come from a solve on this surface {surface.name!r} "
                         f"({surface.content_hash[:12]}); got one from {made_on}")
    return warm


def _predict(model: WrapModel, warm: MeshWarmState, seed, O: np.ndarray, I: np.ndarray):
    """Extrapolate the contact points from the last two steps, when that lowers the residual;
    returns (P, Q) or (P, Q, evaluation at them).

    A warm start remembers the contact points of its own warm start; under a
    steady motion P and Q move by about the same displacement again, so
    walking them on by it leaves an O(dt**2) residual instead of O(dt), which
    saves about one Newton iteration a step.  When the motion changes, the
    prediction is kept only if its residual is smaller than the warm start's.
    """
    before = warm.previous_contacts
    if before is None:
        return seed
    frames, F, V = model.frames, model.surface.faces, model.surface.vertices
    moved = []
    for (face, bary), last in ((seed[0], before[0]), (seed[1], before[1])):
        now = bary @ V[F[face]]
        step = now - last
        if not np.any(step):
            return seed
        moved.append(frames.walk(face, bary, step)[:2])
    predicted = (moved[0], moved[1])
    ev_seed = model.evaluate(seed[0], seed[1], O, I, jacobian=False)
    ev_pred = model.evaluate(predicted[0], predicted[1], O, I, jacobian=False)
    if np.linalg.norm(ev_pred.f) < np.linalg.norm(ev_seed.f):
        return (*predicted, ev_pred)
    return (*seed, ev_seed)


def _starts(surface, model, O, I, start, opts, diagnostics) -> list:
    """Marching from the closest points (the paper's start), or the shortest silhouette pairs as they are."""
    if start == "silhouette":
        # Already tangent at both ends (D.N = 0) and near the shortest path: Newton takes it from here.
        return silhouette_starts(surface, O, I)
    P0, Q0 = surface.closest_point(O), surface.closest_point(I)
    P, Q = (P0.face, P0.bary), (Q0.face, Q0.bary)
    m = march(model, O, I, P, Q, step=opts.marching_step, tol=opts.marching_tol,
              max_iterations=opts.marching_max_iterations)
    diagnostics["marching_iterations"] = diagnostics.get("marching_iterations", 0) + m.iterations
    diagnostics["marching_converged"] = m.converged
    return [(m.P, m.Q)]


@dataclass
class _Outcome:
    ev: Evaluation
    status: Status
    iterations: int


def _newton(model: WrapModel, O, I, P, Q, opts: MeshOptions, ev: Evaluation | None = None) -> _Outcome:
    """Newton with backtracking on |f|.

    The residual is only piecewise smooth (barycentric interpolation changes
    formula across mesh edges), so a Newton direction computed on one side of
    an edge can fail to descend.  When backtracking fails, the Jacobian is
    taken once more just across the edge, a short way along the failed
    direction, and that direction is tried from the current point (its
    motion vectors Zu, Zv differ from the current ones only by that probe).
    """
    frames = model.frames
    h = model.surface.mean_edge_length
    if ev is None:
        ev = model.evaluate(P, Q, O, I, jacobian=False)
    r = float(np.linalg.norm(ev.f))

    def step(ev_at, delta, alpha):
        fP, bP, _ = frames.walk(P[0], P[1], alpha * (delta[0] * ev_at.P.Zu + delta[1] * ev_at.P.Zv))
        fQ, bQ, _ = frames.walk(Q[0], Q[1], alpha * (delta[2] * ev_at.Q.Zu + delta[3] * ev_at.Q.Zv))
        return (fP, bP), (fQ, bQ)

    for iteration in range(opts.max_iterations + 1):
        if r < opts.tol:
            valid = ev.P.D @ ev.P.T > 0 and ev.Q.D @ ev.Q.T > 0 and _segments_clear(model.surface, ev, O, I)
            return _Outcome(ev, Status.CONVERGED if valid else Status.INVALID_PATH, iteration)
        if iteration == opts.max_iterations:
            break
        found = None
        frame = ev
        limit = 0.5 * model.surface.length_scale  # never step further than the surface is large
        for attempt in range(2):
            delta = _newton_direction(model.jacobian(frame), ev.f)
            longest = np.abs(delta).max()
            if longest > limit:
                delta *= limit / longest
            alpha = 1.0
            for _ in range(_MAX_BACKTRACKS + 1):
                Pn, Qn = step(frame, delta, alpha)
                trial = model.evaluate(Pn, Qn, O, I, jacobian=False)
                r_trial = float(np.linalg.norm(trial.f))
                if r_trial < (1.0 - 1e-4 * alpha) * r:
                    found = (Pn, Qn, trial, r_trial)
                    break
                alpha *= 0.5
            if found is not None or attempt == 1:
                break
            # Across the kink: the Jacobian a tenth of an edge along the failed direction.
            probe = min(1.0, 0.1 * h / max(longest, 1e-300))
            Pp, Qp = step(frame, delta, probe)
            frame = model.evaluate(Pp, Qp, O, I, jacobian=False)
        if found is None:
            return _Outcome(ev, Status.NEWTON_FAILED, iteration)
        P, Q, ev, r = found
    return _Outcome(ev, Status.NEWTON_FAILED, opts.max_iterations)


def _segments_clear(surface: Surface, ev: Evaluation, O: np.ndarray, I: np.ndarray) -> bool:
    """True when neither straight segment, O-P nor Q-I, passes through the surface.

    Near the contact point the segment is tangent to the interpolated
    (smooth) surface rather than to the flat faces, and may clip them: faces
    whose centroid lies within two mean edge lengths of the contact point do
    not count.  On a convex surface a tangent segment cannot cross it, and
    the test is skipped.
    """
    if surface.is_convex:
        return True
    reach = 2.0 * surface.mean_edge_length
    centroids = surface.locator.centroids
    for end, point in ((O, ev.P.x), (I, ev.Q.x)):
        hits = surface.locator.segment_crossings(end, point)
        if len(hits) and np.any(np.linalg.norm(centroids[hits] - point, axis=1) > reach):
            return False
    return True


def _newton_direction(J: np.ndarray, f: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(J, -f)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(J, -f, rcond=None)[0]


def _result(O, I, ev: Evaluation, status: Status, iterations: int, diagnostics: dict,
            length_interpolation: str, warm: MeshWarmState) -> WrapResult:
    if not status.ok:
        return WrapResult(O, I, status, (), float("nan"), ev.f, iterations, False,
                          failure=f"{status.value}: |f| = {np.linalg.norm(ev.f):.3g}", diagnostics=diagnostics,
                          warm=warm)
    P, Q = ev.P, ev.Q
    lo, li = float(np.linalg.norm(P.x - O)), float(np.linalg.norm(I - Q.x))
    g = ev.geodesic_length if length_interpolation == "hermite" else ev.linear_length
    segment = ContactSegment(0, ContactPoint(P.x, P.N, P.T, P.face, P.bary),
                             ContactPoint(Q.x, Q.N, Q.T, Q.face, Q.bary), g)
    return WrapResult(O, I, status, (segment,), lo + g + li, ev.f, iterations, True, diagnostics=diagnostics,
                      warm=warm)
