"""The Marching initialization of paper §2.3 (eq. 15).

Each point starts on the surface closest to its endpoint and is moved, both
at once, by ``k * ell * (e1 T + e2 B)`` with

    e1 = (D x T) . B = -D . N,    e2 = -(D x T) . N = -D . B,

until ``|e| < tol`` at both points.  ``ell`` is the surface's length scale
(1 on the unit spheres), which makes the step scale-covariant.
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
    move = step * model.surface.length_scale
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
        fP, bP, _ = frames.walk(P[0], P[1], move * (eP[0] * ev.P.T + eP[1] * ev.P.B))
        fQ, bQ, _ = frames.walk(Q[0], Q[1], move * (eQ[0] * ev.Q.T + eQ[1] * ev.Q.B))
        P, Q = (fP, bP), (fQ, bQ)
    return MarchResult(P, Q, max_iterations, False, error)
