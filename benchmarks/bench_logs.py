"""Cost of logging one environment step to MCAP: write_state, write_action, write_scene, flush.

Writes synthetic steps (random endpoints and contact points, a 66-point path
polyline like ``WrapResult.path_points()`` gives) to a temporary file and
reports the best of several repeats, in microseconds per call, for each
compression.  Also: the one-off cost of the surface mesh message on the
built-in 2562-vertex ellipsoid, reading a 50-step log back, and the file size.

    python benchmarks/bench_logs.py [--steps 2000] [--repeats 5] [--no-record]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from wrapsim.logs import LogWriter, episode_path, read_log, validate_log

METADATA = {"surface": {"name": "bench"}, "solver": {}, "dt": 0.02, "motion": None, "seed": 0}


def _state(rng: np.random.Generator, k: int) -> dict:
    return dict(t=0.02 * k, step=k, origin=rng.normal(size=3), insertion=rng.normal(size=3),
                entry=rng.normal(size=3), exit=rng.normal(size=3), length=float(rng.random()),
                length_rate_fd=float(rng.normal()), length_rate_scholz=float(rng.normal()),
                length_ref=float(rng.random()), length_rate_ref=float(rng.normal()), iterations=4,
                residual=float(rng.random() * 1e-12), converged=True, status="converged")


def _per_call(fn, n: int, repeats: int) -> float:
    """Best over ``repeats`` of the mean time of one call (µs); fn(k) is the k-th call."""
    best = []
    for r in range(repeats):
        t0 = time.perf_counter()
        for k in range(n):
            fn(r * n + k)
        best.append((time.perf_counter() - t0) / n * 1e6)
    return min(best)


def measure(directory: Path, compression: str, steps: int, repeats: int, n_path: int = 66) -> dict[str, float]:
    rng = np.random.default_rng(0)
    states = [_state(rng, k) for k in range(steps * repeats)]
    P = rng.normal(size=(n_path, 3)) * 0.05
    vo, vi = rng.normal(size=3), rng.normal(size=3)
    out = {}
    with LogWriter(episode_path(directory, "bench"), METADATA, compression=compression, flush_every=None) as w:
        out["write_state"] = _per_call(lambda k: w.write_state(states[k]), steps, repeats)
    with LogWriter(episode_path(directory, "bench"), METADATA, compression=compression, flush_every=None) as w:
        out["write_action"] = _per_call(lambda k: w.write_action(0.02 * k, vo, vi), steps, repeats)
    with LogWriter(episode_path(directory, "bench"), METADATA, compression=compression, flush_every=None) as w:
        out["write_scene"] = _per_call(lambda k: w.write_scene(0.02 * k, path_points=P, entry=P[1], exit=P[-2]),
                                       steps, repeats)
    P18 = P[:18]
    with LogWriter(episode_path(directory, "bench"), METADATA, compression=compression, flush_every=None) as w:
        out["write_scene (18-point path)"] = _per_call(
            lambda k: w.write_scene(0.02 * k, path_points=P18, entry=P18[1], exit=P18[-2]), steps, repeats)
    with LogWriter(episode_path(directory, "bench"), METADATA, compression=compression, flush_every=None) as w:
        def step_then_flush(k):
            w.write_step(states[k], v_origin=vo, v_insertion=vi, path_points=P)
            t0 = time.perf_counter()
            w.flush()
            flush_times.append(time.perf_counter() - t0)
        flush_times: list[float] = []
        _per_call(step_then_flush, steps, repeats)
        out["flush"] = statistics.median(flush_times) * 1e6
    for every in (1, 10):
        with LogWriter(episode_path(directory, "bench"), METADATA, compression=compression, flush_every=every) as w:
            out[f"write_step (flush_every={every})"] = _per_call(
                lambda k: w.write_step(states[k], v_origin=vo, v_insertion=vi, path_points=P), steps, repeats)
    return out


def mesh_and_read(directory: Path) -> dict[str, float]:
    from wrapsim import load_surface

    surface = load_surface("ellipsoid")
    rng = np.random.default_rng(1)
    P = rng.normal(size=(66, 3)) * 0.05
    out = {"mesh vertices": surface.n_vertices, "mesh faces": surface.n_faces}
    for compression in ("zstd", "none"):
        path = episode_path(directory, "mesh")
        with LogWriter(path, METADATA, compression=compression) as w:
            t0 = time.perf_counter()
            w.write_scene(0.0, path_points=P, mesh=surface)
            w.flush()
            out[f"mesh message + flush, {compression} (ms)"] = (time.perf_counter() - t0) * 1e3
            for k in range(1, 51):
                w.write_step(_state(rng, k), v_origin=P[0], v_insertion=P[1], path_points=P)
        out[f"50-step file with mesh, {compression} (kB)"] = path.stat().st_size / 1e3
        t0 = time.perf_counter()
        read_log(path)
        out[f"read_log of it, {compression} (ms)"] = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        validate_log(path)
        out[f"validate_log of it, {compression} (ms)"] = (time.perf_counter() - t0) * 1e3
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="calls per repeat")
    parser.add_argument("--repeats", type=int, default=5, help="repeats; the best is reported")
    parser.add_argument("--no-record", action="store_true", help="print only, do not update docs/results.md")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        # one repeat at a time, the compressions interleaved, so that load from other processes on a
        # shared machine spreads over all columns; each cell keeps its best repeat
        results: dict[str, dict[str, float]] = {}
        for _ in range(args.repeats):
            for c in ("none", "lz4", "zstd"):
                one = measure(directory, c, args.steps, 1)
                results[c] = {k: min(v, results.get(c, {}).get(k, v)) for k, v in one.items()}
        once = mesh_and_read(directory)
    names = list(results["none"])
    lines = ["## Logging cost per step (benchmarks/bench_logs.py)", "",
             f"µs per call, best of {args.repeats} x {args.steps} calls; synthetic steps with a 66-point path "
             "polyline, contact points and a reference; `flush` is the best repeat's median of one flush after each step.  Chunks of one step (~5 kB) are below `MIN_COMPRESSED_CHUNK` (8 KiB) and stored uncompressed whatever the option, so the columns differ by noise except for the mesh.", "",
             "| call | " + " | ".join(results) + " |", "|---|" + "---|" * len(results)]
    lines += [f"| {n} | " + " | ".join(f"{results[c][n]:.1f}" for c in results) + " |" for n in names]
    lines += ["", "| one-off | value |", "|---|---|"]
    lines += [f"| {k} | {v:.3g} |" for k, v in once.items()]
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
