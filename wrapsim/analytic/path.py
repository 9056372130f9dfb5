"""One wrapping path on a shape from its geodesic parameters: residual, Jacobian, update, result.

The surface segment is the geodesic shot from the entry point P in the unit
direction t for the arc length ``length`` (Scholz et al. 2016 §3: a geodesic
is parametrized by its start point, direction and length).  Its end is the
exit point Q.  The kernels of this module work in the shape's local frame on
3-tuples (:mod:`wrapsim.analytic.implicit`).

The residual is the paper's eq. (2) with the trihedra of §2.1: at P,
``T_P = t``; at Q, ``T_Q = -t_end`` (pointing back to P); ``B = T x N``;
``D_P = (P - O)/|P - O|`` and ``D_Q = (Q - I)/|Q - I|``.

Its Jacobian comes from the four natural geodesic variations (Scholz et al.
2016 §3.3), each a change of the parameters with known first-order effect on
both ends: a position change dX in the tangent plane and a turn dtheta of the
forward tangent about the normal (``dt_fwd . b_fwd``):

====================  ==================  ==========================
variation             at P (dP, dtheta)   at Q (dQ, dtheta)
====================  ==================  ==========================
1 slide along t       (t, 0)              (t_end, 0)
2 shift along b       (b, 0)              (j1(l) b_end, j1'(l))
3 turn the start      (0, 1)              (j2(l) b_end, j2'(l))
4 lengthen            (0, 0)              (t_end, 0)
====================  ==================  ==========================

with ``b = t x n`` and the Jacobi fields j1, j2 of
:mod:`wrapsim.analytic.geodesics`.  At an end with trihedron (T, N, B) and
shape operator S, ``dN = S dX``, ``dB = -dtheta T - (B . dN) N`` and
``dD = (dX - D (D . dX)) / |X - E|``, so ``d(D.N) = dD.N + D.dN`` and
``d(D.B) = dD.B + D.dB``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .. import checks, defaults
from ..compiled import kernel
from ..errors import InputError
from ..result import ContactPoint, ContactSegment, Status, WrapResult
from .geodesics import shot
from .implicit import axpy, cross, divided, dot, frame, matvec, normal, norm, project, scaled, sub, tangent_at


class PathEval(NamedTuple):
    """A geodesic and its wrapping residual (local frame, see the module docstring).

    Vectors are 3-tuples, shape operators row-major 9-tuples.
    """

    P: tuple
    t: tuple
    length: float
    Q: tuple
    #: Forward unit tangent at Q (T_Q = -t_end).
    t_end: tuple
    #: j1, j1', j2, j2' at the end.
    jacobi: tuple
    n_P: tuple
    S_P: tuple
    n_Q: tuple
    S_Q: tuple
    D_P: tuple
    D_Q: tuple
    d_P: float
    d_Q: float
    #: The residual of eq. (2), (D_P.N_P, D_P.B_P, D_Q.N_Q, D_Q.B_Q).
    f: tuple
    #: Integrator steps of the shot and its next step size (0.0: closed form).
    steps: int
    h: float

    @property
    def error(self) -> float:
        """max |f_i|."""
        return _max_abs(self.f)


def settings(geodesic_tol: float | None = None) -> tuple:
    """The numeric settings the kernels take, read from :mod:`wrapsim.defaults` now.

    ``(geodesic_tol, first_step, max_steps, projection_rtol, projection_max_iterations)``.
    """
    return (defaults.ANALYTIC_GEODESIC_TOL if geodesic_tol is None else float(geodesic_tol),
            float(defaults.ANALYTIC_GEODESIC_FIRST_STEP), int(defaults.ANALYTIC_GEODESIC_MAX_STEPS),
            float(defaults.ANALYTIC_PROJECTION_RTOL), int(defaults.ANALYTIC_PROJECTION_MAX_ITERATIONS))


@kernel
def _max_abs(f):
    m = abs(f[0])
    for k in range(1, 4):
        a = abs(f[k])
        if a > m or a != a:
            m = a
    return m


@kernel
def evaluate(kind, prm, scale, o, i, P, t, length, h0, cfg):
    """Shoot the geodesic (P, t, length) and evaluate the residual f of eq. (2): a :class:`PathEval`.

    ``h0`` is the integrator's first step (0: default); ``cfg`` is :func:`settings`.
    A shot the integrator gave up on has a NaN residual.
    """
    s = shot(kind, prm, scale, P, t, length, cfg[0], h0, cfg[1], cfg[2])
    Q = s.Q
    n_P, S_P = frame(kind, prm, P)
    n_Q, S_Q = frame(kind, prm, Q)
    te = axpy(-dot(s.t_end, n_Q), n_Q, s.t_end)
    te = divided(te, norm(te))
    vP = sub(P, o)
    vQ = sub(Q, i)
    d_P = norm(vP)
    d_Q = norm(vQ)
    D_P = divided(vP, d_P)
    D_Q = divided(vQ, d_Q)
    B_P = cross(t, n_P)
    T_Q = scaled(te, -1.0)
    B_Q = cross(T_Q, n_Q)
    f = (dot(D_P, n_P), dot(D_P, B_P), dot(D_Q, n_Q), dot(D_Q, B_Q))
    return PathEval(P, t, length, Q, te, (s.j1, s.dj1, s.j2, s.dj2), n_P, S_P, n_Q, S_Q, D_P, D_Q, d_P, d_Q,
                    f, s.steps, s.h)


@kernel
def _end_rows(J, row, T, N, S, D, d, dX, dtheta):
    """Rows ``row``, ``row + 1`` of J: derivatives of (D.N, D.B) at one end for the four variations."""
    B = cross(T, N)
    DT, DN = dot(D, T), dot(D, N)
    for k in range(4):
        X = dX[k]
        dD = divided(axpy(-dot(X, D), D, X), d)
        dN = matvec(S, X)
        J[row, k] = dot(dD, N) + dot(dN, D)
        # D . dB with dB = -dtheta T - (B . dN) N
        J[row + 1, k] = dot(dD, B) - dtheta[k] * DT - dot(dN, B) * DN


@kernel
def jacobian(ev):
    """(4, 4) Jacobian of f with respect to the four natural variations (module docstring)."""
    j1, dj1, j2, dj2 = ev.jacobi
    b = cross(ev.t, ev.n_P)
    te = ev.t_end
    b_end = cross(te, ev.n_Q)
    zero = (0.0, 0.0, 0.0)
    J = np.empty((4, 4))
    _end_rows(J, 0, ev.t, ev.n_P, ev.S_P, ev.D_P, ev.d_P, (ev.t, b, zero, zero), (0.0, 0.0, 1.0, 0.0))
    _end_rows(J, 2, scaled(te, -1.0), ev.n_Q, ev.S_Q, ev.D_Q, ev.d_Q,
              (te, scaled(b_end, j1), scaled(b_end, j2), te), (0.0, dj1, dj2, 0.0))
    return J


@kernel
def update(kind, prm, scale, P, t, length, delta, cfg):
    """Apply a step ``delta`` (4,) of the natural variations: new (P, t, length) on the surface."""
    n = normal(kind, prm, P)
    b = cross(t, n)
    moved = axpy(delta[1], b, axpy(delta[0], t, P))
    P_new = project(kind, prm, scale, moved, cfg[3], cfg[4])
    t_new = axpy(delta[2], b, t)
    return P_new, tangent_at(kind, prm, P_new, t_new), length + delta[3]


# --- world-frame summary of a path, the one thing results are built from -------------------
#: Layout of :func:`summary`'s output: world-frame entry point, normal and tangent, exit point,
#: normal and tangent (3 each), the residual (4), scalars, and the unit directions e_O (from O
#: to the entry) and e_I (from the exit to I) of the rate formula (3 each).
OUT_P, OUT_NP, OUT_TP, OUT_Q, OUT_NQ, OUT_TQ, OUT_F = 0, 3, 6, 9, 12, 15, 18
OUT_GEODESIC, OUT_LENGTH, OUT_ERROR, OUT_H, OUT_STEPS, OUT_VALID = 22, 23, 24, 25, 26, 27
OUT_EO, OUT_EI = 28, 31
OUT_SIZE = 34


@kernel
def _to_world(R, c, v, out, at):
    for r in range(3):
        out[at + r] = R[r, 0] * v[0] + R[r, 1] * v[1] + R[r, 2] * v[2] + c[r]


@kernel
def _unit_between(out, a, b_array, b, at):
    """out[at:at+3] = unit vector from out[a:a+3] to b_array[b:b+3] (zero when they coincide)."""
    v0, v1, v2 = b_array[b] - out[a], b_array[b + 1] - out[a + 1], b_array[b + 2] - out[a + 2]
    n = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if n > 0.0:
        out[at], out[at + 1], out[at + 2] = v0 / n, v1 / n, v2 / n
    else:
        out[at], out[at + 1], out[at + 2] = 0.0, 0.0, 0.0


@kernel
def summary(ev, centre, rotation, O, I, out):
    """Write the world-frame summary of ``ev`` into ``out`` (:data:`OUT_SIZE`,); ``O``, ``I`` world
    endpoints.  Returns whether the path is tangent-continuous (D_P along T_P, D_Q along T_Q,
    geodesic length >= 0)."""
    zero = np.zeros(3)
    T_Q = scaled(ev.t_end, -1.0)
    _to_world(rotation, centre, ev.P, out, OUT_P)
    _to_world(rotation, zero, ev.n_P, out, OUT_NP)
    _to_world(rotation, zero, ev.t, out, OUT_TP)
    _to_world(rotation, centre, ev.Q, out, OUT_Q)
    _to_world(rotation, zero, ev.n_Q, out, OUT_NQ)
    _to_world(rotation, zero, T_Q, out, OUT_TQ)
    for k in range(4):
        out[OUT_F + k] = ev.f[k]
    out[OUT_GEODESIC] = ev.length
    out[OUT_LENGTH] = ev.d_P + ev.length + ev.d_Q
    out[OUT_ERROR] = _max_abs(ev.f)
    out[OUT_H] = ev.h
    out[OUT_STEPS] = ev.steps
    valid = dot(ev.D_P, ev.t) > 0.0 and dot(ev.D_Q, T_Q) > 0.0 and ev.length >= 0.0
    out[OUT_VALID] = 1.0 if valid else 0.0
    # e_O = (P - O)/|P - O| and e_I = (I - Q)/|I - Q|, as WrapResult.directions computes them
    for r in range(3):
        out[OUT_EO + r] = O[r]
    _unit_between(out, OUT_EO, out, OUT_P, OUT_EO)
    _unit_between(out, OUT_Q, I, 0, OUT_EI)
    return valid


# --- Python faces of the kernels, for the rare paths and for tests ----------------------------
def _tup(v) -> tuple:
    return (float(v[0]), float(v[1]), float(v[2]))


def evaluate_at(shape, o, i, P, t, length: float, geodesic_tol: float | None = None,
                h0: float | None = None) -> PathEval:
    """:func:`evaluate` on local arrays or tuples (``h0`` None: the default first step)."""
    return evaluate(shape._kind, shape._prm, shape.length_scale, _tup(o), _tup(i), _tup(P), _tup(t), float(length),
                    0.0 if h0 is None else float(h0), settings(geodesic_tol))


def update_at(shape, P, t, length: float, delta) -> tuple:
    """:func:`update` on local arrays or tuples: new (P, t, length)."""
    d = np.asarray(delta, dtype=np.float64)
    return update(shape._kind, shape._prm, shape.length_scale, _tup(P), _tup(t), float(length),
                  (float(d[0]), float(d[1]), float(d[2]), float(d[3])), settings())


def tangent(shape, P, v) -> np.ndarray:
    """The unit tangent at local point P closest to the local direction v, as an array."""
    return np.array(tangent_at(shape._kind, shape._prm, _tup(P), _tup(v)))


def check_endpoints(shape, origin, insertion):
    """Coerce O and I; raise InputError when one is inside the shape or they coincide.

    Returns
    -------
    O, I : (3,) float
        World frame.
    o, i : (3,) float
        Local frame.
    """
    O = checks.endpoint("origin", origin)
    I = checks.endpoint("insertion", insertion)
    o, i = shape._to_local(O), shape._to_local(I)
    for name, x, xl in (("origin", O, o), ("insertion", I, i)):
        if float(shape._value_local(xl[None])[0]) < inside_limit(shape):
            raise InputError(f"{name} must be outside the shape; got {x.tolist()}, which is inside or on {shape!r}")
    if np.array_equal(O, I):
        raise InputError(f"origin and insertion must differ; got both {O.tolist()}")
    return O, I, o, i


def inside_limit(shape) -> float:
    """A point is inside or on the shape when the implicit value is below this (``ANALYTIC_INSIDE_RTOL``,
    in the value's unit): an endpoint on the surface leaves its free segment without a direction."""
    return defaults.ANALYTIC_INSIDE_RTOL * (shape.length_scale if shape._value_is_distance else 1.0)


@dataclass(frozen=True)
class ShapeWarmState:
    """What an analytic solve hands to the next step (``WrapResult.warm``).

    Attributes
    ----------
    shape_key : tuple
        The shape's kind and parameters; a warm start from another shape is refused.
    geodesic_h : float or None
        The geodesic integrator's last step size, the next shot's first step.
    path : (OUT_SIZE,) float or None
        The path's world-frame :func:`summary` (read-only; the result's
        contact points are views of it), which the next warm step reads
        directly; None without contact.
    """

    shape_key: tuple
    geodesic_h: float | None = None
    path: np.ndarray | None = field(default=None, repr=False, compare=False)

    @classmethod
    def _of(cls, shape_key: tuple, geodesic_h: float | None, path: np.ndarray) -> "ShapeWarmState":
        """The constructor without the frozen dataclass's per-field ``object.__setattr__`` (warm path)."""
        obj = object.__new__(cls)
        obj.__dict__.update(shape_key=shape_key, geodesic_h=geodesic_h, path=path)
        return obj


def to_result(shape, O: np.ndarray, I: np.ndarray, out: np.ndarray, status: Status, iterations: int,
              converged: bool, diagnostics: dict, geodesic_h: float | None = None) -> WrapResult:
    """World-frame :class:`~wrapsim.WrapResult` from a :func:`summary` ``out``, which it takes over
    (made read-only: the result's arrays are views of it).  ``O`` and ``I`` are fresh arrays it
    takes over too."""
    if not status.ok:
        warm = ShapeWarmState(shape.key, geodesic_h)
        return WrapResult(O, I, status, (), math.nan, out[OUT_F:OUT_F + 4], iterations, False,
                          failure=f"{status.value}: max |f| = {out[OUT_ERROR]:.3g}",
                          diagnostics=diagnostics, warm=warm)
    # the warm path's result: no copies, no checks (the kernel made every value)
    out.setflags(write=False)
    warm = ShapeWarmState._of(shape.key, geodesic_h, out)
    O.setflags(write=False)
    I.setflags(write=False)
    entry = ContactPoint._unchecked(out[OUT_P:OUT_P + 3], out[OUT_NP:OUT_NP + 3], out[OUT_TP:OUT_TP + 3])
    exit_ = ContactPoint._unchecked(out[OUT_Q:OUT_Q + 3], out[OUT_NQ:OUT_NQ + 3], out[OUT_TQ:OUT_TQ + 3])
    return WrapResult._unchecked(O, I, status, (ContactSegment._unchecked(0, entry, exit_, float(out[OUT_GEODESIC])),),
                                 float(out[OUT_LENGTH]), out[OUT_F:OUT_F + 4], iterations, bool(converged),
                                 diagnostics, warm, (out[OUT_EO:OUT_EO + 3], out[OUT_EI:OUT_EI + 3]))


def no_contact(shape, O: np.ndarray, I: np.ndarray, diagnostics: dict) -> WrapResult:
    """The straight segment O-I (status NO_CONTACT)."""
    L = float(np.linalg.norm(I - O))
    return WrapResult(O, I, Status.NO_CONTACT, (), L, np.zeros(0), 0, True, diagnostics=diagnostics,
                      warm=ShapeWarmState(shape.key))
