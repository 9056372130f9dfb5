"""Start-up cost of a fresh process: ``import wrapsim`` and the first solves, on an empty numba
cache (the first compile) and once the cache is filled (issue 10: <= 2 s of CPU with the cache;
the first compile shows one notice line and ends within 60 s).

Each run is a new ``python -c`` process (BLAS pinned to one thread) that imports wrapsim, loads
the built-in ellipsoid (its distance table read from a disk cache filled beforehand), wraps one
cable over it, then wraps one cable over the smooth ellipsoid cold and once warm-started: the
first solves a user or a vector-env worker meets.  The numba cache and the distance-table cache
are temporary folders (``NUMBA_CACHE_DIR``, ``WRAPSIM_CACHE_DIR``), so the user's caches are not
touched.  CPU = user + system time of the child process; wall = its elapsed time.

    python benchmarks/bench_startup.py [--runs N] [--no-record]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _record import library_commit, record  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: The child: prints CPU seconds at import, after the mesh solve, after the analytic solves, and
#: the number of kernels and compiled signatures it used.
FRESH = r'''
import time
t0 = time.process_time()
import wrapsim
t1 = time.process_time()
from wrapsim import compiled
surface = wrapsim.load_surface("ellipsoid")
mesh = wrapsim.wrap(surface, (-2.0, 0.3, 0.1), (2.0, 0.2, -0.1))
t2 = time.process_time()
shape = wrapsim.Ellipsoid((1.0, 0.75, 0.5))
cold = wrapsim.wrap(shape, (-2.0, 0.3, 0.1), (2.0, 0.2, -0.1))
warm = wrapsim.wrap(shape, (-2.0, 0.31, 0.1), (2.0, 0.2, -0.1), warm_start=cold)
t3 = time.process_time()
assert mesh.status.ok and cold.status.ok and warm.status.ok
used = [d for d in compiled._state["dispatchers"] if d.signatures]
print(t1, t2 - t1, t3 - t2, len(used), sum(len(d.signatures) for d in used), len(compiled._state["dispatchers"]))
'''


#: Fills the distance-table cache (compiles only the heat kernel, in a throw-away folder).
TABLE = 'import wrapsim; wrapsim.load_surface("ellipsoid").distance_matrix(); print(0, 0, 0, 0, 0, 0)'


def fresh_process(numba_cache: str, table_cache: str, code: str = FRESH) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(NUMBA_CACHE_DIR=numba_cache, WRAPSIM_CACHE_DIR=table_cache, PYTHONPATH=str(ROOT),
               OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if run.returncode:
        raise SystemExit(f"fresh process failed:\n{run.stderr}")
    t_import, t_mesh, t_analytic, kernels, signatures, decorated = run.stdout.split()
    notices = [line for line in run.stderr.splitlines() if line.startswith("wrapsim: compiling")]
    return dict(wall=wall, cpu=(after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
                imp=float(t_import), mesh=float(t_mesh), analytic=float(t_analytic), kernels=int(kernels),
                signatures=int(signatures), decorated=int(decorated), notices=len(notices))


def med(runs: list[dict], key: str) -> str:
    x = np.array([r[key] for r in runs])
    return f"{np.median(x):.2f} [{np.percentile(x, 25):.2f}, {np.percentile(x, 75):.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="fresh processes with a filled cache")
    parser.add_argument("--no-record", action="store_true")
    args = parser.parse_args()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as numba_cache, tempfile.TemporaryDirectory() as table_cache:
        with tempfile.TemporaryDirectory() as scratch:  # the ellipsoid's distance table into its disk cache
            fresh_process(scratch, table_cache, TABLE)
        first = fresh_process(numba_cache, table_cache)
        print(f"first compile: {first}", flush=True)
        cached = []
        for _ in range(args.runs):
            cached.append(fresh_process(numba_cache, table_cache))
            print(f"cached: {cached[-1]}", flush=True)
    lines = [
        "## Start-up of a fresh process (benchmarks/bench_startup.py)", "",
        f"wrapsim at {library_commit()}.  A new `python -c` process imports wrapsim, loads the built-in ellipsoid "
        "(distance table from a filled disk cache), wraps one cable over it, then one cable over the smooth "
        "ellipsoid cold and once warm-started.  *First compile* = an empty numba cache folder; *cached* = "
        f"the same folder afterwards, {args.runs} process(es), median [IQR].  CPU s = user + system time of the "
        "process (interpreter start included); import and solve columns are CPU seconds measured inside it.  "
        "Issue 10: <= 2 s of CPU once the cache exists; the first compile shows one notice line and ends within 60 s.",
        "",
        "| run | wall s | CPU s | import CPU s | mesh load + solve CPU s | analytic cold + warm CPU s | notice lines |",
        "| --- | --- | --- | --- | --- | --- | --- |",
        f"| first compile | {first['wall']:.1f} | {first['cpu']:.1f} | {first['imp']:.2f} | {first['mesh']:.2f} "
        f"| {first['analytic']:.1f} | {first['notices']} |",
        f"| cached (x{args.runs}) | {med(cached, 'wall')} | {med(cached, 'cpu')} | {med(cached, 'imp')} "
        f"| {med(cached, 'mesh')} | {med(cached, 'analytic')} | {max(r['notices'] for r in cached)} |",
        "",
        f"Kernels: {first['decorated']} decorated at import; these solves use {first['kernels']} of them, compiled "
        f"for {first['signatures']} type signatures in all.  Load average {os.getloadavg()[0]:.1f} at the end "
        f"(2 cores shared); total run {time.perf_counter() - start:.0f} s wall.",
    ]
    body = "\n".join(lines)
    if args.no_record:
        print(body)
    else:
        record("bench_startup", body)


if __name__ == "__main__":
    main()
