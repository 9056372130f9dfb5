"""The continuity study (the main job): the paper's three scripted motions through ``wrapsim/Wrap-v0``.

``run_study`` steps the paper's motions (§2.4: tangent, normal, bitangent;
50 steps of 0.02 s) with the paper's linear interpolation of the length and
with wrapsim's gradient-corrected one, one MCAP log per episode, and
computes each episode's continuity figures (:mod:`.continuity`); the table
is :func:`wrapsim.analysis.table.format_table`, the picture
:func:`wrapsim.analysis.figure.continuity_figure`.
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import gymnasium

from ..envs import ENV_ID
from ..errors import InputError
from ..logs import read_log
from ..mesh import load_surface
from .continuity import Continuity, log_continuity
from .figure import continuity_figure

MOTIONS = ("tangent", "normal", "bitangent")
#: The study's methods: length interpolation of the mesh solver.
METHODS = {"paper": "linear", "wrapsim": "hermite"}


@dataclass
class StudyRow:
    """One episode of the study: its motion, method, log, continuity figures and failed steps."""

    motion: str
    method: str
    log: Path
    figures: Continuity
    failures: int


def _make_env(surface, motion, speed, steps, log_dir, length_interpolation):
    return gymnasium.make(
        f"wrapsim:{ENV_ID}", surface=surface, motion=motion, speed=speed, max_episode_steps=steps,
        log_dir=str(log_dir), solver_options={"length_interpolation": length_interpolation},
        reference="auto", disable_env_checker=True,
    )


def run_study(surface: str = "ellipsoid", motions: Sequence[str] = MOTIONS, steps: int = 50, speed: float = 0.5,
              out_dir: str | Path = "logs", seed: int = 0, methods: Sequence[str] = ("paper", "wrapsim"),
              progress: Callable[[int, int], None] | None = None) -> tuple[list[StudyRow], Path | None]:
    """Run the continuity study; returns its rows and the PNG path (None without matplotlib).

    The start is the same for every episode: ``reset(seed=seed)`` draws it
    from the shell around the surface (see :mod:`wrapsim.wrap.cases`).
    """
    for m in motions:
        if m not in MOTIONS:
            raise InputError(f"motions must be among {MOTIONS}; got {m!r}")
    for m in methods:
        if m not in METHODS:
            raise InputError(f"methods must be among {tuple(METHODS)}; got {m!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = Path(str(surface)).stem
    surface = load_surface(surface)  # once: every episode shares its distance table

    rows, logs = [], []
    total, done = len(motions) * len(methods) * steps, 0
    for motion in motions:
        for method in methods:
            env = _make_env(surface, motion, speed, steps, out, METHODS[method])
            env.reset(seed=seed)
            path = env.unwrapped.log_path
            failures = 0
            for _ in range(steps):
                _, _, terminated, truncated, info = env.step(None)
                failures += info["status"] not in ("converged", "no_contact")
                done += 1
                if progress:
                    progress(done, total)
                if terminated or truncated:
                    break
            env.close()
            log = read_log(path)
            logs.append(log)
            rows.append(StudyRow(motion, method, path, log_continuity(log), failures))
    png = None
    try:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%d-%H%M%S")
        png = continuity_figure(logs, out / f"study-{name}-{stamp}.png")
    except ImportError:
        png = None
    return rows, png
