"""The Marching initialization of paper §2.3 (eq. 15).

Each point starts on the surface closest to its endpoint and is moved, both
at once, by ``k * ell * (e1 T + e2 B)`` with

    e1 = (D x T) . B = -D . N,    e2 = -(D x T) . N = -D . B,

until ``|e| < tol`` at both points.

The paper's surfaces are of unit size and its step has no length unit.
wrapsim measures each component of the step in the length that would close
its angle, so that k keeps the paper's meaning on unit surfaces and Marching
stays stable elsewhere:

- along T, moving by s turns D and T together by about s (kappa + 1/|P - O|)
  (kappa the normal curvature), so ``ell_T = min(length_scale,
  2 / (kappa + 1/|P - O|))``: 1 on the unit sphere with endpoints at least a
  radius away (the paper's unit), the local scale on a thin bone shaft
  (kappa ~ 100/m), where a step in units of the whole bone overshoots;
- along B, moving P and Q apart by s turns the geodesic's tangents by about
  s/g (g the geodesic length), so that part of the step is measured in
  ``min(ell_T, 2 / (1/g + 1/|P - O|))`` (without it e2 oscillates with
  growing amplitude once the geodesic is short), while P and Q moving
  sideways together keep ``ell_T`` (with it, grazing cables, whose two e2
  point the same way, would creep at the scale of g).

kappa is the largest vertex curvature, interpolated (docs/results.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contact_model import ContactModel


@dataclass
class MarchResult:
    P: tuple[int, np.ndarray]
    Q: tuple[int, np.ndarray]
    iterations: int
    converged: bool
    error: float  # max(|e_P|, |e_Q|) at the returned points


def march(model: ContactModel, O: np.ndarray, I: np.ndarray, P: tuple[int, np.ndarray], Q: tuple[int, np.ndarray],
          *, step: float, tol: float, max_iterations: int) -> MarchResult:
    """Run Marching from (P, Q); returns the last points whether or not it converged."""
    surface = model.surface
    ell, kappa, F = surface.length_scale, surface.max_curvature, surface.faces
    walker = model.walker
    error = np.inf
    for iteration in range(max_iterations + 1):
        ev = model.evaluate(P, Q, O, I, jacobian=False)
        eP, eQ = -ev.f[:2], -ev.f[2:]
        error = max(float(np.hypot(*eP)), float(np.hypot(*eQ)))
        if error < tol:
            return MarchResult(P, Q, iteration, True, error)
        if iteration == max_iterations:
            break
        inv_g = 1.0 / max(ev.geodesic_length, 1e-12 * ell)
        along, across, ell_B = [], [], []
        for point, side, e, end in ((P, ev.P, eP, O), (Q, ev.Q, eQ, I)):
            k_here = float(point[1] @ kappa[F[point[0]]])
            inv_d = 1.0 / float(np.linalg.norm(side.x - end))
            ell_T = min(ell, 2.0 / (k_here + inv_d))
            along.append(e[0] * ell_T * side.T)
            across.append(e[1] * side.B)
            ell_B.append((ell_T, min(ell_T, 2.0 / (inv_g + inv_d))))
        # Sideways, P and Q moving together leave the chord's direction alone (scale ell_T);
        # moving apart turns it by the motion over g (scale limited by g).
        common, apart = 0.5 * (across[0] + across[1]), 0.5 * (across[0] - across[1])
        dP = along[0] + ell_B[0][0] * common + ell_B[0][1] * apart
        dQ = along[1] + ell_B[1][0] * common - ell_B[1][1] * apart
        (fP, bP, _), (fQ, bQ, _) = walker.walk(P[0], P[1], step * dP), walker.walk(Q[0], Q[1], step * dQ)
        P, Q = (fP, bP), (fQ, bQ)
    return MarchResult(P, Q, max_iterations, False, error)
