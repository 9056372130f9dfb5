"""Cost of logging one environment step to MCAP, and of checking and reading a log.

Writes synthetic steps (states in ``info`` conventions with every field of
STATE_FIELDS, a 66-point cable polyline like ``WrapResult.path_points()``
gives) to temporary files, with the built-in 2562-vertex ellipsoid as the
obstacle, and reports per-call times in microseconds as median [IQR] over
repeats (each repeat: the mean of ``--steps`` calls), the compressions
interleaved so that load from other processes spreads over all columns.

Also, on 50-step episodes (1 s at dt = 0.02 s): the file size and write time
with the obstacles sent once per second (the writer's default) against
obstacles in every scene message (``obstacle_period=dt``), which is how the
choice was made; ``read_log`` and ``validate_log`` times; and the per-message
schema check with ``fastjsonschema`` (what wrapsim uses) against the
``jsonschema`` package, interleaved.

With ``--against-previous``, also runs ``write_step`` of the writer before
issue 11 (commit 33dd374: 17 state fields, no obstacles, taken with ``git
archive``) and of this one (28 fields, the ellipsoid on ``/wrap/obstacles``)
in alternating fresh processes and reports the ratio, which stays meaningful
on a loaded machine.

    python benchmarks/bench_logs.py [--steps 500] [--repeats 5] [--against-previous] [--no-record]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from wrapsim.logs import LogWriter, episode_path, read_log, validate_log
from wrapsim.logs.encode import state_message
from wrapsim.logs.schemas import SCENE_UPDATE_SCHEMA, STATE_SCHEMA, compiled
from wrapsim.logs.state import missing_state

METADATA = {"surface": {"name": "bench"}, "solver": {}, "dt": 0.02, "motion": None, "seed": 0}
DT = 0.02


def _state(rng: np.random.Generator, k: int) -> dict:
    s = missing_state()
    s.update(t=DT * k, step=k, origin=rng.normal(size=3), insertion=rng.normal(size=3),
             v_origin=rng.normal(size=3), v_insertion=rng.normal(size=3), status="converged", converged=True,
             events="touch_down" if k % 25 == 1 else "", contacts=1, has_contact=True, has_length=True,
             entry=rng.normal(size=3),
             exit=rng.normal(size=3), length=float(rng.random()), geodesic_length=float(rng.random()),
             length_rate_fd=float(rng.normal()), has_length_rate_fd=True, length_rate_scholz=float(rng.normal()),
             length_ref=float(rng.random()), length_rate_ref=float(rng.normal()), reference_status="converged",
             has_reference=True, target_length=float(rng.random()), target_rate=float(rng.normal()), iterations=4,
             marching_iterations=0, residual=float(rng.random() * 1e-12), fallbacks="")
    return s


def _mean_us(fn, n: int, offset: int) -> float:
    t0 = time.perf_counter()
    for k in range(n):
        fn(offset + k)
    return (time.perf_counter() - t0) / n * 1e6


def measure(directory: Path, compression: str, steps: int, obstacles: list, repeat: int) -> dict[str, float]:
    """One repeat of every per-call figure for one compression (µs per call)."""
    rng = np.random.default_rng(repeat)
    states = [_state(rng, k) for k in range(steps)]
    P = rng.normal(size=(66, 3)) * 0.05
    vo, vi = rng.normal(size=3), rng.normal(size=3)
    out = {}

    def writer(**options):
        return LogWriter(episode_path(directory, "bench"), METADATA, compression=compression, **options)

    with writer(flush_every=None) as w:
        out["write_state"] = _mean_us(lambda k: w.write_state(states[k]), steps, 0)
    with writer(flush_every=None) as w:
        out["write_action"] = _mean_us(lambda k: w.write_action(DT * k, k, vo, vi), steps, 0)
    with writer(flush_every=None) as w:
        out["write_scene (66-point path)"] = _mean_us(lambda k: w.write_scene(DT * k, P, P[1], P[-2]), steps, 0)
    with writer(flush_every=None) as w:
        flush_times: list[float] = []

        def step_then_flush(k):
            w.write_step(states[k], v_origin=vo, v_insertion=vi, path_points=P)
            t0 = time.perf_counter()
            w.flush()
            flush_times.append(time.perf_counter() - t0)

        _mean_us(step_then_flush, steps, 0)
        out["flush (median)"] = statistics.median(flush_times) * 1e6
    for every in (1, 10):
        with writer(flush_every=every, obstacles=obstacles) as w:
            out[f"write_step, obstacles each 1 s (flush_every={every})"] = _mean_us(
                lambda k: w.write_step(states[k], v_origin=vo, v_insertion=vi, path_points=P), steps, 0)
    with writer(flush_every=1, obstacles=obstacles, obstacle_period=DT) as w:
        out["write_step, obstacles every step (flush_every=1)"] = _mean_us(
            lambda k: w.write_step(states[k], v_origin=vo, v_insertion=vi, path_points=P), steps, 0)
    return out


def episodes(directory: Path, obstacles: list) -> dict[str, float]:
    """50-step files: size and time, obstacles once per second vs every step; read and validate."""
    rng = np.random.default_rng(1)
    states = [_state(rng, k) for k in range(51)]
    P = rng.normal(size=(66, 3)) * 0.05
    out: dict[str, float] = {}
    t0 = time.perf_counter()
    LogWriter(episode_path(directory, "ctor"), METADATA, obstacles=obstacles).close()
    out["LogWriter(...) with the obstacle, built once (ms)"] = (time.perf_counter() - t0) * 1e3
    paths = {}
    for label, period in (("obstacles each 1 s", 1.0), ("obstacles every step", DT)):
        path = paths[label] = episode_path(directory, "episode")
        t0 = time.perf_counter()
        with LogWriter(path, METADATA, obstacles=obstacles, obstacle_period=period) as w:
            for k, s in enumerate(states):
                w.write_step(s, path_points=P, **({} if k == 0 else {"v_origin": P[0], "v_insertion": P[1]}))
        out[f"50-step episode, {label}: write (ms)"] = (time.perf_counter() - t0) * 1e3
        out[f"50-step episode, {label}: file (kB)"] = path.stat().st_size / 1e3
    path = paths["obstacles each 1 s"]
    for name, fn in (("read_log", read_log), ("validate_log", validate_log)):
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            fn(path)
            times.append((time.perf_counter() - t0) * 1e3)
        out[f"{name} of the 1-s episode, median of 5 (ms)"] = statistics.median(times)
    return out


def schema_checks(repeats: int) -> dict[str, tuple[float, float, float]]:
    """Per-message schema check (µs): fastjsonschema (compiled once) vs jsonschema, interleaved; median [IQR]."""
    import jsonschema

    rng = np.random.default_rng(2)
    state = state_message(_state(rng, 3))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "one.mcap"
        with LogWriter(path, METADATA) as w:
            w.write_scene(0.0, rng.normal(size=(66, 3)), rng.normal(size=3), rng.normal(size=3))
        from mcap.reader import make_reader

        with open(path, "rb") as f:
            scene = json.loads(next(make_reader(f).iter_messages())[2].data)
    cases = {"state": (state, STATE_SCHEMA), "scene (66-point path)": (scene, SCENE_UPDATE_SCHEMA)}
    out: dict[str, list[float]] = {}
    for _ in range(repeats):
        for label, (message, schema) in cases.items():
            fast = compiled(schema)
            slow = jsonschema.Draft202012Validator(schema)
            for name, fn in (("fastjsonschema", fast), ("jsonschema", slow.validate)):
                n = 200 if name == "fastjsonschema" else 20
                out.setdefault(f"{label}: {name}", []).append(_mean_us(lambda k: fn(message), n, 0))
    return {k: _summary(v) for k, v in out.items()}


PREVIOUS = "33dd374"
_PREVIOUS_STEP = r'''
import sys, time, tempfile, numpy as np
sys.path.insert(0, ROOT)
from wrapsim.logs import LogWriter, episode_path
rng = np.random.default_rng(0)
P = rng.normal(size=(66, 3)) * 0.05
def state(k):
    return dict(t=0.02 * k, step=k, origin=rng.normal(size=3), insertion=rng.normal(size=3), entry=rng.normal(size=3),
                exit=rng.normal(size=3), length=float(rng.random()), length_rate_fd=float(rng.normal()),
                length_rate_scholz=float(rng.normal()), length_ref=float(rng.random()),
                length_rate_ref=float(rng.normal()), iterations=4, residual=1e-13, converged=True, status="converged",
                reference_status="converged", fallbacks=[])
S = [state(k) for k in range(N)]
vo, vi = rng.normal(size=3), rng.normal(size=3)
M = {"surface": {}, "solver": {}, "dt": 0.02, "motion": None, "seed": 0}
with tempfile.TemporaryDirectory() as d:
    with LogWriter(episode_path(d, "b"), M) as w:
        t0 = time.perf_counter()
        for k in range(N):
            w.write_step(S[k], v_origin=vo, v_insertion=vi, path_points=P)
        print((time.perf_counter() - t0) / N * 1e6)
'''
_CURRENT_STEP = r'''
import sys, time, tempfile, numpy as np
sys.path.insert(0, ROOT); sys.path.insert(0, ROOT + "/benchmarks")
from bench_logs import METADATA as M, _state
from wrapsim import load_surface
from wrapsim.logs import LogWriter, episode_path
rng = np.random.default_rng(0)
P = rng.normal(size=(66, 3)) * 0.05
S = [_state(rng, k) for k in range(N)]
vo, vi = rng.normal(size=3), rng.normal(size=3)
with tempfile.TemporaryDirectory() as d:
    with LogWriter(episode_path(d, "b"), M, obstacles=[load_surface("ellipsoid")]) as w:
        t0 = time.perf_counter()
        for k in range(N):
            w.write_step(S[k], v_origin=vo, v_insertion=vi, path_points=P)
        print((time.perf_counter() - t0) / N * 1e6)
'''


def against_previous(repeats: int, steps: int) -> dict[str, tuple[float, float, float]]:
    """write_step (flush_every=1) of the previous writer and of this one, alternating fresh processes (µs)."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    env.pop("PYTHONPATH", None)
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "archive", PREVIOUS, "wrapsim", "envs"], cwd=root, capture_output=True,
                                 check=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        os.symlink(Path(tmp) / "envs", Path(tmp) / "wrapsim" / "envs")  # the old layout imported wrapsim.envs
        times: dict[str, list[float]] = {"previous": [], "this": []}
        for _ in range(repeats):
            for name, code, where in (("previous", _PREVIOUS_STEP, tmp), ("this", _CURRENT_STEP, str(root))):
                out = subprocess.run([sys.executable, "-c", f"N = {steps}\nROOT = {where!r}\n" + code],
                                     capture_output=True, text=True, env=env, check=True)
                times[name].append(float(out.stdout.split()[-1]))
    ratios = [b / a for a, b in zip(times["previous"], times["this"])]
    return {f"write_step, previous writer ({PREVIOUS})": _summary(times["previous"]),
            "write_step, this writer": _summary(times["this"]), "this / previous": _summary(ratios)}


def _summary(values: list[float]) -> tuple[float, float, float]:
    q1, med, q3 = np.percentile(values, [25, 50, 75])
    return float(med), float(q1), float(q3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500, help="calls per repeat")
    parser.add_argument("--repeats", type=int, default=5, help="repeats (median and IQR over them)")
    parser.add_argument("--against-previous", action="store_true",
                        help=f"also compare write_step with the writer of commit {PREVIOUS}, alternating processes")
    parser.add_argument("--no-record", action="store_true", help="print only, do not update docs/results.md")
    args = parser.parse_args()
    from wrapsim import load_surface

    obstacles = [load_surface("ellipsoid")]
    compressions = ("none", "lz4", "zstd")
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        runs: dict[str, dict[str, list[float]]] = {c: {} for c in compressions}
        for r in range(args.repeats):
            for c in compressions:
                for k, v in measure(directory, c, args.steps, obstacles, r).items():
                    runs[c].setdefault(k, []).append(v)
        once = episodes(directory, obstacles)
    load_before = os.getloadavg()[0]
    checks = schema_checks(args.repeats)
    previous = against_previous(args.repeats, 2 * args.steps) if args.against_previous else {}
    results = {c: {k: _summary(v) for k, v in runs[c].items()} for c in compressions}
    names = list(results["none"])
    V = obstacles[0]
    lines = [
        "## Logging cost per step (benchmarks/bench_logs.py)", "",
        f"µs per call, median [IQR] over {args.repeats} repeats of {args.steps} calls, compressions interleaved; "
        "synthetic states with every STATE_FIELDS field, a 66-point cable polyline and contact points; the "
        f"obstacle is the built-in ellipsoid mesh ({V.n_vertices} vertices, {V.n_faces} faces) on "
        "`/wrap/obstacles`.  `write_step` writes state, action and scene (and the obstacles when due) and, with "
        "flush_every=1, flushes the step to the file.  Chunks of one step (~6 kB) are below "
        "`MIN_COMPRESSED_CHUNK` (8 KiB) and stored uncompressed whatever the option; the obstacle chunk is "
        "compressed.", "",
        "| call | " + " | ".join(compressions) + " |", "|---|" + "---|" * len(compressions)]
    lines += [f"| {n} | " + " | ".join("{:.1f} [{:.1f}, {:.1f}]".format(*results[c][n]) for c in compressions) + " |"
              for n in names]
    base = results["zstd"]["write_step, obstacles each 1 s (flush_every=1)"][0]
    every = results["zstd"]["write_step, obstacles every step (flush_every=1)"][0]
    lines += ["", f"Obstacles in every scene message would cost {every / base:.1f} x the logging time per step "
              f"(zstd, {every:.0f} vs {base:.0f} µs) and "
              f"{once['50-step episode, obstacles every step: file (kB)'] / once['50-step episode, obstacles each 1 s: file (kB)']:.1f} x "
              "the file size (below); a viewer that seeks shows the last message of each topic, so one "
              "obstacle message is already enough and the 1-s repeats serve viewers that join late.", "",
              "| 50-step episode and reading (zstd) | value |", "|---|---|"]
    lines += [f"| {k} | {v:.3g} |" for k, v in once.items()]
    lines += ["", "| schema check of one message (µs) | median [IQR] |", "|---|---|"]
    lines += [f"| {k} | {m:.1f} [{a:.1f}, {b:.1f}] |" for k, (m, a, b) in checks.items()]
    for label in ("state", "scene (66-point path)"):
        ratio = checks[f"{label}: jsonschema"][0] / checks[f"{label}: fastjsonschema"][0]
        lines.append(f"| {label}: jsonschema / fastjsonschema | {ratio:.0f} x |")
    lines += ["", f"Load average (1 min) of the machine when the figures were taken: {load_before:.1f} on "
                  f"{os.cpu_count()} cores; other processes share it, so compare within a table, not across runs."]
    if previous:
        lines += ["", f"Against the writer before issue 11, alternating fresh processes ({args.repeats} x "
                      f"{2 * args.steps} steps each, flush_every=1; µs per step except the ratio):", "",
                  "| write_step | median [IQR] |", "|---|---|"]
        lines += [f"| {k} | {m:.2f} [{a:.2f}, {b:.2f}] |" for k, (m, a, b) in previous.items()]
    body = "\n".join(lines)
    if args.no_record:
        print(body)
    else:
        import sys

        sys.path.insert(0, str(Path(__file__).parent))
        from _record import record

        record("bench_logs", body)


if __name__ == "__main__":
    main()
