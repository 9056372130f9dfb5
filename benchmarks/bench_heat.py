"""Heat-method distance: accuracy, the heat time factor, speed against potpourri3d, the underflow
guard, closest-point queries and the all-pairs distance matrix (issue 2's numbers).

Sections, each a table in docs/results.md:

1. *Accuracy on unit spheres.*  Mean absolute error against the great-circle
   distance ``arccos(x_i . x_j)`` from 50 random vertex sources, for wrapsim's
   defaults, wrapsim with Crane et al.'s settings (``t = h**2``, no offset
   correction) and potpourri3d (robust default and ``use_robust=False``).
2. *Heat time factor c* (``t = c h**2``), with and without the offset
   correction: MAE on sphere-2562 (great circle) and on the femur as shipped
   and midpoint-subdivided once and twice, against exact polyhedral geodesics
   (potpourri3d's ``EdgeFlipGeodesicSolver``, shortened from the Dijkstra
   path; 8 sources x 40 targets).
3. *Speed against potpourri3d*, interleaved in one process: build (wrapsim:
   constructing ``HeatSolver(V, F)``: operators, one symbolic analysis of L's pattern and two numeric
   sparse Cholesky factorizations on it (wrapsim.geometry.factor); potpourri3d:
   ``MeshHeatMethodDistanceSolver``) and per-query time (wrapsim: ``Surface.distance(i)``'s work,
   ``heat.distance(parse_source(i, ...))``; potpourri3d: ``compute_distance(i)``).
   Rounds x queries, medians and IQRs; ratio = wrapsim / potpourri3d of the
   per-round medians.
4. *Underflow guard* on the femur subdivided three times (29058 vertices).
5. *Closest-point queries* (``Surface.closest_point``).
6. *All-pairs distance matrix*: build time, memory, and reading it back from the disk cache.

Run from the repository root::

    python benchmarks/bench_heat.py [--quick] [--no-record]
"""

from __future__ import annotations

import os

# One core for both libraries (potpourri3d is single-threaded): a multithreaded BLAS under
# SuperLU's many-right-hand-side solves (the distance matrix) thrashes on this shared 2-core
# machine, 14x slower when the other core is busy.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from importlib.metadata import version  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import potpourri3d as pp3d  # noqa: E402
import scipy.sparse as sp  # noqa: E402
from scipy.sparse.linalg import splu  # noqa: E402  (section 4: the raw heat step, independent of wrapsim's solver)

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _record import library_commit, record  # noqa: E402

import wrapsim  # noqa: E402
from wrapsim import defaults  # noqa: E402
from wrapsim.geometry.distance_table import build_matrix  # noqa: E402
from wrapsim.geometry.heat import HeatSolver  # noqa: E402
from wrapsim.mesh import cache  # noqa: E402
from wrapsim.mesh.sources import parse_source  # noqa: E402
from wrapsim.wrap.cases import bounding_sphere, shell_points  # noqa: E402

#: Timings are CPU time of this process: the machine is shared (load 7-9 on 2 cores during the
#: recorded runs), wall-clock medians of millisecond queries then measure the neighbours; both
#: libraries are single-threaded here (BLAS pinned to one thread, wrapsim's factor and potpourri3d serial).
clock = time.process_time

FEMUR = Path(__file__).resolve().parents[1] / "tests" / "data" / "meshes" / "femur_r.vtp"


# -- helpers ---------------------------------------------------------------------
def femur(levels: int = 0) -> wrapsim.Surface:
    """The femur as shipped, or midpoint-subdivided ``levels`` times (as tests/conftest.py)."""
    surface = wrapsim.load_surface(FEMUR)
    return surface.subdivided(levels) if levels else surface


def arrays(surface: wrapsim.Surface) -> tuple[np.ndarray, np.ndarray]:
    return np.array(surface.vertices), np.array(surface.faces)


def great_circle(V: np.ndarray, i: int) -> np.ndarray:
    return np.arccos(np.clip(V @ V[i], -1.0, 1.0))


def iqr(x) -> tuple[float, float]:
    return float(np.percentile(x, 25)), float(np.percentile(x, 75))


def wrapsim_rows(surface, solver: HeatSolver, sources) -> np.ndarray:
    return np.array([solver.distance(solver.vertex_source(int(i))) for i in sources])


def pp3d_rows(solver, sources) -> np.ndarray:
    return np.array([solver.compute_distance(int(i)) for i in sources])


def exact_geodesics(V, F, sources, targets) -> np.ndarray:
    """Lengths (s, t) of exact polyhedral geodesics (edge-flip shortening of the Dijkstra path)."""
    solver = pp3d.EdgeFlipGeodesicSolver(V, F)
    out = np.empty((len(sources), len(targets)))
    for a, i in enumerate(sources):
        for b, j in enumerate(targets):
            path = solver.find_geodesic_path(int(i), int(j))
            out[a, b] = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    return out


def fmt(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.{digits - 1}e}"


# -- 1. accuracy on spheres -----------------------------------------------------------
def accuracy(quick: bool) -> str:
    sizes = (162, 642, 2562) if quick else (162, 642, 2562, 10242)
    n_sources = 10 if quick else 50
    lines = [
        "### 1. Accuracy on unit spheres (vertex sources)",
        "",
        f"Mean absolute error against the great-circle distance over all vertices, {n_sources} random "
        "vertex sources per sphere (seed 0).  Crane = wrapsim's solver with Crane et al. (2013)'s "
        "settings: `HeatSolver(V, F, time_factor=1.0, correct_offset=False)`.  "
        "Issue 2: ≤ 1.5e-2 required, ≤ 5e-3 goal on sphere-2562.  The last column (3 of the sources x 40 "
        "random targets, potpourri3d's `EdgeFlipGeodesicSolver`) is how far the inscribed mesh's own "
        "shortest paths are from the great circle; heat-method errors partly cancel it, so it is no floor.",
        "",
        "| sphere | wrapsim (c = 2, offset corrected) | wrapsim, Crane settings | potpourri3d (robust, default) "
        "| potpourri3d (use_robust=False) | exact polyhedral geodesics vs great circle |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    rng = np.random.default_rng(0)
    for n in sizes:
        surface = wrapsim.load_surface(f"sphere-{n}")
        V, F = arrays(surface)
        sources = rng.choice(n, n_sources, replace=False)
        exact = np.array([great_circle(V, i) for i in sources])
        errs = [
            wrapsim_rows(surface, surface.heat, sources),
            wrapsim_rows(surface, HeatSolver(V, F, time_factor=1.0, correct_offset=False), sources),
            pp3d_rows(pp3d.MeshHeatMethodDistanceSolver(V, F), sources),
            pp3d_rows(pp3d.MeshHeatMethodDistanceSolver(V, F, use_robust=False), sources),
        ]
        maes = [float(np.mean(np.abs(d - exact))) for d in errs]
        # How far the mesh's own exact polyhedral geodesics are from the great circle (3 sources x 40
        # targets): the inscribed mesh's shortest paths are shorter than the sphere's.
        targets = rng.choice(n, 40, replace=False)
        poly = exact_geodesics(V, F, sources[:3], targets)
        floor = float(np.mean(np.abs(poly - exact[:3][:, targets])))
        lines.append(f"| sphere-{n} | " + " | ".join(f"{m:.2e}" for m in maes) + f" | {floor:.2e} |")
    return "\n".join(lines)


# -- 2. heat time factor ---------------------------------------------------------------
def time_factor(quick: bool) -> str:
    factors = (0.5, 1.0, 2.0, 4.0)
    rng = np.random.default_rng(1)
    meshes = [("sphere-2562", wrapsim.load_surface("sphere-2562"))]
    meshes += [(f"femur ({n} vertices)", femur(k)) for k, n in ((0, 456), (1, 1818), (2, 7266))]
    header = " | ".join(f"c = {c:g}" for c in factors)
    lines = [
        "### 2. Heat time factor c (t = c h²), offset correction on and off",
        "",
        "Mean absolute error; sphere-2562 against the great circle (20 random sources, all vertices); "
        "femur (metres, mm in the table) against exact polyhedral geodesics from potpourri3d's "
        "`EdgeFlipGeodesicSolver` (8 random sources x 40 random targets), with the error relative to "
        "the mean exact distance in parentheses.  The last column is potpourri3d's robust default on the "
        "same pairs.  wrapsim's default is c = 2 with the correction "
        f"(`defaults.HEAT_TIME_FACTOR` = {defaults.HEAT_TIME_FACTOR:g}).",
        "",
        f"| mesh | offset correction | {header} | potpourri3d |",
        "| --- | --- | " + " | ".join("---" for _ in factors) + " | --- |",
    ]
    for name, surface in meshes:
        V, F = arrays(surface)
        n = len(V)
        sphere = name.startswith("sphere")
        sources = rng.choice(n, 5 if quick else (20 if sphere else 8), replace=False)
        if sphere:
            targets = np.arange(n)
            exact = np.array([great_circle(V, i) for i in sources])
        else:
            targets = rng.choice(np.setdiff1d(np.arange(n), sources), 40, replace=False)
            exact = exact_geodesics(V, F, sources, targets)
        scale, unit = (1.0, "") if sphere else (1e3, " mm")
        mean_exact = float(np.mean(exact))

        def cell(rows):
            mae = float(np.mean(np.abs(rows[:, targets] - exact)))
            if sphere:
                return f"{mae:.2e}"
            return f"{mae * scale:.2f}{unit} ({100 * mae / mean_exact:.2f} %)"

        ref = cell(pp3d_rows(pp3d.MeshHeatMethodDistanceSolver(V, F), sources))
        for correct in (True, False):
            cells = [cell(wrapsim_rows(surface, HeatSolver(V, F, time_factor=c, correct_offset=correct), sources))
                     for c in factors]
            lines.append(f"| {name} | {'on' if correct else 'off'} | " + " | ".join(cells) + f" | {ref} |")
    return "\n".join(lines)


# -- 3. speed ------------------------------------------------------------------------------
def speed(quick: bool) -> str:
    rounds, queries = (3, 5) if quick else (7, 20)
    meshes = [(name, wrapsim.load_surface(name))
              for name in ("sphere-2562", "sphere-10242", "sphere-40962", "ellipsoid")]
    meshes += [("femur_r (456)", femur(0)), ("femur_r x16 (7266)", femur(2)), ("femur_r x64 (29058)", femur(3))]
    rng = np.random.default_rng(2)
    lines = [
        "### 3. Speed against potpourri3d, same process, interleaved",
        "",
        f"{rounds} rounds; each round builds every solver once (order rotated) and runs {queries} queries from "
        "random vertices, the libraries taking turns query by query.  Times are medians [IQR] over all "
        "builds or queries; ratio = wrapsim / potpourri3d (robust default) of the per-round medians, "
        "median [IQR] over rounds.  pp3d plain = `use_robust=False` (no intrinsic Delaunay "
        "triangulation).  Issue 10's goals: per-query ratio ≤ 1.0 at 2562, 10242 and 40962 vertices, build "
        "ratio ≤ 1.5.",
        "",
        "| mesh | build wrapsim ms | build pp3d ms | build pp3d plain ms | build ratio "
        "| query wrapsim ms | query pp3d ms | query pp3d plain ms | query ratio | wrapsim queries with fallback |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, surface in meshes:
        V, F = arrays(surface)
        builds = {k: [] for k in ("w", "p", "q")}
        times = {k: [] for k in ("w", "p", "q")}
        build_ratio, query_ratio = [], []
        fallbacks = 0
        for r in range(rounds):
            made = {}
            order = ["w", "p", "q"][r % 3:] + ["w", "p", "q"][:r % 3]
            for key in order:
                t0 = clock()
                if key == "w":
                    made[key] = HeatSolver(V, F)
                elif key == "p":
                    made[key] = pp3d.MeshHeatMethodDistanceSolver(V, F)
                else:
                    made[key] = pp3d.MeshHeatMethodDistanceSolver(V, F, use_robust=False)
                builds[key].append(clock() - t0)
            query = {
                "w": lambda i: made["w"].distance(parse_source(i, V, F, made["w"])),
                "p": lambda i: made["p"].compute_distance(i),
                "q": lambda i: made["q"].compute_distance(i),
            }
            this = {k: [] for k in order}
            for j, i in enumerate(rng.choice(len(V), queries, replace=False)):
                for key in order[j % 3:] + order[:j % 3]:
                    t0 = clock()
                    query[key](int(i))
                    this[key].append(clock() - t0)
            for key in order:
                times[key] += this[key]
            fallbacks += made["w"].fallbacks_used
            build_ratio.append(builds["w"][-1] / builds["p"][-1])
            query_ratio.append(np.median(this["w"]) / np.median(this["p"]))

        def ms(x):
            x = np.asarray(x) * 1e3
            lo, hi = iqr(x)
            return f"{np.median(x):.3g} [{lo:.3g}, {hi:.3g}]"

        def ratio(x):
            lo, hi = iqr(x)
            return f"{np.median(x):.2f} [{lo:.2f}, {hi:.2f}]"

        lines.append(f"| {name} | {ms(builds['w'])} | {ms(builds['p'])} | {ms(builds['q'])} | {ratio(build_ratio)} "
                     f"| {ms(times['w'])} | {ms(times['p'])} | {ms(times['q'])} | {ratio(query_ratio)} "
                     f"| {fallbacks} of {rounds * queries} |")
    lines += ["", profile_query("sphere-2562", 10 if quick else 100), "", profile_query("sphere-40962", 5 if quick else 15)]
    return "\n".join(lines)


def profile_query(name: str, reps: int) -> str:
    """Where a wrapsim query's time goes, step by step (the steps of HeatSolver.distance)."""
    surface = wrapsim.load_surface(name)
    h = surface.heat
    V, F = surface.vertices, surface.faces
    peer = pp3d.MeshHeatMethodDistanceSolver(np.array(V), np.array(F))
    steps = {k: [] for k in ("parse source", "heat solve", "gradient, normalize, divergence (one compiled pass)",
                             "Poisson solve", "offset, clamp", "whole query", "potpourri3d query")}
    for i in np.random.default_rng(3).choice(len(V), reps, replace=False):
        i = int(i)
        t = [clock()]
        src = parse_source(i, V, F, h)
        t.append(clock())
        u = h._heat_factor(0).solve(h._rhs(src))
        t.append(clock())
        rhs, good = h._fast_rhs(u[:, None])
        assert good[0]
        t.append(clock())
        rhs = rhs[:, 0]
        phi = h._poisson.solve(rhs)
        t.append(clock())
        phi -= phi[i]
        phi += float(np.mean(src.anchor_distances - phi[src.anchors]))
        np.maximum(phi, 0.0, out=phi)
        t.append(clock())
        t0 = clock()
        h.distance(parse_source(i, V, F, h))
        whole = clock() - t0
        t0 = clock()
        peer.compute_distance(i)
        steps["potpourri3d query"].append(clock() - t0)
        for key, dt in zip(list(steps)[:-2], np.diff(t)):
            steps[key].append(dt)
        steps["whole query"].append(whole)
    return (f"Where a wrapsim query goes on {name} (median of {reps}, ms): "
            + ", ".join(f"{k} {np.median(v) * 1e3:.2f}" for k, v in steps.items())
            + f"; n = {h.n:,}, m = {h.m:,}.")


# -- 4. underflow guard ------------------------------------------------------------------
def guard(quick: bool) -> str:
    surface = femur(3)
    V, F = arrays(surface)
    n = len(V)
    rng = np.random.default_rng(4)
    ends = [int(np.argmax(V[:, 1])), int(np.argmin(V[:, 1]))]  # top of the head, bottom of the condyles
    sources = np.array(ends + list(rng.choice(n, 2 if quick else 6, replace=False)))
    targets = rng.choice(np.setdiff1d(np.arange(n), sources), 40, replace=False)
    t0 = clock()
    h = surface.heat
    build = clock() - t0
    t0 = clock()
    ours = wrapsim_rows(surface, h, sources)
    per_query = (clock() - t0) / len(sources)
    fallbacks = h.fallbacks_used
    crane = HeatSolver(V, F, time_factor=1.0, correct_offset=False)
    ours_crane = wrapsim_rows(surface, crane, sources)
    robust = pp3d_rows(pp3d.MeshHeatMethodDistanceSolver(V, F), sources)
    plain = pp3d_rows(pp3d.MeshHeatMethodDistanceSolver(V, F, use_robust=False), sources)
    exact = exact_geodesics(V, F, sources, targets)

    # What the guard guards against: the raw backward-Euler heat (Crane's unit delta source, no
    # rescaling), per source: vertices whose heat underflows to 0 or below 1e-290, and vertices
    # whose heat is negative (obtuse triangles); faces touching either get no meaningful gradient.
    raw = []
    A = splu(sp.csc_matrix(sp.diags(h.M) + h.t * h.L))
    for i in sources:
        b = np.zeros(n)
        b[i] = h.M[i]
        u = A.solve(b)
        bad = (u <= 1e-290)
        raw.append((int(np.sum(np.abs(u) <= 1e-290)), int(np.sum(u < -1e-290)),
                    int(np.sum(bad[F].any(axis=1)))))
    raw = np.array(raw)

    def mae(a, b):
        return float(np.mean(np.abs(a - b)))

    def vs_exact(rows):
        return float(np.mean(np.abs(rows[:, targets] - exact))) * 1e3

    finite = [bool(np.all(np.isfinite(x))) for x in (ours, ours_crane, robust, plain)]
    lines = [
        "### 4. Underflow guard: the femur subdivided three times (29058 vertices)",
        "",
        f"{len(sources)} sources (top of the head, bottom of the condyles, and random vertices); "
        f"h = {h.mean_edge * 1e3:.2f} mm, t = {h.t * 1e6:.3g} mm², greatest distance "
        f"{ours.max() * 1e3:.0f} mm.  Raw backward-Euler heat from a unit source (no rescaling), per "
        f"source: {raw[:, 0].min()}-{raw[:, 0].max()} vertices underflow to |u| ≤ 1e-290 and "
        f"{raw[:, 1].min()}-{raw[:, 1].max()} are negative (obtuse, non-Delaunay triangles), so "
        f"{raw[:, 2].min()}-{raw[:, 2].max()} faces (of {len(F)}) have no usable gradient without the guard; "
        "on this mesh the guard is triggered by the sign changes, not by underflow.  wrapsim's build took "
        f"{build:.2f} s and {per_query * 1e3:.0f} ms per query (fallback factorizations included).",
        "",
        "| field | all finite | queries that used the fallback | MAE vs wrapsim mm | MAE vs pp3d robust mm "
        "| MAE vs exact geodesics mm (40 targets) |",
        "| --- | --- | --- | --- | --- | --- |",
        f"| wrapsim default (c = 2, corrected) | {finite[0]} | {fallbacks} of {len(sources)} | 0 "
        f"| {mae(ours, robust) * 1e3:.2f} | {vs_exact(ours):.2f} |",
        f"| wrapsim, Crane settings (c = 1, no correction) | {finite[1]} | {crane.fallbacks_used} of {len(sources)} "
        f"| {mae(ours_crane, ours) * 1e3:.2f} | {mae(ours_crane, robust) * 1e3:.2f} | {vs_exact(ours_crane):.2f} |",
        f"| potpourri3d robust (default) | {finite[2]} | - | {mae(robust, ours) * 1e3:.2f} | 0 | {vs_exact(robust):.2f} |",
        f"| potpourri3d use_robust=False | {finite[3]} | - | {mae(plain, ours) * 1e3:.2f} "
        f"| {mae(plain, robust) * 1e3:.2f} | {vs_exact(plain):.2f} |",
    ]
    return "\n".join(lines)


# -- 5. closest point ------------------------------------------------------------------------
def closest(quick: bool) -> str:
    count = 300 if quick else 2000
    lines = [
        "### 5. Closest-point query (`Surface.closest_point`)",
        "",
        f"µs per query, median [IQR] over {count} points: *shell* = uniform in the 1.2R-3R shell of the "
        "random wrapping cases (R the bounding radius), *near* = 1 mean edge length off a random surface "
        "point along its normal (where Marching and warm starts query).",
        "",
        "| mesh | vertices | shell µs | near µs |",
        "| --- | --- | --- | --- |",
    ]
    rng = np.random.default_rng(5)
    for name, surface in (("ellipsoid", wrapsim.load_surface("ellipsoid")), ("femur_r", femur(0)),
                          ("femur_r x16", femur(2))):
        centre, radius = bounding_sphere(surface.vertices)
        shell = shell_points(rng, centre, radius, count)
        faces = rng.integers(surface.n_faces, size=count)
        bary = rng.dirichlet(np.ones(3), size=count)
        near = (np.einsum("ik,ikc->ic", bary, surface.vertices[surface.faces[faces]])
                + surface.mean_edge_length * surface.face_normals[faces])
        surface.closest_point(shell[0])  # build the locator
        cells = []
        for points in (shell, near):
            dt = []
            for x in points:
                t0 = clock()
                surface.closest_point(x)
                dt.append(clock() - t0)
            dt = np.array(dt) * 1e6
            lo, hi = iqr(dt)
            cells.append(f"{np.median(dt):.0f} [{lo:.0f}, {hi:.0f}]")
        lines.append(f"| {name} | {surface.n_vertices} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


# -- 6. distance matrix ------------------------------------------------------------------------
def matrix(quick: bool) -> str:
    names = [("sphere-642", lambda: wrapsim.load_surface("sphere-642")),
             ("sphere-2562 / ellipsoid", lambda: wrapsim.load_surface("sphere-2562"))]
    if not quick:
        names.append(("femur_r x16 (7266)", lambda: femur(2)))
    lines = [
        "### 6. All-pairs distance matrix (`Surface.distance_matrix()`, float32)",
        "",
        "Build = all n rows in batched heat solves on the Cholesky factors, after the heat solver is built "
        "(its time is in section 3).  Peak = Python-visible allocations during the build (tracemalloc: the "
        "matrix plus batch temporaries).  Cached = a fresh Surface of the same mesh reading the matrix back "
        "from the disk cache (`wrapsim.mesh.cache`, checksum verified), the heat solver not built.  Paper §5: "
        "25 MB for the 2562-vertex ellipsoid's symmetric float64 matrix.",
        "",
        "| mesh | vertices | build s | ms per row | matrix MB | peak MB | cached load s |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    import tempfile

    previous = os.environ.get("WRAPSIM_CACHE_DIR")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["WRAPSIM_CACHE_DIR"] = tmp  # an empty cache: every first build is a real build
        for name, make in names:
            surface = make()
            h = surface.heat
            t0 = clock()
            D = surface.distance_matrix()
            build = clock() - t0
            nbytes = D.nbytes
            del D
            # Memory from a second build under tracemalloc (which slows it; not timed).
            tracemalloc.start()
            build_matrix(h, surface.matrix_max_bytes)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            hits = cache.stats["hits"]
            again = wrapsim.Surface(surface.vertices, surface.faces, name=surface.name)
            t0 = clock()
            again.distance_matrix()
            cached = clock() - t0
            assert cache.stats["hits"] == hits + 1 and "heat" not in again.__dict__
            n = surface.n_vertices
            lines.append(f"| {name} | {n} | {build:.2f} | {build / n * 1e3:.2f} | {nbytes / 1e6:.1f} "
                         f"| {peak / 1e6:.1f} | {cached:.3f} |")
            del surface, again
    if previous is None:
        os.environ.pop("WRAPSIM_CACHE_DIR", None)
    else:
        os.environ["WRAPSIM_CACHE_DIR"] = previous
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer sources, rounds and points (a smoke run)")
    parser.add_argument("--no-record", action="store_true", help="print only; leave docs/results.md alone")
    args = parser.parse_args()
    start = time.perf_counter()
    parts = []
    for section in (accuracy, time_factor, speed, guard, closest, matrix):
        t0 = clock()
        parts.append(section(args.quick))
        print(parts[-1], f"\n[{section.__name__}: {clock() - t0:.0f} s CPU]\n", flush=True)
    body = "\n\n".join([
        "## Heat-method distance (benchmarks/bench_heat.py)",
        f"wrapsim {wrapsim.__version__} at {library_commit()}, potpourri3d {version('potpourri3d')}, scipy {version('scipy')}; "
        f"BLAS threads pinned to {os.environ['OPENBLAS_NUM_THREADS']} (OPENBLAS_NUM_THREADS); "
        f"every time is CPU time of the process (`time.process_time`), load average {os.getloadavg()[0]:.1f} at the end"
        f"; total run {time.perf_counter() - start:.0f} s wall" + (" (--quick)" if args.quick else "") + ".",
        *parts,
    ])
    if args.no_record:
        print(body)
    else:
        record("bench_heat", body)


if __name__ == "__main__":
    main()
