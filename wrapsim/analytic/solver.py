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
       ``d``.
    Each guess that fails falls through to the next.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import defaults
from ..errors import ConvergenceError, InputError
from ..result import Status, WrapResult
from .. import checks as _checks
from . import path as _path
from .closed_form import cylinder_params, sphere_params
from .side import side_direction


def check_endpoints(shape, origin: Any, insertion: Any):
    """Coerce O and I; raise InputError when one is inside the shape.

    Returns
    -------
    O, I : (3,) float
        World frame.
    o, i : (3,) float
        Local frame.
    """
    O = _checks.point("origin", origin)
    I = _checks.point("insertion", insertion)
    o = shape._to_local(O)
    i = shape._to_local(I)
    limit = -shape._inside_tolerance() * (shape.length_scale if shape._value_is_distance else 1.0)
    for name, x, xl in (("origin", O, o), ("insertion", I, i)):
        v = float(shape._value_local(xl[None])[0])
        if v < limit:
            raise InputError(f"{name} must be outside the shape; got {x.tolist()}, which is inside {shape!r}")
    if np.array_equal(O, I):
        raise InputError(f"origin and insertion must differ; got both {O.tolist()}")
    return O, I, o, i


def wrap_shape(shape, origin: Any, insertion: Any, *, warm_start: WrapResult | None = None, hint: Any = None,
               tol_newton: float = defaults.ANALYTIC_NEWTON_TOL,
               max_iterations: int = defaults.ANALYTIC_NEWTON_MAX_ITERATIONS,
               geodesic_tol: float = defaults.ANALYTIC_GEODESIC_TOL,
               raise_on_failure: bool = False) -> WrapResult:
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
    tol_newton : float
        Stop when max |f_i| is below this (at most ``ANALYTIC_CLOSED_FORM_NEWTON_TOL``
        on sphere and cylinder, whose geodesics are exact).
    max_iterations : int
        Newton iterations per attempt.
    geodesic_tol : float
        Local error per step of the geodesic integrator (ellipsoid, torus).
    raise_on_failure : bool
        Raise :class:`~wrapsim.ConvergenceError` instead of returning a failed result.

    Returns
    -------
    WrapResult
        ``diagnostics`` holds ``method`` ("newton"), ``init`` (which initial
        guess succeeded), ``attempts``, ``geodesic_steps`` (integrator steps of
        the last shot), ``geodesic_h`` (its step size, reused by warm starts)
        and ``ambiguous_side``.

    Raises
    ------
    InputError
        Bad endpoints (non-finite, wrong shape, inside the shape, equal), hint or option.
    """
    O, I, o, i = check_endpoints(shape, origin, insertion)
    tol_newton = _checks.option("tol_newton", tol_newton)
    if shape._closed_form_geodesics:
        tol_newton = min(tol_newton, defaults.ANALYTIC_CLOSED_FORM_NEWTON_TOL)
    max_iterations = _checks.option("max_iterations", max_iterations, integer=True)
    geodesic_tol = _checks.option("geodesic_tol", geodesic_tol)
    if warm_start is not None and not isinstance(warm_start, WrapResult):
        raise InputError(f"warm_start must be a WrapResult or None; got {type(warm_start).__name__}")
    if warm_start is not None and not (isinstance(warm_start.warm, _path.ShapeWarmState)
                                       and warm_start.warm.shape_key == shape.key):
        raise InputError(f"warm_start must come from a solve on this shape {shape!r}; "
                         f"got one made on {getattr(warm_start.warm, 'shape_key', type(warm_start.warm).__name__)}")
    h = None if hint is None else shape._to_local(_checks.point("hint", hint))
    s, v = shape._deepest_local(o, i)
    if v >= 0.0:
        return _path.no_contact(shape, O, I, {"method": "newton", "init": "none"})
    opts = (tol_newton, max_iterations, geodesic_tol)
    attempts = []
    best = None
    for name, guess in _guesses(shape, o, i, s, warm_start, h, opts):
        if guess is None:
            continue
        ev, iters, ok, h0 = guess() if callable(guess) else _newton(shape, o, i, *guess, opts)
        attempts.append((name, iters, ok))
        if best is None or ev.error < best[0].error:
            best = (ev, iters, name, h0)
        if ok:
            valid = _valid(ev)
            status = Status.CONVERGED if valid else Status.INVALID_PATH
            diag = _diagnostics(ev, name, attempts, h0)
            return _path.to_result(shape, O, I, ev, status, iters, valid, diag, diag["geodesic_h"])
    ev, iters, name, h0 = best
    diag = _diagnostics(ev, name, attempts, h0)
    if raise_on_failure:
        raise ConvergenceError(f"Newton did not reach max|f| < {tol_newton:g} on {shape!r} "
                               f"(best {ev.error:.3g}; attempts {attempts})")
    return _path.to_result(shape, O, I, ev, Status.NEWTON_FAILED, iters, False, diag, diag["geodesic_h"])


def _diagnostics(ev, name, attempts, h0) -> dict:
    return {"method": "newton", "init": name, "attempts": attempts, "geodesic_steps": ev.info.get("steps", 0),
            "geodesic_h": ev.info.get("h", h0), "ambiguous_side": False}


def _valid(ev) -> bool:
    """A tangent-continuous path: D_P along T_P, D_Q along T_Q, and a non-negative geodesic."""
    return bool(ev.D_P @ ev.t > 0.0 and ev.D_Q @ ev.T_Q > 0.0 and ev.length >= 0.0)


def _guesses(shape, o, i, s, warm_start, h, opts):
    """Initial guesses (name, (P, t, length, h0)) in the order of the module docstring, lazily."""
    from .shapes import Cylinder, Sphere

    if warm_start is not None and warm_start.in_contact:
        P = shape._project_local(shape._to_local(warm_start.entry.xyz))
        t = _path.tangent_at(shape, P, warm_start.entry.tangent @ shape.rotation)
        yield "warm", (P, t, warm_start.geodesic_length, warm_start.warm.geodesic_h)
    elif warm_start is not None:
        yield "touchdown", _zero_length(shape, o, i, s) + (None,)
    if isinstance(shape, (Sphere, Cylinder)):
        side, _ = side_direction(shape, o, i, h, s)
        params = sphere_params if isinstance(shape, Sphere) else cylinder_params
        yield "closed_form", (*params(shape.radius, o, i, side), None)
    else:
        yield "continuation", _Continuation(shape, o, i, s, h, opts)


def _zero_length(shape, o, i, s):
    """A geodesic of length zero under the point o + s (i - o), heading along i - o."""
    P = shape._project_local(o + s * (i - o))
    return P, _path.tangent_at(shape, P, i - o), 0.0


def _newton(shape, o, i, P, t, length, h0, opts):
    """Damped Newton on the natural variations.  Returns (eval, iterations, converged, h0)."""
    tol_newton, max_iterations, geodesic_tol = opts
    scale = shape.length_scale
    ev = _path.evaluate(shape, o, i, P, t, length, geodesic_tol, h0)
    h0 = ev.info.get("h", h0)
    norm = float(ev.f @ ev.f)
    for it in range(max_iterations + 1):
        if ev.error < tol_newton:
            return ev, it, True, h0
        if it == max_iterations:
            break
        try:
            delta = np.linalg.solve(_path.jacobian(ev), -ev.f)
        except np.linalg.LinAlgError:
            break
        big = max(abs(delta[0]), abs(delta[1]), abs(delta[3])) / (0.5 * scale)
        big = max(big, abs(delta[2]) / 0.5)
        if big > 1.0:
            delta = delta / big
        step = 1.0
        for _ in range(6):
            cand = _path.update(shape, ev.P, ev.t, ev.length, step * delta)
            trial = _path.evaluate(shape, o, i, *cand, geodesic_tol, h0)
            tnorm = float(trial.f @ trial.f)
            if tnorm < norm or not math.isfinite(norm):
                break
            step *= 0.5
        if not math.isfinite(tnorm):
            break
        ev, norm = trial, tnorm
        h0 = ev.info.get("h", h0)
    return ev, max_iterations, False, h0


class _Continuation:
    """A deferred cold start by continuation: calling it runs :func:`_continuation`."""

    def __init__(self, *args):
        self.args = args

    def __call__(self):
        out = _continuation(*self.args)
        if out is None:
            shape, o, i, s = self.args[:4]
            return _newton(shape, o, i, *_zero_length(shape, o, i, s), None, self.args[-1])
        return out


def _continuation(shape, o, i, s, h, opts):
    """Cold start by continuation from touch-down (module docstring).  Returns a solved guess or None."""
    side, _ = side_direction(shape, o, i, h, s)
    scale = shape.length_scale

    def enters(lam):
        return shape._deepest_local(o + lam * side, i + lam * side)[1] < 0.0

    hi = scale
    while enters(hi):
        hi *= 2.0
        if hi > 1e6 * scale:
            return None
    lo = 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if enters(mid):
            lo = mid
        else:
            hi = mid
    lam = lo
    sl, _ = shape._deepest_local(o + lam * side, i + lam * side)
    P, t, length = _zero_length(shape, o + lam * side, i + lam * side, sl)
    h0 = None
    ev, iters, ok, h0 = _newton(shape, o + lam * side, i + lam * side, P, t, length, h0, opts)
    if not ok:
        return None
    step = lam / defaults.ANALYTIC_CONTINUATION_STEPS
    total = iters
    for _ in range(defaults.ANALYTIC_CONTINUATION_MAX_STEPS):
        if lam == 0.0:
            return ev, total, ok, h0
        nxt = max(0.0, lam - step)
        if nxt < 1e-12 * scale:
            nxt = 0.0
        trial, iters, ok, h1 = _newton(shape, o + nxt * side, i + nxt * side, ev.P, ev.t, ev.length, h0, opts)
        total += iters
        if ok and _valid(trial):
            ev, lam, h0 = trial, nxt, h1
            if iters <= 4:
                step *= 1.5
        else:
            step *= 0.5
    return None
