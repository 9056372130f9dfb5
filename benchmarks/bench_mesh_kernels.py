"""Speed of the mesh solver's compiled inner loops against OpenSim 4.6's warm ellipsoid evaluation.

The mesh is the built-in 2562-vertex ellipsoid, the triangle-mesh twin of the
ellipsoid (1, 0.75, 0.5) of tests/analytic/opensim_scene.py; the cable follows
that scene's 50-step, 0.02 s motion of the origin.  In one process, interleaved
``REPEATS`` times (the machine is shared and noisy), we time per call:

- OpenSim: one warm evaluation of the scene (set the origin's coordinates and
  speeds, realize velocity, read length and lengthening speed);
- ``wrap``: one warm step of ``wrapsim.wrap(surface, O, I, warm_start=previous)``
  plus ``result.rate(v)``, the same quantities OpenSim returns;
- ``evaluate+jacobian``: ``ContactModel.evaluate(P, Q, O, I, jacobian=True)`` at
  the converged contact points of each step;
- ``evaluate``: the same without the Jacobian;
- ``walk``: ``SurfaceWalker.walk`` moving the step's entry point by its
  displacement to the next step's (what the warm-start predictor does).

Per-call times are CPU time of the calling thread (``time.thread_time``), for
OpenSim and wrapsim alike: on a shared machine wall time mostly measures the
other processes.  Medians and interquartile ranges of the per-call times over
all repeats; the ratio to OpenSim is per repeat (median over the 50 steps),
median [IQR].

Where a warm step's time goes: more passes of the warm steps with the
compiled warm step (``warm_kernel.warm_step_kernel``) and its wrapper
(``WarmStep.run``) wrapped in timers give the share of the step spent in the
kernel, its wrapper and the Python around it; a cProfile pass lists the
functions with the largest own time.

Start-up: a fresh process on an empty numba cache folder loads the surface and
runs one evaluate, jacobian and walk (compiling those kernels), then again on
the filled cache.

Run: ``python benchmarks/bench_mesh_kernels.py [--no-record] [--json out.json] [--before before.json]``
(BLAS pinned to one thread).  ``--before`` adds the figures of an earlier run
(``--json`` of the tree before the change) as a column.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import cProfile  # noqa: E402
import json  # noqa: E402
import pstats  # noqa: E402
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

from _record import library_commit, record  # noqa: E402
from opensim_scene import OpenSimScene, cases  # noqa: E402

import wrapsim  # noqa: E402
from wrapsim.wrap import warm_kernel  # noqa: E402
from wrapsim.wrap.cache import model_of  # noqa: E402

REPEATS = 7
#: Per-call times are this thread's CPU time: on the shared 2-core machine wall time mostly measures
#: the other processes (a 40 µs call descheduled once costs milliseconds); both sides use the same clock.
clock = time.thread_time

FRESH = """
import time
t0, c0 = time.perf_counter(), time.process_time()
import numpy as np
import wrapsim
from wrapsim.wrap.cache import model_of
s = wrapsim.load_surface("ellipsoid")
model = model_of(s)
s.distance_table
t1, c1 = time.perf_counter(), time.process_time()
P, Q = (10, np.array([0.2, 0.3, 0.5])), (2000, np.array([0.3, 0.3, 0.4]))
ev = model.evaluate(P, Q, np.array([2.5, 0.5, 0.3]), np.array([-2.5, 0.2, -0.4]), jacobian=True)
model.walker.walk(P[0], P[1], 0.05 * ev.P.Zu)
t2, c2 = time.perf_counter(), time.process_time()
print(t1 - t0, t2 - t1, c1 - c0, c2 - c1)
"""


def iqr(x) -> tuple[float, float]:
    return float(np.percentile(x, 25)), float(np.percentile(x, 75))


def motion(surface, case):
    """The warm results along the motion (cold start untimed) and their contact points."""
    r = wrapsim.wrap(surface, case.origin, case.insertion)
    first = r
    steps = []
    for k in range(case.steps):
        r = wrapsim.wrap(surface, case.origin_at(k), case.insertion, warm_start=r)
        if not r.status.ok or not r.segments:
            raise SystemExit(f"step {k}: {r.status.value} {r.failure}")
        seg = r.segments[0]
        steps.append(((seg.entry.face, seg.entry.bary), (seg.exit.face, seg.exit.bary), seg.entry.xyz))
    return first, steps


def time_opensim(scene, case) -> np.ndarray:
    out = np.empty(case.steps)
    for k in range(case.steps):
        O = case.origin_at(k)
        t0 = clock()
        scene.evaluate(O, case.velocity)
        out[k] = clock() - t0
    return out


def time_wrap(surface, case, first) -> np.ndarray:
    out = np.empty(case.steps)
    r = first
    for k in range(case.steps):
        O = case.origin_at(k)
        t0 = clock()
        r = wrapsim.wrap(surface, O, case.insertion, warm_start=r)
        r.rate(case.velocity)
        out[k] = clock() - t0
    return out


def time_evaluate(model, case, steps, jac: bool) -> np.ndarray:
    out = np.empty(len(steps))
    for k, (P, Q, _) in enumerate(steps):
        O = case.origin_at(k)
        t0 = clock()
        model.evaluate(P, Q, O, case.insertion, jacobian=jac)
        out[k] = clock() - t0
    return out


def time_walk(model, steps) -> np.ndarray:
    out = np.empty(len(steps) - 1)
    w = model.walker
    for k in range(len(steps) - 1):
        (face, bary), _, x = steps[k]
        Z = steps[k + 1][2] - x
        t0 = clock()
        w.walk(face, bary, Z)
        out[k] = clock() - t0
    return out


def split(surface, case, first, passes: int = 3) -> dict:
    """Per warm step: µs in the compiled warm step (``warm_step_kernel``), in its wrapper
    (``WarmStep.run``: output arrays, numba's dispatch of its arguments), and the rest (wrap_meshes'
    checks, packing the warm start, building the result, ``rate``); medians over the steps of
    ``passes`` runs of the motion (timed as in ``time_wrap``), and the steps handed to Python."""
    spent = {"kernel": 0.0, "run": 0.0}
    original_kernel, original_run = warm_kernel.warm_step_kernel, warm_kernel.WarmStep.run

    def timed_kernel(*args):
        t0 = clock()
        try:
            return original_kernel(*args)
        finally:
            spent["kernel"] += clock() - t0

    def timed_run(self, *args):
        t0 = clock()
        try:
            return original_run(self, *args)
        finally:
            spent["run"] += clock() - t0

    rows, handed = [], 0
    warm_kernel.warm_step_kernel, warm_kernel.WarmStep.run = timed_kernel, timed_run
    try:
        for _ in range(passes):
            r = first
            for k in range(case.steps):
                s0 = dict(spent)
                t0 = clock()
                r = wrapsim.wrap(surface, case.origin_at(k), case.insertion, warm_start=r)
                r.rate(case.velocity)
                total = clock() - t0
                handed += "compiled_step" in r.diagnostics
                kern, run = spent["kernel"] - s0["kernel"], spent["run"] - s0["run"]
                rows.append([kern * 1e6, (run - kern) * 1e6, (total - run) * 1e6, total * 1e6])
    finally:
        warm_kernel.warm_step_kernel, warm_kernel.WarmStep.run = original_kernel, original_run
    rows = np.array(rows)
    return {"kernel_us": float(np.median(rows[:, 0])), "wrapper_us": float(np.median(rows[:, 1])),
            "rest_us": float(np.median(rows[:, 2])), "step_us": float(np.median(rows[:, 3])),
            "kernel_share": float(np.median(rows[:, 0] / rows[:, 3])), "steps": len(rows), "handed": handed}


def profile(surface, case, first, top: int = 12) -> dict:
    """(function, own µs per step, cumulative µs per step, calls per step) of warm steps: the largest
    own times of any function, and the largest cumulative times of wrapsim's functions (the phases)."""
    prof = cProfile.Profile()
    prof.enable()
    time_wrap(surface, case, first)
    prof.disable()
    stats = pstats.Stats(prof).stats
    rows, ours = [], []
    for (file, line, name), (_, calls, tt, ct, _) in stats.items():
        inside = file.startswith(str(ROOT / "wrapsim"))
        short = f"{os.path.relpath(file, ROOT) if inside else os.path.basename(file)}:{name}"
        row = (short, tt * 1e6 / case.steps, ct * 1e6 / case.steps, calls / case.steps)
        rows.append(row)
        if inside:
            ours.append(row)
    rows.sort(key=lambda r: -r[1])
    ours.sort(key=lambda r: -r[2])
    return {"own": rows[:top], "cumulative": ours[:2 * top]}


def fresh_process(cache: str) -> tuple[float, ...]:
    """Wall and CPU seconds of a fresh process, and its set-up / first-calls split (wall, then CPU)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-c", FRESH], env=env, cwd=ROOT, capture_output=True, text=True,
                         check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return (wall, cpu, *map(float, run.stdout.split()))


def measure(repeats: int, fresh: bool) -> dict:
    case = next(c for c in cases() if c.name == "ellipsoid")
    surface = wrapsim.load_surface("ellipsoid")
    assert surface.n_vertices == 2562 and surface.analytic["kind"] == "ellipsoid"
    model = model_of(surface)
    first, steps = motion(surface, case)
    names = ("opensim", "wrap", "evaluate+jacobian", "evaluate", "walk")
    times = {k: [] for k in names}
    ratios = []
    for _ in range(repeats):
        scene = OpenSimScene(case)
        scene.evaluate(case.origin, case.velocity)  # its cold solve, untimed
        to = time_opensim(scene, case)
        tw = time_wrap(surface, case, first)
        times["opensim"].append(to)
        times["wrap"].append(tw)
        times["evaluate+jacobian"].append(time_evaluate(model, case, steps, True))
        times["evaluate"].append(time_evaluate(model, case, steps, False))
        times["walk"].append(time_walk(model, steps))
        ratios.append(np.median(tw) / np.median(to))
    out = {"commit": library_commit(), "repeats": repeats, "times": {},
           "ratio": [float(np.median(ratios)), *iqr(ratios)]}
    for k, v in times.items():
        x = np.concatenate(v) * 1e6
        out["times"][k] = [float(np.median(x)), *iqr(x)]
    out["split"] = split(surface, case, first)
    out["profile"] = profile(surface, case, first)
    if fresh:
        with tempfile.TemporaryDirectory() as cache:
            out["fresh"] = {"first (compiles)": fresh_process(cache), "cached": fresh_process(cache)}
    return out


def fmt(t) -> str:
    return f"{t[0]:.1f} [{t[1]:.1f}, {t[2]:.1f}]"


def report(now: dict, before: dict | None) -> str:
    o = now["times"]["opensim"][0]
    head = "| call | µs now | / OpenSim |"
    if before:
        head += f" µs before ({before['commit']}) | / OpenSim before |"
    lines = [
        "## Mesh solver kernels: wrapsim vs OpenSim 4.6 (benchmarks/bench_mesh_kernels.py)",
        "",
        f"wrapsim at {now['commit']}.  Built-in 2562-vertex ellipsoid (the mesh twin of the ellipsoid (1, 0.75, "
        f"0.5)), the 50-step 0.02 s origin motion of tests/analytic/opensim_scene.py's ellipsoid scene, "
        f"{now['repeats']} interleaved repeats; CPU µs per call (thread time), median [IQR] over all calls; the ratio of a warm step is "
        "per repeat (median of 50 steps) / OpenSim's, median [IQR]; other rows / OpenSim's median.  "
        "Issue 10's goal: a warm step (`wrap` + `rate`) ≤ 1.5 x OpenSim's warm ellipsoid evaluation."
        + (f"  *Before*: the same script on the tree at {before['commit']} (`--json` of that run, on the same "
           "machine at another time, so under another load), with its own OpenSim timings." if before else ""),
        "",
        head,
        "| --- | --- | --- |" + (" --- | --- |" if before else ""),
    ]
    labels = {"opensim": "OpenSim warm evaluation (length + speed)", "wrap": "wrapsim warm step (`wrap` + `rate`)",
              "evaluate+jacobian": "`ContactModel.evaluate(..., jacobian=True)`",
              "evaluate": "`ContactModel.evaluate(..., jacobian=False)`",
              "walk": "`SurfaceWalker.walk` (predictor step)"}
    for k, label in labels.items():
        t = now["times"][k]
        ratio = (f"{now['ratio'][0]:.2f} [{now['ratio'][1]:.2f}, {now['ratio'][2]:.2f}]" if k == "wrap"
                 else f"{t[0] / o:.2f}")
        row = f"| {label} | {fmt(t)} | {ratio} |"
        if before:
            b, bo = before["times"][k], before["times"]["opensim"][0]
            bratio = (f"{before['ratio'][0]:.2f} [{before['ratio'][1]:.2f}, {before['ratio'][2]:.2f}]" if k == "wrap"
                      else f"{b[0] / bo:.2f}")
            row += f" {fmt(b)} | {bratio} |"
        lines.append(row)
    sp = now["split"]
    lines += [
        "",
        f"Where a warm step goes ({sp['steps'] // 50} more passes of the motion with the parts timed; medians over "
        f"the {sp['steps']} steps, of which {sp['handed']} were handed by the kernel to the Python path):",
        "",
        "| part | µs per step (median) |",
        "| --- | --- |",
        f"| `warm_kernel.warm_step_kernel` (clearance, O-I hit, predictor, Newton, lift-off test, verification, "
        f"lengths, continuity) | {sp['kernel_us']:.1f} ({100 * sp['kernel_share']:.0f} % of a step) |",
        f"| `WarmStep.run` around it (output arrays, numba's argument dispatch) | {sp['wrapper_us']:.1f} |",
        f"| the rest (`wrap` dispatch, option and endpoint checks, packing the warm start, building the "
        f"`WrapResult`, `rate`) | {sp['rest_us']:.1f} |",
        f"| whole warm step | {sp['step_us']:.1f} |",
    ]
    for key, title in (("cumulative", "wrapsim's functions by cumulative time (the phases of a step)"),
                       ("own", "largest own times, any function")):
        lines += ["", f"Warm steps under cProfile (slower than above), {title}; µs per step:", "",
                  "| function | calls per step | own µs | cumulative µs |", "| --- | --- | --- | --- |"]
        for name, tt, ct, calls in now["profile"][key]:
            lines.append(f"| `{name}` | {calls:.1f} | {tt:.1f} | {ct:.1f} |")
    if "fresh" in now:
        lines += ["", "Fresh process (import wrapsim, load the ellipsoid with its cached distance table, then one "
                  "evaluate + Jacobian + walk: the first calls compile or load the mesh kernels) on an empty numba "
                  "cache folder, then on the filled one; seconds, wall and CPU:", "",
                  "| run | whole process wall | whole process CPU | import + load wall / CPU "
                  "| first calls wall / CPU |",
                  "| --- | --- | --- | --- | --- |"]
        for name, (wall, cpu, t_setup, t_first, c_setup, c_first) in now["fresh"].items():
            lines.append(f"| {name} | {wall:.2f} | {cpu:.2f} | {t_setup:.2f} / {c_setup:.2f} | "
                         f"{t_first:.2f} / {c_first:.2f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-record", action="store_true", help="print, do not write docs/results.md")
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--before", help="figures of an earlier run (its --json) to show beside")
    ap.add_argument("--repeats", type=int, default=REPEATS)
    ap.add_argument("--no-fresh", action="store_true", help="skip the fresh-process start-up runs")
    args = ap.parse_args()
    now = measure(args.repeats, not args.no_fresh)
    if args.json:
        Path(args.json).write_text(json.dumps(now, indent=1))
    before = json.loads(Path(args.before).read_text()) if args.before else None
    body = report(now, before)
    if args.no_record:
        print(body)
    else:
        record("bench_mesh_kernels", body)


if __name__ == "__main__":
    main()
