"""The discrete contact model of one contact segment on a triangle mesh: the residual
f(P, Q) of paper eq. (2), its exact Jacobian and the geodesic length.

At a surface point X (P or Q) with barycentric coordinates beta in its face:

- the normal is the interpolated vertex normal, N = normalize(sum beta_k n_k) (eq. 4);
- the geodesic tangent towards the other point Y is the interpolated vertex
  tangent field of Y's distance field, T = normalize(sum beta_k tau_k) with
  tau_k = -normalize(grad phi_Y at corner k), made orthogonal to N;
- B = T x N, D = (X - E)/|X - E| with E the endpoint (O for P, I for Q);
- the residual is (D.N, D.B) at P followed by (D.N, D.B) at Q.

phi_Y is the distance field from the point Y, the barycentric blend of the
distance rows of Y's corners (precomputed, see
:class:`~wrapsim.geometry.distance_table.DistanceTable`).

Geodesic length.  The distance between P and Q is the symmetrized blend of
the distance rows, (phi_P(Q) + phi_Q(P)) / 2, interpolated at each end with a
gradient correction: ``sum_k beta_k (phi_k + g_k . (x - x_k) / 2)``, g_k the
vertex gradients that also give the tangents.  Plain barycentric
interpolation (the paper's eq. 4, kept as ``linear_length``) is exact only
for linear fields and its slope inside a face is the chord slope between
corners, which disagrees with the interpolated tangents; the corrected
interpolant is exact for quadratic fields and its slope follows the
interpolated gradients, so the length's rate matches the analytic
first-variation rate of Scholz et al. (2016) far more closely (docs/results.md).
The solver option names it ``length_interpolation="gradient"`` (``"hermite"``
is accepted as an alias, its old name).

Short geodesics.  Within a couple of edges of its source a distance field's
gradient means little (the heat method smooths the cone at the source), so
when P and Q come closer than ``SHORT_GEODESIC`` mean edge lengths the
tangent is blended with the chord direction ``(Y - X)/|Y - X|`` (exact in the
limit, where the geodesic is a straight segment on one face), and the
geodesic length with the chord length, with a C1 smoothstep weight of the
heat distance.  Lift-off, where the geodesic shrinks to nothing, stays defined.

Jacobian.  Each point moves in its face plane along the projections of its T
and B (the local parametrization (u, v) of eq. 3).  Every entry is computed
by forward differentiation of the formulas above: eqs. (5)-(12) for the
entries the paper derives, and the same rules for the entries it takes as
zero (eq. 14, exactly zero only in the continuous limit) or estimates by
finite differences (d f4 / d v_P and d f2 / d v_Q): moving P changes P's
barycentric weights of phi_P, hence the tangent field at Q, and that
derivative is linear algebra on the distance rows (the residual's stencil
pass keeps each row's vertex gradients apart, so it is a 3-term sum of
those).  So the Jacobian is the exact derivative of the discrete residual,
which is what gives Newton its quadratic convergence; tests check it against
full finite differences.  The kernel makes it only when asked
(``jacobian_from``: when |f| is at least that); the terms that depend on the
endpoints alone can be made again for other endpoints (:func:`contact_ends`).

Implementation.  :func:`contact_kernel` (numba, :mod:`wrapsim.compiled`) is the
residual, the frames, the lengths and the Jacobian, over plain arrays that
:class:`ContactModel` prepares once per surface: vertices, faces, vertex and
face normals, the barycentric inverse maps, the vertex-gradient operator in
CSR form (its rows 3 v + c are the tangent stencils: component c of the
gradient at vertex v of any per-vertex field) and distance rows with a map
from vertex to row: the distance table's float32 matrix (row v is vertex v's),
or, in row-cache mode, the rows fetched for the faces at hand.
:meth:`ContactModel.jacobian` of an evaluation made without the Jacobian runs
the kernel again on the same input (the residual part costs about as much as
keeping its intermediates would).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .. import defaults
from ..compiled import frozen, kernel
from ..mesh.surface import Surface
from .walker import SurfaceWalker

# Layout of the kernel's input vector: barycentric coordinates of P and Q, then the endpoints E_P, E_Q.
IN_BARY, IN_ENDS, IN_SIZE = 0, 6, 12
# Layout of its output vector: f (4,), J (4, 4) row-major, per side s (at OUT_SIDES + 21 s) the
# 3-vectors x, N, T, B, D, Zu, Zv, then the two lengths, the heat weight and whether J was computed (1 or 0).
OUT_F, OUT_J, OUT_SIDES = 0, 4, 20
OUT_LENGTH, OUT_LINEAR, OUT_WEIGHT, OUT_HAS_J, OUT_SIZE = 62, 63, 64, 65, 66
# Size of the kernel's work array: 191 values for the residual, 202 more for the Jacobian (checked at its end).
_WORK_SIZE = 393
#: ``jacobian_from`` of :func:`contact_kernel`: the Jacobian always, or never.
ALWAYS, NEVER = 0.0, np.inf


@kernel
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@kernel
def _cross_into(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@kernel
def _unit_derivative(v, dv, out):
    """Derivatives out (k, 3) of v/|v| along the k derivatives dv (k, 3) of v (eq. 8)."""
    n = np.sqrt(_dot(v, v))
    u = v / n
    for d in range(dv.shape[0]):
        a = _dot(dv[d], u)
        for c in range(3):
            out[d, c] = (dv[d, c] - a * u[c]) / n


@kernel
def _stencil_gradient(gv_ptr, gv_idx, gv_val, dist, base, rows, weights, vertex, c, per_row, s, i):
    """Component c of the vertex gradient at ``vertex`` of the field sum_j weights[j] dist[rows[j]]:
    the vertex-gradient operator's row 3 vertex + c applied to the blended distance rows (columns are
    vertex indices less ``base``).  Adds the gradient of each row alone to ``per_row[s, i, c, j]``:
    the blend's derivative along any change of the weights is then a 3-term sum of those."""
    r = 3 * vertex + c
    acc = 0.0
    for e in range(gv_ptr[r], gv_ptr[r + 1]):
        col = gv_idx[e] - base
        d0, d1, d2 = np.float64(dist[rows[0], col]), np.float64(dist[rows[1], col]), np.float64(dist[rows[2], col])
        acc += gv_val[e] * (weights[0] * d0 + weights[1] * d1 + weights[2] * d2)
        per_row[s, i, c, 0] += gv_val[e] * d0
        per_row[s, i, c, 1] += gv_val[e] * d1
        per_row[s, i, c, 2] += gv_val[e] * d2
    return acc


@kernel(inline="always")
def _endpoint_terms(inputs, out):
    """The values of an evaluation that depend on the endpoints: D (into the sides) and the
    residual, from the sides' x, N and B already in ``out`` and the endpoints of ``inputs``."""
    for s in range(2):
        at = OUT_SIDES + 21 * s
        r0 = out[at] - inputs[IN_ENDS + 3 * s]
        r1 = out[at + 1] - inputs[IN_ENDS + 3 * s + 1]
        r2 = out[at + 2] - inputs[IN_ENDS + 3 * s + 2]
        d = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        D0, D1, D2 = r0 / d, r1 / d, r2 / d
        out[at + 12], out[at + 13], out[at + 14] = D0, D1, D2
        out[OUT_F + 2 * s] = D0 * out[at + 3] + D1 * out[at + 4] + D2 * out[at + 5]  # D.N
        out[OUT_F + 2 * s + 1] = D0 * out[at + 9] + D1 * out[at + 10] + D2 * out[at + 11]  # D.B


@kernel
def contact_ends(inputs, out):
    """An evaluation (``out``) made the evaluation (without the Jacobian) for the endpoints of ``inputs`` (the
    same P and Q): only D and the residual depend on them, so this costs a few products instead of
    :func:`contact_kernel`, to the same numbers.  A Jacobian it held no longer applies (D moved)."""
    _endpoint_terms(inputs, out)
    out[OUT_HAS_J] = 0.0


@kernel
def contact_kernel(V, F, vertex_normals, face_normals, bary_inverse, gv_ptr, gv_idx, gv_val, dist, row_of, base,
                   face_P, face_Q, inputs, blend_lo, blend_width, jacobian_from, out):
    """The residual of eq. (2) at (P, Q), the sides' frames and lengths, and, when |f| >= ``jacobian_from``
    (0: always, inf: never), the exact Jacobian (module docstring); written into ``out`` (layout
    ``OUT_*``; ``out[OUT_HAS_J]`` says whether the Jacobian is there).

    ``dist`` holds distance rows: vertex v's row is ``dist[row_of[v]]`` (-1: not held), its columns
    are the vertices ``base``, ``base + 1``, ... (the arrays of several surfaces stacked, see
    :mod:`wrapsim.wrap.chain`; 0 for one surface).  ``inputs`` has the layout ``IN_*``.
    Returns False, with ``out`` untouched, when a row of the two faces' corners is not held.
    """
    faces = (face_P, face_Q)
    index = np.empty(12, np.int64)
    corners, rows = index[0:6].reshape((2, 3)), index[6:12].reshape((2, 3))
    # Every intermediate is a view of one zeroed work array (one allocation per call).
    work = np.zeros(_WORK_SIZE)
    at = 0
    bary, at = work[at:at + 6].reshape((2, 3)), at + 6
    X, at = work[at:at + 6].reshape((2, 3)), at + 6
    Nt, at = work[at:at + 6].reshape((2, 3)), at + 6
    S, at = work[at:at + 9].reshape((3, 3)), at + 9
    chord_vec, at = work[at:at + 3], at + 3
    chord_dir, at = work[at:at + 6].reshape((2, 3)), at + 6
    N, at = work[at:at + 6].reshape((2, 3)), at + 6
    g, at = work[at:at + 18].reshape((2, 3, 3)), at + 18
    g_rows, at = work[at:at + 54].reshape((2, 3, 3, 3)), at + 54  # g of each of the other side's rows alone
    gn, at = work[at:at + 6].reshape((2, 3)), at + 6
    tau, at = work[at:at + 18].reshape((2, 3, 3)), at + 18
    field, at = work[at:at + 6].reshape((2, 3)), at + 6
    Tt, at = work[at:at + 6].reshape((2, 3)), at + 6
    Tp, at = work[at:at + 6].reshape((2, 3)), at + 6
    T, at = work[at:at + 6].reshape((2, 3)), at + 6
    B, at = work[at:at + 6].reshape((2, 3)), at + 6
    D, at = work[at:at + 6].reshape((2, 3)), at + 6
    Zu, at = work[at:at + 6].reshape((2, 3)), at + 6
    Zv, at = work[at:at + 6].reshape((2, 3)), at + 6
    dist_end, at = work[at:at + 2], at + 2
    r, at = work[at:at + 3], at + 3
    for s in range(2):
        for k in range(3):
            v = F[faces[s], k]
            corners[s, k] = v
            rows[s, k] = row_of[v]
            if rows[s, k] < 0:
                return False
            bary[s, k] = inputs[IN_BARY + 3 * s + k]
        for k in range(3):
            for c in range(3):
                X[s, c] += bary[s, k] * V[corners[s, k], c]
                Nt[s, c] += bary[s, k] * vertex_normals[corners[s, k], c]
    # Heat distance between the points (symmetrized block S between the corners), the chord, their blend.
    for i in range(3):
        for j in range(3):
            S[i, j] = 0.5 * (np.float64(dist[rows[0, i], corners[1, j] - base])
                             + np.float64(dist[rows[1, j], corners[0, i] - base]))
    heat = 0.0
    for j in range(3):
        heat += (bary[0, 0] * S[0, j] + bary[0, 1] * S[1, j] + bary[0, 2] * S[2, j]) * bary[1, j]
    for c in range(3):
        chord_vec[c] = X[1, c] - X[0, c]
    chord = np.sqrt(_dot(chord_vec, chord_vec))
    sb = min(max((heat - blend_lo) / blend_width, 0.0), 1.0)
    w = sb * sb * (3.0 - 2.0 * sb)
    dw_dheat = 6.0 * sb * (1.0 - sb) / blend_width
    if chord > 0:
        for c in range(3):
            chord_dir[0, c] = chord_vec[c] / chord
            chord_dir[1, c] = -chord_vec[c] / chord
    # Normals (eq. 4).
    for s in range(2):
        norm = np.sqrt(_dot(Nt[s], Nt[s]))
        for c in range(3):
            N[s, c] = Nt[s, c] / norm
    # Tangent fields: at side s the field of the other side's point, from the vertex gradients g at s's corners.
    correction = 0.0
    if w > 0.0:
        for s in range(2):
            o = 1 - s
            rows_o, bary_o = rows[o], bary[o]  # (made once: each view costs a reference count)
            for i in range(3):
                for c in range(3):
                    g[s, i, c] = _stencil_gradient(gv_ptr, gv_idx, gv_val, dist, base, rows_o, bary_o, corners[s, i], c,
                                                   g_rows, s, i)
                gn[s, i] = np.sqrt(_dot(g[s, i], g[s, i]))
                if gn[s, i] > 0:
                    for c in range(3):
                        tau[s, i, c] = -g[s, i, c] / gn[s, i]
            for i in range(3):
                for c in range(3):
                    field[s, c] += bary[s, i] * tau[s, i, c]
            # Gradient-corrected interpolation at this end: sum_k beta_k (phi_k + g_k.(x - x_k)/2).
            acc = 0.0
            for i in range(3):
                v = corners[s, i]
                acc += bary[s, i] * (g[s, i, 0] * (X[s, 0] - V[v, 0]) + g[s, i, 1] * (X[s, 1] - V[v, 1])
                                     + g[s, i, 2] * (X[s, 2] - V[v, 2]))
            correction += 0.5 * acc
    for s in range(2):
        for c in range(3):
            Tt[s, c] = w * field[s, c] + (1.0 - w) * chord_dir[s, c]
        a = _dot(Tt[s], N[s])
        for c in range(3):
            Tp[s, c] = Tt[s, c] - a * N[s, c]
        Tn = np.sqrt(_dot(Tp[s], Tp[s]))
        nf = face_normals[faces[s]]
        if Tn == 0.0:  # P = Q: any tangent will do; keep it defined (the axis least along N, in plane)
            k = 0
            for c in range(1, 3):
                if abs(N[s, c]) < abs(N[s, k]):
                    k = c
            for c in range(3):
                Tp[s, c] = (1.0 if c == k else 0.0) - nf[k] * nf[c]
            Tn = np.sqrt(_dot(Tp[s], Tp[s]))
        for c in range(3):
            T[s, c] = Tp[s, c] / Tn
        _cross_into(T[s], N[s], B[s])
        tn, bn = _dot(T[s], nf), _dot(B[s], nf)
        for c in range(3):
            Zu[s, c] = T[s, c] - tn * nf[c]
            Zv[s, c] = B[s, c] - bn * nf[c]
    for s in range(2):
        at_side = OUT_SIDES + 21 * s
        for c in range(3):
            out[at_side + c] = X[s, c]
            out[at_side + 3 + c] = N[s, c]
            out[at_side + 6 + c] = T[s, c]
            out[at_side + 9 + c] = B[s, c]
            out[at_side + 15 + c] = Zu[s, c]
            out[at_side + 18 + c] = Zv[s, c]
    _endpoint_terms(inputs, out)  # D and the residual
    out[OUT_LENGTH] = w * (heat + correction) + (1.0 - w) * chord
    out[OUT_LINEAR] = w * heat + (1.0 - w) * chord
    out[OUT_WEIGHT] = w
    out[OUT_HAS_J] = 0.0
    if jacobian_from > 0.0:  # only when |f| is at least that (a NaN residual gets none)
        f0, f1, f2, f3 = out[OUT_F], out[OUT_F + 1], out[OUT_F + 2], out[OUT_F + 3]
        if not np.sqrt(f0 * f0 + f1 * f1 + f2 * f2 + f3 * f3) >= jacobian_from:
            return True
    out[OUT_HAS_J] = 1.0
    for s in range(2):  # D and |X - E| as the Jacobian needs them
        for c in range(3):
            D[s, c] = out[OUT_SIDES + 21 * s + 12 + c]
            r[c] = X[s, c] - inputs[IN_ENDS + 3 * s + c]
        dist_end[s] = np.sqrt(_dot(r, r))
    # --- the Jacobian: forward derivatives along (u_P, v_P, u_Q, v_Q) -------------------------
    # Own barycentric and position rates: parameter d = 2 s + (0 for u, 1 for v) moves side s by Zu or Zv.
    dbary, at = work[at:at + 24].reshape((2, 4, 3)), at + 24
    dX, at = work[at:at + 24].reshape((2, 4, 3)), at + 24
    dw, at = work[at:at + 4], at + 4
    dchord_dir, at = work[at:at + 24].reshape((2, 4, 3)), at + 24
    dchord, at = work[at:at + 12].reshape((4, 3)), at + 12
    dv, at = work[at:at + 12].reshape((4, 3)), at + 12
    dN, at = work[at:at + 24].reshape((2, 4, 3)), at + 24
    dTt, at = work[at:at + 24].reshape((2, 4, 3)), at + 24
    dNt, at = work[at:at + 12].reshape((4, 3)), at + 12
    dg, at = work[at:at + 3], at + 3
    acc, at = work[at:at + 3], at + 3
    dTp, at = work[at:at + 12].reshape((4, 3)), at + 12
    dT, at = work[at:at + 12].reshape((4, 3)), at + 12
    cross_a, at = work[at:at + 3], at + 3
    cross_b, at = work[at:at + 3], at + 3
    dD, at = work[at:at + 3], at + 3
    dB, at = work[at:at + 3], at + 3
    for s in range(2):
        for u in range(2):
            Z = Zu[s] if u == 0 else Zv[s]
            d = 2 * s + u
            mu = _dot(Z, bary_inverse[faces[s], 0])
            nu = _dot(Z, bary_inverse[faces[s], 1])
            dbary[s, d, 0], dbary[s, d, 1], dbary[s, d, 2] = mu, nu, -(mu + nu)
            for c in range(3):
                dX[s, d, c] = Z[c]
    for d in range(4):
        h0 = 0.0
        h1 = 0.0
        for j in range(3):
            h0 += (dbary[0, d, 0] * S[0, j] + dbary[0, d, 1] * S[1, j] + dbary[0, d, 2] * S[2, j]) * bary[1, j]
        for i in range(3):
            h1 += (dbary[1, d, 0] * S[i, 0] + dbary[1, d, 1] * S[i, 1] + dbary[1, d, 2] * S[i, 2]) * bary[0, i]
        dw[d] = dw_dheat * (h0 + h1)
    if chord > 0:
        for d in range(4):
            for c in range(3):
                dv[d, c] = dX[1, d, c] - dX[0, d, c]
        _unit_derivative(chord_vec, dv, dchord)
        for d in range(4):
            for c in range(3):
                dchord_dir[0, d, c] = dchord[d, c]
                dchord_dir[1, d, c] = -dchord[d, c]
    for s in range(2):
        dNt[:] = 0.0
        for d in range(4):
            for k in range(3):
                for c in range(3):
                    dNt[d, c] += dbary[s, d, k] * vertex_normals[corners[s, k], c]
        _unit_derivative(Nt[s], dNt, dN[s])
        for d in range(4):
            for c in range(3):
                dTt[s, d, c] = dw[d] * (field[s, c] - chord_dir[s, c]) + (1.0 - w) * dchord_dir[s, d, c]
    if w > 0.0:
        for s in range(2):
            o = 1 - s
            for d in range(4):
                acc[:] = 0.0
                for k in range(3):
                    for c in range(3):
                        acc[c] += dbary[s, d, k] * tau[s, k, c]
                if d // 2 == o:  # moving the other point changes the distance field, hence g and tau
                    w0, w1, w2 = dbary[o, d, 0], dbary[o, d, 1], dbary[o, d, 2]
                    for i in range(3):
                        for c in range(3):
                            dg[c] = w0 * g_rows[s, i, c, 0] + w1 * g_rows[s, i, c, 1] + w2 * g_rows[s, i, c, 2]
                        scale = gn[s, i] if gn[s, i] > 0 else 1.0
                        a = 0.0
                        for c in range(3):
                            a += dg[c] * (g[s, i, c] / scale)
                        div = gn[s, i] if gn[s, i] > 0 else np.inf
                        for c in range(3):
                            acc[c] += bary[s, i] * (-(dg[c] - a * (g[s, i, c] / scale)) / div)
                for c in range(3):
                    dTt[s, d, c] += w * acc[c]
    for s in range(2):
        TtN = _dot(Tt[s], N[s])
        for d in range(4):
            a = _dot(dTt[s, d], N[s])
            b = _dot(dN[s, d], Tt[s])
            for c in range(3):
                dTp[d, c] = dTt[s, d, c] - a * N[s, c] - b * N[s, c] - TtN * dN[s, d, c]
        _unit_derivative(Tp[s], dTp, dT)
        for d in range(4):
            _cross_into(dT[d], N[s], cross_a)
            _cross_into(T[s], dN[s, d], cross_b)
            a = _dot(dX[s, d], D[s])
            for c in range(3):
                dB[c] = cross_a[c] + cross_b[c]
                dD[c] = (dX[s, d, c] - a * D[s, c]) / dist_end[s]
            out[OUT_J + 4 * (2 * s) + d] = _dot(dD, N[s]) + _dot(dN[s, d], D[s])
            out[OUT_J + 4 * (2 * s + 1) + d] = _dot(dD, B[s]) + _dot(dB, D[s])
    assert at == _WORK_SIZE, at  # the work array's layout (an invariant of this code, not of its input)
    return True


class JacobianState(NamedTuple):
    """What :meth:`ContactModel.jacobian` re-runs the kernel from: the two faces and its input vector."""

    faces: tuple[int, int]
    inputs: np.ndarray  # (IN_SIZE,) barycentric coordinates of P and Q, the endpoints


class Side:
    """Everything known at one contact point after an evaluation.

    ``face`` and ``bary`` (3,) locate it; the 3-vectors are read-only views of the kernel's output:
    ``x`` position, ``N`` unit normal, ``T`` unit geodesic tangent towards the other point, ``B`` = T x N,
    ``D`` unit direction from the endpoint to x, ``Zu`` and ``Zv`` the in-plane motions along T and B
    (the u and v directions).
    """

    __slots__ = ("face", "bary", "_vectors")

    def __init__(self, face: int, bary: np.ndarray, vectors: np.ndarray):
        self.face, self.bary, self._vectors = face, bary, vectors  # vectors (7, 3): x, N, T, B, D, Zu, Zv

    x = property(lambda self: self._vectors[0], doc="(3,) position")
    N = property(lambda self: self._vectors[1], doc="(3,) unit normal")
    T = property(lambda self: self._vectors[2], doc="(3,) unit geodesic tangent, towards the other point")
    B = property(lambda self: self._vectors[3], doc="(3,) T x N")
    D = property(lambda self: self._vectors[4], doc="(3,) unit direction from the endpoint to x")
    Zu = property(lambda self: self._vectors[5], doc="(3,) in-plane motion along T (the u direction)")
    Zv = property(lambda self: self._vectors[6], doc="(3,) in-plane motion along B (the v direction)")

    def __repr__(self) -> str:
        return f"Side(face={self.face}, bary={self.bary}, x={self.x})"


@dataclass
class Evaluation:
    """Residual (4,), Jacobian (4, 4) or None, the two sides and the geodesic length."""

    f: np.ndarray
    J: np.ndarray | None
    P: Side
    Q: Side
    geodesic_length: float  # gradient-corrected interpolation (see ContactModel.evaluate)
    linear_length: float    # plain barycentric interpolation of the distance rows (the paper's eq. 4)
    heat_weight: float  # 1: tangents from the distance fields; 0: from the chord
    state: JacobianState | None = None  # what ContactModel.jacobian needs


class ContactModel:
    """The discrete model of a contact segment on one surface: residual, Jacobian, lengths.

    Shared by every cable on the surface (it only holds per-surface arrays;
    get it from :func:`wrapsim.wrap.cache.solver_cache`).  Both contact points
    are processed together, index 0 for P and 1 for Q; the four parameters are
    (u_P, v_P, u_Q, v_Q).  "Endpoints" E are whatever the free segments at P
    and Q lead to: O and I for a single contact, the neighbouring contact
    points in a chain.  The work is :func:`contact_kernel`'s; this class
    prepares its arrays once and builds the :class:`Evaluation`.
    """

    def __init__(self, surface: Surface, walker: SurfaceWalker):
        # A weak reference: the model lives in a cache keyed weakly by the surface.
        self._surface = weakref.ref(surface)
        self.walker = walker
        self.V, self.F, self.face_normals = walker.V, walker.F, walker.normals
        self.vertex_normals = frozen(surface.vertex_normals, np.float64)
        # The tangent stencils: row 3 v + c of the vertex-gradient operator gives component c of
        # the gradient at vertex v of any per-vertex field (here a blend of distance rows).
        Gv = surface.vertex_gradient.tocsr()
        self.gv_ptr = frozen(Gv.indptr, np.int64)
        self.gv_idx = frozen(Gv.indices, np.int64)
        self.gv_val = frozen(Gv.data, np.float64)
        h = surface.mean_edge_length
        self._blend_lo = defaults.SHORT_GEODESIC[0] * h
        self._blend_width = (defaults.SHORT_GEODESIC[1] - defaults.SHORT_GEODESIC[0]) * h
        self._matrix: tuple = (None, None)  # (table, its matrix as the kernel takes it)

    @property
    def surface(self) -> Surface:
        surface = self._surface()
        if surface is None:  # only reachable through a model kept past its surface
            raise ReferenceError("the surface of this contact model no longer exists")
        return surface

    @property
    def table(self):
        """The surface's distance rows (a cached property of the surface)."""
        return self.surface.distance_table

    def matrix_rows(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(dist, row_of) of the distance matrix as the kernels take it (row v is vertex v's), or
        None in row-cache mode."""
        table = self.table
        if table.matrix is None:
            return None
        if self._matrix[0] is not table:
            self._matrix = (table, (frozen(table.matrix, np.float32), frozen(np.arange(len(self.V)), np.int64)))
        return self._matrix[1]

    def rows_of(self, vertices) -> tuple[np.ndarray, np.ndarray]:
        """(dist, row_of): the distance rows of ``vertices`` (at least) as the kernels take them."""
        held = self.matrix_rows()
        if held is not None:
            return held
        vertices = np.unique(np.asarray(vertices, dtype=np.int64))
        row_of = np.full(len(self.V), -1, np.int64)
        row_of[vertices] = np.arange(len(vertices))
        return frozen(self.table.rows(vertices), np.float32), frozen(row_of, np.int64)

    def _run(self, faces: tuple[int, int], inputs: np.ndarray, jacobian: bool) -> np.ndarray:
        out = np.empty(OUT_SIZE)
        held = self.matrix_rows()
        dist, row_of = held if held is not None else self.rows_of(self.F[list(faces)].ravel())
        contact_kernel(self.V, self.F, self.vertex_normals, self.face_normals, self.walker.bary_inverse,
                       self.gv_ptr, self.gv_idx, self.gv_val, dist, row_of, 0, faces[0], faces[1], inputs,
                       self._blend_lo, self._blend_width, ALWAYS if jacobian else NEVER, out)
        return out

    def evaluate(self, P: tuple[int, np.ndarray], Q: tuple[int, np.ndarray], O: np.ndarray, I: np.ndarray,
                 jacobian: bool = True) -> Evaluation:
        """Residual of eq. (2) at (P, Q) and, if asked, its exact Jacobian in the
        (u_P, v_P, u_Q, v_Q) parametrization of eq. (3)."""
        faces = (int(P[0]), int(Q[0]))
        inputs = np.concatenate((P[1], Q[1], O, I), dtype=np.float64)
        jacobian = bool(jacobian)
        out = self._run(faces, inputs, jacobian)
        out.setflags(write=False)
        sides = out[OUT_SIDES:OUT_SIDES + 42].reshape(2, 7, 3)
        length, linear, weight = out[OUT_LENGTH:OUT_WEIGHT + 1].tolist()
        return Evaluation(out[OUT_F:OUT_F + 4], out[OUT_J:OUT_J + 16].reshape(4, 4) if jacobian else None,
                          Side(faces[0], inputs[0:3], sides[0]), Side(faces[1], inputs[3:6], sides[1]),
                          length, linear, weight, JacobianState(faces, inputs))

    def jacobian(self, ev: Evaluation) -> np.ndarray:
        """The exact Jacobian (4, 4) of the residual at an evaluation, by forward
        differentiation along (u_P, v_P, u_Q, v_Q)."""
        out = self._run(ev.state.faces, ev.state.inputs, True)
        return out[OUT_J:OUT_J + 16].reshape(4, 4)
