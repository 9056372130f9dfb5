"""The common warm step on one convex mesh, compiled: one kernel from the warm start to the path.

A warm step of :func:`wrapsim.wrap.solver.wrap_meshes` whose contact topology
does not change is, in order: the endpoints' clearance (:func:`check_outside`
from the last step's bound), the face the segment O-I meets (kept for the next
step and the cold fallback), the predictor (the contact points walked on by
their last displacement when that lowers the residual, ``solver._predict``),
Newton on the chain (:func:`~wrapsim.wrap.chain.newton_kernel`), the settle's
checks (a contact folding back, D.T <= 0, or short enough to lift off while its
neighbours see each other past it; on one convex surface no free segment can
enter it, since each ends tangent to it), the verification with the free
segments checked (``verify.path_failure``), the segments' lengths and the
continuity test (``solver._continuous``).  On one convex surface the warm
path's grazing probe never switches (``_Solver._shortcut`` skips convex
surfaces), so that is the whole step.

:func:`warm_step_kernel` does all of it over the arrays the contact, walk and
locator kernels already take, and returns :data:`OK` with the path,
:data:`LIFTED` when the one contact lifted off and the path is the segment O-I
(what the settle makes of it), or the first thing it met that is not the plain
case (:data:`FALLBACK_REASONS`): then the caller runs the Python path from the
same inputs, whose settle handles it (so the behaviour there is unchanged).
:func:`warm_steps_kernel` is the same over many cables (:func:`wrapsim.wrap_many`).

The warm start comes with its own last evaluation (``seed_evals``): only the
terms that depend on the endpoints are evaluated again
(:func:`~wrapsim.wrap.chain.chain_ends`), and the warm start's endpoints,
length and clearances (``before``) are its result row's first values.
"""

from __future__ import annotations

import weakref

import numpy as np
from numba.core import types
from numba.experimental import structref

from .. import defaults
from ..compiled import frozen, kernel
from ..mesh.locate import _signed, segment_hit_kernel
from .cache import model_of
from .chain import (CONVERGED, INFO_CODE, INFO_ITERATIONS, INFO_RESIDUAL, INFO_SIZE, INFO_STALLED, chain_arrays,
                    chain_ends, chain_kernel, newton_kernel, norm, positions)
from .contact_model import IN_SIZE, NEVER, OUT_F, OUT_LENGTH, OUT_LINEAR, OUT_SIDES, OUT_SIZE, OUT_WEIGHT
from .verify import bounds, clip_kernel
from .walker import walk_kernel

#: Outcome codes of :func:`warm_step_kernel`: the path (OK), the one contact lifted off and the path the
#: segment O-I (LIFTED), or what is handed to the Python path.
OK, NEAR_SURFACE, NEWTON, TOPOLOGY, INVALID, JUMP, LIFTED = 0, 1, 2, 3, 4, 5, 6
#: What each code other than OK and LIFTED hands to the Python path.
FALLBACK_REASONS = {NEAR_SURFACE: "an endpoint needs the exact inside test", NEWTON: "Newton did not converge",
                    TOPOLOGY: "a contact folds back or lifts off", INVALID: "the path fails verification",
                    JUMP: "the length jumped (another branch)"}

# Layout of the float parameters ``fparams``.
(P_TOL, P_STALL_TOL, P_LIMIT, P_H, P_ARMIJO, P_KINK_PROBE, P_LIFT_OFF, P_VERIFY_RTOL, P_LENGTH_SCALE, P_MARGIN,
 P_LIPSCHITZ_RTOL, P_LIPSCHITZ_LTOL, P_SIZE) = range(13)
# ... the integer ones ``iparams``.
I_MAX_ITERATIONS, I_MAX_BACKTRACKS, I_MAX_CROSSINGS, I_LINEAR, I_SIZE = range(5)
# ... per cable, the warm start in ``before``: its O, I, length and the two clearances (``B_*``) ...
B_O, B_I, B_LENGTH, B_CLEAR, B_SIZE = 0, 3, 6, 7, 9
# ... and the float results in ``result``: first this step's own ``before`` for the next step (O, I, length,
# clearances in the layout ``B_*``), then the residual, the heat weight and the end directions e_O, e_I.
R_O, R_I, R_LENGTH, R_CLEAR, R_RESIDUAL, R_WEIGHT, R_EO, R_EI, R_SIZE = 0, 3, 6, 7, 9, 10, 11, 14, 17
# Integer results ``iresult``: code, segment-hit face, Newton iterations, stalled, predicted.
IR_CODE, IR_HIT, IR_ITERATIONS, IR_STALLED, IR_SIZE = 0, 1, 2, 3, 4


@structref.register
class SurfaceArraysType(types.StructRef):
    """numba type of :class:`SurfaceArrays`."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class SurfaceArrays(structref.StructRefProxy):
    """The arrays and parameters the warm-step kernels take for one surface and one set of options,
    as one kernel argument: numba's dispatch costs about 0.1 µs per argument, and there are 22
    (:class:`WarmStep` builds it; its fields are the kernels' parameters of the same names)."""


SURFACE_FIELDS = ("V", "F", "vertex_normals", "face_normals", "adjacency", "bary_inverse", "gv_ptr", "gv_idx", "gv_val",
                  "dists", "row_of", "vertex_base", "blend", "boxes", "nodes", "order", "pad", "around_start", "around",
                  "bounds", "fparams", "iparams")
structref.define_proxy(SurfaceArrays, SurfaceArraysType, list(SURFACE_FIELDS))


@kernel
def _clearance(V, F, boxes, nodes, order, face_normals, vertex_normals, adjacency, x, previous, clearance, margin):
    """``check_outside``: a lower bound on x's distance to the surface from the last step's (``previous``
    point, ``clearance``), else the exact signed distance; -1 when x is within ``margin`` of the
    surface or inside (the Python path raises)."""
    bound = clearance - norm(x - previous)
    if bound > max(margin, 0.25 * clearance):
        return bound
    out = _signed(V, F, boxes, nodes, order, face_normals, vertex_normals, adjacency, x[0], x[1], x[2])
    d = out[9] * np.sqrt(out[5])
    return d if d > margin else -1.0


@kernel
def _hit(V, F, boxes, nodes, order, pad, around_start, around, bounds, near, a, b):
    """The face the clipped segment a-b meets (faces around ``near`` first), or -1 (``_segment_hit``)."""
    lo, hi = clip_kernel(bounds, a, b)
    if lo > hi:
        return -1
    d0, d1, d2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    return segment_hit_kernel(V, F, boxes, nodes, order, pad, around_start, around, near,
                              a[0] + lo * d0, a[1] + lo * d1, a[2] + lo * d2,
                              a[0] + hi * d0, a[1] + hi * d1, a[2] + hi * d2)


@kernel
def predict_kernel(V, F, vertex_normals, face_normals, adjacency, bary_inverse, gv_ptr, gv_idx, gv_val, dists, row_of,
                   vertex_base, blend, surf, faces, barys, previous, has_previous, seed_evals, has_seed, O, I,
                   max_crossings, jacobian_from, evals, inputs):
    """The warm-start predictor (:func:`wrapsim.wrap.solver._predict`): walk each contact point on by
    its last displacement (from ``previous``, when ``has_previous``) and keep that when it lowers the
    chain's residual.

    ``faces``/``barys`` hold the warm start's contacts on entry and the prediction or the warm start
    on return; ``previous`` is overwritten with the warm start's positions.  ``seed_evals``, when
    ``has_seed``, is the warm start's own evaluation (at its endpoints; the last step's output):
    the warm start is then evaluated at O and I by :func:`~wrapsim.wrap.chain.chain_ends`, to the
    same numbers as a full evaluation.  Returns 1 (predicted; ``evals``/``inputs`` hold its
    evaluation, with the Jacobians of the contacts whose |f_j| is at least ``jacobian_from``, which
    Newton starts with), 2 (the warm start kept, evaluated without them), 0 (no prediction: no
    previous step or a point that did not move; nothing evaluated), or -1 - j when the distance rows
    of contact j (of the warm start or the prediction left in ``faces``) were missing.
    """
    m = surf.shape[0]
    xs = positions(V, F, faces, barys)
    seed_faces = faces.copy()
    seed_barys = barys.copy()
    code = 1 if has_previous else 0
    r_seed = 0.0
    if has_previous:
        for p in range(2 * m):
            z0, z1, z2 = xs[p, 0] - previous[p, 0], xs[p, 1] - previous[p, 1], xs[p, 2] - previous[p, 2]
            if z0 == 0.0 and z1 == 0.0 and z2 == 0.0:
                code = 0
                break
            f, b0, b1, b2, _ = walk_kernel(V, F, face_normals, adjacency, bary_inverse, faces[p], barys[p, 0],
                                           barys[p, 1], barys[p, 2], z0, z1, z2, max_crossings)
            faces[p] = f
            barys[p, 0], barys[p, 1], barys[p, 2] = b0, b1, b2
    if has_seed:
        evals[:, :] = seed_evals
        r_seed = chain_ends(V, F, seed_faces, seed_barys, O, I, evals, inputs)
        if code == 0:
            code = 2
    elif code == 1:
        r_seed = chain_kernel(V, F, vertex_normals, face_normals, bary_inverse, gv_ptr, gv_idx, gv_val, dists,
                              row_of, vertex_base, blend, surf, seed_faces, seed_barys, O, I, NEVER, evals, inputs)
    if code == 1:
        if r_seed <= -1.0:
            code = int(r_seed)
        else:
            trial = np.empty((m, OUT_SIZE))
            trial_in = np.empty((m, IN_SIZE))
            r_pred = chain_kernel(V, F, vertex_normals, face_normals, bary_inverse, gv_ptr, gv_idx, gv_val, dists,
                                  row_of, vertex_base, blend, surf, faces, barys, O, I, jacobian_from, trial,
                                  trial_in)
            if r_pred <= -1.0:
                code = int(r_pred)
            elif r_pred < r_seed:
                evals[:, :] = trial
                inputs[:, :] = trial_in
            else:
                code = 2
    if code == 0 or code == 2:
        faces[:] = seed_faces
        barys[:, :] = seed_barys
    previous[:, :] = xs
    return code


@kernel
def warm_step_kernel(surface, O, I, before, previous, has_previous, seed_evals, has_seed, hit_before, faces, barys,
                     evals, inputs, geodesics, result, iresult):
    """One warm step on one convex surface (module docstring).

    ``faces`` (2 m,) / ``barys`` (2 m, 3): the warm start's contacts on entry, the path's on return;
    ``previous`` (2 m, 3): the positions of the warm start's own warm start (``has_previous``);
    ``seed_evals`` (m, OUT_SIZE): the warm start's evaluation, its last step's ``evals`` (``has_seed``);
    ``before``: the warm start's endpoints, length and clearances (layout ``B_*``; its ``result[:B_SIZE]``
    when it was a compiled step); ``hit_before``: the face O-I met last step (-1: none).  On return
    ``evals``/``inputs`` hold the chain's evaluations, ``geodesics`` (m,) the reported geodesic
    lengths (``solver._segments``), ``result`` (``R_*``) and ``iresult``
    (``IR_*``) the rest; ``previous`` is overwritten with the warm start's contact positions.
    ``surface`` is the :class:`SurfaceArrays`.
    """
    V, F, vertex_normals, face_normals, adjacency = (surface.V, surface.F, surface.vertex_normals,
                                                     surface.face_normals, surface.adjacency)
    bary_inverse, gv_ptr, gv_idx, gv_val, dists = (surface.bary_inverse, surface.gv_ptr, surface.gv_idx,
                                                   surface.gv_val, surface.dists)
    row_of, vertex_base, blend, boxes, nodes = (surface.row_of, surface.vertex_base, surface.blend, surface.boxes,
                                                surface.nodes)
    order, pad, around_start, around, bounds = (surface.order, surface.pad, surface.around_start, surface.around,
                                                surface.bounds)
    fparams, iparams = surface.fparams, surface.iparams
    m = faces.shape[0] // 2
    for c in range(3):
        result[R_O + c], result[R_I + c] = O[c], I[c]
    iresult[IR_CODE], iresult[IR_HIT], iresult[IR_ITERATIONS], iresult[IR_STALLED] = NEAR_SURFACE, -1, 0, 0
    margin = fparams[P_MARGIN]
    for e in range(2):
        x = O if e == 0 else I
        x0 = before[B_O:B_O + 3] if e == 0 else before[B_I:B_I + 3]
        c = _clearance(V, F, boxes, nodes, order, face_normals, vertex_normals, adjacency, x, x0,
                       before[B_CLEAR + e], margin)
        if c < 0.0:
            return
        result[R_CLEAR + e] = c
    same = O[0] == I[0] and O[1] == I[1] and O[2] == I[2]
    iresult[IR_HIT] = -1 if same else _hit(V, F, boxes, nodes, order, pad, around_start, around, bounds, hit_before,
                                           O, I)
    if m == 0:  # a straight warm start: still straight unless O-I now meets the surface (a touch-down)
        if iresult[IR_HIT] >= 0:
            iresult[IR_CODE] = TOPOLOGY
            return
        result[R_LENGTH] = norm(I - O)
        iresult[IR_CODE] = OK
        return
    surf = np.zeros(m, np.int64)
    predicted = predict_kernel(V, F, vertex_normals, face_normals, adjacency, bary_inverse, gv_ptr, gv_idx, gv_val,
                               dists, row_of, vertex_base, blend, surf, faces, barys, previous, has_previous,
                               seed_evals, has_seed, O, I, iparams[I_MAX_CROSSINGS], fparams[P_TOL] / np.sqrt(m),
                               evals, inputs)
    info = np.empty(INFO_SIZE)
    evaluated = 1 if predicted > 0 else 0  # evals hold the start's evaluation
    newton_kernel(V, F, vertex_normals, face_normals, adjacency, bary_inverse, gv_ptr, gv_idx, gv_val, dists,
                  row_of, vertex_base, blend, surf, faces, barys, O, I, fparams[P_TOL], iparams[I_MAX_ITERATIONS],
                  fparams[P_STALL_TOL], fparams[P_LIMIT], fparams[P_H], fparams[P_ARMIJO], iparams[I_MAX_BACKTRACKS],
                  fparams[P_KINK_PROBE], iparams[I_MAX_CROSSINGS], evaluated, evals, inputs, info)
    iresult[IR_ITERATIONS] = int(info[INFO_ITERATIONS])
    iresult[IR_STALLED] = int(info[INFO_STALLED])
    result[R_RESIDUAL] = info[INFO_RESIDUAL]
    if info[INFO_CODE] != CONVERGED:
        iresult[IR_CODE] = NEWTON
        return
    # The settle's lift-off test (following the branch): folds back, or short with a clear bypass.  The
    # one contact of a cable whose segment O-I clears the surface lifts off to that segment; anything
    # else (a contact of several lifting off, a fold with O-I blocked) is the Python settle's.
    no_face = -1 if m > 0 else hit_before  # -1 as a run-time int (one compile of _hit)
    xs = positions(V, F, faces, barys)  # the contact points as the settle's _ends computes them
    for j in range(m):
        P, Q = OUT_SIDES, OUT_SIDES + 21
        if np.dot(evals[j, P + 12:P + 15], evals[j, P + 6:P + 9]) <= 0.0 or \
                np.dot(evals[j, Q + 12:Q + 15], evals[j, Q + 6:Q + 9]) <= 0.0:
            if m == 1 and iresult[IR_HIT] < 0:
                _lift_off(O, I, before, fparams, result, iresult)
            else:
                iresult[IR_CODE] = TOPOLOGY
            return
        if evals[j, OUT_LENGTH] > fparams[P_LIFT_OFF]:
            continue
        a = O if j == 0 else xs[2 * j - 1]
        b = I if j == m - 1 else xs[2 * j + 2]
        if _hit(V, F, boxes, nodes, order, pad, around_start, around, bounds, no_face, a, b) < 0:
            if m == 1:  # its neighbours O and I see each other past it: the segment O-I
                _lift_off(O, I, before, fparams, result, iresult)
            else:
                iresult[IR_CODE] = TOPOLOGY  # its neighbours see each other past it: it lifts off
            return
    # Verification (verify.path_failure; every free segment ends tangent to the convex surface), lengths.
    rtol = fparams[P_VERIFY_RTOL]
    iresult[IR_CODE] = INVALID
    free = 0.0
    geodesic = 0.0
    for j in range(m):
        for s in range(2):
            p = 2 * j + s
            at = OUT_SIDES + 21 * s
            total = barys[p, 0] + barys[p, 1] + barys[p, 2]
            if min(barys[p, 0], min(barys[p, 1], barys[p, 2])) < -rtol or abs(total - 1.0) > rtol:
                return
            if norm(xs[p] - evals[j, at:at + 3]) > rtol * fparams[P_LENGTH_SCALE]:
                return
        chord = norm(evals[j, OUT_SIDES + 21:OUT_SIDES + 24] - evals[j, OUT_SIDES:OUT_SIDES + 3])
        g = evals[j, OUT_LINEAR] if iparams[I_LINEAR] else evals[j, OUT_LENGTH]
        g = max(g, chord)
        geodesics[j] = g
        geodesic += g
        a = O if j == 0 else evals[j - 1, OUT_SIDES + 21:OUT_SIDES + 24]
        b = evals[j, OUT_SIDES:OUT_SIDES + 3]
        free += norm(b - a)
    last = evals[m - 1, OUT_SIDES + 21:OUT_SIDES + 24]
    free += norm(I - last)
    length = free + geodesic
    direct = norm(I - O)
    if length < direct * (1.0 - rtol):
        return
    if not _continues(length, O, I, before, fparams):
        iresult[IR_CODE] = JUMP
        return
    result[R_LENGTH] = length
    weight = np.inf
    for j in range(m):
        weight = min(weight, evals[j, OUT_WEIGHT])
    result[R_WEIGHT] = weight
    first = evals[0, OUT_SIDES:OUT_SIDES + 3]
    for e in range(2):  # WrapResult.directions
        u = first - O if e == 0 else I - last
        n = norm(u)
        at = R_EO if e == 0 else R_EI
        result[at:at + 3] = u / n if n > 0.0 else np.zeros(3)
    iresult[IR_CODE] = OK


@kernel
def _continues(length, O, I, before, fparams):
    """The continuity test (``solver._continuous``): ``length`` is within the step's Lipschitz bound
    of the warm start's."""
    bound = norm(O - before[B_O:B_O + 3]) + norm(I - before[B_I:B_I + 3])
    L0 = before[B_LENGTH]
    return abs(length - L0) <= bound * (1.0 + fparams[P_LIPSCHITZ_RTOL]) + fparams[P_LIPSCHITZ_LTOL] * L0


@kernel
def _lift_off(O, I, before, fparams, result, iresult):
    """The path after the one contact lifted off: the segment O-I, which clears the surface, if its
    length continues the warm start's; else JUMP."""
    length = norm(I - O)
    if not _continues(length, O, I, before, fparams):
        iresult[IR_CODE] = JUMP
        return
    result[R_LENGTH] = length
    iresult[IR_CODE] = LIFTED


@kernel
def warm_steps_kernel(surface, live, origins, insertions, befores, previous, has_previous, seed_evals, has_seed,
                      hits_before, starts, faces, barys, evals, inputs, geodesics, results, iresults):
    """:func:`warm_step_kernel` for every cable k of a batch with ``live[k]``: its contacts are
    ``starts[k]:starts[k + 1]`` of the per-contact arrays (``evals``, ``inputs``, ``geodesics``; twice
    that of the per-point ``faces``, ``barys``, ``previous``; ``seed_evals`` is per contact too), its
    endpoints, warm start and results row k of the others."""
    for k in range(origins.shape[0]):
        a, b = starts[k], starts[k + 1]
        if not live[k]:
            iresults[k, IR_CODE] = TOPOLOGY  # no warm state to follow: the Python path
            continue
        warm_step_kernel(surface, origins[k], insertions[k], befores[k], previous[2 * a:2 * b], has_previous[k],
                         seed_evals[a:b], has_seed[k], hits_before[k], faces[2 * a:2 * b], barys[2 * a:2 * b],
                         evals[a:b], inputs[a:b], geodesics[a:b], results[k], iresults[k])


# -- Python interface --------------------------------------------------------------------------
class WarmStep:
    """The kernels' arrays and parameters for one surface and one set of options (:func:`prepare`)."""

    def __init__(self, surface, model, opts):
        arrays = chain_arrays([model])
        dists, row_of = arrays.distances(np.zeros(0, np.int64), np.zeros(0, np.int64))
        locator = surface.locator
        boxes, nodes, order, pad = locator.bvh
        values = (arrays.V, arrays.F, arrays.vertex_normals, arrays.face_normals, arrays.adjacency,
                  arrays.bary_inverse, arrays.gv_ptr, arrays.gv_idx, arrays.gv_val, dists, row_of,
                  arrays.vertex_base, arrays.blend, boxes, nodes, order, float(pad), locator.around_start,
                  locator.around, bounds(surface))
        h = surface.mean_edge_length
        fparams = np.empty(P_SIZE)
        fparams[P_TOL], fparams[P_STALL_TOL] = opts.tol, defaults.WARM_STALL_TOL
        fparams[P_LIMIT], fparams[P_H] = defaults.NEWTON_MAX_STEP * surface.length_scale, h
        fparams[P_ARMIJO], fparams[P_KINK_PROBE] = defaults.NEWTON_ARMIJO, defaults.NEWTON_KINK_PROBE
        fparams[P_LIFT_OFF], fparams[P_VERIFY_RTOL] = defaults.LIFT_OFF_PROBE * h, defaults.VERIFY_RTOL
        fparams[P_LENGTH_SCALE], fparams[P_MARGIN] = surface.length_scale, defaults.ON_SURFACE_RTOL * h
        fparams[P_LIPSCHITZ_RTOL], fparams[P_LIPSCHITZ_LTOL] = defaults.WARM_LIPSCHITZ_RTOL, defaults.WARM_LIPSCHITZ_LTOL
        iparams = np.empty(I_SIZE, np.int64)
        iparams[I_MAX_ITERATIONS], iparams[I_MAX_BACKTRACKS] = opts.max_iterations, defaults.NEWTON_MAX_BACKTRACKS
        iparams[I_MAX_CROSSINGS] = defaults.WALK_MAX_CROSSINGS
        iparams[I_LINEAR] = opts.length_interpolation == "linear"
        self.arrays = SurfaceArrays(*values, frozen(fparams, np.float64), frozen(iparams, np.int64))

    def run(self, O, I, before, previous, has_previous: bool, seed_evals, hit_before: int, faces, barys):
        """One cable: (evals, inputs, geodesics, result, iresult), read-only, or the reason (str) the
        Python path takes over.  ``faces``, ``barys`` and ``previous`` are overwritten (module
        docstring); ``seed_evals`` is the warm start's read-only ``evals`` or None."""
        m = len(faces) // 2
        evals, inputs, geodesics = np.empty((m, OUT_SIZE)), np.empty((m, IN_SIZE)), np.empty(m)
        result, iresult = np.empty(R_SIZE), np.empty(IR_SIZE, np.int64)
        has_seed = seed_evals is not None
        warm_step_kernel(self.arrays, O, I, before, previous, bool(has_previous), seed_evals if has_seed else NO_SEED,
                         has_seed, int(hit_before), faces, barys, evals, inputs, geodesics, result, iresult)
        code = int(iresult[IR_CODE])
        if code != OK and code != LIFTED:
            return FALLBACK_REASONS[code]
        for a in (faces, barys, evals, inputs, geodesics, result):
            a.setflags(write=False)
        return evals, inputs, geodesics, result, iresult

    def run_many(self, live, origins, insertions, befores, previous, has_previous, seed_evals, has_seed, hits_before,
                 starts, faces, barys):
        """Every cable of a batch (:func:`warm_steps_kernel`): (evals, inputs, geodesics, results,
        iresults), the cables' rows as in the kernel (``seed_evals`` read-only)."""
        n_contacts = int(starts[-1])
        evals, inputs = np.empty((n_contacts, OUT_SIZE)), np.empty((n_contacts, IN_SIZE))
        geodesics = np.empty(n_contacts)
        n = len(origins)
        results, iresults = np.empty((n, R_SIZE)), np.empty((n, IR_SIZE), np.int64)
        warm_steps_kernel(self.arrays, live, origins, insertions, befores, previous, has_previous, seed_evals, has_seed,
                          hits_before, starts, faces, barys, evals, inputs, geodesics, results, iresults)
        return evals, inputs, geodesics, results, iresults


#: ``seed_evals`` when there is none (read-only, as the warm starts' are: one compiled signature).
NO_SEED = frozen(np.zeros((0, OUT_SIZE)), np.float64)

_STEPS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def prepare(surface, opts) -> WarmStep | None:
    """The surface's :class:`WarmStep` for these options and the defaults as they are now (cached: a
    surface's distance matrix never changes once built); None in row-cache mode (no matrix)."""
    key = (defaults.WARM_STALL_TOL, defaults.NEWTON_MAX_STEP, defaults.NEWTON_ARMIJO, defaults.NEWTON_KINK_PROBE,
           defaults.LIFT_OFF_PROBE, defaults.VERIFY_RTOL, defaults.ON_SURFACE_RTOL, defaults.WARM_LIPSCHITZ_RTOL,
           defaults.WARM_LIPSCHITZ_LTOL, defaults.NEWTON_MAX_BACKTRACKS, defaults.WALK_MAX_CROSSINGS)
    hit = _STEPS.get(surface)
    if hit is None or not (hit[0] is opts or hit[0] == opts) or hit[1] != key:
        model = model_of(surface)
        if model.matrix_rows() is None:
            return None
        hit = _STEPS[surface] = (opts, key, WarmStep(surface, model, opts))
    return hit[2]


__all__ = ["warm_step_kernel", "warm_steps_kernel", "OK", "LIFTED", "FALLBACK_REASONS", "IN_SIZE", "OUT_F", "OUT_SIZE",
           "P_SIZE", "I_SIZE", "B_SIZE", "R_SIZE", "IR_SIZE", "prepare", "WarmStep"]
