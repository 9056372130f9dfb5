"""Replay: re-run a log's recorded endpoint velocities in a fresh environment and compare the lengths."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import gymnasium
import numpy as np

from ..analytic import Shape, shape_from_description
from ..envs import ENV_ID
from ..errors import InputError, LogError
from ..logs import read_log
from ..mesh import Surface, load_surface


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


def _mesh(path, surf_meta: dict) -> Surface:
    source = surf_meta.get("source")
    if not source:
        raise LogError(f"{path}: the log does not say which surface file it used; pass surface=")
    return load_surface(source)


def _analytic_shape(path, surf_meta: dict) -> Shape:
    description = surf_meta.get("description")
    if description is None:
        raise LogError(f"{path}: the log does not describe its analytic shape ({surf_meta.get('shape')}); "
                       f"pass surface=")
    try:
        return shape_from_description(description)
    except InputError as e:
        raise LogError(f"{path}: the log's shape description cannot be read: {e}") from None


def replay(path: str | Path, surface=None) -> ReplayReport:
    """Re-run a log's recorded velocities in a fresh environment and compare the lengths.

    The environment is rebuilt from the log's metadata (the surface's source
    file, or the analytic shape's description; solver options, dt, start);
    a mesh's content hash, or a shape's parameters, must match.

    Raises
    ------
    LogError
        When the log cannot be read, holds no step (cut before its first
        state message), does not name its surface (or describe its shape),
        or was made on another surface or shape.
    """
    log = read_log(path)
    if len(log) == 0:
        raise LogError(f"{path}: the log holds no step (it was cut before its first /wrap/state message); "
                       f"nothing to replay")
    meta = log.metadata
    env_meta = meta.get("environment") or {}
    surf_meta = meta.get("surface") or {}
    analytic = (meta.get("solver") or {}).get("kind") == "analytic"
    if surface is None:
        surface = _analytic_shape(path, surf_meta) if analytic else _mesh(path, surf_meta)
    if isinstance(surface, Surface):
        if analytic:
            raise LogError(f"{path}: the log was made on the analytic shape {surf_meta.get('shape')}; "
                           f"got the mesh {surface.name!r}")
        if surf_meta.get("content_hash") not in (None, surface.content_hash):
            raise LogError(f"{path}: the surface's content hash {surface.content_hash[:12]} does not match "
                           f"the log's {surf_meta['content_hash'][:12]}")
    elif isinstance(surface, Shape):
        made_on = surf_meta.get("description")
        if made_on is not None and surface != shape_from_description(made_on):
            raise LogError(f"{path}: the log was made on {surf_meta.get('shape')}; got {surface!r}")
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
