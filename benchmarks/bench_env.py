"""Environment throughput: warm ``env.step`` on the 2562-vertex ellipsoid, the reference's cost, logging, many cables.

Each round runs one 50-step episode of each of the paper's motions for
every setting, interleaved: with the analytic reference (the env's default
on a mesh with an analytic twin, solved at ``defaults.ENV_REFERENCE_GEODESIC_TOL``)
and without it; each with logging off, on, and on with the cable's
geodesic polyline traced by a strip-geodesic solver built for every
polyline (what ``Surface.geodesic_polyline`` did before it kept one solver
per surface: emulated by dropping the cached solver before each step).
Every ``env.step`` call is timed in CPU time of this process
(``time.process_time``: the machine is shared, and wall time there measures
the neighbours).  Reported: the per-episode median step time (median and IQR
over episodes), the step time relative to the same episode without a
reference, and the logging cost relative to the same setting's step without
logging.

Many cables: ``wrapsim/WrapMany-v0`` with N cables (agent control, a fixed
random action) against N single-cable envs stepped one after the other, CPU
time per cable-step.  ``WrapManyEnv._solve_all`` makes one ``wrapsim.wrap_many``
call per step; its loop over the cables is Python today (wrapsim/batch.py),
so the ratio shows the env's own overhead until that loop is compiled.

    python benchmarks/bench_env.py [--rounds 3] [--cables 8] [--no-record]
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

MOTIONS = ("tangent", "normal", "bitangent")
SETTINGS = ("reference", "no reference")
LOGGING = ("off", "on", "on, polyline solver built per call (before)")


def episode(env, seed: int, before_step=None) -> list[float]:
    """Step CPU times (s) of one scripted episode."""
    env.reset(seed=seed)
    times = []
    while True:
        if before_step is not None:
            before_step()
        start = time.process_time()
        _, _, terminated, truncated, _ = env.step(None)
        times.append(time.process_time() - start)
        if terminated or truncated:
            return times


def many_cables(surface, n: int, seed: int) -> tuple[float, float]:
    """CPU time per cable-step: one WrapMany env of n cables, and n single-cable envs (same starts, actions)."""
    many = gym.make("wrapsim:wrapsim/WrapMany-v0", surface=surface, n_cables=n, disable_env_checker=True)
    many.reset(seed=seed)
    base = many.unwrapped
    singles = [gym.make("wrapsim:wrapsim/Wrap-v0", surface=surface, reference=None, action_frame="cable",
                        origin=base._O[k], insertion=base._I[k], disable_env_checker=True) for k in range(n)]
    for s in singles:
        s.reset()
    rng = np.random.default_rng(seed)
    t_many = t_single = 0.0
    steps = 0
    for _ in range(20):
        a = rng.uniform(-0.3, 0.3, (n, 3)).astype(np.float32)
        start = time.process_time()
        _, _, terminated, _, _ = many.step(a)
        t_many += time.process_time() - start
        start = time.process_time()
        for k, s in enumerate(singles):
            s.step(a[k])
        t_single += time.process_time() - start
        steps += 1
        if terminated:
            break
    return t_many / (steps * n), t_single / (steps * n)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--cables", type=int, default=8)
    parser.add_argument("--no-record", action="store_true", help="print only, do not write docs/results.md")
    args = parser.parse_args()
    surface = wrapsim.load_surface("ellipsoid")
    surface.distance_table  # precompute once, outside the timings

    def drop_polyline_solver():
        surface.__dict__.pop("strip_geodesics", None)

    logdir = tempfile.mkdtemp(prefix="wrapsim-bench-env-")
    med = {(s, log): [] for s in SETTINGS for log in LOGGING}
    many = []
    try:
        for r in range(args.rounds):
            for motion in MOTIONS:
                for setting in SETTINGS:
                    for logging in LOGGING:
                        env = gym.make("wrapsim:wrapsim/Wrap-v0", surface=surface, motion=motion,
                                       reference=None if setting == "no reference" else "auto",
                                       log_dir=None if logging == "off" else logdir, disable_env_checker=True)
                        hook = drop_polyline_solver if logging == LOGGING[2] else None
                        med[setting, logging].append(float(np.median(episode(env, seed=r, before_step=hook))))
                        env.close()
            many.append(many_cables(surface, args.cables, seed=r))
    finally:
        shutil.rmtree(logdir, ignore_errors=True)

    def q(a, scale=1e3, fmt="{:.3f}"):
        a = np.asarray(a) * scale
        return f"{fmt.format(np.median(a))} [{fmt.format(np.quantile(a, .25))}, {fmt.format(np.quantile(a, .75))}]"

    base = np.array(med["no reference", "off"])
    lines = [
        "## Environment throughput, the reference's cost, logging, many cables (issues 5, 10 item 4, 11)",
        "",
        "Warm `env.step` on the 2562-vertex ellipsoid, 50-step episodes of the paper's three motions at 0.5 m/s,",
        f"every setting interleaved within each of {args.rounds} rounds; per-episode median step CPU time (process",
        "time: the machine is shared), then median [IQR] over episodes.  Relative: the step time over the same",
        "episode's without a reference.  Logging writes `/wrap/state`, `/wrap/action` and `/wrap/scene` (the",
        "cable polyline with its exact strip geodesic) every step, flushing after every step; its cost is the",
        "step time with logging over the same setting's without, minus one.",
        "",
        "| setting | step CPU, logging off (ms) | relative to no reference | logging on (ms) | logging cost | "
        "logging on, polyline solver per call (before) (ms) | logging cost before |",
        "|---|---|---|---|---|---|---|",
    ]
    for setting in SETTINGS:
        off, on, before = (np.array(med[setting, log]) for log in LOGGING)
        label = {"reference": "analytic twin as reference (env default)",
                 "no reference": "no reference (`reference=None`)"}[setting]
        lines.append(f"| {label} | {q(off)} | {q(off / base, 1, '{:.2f}')}x | {q(on)} | "
                     f"{q((on - off) / off, 100, '{:.1f}')} % | {q(before)} | {q((before - off) / off, 100, '{:.1f}')} % |")
    m = np.array(many)
    lines += ["",
              f"Many cables: `wrapsim/WrapMany-v0` with {args.cables} cables vs {args.cables} single-cable envs "
              f"(no reference, cable-frame actions, 20 steps per round), CPU time per cable-step: "
              f"{q(m[:, 0])} ms vs {q(m[:, 1])} ms, ratio {q(m[:, 0] / m[:, 1], 1, '{:.2f}')}.  The cables are "
              "solved by one `wrapsim.wrap_many` call per step in `WrapManyEnv._solve_all` (its loop over the "
              "cables is Python so far).",
              "",
              "Goals: the reference costs less than 2x the step without it (issue 10: it must not triple it); "
              "logging costs under 20 % of a step."]
    text = "\n".join(lines)
    if not args.no_record:
        record("bench_env", text)
    print(text)


if __name__ == "__main__":
    main()
