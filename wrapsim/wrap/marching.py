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
- along B, moving by s also turns T towards Q by about s/g (g the geodesic
  length), so ``ell_B = min(ell_T, 2 / (1/g + 1/|P - O|))``: without it e2
  oscillates with growing amplitude once the geodesic is short.

kappa is the largest vertex curvature, interpolated (docs/results.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .residual import WrapModel


@dataclass
class MarchResult:
    P: tuple[int, np.ndarray]
    Q: tuple[int, np.ndarray]
    iterations: int
    converged: bool
    error: float  # max(|e_P|, |e_Q|) at the returned points


def march(model: WrapModel, O: np.ndarray, I: np.ndarray, P: tuple[int, np.ndarray], Q: tuple[int, np.ndarray],
          *, step: float, tol: float, max_iterations: int) -> MarchResult:
    """Run Marching from (P, Q); returns the last points whether or not it converged."""
    surface = model.surface
    ell, kappa, F = surface.length_scale, surface.max_curvature, surface.faces
    frames = model.frames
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
        moves = []
        for point, side, e, end in ((P, ev.P, eP, O), (Q, ev.Q, eQ, I)):
            k_here = float(point[1] @ kappa[F[point[0]]])
            inv_d = 1.0 / float(np.linalg.norm(side.x - end))
            ell_T = min(ell, 2.0 / (k_here + inv_d))
            ell_B = min(ell_T, 2.0 / (inv_g + inv_d))
            moves.append(frames.walk(point[0], point[1], step * (e[0] * ell_T * side.T + e[1] * ell_B * side.B)))
        (fP, bP, _), (fQ, bQ, _) = moves
        P, Q = (fP, bP), (fQ, bQ)
    return MarchResult(P, Q, max_iterations, False, error)
