"""Environment throughput: warm ``env.step`` on the 2562-vertex ellipsoid, the reference's cost, logging.

Each round runs one 50-step episode of each of the paper's motions for
every setting, interleaved: the analytic reference solved at
``defaults.ENV_REFERENCE_GEODESIC_TOL`` (the env's default), at the analytic
solver's own default tolerance (``ANALYTIC_GEODESIC_TOL``, what the env used
before), and no reference; each with logging off and on.  Every
``env.step`` call is timed in CPU time of this process (``time.process_time``:
the machine is shared, and wall time there measures the neighbours).  Reported: the per-episode median step time
(median and IQR over episodes), the step time relative to the same episode
without a reference, the logging cost, and how far the cheaper reference's
length moves from the default-tolerance one.

    python benchmarks/bench_env.py [--rounds 3]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time

import gymnasium as gym
import numpy as np
from _record import record

import wrapsim
from wrapsim import defaults

MOTIONS = ("tangent", "normal", "bitangent")
SETTINGS = ("reference, env tolerance", "reference, solver default tolerance", "no reference")


def episode(env, seed: int) -> tuple[list[float], list[float]]:
    """Step CPU times (s) and reference lengths (m) of one scripted episode."""
    env.reset(seed=seed)
    times, lengths = [], []
    while True:
        start = time.process_time()
        _, _, terminated, truncated, info = env.step(None)
        times.append(time.process_time() - start)
        lengths.append(info["length_ref"])
        if terminated or truncated:
            return times, lengths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    surface = wrapsim.load_surface("ellipsoid")
    surface.distance_table  # precompute once, outside the timings
    env_tol = defaults.ENV_REFERENCE_GEODESIC_TOL
    logdir = tempfile.mkdtemp(prefix="wrapsim-bench-env-")
    med = {(s, log): [] for s in SETTINGS for log in (False, True)}
    length_moves = []
    try:
        for r in range(args.rounds):
            for motion in MOTIONS:
                refs = {}
                for setting in SETTINGS:
                    defaults.ENV_REFERENCE_GEODESIC_TOL = (defaults.ANALYTIC_GEODESIC_TOL
                                                           if setting == SETTINGS[1] else env_tol)
                    for logging in (False, True):
                        env = gym.make("wrapsim:wrapsim/Wrap-v0", surface=surface, motion=motion,
                                       reference=None if setting == "no reference" else "auto",
                                       log_dir=logdir if logging else None, disable_env_checker=True)
                        times, lengths = episode(env, seed=r)
                        env.close()
                        med[setting, logging].append(float(np.median(times)))
                        refs[setting] = np.array(lengths)
                length_moves.append(float(np.nanmax(np.abs(refs[SETTINGS[0]] - refs[SETTINGS[1]]))))
    finally:
        defaults.ENV_REFERENCE_GEODESIC_TOL = env_tol
        shutil.rmtree(logdir, ignore_errors=True)

    def q(a, scale=1e3, fmt="{:.3f}"):
        a = np.asarray(a) * scale
        return f"{fmt.format(np.median(a))} [{fmt.format(np.quantile(a, .25))}, {fmt.format(np.quantile(a, .75))}]"

    base = np.array(med["no reference", False])
    lines = [
        "## Environment throughput and the reference's cost (issues 5, 10 item 4)",
        "",
        "Warm `env.step` on the 2562-vertex ellipsoid, 50-step episodes of the paper's three motions at 0.5 m/s,",
        f"every setting interleaved within each of {args.rounds} rounds; per-episode median step CPU time (process",
        "time: the machine is shared), then median",
        "[IQR] over episodes.  Relative: the step time over the same episode's without a reference.  Logging",
        "writes `/wrap/state`, `/wrap/action` and `/wrap/scene` every step, flushing after every step.",
        "",
        "| setting | step CPU, logging off (ms) | steps/s | relative to no reference | step CPU, logging on (ms) | "
        "logging cost |",
        "|---|---|---|---|---|---|",
    ]
    for setting in SETTINGS:
        off, on = np.array(med[setting, False]), np.array(med[setting, True])
        label = {SETTINGS[0]: f"analytic twin, geodesic_tol {env_tol:g} (env default)",
                 SETTINGS[1]: f"analytic twin, geodesic_tol {defaults.ANALYTIC_GEODESIC_TOL:g} (before)",
                 SETTINGS[2]: "no reference (`reference=None`)"}[setting]
        lines.append(f"| {label} | {q(off)} | {1 / np.median(off):.0f} | {q(off / base, 1, '{:.2f}')}x | {q(on)} | "
                     f"{q((on - off) / off, 100, '{:.1f}')} % |")
    lines += ["", f"The env's tolerance moves the reference length by at most {max(length_moves):.1e} m over these "
              "episodes (the mesh's own length error against the reference is ~3e-3 m, docs/results.md).",
              "Goal: the reference costs less than 2x the step without it (issue 10: it must not triple it); "
              "logging costs under 20 % of a step."]
    record("bench_env", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
