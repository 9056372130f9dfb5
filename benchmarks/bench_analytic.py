"""Speed of warm-started analytic wrapping: wrapsim against OpenSim 4.6's Scholz2015GeometryPath.

Both run the same scenes (tests/analytic/opensim_scene.py: a 50-step, 0.02 s
motion of the origin over a sphere, two ellipsoids and a torus) in the same
process.  One *evaluation* is one step: OpenSim sets the origin's
coordinates and speeds, realizes velocity and reads length and lengthening
speed; wrapsim calls ``wrap_shape(..., warm_start=previous)`` and
``result.rate(v)``.  The machine is shared and noisy, so the two are
interleaved motion by motion, ``REPEATS`` times, and we report medians and
interquartile ranges of the per-evaluation times, and the median (IQR) of
the per-repeat ratio wrapsim / OpenSim.

Run: ``python benchmarks/bench_analytic.py``
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "analytic"))

from _record import record  # noqa: E402
from opensim_scene import OpenSimScene, cases  # noqa: E402

from wrapsim.analytic import wrap_shape  # noqa: E402

REPEATS = 7


def time_opensim(scene, case) -> np.ndarray:
    out = np.empty(case.steps)
    for k in range(case.steps):
        O = case.origin_at(k)
        t0 = time.perf_counter()
        scene.evaluate(O, case.velocity)
        out[k] = time.perf_counter() - t0
    return out


def time_wrapsim(case, first) -> np.ndarray:
    out = np.empty(case.steps)
    result = first
    for k in range(case.steps):
        O = case.origin_at(k)
        t0 = time.perf_counter()
        result = wrap_shape(case.shape, O, case.insertion, warm_start=result)
        result.rate(case.velocity)
        out[k] = time.perf_counter() - t0
    return out


def iqr(x) -> tuple[float, float]:
    return float(np.percentile(x, 25)), float(np.percentile(x, 75))


def main() -> None:
    rows = []
    for case in cases():
        first = wrap_shape(case.shape, case.origin, case.insertion, hint=case.hint)  # the cold start, untimed
        o_times, w_times, ratios = [], [], []
        for _ in range(REPEATS):
            scene = OpenSimScene(case)  # fresh state: OpenSim warm-starts from its previous solution too
            scene.evaluate(case.origin, case.velocity)  # its first (cold) solve, untimed
            to = time_opensim(scene, case)
            tw = time_wrapsim(case, first)
            o_times.append(to)
            w_times.append(tw)
            ratios.append(np.median(tw) / np.median(to))
        to, tw = np.concatenate(o_times) * 1e6, np.concatenate(w_times) * 1e6
        rows.append((case.name, np.median(to), iqr(to), np.median(tw), iqr(tw), np.median(ratios), iqr(ratios)))
    lines = [
        "## Analytic wrapping speed: wrapsim vs OpenSim 4.6 (Scholz2015GeometryPath)",
        "",
        f"Warm-started evaluations along the 50-step motions of tests/analytic/opensim_scene.py, "
        f"{REPEATS} interleaved repeats; times per evaluation in µs, median [IQR]; "
        "ratio = wrapsim / OpenSim per repeat, median [IQR].  Issue 4's goal: ratio ≤ 3 on the ellipsoid.",
        "",
        "| case | OpenSim µs | wrapsim µs | ratio |",
        "| --- | --- | --- | --- |",
    ]
    for name, mo, qo, mw, qw, mr, qr in rows:
        lines.append(f"| {name} | {mo:.0f} [{qo[0]:.0f}, {qo[1]:.0f}] | {mw:.0f} [{qw[0]:.0f}, {qw[1]:.0f}] "
                     f"| {mr:.1f} [{qr[0]:.1f}, {qr[1]:.1f}] |")
    record("bench_analytic", "\n".join(lines))


if __name__ == "__main__":
    main()
