"""Continuity metrics of one episode: how smoothly the length changes under motion.

The length's finite-difference rate ``(L_k - L_{k-1}) / dt`` is a backward
difference, centred half a step back, so it is compared with the analytic
rates averaged over the same step, ``(r_k + r_{k-1}) / 2`` (exact for a
length quadratic in time); the first step is compared with its end rate
alone, since the rate logged at reset has no velocity yet.  Errors are also given relative to the endpoint
speed ``|v_O| + |v_I|`` (its largest value in the episode), an upper bound of
``|dL/dt|``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import LogError


@dataclass(frozen=True)
class Continuity:
    """Continuity figures of one episode (SI units; ``*_rel`` divided by the endpoint speed).

    ``None`` where the episode has no reference solution or too few steps.
    """

    steps: int
    speed: float
    fd_vs_scholz_max: float | None
    fd_vs_scholz_rms: float | None
    fd_vs_scholz_max_rel: float | None
    fd_vs_scholz_rms_rel: float | None
    fd_vs_ref_max: float | None
    fd_vs_ref_rms: float | None
    fd_vs_ref_max_rel: float | None
    fd_vs_ref_rms_rel: float | None
    max_rate_jump: float | None
    max_rate_jump_rel: float | None
    length_error_max: float | None
    length_error_max_rel: float | None

    def as_dict(self) -> dict:
        return asdict(self)


def _max_rms(x: np.ndarray) -> tuple[float | None, float | None]:
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return None, None
    return float(np.max(np.abs(x))), float(np.sqrt(np.mean(x * x)))


def _rel(value: float | None, speed: float) -> float | None:
    return None if value is None or speed == 0 else value / speed


def _step_average(rate: np.ndarray) -> np.ndarray:
    """Rates averaged over each step (k-1,); the first step uses its end rate."""
    mid = 0.5 * (rate[1:] + rate[:-1])
    mid[0] = rate[1]
    return mid


def continuity(length, rate_fd, rate_scholz, v_origin, v_insertion, length_ref=None, rate_ref=None) -> Continuity:
    """Continuity figures from per-step arrays (the first step is the reset, without an FD rate).

    Parameters
    ----------
    length, rate_fd, rate_scholz : (k,) float
        Path length (m), its backward-difference rate and the analytic Scholz rate (m/s);
        ``rate_fd[0]`` may be NaN.
    v_origin, v_insertion : (k, 3) float
        Endpoint velocities applied in each step (row 0: before the first step, ignored).
    length_ref, rate_ref : (k,) float, optional
        The reference solution's length and rate (NaN where it is missing).
    """
    length = np.asarray(length, float)
    k = len(length)
    fd = np.asarray(rate_fd, float)[1:]
    scholz = np.asarray(rate_scholz, float)
    speeds = np.linalg.norm(np.asarray(v_origin, float), axis=1) + np.linalg.norm(np.asarray(v_insertion, float), axis=1)
    speed = float(np.max(speeds[1:])) if k > 1 else 0.0
    mid = _step_average(scholz)
    s_max, s_rms = _max_rms(fd - mid) if k > 1 else (None, None)
    r_max = r_rms = l_max = l_rel = None
    if length_ref is not None and rate_ref is not None:
        ref = np.asarray(rate_ref, float)
        r_max, r_rms = _max_rms(fd - _step_average(ref)) if k > 1 else (None, None)
        err = length - np.asarray(length_ref, float)
        if np.any(np.isfinite(err)):
            l_max = float(np.nanmax(np.abs(err)))
            l_rel = float(np.nanmax(np.abs(err) / np.asarray(length_ref, float)))
    jump = float(np.max(np.abs(np.diff(fd)))) if len(fd) > 1 else None
    return Continuity(
        steps=k - 1, speed=speed,
        fd_vs_scholz_max=s_max, fd_vs_scholz_rms=s_rms,
        fd_vs_scholz_max_rel=_rel(s_max, speed), fd_vs_scholz_rms_rel=_rel(s_rms, speed),
        fd_vs_ref_max=r_max, fd_vs_ref_rms=r_rms, fd_vs_ref_max_rel=_rel(r_max, speed),
        fd_vs_ref_rms_rel=_rel(r_rms, speed),
        max_rate_jump=jump, max_rate_jump_rel=_rel(jump, speed),
        length_error_max=l_max, length_error_max_rel=l_rel,
    )


def log_continuity(log) -> Continuity:
    """Continuity figures of an :class:`~wrapsim.logs.EpisodeLog`."""
    s, a = log.state, log.actions
    k = len(log)
    if k < 2:
        raise LogError(f"{log.path}: {k} state messages; continuity needs at least two steps")
    v_o = np.zeros((k, 3))
    v_i = np.zeros((k, 3))
    steps = np.asarray(a["step"]).astype(int) if "step" in a and len(a["step"]) else np.arange(1, len(a["t"]) + 1)
    state_steps = np.asarray(s["step"]).astype(int) if "step" in s else np.arange(k)
    where = {int(step): row for row, step in enumerate(state_steps)}
    for row, step in enumerate(steps):
        if int(step) in where:
            v_o[where[int(step)]] = a["v_origin"][row]
            v_i[where[int(step)]] = a["v_insertion"][row]
    return continuity(s["length"], s["length_rate_fd"], s["length_rate_scholz"], v_o, v_i,
                      s.get("length_ref"), s.get("length_rate_ref"))
