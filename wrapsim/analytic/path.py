"""One wrapping path on a shape from its geodesic parameters: residual, Jacobian, update, result.

The surface segment is the geodesic shot from the entry point P in the unit
direction t for the arc length ``length`` (Scholz et al. 2016 §3: a geodesic
is parametrized by its start point, direction and length).  Its end is the
exit point Q.  All of this module works in the shape's local frame.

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
from dataclasses import dataclass

import numpy as np

from ..result import ContactPoint, ContactSegment, Status, WrapResult
from . import geodesics


@dataclass
class PathEval:
    """A geodesic and its wrapping residual (local frame, see the module docstring)."""

    P: np.ndarray
    t: np.ndarray
    length: float
    Q: np.ndarray
    t_end: np.ndarray
    jacobi: tuple  # j1, j1', j2, j2' at the end
    n_P: np.ndarray
    S_P: np.ndarray
    n_Q: np.ndarray
    S_Q: np.ndarray
    D_P: np.ndarray
    D_Q: np.ndarray
    d_P: float
    d_Q: float
    f: np.ndarray
    info: dict

    @property
    def T_Q(self) -> np.ndarray:
        return -self.t_end

    @property
    def error(self) -> float:
        """max |f_i|."""
        return float(np.max(np.abs(self.f)))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (np.cross costs ~10 us of dispatch on this path)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def evaluate(shape, o: np.ndarray, i: np.ndarray, P: np.ndarray, t: np.ndarray, length: float,
             geodesic_tol: float, h0: float | None = None) -> PathEval:
    """Shoot the geodesic (P, t, length) and evaluate the residual f of eq. (2)."""
    Q, te, j1, dj1, j2, dj2, info = shape._shot(P.tolist(), t.tolist(), float(length), geodesic_tol, h0)
    Q = np.array(Q)
    n_P, S_P = shape._frame_local(P)
    n_Q, S_Q = shape._frame_local(Q)
    te = np.array(te)
    te = te - (te @ n_Q) * n_Q
    te /= math.sqrt(te @ te)
    vP = P - o
    vQ = Q - i
    d_P = math.sqrt(vP @ vP)
    d_Q = math.sqrt(vQ @ vQ)
    D_P = vP / d_P
    D_Q = vQ / d_Q
    B_P = _cross(t, n_P)
    T_Q = -te
    B_Q = _cross(T_Q, n_Q)
    f = np.array([D_P @ n_P, D_P @ B_P, D_Q @ n_Q, D_Q @ B_Q])
    return PathEval(P, t, float(length), Q, te, (j1, dj1, j2, dj2), n_P, S_P, n_Q, S_Q, D_P, D_Q, d_P, d_Q, f, info)


def _end_rows(T, N, S, D, d, dX, dtheta) -> np.ndarray:
    """(2, 4) derivatives of (D.N, D.B) at one end for the four variations (rows of dX, dtheta)."""
    B = _cross(T, N)
    dD = (dX - np.outer(dX @ D, D)) / d
    dN = dX @ S.T
    DT, DN = D @ T, D @ N
    rows = np.empty((2, 4))
    rows[0] = dD @ N + dN @ D
    # D . dB with dB = -dtheta T - (B . dN) N
    rows[1] = dD @ B - dtheta * DT - (dN @ B) * DN
    return rows


def jacobian(ev: PathEval) -> np.ndarray:
    """(4, 4) Jacobian of f with respect to the four natural variations (module docstring)."""
    j1, dj1, j2, dj2 = ev.jacobi
    t, n_P = ev.t, ev.n_P
    b = _cross(t, n_P)
    te, n_Q = ev.t_end, ev.n_Q
    b_end = _cross(te, n_Q)
    zero = np.zeros(3)
    J = np.empty((4, 4))
    J[0:2] = _end_rows(t, n_P, ev.S_P, ev.D_P, ev.d_P, np.array([t, b, zero, zero]), np.array([0.0, 0.0, 1.0, 0.0]))
    J[2:4] = _end_rows(-te, n_Q, ev.S_Q, ev.D_Q, ev.d_Q, np.array([te, j1 * b_end, j2 * b_end, te]),
                       np.array([0.0, dj1, dj2, 0.0]))
    return J


def update(shape, P: np.ndarray, t: np.ndarray, length: float, delta: np.ndarray):
    """Apply a step of the natural variations: new (P, t, length) on the surface."""
    n, _ = shape._frame_local(P)
    b = _cross(t, n)
    P_new = shape._project_local(P + delta[0] * t + delta[1] * b)
    t_new = t + delta[2] * b
    return P_new, tangent_at(shape, P_new, t_new), float(length + delta[3])


def tangent_at(shape, P: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The unit tangent at P closest to direction ``v`` (v minus its normal part, normalised)."""
    n, _ = shape._frame_local(P)
    w = v - (v @ n) * n
    return w / math.sqrt(w @ w)


@dataclass(frozen=True)
class ShapeWarmState:
    """What an analytic solve hands to the next step (``WrapResult.warm``).

    Attributes
    ----------
    shape_key : tuple
        The shape's kind and parameters; a warm start from another shape is refused.
    geodesic_h : float or None
        The geodesic integrator's last step size, the next shot's first step.
    """

    shape_key: tuple
    geodesic_h: float | None = None


def to_result(shape, O: np.ndarray, I: np.ndarray, ev: PathEval, status: Status, iterations: int,
              converged: bool, diagnostics: dict, geodesic_h: float | None = None) -> WrapResult:
    """World-frame :class:`~wrapsim.WrapResult` of the path ``ev``."""
    warm = ShapeWarmState(shape.key, geodesic_h)
    if not status.ok:
        return WrapResult(O, I, status, (), math.nan, ev.f, iterations, False,
                          failure=f"{status.value}: max |f| = {np.max(np.abs(ev.f)):.3g}",
                          diagnostics=diagnostics, warm=warm)
    R = shape.rotation
    entry = ContactPoint(shape._to_world(ev.P), R @ ev.n_P, R @ ev.t)
    exit_ = ContactPoint(shape._to_world(ev.Q), R @ ev.n_Q, R @ ev.T_Q)
    length = ev.d_P + ev.length + ev.d_Q
    return WrapResult(O, I, status, (ContactSegment(0, entry, exit_, ev.length),), length, ev.f, iterations,
                      converged, diagnostics=diagnostics, warm=warm)


def no_contact(shape, O: np.ndarray, I: np.ndarray, diagnostics: dict) -> WrapResult:
    """The straight segment O-I (status NO_CONTACT)."""
    L = float(np.linalg.norm(I - O))
    return WrapResult(O, I, Status.NO_CONTACT, (), L, np.zeros(0), 0, True, diagnostics=diagnostics,
                      warm=ShapeWarmState(shape.key))
