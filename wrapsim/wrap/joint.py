"""A chain of analytic shapes solved jointly by Newton on all contact points (the warm step).

The cable O -> shape 1 -> ... -> shape n -> I touches the shapes of a given
contact pattern (those the warm start touches).  Contact a (on shape k)
has the four geodesic parameters of :mod:`wrapsim.analytic.path`: entry P,
direction t, length; its residual is the paper's eq. (2),
``(D_P.N_P, D_P.B_P, D_Q.N_Q, D_Q.B_Q)``, with D_P pointing from the last
contact point before it (the previous contact's exit Q, or O) and D_Q from
the next one (the next contact's entry P, or I).  The 4m unknowns of m
contacts are solved together: the Jacobian is block tridiagonal,

* diagonal blocks: :func:`wrapsim.analytic.path.jacobian` (neighbours fixed);
* below the diagonal: rows (D_P.N_P, D_P.B_P) of contact a depend on the
  previous exit E = Q_{a-1} through ``dD_P = -(dE - (D_P.dE) D_P)/|P - E|``,
  so ``d(D_P.V) = -(V - (D_P.V) D_P)/|P - E| . dE`` (V = N_P, B_P), with dE
  the exit's first-order move under contact a-1's four natural variations
  (t_end, j1 b_end, j2 b_end, t_end: the Jacobi fields the shot computes);
* above the diagonal: rows (D_Q.N_Q, D_Q.B_Q) depend on the next entry
  P_{a+1} the same way, with its moves (t, b, 0, 0).

Newton is damped as on one shape (:func:`wrapsim.analytic.solver.newton`):
the step is scaled to at most ``cap`` x each shape's length scale (``cap``
radians in direction), halved until sum |f|^2 decreases, and stopped at the
round-off floor within the user's tolerance.  A solved chain is then
checked as the sweeps' verification would: every contact tangent-continuous
(D_P along T_P, D_Q along T_Q, length >= 0), the straight line between each
contact's neighbours still entering its shape (else the sweeps would lift it
off), every free segment clear of every shape (``MULTI_SHAPE_CLEAR_RTOL``),
geodesics at least their chords, the total at least |O - I|.  Anything else
-- a contact pattern that changes (touch-down, lift-off), no convergence --
is reported by a code and the caller falls back to the block Gauss-Seidel
sweeps of :mod:`wrapsim.wrap.multi`.

The per-shape evaluation (shot, residual, its 4 x 4 Jacobian, the update,
the world-frame summary) is the one in :mod:`wrapsim.analytic.path`; this
module adds only the coupling blocks, the joint solve and the chain checks.
"""

from __future__ import annotations

import math

import numpy as np

from .. import defaults
from ..analytic import path as _path
from ..analytic.implicit import cross, deepest, dot, project, scaled, tangent_at, value
from ..analytic.solver import local_point
from ..analytic.path import OUT_GEODESIC, OUT_H, OUT_LENGTH, OUT_P, OUT_SIZE, OUT_TP, OUT_VALID, evaluate, jacobian, summary, update
from ..compiled import kernel

#: :func:`joint_warm` codes.
SOLVED, FAILED, INVALID, CROSSES, LIFTS_OFF, ENDPOINT_INSIDE, TOO_SHORT = range(7)
#: What each code means, for diagnostics.
CODE_TEXT = ("solved", "joint Newton did not converge", "a contact folds back (not tangent-continuous)",
             "a free segment enters a shape (touch-down or another order)",
             "a contact's neighbours see each other past it (lift-off)", "an endpoint is inside a shape",
             "a geodesic shorter than its chord or a length below |O - I|")


# --- small vector helpers over (3,) arrays and 3-tuples --------------------------------------
@kernel
def _rotate_into(rotation, v, s, out):
    """out[:] = s R v."""
    for r in range(3):
        out[r] = s * (rotation[r, 0] * v[0] + rotation[r, 1] * v[1] + rotation[r, 2] * v[2])


@kernel
def _place_into(rotation, centre, v, out):
    """out[:] = R v + c."""
    for r in range(3):
        out[r] = rotation[r, 0] * v[0] + rotation[r, 1] * v[1] + rotation[r, 2] * v[2] + centre[r]


@kernel
def _pull(V, D, d):
    """-(V - (D.V) D)/d: the derivative of D.V with respect to the far end of D (module docstring)."""
    s = dot(D, V)
    return (-(V[0] - s * D[0]) / d, -(V[1] - s * D[1]) / d, -(V[2] - s * D[2]) / d)


@kernel
def _row3(a):
    return (a[0], a[1], a[2])


# --- the chain's residual and Jacobian -------------------------------------------------------
@kernel
def chain_evaluate(kinds, prms, scales, centres, rotations, idx, O, I, P, T, L, H, cfg,
                   F, Jd, gP, gQ, dPw, dQw, Pw, Qw, summ, Hout):
    """Evaluate every contact of the chain at the parameters (P, T, L) (local frames, (m, 3), (m, 3), (m,)).

    Fills the residual F (4m,), the diagonal blocks Jd (m, 4, 4), the
    coupling rows gP, gQ (m, 2, 3; world frame), the world moves of each
    entry dPw and exit dQw under the four variations (m, 3, 4), the world
    entry and exit points Pw, Qw (m, 3), each contact's summary ``summ``
    (m, OUT_SIZE) between its neighbours, and the integrators' next step
    sizes Hout (m,).  ``H`` holds the first step sizes (0: default).
    """
    m = idx.shape[0]
    for a in range(m):
        k = idx[a]
        _place_into(rotations[k], centres[k], P[a], Pw[a])
    before = O
    for a in range(m):
        k = idx[a]
        kind, prm, scale, c, R = kinds[k], prms[k], scales[k], centres[k], rotations[k]
        after = Pw[a + 1] if a + 1 < m else I
        o = local_point(R, c, before)
        i = local_point(R, c, after)
        ev = evaluate(kind, prm, scale, o, i, _row3(P[a]), _row3(T[a]), L[a], H[a], cfg)
        Hout[a] = ev.h if ev.h != 0.0 else H[a]
        for r in range(4):
            F[4 * a + r] = ev.f[r]
        Jd[a] = jacobian(ev)
        B_P = cross(ev.t, ev.n_P)
        _rotate_into(R, _pull(ev.n_P, ev.D_P, ev.d_P), 1.0, gP[a, 0])
        _rotate_into(R, _pull(B_P, ev.D_P, ev.d_P), 1.0, gP[a, 1])
        T_Q = scaled(ev.t_end, -1.0)
        B_Q = cross(T_Q, ev.n_Q)
        _rotate_into(R, _pull(ev.n_Q, ev.D_Q, ev.d_Q), 1.0, gQ[a, 0])
        _rotate_into(R, _pull(B_Q, ev.D_Q, ev.d_Q), 1.0, gQ[a, 1])
        b = cross(ev.t, ev.n_P)
        b_end = cross(ev.t_end, ev.n_Q)
        j1, _, j2, _ = ev.jacobi
        column = np.empty(3)
        moves_P = (ev.t, b, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        moves_Q = (ev.t_end, scaled(b_end, j1), scaled(b_end, j2), ev.t_end)
        for j in range(4):
            _rotate_into(R, moves_P[j], 1.0, column)
            dPw[a, :, j] = column
            _rotate_into(R, moves_Q[j], 1.0, column)
            dQw[a, :, j] = column
        _place_into(R, c, ev.Q, Qw[a])
        summary(ev, c, R, before, after, summ[a])
        before = Qw[a]


@kernel
def chain_jacobian(Jd, gP, gQ, dPw, dQw):
    """The (4m, 4m) block tridiagonal Jacobian of the chain (module docstring)."""
    m = Jd.shape[0]
    J = np.zeros((4 * m, 4 * m))
    for a in range(m):
        J[4 * a:4 * a + 4, 4 * a:4 * a + 4] = Jd[a]
        for r in range(2):
            for j in range(4):
                if a > 0:
                    J[4 * a + r, 4 * (a - 1) + j] = dot(gP[a, r], dQw[a - 1, :, j])
                if a + 1 < m:
                    J[4 * a + 2 + r, 4 * (a + 1) + j] = dot(gQ[a, r], dPw[a + 1, :, j])
    return J


@kernel
def _solve(J, b):
    """x with J x = b, Gaussian elimination with partial pivoting; (x, ok), ok False on a zero pivot."""
    n = b.shape[0]
    A = J.copy()
    x = b.copy()
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if A[p, c] == 0.0 or A[p, c] != A[p, c]:
            return x, False
        if p != c:
            for k in range(n):
                A[c, k], A[p, k] = A[p, k], A[c, k]
            x[c], x[p] = x[p], x[c]
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            if f != 0.0:
                for k in range(c, n):
                    A[r, k] -= f * A[c, k]
                x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        s = x[c]
        for k in range(c + 1, n):
            s -= A[c, k] * x[k]
        x[c] = s / A[c, c]
    return x, True


@kernel
def _max_abs(F):
    m = 0.0
    for v in F:
        a = abs(v)
        if a > m or a != a:
            m = a
    return m


@kernel
def _sum_squares(F):
    s = 0.0
    for v in F:
        s += v * v
    return s


# --- the warm step ---------------------------------------------------------------------------
@kernel
def joint_warm(kinds, prms, scales, centres, rotations, O, I, contact, previous, inside, clear, rtol,
               tol, accept, roundoff, max_iterations, cap, halvings, cfg, out):
    """The chain's warm step: joint Newton from the contacts of ``previous`` (module docstring).

    ``contact`` (n,) marks the shapes in contact; ``previous`` (n, OUT_SIZE)
    holds their warm starts' summaries (rows of shapes without contact are
    not read).  Returns ``(code, iterations, max |f|, length)``; on SOLVED
    ``out`` (n, OUT_SIZE) holds each contacting shape's summary between its
    neighbours.  ``inside``, ``clear`` (n,) are the shapes' inside and clearance limits, ``rtol`` the
    verification's relative slack (``VERIFY_RTOL``); the Newton settings are
    :func:`wrapsim.analytic.solver.newton`'s.
    """
    n = kinds.shape[0]
    for k in range(n):
        if (value(kinds[k], prms[k], local_point(rotations[k], centres[k], O)) < inside[k]
                or value(kinds[k], prms[k], local_point(rotations[k], centres[k], I)) < inside[k]):
            return ENDPOINT_INSIDE, 0, math.inf, math.nan
    m = 0
    for k in range(n):
        if contact[k]:
            m += 1
    idx = np.empty(m, dtype=np.int64)
    a = 0
    for k in range(n):
        if contact[k]:
            idx[a] = k
            a += 1
    P = np.empty((m, 3))
    T = np.empty((m, 3))
    L = np.empty(m)
    H = np.empty(m)
    for a in range(m):
        k = idx[a]
        R, c = rotations[k], centres[k]
        p = project(kinds[k], prms[k], scales[k], local_point(R, c, previous[k, OUT_P:OUT_P + 3]), cfg[3], cfg[4])
        t = tangent_at(kinds[k], prms[k], p, local_point(R, np.zeros(3), previous[k, OUT_TP:OUT_TP + 3]))
        for r in range(3):
            P[a, r] = p[r]
            T[a, r] = t[r]
        L[a] = previous[k, OUT_GEODESIC]
        H[a] = previous[k, OUT_H]
    # two sets of evaluation buffers: the accepted point and the line search's trial
    F, Ft = np.empty(4 * m), np.empty(4 * m)
    Jd, Jdt = np.empty((m, 4, 4)), np.empty((m, 4, 4))
    gP, gPt = np.empty((m, 2, 3)), np.empty((m, 2, 3))
    gQ, gQt = np.empty((m, 2, 3)), np.empty((m, 2, 3))
    dPw, dPwt = np.empty((m, 3, 4)), np.empty((m, 3, 4))
    dQw, dQwt = np.empty((m, 3, 4)), np.empty((m, 3, 4))
    Pw, Pwt = np.empty((m, 3)), np.empty((m, 3))
    Qw, Qwt = np.empty((m, 3)), np.empty((m, 3))
    summ, summt = np.empty((m, OUT_SIZE)), np.empty((m, OUT_SIZE))
    Hn, Hnt = np.empty(m), np.empty(m)
    Pt, Tt, Lt = np.empty((m, 3)), np.empty((m, 3)), np.empty(m)
    chain_evaluate(kinds, prms, scales, centres, rotations, idx, O, I, P, T, L, H, cfg,
                   F, Jd, gP, gQ, dPw, dQw, Pw, Qw, summ, Hn)
    H[:] = Hn
    norm = _sum_squares(F)
    converged = False
    iterations = max_iterations
    for it in range(max_iterations + 1):
        if _max_abs(F) < tol:
            converged, iterations = True, it
            break
        if it == max_iterations:
            break
        J = chain_jacobian(Jd, gP, gQ, dPw, dQw)
        delta, ok = _solve(J, -F)
        if not ok:
            iterations = it
            break
        big = 0.0
        for a in range(m):
            s = scales[idx[a]]
            big = max(big, abs(delta[4 * a]) / (cap * s), abs(delta[4 * a + 1]) / (cap * s),
                      abs(delta[4 * a + 3]) / (cap * s), abs(delta[4 * a + 2]) / cap)
        if big > 1.0:
            delta /= big
        step = 1.0
        tnorm = math.inf
        decreased = False
        for _ in range(halvings):
            for a in range(m):
                k = idx[a]
                d = (step * delta[4 * a], step * delta[4 * a + 1], step * delta[4 * a + 2], step * delta[4 * a + 3])
                pn, tn, ln = update(kinds[k], prms[k], scales[k], _row3(P[a]), _row3(T[a]), L[a], d, cfg)
                for r in range(3):
                    Pt[a, r] = pn[r]
                    Tt[a, r] = tn[r]
                Lt[a] = ln
            chain_evaluate(kinds, prms, scales, centres, rotations, idx, O, I, Pt, Tt, Lt, H, cfg,
                           Ft, Jdt, gPt, gQt, dPwt, dQwt, Pwt, Qwt, summt, Hnt)
            tnorm = _sum_squares(Ft)
            if tnorm < norm or not math.isfinite(norm):
                decreased = True
                break
            step *= 0.5
        if not decreased and _max_abs(F) < accept:
            converged, iterations = True, it  # at the round-off floor, within the user's tolerance
            break
        if not math.isfinite(tnorm):
            iterations = it
            break
        slow = tnorm > roundoff * norm
        # accept the trial: swap the buffers
        P, Pt = Pt, P
        T, Tt = Tt, T
        L, Lt = Lt, L
        F, Ft = Ft, F
        Jd, Jdt = Jdt, Jd
        gP, gPt = gPt, gP
        gQ, gQt = gQt, gQ
        dPw, dPwt = dPwt, dPw
        dQw, dQwt = dQwt, dQw
        Pw, Pwt = Pwt, Pw
        Qw, Qwt = Qwt, Qw
        summ, summt = summt, summ
        H[:] = Hnt
        norm = tnorm
        if slow and _max_abs(F) < accept:
            converged, iterations = True, it + 1  # no longer quadratic: round-off, within the user's tolerance
            break
    error = _max_abs(F)
    if not converged:
        if error < accept:
            converged = True
        else:
            return FAILED, iterations, error, math.nan
    for a in range(m):
        out[idx[a], :] = summ[a]
        if not summ[a, OUT_VALID] > 0.0:
            return INVALID, iterations, error, math.nan
    # the chain's checks: each contact's neighbours still see each other through its shape, free segments
    # clear of every shape, geodesics at least their chords, the total at least |O - I|
    total = 0.0
    for a in range(m + 1):
        A = O if a == 0 else Qw[a - 1]
        B = I if a == m else Pw[a]
        dx, dy, dz = B[0] - A[0], B[1] - A[1], B[2] - A[2]
        total += math.sqrt(dx * dx + dy * dy + dz * dz)
        for k in range(n):
            _, v = deepest(kinds[k], prms[k], local_point(rotations[k], centres[k], A), local_point(rotations[k], centres[k], B))
            if v < -clear[k]:
                return CROSSES, iterations, error, math.nan
    for a in range(m):
        k = idx[a]
        A = O if a == 0 else Qw[a - 1]
        B = I if a == m - 1 else Pw[a + 1]
        _, v = deepest(kinds[k], prms[k], local_point(rotations[k], centres[k], A), local_point(rotations[k], centres[k], B))
        if v >= 0.0:
            return LIFTS_OFF, iterations, error, math.nan
        dx, dy, dz = Qw[a, 0] - Pw[a, 0], Qw[a, 1] - Pw[a, 1], Qw[a, 2] - Pw[a, 2]
        if not L[a] >= math.sqrt(dx * dx + dy * dy + dz * dz) * (1.0 - rtol):
            return TOO_SHORT, iterations, error, math.nan
        total += L[a]
    dx, dy, dz = I[0] - O[0], I[1] - O[1], I[2] - O[2]
    if total < math.sqrt(dx * dx + dy * dy + dz * dz) * (1.0 - rtol):
        return TOO_SHORT, iterations, error, math.nan
    return SOLVED, iterations, error, total


# --- Python faces ------------------------------------------------------------------------------
class ChainArrays:
    """The shapes of a chain as the kernels take them: kinds, padded parameters, scales, centres, rotations,
    and the per-shape inside / clearance limits."""

    __slots__ = ("kinds", "prms", "scales", "centres", "rotations", "inside", "clear", "closed_form")

    def __init__(self, shapes):
        n = len(shapes)
        width = max(len(s._prm) for s in shapes)
        self.kinds = np.array([s._kind for s in shapes], dtype=np.int64)
        self.prms = np.zeros((n, width))
        for k, s in enumerate(shapes):
            self.prms[k, :len(s._prm)] = s._prm
        self.scales = np.array([s.length_scale for s in shapes], dtype=np.float64)
        self.centres = np.ascontiguousarray([s.centre for s in shapes], dtype=np.float64)
        self.rotations = np.ascontiguousarray([s.rotation for s in shapes], dtype=np.float64)
        self.inside = np.array([_path.inside_limit(s) for s in shapes], dtype=np.float64)
        self.clear = np.array([defaults.MULTI_SHAPE_CLEAR_RTOL * (s.length_scale if s._value_is_distance else 1.0)
                               for s in shapes], dtype=np.float64)
        self.closed_form = all(s._closed_form_geodesics for s in shapes)


_ARRAYS: dict = {}


def chain_arrays(shapes, key) -> ChainArrays:
    """:class:`ChainArrays` of ``shapes``, kept per ``key`` (the obstacles' keys) for the warm steps."""
    got = _ARRAYS.get(key)
    if got is None:
        if len(_ARRAYS) > defaults.JOINT_CACHE_SIZE:
            _ARRAYS.clear()
        got = _ARRAYS[key] = ChainArrays(shapes)
    return got


def evaluate_chain(shapes, O, I, P, T, L, geodesic_tol: float | None = None):
    """The chain's residual (4m,) and Jacobian (4m, 4m) with every shape of ``shapes`` in contact, at the
    local parameters P, T (m, 3) and L (m,) (for tests and diagnosis; ``geodesic_tol`` as in
    :func:`wrapsim.analytic.path.settings`)."""
    arrays = ChainArrays(shapes)
    m = len(shapes)
    P, T, L = (np.ascontiguousarray(x, dtype=np.float64) for x in (P, T, L))
    bufs = [np.empty(4 * m), np.empty((m, 4, 4)), np.empty((m, 2, 3)), np.empty((m, 2, 3)), np.empty((m, 3, 4)),
            np.empty((m, 3, 4)), np.empty((m, 3)), np.empty((m, 3)), np.empty((m, OUT_SIZE)), np.empty(m)]
    chain_evaluate(arrays.kinds, arrays.prms, arrays.scales, arrays.centres, arrays.rotations,
                   np.arange(m, dtype=np.int64), np.asarray(O, float), np.asarray(I, float), P, T, L, np.zeros(m),
                   _path.settings(geodesic_tol), *bufs)
    return bufs[0], chain_jacobian(bufs[1], bufs[2], bufs[3], bufs[4], bufs[5])
