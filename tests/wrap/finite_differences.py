"""The contact model's Jacobian by central differences, for the tests of its exact Jacobian."""

import numpy as np


def fd_jacobian(model, P, Q, O, I, ev, eps: float) -> np.ndarray:
    """Central differences of f along the walks by +-eps Zu, Zv at P and Q (the parameters of eq. 3)."""
    J = np.zeros((4, 4))
    moves = [(0, ev.P.Zu), (0, ev.P.Zv), (1, ev.Q.Zu), (1, ev.Q.Zv)]
    for col, (which, Z) in enumerate(moves):
        f = []
        for sign in (1.0, -1.0):
            point = P if which == 0 else Q
            moved = model.walker.walk(point[0], point[1], sign * eps * Z)[:2]
            args = (moved, Q) if which == 0 else (P, moved)
            f.append(model.evaluate(*args, O, I, jacobian=False).f)
        J[:, col] = (f[0] - f[1]) / (2 * eps)
    return J
