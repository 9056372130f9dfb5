"""A cable with any number of contact segments, on one mesh or several: the joint residual,
its Jacobian and Newton on all contact points together.

The cable is the chain ``O -> P_1 ~ Q_1 -> P_2 ~ Q_2 -> ... -> P_m ~ Q_m -> I``:
contact segment j runs on obstacle ``k_j`` from its entry P_j to its exit Q_j
along a surface geodesic, and free (straight) segments join O to P_1, Q_j to
P_{j+1} and Q_m to I.  Each contact segment has the paper's residual (eq. 2)
with its "endpoints" the points its free segments lead to (O or Q_{j-1} at
P_j, P_{j+1} or I at Q_j), as evaluated by
:func:`~wrapsim.wrap.contact_model.contact_kernel`.  The free segments couple
neighbours: moving Q_{j-1} turns the direction D at P_j, and moving P_{j+1}
turns D at Q_j.  So the Jacobian of the stacked residual (4 m,) in the
parameters (u_P1, v_P1, u_Q1, v_Q1, ...) is block tridiagonal: the diagonal
4 x 4 blocks are the contact model's exact Jacobian, and the off-diagonal
couplings are

    d(D.N)/dE = -(N - (D.N) D) . Z / |X - E|,   d(D.B)/dE = -(B - (D.B) D) . Z / |X - E|

(D = (X - E)/|X - E|, Z the neighbour's in-plane motion).  With one contact
this is exactly the paper's problem.

Implementation.  The chain's evaluation (:func:`chain_kernel`) and Newton
(:func:`newton_kernel`) are numba kernels over the surfaces' arrays stacked
end to end (:class:`ChainArrays`: vertices, faces with global vertex indices,
adjacency with global face indices, ...; one surface's are its contact
model's own arrays) and one distance-row array per surface.  They are the
implementation; :func:`evaluate_chain` and :func:`newton_chain` pack the
contacts, call them and unpack.  In row-cache mode (a mesh without the full
distance matrix) a kernel that meets a face whose corners' rows it was not
given stops and names it; the wrapper fetches those rows and runs it again
from the same input (the same numbers as with every row given up front).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
from numba.typed import List as TypedList

from .. import defaults
from ..compiled import frozen, kernel
from .contact_model import (ALWAYS, IN_SIZE, NEVER, OUT_F, OUT_HAS_J, OUT_J, OUT_LENGTH, OUT_SIDES, OUT_SIZE, OUT_WEIGHT,
                            ContactModel, Evaluation, JacobianState, Side, contact_ends, contact_kernel)
from .walker import walk_kernel

#: A surface point: (face, barycentric coordinates).
SurfacePointLike = tuple  # (int, (3,) float)

#: :func:`newton_kernel` outcome codes (``info[0]``).
CONVERGED, FAILED, ROWS_MISSING = 0, 1, 2
#: Layout of :func:`newton_kernel`'s ``info``: code, iterations, |f|, stalled, and the two faces
#: (global) of the contact whose distance rows were missing.
INFO_CODE, INFO_ITERATIONS, INFO_RESIDUAL, INFO_STALLED, INFO_MISSING, INFO_SIZE = 0, 1, 2, 3, 4, 6


@dataclass(frozen=True)
class Contact:
    """One contact segment of a chain: obstacle index, entry P and exit Q as (face, bary)."""

    obstacle: int
    P: SurfacePointLike
    Q: SurfacePointLike

    @classmethod
    def _unchecked(cls, obstacle: int, P: SurfacePointLike, Q: SurfacePointLike) -> "Contact":
        """The same contact as ``Contact(obstacle, P, Q)``, without the frozen dataclass's per-field
        ``object.__setattr__`` (the kernels' wrappers build one per contact per step)."""
        obj = object.__new__(cls)
        obj.__dict__.update(obstacle=obstacle, P=P, Q=Q)
        return obj


@dataclass
class ChainEvaluation:
    """The contact model evaluated at every contact of a chain."""

    contacts: tuple[Contact, ...]
    evaluations: list[Evaluation]
    f: np.ndarray  # (4 m,)

    @property
    def residual_norm(self) -> float:
        return float(np.linalg.norm(self.f)) if len(self.f) else 0.0


def position(model: ContactModel, point: SurfacePointLike) -> np.ndarray:
    """xyz of a (face, bary) point (as :func:`positions` computes it in the kernels)."""
    return point[1] @ model.V[model.F[point[0]]]


# -- the stacked arrays ------------------------------------------------------------------------
class ChainArrays:
    """The arrays of one or several surfaces' contact models stacked end to end, as the chain kernels
    take them: surface k's vertices are ``vertex_base[k]:vertex_base[k + 1]`` of ``V``, its faces
    ``face_base[k]:face_base[k + 1]`` of ``F`` (global vertex indices), and so on.  One surface's
    are its model's own arrays (no copy).  Built once per tuple of models (:func:`chain_arrays`).
    """

    def __init__(self, models: list[ContactModel]):
        self._models = [weakref.ref(m) for m in models]
        walkers = [m.walker for m in models]
        nv = np.cumsum([0] + [len(m.V) for m in models])
        nf = np.cumsum([0] + [len(m.F) for m in models])
        self.vertex_base, self.face_base = frozen(nv, np.int64), frozen(nf, np.int64)
        self.blend = frozen([(m._blend_lo, m._blend_width) for m in models], np.float64).reshape(len(models), 2)
        if len(models) == 1:
            m, w = models[0], walkers[0]
            self.V, self.F, self.vertex_normals, self.face_normals = m.V, m.F, m.vertex_normals, m.face_normals
            self.adjacency, self.bary_inverse = w.adjacency, w.bary_inverse
            self.gv_ptr, self.gv_idx, self.gv_val = m.gv_ptr, m.gv_idx, m.gv_val
        else:
            self.V = frozen(np.concatenate([m.V for m in models]), np.float64)
            self.F = frozen(np.concatenate([m.F + nv[k] for k, m in enumerate(models)]), np.int64)
            self.vertex_normals = frozen(np.concatenate([m.vertex_normals for m in models]), np.float64)
            self.face_normals = frozen(np.concatenate([m.face_normals for m in models]), np.float64)
            self.adjacency = frozen(np.concatenate([w.adjacency + nf[k] for k, w in enumerate(walkers)]), np.int64)
            self.bary_inverse = frozen(np.concatenate([w.bary_inverse for w in walkers]), np.float64)
            ptr = [models[0].gv_ptr]
            for k, m in enumerate(models[1:], 1):
                ptr.append(m.gv_ptr[1:] + ptr[-1][-1])
            self.gv_ptr = frozen(np.concatenate(ptr), np.int64)
            self.gv_idx = frozen(np.concatenate([m.gv_idx + nv[k] for k, m in enumerate(models)]), np.int64)
            self.gv_val = frozen(np.concatenate([m.gv_val for m in models]), np.float64)
        self._held: tuple = (None, None)  # (the matrices' tables, (dists, row_of)) when every model has one

    def models(self) -> list[ContactModel]:
        out = [ref() for ref in self._models]
        if any(m is None for m in out):  # only reachable through arrays kept past their surfaces
            raise ReferenceError("a surface of these chain arrays no longer exists")
        return out

    def distances(self, faces: np.ndarray, surf: np.ndarray, extra=()) -> tuple:
        """(dists, row_of): one distance-row array per surface and the stacked vertex-to-row map.

        With every surface in matrix mode, the matrices (cached).  Otherwise the rows of the corners of
        ``faces`` (global, on surfaces ``surf``) and of ``extra`` (global faces), and their neighbours'.
        """
        models = self.models()
        tables = tuple(m.table for m in models)
        if self._held[0] == tables and all(a is b for a, b in zip(self._held[0], tables)):
            return self._held[1]
        held = [m.matrix_rows() for m in models]
        if all(h is not None for h in held):
            value = (TypedList([h[0] for h in held]), frozen(np.concatenate([h[1] for h in held]), np.int64))
            self._held = (tables, value)
            return value
        wanted = np.concatenate([np.asarray(faces, np.int64), np.asarray(extra, np.int64)])
        dists, row_of = [], []
        for k, m in enumerate(models):
            if held[k] is not None:
                dists.append(held[k][0])
                row_of.append(held[k][1])
                continue
            local = wanted[(wanted >= self.face_base[k]) & (wanted < self.face_base[k + 1])] - self.face_base[k]
            if len(local):  # the faces and their neighbours: Newton's next steps rarely leave them
                local = np.concatenate([local, m.walker.adjacency[local].ravel()])
            d, r = m.rows_of(m.F[local].ravel() if len(local) else np.zeros(0, np.int64))
            dists.append(d)
            row_of.append(r)
        return TypedList(dists), frozen(np.concatenate(row_of), np.int64)


_ARRAYS: "weakref.WeakKeyDictionary[ContactModel, dict]" = weakref.WeakKeyDictionary()


def chain_arrays(models: list[ContactModel]) -> ChainArrays:
    """The :class:`ChainArrays` of these models (in this order), built once and kept as long as the
    first model lives (keyed by the others' identities while they live)."""
    first = models[0]
    by_rest = _ARRAYS.get(first)
    if by_rest is None:
        by_rest = _ARRAYS[first] = {}
    key = tuple(id(m) for m in models[1:])
    hit = by_rest.get(key)
    if hit is None or any(ref() is not m for ref, m in zip(hit._models, models)):
        hit = by_rest[key] = ChainArrays(models)
    return hit


# -- kernels -----------------------------------------------------------------------------------
@kernel
def positions(V, F, faces, barys):
    """xyz (k, 3) of the surface points (faces[i], barys[i]): ``bary @ V[F[face]]``, the product
    :func:`position` takes (numba's and numpy's go through the same BLAS: the same bits)."""
    out = np.empty((faces.shape[0], 3))
    for p in range(faces.shape[0]):
        out[p] = np.dot(barys[p], V[F[faces[p]]])
    return out


@kernel
def norm(a):
    """|a| as ``np.linalg.norm`` computes it for a vector (sqrt of the BLAS dot: the same bits)."""
    return np.sqrt(np.dot(a, a))


@kernel
def _chain_inputs(V, F, faces, barys, O, I, j, inputs):
    """Contact j's input vector (``IN_*``): its barycentric coordinates, and the free segments' far
    ends, O, I or the neighbouring contact points (as ``position`` has them)."""
    m = faces.shape[0] // 2
    before = O if j == 0 else np.dot(barys[2 * j - 1], V[F[faces[2 * j - 1]]])
    after = I if j == m - 1 else np.dot(barys[2 * j + 2], V[F[faces[2 * j + 2]]])
    for c in range(3):
        inputs[j, c] = barys[2 * j, c]
        inputs[j, 3 + c] = barys[2 * j + 1, c]
        inputs[j, 6 + c] = before[c]
        inputs[j, 9 + c] = after[c]


@kernel
def _has_jacobians(evals):
    """Whether every evaluation of the chain holds its Jacobian."""
    for j in range(evals.shape[0]):
        if evals[j, OUT_HAS_J] != 1.0:
            return False
    return True


@kernel
def _chain_norm(evals):
    """|f| over the chain's evaluations."""
    m = evals.shape[0]
    f = np.empty(4 * m)
    for j in range(m):
        for i in range(4):
            f[4 * j + i] = evals[j, OUT_F + i]
    return norm(f)


@kernel
def chain_kernel(V, F, vertex_normals, face_normals, bary_inverse, gv_ptr, gv_idx, gv_val, dists, row_of,
                 vertex_base, blend, surf, faces, barys, O, I, jacobian_from, evals, inputs):
    """Every contact of the chain evaluated (``evals[j]``, the contact kernel's output layout, from
    ``inputs[j]``, its input layout): contact j runs on surface ``surf[j]`` from (faces[2 j],
    barys[2 j]) to (faces[2 j + 1], barys[2 j + 1]) (global faces), with its Jacobian when its |f_j|
    is at least ``jacobian_from`` (``ALWAYS``, ``NEVER``).  Returns |f| over the chain, or -1 - j
    when the distance rows of contact j's faces are missing."""
    for j in range(surf.shape[0]):
        k = surf[j]
        _chain_inputs(V, F, faces, barys, O, I, j, inputs)
        if not contact_kernel(V, F, vertex_normals, face_normals, bary_inverse, gv_ptr, gv_idx, gv_val, dists[k],
                              row_of, vertex_base[k], faces[2 * j], faces[2 * j + 1], inputs[j], blend[k, 0],
                              blend[k, 1], jacobian_from, evals[j]):
            return -1.0 - j
    return _chain_norm(evals)


@kernel
def chain_ends(V, F, faces, barys, O, I, evals, inputs):
    """``evals``/``inputs``, the chain's evaluation at (faces, barys) for other endpoints (without the
    Jacobian), made the evaluation for O and I (:func:`~wrapsim.wrap.contact_model.contact_ends`:
    the numbers of :func:`chain_kernel` there); returns |f|."""
    for j in range(evals.shape[0]):
        _chain_inputs(V, F, faces, barys, O, I, j, inputs)
        contact_ends(inputs[j], evals[j])
    return _chain_norm(evals)


@kernel
def _couple(J, row, side, neighbour, col):
    """Rows (D.N, D.B) of ``side`` against the (u, v) motions of the neighbouring point (module
    docstring); sides are the contact kernel's 21 values x, N, T, B, D, Zu, Zv."""
    dist = norm(side[0:3] - neighbour[0:3])
    if dist == 0.0:
        # Two contact points on top of each other: the free segment between them has no direction,
        # so the coupling is undefined; NaN makes Newton stop on this chain.
        for a in range(2):
            for b in range(2):
                J[row + a, col + b] = np.nan
        return
    D, N, B = side[12:15], side[3:6], side[9:12]
    normal_part = N - np.dot(D, N) * D  # (the products as numpy's: the same bits as the formulas there)
    binormal_part = B - np.dot(D, B) * D
    for k in range(2):
        Z = neighbour[15 + 3 * k:18 + 3 * k]
        J[row, col + k] = -np.dot(normal_part, Z) / dist
        J[row + 1, col + k] = -np.dot(binormal_part, Z) / dist


@kernel
def _jacobian(evals, J):
    """The chain's Jacobian (4 m, 4 m) from evaluations made with the contact Jacobians."""
    m = evals.shape[0]
    J[:, :] = 0.0
    for j in range(m):
        for a in range(4):
            for b in range(4):
                J[4 * j + a, 4 * j + b] = evals[j, OUT_J + 4 * a + b]
        if j > 0:  # D at P_j depends on Q_{j-1}
            _couple(J, 4 * j, evals[j, OUT_SIDES:OUT_SIDES + 21], evals[j - 1, OUT_SIDES + 21:OUT_SIDES + 42],
                    4 * (j - 1) + 2)
        if j < m - 1:  # D at Q_j depends on P_{j+1}
            _couple(J, 4 * j + 2, evals[j, OUT_SIDES + 21:OUT_SIDES + 42], evals[j + 1, OUT_SIDES:OUT_SIDES + 21],
                    4 * (j + 1))


@kernel
def _solve(J, f):
    """The Newton step, least squares where J is singular; NaN where there is none (a non-finite J
    or f, e.g. a contact point on its neighbour: the caller stops on it)."""
    n = f.shape[0]
    rhs = -f
    if not (np.all(np.isfinite(J)) and np.all(np.isfinite(f))):
        return np.full(n, np.nan)
    solved = True
    delta = np.empty(n)
    try:
        delta = np.linalg.solve(J, rhs)
    except Exception:  # singular
        solved = False
    if solved and np.all(np.isfinite(delta)):
        return delta
    try:
        return np.linalg.lstsq(J, rhs, rcond=np.finfo(np.float64).eps * n)[0]
    except Exception:  # SVD did not converge
        return np.full(n, np.nan)


@kernel
def _move(V, F, face_normals, adjacency, bary_inverse, faces, barys, frame, delta, alpha, max_crossings,
          out_faces, out_barys):
    """Walk every contact point by ``alpha * delta`` in the (u, v) frames of the evaluations ``frame``."""
    for j in range(frame.shape[0]):
        for s in range(2):
            du, dv = alpha * delta[4 * j + 2 * s], alpha * delta[4 * j + 2 * s + 1]
            base = OUT_SIDES + 21 * s
            p = 2 * j + s
            z0 = du * frame[j, base + 15] + dv * frame[j, base + 18]
            z1 = du * frame[j, base + 16] + dv * frame[j, base + 19]
            z2 = du * frame[j, base + 17] + dv * frame[j, base + 20]
            f, b0, b1, b2, _ = walk_kernel(V, F, face_normals, adjacency, bary_inverse, faces[p], barys[p, 0],
                                           barys[p, 1], barys[p, 2], z0, z1, z2, max_crossings)
            out_faces[p] = f
            out_barys[p, 0], out_barys[p, 1], out_barys[p, 2] = b0, b1, b2


@kernel
def newton_kernel(V, F, vertex_normals, face_normals, adjacency, bary_inverse, gv_ptr, gv_idx, gv_val, dists,
                  row_of, vertex_base, blend, surf, faces, barys, O, I, tol, max_iterations, stall_tol, limit, h,
                  armijo, max_backtracks, kink_probe, max_crossings, evaluated, evals, inputs, info):
    """Newton with backtracking on |f| over every contact point of the chain (:func:`newton_chain`).

    ``faces`` (2 m,) and ``barys`` (2 m, 3) hold the start and, on return, the last chain, whose
    evaluations are in ``evals`` (m, OUT_SIZE) from ``inputs`` (m, IN_SIZE).  ``evaluated`` says
    what they hold on entry: 0 nothing, 1 the start's evaluation (as :func:`chain_kernel` makes it,
    with or without Jacobians: ``OUT_HAS_J`` says).  ``info`` (layout ``INFO_*``) says how it ended.

    Trial points are evaluated with the Jacobian of every contact whose |f_j| is at least
    tol / sqrt(m): an accepted trial is the next iteration's frame, so its Jacobian costs the
    Jacobian part of one evaluation instead of a second evaluation, and a trial with every |f_j|
    below that has converged (|f| < tol) and needs none.  A frame that lacks a contact's
    Jacobian is evaluated again with all of them.  The numbers are the same either way.
    """
    m = surf.shape[0]
    n = 4 * m
    trial_jacobian_from = tol / np.sqrt(max(m, 1))
    for i in range(INFO_SIZE):
        info[i] = 0.0
    f = np.empty(n)
    J = np.empty((n, n))
    frame_faces = np.empty(2 * m, np.int64)
    frame_barys = np.empty((2 * m, 3))
    frame = np.empty((m, OUT_SIZE))
    frame_in = np.empty((m, IN_SIZE))
    trial_faces = np.empty(2 * m, np.int64)
    trial_barys = np.empty((2 * m, 3))
    trial = np.empty((m, OUT_SIZE))
    trial_in = np.empty((m, IN_SIZE))
    if evaluated > 0:
        r = _chain_norm(evals)
    else:
        r = chain_kernel(V, F, vertex_normals, face_normals, bary_inverse, gv_ptr, gv_idx, gv_val, dists, row_of,
                         vertex_base, blend, surf, faces, barys, O, I, trial_jacobian_from, evals, inputs)
    if r < 0.0:
        j = int(-r - 1.0)
        info[INFO_CODE], info[INFO_MISSING], info[INFO_MISSING + 1] = ROWS_MISSING, faces[2 * j], faces[2 * j + 1]
        return
    info[INFO_RESIDUAL] = r
    if not np.isfinite(r):  # a contact point on its neighbour: no direction D (no Newton either)
        info[INFO_CODE] = FAILED
        return
    for iteration in range(max_iterations + 1):
        info[INFO_ITERATIONS] = iteration
        if r < tol:
            info[INFO_CODE] = CONVERGED
            return
        if iteration == max_iterations:
            break
        for j in range(m):
            for i in range(4):
                f[4 * j + i] = evals[j, OUT_F + i]
        found = False
        r_found = 0.0
        frame_faces[:] = faces
        frame_barys[:, :] = barys
        frame[:, :] = evals
        for attempt in range(2):
            if not _has_jacobians(frame):  # the contact Jacobians at the frame: the kernel again, with them
                r_jac = chain_kernel(V, F, vertex_normals, face_normals, bary_inverse, gv_ptr, gv_idx, gv_val, dists,
                                     row_of, vertex_base, blend, surf, frame_faces, frame_barys, O, I, ALWAYS,
                                     frame, frame_in)
                if r_jac < 0.0:  # not reachable: the frame was evaluated before
                    j = int(-r_jac - 1.0)
                    info[INFO_CODE], info[INFO_MISSING] = ROWS_MISSING, frame_faces[2 * j]
                    info[INFO_MISSING + 1] = frame_faces[2 * j + 1]
                    return
            _jacobian(frame, J)
            delta = _solve(J, f)
            longest = 0.0
            for i in range(n):
                longest = max(longest, abs(delta[i])) if np.isfinite(delta[i]) else np.nan
            if not np.isfinite(longest):
                break
            if longest > limit:
                delta *= limit / longest
                longest = limit
            alpha = 1.0
            for _ in range(max_backtracks + 1):
                _move(V, F, face_normals, adjacency, bary_inverse, faces, barys, frame, delta, alpha, max_crossings,
                      trial_faces, trial_barys)
                r_trial = chain_kernel(V, F, vertex_normals, face_normals, bary_inverse, gv_ptr, gv_idx, gv_val,
                                       dists, row_of, vertex_base, blend, surf, trial_faces, trial_barys, O, I,
                                       trial_jacobian_from, trial, trial_in)
                if r_trial <= -1.0:
                    j = int(-r_trial - 1.0)
                    info[INFO_CODE], info[INFO_MISSING] = ROWS_MISSING, trial_faces[2 * j]
                    info[INFO_MISSING + 1] = trial_faces[2 * j + 1]
                    return
                if r_trial < (1.0 - armijo * alpha) * r:
                    found = True
                    r_found = r_trial
                    break
                alpha *= 0.5
            if found or attempt == 1:
                break
            # Backtracking failed: the Jacobian just across the edge, a short way along the direction.
            probe = min(1.0, kink_probe * h / max(longest, 1e-300))
            _move(V, F, face_normals, adjacency, bary_inverse, faces, barys, frame, delta, probe, max_crossings,
                  trial_faces, trial_barys)
            frame_faces[:] = trial_faces
            frame_barys[:, :] = trial_barys
            r_frame = chain_kernel(V, F, vertex_normals, face_normals, bary_inverse, gv_ptr, gv_idx, gv_val, dists,
                                   row_of, vertex_base, blend, surf, frame_faces, frame_barys, O, I, ALWAYS,
                                   frame, frame_in)
            if r_frame <= -1.0:
                j = int(-r_frame - 1.0)
                info[INFO_CODE], info[INFO_MISSING] = ROWS_MISSING, frame_faces[2 * j]
                info[INFO_MISSING + 1] = frame_faces[2 * j + 1]
                return
        if not found:
            # The discrete residual has a kink here, no root nearby: accepted when |f| < stall_tol.
            stalled = r < stall_tol
            info[INFO_CODE] = CONVERGED if stalled else FAILED
            info[INFO_STALLED] = 1.0 if stalled else 0.0
            return
        faces[:] = trial_faces
        barys[:, :] = trial_barys
        evals[:, :] = trial
        inputs[:, :] = trial_in
        r = r_found
        info[INFO_RESIDUAL] = r
    info[INFO_ITERATIONS] = max_iterations
    info[INFO_CODE] = FAILED


# -- Python interface --------------------------------------------------------------------------
def pack(arrays: ChainArrays, contacts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(surf (m,), faces (2 m,) global, barys (2 m, 3)) of a chain's contacts."""
    base = arrays.face_base
    surf = np.array([c.obstacle for c in contacts], np.int64)
    faces = np.array([int(p[0]) + int(base[c.obstacle]) for c in contacts for p in (c.P, c.Q)], np.int64)
    barys = np.array([p[1] for c in contacts for p in (c.P, c.Q)], np.float64).reshape(-1, 3)
    return surf, faces, barys


def unpack(arrays: ChainArrays, surf, faces, barys, evals, inputs) -> ChainEvaluation:
    """The :class:`ChainEvaluation` of a kernel's output (read-only views of its arrays)."""
    for a in (faces, barys, evals, inputs):
        a.setflags(write=False)
    local = (faces - np.repeat(arrays.face_base[surf], 2)).tolist()
    contacts, evs = [], []
    for j, k in enumerate(surf.tolist()):
        out, ins = evals[j], inputs[j]
        sides = out[OUT_SIDES:OUT_SIDES + 42].reshape(2, 7, 3)
        fP, fQ = local[2 * j], local[2 * j + 1]
        contacts.append(Contact._unchecked(k, (fP, barys[2 * j]), (fQ, barys[2 * j + 1])))
        length, linear, weight = out[OUT_LENGTH:OUT_WEIGHT + 1].tolist()
        evs.append(Evaluation(out[OUT_F:OUT_F + 4], None, Side(fP, ins[0:3], sides[0]), Side(fQ, ins[3:6], sides[1]),
                              length, linear, weight, JacobianState((fP, fQ), ins)))
    return ChainEvaluation(tuple(contacts), evs, evals[:, OUT_F:OUT_F + 4].ravel())


def _kernel_arrays(a: ChainArrays, dists, row_of) -> tuple:
    return (a.V, a.F, a.vertex_normals, a.face_normals, a.bary_inverse, a.gv_ptr, a.gv_idx, a.gv_val, dists, row_of,
            a.vertex_base, a.blend)


def evaluate_chain(models: list[ContactModel], contacts, O: np.ndarray, I: np.ndarray) -> ChainEvaluation:
    """Residuals of every contact of the chain (no Jacobian), by :func:`chain_kernel`."""
    contacts = tuple(contacts)
    if not contacts:
        return ChainEvaluation((), [], np.zeros(0))
    arrays = chain_arrays(list(models))
    surf, faces, barys = pack(arrays, contacts)
    O, I = np.array(O, np.float64), np.array(I, np.float64)  # writable copies: one compiled signature
    extra = np.zeros(0, np.int64)
    while True:
        evals, inputs = np.empty((len(contacts), OUT_SIZE)), np.empty((len(contacts), IN_SIZE))
        dists, row_of = arrays.distances(faces, surf, extra)
        r = chain_kernel(*_kernel_arrays(arrays, dists, row_of), surf, faces, barys, O, I, NEVER, evals, inputs)
        if r > -1.0 or np.isnan(r):
            return unpack(arrays, surf, faces, barys, evals, inputs)
        j = int(-r - 1.0)
        extra = np.concatenate([extra, faces[2 * j:2 * j + 2]])  # not reachable: the faces' rows are fetched


@dataclass
class NewtonOutcome:
    chain: ChainEvaluation
    converged: bool
    iterations: int
    stalled: bool = False  # converged at a kink of the residual (|f| < stall_tol, no descent left)


def newton_limits(models: list[ContactModel], contacts) -> tuple[float, float]:
    """(largest Newton step, mean edge length h for the kink probe) over the contacts' surfaces."""
    surfaces = [models[c.obstacle].surface for c in contacts]
    return (defaults.NEWTON_MAX_STEP * min(s.length_scale for s in surfaces),
            min(s.mean_edge_length for s in surfaces))


def newton_chain(models: list[ContactModel], contacts, O: np.ndarray, I: np.ndarray, *, tol: float,
                 max_iterations: int, chain: ChainEvaluation | None = None,
                 stall_tol: float | None = None) -> NewtonOutcome:
    """Newton with backtracking on |f| over every contact point of the chain (:func:`newton_kernel`).

    The residual is only piecewise smooth (barycentric interpolation changes
    formula across mesh edges), so a Newton direction computed on one side of
    an edge can fail to descend.  When backtracking fails, the Jacobian is
    taken once more just across the edge, a short way along the failed
    direction, and that direction is tried from the current point.  When that
    fails too, the discrete residual has no root nearby but a kink: the
    point is accepted (``stalled``) if |f| < ``stall_tol`` (default
    ``defaults.NEWTON_STALL_TOL``): f holds sines of the angles between the
    free segments and the surface's tangent directions, and a kink of angle
    theta changes the length only by about l theta**2 / 2.

    ``chain``, the evaluation at ``contacts`` when the caller has it, is not
    needed (the kernel evaluates the start itself, to the same numbers).
    """
    stall_tol = defaults.NEWTON_STALL_TOL if stall_tol is None else stall_tol
    contacts = tuple(contacts)
    if not contacts:
        return NewtonOutcome(ChainEvaluation((), [], np.zeros(0)), True, 0)
    arrays = chain_arrays(list(models))
    surf, faces0, barys0 = pack(arrays, contacts)
    limit, h = newton_limits(models, contacts)
    O, I = np.array(O, np.float64), np.array(I, np.float64)  # writable copies: one compiled signature
    extra = np.zeros(0, np.int64)
    info = np.empty(INFO_SIZE)
    m = len(contacts)
    while True:
        faces, barys = faces0.copy(), barys0.copy()
        evals, inputs = np.empty((m, OUT_SIZE)), np.empty((m, IN_SIZE))
        dists, row_of = arrays.distances(faces, surf, extra)
        newton_kernel(arrays.V, arrays.F, arrays.vertex_normals, arrays.face_normals, arrays.adjacency,
                      arrays.bary_inverse, arrays.gv_ptr, arrays.gv_idx, arrays.gv_val, dists, row_of,
                      arrays.vertex_base, arrays.blend, surf, faces, barys, O, I, float(tol), int(max_iterations),
                      float(stall_tol), float(limit), float(h), float(defaults.NEWTON_ARMIJO),
                      int(defaults.NEWTON_MAX_BACKTRACKS), float(defaults.NEWTON_KINK_PROBE),
                      int(defaults.WALK_MAX_CROSSINGS), 0, evals, inputs, info)
        if info[INFO_CODE] != ROWS_MISSING:
            break
        # Row-cache mode: the rows of the faces Newton reached, then the same run again.
        extra = np.concatenate([extra, info[INFO_MISSING:INFO_MISSING + 2].astype(np.int64)])
    return NewtonOutcome(unpack(arrays, surf, faces, barys, evals, inputs), bool(info[INFO_CODE] == CONVERGED),
                         int(info[INFO_ITERATIONS]), bool(info[INFO_STALLED]))
