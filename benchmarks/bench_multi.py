"""A cable over several obstacles, analytic shapes and meshes mixed (wrapsim/wrap/multi.py).

1. Two analytic shapes against OpenSim 4.6's Scholz2015GeometryPath over the
   same two obstacles (tests/wrap/opensim_multi.py: four 50-step, 0.02 s
   motions of the origin).  Per scene: the largest relative length gap and
   rate gap (in units of the origin's speed) over the first run of the motion
   (OpenSim warm-starts its path from its last state: in the later repeats
   its first step jumps back from the motion's far end and lands 2e-6 of the
   speed off on the cylinder scene, where wrapsim's cold step is unchanged); the time per
   warm step of wrapsim (joint Newton on the warm steps), of OpenSim and of
   wrapsim with the block Gauss-Seidel sweeps only, interleaved step by step
   ``REPEATS`` times (median [IQR] of the per-step times, and of the
   per-repeat ratio to OpenSim); how many warm steps the joint Newton solved
   and its iterations; the sweeps per warm step of the sweeps-only path and
   the largest length difference between the two; wrapsim's cold solve at
   every fifth step of the motion.
2. Shape + mesh: an analytic sphere and the 642-vertex twin of another, and a
   row shape - mesh - shape; cold and warm times (a 40-step motion), sweeps,
   and the length against the all-analytic chain and against the mesh-only
   chain over the twins.
3. Random scenes: two shapes (spheres, rotated ellipsoids) with a mesh
   between them in about a third, endpoints drawn around them; a cold solve
   and 20 warm steps of 0.02 m each, judged by tests/invariants (validity of
   every result, the 1-Lipschitz bound along the motion; a jump that comes
   with a ``side_switch`` event is a branch that ended, counted apart).

Run: ``python benchmarks/bench_multi.py [--quick] [--no-record]`` (BLAS pinned to one thread).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "wrap"))

from _record import library_commit, record  # noqa: E402
from invariants import lipschitz_violations, violations  # noqa: E402
from opensim_multi import OpenSimTwo, rotation_xyz, two_cases  # noqa: E402

import wrapsim  # noqa: E402
from wrapsim import defaults  # noqa: E402
from wrapsim.analytic import Ellipsoid, Sphere  # noqa: E402
from wrapsim.result import Event  # noqa: E402
from wrapsim.wrap import joint  # noqa: E402
from wrapsim.wrap.solver import wrap_meshes  # noqa: E402

REPEATS = 5
#: Sub-steps of a jumping step that ends_at_a_fold follows the branch in.
FOLD_SUBSTEPS = 200


def med_iqr(x, scale=1.0, digits=1) -> str:
    x = np.asarray(x, float) * scale
    q1, m, q3 = np.percentile(x, [25, 50, 75])
    return f"{m:.{digits}f} [{q1:.{digits}f}, {q3:.{digits}f}]"


def timed(fn, *a, **k):
    t0 = time.perf_counter()
    r = fn(*a, **k)
    return r, time.perf_counter() - t0


# --- 1. OpenSim ------------------------------------------------------------------------------------
def _motion(case, shapes, hints, scene, rep, w_rep, o_rep, s_rep, stats) -> tuple[float, float]:
    """One pass of the motion, wrapsim (joint Newton), OpenSim and wrapsim (sweeps only) interleaved step by step."""
    len_gap = rate_gap = 0.0
    speed = float(np.linalg.norm(case.velocity))
    r = s = None
    for k in range(case.steps):
        O = case.origin_at(k)
        (L, v), dt_o = timed(scene.evaluate, O, case.velocity)
        t0 = time.perf_counter()
        r = wrapsim.wrap(shapes, O, case.insertion, warm_start=r, hint=hints)
        rate = r.rate(case.velocity)
        dt_w = time.perf_counter() - t0
        defaults.JOINT_NEWTON = False
        try:
            t0 = time.perf_counter()
            s = wrapsim.wrap(shapes, O, case.insertion, warm_start=s, hint=hints)
            s.rate(case.velocity)
            dt_s = time.perf_counter() - t0
        finally:
            defaults.JOINT_NEWTON = True
        if k > 0:  # the first step is cold
            w_rep.append(dt_w)
            o_rep.append(dt_o)
            s_rep.append(dt_s)
            if rep == 0:
                joint = r.diagnostics.get("joint", {})
                stats["joint"] += joint.get("code") == "solved" and r.diagnostics["sweeps"] == 0
                stats["iterations"].append(joint.get("iterations", 0))
                stats["sweeps"].append(s.diagnostics["sweeps"])
                stats["vs_sweeps"] = max(stats["vs_sweeps"], abs(r.length - s.length) / s.length)
        if rep == 0:  # later repeats start OpenSim's warm-started path from the motion's far end
            len_gap = max(len_gap, abs(r.length - L) / L)
            rate_gap = max(rate_gap, abs(rate - v) / speed)
    return len_gap, rate_gap


def opensim_section(repeats: int) -> str:
    rows = []
    for case in two_cases():
        scene = OpenSimTwo(case)
        shapes, hints = list(case.shapes), list(case.hints)
        t_w, t_o, t_s, ratios, s_ratios = [], [], [], [], []
        stats = {"joint": 0, "iterations": [], "sweeps": [], "vs_sweeps": 0.0}
        len_gap = rate_gap = 0.0
        for rep in range(repeats):
            w_rep, o_rep, s_rep = [], [], []
            gaps = _motion(case, shapes, hints, scene, rep, w_rep, o_rep, s_rep, stats)
            if rep == 0:
                len_gap, rate_gap = gaps
            t_w += w_rep
            t_o += o_rep
            t_s += s_rep
            ratios.append(np.median(w_rep) / np.median(o_rep))
            s_ratios.append(np.median(s_rep) / np.median(o_rep))
        cold = [timed(wrapsim.wrap, shapes, case.origin_at(k), case.insertion, hint=hints)[1]
                for k in range(0, case.steps, 5)]
        its = stats["iterations"]
        rows.append(f"| {case.name} | {len_gap:.1e} | {rate_gap:.1e} | {med_iqr(t_o, 1e6)} | {med_iqr(t_w, 1e6)} | "
                    f"{med_iqr(ratios, digits=2)} | {stats['joint']}/{case.steps - 1} | {np.median(its):.0f} / "
                    f"{max(its)} | {med_iqr(t_s, 1e6)} | {med_iqr(s_ratios, digits=2)} | "
                    f"{np.median(stats['sweeps']):.0f} / {max(stats['sweeps'])} | {stats['vs_sweeps']:.1e} | "
                    f"{med_iqr(cold, 1e3, 2)} |")
    return "\n".join([
        "### Two analytic shapes against OpenSim 4.6 (Scholz2015GeometryPath, two obstacles)",
        f"50-step motions, {repeats} interleaved repeats (step by step: wrapsim, OpenSim, wrapsim with the sweeps "
        "only); times per warm step (length and rate) in µs, median [IQR] over all steps; ratio: median [IQR] over "
        "the repeats of the per-repeat median ratio to OpenSim; joint: warm steps solved by the joint Newton, its "
        "iterations median / max; sweeps: the block Gauss-Seidel path alone (`JOINT_NEWTON = False`, Anderson "
        f"depth {defaults.MULTI_ANDERSON_DEPTH}), its sweeps per warm step median / max and the largest relative "
        "length difference of the two; cold in ms.",
        "",
        "| scene | max rel. length gap | max rate gap / speed | OpenSim µs | wrapsim µs | ratio | joint | joint its "
        "| sweeps µs | sweeps ratio | sweeps | joint vs sweeps | wrapsim cold ms |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *rows,
    ])


# --- 2. shape + mesh ---------------------------------------------------------------------------------
def mixed_section(steps: int) -> str:
    A, B = Sphere(0.5, (-0.8, 0.0, 0.0)), Sphere(0.4, (0.7, 0.1, 0.05))
    Am, Bm = A.to_mesh(3), B.to_mesh(3)
    middle = Ellipsoid((0.4, 0.3, 0.3), (0.0, 0.05, 0.0))
    right = Ellipsoid((0.5, 0.35, 0.3), (1.0, -0.05, 0.0), rotation_xyz((0.2, -0.3, 0.4)))
    left = Sphere(0.45, (-1.0, 0.0, 0.0))
    mm = middle.to_mesh(3)
    scenes = [
        ("sphere + sphere mesh", [A, Bm], [A, B], [Am, Bm], np.array([-2.0, 0.3, 0.1]), np.array([2.0, 0.35, -0.1])),
        ("sphere mesh + sphere", [Am, B], [A, B], [Am, Bm], np.array([-2.0, 0.3, 0.1]), np.array([2.0, 0.35, -0.1])),
        ("sphere + ellipsoid mesh + ellipsoid", [left, mm, right], [left, middle, right],
         [left.to_mesh(3), mm, right.to_mesh(3)], np.array([-2.2, 0.25, 0.1]), np.array([2.2, 0.2, -0.1])),
    ]
    direction = np.array([0.2, 1.0, 0.3]) / np.linalg.norm([0.2, 1.0, 0.3])
    rows = []
    for name, obstacles, analytic, twins, O, I in scenes:
        r, t_cold = timed(wrapsim.wrap, obstacles, O, I)
        exact = wrapsim.wrap(analytic, O, I)
        twin = wrap_meshes(twins, O, I)
        warm_t, sweeps, results = [], [], [r]
        for k in range(1, steps + 1):
            x, dt = timed(wrapsim.wrap, obstacles, O + 0.01 * k * direction, I, warm_start=results[-1])
            results.append(x)
            warm_t.append(dt)
            sweeps.append(x.diagnostics.get("sweeps", 0))
        ok = sum(x.status.ok for x in results)
        valid = sum(x.status.ok and not violations(x, obstacles if name != "sphere + ellipsoid mesh + ellipsoid"
                                                      else obstacles) for x in results[::5])
        jumps = len(lipschitz_violations(results))
        rows.append(f"| {name} | {r.status.value} | {1e3 * t_cold:.0f} | {med_iqr(warm_t, 1e3, 2)} | "
                    f"{np.median(sweeps):.0f} / {max(sweeps)} | {ok}/{len(results)} | {valid}/{len(results[::5])} | "
                    f"{jumps} | {(r.length - exact.length) / exact.length:+.1e} | "
                    f"{(r.length - twin.length) / twin.length:+.1e} | {(twin.length - exact.length) / exact.length:+.1e} |")
    return "\n".join([
        "### Shapes and meshes mixed",
        f"Cold solve, then {steps} warm steps of 0.01 m of the origin; relative length differences of the mixed "
        "chain from the all-analytic chain and from the mesh-only chain over the 642-vertex twins (the last "
        "column: the twins' own heat-method error).",
        "",
        "| scene | cold status | cold ms | warm ms | sweeps | ok | valid (every 5th) | Lipschitz jumps "
        "| vs analytic | vs twins | twins vs analytic |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *rows,
    ])


# --- 3. random scenes ------------------------------------------------------------------------------
def random_scene(rng: np.random.Generator):
    shapes = []
    for x in (-0.9, 0.9):
        c = np.array([x, rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)])
        if rng.random() < 0.5:
            shapes.append(Sphere(rng.uniform(0.3, 0.6), c))
        else:
            R = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
            shapes.append(Ellipsoid(rng.uniform(0.25, 0.6, 3), c, R))
    if rng.random() < 0.3:
        shapes.insert(1, Sphere(0.25, (0.0, rng.uniform(-0.3, 0.3), 0.0)).to_mesh(2))
    O = np.array([-2.2, *rng.uniform(-0.6, 0.6, 2)])
    I = np.array([2.2, *rng.uniform(-0.6, 0.6, 2)])
    d = rng.normal(size=3)
    return shapes, O, I, d / np.linalg.norm(d)


def smallest_singular_value(shapes, r) -> float:
    """The smallest singular value of the joint Newton's Jacobian at a result over analytic shapes."""
    on = [s.obstacle for s in r.segments]
    P = np.array([shapes[k]._to_local(s.entry.xyz) for k, s in zip(on, r.segments)])
    T = np.array([s.entry.tangent @ shapes[k].rotation for k, s in zip(on, r.segments)])
    L = np.array([s.geodesic_length for s in r.segments])
    _, J = joint.evaluate_chain([shapes[k] for k in on], r.origin, r.insertion, P, T, L)
    return float(np.linalg.svd(J, compute_uv=False)[-1])


def ends_at_a_fold(shapes, previous, O1, I, n: int = FOLD_SUBSTEPS) -> bool | None:
    """Whether the branch of ``previous`` really ends within the step to O1: followed by warm steps of
    1/n of the step, the joint Newton stops where the extrapolated square of its Jacobian's smallest
    singular value reaches zero (a fold: the branch meets another critical path and both vanish; the
    value falls like the square root of the distance to the end).  None for chains with a mesh."""
    if any(not hasattr(s, "_kind") for s in shapes) or not previous.segments:
        return None
    O0 = np.asarray(previous.origin)
    r, samples = previous, []
    for j in range(1, n + 1):
        x = wrapsim.wrap(shapes, O0 + (j / n) * (O1 - O0), I, warm_start=r)
        if not (x.diagnostics.get("joint", {}).get("code") == "solved" and x.diagnostics["sweeps"] == 0):
            if len(samples) < 2:
                return False
            (s1, v1), (s2, v2) = samples[-2], samples[-1]
            if not v2 < v1:
                return False
            end = s2 + v2 ** 2 * (s2 - s1) / (v1 ** 2 - v2 ** 2)
            return end <= (j + 2) / n
        samples.append((j / n, smallest_singular_value(shapes, x)))
        r = x
    return False  # followed through the whole step: not a branch end


def random_section(n: int, steps: int) -> str:
    rng = np.random.default_rng(1)
    cold_t, warm_t, cold_sweeps, warm_sweeps = [], [], [], []
    counts = dict(ok=0, valid=0, warm=0, warm_ok=0, warm_valid=0, jumps=0, announced=0, switches=0, meshes=0,
                  wins=0, joint=0, folds=0, unclassified=0)
    for _ in range(n):
        shapes, O, I, d = random_scene(rng)
        counts["meshes"] += len(shapes) == 3
        r, dt = timed(wrapsim.wrap, shapes, O, I)
        cold_t.append(dt)
        cold_sweeps.append(r.diagnostics["sweeps"])
        starts = r.diagnostics["starts"]
        counts["wins"] += any(label.startswith("other side") and s == "ok" and L < starts[0][2] * (1 - 1e-9)
                              for label, s, L in starts[1:]) if starts and starts[0][1] == "ok" else 0
        if not r.status.ok:
            continue
        counts["ok"] += 1
        counts["valid"] += not violations(r, shapes)
        results = [r]
        for k in range(1, steps + 1):
            x, dt = timed(wrapsim.wrap, shapes, O + 0.02 * k * d, I, warm_start=results[-1])
            warm_t.append(dt)
            counts["warm"] += 1
            if not x.status.ok:
                break
            counts["warm_ok"] += 1
            counts["warm_valid"] += not violations(x, shapes, check_polylines=False)
            warm_sweeps.append(x.diagnostics["sweeps"])
            counts["joint"] += x.diagnostics.get("joint", {}).get("code") == "solved" and x.diagnostics["sweeps"] == 0
            counts["switches"] += Event.SIDE_SWITCH in x.events
            results.append(x)
        for j in lipschitz_violations(results):
            counts["jumps"] += 1
            counts["announced"] += Event.SIDE_SWITCH in results[j.step + 1].events
            fold = ends_at_a_fold(shapes, results[j.step], np.asarray(results[j.step + 1].origin), I)
            counts["folds"] += fold is True
            counts["unclassified"] += fold is None
    return "\n".join([
        "### Random scenes (tests/invariants)",
        f"{n} scenes (two shapes; a 162-vertex sphere mesh between them in {counts['meshes']}), a cold solve and "
        f"{steps} warm steps of 0.02 m each.",
        "",
        "| cold ok | cold valid | cold shorter on another side | cold ms | cold sweeps | warm steps ok | warm valid "
        "| warm ms | warm by joint Newton | warm sweeps | side_switch events | Lipschitz jumps (announced by side_switch) "
        "| jumps at a fold (branch ends) | jumps not classified (a mesh in the chain) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        f"| {counts['ok']}/{n} | {counts['valid']}/{counts['ok']} | {counts['wins']} | {med_iqr(cold_t, 1e3)} | "
        f"{np.median(cold_sweeps):.0f} / {max(cold_sweeps)} | {counts['warm_ok']}/{counts['warm']} | "
        f"{counts['warm_valid']}/{counts['warm_ok']} | {med_iqr(warm_t, 1e3, 2)} | {counts['joint']} | "
        f"{np.median(warm_sweeps):.0f} / {max(warm_sweeps)} | {counts['switches']} | "
        f"{counts['jumps']} ({counts['announced']}) | {counts['folds']} | {counts['unclassified']} |",
        "",
        f"A jump is at a fold when, followed in {FOLD_SUBSTEPS} warm sub-steps, the branch's joint Newton stops "
        "where the extrapolated square of its Jacobian's smallest singular value reaches zero (the branch meets "
        "another critical path and both vanish; benchmarks/bench_multi.py ends_at_a_fold).",
    ])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a short run (1 repeat, 10 scenes)")
    parser.add_argument("--no-record", action="store_true", help="print only; leave docs/results.md alone")
    args = parser.parse_args()
    repeats, n_scenes, steps = (1, 10, 10) if args.quick else (REPEATS, 60, 20)
    wrapsim.wrap([Sphere(1.0), Sphere(1.0, (3.0, 0.0, 0.0))], [-2.0, 0.5, 0.0], [5.0, 0.5, 0.0])  # compile / load kernels
    t0 = time.perf_counter()
    sections = [opensim_section(repeats), mixed_section(40), random_section(n_scenes, steps)]
    body = "\n\n".join([
        "## Several obstacles, analytic shapes and meshes mixed (issue 9 item 1)",
        f"Measured at {library_commit()}: warm steps over analytic shapes only by one joint Newton over all contact "
        "points (wrapsim/wrap/joint.py), falling back to block Gauss-Seidel over the obstacle groups with Anderson "
        f"acceleration (wrapsim/wrap/multi.py; tolerance {defaults.MULTI_TOL:g} on the junction directions), which "
        "also solves every cold step and every chain with a mesh; wall time "
        f"{(time.perf_counter() - t0) / 60:.1f} min on a shared machine (times are noisy).",
        *sections,
    ])
    if args.no_record:
        print(body)
    else:
        record("bench_multi", body)


if __name__ == "__main__":
    main()
