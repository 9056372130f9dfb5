"""Running the solver the way the invariants need it: timed cold solves and warm-started motions.

These call only :func:`wrapsim.wrap` (the public API) and time each call with
``time.perf_counter``.
"""

from __future__ import annotations

import time

import numpy as np

from .cases import motion_endpoints


def timed_wrap(obstacle, origin, insertion, **options):
    """(result or the exception raised, seconds) of one wrapsim.wrap call."""
    import wrapsim

    t0 = time.perf_counter()
    try:
        r = wrapsim.wrap(obstacle, origin, insertion, **options)
    except Exception as e:  # noqa: BLE001 - a raised error is a finding, recorded as such
        return e, time.perf_counter() - t0
    return r, time.perf_counter() - t0


def warm_motion(obstacle, first, kind: str, steps: int, step_length: float, endpoint: str = "origin",
                **options) -> tuple[list, list[float]]:
    """Warm-started steps along a paper motion from the contact result ``first``.

    Each step is warm-started from the previous step's result (the last ok
    one when a step failed).  Returns the results, ``first`` included, and
    the seconds of each step.  A step that raises ends the motion (its
    exception is appended in place of a result).
    """
    track = motion_endpoints(obstacle, first, kind, steps, step_length, endpoint)
    results, seconds, warm = [first], [], first
    for O, I in track:
        r, t = timed_wrap(obstacle, O, I, warm_start=warm, **options)
        results.append(r)
        seconds.append(t)
        if isinstance(r, Exception):
            break
        if r.status.ok:
            warm = r
    return results, seconds


def endpoints_step(a, b) -> float:
    """|dO| + |dI| between two results (m)."""
    return float(np.linalg.norm(np.asarray(b.origin) - a.origin) + np.linalg.norm(np.asarray(b.insertion) - a.insertion))
