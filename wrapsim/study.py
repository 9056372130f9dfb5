"""Episodes as a user runs them: the continuity study (the main job), analysis and replay.

``run_study`` steps the paper's three scripted motions (§2.4: tangent,
normal, bitangent; 50 steps of 0.02 s) through ``wrapsim/Wrap-v0``, with
the paper's linear interpolation of the length and with wrapsim's
gradient-corrected one, one MCAP log per episode; ``analyze`` computes the
continuity figures of logs; ``replay`` re-runs a log's recorded actions.
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .analysis.continuity import Continuity, log_continuity
from .errors import InputError, LogError

MOTIONS = ("tangent", "normal", "bitangent")
#: The study's methods: length interpolation of the mesh solver.
METHODS = {"paper": "linear", "wrapsim": "hermite"}


@dataclass
class StudyRow:
    motion: str
    method: str
    log: Path
    figures: Continuity
    failures: int


def _make_env(surface, motion, speed, steps, log_dir, length_interpolation, seed, origin=None, insertion=None):
    import gymnasium

    from .envs import ENV_ID

    return gymnasium.make(
        f"wrapsim:{ENV_ID}", surface=surface, motion=motion, speed=speed, max_episode_steps=steps,
        log_dir=str(log_dir), solver_options={"length_interpolation": length_interpolation},
        origin=origin, insertion=insertion, disable_env_checker=True,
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
    from .logs import read_log
    from .mesh import load_surface

    name = Path(str(surface)).stem
    surface = load_surface(surface)  # once: every episode shares its distance table

    rows, logs = [], []
    total, done = len(motions) * len(methods) * steps, 0
    for motion in motions:
        for method in methods:
            env = _make_env(surface, motion, speed, steps, out, METHODS[method], seed)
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
        from .analysis.figure import continuity_figure

        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%d-%H%M%S")
        png = continuity_figure(logs, out / f"study-{name}-{stamp}.png",
                                titles=[f"{r.motion} ({r.method})" for r in rows])
    except ImportError:
        png = None
    return rows, png


def format_table(rows: list[StudyRow]) -> str:
    """The continuity table as printed by ``wrapsim study``."""
    def pct(x):
        return "   -  " if x is None else f"{100 * x:6.2f}"

    def num(x):
        return "    -    " if x is None else f"{x:9.2e}"

    head = ("motion     method   steps  fails |FD-Scholz| max  rms (% speed) |FD-ref| max  rms (% speed)"
            "  max jump (%)  |L-Lref| max (m)")
    lines = [head, "-" * len(head)]
    for r in rows:
        f = r.figures
        lines.append(
            f"{r.motion:<10} {r.method:<8} {f.steps:5d} {r.failures:6d}   {pct(f.fd_vs_scholz_max_rel)}  "
            f"{pct(f.fd_vs_scholz_rms_rel)}            {pct(f.fd_vs_ref_max_rel)}  {pct(f.fd_vs_ref_rms_rel)}"
            f"          {pct(f.max_rate_jump_rel)}      {num(f.length_error_max)}"
        )
    return "\n".join(lines)


@dataclass
class ReplayReport:
    log: Path
    steps: int
    max_length_difference: float
    exact: bool

    def __str__(self) -> str:
        verdict = "identical" if self.exact else f"differ by up to {self.max_length_difference:.3e} m"
        return f"{self.log}: replayed {self.steps} steps; lengths {verdict}"


def replay(path: str | Path, surface=None) -> ReplayReport:
    """Re-run a log's recorded actions in a fresh environment and compare the lengths.

    The environment is rebuilt from the log's metadata (surface source,
    solver options, dt, start); the surface's content hash must match.
    """
    import gymnasium

    from .envs import ENV_ID
    from .logs import read_log
    from .mesh import load_surface

    log = read_log(path)
    meta = log.metadata
    env_meta = meta.get("environment", {})
    surf_meta = meta.get("surface", {})
    if surface is None:
        source = surf_meta.get("source")
        if not source:
            raise LogError(f"{path}: the log does not say which surface file it used; pass surface=")
        surface = load_surface(source)
    if hasattr(surface, "content_hash") and surf_meta.get("content_hash") not in (None, surface.content_hash):
        raise LogError(f"{path}: the surface's content hash {surface.content_hash[:12]} does not match "
                       f"the log's {surf_meta['content_hash'][:12]}")
    steps = len(log.actions["t"])
    env = gymnasium.make(
        f"wrapsim:{ENV_ID}", surface=surface, motion=None, moving="both", dt=float(meta["dt"]),
        max_episode_steps=max(steps, 1), solver_options=dict(env_meta.get("solver_options", {})),
        max_speed=float(meta["motion"].get("max_speed", 2.0)), disable_env_checker=True,
    )
    _, info = env.reset(seed=meta.get("seed"),
                        options={"origin": log.state["origin"][0], "insertion": log.state["insertion"][0]})
    lengths = [info["length"]]
    for row in range(steps):
        action = np.concatenate([log.actions["v_origin"][row], log.actions["v_insertion"][row]])
        _, _, terminated, truncated, info = env.step(action)
        lengths.append(info["length"])
        if terminated:
            break
    env.close()
    recorded = np.asarray(log.state["length"], float)[: len(lengths)]
    diff = float(np.max(np.abs(np.asarray(lengths) - recorded))) if len(recorded) else 0.0
    return ReplayReport(Path(path), len(lengths) - 1, diff, diff == 0.0 and len(lengths) == len(log.state["length"]))
