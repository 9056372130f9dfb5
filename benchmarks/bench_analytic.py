"""Speed of warm-started analytic wrapping: wrapsim against OpenSim 4.6's Scholz2015GeometryPath.

Both run the same scenes (tests/analytic/opensim_scene.py: a 50-step, 0.02 s
motion of the origin over a sphere, a cylinder, two ellipsoids and a torus)
in the same process.  One *evaluation* is one step: OpenSim sets the
origin's coordinates and speeds, realizes velocity and reads length and
lengthening speed; wrapsim calls ``wrap_shape(..., warm_start=previous)`` and
``result.rate(v)``.  The machine is shared and noisy, so the two are
interleaved motion by motion, ``REPEATS`` times, and we report medians and
interquartile ranges of the per-evaluation times, and the median (IQR) of
the per-repeat ratio wrapsim / OpenSim.

wrapsim's time is split into the compiled warm step alone
(``solver.warm_solve``, called with the same arguments right after each
evaluation) and the Python around it (argument checks, result building, the
rate): the difference of the two medians.

Start-up: a fresh process (``python -c``: import wrapsim, one cold and one
warm solve on the ellipsoid) is timed twice on an empty numba cache folder
(``NUMBA_CACHE_DIR`` in a temporary folder): the first run compiles every
kernel, the second loads them.  Wall and CPU seconds.

Run: ``python benchmarks/bench_analytic.py`` (BLAS is pinned to one thread).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT / "tests" / "analytic"))

from _record import record  # noqa: E402
from opensim_scene import OpenSimScene, cases  # noqa: E402

from wrapsim.analytic import path, solver, wrap_shape  # noqa: E402

REPEATS = 7

FRESH = """
import time
t0 = time.perf_counter()
import numpy as np
import wrapsim
from wrapsim.analytic import Ellipsoid, wrap_shape
t1 = time.perf_counter()
shape = Ellipsoid((1.0, 0.75, 0.5))
r = wrap_shape(shape, (-2.0, 0.5, 0.1), (2.0, 0.3, -0.1), hint=(0.0, 1.0, 0.0))
r = wrap_shape(shape, (-2.0, 0.51, 0.1), (2.0, 0.3, -0.1), warm_start=r)
t2 = time.perf_counter()
assert r.status.value == "converged"
print(t1 - t0, t2 - t1)
"""


def time_opensim(scene, case) -> np.ndarray:
    out = np.empty(case.steps)
    for k in range(case.steps):
        O = case.origin_at(k)
        t0 = time.perf_counter()
        scene.evaluate(O, case.velocity)
        out[k] = time.perf_counter() - t0
    return out


def _kernel_args(shape, O, I, previous, out):
    """The arguments wrap_shape hands to the compiled warm step."""
    return (shape._kind, shape._geometry, O, I, previous.warm.path, True, path.inside_limit(shape),
            *solver.newton_arguments(shape), out)


def time_wrapsim(case, first) -> tuple[np.ndarray, np.ndarray]:
    """Per-step times of wrap_shape + rate, and of the compiled warm step alone on the same input."""
    out = np.empty(case.steps)
    kern = np.empty(case.steps)
    buf = np.empty(path.OUT_SIZE)
    result = first
    for k in range(case.steps):
        O = case.origin_at(k)
        previous = result
        t0 = time.perf_counter()
        result = wrap_shape(case.shape, O, case.insertion, warm_start=previous)
        result.rate(case.velocity)
        out[k] = time.perf_counter() - t0
        args = _kernel_args(case.shape, O, case.insertion, previous, buf)
        t0 = time.perf_counter()
        solver.warm_solve(*args)
        kern[k] = time.perf_counter() - t0
    return out, kern


def iqr(x) -> tuple[float, float]:
    return float(np.percentile(x, 25)), float(np.percentile(x, 75))


def fresh_process(cache: str) -> tuple[float, float, float, float]:
    """Wall and CPU seconds of a fresh process, and its import / first-solve split (wall)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-c", FRESH], env=env, cwd=ROOT, capture_output=True, text=True,
                         check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    t_import, t_solve = map(float, run.stdout.split())
    return wall, cpu, t_import, t_solve


def main() -> None:
    rows = []
    for case in cases():
        first = wrap_shape(case.shape, case.origin, case.insertion, hint=case.hint)  # the cold start, untimed
        o_times, w_times, k_times, ratios = [], [], [], []
        for _ in range(REPEATS):
            scene = OpenSimScene(case)  # fresh state: OpenSim warm-starts from its previous solution too
            scene.evaluate(case.origin, case.velocity)  # its first (cold) solve, untimed
            to = time_opensim(scene, case)
            tw, tk = time_wrapsim(case, first)
            o_times.append(to)
            w_times.append(tw)
            k_times.append(tk)
            ratios.append(np.median(tw) / np.median(to))
        to, tw, tk = (np.concatenate(x) * 1e6 for x in (o_times, w_times, k_times))
        rows.append((case.name, np.median(to), iqr(to), np.median(tw), iqr(tw), np.median(ratios), iqr(ratios),
                     np.median(tk), np.median(tw) - np.median(tk)))
    with tempfile.TemporaryDirectory() as cache:
        compile_run = fresh_process(cache)
        cached_run = fresh_process(cache)
    lines = [
        "## Analytic wrapping speed: wrapsim vs OpenSim 4.6 (Scholz2015GeometryPath)",
        "",
        f"Warm-started evaluations (solve + rate) along the 50-step motions of tests/analytic/opensim_scene.py, "
        f"{REPEATS} interleaved repeats; times per evaluation in µs, median [IQR]; "
        "ratio = wrapsim / OpenSim per repeat, median [IQR].  Issue 10's goal: ratio ≤ 1.0 on every shape.  "
        "kernel = the compiled warm step alone (numba), Python = the rest (checks, result, rate).",
        "",
        "| case | OpenSim µs | wrapsim µs | ratio | kernel µs | Python µs |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, mo, qo, mw, qw, mr, qr, mk, mp in rows:
        lines.append(f"| {name} | {mo:.1f} [{qo[0]:.1f}, {qo[1]:.1f}] | {mw:.1f} [{qw[0]:.1f}, {qw[1]:.1f}] "
                     f"| {mr:.2f} [{qr[0]:.2f}, {qr[1]:.2f}] | {mk:.1f} | {mp:.1f} |")
    lines += [
        "",
        "Fresh process (import wrapsim, one cold and one warm solve on the ellipsoid), on an empty numba cache "
        "folder and again once it is filled:",
        "",
        "| run | wall s | CPU s | import s | first solves s |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, (wall, cpu, t_import, t_solve) in (("first (compiles)", compile_run), ("cached", cached_run)):
        lines.append(f"| {name} | {wall:.2f} | {cpu:.2f} | {t_import:.2f} | {t_solve:.2f} |")
    record("bench_analytic", "\n".join(lines))


if __name__ == "__main__":
    main()
