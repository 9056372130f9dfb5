"""Replay: re-run a log's recorded endpoint velocities in a fresh environment and compare the lengths."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import gymnasium
import numpy as np

from ..envs import ENV_ID
from ..errors import LogError
from ..logs import read_log
from ..mesh import load_surface


@dataclass
class ReplayReport:
    """What a replay found: steps replayed and the largest length difference (m)."""

    log: Path
    steps: int
    max_length_difference: float
    exact: bool

    def __str__(self) -> str:
        verdict = "identical" if self.exact else f"differ by up to {self.max_length_difference:.3e} m"
        return f"{self.log}: replayed {self.steps} steps; lengths {verdict}"


def _length(info: dict) -> float:
    """The step's length, NaN where the solve failed (as the log's null reads)."""
    return info["length"] if info["has_length"] else math.nan


def replay(path: str | Path, surface=None) -> ReplayReport:
    """Re-run a log's recorded velocities in a fresh environment and compare the lengths.

    The environment is rebuilt from the log's metadata (surface source,
    solver options, dt, start); the surface's content hash must match.

    Raises
    ------
    LogError
        When the log cannot be read, holds no step (cut before its first
        state message), does not name its surface, or was made on another
        surface.
    """
    log = read_log(path)
    if len(log) == 0:
        raise LogError(f"{path}: the log holds no step (it was cut before its first /wrap/state message); "
                       f"nothing to replay")
    meta = log.metadata
    env_meta = meta.get("environment") or {}
    surf_meta = meta.get("surface") or {}
    if surface is None:
        source = surf_meta.get("source")
        if not source:
            raise LogError(f"{path}: the log does not say which surface file it used; pass surface=")
        surface = load_surface(source)
    if hasattr(surface, "content_hash") and surf_meta.get("content_hash") not in (None, surface.content_hash):
        raise LogError(f"{path}: the surface's content hash {surface.content_hash[:12]} does not match "
                       f"the log's {surf_meta['content_hash'][:12]}")
    steps = len(log.actions["t"])
    velocities = np.hstack([np.asarray(log.actions["v_origin"], float).reshape(-1, 3),
                            np.asarray(log.actions["v_insertion"], float).reshape(-1, 3)])
    # Actions are velocities / max_speed: a power of two keeps (v / max_speed) * max_speed exact.
    peak = float(np.max(np.abs(velocities))) if velocities.size else 0.0
    max_speed = 2.0 ** math.ceil(math.log2(peak)) if peak > 0 else 1.0
    env = gymnasium.make(
        f"wrapsim:{ENV_ID}", surface=surface, motion=None, moving="both", dt=float(meta["dt"]),
        max_episode_steps=max(steps, 1), solver_options=dict(env_meta.get("solver_options") or {}),
        max_speed=max_speed, reference=None, disable_env_checker=True,
    )
    _, info = env.reset(seed=meta.get("seed"),
                        options={"origin": log.state["origin"][0], "insertion": log.state["insertion"][0]})
    lengths = [_length(info)]
    for velocity in velocities:
        _, _, terminated, _, info = env.step(velocity / max_speed)
        lengths.append(_length(info))
        if terminated:
            break
    env.close()
    recorded = np.asarray(log.state["length"], float)[: len(lengths)]
    ours = np.asarray(lengths[: len(recorded)], float)
    both_nan = np.isnan(recorded) & np.isnan(ours)
    diff = np.where(both_nan, 0.0, np.abs(ours - recorded))
    worst = float(np.max(np.where(np.isnan(diff), np.inf, diff))) if len(diff) else 0.0
    return ReplayReport(Path(path), len(lengths) - 1, worst, worst == 0.0 and len(lengths) == len(log.state["length"]))
