"""Continuity along a motion: the 1-Lipschitz property and the Scholz rate.

The shortest path's length is 1-Lipschitz in each endpoint, so between two
steps ``|L(k+1) - L(k)| <= |O(k+1) - O(k)| + |I(k+1) - I(k)|``.  A
discretized solver may exceed that only by its own error's change over the
step, which :func:`lipschitz_slack` bounds (see there).  On smooth shapes
the central finite difference of L matches ``rate(v_O, v_I)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Relative slack on the step |dO| + |dI|: the heat-method geodesic error (<= 1 % of the geodesic,
#: issue 9 §5) changes across one step by at most about that fraction of the geodesic's own change,
#: which is at most the step; 2 % doubles it for safety.
STEP_RTOL = 0.02
#: Absolute slack as a fraction of the length: rounding and the Newton tolerance.
LENGTH_RTOL = 1e-6


def lipschitz_slack(L0: float, L1: float, step: float) -> float:
    """Allowed excess of |L1 - L0| over the endpoints' displacement ``step`` (m)."""
    return STEP_RTOL * step + LENGTH_RTOL * max(abs(L0), abs(L1))


@dataclass(frozen=True)
class Jump:
    """One step breaking the Lipschitz bound: |dL| against |dO| + |dI|."""

    step: int
    dL: float
    bound: float
    slack: float

    @property
    def excess(self) -> float:
        return abs(self.dL) - self.bound


def _ok_pairs(results):
    """(index of the earlier result, earlier ok result, later ok result) over consecutive ok results.

    Failed steps in between are skipped: the later ok result is compared with
    the last ok one before it, over the endpoints' whole displacement, so a
    jump hidden behind a failure still counts.
    """
    prev, i_prev = None, -1
    for k, r in enumerate(results):
        if not r.status.ok:
            continue
        if prev is not None:
            yield i_prev, prev, r
        prev, i_prev = r, k


def lipschitz_violations(results, slack=lipschitz_slack) -> list[Jump]:
    """Steps between consecutive ok results whose length change exceeds the displacement plus the slack.

    Parameters
    ----------
    results : sequence of WrapResult
        Consecutive results of one motion (failed ones are skipped, see _ok_pairs).
    slack : callable (L0, L1, step) -> float

    Returns
    -------
    list of Jump, ``step`` = index of the earlier result of the pair.
    """
    out = []
    for k, a, b in _ok_pairs(results):
        step = float(np.linalg.norm(np.asarray(b.origin) - a.origin) + np.linalg.norm(np.asarray(b.insertion) - a.insertion))
        dL = float(b.length - a.length)
        s = slack(a.length, b.length, step)
        if abs(dL) > step + s:
            out.append(Jump(k, dL, step, s))
    return out


def largest_jump(results) -> tuple[float, float]:
    """The largest |dL| / (|dO| + |dI|) between consecutive ok results, and that step's |dL| (m)."""
    best = (0.0, 0.0)
    for _, a, b in _ok_pairs(results):
        step = float(np.linalg.norm(np.asarray(b.origin) - a.origin) + np.linalg.norm(np.asarray(b.insertion) - a.insertion))
        dL = abs(float(b.length - a.length))
        ratio = dL / step if step > 0 else (math.inf if dL > 0 else 0.0)
        if ratio > best[0]:
            best = (ratio, dL)
    return best


def rate_errors(results, dt: float, v_origin, v_insertion=(0.0, 0.0, 0.0)) -> np.ndarray:
    """|central difference of L - result.rate(v_O, v_I)| at each interior step whose neighbours are ok.

    Steps with topology events at k-1, k or k+1 are skipped (the rate may jump there).
    """
    if dt <= 0:
        raise ValueError(f"dt must be positive; got {dt}")
    out = []
    for k in range(1, len(results) - 1):
        a, r, b = results[k - 1], results[k], results[k + 1]
        if not (a.status.ok and r.status.ok and b.status.ok) or a.events or r.events or b.events:
            continue
        fd = (b.length - a.length) / (2.0 * dt)
        out.append(abs(fd - r.rate(v_origin, v_insertion)))
    return np.array(out)


def contact_jumps(results, scale: float, factor: float = 20.0, floor: float = 0.1) -> list[int]:
    """Steps k -> k+1 where the first entry or last exit moves far more than the endpoints.

    A move of the contact points larger than ``max(factor * (|dO| + |dI|),
    floor * scale)`` means the cable went to another side of the obstacle:
    a side switch (legitimate when the branch ended, then it must be
    Lipschitz-continuous in length) or a lost branch.
    """
    out = []
    for k in range(len(results) - 1):
        a, b = results[k], results[k + 1]
        if not (a.status.ok and b.status.ok and a.segments and b.segments):
            continue
        step = float(np.linalg.norm(np.asarray(b.origin) - a.origin) + np.linalg.norm(np.asarray(b.insertion) - a.insertion))
        move = float(np.linalg.norm(np.asarray(b.segments[0].entry.xyz) - a.segments[0].entry.xyz)
                     + np.linalg.norm(np.asarray(b.segments[-1].exit.xyz) - a.segments[-1].exit.xyz))
        if move > max(factor * step, floor * scale):
            out.append(k)
    return out
