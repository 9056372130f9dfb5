"""A cable with any number of contact segments, on one mesh or several: the joint residual,
its Jacobian and Newton on all contact points together.

The cable is the chain ``O -> P_1 ~ Q_1 -> P_2 ~ Q_2 -> ... -> P_m ~ Q_m -> I``:
contact segment j runs on obstacle ``k_j`` from its entry P_j to its exit Q_j
along a surface geodesic, and free (straight) segments join O to P_1, Q_j to
P_{j+1} and Q_m to I.  Each contact segment has the paper's residual (eq. 2)
with its "endpoints" the points its free segments lead to (O or Q_{j-1} at
P_j, P_{j+1} or I at Q_j), as evaluated by
:class:`~wrapsim.wrap.contact_model.ContactModel`.  The free segments couple
neighbours: moving Q_{j-1} turns the direction D at P_j, and moving P_{j+1}
turns D at Q_j.  So the Jacobian of the stacked residual (4 m,) in the
parameters (u_P1, v_P1, u_Q1, v_Q1, ...) is block tridiagonal: the diagonal
4 x 4 blocks are the contact model's exact Jacobian, and the off-diagonal
couplings are

    d(D.N)/dE = -(N - (D.N) D) . Z / |X - E|,   d(D.B)/dE = -(B - (D.B) D) . Z / |X - E|

(D = (X - E)/|X - E|, Z the neighbour's in-plane motion).  With one contact
this is exactly the paper's problem.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import defaults
from .contact_model import ContactModel, Evaluation

#: A surface point: (face, barycentric coordinates).
SurfacePointLike = tuple  # (int, (3,) float)


@dataclass(frozen=True)
class Contact:
    """One contact segment of a chain: obstacle index, entry P and exit Q as (face, bary)."""

    obstacle: int
    P: SurfacePointLike
    Q: SurfacePointLike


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
    """xyz of a (face, bary) point."""
    return point[1] @ model.V[model.F[point[0]]]


def evaluate_chain(models: list[ContactModel], contacts, O: np.ndarray, I: np.ndarray) -> ChainEvaluation:
    """Residuals of every contact of the chain (no Jacobian)."""
    contacts = tuple(contacts)
    xs = [(position(models[c.obstacle], c.P), position(models[c.obstacle], c.Q)) for c in contacts]
    evs = []
    for j, c in enumerate(contacts):
        before = O if j == 0 else xs[j - 1][1]
        after = I if j == len(contacts) - 1 else xs[j + 1][0]
        evs.append(models[c.obstacle].evaluate(c.P, c.Q, before, after, jacobian=False))
    f = np.concatenate([ev.f for ev in evs]) if evs else np.zeros(0)
    return ChainEvaluation(contacts, evs, f)


def chain_jacobian(models: list[ContactModel], chain: ChainEvaluation) -> np.ndarray:
    """The exact Jacobian (4 m, 4 m) of the chain's residual (see the module docstring)."""
    m = len(chain.contacts)
    J = np.zeros((4 * m, 4 * m))
    evs = chain.evaluations
    for j, (c, ev) in enumerate(zip(chain.contacts, evs)):
        J[4 * j:4 * j + 4, 4 * j:4 * j + 4] = models[c.obstacle].jacobian(ev)
        if j > 0:  # D at P_j depends on Q_{j-1}
            _couple(J, 4 * j, ev.P, evs[j - 1].Q, 4 * (j - 1) + 2)
        if j < m - 1:  # D at Q_j depends on P_{j+1}
            _couple(J, 4 * j + 2, ev.Q, evs[j + 1].P, 4 * (j + 1))
    return J


def _couple(J: np.ndarray, row: int, side, neighbour, col: int) -> None:
    """Rows (D.N, D.B) of ``side`` against the (u, v) motions of the neighbouring point."""
    dist = float(np.linalg.norm(side.x - neighbour.x))
    if dist == 0.0:
        # Two contact points on top of each other: the free segment between them has no direction,
        # so the coupling is undefined; NaN makes Newton stop on this chain (newton_chain's guard).
        J[row:row + 2, col:col + 2] = np.nan
        return
    D, N, B = side.D, side.N, side.B
    for k, Z in enumerate((neighbour.Zu, neighbour.Zv)):
        J[row, col + k] = -((N - (D @ N) * D) @ Z) / dist
        J[row + 1, col + k] = -((B - (D @ B) * D) @ Z) / dist


def move_chain(models: list[ContactModel], contacts, frame: ChainEvaluation, delta: np.ndarray,
               alpha: float) -> tuple[Contact, ...]:
    """Walk every contact point by ``alpha * delta`` in the (u, v) frames of ``frame``."""
    out = []
    for j, (c, ev) in enumerate(zip(contacts, frame.evaluations)):
        walker = models[c.obstacle].walker
        d = alpha * delta[4 * j:4 * j + 4]
        fP, bP, _ = walker.walk(c.P[0], c.P[1], d[0] * ev.P.Zu + d[1] * ev.P.Zv)
        fQ, bQ, _ = walker.walk(c.Q[0], c.Q[1], d[2] * ev.Q.Zu + d[3] * ev.Q.Zv)
        out.append(Contact(c.obstacle, (fP, bP), (fQ, bQ)))
    return tuple(out)


@dataclass
class NewtonOutcome:
    chain: ChainEvaluation
    converged: bool
    iterations: int
    stalled: bool = False  # converged at a kink of the residual (|f| < stall_tol, no descent left)


def newton_chain(models: list[ContactModel], contacts, O: np.ndarray, I: np.ndarray, *, tol: float,
                 max_iterations: int, chain: ChainEvaluation | None = None,
                 stall_tol: float | None = None) -> NewtonOutcome:
    """Newton with backtracking on |f| over every contact point of the chain.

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
    """
    stall_tol = defaults.NEWTON_STALL_TOL if stall_tol is None else stall_tol
    contacts = tuple(contacts)
    if chain is None:
        chain = evaluate_chain(models, contacts, O, I)
    r = chain.residual_norm
    if not np.isfinite(r):  # a contact point on its neighbour: no direction D (no Newton either)
        return NewtonOutcome(chain, False, 0)
    limit = defaults.NEWTON_MAX_STEP * min(models[c.obstacle].surface.length_scale for c in contacts)
    h = min(models[c.obstacle].surface.mean_edge_length for c in contacts)
    for iteration in range(max_iterations + 1):
        if r < tol:
            return NewtonOutcome(chain, True, iteration)
        if iteration == max_iterations:
            break
        found = None
        frame = chain
        for attempt in range(2):
            J = chain_jacobian(models, frame)
            delta = _solve(J, chain.f)
            longest = float(np.abs(delta).max())
            if not np.isfinite(longest):
                break
            if longest > limit:
                delta *= limit / longest
                longest = limit
            alpha = 1.0
            for _ in range(defaults.NEWTON_MAX_BACKTRACKS + 1):
                moved = move_chain(models, contacts, frame, delta, alpha)
                trial = evaluate_chain(models, moved, O, I)
                r_trial = trial.residual_norm
                if r_trial < (1.0 - defaults.NEWTON_ARMIJO * alpha) * r:
                    found = (moved, trial, r_trial)
                    break
                alpha *= 0.5
            if found is not None or attempt == 1:
                break
            probe = min(1.0, defaults.NEWTON_KINK_PROBE * h / max(longest, 1e-300))
            frame = evaluate_chain(models, move_chain(models, contacts, frame, delta, probe), O, I)
        if found is None:
            stalled = r < stall_tol
            return NewtonOutcome(chain, stalled, iteration, stalled)
        contacts, chain, r = found
    return NewtonOutcome(chain, False, max_iterations)


def _solve(J: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The Newton step, least squares where J is singular; NaN where there is none (a
    non-finite J or f, e.g. a contact point on its neighbour: the caller stops on it)."""
    if not (np.all(np.isfinite(J)) and np.all(np.isfinite(f))):
        return np.full(len(f), np.nan)
    try:
        delta = np.linalg.solve(J, -f)
        if np.all(np.isfinite(delta)):
            return delta
    except np.linalg.LinAlgError:
        pass
    try:
        return np.linalg.lstsq(J, -f, rcond=None)[0]
    except np.linalg.LinAlgError:  # SVD did not converge
        return np.full(len(f), np.nan)
