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
derivative is linear algebra on the distance rows.  So the Jacobian is the
exact derivative of the discrete residual, which is what gives Newton its
quadratic convergence; tests check it against full finite differences.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from .. import defaults
from ..mesh.surface import Surface
from .walker import SurfaceWalker


class TangentStencils:
    """For each face, the vertex-gradient stencil of its three corners.

    ``cols, W = stencils[f]`` gives the vertices ``cols`` (k,) whose values
    enter the gradients at the corners of f, and weights W (3, 3, k) with
    ``grad phi at corner i = W[i] @ phi[cols]``.  Built lazily per face.
    """

    def __init__(self, surface: Surface):
        self.Gv = surface.vertex_gradient
        self.F = surface.faces
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def __getitem__(self, face: int) -> tuple[np.ndarray, np.ndarray]:
        hit = self._cache.get(face)
        if hit is None:
            rows = (3 * self.F[face][:, None] + np.arange(3)).ravel()
            block = self.Gv[rows]
            cols = np.unique(block.indices)
            W = block[:, cols].toarray().reshape(3, 3, len(cols))
            hit = self._cache[face] = (cols, W)
        return hit


@dataclass
class Side:
    """Everything known at one contact point after an evaluation."""

    face: int
    bary: np.ndarray     # (3,) barycentric coordinates in face
    x: np.ndarray        # (3,) position
    N: np.ndarray        # (3,) unit normal
    T: np.ndarray        # (3,) unit geodesic tangent, towards the other point
    B: np.ndarray        # (3,) T x N
    D: np.ndarray        # (3,) unit direction from the endpoint to x
    Zu: np.ndarray       # (3,) in-plane motion along T (the u direction)
    Zv: np.ndarray       # (3,) in-plane motion along B (the v direction)


@dataclass
class JacobianState:
    """Intermediate values of :meth:`ContactModel.evaluate` that :meth:`ContactModel.jacobian` reuses.

    Stacked (2, ...) arrays, index 0 for P and 1 for Q.
    """

    faces: tuple[int, int]
    bary: np.ndarray        # (2, 3) barycentric coordinates
    S: np.ndarray           # (3, 3) symmetrized distance block between the corners of P and Q
    chord_vec: np.ndarray   # (3,) Q - P
    chord: float            # |Q - P|
    w: float                # weight of the distance fields against the chord
    dw_dheat: float         # its derivative with respect to the heat distance
    chord_dir: np.ndarray   # (2, 3) unit chord directions from each side towards the other
    n_k: np.ndarray         # (2, 3, 3) vertex normals at the corners
    Nt: np.ndarray          # (2, 3) interpolated normals before normalization
    N: np.ndarray           # (2, 3) unit normals
    field: np.ndarray       # (2, 3) interpolated tangent field of the other side's distance
    stencil: list           # per side (W, Phi, g, gn, ok, tau) or None
    Tt: np.ndarray          # (2, 3) blended tangents before projection
    Tp: np.ndarray          # (2, 3) projected on the tangent plane
    T: np.ndarray           # (2, 3) unit tangents
    B: np.ndarray           # (2, 3) T x N
    D: np.ndarray           # (2, 3) unit directions from the ends
    dist: np.ndarray        # (2,) distances from the ends
    Zu: np.ndarray          # (2, 3) in-plane motions along T
    Zv: np.ndarray          # (2, 3) in-plane motions along B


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
    state: JacobianState | None = None  # intermediate values for ContactModel.jacobian


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (np.cross costs 15 us on 3-vectors)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...c,...c->...", a, b)


def _unit_derivative(v: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Derivatives (..., k, 3) of v/|v| (v: (..., 3)) along the k derivatives dv (eq. 8)."""
    n = np.sqrt(_dot(v, v))[..., None]
    u = v / n
    return (dv - _dot(dv, u[..., None, :])[..., None] * u[..., None, :]) / n[..., None]


class ContactModel:
    """The discrete model of a contact segment on one surface: residual, Jacobian, lengths.

    Shared by every cable on the surface (it only caches per-surface data;
    get it from :func:`wrapsim.wrap.cache.solver_cache`).  Both contact points
    are processed together as stacked (2, ...) arrays, index 0 for P and 1
    for Q; the four parameters are (u_P, v_P, u_Q, v_Q).  "Endpoints" E are
    whatever the free segments at P and Q lead to: O and I for a single
    contact, the neighbouring contact points in a chain.
    """

    def __init__(self, surface: Surface, walker: SurfaceWalker):
        # A weak reference: the model lives in a cache keyed weakly by the surface.
        self._surface = weakref.ref(surface)
        self.walker = walker
        self.stencils = TangentStencils(surface)
        self.V = surface.vertices
        self.F = surface.faces
        self.vertex_normals = surface.vertex_normals
        self.face_normals = surface.face_normals
        h = surface.mean_edge_length
        self._blend_lo = defaults.SHORT_GEODESIC[0] * h
        self._blend_width = (defaults.SHORT_GEODESIC[1] - defaults.SHORT_GEODESIC[0]) * h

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

    def _blend(self, heat: float) -> tuple[float, float]:
        """Smoothstep weight of the distance fields against the chord, and its derivative."""
        s = min(max((heat - self._blend_lo) / self._blend_width, 0.0), 1.0)
        return s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s) / self._blend_width

    def evaluate(self, P: tuple[int, np.ndarray], Q: tuple[int, np.ndarray], O: np.ndarray, I: np.ndarray,
                 jacobian: bool = True) -> Evaluation:
        """Residual of eq. (2) at (P, Q) and, if asked, its exact Jacobian in the
        (u_P, v_P, u_Q, v_Q) parametrization of eq. (3)."""
        faces = (int(P[0]), int(Q[0]))
        bary = np.stack([P[1], Q[1]])                    # (2, 3)
        corners = self.F[list(faces)]                    # (2, 3)
        X = np.einsum("sk,skc->sc", bary, self.V[corners])
        # Heat distance between the points, the chord and their blend.
        table = self.table
        block = table.block(corners.ravel(), corners.ravel())  # (6, 6)
        S = 0.5 * (block[:3, 3:] + block[3:, :3].T)
        heat = float(bary[0] @ S @ bary[1])
        chord_vec = X[1] - X[0]
        chord = float(np.sqrt(chord_vec @ chord_vec))
        w, dw_dheat = self._blend(heat)
        chord_dir = np.stack([chord_vec, -chord_vec]) / chord if chord > 0 else np.zeros((2, 3))
        # Normals (eq. 4).
        n_k = self.vertex_normals[corners]               # (2, 3 corners, 3)
        Nt = np.einsum("sk,skc->sc", bary, n_k)
        N = Nt / np.sqrt(_dot(Nt, Nt))[:, None]
        # Tangent fields: at side s the field of the other side's point.
        field = np.zeros((2, 3))
        stencil = [None, None]
        correction = 0.0
        if w > 0.0:
            for s in (0, 1):
                cols, W = self.stencils[faces[s]]
                Phi = table.block(corners[1 - s], cols)             # (3, k)
                g = W @ (bary[1 - s] @ Phi)                          # (3 corners, 3)
                gn = np.sqrt(_dot(g, g))
                ok = gn > 0
                tau = -g / np.where(ok, gn, 1.0)[:, None] * ok[:, None]
                field[s] = bary[s] @ tau
                stencil[s] = (W, Phi, g, gn, ok, tau)
                # Gradient-corrected interpolation at this end: sum_k beta_k (phi_k + g_k.(x - x_k)/2).
                correction += 0.5 * float(bary[s] @ _dot(g, X[s] - self.V[corners[s]]))
        Tt = w * field + (1.0 - w) * chord_dir
        Tp = Tt - _dot(Tt, N)[:, None] * N
        Tn = np.sqrt(_dot(Tp, Tp))
        for s in np.flatnonzero(Tn == 0.0):  # P = Q: any tangent will do; keep it defined
            Tp[s] = self.walker.in_plane(faces[s], np.eye(3)[int(np.argmin(np.abs(N[s])))])
            Tn[s] = np.sqrt(Tp[s] @ Tp[s])
        T = Tp / Tn[:, None]
        B = _cross(T, N)
        ends = np.stack([O, I])
        r = X - ends
        dist = np.sqrt(_dot(r, r))
        D = r / dist[:, None]
        nf = self.face_normals[list(faces)]
        Zu = T - _dot(T, nf)[:, None] * nf
        Zv = B - _dot(B, nf)[:, None] * nf
        f = np.array([D[0] @ N[0], D[0] @ B[0], D[1] @ N[1], D[1] @ B[1]])
        sides = [Side(faces[s], bary[s], X[s], N[s], T[s], B[s], D[s], Zu[s], Zv[s]) for s in (0, 1)]
        length = w * (heat + correction) + (1.0 - w) * chord
        linear = w * heat + (1.0 - w) * chord
        state = JacobianState(faces, bary, S, chord_vec, chord, w, dw_dheat, chord_dir, n_k, Nt, N, field,
                              stencil, Tt, Tp, T, B, D, dist, Zu, Zv)
        ev = Evaluation(f, None, sides[0], sides[1], length, linear, w, state)
        if jacobian:
            ev.J = self.jacobian(ev)
        return ev

    def jacobian(self, ev: Evaluation) -> np.ndarray:
        """The exact Jacobian (4, 4) of the residual at an evaluation, by forward
        differentiation along (u_P, v_P, u_Q, v_Q)."""
        st = ev.state
        faces, bary, S, chord_vec, chord, w = st.faces, st.bary, st.S, st.chord_vec, st.chord, st.w
        dw_dheat, chord_dir, n_k, Nt, N, field, stencil = st.dw_dheat, st.chord_dir, st.n_k, st.Nt, st.N, \
            st.field, st.stencil
        Tt, Tp, T, B, D, dist, Zu, Zv = st.Tt, st.Tp, st.T, st.B, st.D, st.dist, st.Zu, st.Zv
        inv = self.walker.bary_inverse[list(faces)]      # (2, 2, 3)
        Z = np.stack([Zu, Zv], axis=1)                   # (2 sides, 2, 3)
        mu_nu = np.einsum("suc,sjc->suj", Z, inv)        # (2, 2, 2)
        rates = np.concatenate([mu_nu, -mu_nu.sum(axis=2, keepdims=True)], axis=2)  # (2, 2, 3)
        dbary = np.zeros((2, 4, 3))                      # own barycentric rates per side
        dbary[0, :2] = rates[0]
        dbary[1, 2:] = rates[1]
        dX = np.zeros((2, 4, 3))
        dX[0, :2] = Z[0]
        dX[1, 2:] = Z[1]
        dheat = dbary[0] @ S @ bary[1] + dbary[1] @ S.T @ bary[0]   # (4,)
        dw = dw_dheat * dheat
        if chord > 0:
            dchord = _unit_derivative(chord_vec, dX[1] - dX[0])     # (4, 3)
            dchord_dir = np.stack([dchord, -dchord])
        else:
            dchord_dir = np.zeros((2, 4, 3))
        dN = _unit_derivative(Nt, np.einsum("sdk,skc->sdc", dbary, n_k))
        dTt = dw[None, :, None] * (field - chord_dir)[:, None, :] + (1.0 - w) * dchord_dir
        if w > 0.0:
            for s in (0, 1):
                W, Phi, g, gn, ok, tau = stencil[s]
                dphi = dbary[1 - s] @ Phi                            # (4, k)
                dg = np.einsum("icq,dq->dic", W, dphi)               # (4, 3 corners, 3)
                ghat = g / np.where(ok, gn, 1.0)[:, None]
                dtau = -(dg - _dot(dg, ghat)[:, :, None] * ghat) / np.where(ok, gn, np.inf)[:, None]
                dTt[s] += w * (dbary[s] @ tau + np.einsum("i,dic->dc", bary[s], dtau))
        TtN = _dot(Tt, N)
        dTp = (dTt - _dot(dTt, N[:, None, :])[..., None] * N[:, None, :]
               - _dot(dN, Tt[:, None, :])[..., None] * N[:, None, :] - TtN[:, None, None] * dN)
        dT = _unit_derivative(Tp, dTp)
        dB = _cross(dT, N[:, None, :]) + _cross(T[:, None, :], dN)
        dD = (dX - _dot(dX, D[:, None, :])[..., None] * D[:, None, :]) / dist[:, None, None]
        dfa = _dot(dD, N[:, None, :]) + _dot(dN, D[:, None, :])     # (2, 4)
        dfb = _dot(dD, B[:, None, :]) + _dot(dB, D[:, None, :])
        return np.stack([dfa[0], dfb[0], dfa[1], dfb[1]])
