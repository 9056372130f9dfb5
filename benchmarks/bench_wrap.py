"""Mesh wrapping: the paper's §2.4 protocols (issue 3's numbers), with the paper's values alongside.

Sections, each a table in docs/results.md:

1. *Sphere accuracy* (Table 2): unit icospheres 162/642/2562, 500 random
   cases each, against the closed-form :func:`wrapsim.sphere_wrap`, with the
   default gradient-corrected length and the paper's plain barycentric one.
2. *Marching robustness* (Table 1): Marching alone (:func:`wrapsim.wrap.marching.march`)
   from the surface points closest to O and I, k = 0.125 ... 0.25; the
   ellipsoid's 500 random cases and the femur's hand-made cases
   (benchmarks/femur_cases.py) at tolerances 0.05/0.06/0.07.
3. *Femur full solve*: the hand-made cases line by line and 500 random cases,
   on the femur as shipped and midpoint-subdivided once and twice.
4. *Efficiency* (§3): the ellipsoid's 500 cases, tol 1e-8, limit 100.
5. *Warm steps*: 50 of those cases, the origin moved at 0.5 m/s for 50 steps
   of 0.02 s along each of the paper's motions, each step warm-started.
6. *Continuity*: the central-difference rate of length against the analytic
   rate of Scholz et al. (2016) along the three motions of one case.

Random cases come from :func:`wrapsim.wrap.cases.random_cases` with fixed
seeds.  "Failure" means a status other than ``converged`` (Marching: not
reaching its tolerance within 200 iterations).  Run from the repository root::

    python benchmarks/bench_wrap.py [--quick] [--no-record]
"""

from __future__ import annotations

import os

# One core, as issue 3 asks: a multithreaded BLAS under SuperLU's many-right-hand-side solves
# (the distance matrix) thrashes on this shared 2-core machine (14x slower when it is loaded).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _record import library_commit, record  # noqa: E402
from femur_cases import femur_cases  # noqa: E402

import wrapsim  # noqa: E402
from wrapsim import InputError, Status  # noqa: E402
from wrapsim.wrap.cache import model_of  # noqa: E402
from wrapsim.wrap.cases import random_cases  # noqa: E402
from wrapsim.wrap.marching import march  # noqa: E402
from wrapsim.wrap.motions import motion_direction  # noqa: E402

FEMUR = Path(__file__).resolve().parents[1] / "tests" / "data" / "meshes" / "femur_r.vtp"
DT, SPEED, STEPS = 0.02, 0.5, 50
MOTIONS = ("tangent", "normal", "bitangent")
K_VALUES = (0.125, 0.15, 0.2, 0.25)
PAPER_TABLE1 = {  # (tolerance) -> mean Marching iterations (failures) for the k values
    "ellipsoid": {0.05: ((32.29, 0), (25.89, 0), (19.17, 0), (15.30, 7))},
    "femur": {0.05: ((61.44, 2), (51.11, 2), (45.05, 1), (36.94, 2)),
              0.06: ((58.16, 1), (48.21, 1), (41.95, 0), (34.32, 1)),
              0.07: ((53.79, 1), (51.95, 0), (38.70, 0), (31.63, 1))},
}
PAPER_TABLE2 = {162: (0.99, 1.25, 0.0263, 7), 642: (0.47, 0.71, 0.0150, 3), 2562: (0.31, 0.78, 0.0153, 2)}
GOAL_LENGTH = {162: 0.2, 642: 0.05, 2562: 0.02}


# -- helpers ---------------------------------------------------------------------------
def femur(levels: int = 0) -> wrapsim.Surface:
    """The femur as shipped, or midpoint-subdivided ``levels`` times (as tests/conftest.py)."""
    surface = wrapsim.load_surface(FEMUR)
    return surface.subdivided(levels) if levels else surface


def femurs(quick: bool) -> tuple[list[tuple[str, wrapsim.Surface]], dict[str, float]]:
    """(name, surface) for the femur as shipped and subdivided, and each one's precompute seconds."""
    levels = (0, 1) if quick else (0, 1, 2)
    meshes = [(f"femur {s.n_vertices}", s) for s in (femur(k) for k in levels)]
    return meshes, {name: prepare(s) for name, s in meshes}


def prepare(surface: wrapsim.Surface) -> float:
    """Build the surface's distance table and wrap model (the once-per-surface precompute); seconds."""
    t0 = time.perf_counter()
    surface.distance_table
    model_of(surface)
    surface.locator
    return time.perf_counter() - t0


def angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle in degrees between unit vectors."""
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b)))


def iqr(x) -> tuple[float, float]:
    return float(np.percentile(x, 25)), float(np.percentile(x, 75))


def statuses(results) -> str:
    counts = Counter(r.status.value if isinstance(r, wrapsim.WrapResult) else r for r in results)
    order = [s.value for s in Status] + sorted(k for k in counts if k not in {s.value for s in Status})
    return ", ".join(f"{k} {counts[k]}" for k in order if counts[k])


def valid_case(surface, O, I) -> str | None:
    """Why a hand-made case is not a wrapping case (None if it is)."""
    for name, x in (("O", O), ("I", I)):
        d = surface.signed_distance(x)
        if d <= 0:
            return f"{name} inside the bone ({d * 1e3:.2f} mm)"
    if not surface.locator.segment_hits(O, I):
        return "segment O-I misses the bone"
    return None


def safe_wrap(surface, O, I, **kw):
    """wrap(), or the InputError's first words when the case itself is invalid."""
    try:
        return wrapsim.wrap(surface, O, I, **kw)
    except InputError as e:
        return "input_error: " + str(e).split(";")[0][:80]


# -- 1. sphere accuracy ------------------------------------------------------------------------
def sphere_accuracy(quick: bool) -> str:
    n_cases = 60 if quick else 500
    lines = [
        "### 1. Sphere accuracy (paper Table 2)",
        "",
        f"{n_cases} random cases per unit icosphere (seed = vertex count), against the closed-form "
        "`wrapsim.sphere_wrap` (shortest path).  Errors are means over the converged cases: length "
        "|L - L_exact| / L_exact; tangent = angle between computed and exact T, averaged over P and Q; "
        "surface = distance between computed and exact P and Q, averaged.  *hermite* is the default "
        "gradient-corrected length, *linear* the paper's barycentric interpolation (same P and Q: the "
        "option changes only the reported length; both are solved cold).  Failures = status not "
        "converged.  Paper values in brackets.  Issue 3's goal: length ≤ 0.2 / 0.05 / 0.02 % and no "
        "failures.",
        "",
        "| sphere | length interpolation | length error % [paper] | max length error % "
        "| geodesic error, mean abs (signed mean) | tangent error ° [paper] "
        "| surface error [paper] | failures [paper] | statuses | median ms per solve |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    notes = []
    for n in (162, 642, 2562):
        surface = wrapsim.load_surface(f"sphere-{n}")
        prepare(surface)
        cases = random_cases(surface, n_cases, np.random.default_rng(n))
        exact = [wrapsim.sphere_wrap(np.zeros(3), 1.0, O, I) for O, I in cases]
        paper = PAPER_TABLE2[n]
        for interp in ("hermite", "linear"):
            results, times = [], []
            for O, I in cases:
                t0 = time.perf_counter()
                results.append(wrapsim.wrap(surface, O, I, length_interpolation=interp))
                times.append(time.perf_counter() - t0)
            ok = [(r, e) for r, e in zip(results, exact) if r.status is Status.CONVERGED]
            length = np.array([abs(r.length - e.length) / e.length * 100 for r, e in ok])
            tangent = np.array([(angle(r.entry.tangent, e.entry.tangent) + angle(r.exit.tangent, e.exit.tangent)) / 2
                                for r, e in ok])
            surf = np.array([(np.linalg.norm(r.entry.xyz - e.entry.xyz) + np.linalg.norm(r.exit.xyz - e.exit.xyz)) / 2
                             for r, e in ok])
            geo = np.array([r.geodesic_length - e.geodesic_length for r, e in ok])
            failures = len(results) - len(ok)
            lines.append(
                f"| sphere-{n} | {interp} | {length.mean():.3f} [{paper[0]}] | {length.max():.2f} "
                f"| {np.abs(geo).mean():.2e} ({geo.mean():+.1e}) "
                f"| {tangent.mean():.3f} [{paper[1]}] | {surf.mean():.4f} [{paper[2]}] | {failures} [{paper[3]}] "
                f"| {statuses(results)} | {np.median(times) * 1e3:.1f} |"
            )
            if interp == "hermite":
                bad = [i for i, r in enumerate(results) if r.status is not Status.CONVERGED]
                if bad:
                    notes.append(f"sphere-{n}: failed cases {bad} (" + "; ".join(
                        f"#{i} {results[i].status.value}, fallbacks {results[i].diagnostics.get('fallbacks')}, "
                        f"|f| {np.linalg.norm(results[i].residual):.1e}" for i in bad[:4]) + ")")
                worst = int(np.argmax(length))
                notes.append(f"sphere-{n}: worst hermite length error {length[worst]:.2f} % "
                             f"(geodesic {ok[worst][0].geodesic_length:.3f} vs exact {ok[worst][1].geodesic_length:.3f})")
    return "\n".join(lines + [""] + [f"- {x}" for x in notes])


# -- 2. Marching robustness -----------------------------------------------------------------
def run_marching(surface, cases, k: float, tol: float) -> tuple[list[int], list[tuple[int, float]]]:
    """Marching iterations of the converged cases, and (case index, final |e|) of the failures."""
    model = model_of(surface)
    its, failures = [], []
    for index, (O, I) in enumerate(cases):
        P0, Q0 = surface.closest_point(O), surface.closest_point(I)
        m = march(model, O, I, (P0.face, P0.bary), (Q0.face, Q0.bary), step=k, tol=tol, max_iterations=200)
        if m.converged:
            its.append(m.iterations)
        else:
            failures.append((index, m.error))
    return its, failures


def marching(quick: bool, ellipsoid_cases, femur_meshes) -> str:
    head = " | ".join(f"k = {k:g}" for k in K_VALUES)
    lines = [
        "### 2. Marching robustness (paper Table 1)",
        "",
        "Mean Marching iterations over the cases that reached the tolerance (failures, of the cases run, "
        "in parentheses): Marching alone, limit 200, from the surface points closest to O and I.  Paper "
        "values in brackets.  Femur rows use the hand-made cases of benchmarks/femur_cases.py that are "
        "wrapping cases (both endpoints outside and O-I crossing the bone; the others are listed in "
        "section 3).",
        "",
        f"| mesh | cases | tolerance | {head} |",
        "| --- | --- | --- | " + " | ".join("---" for _ in K_VALUES) + " |",
    ]
    surface, cases = ellipsoid_cases
    cells, failed = [], {}
    for j, k in enumerate(K_VALUES):
        its, fail = run_marching(surface, cases, k, 0.05)
        p = PAPER_TABLE1["ellipsoid"][0.05][j]
        cells.append(f"{np.mean(its):.2f} ({len(fail)}) [{p[0]:.2f} ({p[1]})]")
        for index, error in fail:
            failed.setdefault(index, []).append(f"k = {k:g}: |e| = {error:.4f}")
    lines.append(f"| ellipsoid | {len(cases)} random | 0.05 | " + " | ".join(cells) + " |")
    notes = []
    for index, what in sorted(failed.items()):
        O, I = cases[index]
        r = wrapsim.wrap(surface, O, I)
        notes.append(f"ellipsoid case #{index} ({'; '.join(what)} after 200 iterations): the full solve ends "
                     f"{r.status.value} with geodesic length {r.geodesic_length * 1e3:.1f} mm "
                     f"(mean edge {surface.mean_edge_length * 1e3:.0f} mm)")
    for name, fsurf in femur_meshes:
        hand = femur_cases(fsurf)
        lines_used = [i for i, (_, O, I) in enumerate(hand) if valid_case(fsurf, O, I) is None]
        cases = [hand[i][1:] for i in lines_used]
        for tol in (0.05, 0.06, 0.07):
            cells = []
            for j, k in enumerate(K_VALUES):
                its, fail = run_marching(fsurf, cases, k, tol)
                p = PAPER_TABLE1["femur"][tol][j]
                mean = f"{np.mean(its):.2f}" if its else "-"
                cells.append(f"{mean} ({len(fail)}) [{p[0]:.2f} ({p[1]})]")
                if tol == 0.05 and fail:
                    notes.append(f"{name}, k = {k:g}, tol 0.05: hand-made cases " + ", ".join(
                        f"#{lines_used[i]} (|e| = {e:.3f})" for i, e in fail) + " (numbers as in section 3)")
            lines.append(f"| {name} | {len(cases)} hand-made | {tol:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines + ["", "Marching failures" + (":" if notes else ": none.")] + [f"- {x}" for x in notes])


# -- 3. femur full solve ------------------------------------------------------------------------
def femur_solve(quick: bool, femur_meshes, precompute: dict[str, float]) -> str:
    n_random = 60 if quick else 500
    names = [name for name, _ in femur_meshes]
    lines = [
        "### 3. Femur: full solve (Marching, Newton, fallbacks)",
        "",
        "The hand-made cases of benchmarks/femur_cases.py line by line (status; Newton iterations; "
        "fallbacks taken), on the femur as shipped and midpoint-subdivided once and twice (the paper's "
        "femur had 5138 vertices).",
        "",
        "| # | case | " + " | ".join(names) + " |",
        "| --- | --- | " + " | ".join("---" for _ in names) + " |",
    ]
    per_mesh = {name: [] for name in names}
    descriptions = None
    for name, surface in femur_meshes:
        cases = femur_cases(surface)
        descriptions = [d for d, _, _ in cases]
        for _, O, I in cases:
            why = valid_case(surface, O, I)
            per_mesh[name].append((safe_wrap(surface, O, I), why))
    hand_summary = []
    for i, d in enumerate(descriptions):
        cells = []
        for name in names:
            r, why = per_mesh[name][i]
            if isinstance(r, str):
                cells.append(f"**{r.split(':')[0]}** ({why})")
            else:
                extra = f"; {why}" if why else ""
                fb = "+".join(r.diagnostics.get("fallbacks", [])) or "-"
                mark = "" if r.status is Status.CONVERGED else "**"
                cells.append(f"{mark}{r.status.value}{mark}; {r.iterations} it; {fb}{extra}")
        lines.append(f"| {i} | {d} | " + " | ".join(cells) + " |")
    for name in names:
        rs = [r for r, why in per_mesh[name] if why is None]
        hand_summary.append(f"{name}: {statuses(rs)} of the {len(rs)} wrapping cases; "
                            f"{sum(1 for r, why in per_mesh[name] if why)} lines are not wrapping cases")
    lines += ["", *[f"- {x}" for x in hand_summary], ""]
    lines += [
        f"{n_random} random cases per mesh (seed 3; endpoints in the 1.2R-3R shell around the bone, R its "
        "bounding radius, segment crossing it).  Newton iterations = all attempts of a converged solve; "
        "fallbacks = solves that needed the silhouette start after Marching's start failed.",
        "",
        "| mesh | precompute s | statuses | converged % | Newton iterations (mean ± sd) | solves with fallback "
        "| converged after fallback | Marching failed | invalid paths: segment through bone / folded "
        "| median s per solve |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, surface in femur_meshes:
        pre = precompute[name]
        cases = random_cases(surface, n_random, np.random.default_rng(3))
        results, times = [], []
        for O, I in cases:
            t0 = time.perf_counter()
            results.append(safe_wrap(surface, O, I))
            times.append(time.perf_counter() - t0)
        res = [r for r in results if not isinstance(r, str)]
        conv = [r for r in res if r.status is Status.CONVERGED]
        its = np.array([r.iterations for r in conv])
        fb = [r for r in res if r.diagnostics.get("fallbacks")]
        fb_ok = sum(1 for r in fb if r.status is Status.CONVERGED)
        mfail = sum(1 for r in res if r.diagnostics.get("marching_converged") is False)
        why = Counter(invalid_reason(surface, r) for r in res if r.status is Status.INVALID_PATH)
        lines.append(f"| {name} | {pre:.1f} | {statuses(results)} | {100 * len(conv) / len(results):.0f} "
                     f"| {its.mean():.2f} ± {its.std():.2f} | {len(fb)} | {fb_ok} | {mfail} "
                     f"| {why['segment through bone']} / {why['folded']} | {np.median(times):.3f} |")
    return "\n".join(lines)


def invalid_reason(surface, r) -> str:
    """Why an invalid_path result was rejected, from its ``failure`` text (a failed result
    claims no geometry; the verification in wrapsim/wrap/verify.py names what failed)."""
    text = r.failure
    for key, label in (("inside obstacle", "segment through bone"), ("shorter than its chord", "geodesic < chord"),
                       ("shorter than |O - I|", "length < |O - I|"), ("did not settle", "topology did not settle"),
                       ("passes through", "straight segment through bone")):
        if key in text:
            return label
    return "other"


# -- 4. efficiency -----------------------------------------------------------------------------
def efficiency(quick: bool, surface, cases, precompute: float) -> tuple[str, list]:
    results, times = [], []
    for O, I in cases:
        t0 = time.perf_counter()
        results.append(wrapsim.wrap(surface, O, I, tol=1e-8, max_iterations=100))
        times.append(time.perf_counter() - t0)
    conv = [r for r in results if r.status is Status.CONVERGED]
    first = np.array([r.diagnostics["newton_iterations"][0] for r in conv if not r.diagnostics["fallbacks"]])
    total = np.array([r.iterations for r in conv])
    marching_its = np.array([r.diagnostics["marching_iterations"] for r in conv])
    t = np.array(times)
    lo, hi = iqr(t * 1e3)
    lines = [
        "### 4. Efficiency on the ellipsoid (paper §3)",
        "",
        f"{len(cases)} random cases (seed 1, the ellipsoid cases of section 2), cold solves (Marching "
        "k = 0.2, then Newton), tol 1e-8, limit 100.  Time = one `wrap` call, after the once-per-surface "
        "precompute.",
        "",
        "| quantity | wrapsim | paper |",
        "| --- | --- | --- |",
        f"| failures | {len(results) - len(conv)} ({statuses(results)}) | 1 |",
        f"| Newton iterations from Marching (first attempt, {len(first)} cases without fallback) "
        f"| {first.mean():.2f} ± {first.std():.2f} | 4.94 ± 1.96 |",
        f"| Newton iterations, all attempts ({len(total)} converged) | {total.mean():.2f} ± {total.std():.2f} | - |",
        f"| solves needing a fallback | {sum(1 for r in results if r.diagnostics['fallbacks'])} | - |",
        f"| Marching iterations (k = 0.2) | {marching_its.mean():.2f} ± {marching_its.std():.2f} | 19.17 |",
        f"| ms per cold solve, median [IQR] | {np.median(t) * 1e3:.1f} [{lo:.1f}, {hi:.1f}] "
        "| 2400 (Matlab); 20-30 projected |",
        f"| ms per cold solve, mean; p90 | {t.mean() * 1e3:.1f}; {np.percentile(t, 90) * 1e3:.1f} | - |",
        f"| precompute once: distance matrix (2562², float32) + model, s | {precompute:.2f} | - |",
    ]
    return "\n".join(lines), results


# -- 5. warm steps -----------------------------------------------------------------------------
def motion(surface, first, kind: str, steps: int = STEPS, **options):
    """Warm-started steps of the origin along a paper motion; per step (result or error text, seconds)."""
    v = SPEED * motion_direction(first, kind)
    prev, out = first, []
    for k in range(1, steps + 1):
        O = first.origin + v * DT * k
        t0 = time.perf_counter()
        try:
            r = wrapsim.wrap(surface, O, first.insertion, warm_start=prev, **options)
        except InputError as e:
            out.append(("input_error: " + str(e).split(" is ")[1][:30], time.perf_counter() - t0))
            break
        out.append((r, time.perf_counter() - t0))
        prev = r
    return v, out


def warm_steps(quick: bool, surface, results) -> str:
    n_cases = 10 if quick else 50
    firsts = [r for r in results if r.status is Status.CONVERGED][:n_cases]
    lines = [
        "### 5. Warm-started steps (0.02 s steps, origin at 0.5 m/s)",
        "",
        f"The first {len(firsts)} converged cases of section 4; for each of the paper's motions the origin "
        f"moves {STEPS} steps of {DT} s at {SPEED} m/s along the direction fixed at the start "
        "(`motion_direction`), each step warm-started from the previous result; a trajectory stops if the "
        "origin enters the surface.  Time = `time.perf_counter()` around each `wrap` call only.  "
        "Iterations = Newton iterations of the step (all attempts), over steps in contact.  Issue 3: "
        "≤ 2 iterations on average and median ≤ 1 ms per warm step.",
        "",
        "| motion | steps | in contact | no contact | failures | steps with fallback | trajectories stopped inside "
        "| iterations mean (first attempt) | ms median [IQR] | ms p90 |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    all_t, all_it = [], []
    runs = {kind: [] for kind in MOTIONS}
    for kind in (*MOTIONS, "all"):
        if kind == "all":
            t, its = np.array(all_t), np.array(all_it)
            lo, hi = iqr(t * 1e3)
            lines.append(f"| all | {len(t)} | | | | | | {its.mean():.2f} | {np.median(t) * 1e3:.2f} [{lo:.2f}, {hi:.2f}] "
                         f"| {np.percentile(t, 90) * 1e3:.2f} |")
            break
        steps, times, its, first_its = [], [], [], []
        stopped = 0
        for r0 in firsts:
            v, out = motion(surface, r0, kind)
            runs[kind].append((r0, v, out))
            for r, dt in out:
                if isinstance(r, str):
                    stopped += 1
                    continue
                steps.append(r)
                times.append(dt)
                if r.in_contact:
                    its.append(r.iterations)
                    first_its.append(r.diagnostics["newton_iterations"][0])
        contact = sum(1 for r in steps if r.in_contact)
        fails = sum(1 for r in steps if not r.status.ok)
        fb = sum(1 for r in steps if r.diagnostics.get("fallbacks"))
        t = np.array(times)
        lo, hi = iqr(t * 1e3)
        all_t += times
        all_it += its
        lines.append(f"| {kind} | {len(steps)} | {contact} | {len(steps) - contact} | {fails} | {fb} | {stopped} "
                     f"| {np.mean(its):.2f} ({np.mean(first_its):.2f}) | {np.median(t) * 1e3:.2f} [{lo:.2f}, {hi:.2f}] "
                     f"| {np.percentile(t, 90) * 1e3:.2f} |")
    hist = Counter(all_it)
    lines += ["", "Newton iterations per warm step in contact, all motions: "
              + ", ".join(f"{k}: {hist[k]}" for k in sorted(hist)) + ".", "", profile_warm(surface, firsts[:10])]
    return "\n".join(lines), runs


def profile_warm(surface, firsts) -> str:
    """Where a warm step's time goes (cProfile over the bitangent and normal motions of a few cases)."""
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.enable()
    for r0 in firsts:
        for kind in ("normal", "bitangent"):
            motion(surface, r0, kind)
    prof.disable()
    stats = pstats.Stats(prof)
    total = stats.total_tt
    rows = []
    for (file, line, func), (cc, nc, tt, ct, callers) in stats.stats.items():
        if "wrapsim" in file:
            rows.append((ct, f"{Path(file).parent.name}/{Path(file).name}:{func}", nc))
    rows.sort(reverse=True)
    wanted = [r for r in rows if not r[1].endswith((":wrap", ":wrap_mesh"))][:8]
    calls = sum(nc for ct, name, nc in rows if name.endswith(":wrap_mesh"))
    return ("Profile of warm steps (normal and bitangent motions of 10 cases, cProfile, so slower than the "
            f"table; {calls} steps, {total / max(calls, 1) * 1e3:.2f} ms each): cumulative ms per step, calls per step: "
            + "; ".join(f"`{name}` {ct / calls * 1e3:.2f} ({nc / calls:.1f})" for ct, name, nc in wanted) + ".")


# -- 6. continuity --------------------------------------------------------------------------------
def rate_errors(first, v, out) -> tuple[np.ndarray, float]:
    """|central-difference rate - Scholz rate| / speed at steps 1..49, and the geodesic's length change."""
    seq = [first] + [r for r, _ in out]
    L = np.array([r.length for r in seq])
    fd = (L[2:] - L[:-2]) / (2 * DT)
    scholz = np.array([r.rate(v, np.zeros(3)) for r in seq[1:-1]])
    g = np.array([r.geodesic_length for r in seq])
    return np.abs(fd - scholz) / SPEED, float(g.max() - g.min())


def clean(out) -> bool:
    """A trajectory that stayed outside, converged and in contact for all its steps, each step
    solved from its warm start (no fallback, which may restart on another path)."""
    return len(out) == STEPS and all(not isinstance(r, str) and r.status is Status.CONVERGED
                                     and not r.diagnostics["fallbacks"] for r, _ in out)


def continuity(quick: bool, surface, runs) -> str:
    cases = len(runs[MOTIONS[0]])
    full = [j for j in range(cases) if all(clean(runs[kind][j][2]) for kind in MOTIONS)]
    jumps = []
    for kind in MOTIONS:
        for j, (first, v, out) in enumerate(runs[kind]):
            seq = [first] + [r for r, _ in out if not isinstance(r, str)]
            for k in range(1, len(seq)):
                if seq[k].diagnostics.get("fallbacks"):
                    a, b = seq[k - 1], seq[k]
                    moved = np.linalg.norm(b.entry.xyz - a.entry.xyz) * 1e3 if a.in_contact and b.in_contact else np.nan
                    jumps.append(f"{kind}, case #{j}, step {k}: {b.status.value} after "
                                 f"{' + '.join(b.diagnostics['fallbacks'])} (Newton iterations "
                                 f"{b.diagnostics['newton_iterations']}); P moves {moved:.0f} mm, geodesic "
                                 f"{a.geodesic_length:.3f} -> {b.geodesic_length:.3f} m")
    # The representative case: of the cases whose three motions are clean, the one whose
    # geodesic length is closest to their median.
    g0 = np.array([runs[MOTIONS[0]][j][0].geodesic_length for j in full])
    rep = full[int(np.argmin(np.abs(g0 - np.median(g0))))]
    r0 = runs[MOTIONS[0]][rep][0]
    lines = [
        "### 6. Continuity: finite-difference rate vs the analytic rate (ellipsoid)",
        "",
        "Central difference (L(k+1) - L(k-1)) / (2 dt) against the Scholz et al. (2016) rate "
        f"`result.rate(v, 0)` at steps k = 1..{STEPS - 1} of the section 5 motions; errors relative to the "
        f"speed {SPEED} m/s.  *Case* = the representative case, warm case #{rep} of section 5 (O = "
        f"{np.round(r0.origin, 3).tolist()}, I = {np.round(r0.insertion, 3).tolist()}, L = {r0.length:.3f} m, "
        f"geodesic {r0.geodesic_length:.3f} m, the median geodesic length of the {len(full)} of {cases} cases "
        "whose three motions stay converged and in contact for all steps, each from its warm start).  *All* = over those "
        f"{len(full)} cases: median of the per-trajectory maxima, the largest maximum, pooled RMS.  The "
        "*linear* runs repeat the motions with `length_interpolation=\"linear\"` (same contact points).  "
        "The paper (Figure 6) shows visible discontinuities for bending (normal) and sliding (bitangent).",
        "",
        "| motion | length interpolation | case: max error / speed | case: RMS | case: geodesic change mm "
        "| all: median of max | all: largest max | all: RMS |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    notes = []
    for kind in MOTIONS:
        for interp in ("hermite", "linear"):
            errs, changes = [], []
            for j in full:
                first, v, out = runs[kind][j]
                if interp == "linear":
                    first = wrapsim.wrap(surface, first.origin, first.insertion, length_interpolation="linear")
                    v, out = motion(surface, first, kind, length_interpolation="linear")
                e, dg = rate_errors(first, v, out)
                errs.append(e)
                changes.append(dg)
                if interp == "hermite" and e.max() > 0.1:  # a jump, not discretization noise
                    k = int(np.argmax(e)) + 1
                    seq = [first] + [r for r, _ in out]
                    step = max((k, k + 1), key=lambda i: abs(seq[i].length - seq[i - 1].length))
                    a, b = seq[step - 1], seq[step]
                    notes.append(f"{kind}, case #{j}: error {e.max():.2f} x speed at step {k}: between steps "
                                 f"{step - 1} and {step} the geodesic goes {a.geodesic_length:.4f} -> "
                                 f"{b.geodesic_length:.4f} m and P moves {np.linalg.norm(b.entry.xyz - a.entry.xyz) * 1e3:.0f} mm "
                                 f"(Newton iterations {b.diagnostics['newton_iterations']}, fallbacks "
                                 f"{b.diagnostics['fallbacks'] or 'none'})")
            case = errs[full.index(rep)]
            maxima = np.array([e.max() for e in errs])
            pooled = np.concatenate(errs)
            lines.append(f"| {kind} | {interp} | {case.max():.2e} | {np.sqrt(np.mean(case**2)):.2e} "
                         f"| {changes[full.index(rep)] * 1e3:.1f} | {np.median(maxima):.2e} | {maxima.max():.2e} "
                         f"| {np.sqrt(np.mean(pooled**2)):.2e} |")
    if notes:
        lines += ["", "Clean trajectories with a rate error above 0.1 x speed (hermite):", *[f"- {x}" for x in notes]]
    if jumps:
        lines += ["", f"Warm steps that fell back to a cold start ({len(jumps)}; their trajectories are left out "
                  "above, since a restart may land on another path):", *[f"- {x}" for x in jumps]]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer cases (a smoke run)")
    parser.add_argument("--no-record", action="store_true", help="print only; leave docs/results.md alone")
    args = parser.parse_args()
    quick = args.quick
    start = time.perf_counter()
    parts = []

    def run(label, fn, *a):
        t0 = time.perf_counter()
        out = fn(*a)
        text = out[0] if isinstance(out, tuple) else out
        parts.append(text)
        print(text, f"\n[{label}: {time.perf_counter() - t0:.0f} s]\n", flush=True)
        return out

    ellipsoid = wrapsim.load_surface("ellipsoid")
    pre = prepare(ellipsoid)
    e_cases = random_cases(ellipsoid, 60 if quick else 500, np.random.default_rng(1))
    meshes, femur_pre = femurs(quick)
    run("sphere accuracy", sphere_accuracy, quick)
    run("marching", marching, quick, (ellipsoid, e_cases), meshes)
    run("femur", femur_solve, quick, meshes, femur_pre)
    _, results = run("efficiency", efficiency, quick, ellipsoid, e_cases, pre)
    _, runs = run("warm steps", warm_steps, quick, ellipsoid, results)
    run("continuity", continuity, quick, ellipsoid, runs)
    body = "\n\n".join([
        "## Mesh wrapping (benchmarks/bench_wrap.py)",
        f"wrapsim {wrapsim.__version__} at {library_commit()}; BLAS threads pinned to {os.environ['OPENBLAS_NUM_THREADS']}; total run {time.perf_counter() - start:.0f} s"
        + (" (--quick)" if quick else "") + ".  Paper values (Matlab, 2562-vertex ellipsoid, 5138-vertex femur) "
        "in brackets or beside ours.",
        *parts,
    ])
    if args.no_record:
        print(body)
    else:
        record("bench_wrap", body)


if __name__ == "__main__":
    main()
