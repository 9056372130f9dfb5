"""Speed of the mesh locator's queries (wrapsim/mesh/locate.py) and of a warm femur step.

Per call, on femur_r (456 vertices, 908 faces) and the built-in 2562-vertex
ellipsoid: ``PointLocator.closest`` and ``signed_distance`` at random points
(a third in the mesh's bounding box, a third within ~1 % of its size off the
surface, a third near vertices), ``segment_crossings`` and
``segment_hit_face`` on random segments between such points (about half of
them hit the mesh).  Queries are timed in batches of ``BATCH`` with
``time.process_time`` (CPU time: the machine is shared and loaded); the
per-call time is the batch's over ``BATCH``, median [IQR] over the batches of
all repeats.

The warm step: ``wrapsim.wrap(femur, O, I, warm_start=previous)`` along the
paper's tangent motion (the origin moves towards the entry point, 50 steps
covering 60 % of its distance) of the first hand-made femur case of
benchmarks/femur_cases.py; CPU time per step, median [IQR] over all steps of
all repeats, and the time spent inside ``PointLocator``'s methods (one more
pass with them wrapped in timers).

First compile: a fresh process on an empty numba cache folder builds the
femur's locator and runs each query once (compiling the locator's kernels),
then the same on the filled cache; CPU seconds.

Before and after in one run: ``--before TREE`` (an export of an earlier tree,
e.g. ``git archive 42b7131 | tar -x -C /tmp/before``) loads that tree's
wrapsim/mesh/locate.py beside this one and times its ``PointLocator`` on the
same surfaces, interleaved with this one's: the queries directly, the warm
step with the surface's locator swapped (the rest of the solver is this
tree's).

Run: ``python benchmarks/bench_locate.py [--no-record] [--json out.json] [--before TREE [--before-label TEXT]]``
(BLAS pinned to one thread).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _record import library_commit, record  # noqa: E402
from femur_cases import femur_cases  # noqa: E402

import wrapsim  # noqa: E402
from wrapsim import defaults  # noqa: E402
from wrapsim.mesh import locate  # noqa: E402
from wrapsim.wrap.motions import motion_direction  # noqa: E402

FEMUR = ROOT / "tests" / "data" / "meshes" / "femur_r.vtp"
REPEATS = 5
QUERIES = 400
BATCH = 20
STEPS = 50
clock = time.process_time
QUERY_NAMES = ("closest", "signed_distance", "segment_crossings", "segment_hit_face")
PUBLIC = ("closest", "signed_distance", "segment_hits", "segment_hit_face", "segment_crossings", "faces_around")

FRESH = """
import time, sys
import numpy as np
import wrapsim
s = wrapsim.load_surface(sys.argv[1])
a, b = s.vertices.mean(0), s.vertices.max(0) * 1.1
c0 = time.process_time()
loc = s.locator
loc.closest(b); loc.signed_distance(b); loc.segment_crossings(a, b); loc.segment_hit_face(a, b, first_try=[0, 1])
loc._hit_faces(a, b - a, np.arange(3))
from wrapsim.mesh.locate import closest_on_triangles
closest_on_triangles(b, s.vertices[s.faces[:3, 0]], s.vertices[s.faces[:3, 1]], s.vertices[s.faces[:3, 2]])
print(time.process_time() - c0)
"""


def iqr(x) -> tuple[float, float]:
    return float(np.percentile(x, 25)), float(np.percentile(x, 75))


def stats(x) -> list[float]:
    x = np.asarray(x, dtype=np.float64)
    return [float(np.median(x)), *iqr(x)]


def queries(surface, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Query points and segment ends (as tests/mesh/test_locate.py draws them)."""
    V, F = surface.vertices, surface.faces
    lo, hi = V.min(0), V.max(0)
    size = float((hi - lo).max())
    n = QUERIES // 3 + 1
    box = (lo + hi) / 2 + rng.uniform(-0.8, 0.8, (n, 3)) * (hi - lo)
    f = rng.integers(0, len(F), n)
    on = np.einsum("ij,ijk->ik", rng.dirichlet([1, 1, 1], n), V[F[f]])
    near = on + rng.normal(0, 0.01 * size, (n, 1)) * surface.face_normals[f]
    corner = V[rng.integers(0, len(V), n)] + rng.normal(0, 1e-3 * size, (n, 3))
    X = np.vstack([box, near, corner])[rng.permutation(3 * n)[:QUERIES]]
    A = X[rng.permutation(QUERIES)]
    B = A + (X[rng.permutation(QUERIES)] - A) * rng.uniform(0, 1, (QUERIES, 1)) ** 2
    return X, A, B


def time_queries(loc, X, A, B) -> dict[str, list[float]]:
    """Per-call µs of each query, one value per batch of BATCH calls."""
    out = {k: [] for k in QUERY_NAMES}
    for s in range(0, len(X), BATCH):
        x, a, b = X[s:s + BATCH], A[s:s + BATCH], B[s:s + BATCH]
        t0 = clock()
        for p in x:
            loc.closest(p)
        t1 = clock()
        for p in x:
            loc.signed_distance(p)
        t2 = clock()
        for p, q in zip(a, b):
            loc.segment_crossings(p, q)
        t3 = clock()
        for p, q in zip(a, b):
            loc.segment_hit_face(p, q)
        t4 = clock()
        for k, (u, v) in zip(QUERY_NAMES, ((t0, t1), (t1, t2), (t2, t3), (t3, t4))):
            out[k].append((v - u) * 1e6 / len(x))
    return out


def tangent_motion(femur):
    """(first result, origins, insertion) of the warm tangent motion."""
    for _, O, I in femur_cases(femur):
        first = wrapsim.wrap(femur, O, I)
        if first.status.ok and first.in_contact:
            break
    e = motion_direction(first, "tangent")
    reach = 0.6 * float(np.linalg.norm(first.entry.xyz - first.origin))
    origins = [first.origin + e * reach * (k + 1) / STEPS for k in range(STEPS)]
    return first, origins, first.insertion


def time_warm(femur, first, origins, insertion) -> list[float]:
    out, r = [], first
    for O in origins:
        t0 = clock()
        r = wrapsim.wrap(femur, O, insertion, warm_start=r)
        out.append((clock() - t0) * 1e6)
        if not r.status.ok:
            raise SystemExit(f"warm step failed: {r.status.value} {r.failure}")
    return out


def locate_share(femur, first, origins, insertion) -> dict:
    """µs per warm step inside the femur locator's public methods (outermost calls), calls per step,
    step µs."""
    cls = type(femur.locator)
    originals = {name: getattr(cls, name) for name in PUBLIC if hasattr(cls, name)}
    spent, calls, depth = [0.0], [0], [0]

    def timed(fn):
        def wrapper(*args, **kwargs):
            if depth[0]:
                return fn(*args, **kwargs)
            depth[0] += 1
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                depth[0] -= 1
                calls[0] += 1
                spent[0] += clock() - t0
        return wrapper

    for name, fn in originals.items():
        setattr(cls, name, timed(fn))
    try:
        steps = time_warm(femur, first, origins, insertion)
    finally:
        for name, fn in originals.items():
            setattr(cls, name, fn)
    return {"locate_us": spent[0] * 1e6 / len(origins), "calls": calls[0] / len(origins),
            "step_us": float(np.median(steps))}


def fresh_compile() -> list[float]:
    """CPU seconds of building the femur's locator plus one call of each query in a fresh process:
    on an empty numba cache folder (compiles), then on the filled one."""
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for _ in range(2):
            run = subprocess.run([sys.executable, "-c", FRESH, str(FEMUR)], env=env, cwd=ROOT,
                                 capture_output=True, text=True, check=True)
            out.append(float(run.stdout.split()[-1]))
    return out


def earlier_locate(tree: Path):
    """The module wrapsim/mesh/locate.py of an earlier tree, loaded inside this wrapsim package."""
    spec = importlib.util.spec_from_file_location("wrapsim.mesh._locate_before", tree / "wrapsim" / "mesh" / "locate.py")
    module = importlib.util.module_from_spec(spec)
    if not hasattr(defaults, "LOCATE_CANDIDATES"):  # the k-d tree version's constant, since removed
        defaults.LOCATE_CANDIDATES = 8
    spec.loader.exec_module(module)
    return module


def using(surface, locator):
    """Make ``locator`` the surface's (its cached property); returns the one it replaces."""
    old = surface.locator
    surface.__dict__["locator"] = locator
    return old


def measure(repeats: int, fresh: bool, before_tree: Path | None) -> dict:
    rng = np.random.default_rng(2026)
    meshes = {"femur_r": wrapsim.load_surface(FEMUR), "ellipsoid 2562": wrapsim.load_surface("ellipsoid")}
    sets = {name: queries(s, rng) for name, s in meshes.items()}
    femur = meshes["femur_r"]
    first, origins, insertion = tangent_motion(femur)
    locators = {"now": {name: s.locator for name, s in meshes.items()}}
    if before_tree is not None:
        old = earlier_locate(before_tree)
        locators["before"] = {name: old.PointLocator(s.vertices, s.faces, s.face_normals, s.vertex_normals,
                                                     s.face_adjacency) for name, s in meshes.items()}
    for which, locs in locators.items():  # build (and compile) outside the timings
        for name, loc in locs.items():
            time_queries(loc, *(a[:BATCH] for a in sets[name]))
    time_warm(femur, first, origins, insertion)
    times = {w: {name: {k: [] for k in QUERY_NAMES} for name in meshes} for w in locators}
    warm = {w: [] for w in locators}
    for _ in range(repeats):  # interleaved: each locator's queries on both meshes, then its warm steps
        for which, locs in locators.items():
            for name in meshes:
                for k, v in time_queries(locs[name], *sets[name]).items():
                    times[which][name][k] += v
            mine = using(femur, locs["femur_r"])
            try:
                warm[which] += time_warm(femur, first, origins, insertion)
            finally:
                using(femur, mine)
    out = {"commit": library_commit(), "repeats": repeats}
    for which, locs in locators.items():
        mine = using(femur, locs["femur_r"])
        try:
            share = locate_share(femur, first, origins, insertion)
        finally:
            using(femur, mine)
        out[which] = {"queries": {name: {k: stats(v) for k, v in t.items()} for name, t in times[which].items()},
                      "warm": stats(warm[which]), "share": share}
    if before_tree is not None:
        out["before_tree"] = str(before_tree)
    if fresh:
        out["fresh"] = fresh_compile()
    return out


def fmt(t) -> str:
    return f"{t[0]:.1f} [{t[1]:.1f}, {t[2]:.1f}]"


def report(out: dict) -> str:
    now, before = out["now"], out.get("before")
    b = before is not None
    lines = [
        "## Mesh locator queries (benchmarks/bench_locate.py)",
        "",
        f"wrapsim at {out['commit']}.  CPU µs per call (`time.process_time`, batches of {BATCH} calls), "
        f"median [IQR] over the batches of {out['repeats']} interleaved repeats of {QUERIES} random queries "
        "(points in the bounding box, near the surface and near vertices; segments between them).  "
        "The warm step is `wrapsim.wrap(femur, O, I, warm_start=previous)` along the tangent motion "
        "(origin towards the entry point, 50 steps over 60 % of the distance) of the first femur case "
        "of benchmarks/femur_cases.py, CPU µs per step."
        + (f"  *Before*: the locator of {out['before_tree']} (k-d tree and numpy queries), "
           "loaded beside this one and timed in the same run, interleaved; its warm step is this tree's "
           "solver with the femur's locator swapped." if b else ""),
        "",
        "| mesh | query | µs now |" + (" µs before | before / now |" if b else ""),
        "| --- | --- | --- |" + (" --- | --- |" if b else ""),
    ]
    for mesh, rows in now["queries"].items():
        for k, t in rows.items():
            row = f"| {mesh} | `{k}` | {fmt(t)} |"
            if b:
                o = before["queries"][mesh][k]
                row += f" {fmt(o)} | {o[0] / t[0]:.1f} |"
            lines.append(row)
    row = f"| femur_r | warm step (`wrap`, tangent motion) | {fmt(now['warm'])} |"
    if b:
        row += f" {fmt(before['warm'])} | {before['warm'][0] / now['warm'][0]:.2f} |"
    lines.append(row)
    sh = now["share"]
    lines += ["", f"Inside `PointLocator`'s methods during the warm step (one more pass, calls timed): "
              f"{sh['calls']:.1f} calls and {sh['locate_us']:.1f} µs per step of {sh['step_us']:.1f} µs "
              f"({100 * sh['locate_us'] / sh['step_us']:.0f} %)"
              + (f"; before: {before['share']['calls']:.1f} calls, {before['share']['locate_us']:.1f} µs of "
                 f"{before['share']['step_us']:.1f} µs ({100 * before['share']['locate_us'] / before['share']['step_us']:.0f} %)"
                 if b else "") + "."]
    if "fresh" in out:
        lines += ["", f"Fresh process, femur locator built and each query called once: {out['fresh'][0]:.2f} s CPU "
                  f"on an empty numba cache folder (compiling the locator's kernels), {out['fresh'][1]:.2f} s "
                  "on the filled one."]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-record", action="store_true", help="print, do not write docs/results.md")
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--before", type=Path, help="an export of an earlier tree: time its locator beside this one")
    ap.add_argument("--before-label", help="what --before is, for the text (default: its path)")
    ap.add_argument("--repeats", type=int, default=REPEATS)
    ap.add_argument("--no-fresh", action="store_true", help="skip the fresh-process compile runs")
    args = ap.parse_args()
    out = measure(args.repeats, not args.no_fresh, args.before)
    if args.before:
        out["before_tree"] = args.before_label or str(args.before)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    body = report(out)
    if args.no_record:
        print(body)
    else:
        record("bench_locate", body)


if __name__ == "__main__":
    main()
