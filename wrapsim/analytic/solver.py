"""The Scholz et al. (2016) wrapping solve on an analytic shape.

``wrap_shape`` finds the geodesic parameters (P, t, length) that zero the
residual of paper eq. (2), by Newton's method on the four natural geodesic
variations (see :mod:`wrapsim.analytic.path`), with a backtracking line
search on |f| and steps capped at half the shape's length scale.

Contact
    The straight segment O-I is tested first: if it does not enter the
    shape the result is that segment (status ``NO_CONTACT``): lift-off.  If
    it enters, the cable wraps: touch-down.  On convex shapes this is exact
    (a geodesic of length zero is the straight segment grazing the surface,
    so the length is continuous across both events); on the torus a cable
    that would lift off in the saddle region is not detected.

Initial guess, in this order
    1. ``warm_start`` in contact: its entry point, tangent and geodesic length.
    2. ``warm_start`` without contact (touch-down): a geodesic of length zero
       at the surface point under the deepest point of O-I.
    3. Cold start.  Sphere and cylinder: their closed form.  Ellipsoid and
       torus: *continuation* from touch-down: the segment is shifted
       sideways by ``lam * d`` (d the side direction of
       :mod:`wrapsim.analytic.side`: towards the ``hint``, or by default the
       outward normal at the deepest point of O-I) to where it just grazes
       the shape, a zero-length geodesic is placed there, and ``lam`` is
       stepped back to 0, each step warm-started from the previous one (the
       step is halved when Newton fails).  The cable so ends on the side of
       ``d``.  Without a hint the default side need not be the shortest (on
       the ellipsoid it was 0.2-3.3 % longer than another side in 4 of 300
       random cases), so the continuation is run from ``d``, ``-d`` and the
       two directions perpendicular to both (on the torus also the four
       diagonals between them), and the shortest valid path wins
       (by more than ``ANALYTIC_SIDE_RTOL``: the same path found twice
       differs by round-off); a side whose continuation needs more than
       ``ANALYTIC_OTHER_SIDE_ITERATIONS`` Newton iterations is given up.
    Each guess that fails falls through to the next.

Compiled and Python parts
    The warm step -- endpoint tests, contact test, guess 1, Newton with its
    shots, Jacobians and line search, the validity test and the world-frame
    summary -- is one kernel call (:func:`warm_solve`).  The rare paths
    (guesses 2 and 3, the side choice, the continuation's bisection) are
    Python calling the same :func:`newton` kernel.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import checks, defaults
from ..compiled import kernel
from ..errors import ConvergenceError, InputError
from ..result import Status, WrapResult
from . import path as _path
from .closed_form import cylinder_params, sphere_params
from .implicit import SPHERE, CYLINDER, TORUS, deepest, project, tangent_at, value
from .path import OUT_ERROR, OUT_GEODESIC, OUT_H, OUT_LENGTH, OUT_P, OUT_SIZE, OUT_STEPS, OUT_TP, PathEval, ShapeWarmState, evaluate, jacobian, summary, update
from .side import side_direction


# --- kernels ---------------------------------------------------------------------------------
@kernel
def solve4(J, b):
    """x with J x = b for a (4, 4) J, by Gaussian elimination with partial pivoting.

    Returns (x, ok); ok is False when a pivot is exactly zero (J singular).
    """
    A = J.copy()
    x = np.empty(4)
    for k in range(4):
        x[k] = b[k]
    for c in range(4):
        p = c
        for r in range(c + 1, 4):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if A[p, c] == 0.0:
            return x, False
        if p != c:
            for k in range(4):
                A[c, k], A[p, k] = A[p, k], A[c, k]
            x[c], x[p] = x[p], x[c]
        for r in range(c + 1, 4):
            m = A[r, c] / A[c, c]
            for k in range(c, 4):
                A[r, k] -= m * A[c, k]
            x[r] -= m * x[c]
    for c in range(3, -1, -1):
        s = x[c]
        for k in range(c + 1, 4):
            s -= A[c, k] * x[k]
        x[c] = s / A[c, c]
    return x, True


@kernel
def newton(kind, prm, scale, o, i, P, t, length, h0, tol, accept, roundoff, max_iterations, cap, halvings, cfg):
    """Damped Newton on the natural variations from (P, t, length).

    Each step solves J delta = -f, is scaled down to at most ``cap * scale``
    in position and length and ``cap`` radians in direction, and is halved
    (at most ``halvings`` times) until |f| decreases.  Newton aims at max |f|
    < ``tol``; when no step decreases |f| any more (round-off: an endpoint a
    micrometre off the surface makes f's rounding error ~1e-13), or only by
    a factor above ``roundoff`` x |f|^2 (no longer
    quadratic), or at the iteration limit, it stops there, converged if
    max |f| < ``accept`` (the user's tolerance; ``tol`` can be tighter on
    the closed-form shapes).

    Returns
    -------
    ev : PathEval
        The last accepted path.
    iterations : int
    converged : bool
        max |f| < ``tol``, or < ``accept`` where |f| stopped decreasing.
    h0 : float
        The integrator's next step size (0.0 on the closed-form shapes).
    """
    ev = evaluate(kind, prm, scale, o, i, P, t, length, h0, cfg)
    if ev.h != 0.0:
        h0 = ev.h
    norm = ev.f[0] ** 2 + ev.f[1] ** 2 + ev.f[2] ** 2 + ev.f[3] ** 2
    for it in range(max_iterations + 1):
        if _path._max_abs(ev.f) < tol:
            return ev, it, True, h0
        if it == max_iterations:
            break
        J = jacobian(ev)
        minus_f = np.empty(4)
        for k in range(4):
            minus_f[k] = -ev.f[k]
        delta, ok = solve4(J, minus_f)
        if not ok:
            break
        big = max(abs(delta[0]), abs(delta[1]), abs(delta[3])) / (cap * scale)
        big = max(big, abs(delta[2]) / cap)
        if big > 1.0:
            for k in range(4):
                delta[k] /= big
        step = 1.0
        trial = ev
        tnorm = math.inf
        decreased = False
        for _ in range(halvings):
            d = (step * delta[0], step * delta[1], step * delta[2], step * delta[3])
            Pc, tc, lc = update(kind, prm, scale, ev.P, ev.t, ev.length, d, cfg)
            trial = evaluate(kind, prm, scale, o, i, Pc, tc, lc, h0, cfg)
            tnorm = trial.f[0] ** 2 + trial.f[1] ** 2 + trial.f[2] ** 2 + trial.f[3] ** 2
            if tnorm < norm or not math.isfinite(norm):
                decreased = True
                break
            step *= 0.5
        if not decreased and _path._max_abs(ev.f) < accept:
            return ev, it, True, h0  # at the round-off floor, within the user's tolerance
        if not math.isfinite(tnorm):
            break
        slow = tnorm > roundoff * norm
        ev, norm = trial, tnorm
        if ev.h != 0.0:
            h0 = ev.h
        if slow and _path._max_abs(ev.f) < accept:
            return ev, it + 1, True, h0  # no longer quadratic: round-off, within the user's tolerance
    return ev, max_iterations, _path._max_abs(ev.f) < accept, h0


#: :func:`warm_solve` codes.
ORIGIN_INSIDE, INSERTION_INSIDE, SAME_POINTS, NO_CONTACT, SOLVED, FAILED, NO_WARM = range(7)


@kernel
def local_point(rotation, centre, x):
    """R^T (x - c) as a 3-tuple: a world point in a shape's local frame (also the joint Newton's)."""
    d0, d1, d2 = x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]
    return (d0 * rotation[0, 0] + d1 * rotation[1, 0] + d2 * rotation[2, 0],
            d0 * rotation[0, 1] + d1 * rotation[1, 1] + d2 * rotation[2, 1],
            d0 * rotation[0, 2] + d1 * rotation[1, 2] + d2 * rotation[2, 2])


@kernel
def warm_solve(kind, geometry, O, I, previous, warm, inside, tol, accept, roundoff, max_iterations, cap, halvings, cfg,
               out):
    """The whole warm step in one call (module docstring).

    ``geometry`` is the shape's ``_geometry`` (length scale, centre,
    rotation row-major, kernel parameters); ``previous`` the warm start's
    :func:`~wrapsim.analytic.path.summary` (its entry point, tangent,
    geodesic length and step size seed Newton), read only when ``warm``.
    Returns ``(code, iterations, converged, h0)``; on SOLVED and FAILED the
    path's summary is in ``out``.  Without a warm start in contact the code
    is NO_WARM (the caller goes on with the other guesses).
    """
    scale = geometry[0]
    centre = geometry[1:4]
    rotation = geometry[4:13].reshape((3, 3))
    prm = geometry[13:]
    o = local_point(rotation, centre, O)
    i = local_point(rotation, centre, I)
    h0 = previous[OUT_H] if warm else 0.0
    if value(kind, prm, o) < inside:
        return ORIGIN_INSIDE, 0, False, h0
    if value(kind, prm, i) < inside:
        return INSERTION_INSIDE, 0, False, h0
    if O[0] == I[0] and O[1] == I[1] and O[2] == I[2]:
        return SAME_POINTS, 0, False, h0
    _, v = deepest(kind, prm, o, i)
    if v >= 0.0:
        return NO_CONTACT, 0, True, h0
    if not warm:
        return NO_WARM, 0, False, h0
    # the warm start's entry point and tangent, back on the surface in the local frame
    P = project(kind, prm, scale, local_point(rotation, centre, previous[OUT_P:OUT_P + 3]), cfg[3], cfg[4])
    t = tangent_at(kind, prm, P, local_point(rotation, np.zeros(3), previous[OUT_TP:OUT_TP + 3]))
    ev, iterations, converged, h0 = newton(kind, prm, scale, o, i, P, t, previous[OUT_GEODESIC], h0, tol,
                                           accept, roundoff, max_iterations, cap, halvings, cfg)
    summary(ev, centre, rotation, O, I, out)
    return (SOLVED if converged else FAILED), iterations, converged, h0


# --- Python ----------------------------------------------------------------------------------
#: The options :func:`wrap_shape` takes (beyond warm_start and hint).
OPTION_NAMES = ("tol_newton", "max_iterations", "geodesic_tol", "raise_on_failure")


def _option(name: str, value: Any, default: float, integer: bool = False):
    return default if value is None else checks.option(name, value, integer=integer)


def newton_arguments(shape, tol_newton: float | None = None, max_iterations: int | None = None,
                     geodesic_tol: float | None = None) -> tuple:
    """The options of :func:`newton` (and :func:`warm_solve`) after ``length``/``inside``, checked,
    defaults read now: (tol, accept, roundoff, max_iterations, cap, halvings, integrator settings)."""
    accept = _option("tol_newton", tol_newton, defaults.ANALYTIC_NEWTON_TOL)
    tol = min(accept, defaults.ANALYTIC_CLOSED_FORM_NEWTON_TOL) if shape._closed_form_geodesics else accept
    iters_max = _option("max_iterations", max_iterations, defaults.ANALYTIC_NEWTON_MAX_ITERATIONS, integer=True)
    cfg = _path.settings(None if geodesic_tol is None else checks.option("geodesic_tol", geodesic_tol))
    return (tol, accept, float(defaults.ANALYTIC_NEWTON_ROUNDOFF_RATIO), iters_max,
            float(defaults.ANALYTIC_NEWTON_STEP_CAP), int(defaults.ANALYTIC_LINE_SEARCH_HALVINGS), cfg)


def wrap_shape(shape, origin: Any, insertion: Any, *, warm_start: WrapResult | None = None, hint: Any = None,
               tol_newton: float | None = None, max_iterations: int | None = None,
               geodesic_tol: float | None = None, raise_on_failure: bool = False, **unknown: Any) -> WrapResult:
    """Wrap a cable from ``origin`` to ``insertion`` over an analytic shape.

    Parameters
    ----------
    shape : Shape
        A :class:`~wrapsim.analytic.Sphere`, ``Cylinder``, ``Ellipsoid`` or ``Torus``.
    origin, insertion : (3,) float
        Endpoints O and I in metres (world frame), outside the shape.
    warm_start : WrapResult, optional
        The previous result on the same shape; its geodesic seeds Newton and
        keeps the cable on its side.
    hint : (3,) float, optional
        A point (world frame) near the side to wrap on, used for a cold start.
    tol_newton : float, optional
        Stop when max |f_i| is below this (default ``ANALYTIC_NEWTON_TOL``).
        On sphere and cylinder, whose geodesics are exact, Newton goes on to
        ``ANALYTIC_CLOSED_FORM_NEWTON_TOL`` while |f| still decreases.
    max_iterations : int, optional
        Newton iterations per attempt (default ``ANALYTIC_NEWTON_MAX_ITERATIONS``).
    geodesic_tol : float, optional
        Local error per step of the geodesic integrator (ellipsoid, torus;
        default ``ANALYTIC_GEODESIC_TOL``).
    raise_on_failure : bool
        Raise :class:`~wrapsim.ConvergenceError` instead of returning a failed result.

    Returns
    -------
    WrapResult
        ``diagnostics`` holds ``method`` ("newton"), ``init`` (which initial
        guess succeeded), ``attempts``, ``geodesic_steps`` (integrator steps of
        the last shot), ``geodesic_h`` (its step size, reused by warm starts)
        and ``ambiguous_side``.  A warm start whose Newton converges to an
        invalid path (e.g. folded back after a large jump of the endpoints)
        is followed by the cold guesses.

    Raises
    ------
    InputError
        Bad endpoints (non-finite, wrong shape, inside or on the shape,
        equal, further than ``MAX_COORDINATE``), hint, or an unknown or bad option.
    """
    if unknown:
        raise InputError(f"unknown analytic solver option(s) {sorted(unknown)}; expected some of "
                         f"{list(OPTION_NAMES)}")
    O = checks.endpoint("origin", origin)
    I = checks.endpoint("insertion", insertion)
    newton_args = newton_arguments(shape, tol_newton, max_iterations, geodesic_tol)
    warm = None
    if warm_start is not None:
        if not isinstance(warm_start, WrapResult):
            raise InputError(f"warm_start must be a WrapResult or None; got {type(warm_start).__name__}")
        warm = warm_start.warm
        if not (isinstance(warm, ShapeWarmState) and warm.shape_key == shape.key):
            raise InputError(f"warm_start must come from a solve on this shape {shape!r}; "
                             f"got one made on {getattr(warm, 'shape_key', type(warm).__name__)}")
    h = None if hint is None else shape._to_local(checks.point("hint", hint))
    out = np.empty(OUT_SIZE)
    previous = warm.path if warm is not None and warm_start.segments else None
    if previous is not None and (type(previous) is not np.ndarray or previous.shape != (OUT_SIZE,)):
        previous = None  # not a state this solver made: start as without one
    code, iterations, converged, h0 = warm_solve(
        shape._kind, shape._geometry, O, I, out if previous is None else previous, previous is not None,
        defaults.ANALYTIC_INSIDE_RTOL * (shape.length_scale if shape._value_is_distance else 1.0),  # inside_limit
        *newton_args, out)
    invalid = code == SOLVED and not out[_path.OUT_VALID] > 0.0
    if code == SOLVED and not invalid:
        diag = {"method": "newton", "init": "warm", "attempts": [("warm", iterations, True)],
                "geodesic_steps": int(out[OUT_STEPS]), "geodesic_h": float(out[OUT_H]) or None,
                "ambiguous_side": False}
        return _path.to_result(shape, O, I, out, Status.CONVERGED, iterations, True, diag, diag["geodesic_h"])
    if code == ORIGIN_INSIDE or code == INSERTION_INSIDE:
        name, x = ("origin", O) if code == ORIGIN_INSIDE else ("insertion", I)
        raise InputError(f"{name} must be outside the shape; got {x.tolist()}, which is inside or on {shape!r}")
    if code == SAME_POINTS:
        raise InputError(f"origin and insertion must differ; got both {O.tolist()}")
    if code == NO_CONTACT:
        return _path.no_contact(shape, O, I, {"method": "newton", "init": "none"})
    # the rare paths: touch-down after a warm start without contact, or a cold start
    attempts = [("warm", iterations, invalid)] if code in (FAILED, SOLVED) else []
    best = (out.copy(), iterations, "warm", h0) if code in (FAILED, SOLVED) else None
    o, i = shape._to_local(O), shape._to_local(I)
    s = shape._deepest_local(o, i)[0]
    shortest = None  # over the sides of a cold start without hint: (out, iterations, name, h0) of the shortest
    for name, guess in _guesses(shape, o, i, s, warm_start, h, newton_args):
        got = guess() if callable(guess) else _newton(shape, o, i, *guess, newton_args)
        if got is None:  # a continuation that found no path on its side
            attempts.append((name, 0, False))
            continue
        ev, iters, ok, h1 = got
        valid = summary(ev, shape.centre, shape.rotation, O, I, out)
        attempts.append((name, iters, ok))
        if best is None or out[OUT_ERROR] < best[0][OUT_ERROR]:
            best = (out.copy(), iters, name, h1)
        if ok and valid and name in ("continuation", "other_side"):
            if shortest is None or out[OUT_LENGTH] < shortest[0][OUT_LENGTH] * (1.0 - defaults.ANALYTIC_SIDE_RTOL):
                shortest = (out.copy(), iters, name, h1)
            continue
        if ok:
            diag = _diagnostics(out, name, attempts, h1)
            return _path.to_result(shape, O, I, out, Status.CONVERGED if valid else Status.INVALID_PATH, iters,
                                   valid, diag, diag["geodesic_h"])
    if shortest is not None:
        out, iters, name, h1 = shortest
        diag = _diagnostics(out, name, attempts, h1)
        return _path.to_result(shape, O, I, out, Status.CONVERGED, iters, True, diag, diag["geodesic_h"])
    out, iters, name, h1 = best
    diag = _diagnostics(out, name, attempts, h1)
    folded = invalid and name == "warm"  # the warm Newton's root was the best: a path that folds back
    if raise_on_failure:
        what = "found only a path that folds back" if folded else f"did not reach max|f| < {newton_args[0]:g}"
        raise ConvergenceError(f"Newton {what} on {shape!r} (best {out[OUT_ERROR]:.3g}; attempts {attempts})")
    return _path.to_result(shape, O, I, out, Status.INVALID_PATH if folded else Status.NEWTON_FAILED, iters, False,
                           diag, diag["geodesic_h"])


def _diagnostics(out: np.ndarray, name: str, attempts: list, h0: float) -> dict:
    h = float(out[OUT_H]) or h0 or None
    return {"method": "newton", "init": name, "attempts": attempts, "geodesic_steps": int(out[OUT_STEPS]),
            "geodesic_h": h, "ambiguous_side": False}


def _newton(shape, o, i, P, t, length, h0, newton_args) -> tuple[PathEval, int, bool, float]:
    """:func:`newton` from local arrays (``h0`` None: the default first step)."""
    tup = _path._tup
    return newton(shape._kind, shape._prm, shape.length_scale, tup(o), tup(i), tup(P), tup(t), float(length),
                  0.0 if h0 is None else float(h0), *newton_args)


def _guesses(shape, o, i, s, warm_start, h, newton_args):
    """Initial guesses (name, (P, t, length, h0)) after the warm one, in the module docstring's order, lazily."""
    if warm_start is not None and not warm_start.in_contact:
        yield "touchdown", _zero_length(shape, o, i, s) + (None,)
    if shape._kind in (SPHERE, CYLINDER):
        side, _ = side_direction(shape, o, i, h, s)
        params = sphere_params if shape._kind == SPHERE else cylinder_params
        yield "closed_form", (*params(shape.radius, o, i, side), None)
    else:
        yield "continuation", lambda: _continuation_or_touchdown(shape, o, i, s, h, newton_args)
        if h is None:  # no side asked for: the other sides too, the shortest valid path wins
            d, _ = side_direction(shape, o, i, None, s)
            across = np.cross(i - o, d)
            across /= np.linalg.norm(across)
            sides = [-d, across, -across]
            if shape._kind == TORUS:  # not convex: paths through the hole and round the tube compete
                sides += [(d + across) / math.sqrt(2.0), (d - across) / math.sqrt(2.0),
                          (-d + across) / math.sqrt(2.0), (-d - across) / math.sqrt(2.0)]
            for other in sides:
                yield "other_side", lambda other=other: _continuation(
                    shape, o, i, s, o + other, newton_args, defaults.ANALYTIC_OTHER_SIDE_ITERATIONS)


def _zero_length(shape, o, i, s):
    """A geodesic of length zero under the point o + s (i - o), heading along i - o."""
    P = shape._project_local(o + s * (i - o))
    return P, _path.tangent(shape, P, i - o), 0.0


def _continuation_or_touchdown(shape, o, i, s, h, newton_args):
    out = _continuation(shape, o, i, s, h, newton_args)
    if out is None:
        return _newton(shape, o, i, *_zero_length(shape, o, i, s), None, newton_args)
    return out


def _continuation(shape, o, i, s, h, newton_args, budget: int | None = None):
    """Cold start by continuation from touch-down (module docstring).  Returns a solved guess or None
    (also when it needs more than ``budget`` Newton iterations in all)."""
    side, _ = side_direction(shape, o, i, h, s)
    scale = shape.length_scale

    def enters(lam):
        return shape._deepest_local(o + lam * side, i + lam * side)[1] < 0.0

    hi = scale
    while enters(hi):
        hi *= 2.0
        if hi > defaults.ANALYTIC_CONTINUATION_MAX_SHIFT * scale:
            return None
    lo = 0.0
    for _ in range(defaults.ANALYTIC_CONTINUATION_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if enters(mid):
            lo = mid
        else:
            hi = mid
    lam = lo
    sl, _ = shape._deepest_local(o + lam * side, i + lam * side)
    P, t, length = _zero_length(shape, o + lam * side, i + lam * side, sl)
    ev, iters, ok, h0 = _newton(shape, o + lam * side, i + lam * side, P, t, length, None, newton_args)
    if not ok:
        return None
    step = lam / defaults.ANALYTIC_CONTINUATION_STEPS
    total = iters
    for _ in range(defaults.ANALYTIC_CONTINUATION_MAX_STEPS):
        if lam == 0.0:
            return ev, total, ok, h0
        nxt = max(0.0, lam - step)
        if nxt < defaults.ANALYTIC_CONTINUATION_SNAP_RTOL * scale:
            nxt = 0.0
        trial, iters, ok, h1 = _newton(shape, o + nxt * side, i + nxt * side, ev.P, ev.t, ev.length,
                                       h0, newton_args)
        total += iters
        if budget is not None and total > budget:
            return None
        if ok and _valid(trial):
            ev, lam, h0 = trial, nxt, h1
            if iters <= defaults.ANALYTIC_CONTINUATION_EASY_ITERATIONS:
                step *= defaults.ANALYTIC_CONTINUATION_GROWTH
        else:
            step *= 0.5
    return None


def _valid(ev: PathEval) -> bool:
    """A tangent-continuous path: D_P along T_P, D_Q along T_Q, and a non-negative geodesic."""
    dp = sum(a * b for a, b in zip(ev.D_P, ev.t))
    dq = -sum(a * b for a, b in zip(ev.D_Q, ev.t_end))
    return bool(dp > 0.0 and dq > 0.0 and ev.length >= 0.0)
