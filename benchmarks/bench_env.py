"""Environment throughput: warm ``env.step`` on the 2562-vertex ellipsoid, logging on and off.

Each round runs one 50-step episode of each of the paper's motions with
logging off and one with logging on, interleaved, and times every
``env.step`` call.  Reported: steps per second (median over rounds) and the
logging cost as a fraction of a step, with and without the analytic
reference solution.

    python benchmarks/bench_env.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import tempfile
import time

import gymnasium as gym
import numpy as np
from _record import record

import wrapsim

MOTIONS = ("tangent", "normal", "bitangent")


def episode_times(env, seed: int) -> list[float]:
    env.reset(seed=seed)
    times = []
    for _ in range(50):
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(None)
        times.append(time.perf_counter() - start)
        if terminated or truncated:
            break
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    surface = wrapsim.load_surface("ellipsoid")
    surface.distance_table  # precompute once, outside the timings
    logdir = tempfile.mkdtemp(prefix="wrapsim-bench-env-")
    rows = []
    for reference in ("auto", None):
        per = {False: [], True: []}
        for r in range(args.rounds):
            for motion in MOTIONS:
                for logging in (False, True):
                    env = gym.make("wrapsim:wrapsim/Wrap-v0", surface=surface, motion=motion, reference=reference,
                                   log_dir=logdir if logging else None, disable_env_checker=True)
                    per[logging].append(np.median(episode_times(env, seed=r)))
                    env.close()
        off, on = np.array(per[False]), np.array(per[True])
        cost = (on - off) / off
        rows.append((reference, off, on, cost))
    lines = [
        "## Environment throughput (issue 5)",
        "",
        "Warm `env.step` on the 2562-vertex ellipsoid, 50-step episodes of the paper's three motions at 0.5 m/s,",
        f"logging off and on interleaved, {args.rounds} rounds; per-episode median step time, then median [IQR]",
        "over episodes.  Logging writes `/wrap/state` and `/wrap/action` every step and a `/wrap/scene` path",
        "every 10 steps (the mesh once), flushing after every step.",
        "",
        "| reference solution | step, logging off (ms) | steps/s off | step, logging on (ms) | steps/s on | logging cost |",
        "|---|---|---|---|---|---|",
    ]
    for reference, off, on, cost in rows:
        q = lambda a: f"{np.median(a) * 1e3:.3f} [{np.quantile(a, .25) * 1e3:.3f}, {np.quantile(a, .75) * 1e3:.3f}]"
        label = "analytic ellipsoid (auto)" if reference else "none"
        lines.append(f"| {label} | {q(off)} | {1 / np.median(off):.0f} | {q(on)} | {1 / np.median(on):.0f} | "
                     f"{100 * np.median(cost):.1f} % [{100 * np.quantile(cost, .25):.1f}, {100 * np.quantile(cost, .75):.1f}] |")
    lines += ["", "Goal: logging costs under 20 % of a step."]
    record("bench_env", "\n".join(lines))


if __name__ == "__main__":
    main()
