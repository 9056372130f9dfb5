"""The taut cable on real bones (issue 9): validity, shortness, continuity, speed.

Every figure is judged by the independent checkers of tests/invariants (no
solver code shared):

1. *Cold solves* on femur, pelvis, humerus and tibia as shipped: shell cases
   (endpoints in the 1.2R-3R shell, segment crossing the bone) and
   muscle-like cases (surface points pushed 0.5-4 cm off along the normal,
   segment crossing the bone).  Statuses; ok and valid %; the kinds of
   invalidity; excess of the length L over the Steiner-graph upper bound B
   (L / B - 1: median, max, % of ok cases above 0.5 %, % above the
   allowance B (1 + 0.005) + 0.01 G); geodesic error against the exact
   polyhedral geodesic (the shorter of potpourri3d's edge flips and pygeodesic's exact MMP); ms per cold solve.
2. *Warm motions*: from the cold contact results in turn, the origin moves
   along the paper's tangent, normal and bitangent motions in 1 cm steps
   (0.5 m/s, 0.02 s), each warm-started from the previous ok result, until
   each motion has its share of the steps; failed steps, invalid steps,
   Lipschitz violations (|dL| > |dO| + |dI| + 2 % of the step + 1e-6 L),
   the largest |dL| / (|dO| + |dI|), ms per warm step.
3. *Ellipsoid*: the analytic `Ellipsoid(ELLIPSOID_RADII)` and its
   2562-vertex twin, the same shell cases and the three motions over 50
   steps: episodes that lose their branch (a failed step or a Lipschitz
   break), side switches (the contact points jump with the endpoints
   still), |FD - Scholz rate|.

Run from the repository root::

    python benchmarks/bench_taut.py [--quick] [--no-record] [--cases N] [--warm-steps N] [--ellipsoid-cases N]

The full run (100 + 100 cases and 2001 warm steps per bone, 10 ellipsoid
cases) took 12 min on the solver before issue 9 on the shared 2-core machine.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: the machine is shared (as bench_wrap.py)

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT / "tests"))

from _record import library_commit, record  # noqa: E402

import wrapsim  # noqa: E402
from invariants import (COLD_RTOL, MOTIONS, SteinerBound, contact_jumps, exact_geodesic, largest_jump,  # noqa: E402
                        lipschitz_violations, muscle_cases, rate_errors, shell_cases, shortest_allowance,
                        timed_wrap, violations, warm_motion)

MESHES = ROOT / "tests" / "data" / "meshes"
BONES = ("femur_r", "pelvis_rv", "humerus_rv", "tibia_r")
DT, SPEED = 0.02, 0.5
STEP = DT * SPEED
MOTION_STEPS = 25  # steps per motion from one start on the bones
ELLIPSOID_STEPS = 50


def ms(seconds) -> str:
    t = np.asarray(seconds) * 1e3
    if len(t) == 0:
        return "-"
    return f"{np.median(t):.1f} [{np.percentile(t, 25):.1f}, {np.percentile(t, 75):.1f}]"


def statuses(results) -> str:
    counts = Counter(r.status.value if isinstance(r, wrapsim.WrapResult) else type(r).__name__ for r in results)
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))


def pct(n: int, d: int) -> str:
    return f"{100.0 * n / d:.1f}" if d else "-"


# -- 1. cold solves -----------------------------------------------------------------------------
def cold(name: str, surface, n_shell: int, n_muscle: int, seed: int):
    rng = np.random.default_rng(seed)
    cases = [("shell", O, I) for O, I in shell_cases(surface, n_shell, rng)]
    cases += [("muscle", O, I) for O, I in muscle_cases(surface, n_muscle, rng)]
    bound = SteinerBound(surface)
    rows = []
    for kind, O, I in cases:
        r, t = timed_wrap(surface, O, I)
        b = bound(O, I).length
        v = violations(r, surface) if isinstance(r, wrapsim.WrapResult) else []
        geo = []
        if isinstance(r, wrapsim.WrapResult) and r.status.ok:
            for s in r.segments:
                exact, _ = exact_geodesic(surface, s.entry, s.exit)
                geo.append((s.geodesic_length, exact))
        rows.append(dict(kind=kind, O=O, I=I, result=r, seconds=t, bound=b, violations=v, geodesics=geo))
    return rows


def cold_table(per_bone: dict, surfaces: dict) -> str:
    lines = [
        "### 1. Cold solves on the shipped bones",
        "",
        "Cases: shell (endpoints uniform in the 1.2R-3R shell about the vertex centroid, R the bounding "
        "radius) and muscle-like (two random surface points, uniform by area, pushed 0.5-4 cm off along "
        "their normals), kept when the segment O-I crosses the bone (seeded; tests/invariants/cases.py).  "
        "*valid* = ok and no violation of tests/invariants/validity.py (free pieces outside beyond "
        "max(0.1 mean edge, 1.5 local sagitta l θ/8), contact points and drawn geodesics on the surface "
        "within that tolerance, geodesic ≥ chord, drawn geodesic length within 2 %, L ≥ |O-I|, L = sum "
        "of parts).  *excess* = L / B - 1 over the ok cases, B the Steiner-graph bound (3 points per "
        "edge; every graph path is a path outside the bone); *> allowance* = L > B (1 + 0.005) + 0.01 G "
        "(G the geodesic length: the heat method's 1 % error).  *geodesic error* = |G_k - exact_k| / "
        "exact_k per contact segment against the exact polyhedral geodesic (the shorter of potpourri3d's edge-flip "
        "geodesic and pygeodesic's exact MMP one; segments with exact "
        "geodesic ≥ 1 mm).  Issue 9's targets: 100 % ok and valid, 0 % above 0.5 %, geodesic ≤ 1 %.",
        "",
        "| bone (vertices) | cases shell + muscle | statuses | ok % | valid % of all | invalid: kinds "
        "| excess % median / max | % > 0.5 % | % > allowance | geodesic error % median / max, % > 1 % "
        "| deepest free piece mm | cold ms median [IQR] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    notes = []
    for name, rows in per_bone.items():
        surface = surfaces[name]
        res = [r["result"] for r in rows]
        ok = [r for r in rows if isinstance(r["result"], wrapsim.WrapResult) and r["result"].status.ok]
        valid = [r for r in ok if not r["violations"]]
        kinds = Counter(v.kind for r in ok for v in {v.kind: v for v in r["violations"]}.values())
        exc = np.array([r["result"].length / r["bound"] - 1 for r in ok]) * 100
        over_allow = sum(1 for r in ok if r["result"].length > shortest_allowance(r["result"], r["bound"]))
        g = np.array([(abs(a - b) / b) * 100 for r in ok for a, b in r["geodesics"] if b >= 1e-3])
        depth = [v.value for r in ok for v in r["violations"] if v.kind == "free_inside"]
        n_shell = sum(1 for r in rows if r["kind"] == "shell")
        lines.append(
            f"| {name} ({surface.n_vertices}) | {n_shell} + {len(rows) - n_shell} | {statuses(res)} "
            f"| {pct(len(ok), len(rows))} | {pct(len(valid), len(rows))} "
            f"| {', '.join(f'{k} {c}' for k, c in kinds.most_common()) or '-'} "
            f"| {np.median(exc):+.2f} / {exc.max():+.2f} | {pct(int(np.sum(exc > 100 * COLD_RTOL)), len(ok))} "
            f"| {pct(over_allow, len(ok))} "
            f"| {np.median(g):.2f} / {g.max():.1f}, {pct(int(np.sum(g > 1)), len(g))} "
            f"| {max(depth) * 1e3 if depth else 0:.1f} | {ms([r['seconds'] for r in rows])} |")
        worst = max(ok, key=lambda r: r["result"].length / r["bound"])
        notes.append(f"{name}: largest excess {100 * (worst['result'].length / worst['bound'] - 1):+.2f} % "
                     f"(L {worst['result'].length:.4f} m vs B {worst['bound']:.4f} m, {worst['kind']} case "
                     f"O={np.round(worst['O'], 4).tolist()}, I={np.round(worst['I'], 4).tolist()})")
        below = [r for r in ok if r["result"].length < r["bound"] * (1 - 0.02)]
        if below:
            notes.append(f"{name}: {len(below)} ok results more than 2 % below the bound (lift-off over a "
                         "concavity, which the bound's graph cannot bridge, or a too-short geodesic)")
    return "\n".join(lines + [""] + [f"- {x}" for x in notes])


# -- 2. warm motions ------------------------------------------------------------------------------
def warm(surface, rows, steps_per_bone: int):
    """Motions from the cold contact results in turn until every motion has steps_per_bone / 3 steps."""
    starts = [r["result"] for r in rows if isinstance(r["result"], wrapsim.WrapResult)
              and r["result"].status.ok and r["result"].segments]
    share = steps_per_bone // len(MOTIONS) + (steps_per_bone % len(MOTIONS) > 0)
    out = {kind: [] for kind in MOTIONS}
    for kind in MOTIONS:
        done = 0
        for first in starts:
            if done >= share:
                break
            results, seconds = warm_motion(surface, first, kind, min(MOTION_STEPS, share - done), STEP)
            out[kind].append((results, seconds))
            done += len(seconds)
    return out


def warm_table(per_bone_warm: dict, surfaces: dict) -> str:
    lines = [
        "### 2. Warm-started motions on the shipped bones",
        "",
        f"From the cold contact results of section 1 in turn, the origin moves up to {MOTION_STEPS} steps of "
        f"{STEP * 100:.0f} cm ({SPEED} m/s, {DT} s) along each paper motion (direction fixed at the start; "
        "a motion stops a quarter edge before the origin would reach the bone), each step warm-started "
        "from the previous ok result.  *failed* = status not ok (or an exception); *invalid* = ok but "
        "breaking an invariant (free pieces and lengths; drawn geodesics not checked here), with the kinds; *Lipschitz* = "
        "steps between consecutive ok results (across failed steps) with |dL| > |dO| + |dI| + 2 % of the step + 1e-6 L; *largest jump* = "
        "max |dL| / (|dO| + |dI|) (1 is the physical limit) and that step's |dL|.  Issue 9's target: "
        "0 Lipschitz violations over ≥ 2,000 warm steps per bone.",
        "",
        "| bone | motion | episodes | steps | failed | invalid | Lipschitz violations | largest jump (dL mm) "
        "| events | warm ms median [IQR] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, motions in per_bone_warm.items():
        surface = surfaces[name]
        tot = Counter()
        all_seconds = []
        for kind, episodes in motions.items():
            steps = failed = invalid = lip = 0
            jump = (0.0, 0.0)
            events, kinds = Counter(), Counter()
            seconds = []
            for results, secs in episodes:
                seconds += secs
                steps += len(secs)
                rs = [r for r in results if isinstance(r, wrapsim.WrapResult)]
                failed += len(results) - len(rs) + sum(1 for r in rs[1:] if not r.status.ok)
                for r in rs[1:]:
                    found = violations(r, surface, check_polylines=False) if r.status.ok else []
                    invalid += bool(found)
                    kinds.update({v.kind for v in found})
                lip += len(lipschitz_violations(rs))
                j = largest_jump(rs)
                jump = max(jump, j)
                events.update(e.value for r in rs[1:] for e in r.events)
            all_seconds += seconds
            tot.update(episodes=len(episodes), steps=steps, failed=failed, invalid=invalid, lip=lip)
            tot["jump"] = max(tot["jump"], jump[0])
            what = ", ".join(f"{k} {c}" for k, c in kinds.most_common())
            lines.append(f"| {name} | {kind} | {len(episodes)} | {steps} | {failed} | {invalid}{f' ({what})' if what else ''} | {lip} "
                         f"| {jump[0]:.2f} ({jump[1] * 1e3:.1f}) | {', '.join(f'{k} {v}' for k, v in events.items()) or '-'} "
                         f"| {ms(seconds)} |")
        lines.append(f"| **{name}** | all | {tot['episodes']} | {tot['steps']} | {tot['failed']} | {tot['invalid']} "
                     f"| **{tot['lip']}** | {tot['jump']:.2f} | | {ms(all_seconds)} |")
    return "\n".join(lines)


# -- 3. ellipsoid ------------------------------------------------------------------------------------
def ellipsoid(n_cases: int) -> str:
    shapes = {"analytic": wrapsim.Ellipsoid(wrapsim.ELLIPSOID_RADII), "mesh 2562": wrapsim.load_surface("ellipsoid")}
    cases = shell_cases(shapes["analytic"], n_cases, np.random.default_rng(2562))
    t0 = time.perf_counter()
    shapes["mesh 2562"].distance_table  # the once-per-surface precompute, outside the timings
    timed_wrap(shapes["mesh 2562"], *cases[0])
    precompute = time.perf_counter() - t0
    lines = [
        "### 3. Ellipsoid: do warm motions keep their branch?",
        "",
        f"{n_cases} shell cases (seed 2562) on `Ellipsoid({wrapsim.ELLIPSOID_RADII})` and on its 2562-vertex mesh "
        f"twin; each cold contact result starts the three paper motions, {ELLIPSOID_STEPS} warm steps of "
        f"{STEP * 100:.0f} cm.  A shortest path's length is 1-Lipschitz, so an episode *loses its branch* "
        "when a step fails or breaks the Lipschitz bound (a branch that ends legitimately hands over "
        "continuously).  *side switches* = steps whose contact points move more than max(20 |dO|, 0.1 m) "
        "with an event flagged / without.  |FD - Scholz| = central difference of L against "
        "`rate(v_O, 0)`, in % of the speed, over steps without events.",
        "",
        "| shape | cold statuses | episodes | steps | episodes losing the branch | failed steps "
        "| Lipschitz violations | largest jump (dL mm) | side switches (flagged / not) "
        "| abs(FD - Scholz) max % (median) | warm ms median [IQR] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    notes = [f"mesh twin precompute (distance table, first solve): {precompute:.1f} s"]
    for name, shape in shapes.items():
        firsts = [timed_wrap(shape, O, I)[0] for O, I in cases]
        episodes, seconds = [], []
        for first in firsts:
            if isinstance(first, wrapsim.WrapResult) and first.status.ok and first.segments:
                for kind in MOTIONS:
                    results, secs = warm_motion(shape, first, kind, ELLIPSOID_STEPS, STEP)
                    episodes.append((kind, results))
                    seconds += secs
        lost = failed = lip = flagged = unflagged = 0
        jump = (0.0, 0.0)
        errors = []
        for kind, results in episodes:
            rs = [r for r in results if isinstance(r, wrapsim.WrapResult)]
            f = len(results) - len(rs) + sum(1 for r in rs[1:] if not r.status.ok)
            lv = lipschitz_violations(rs)
            failed += f
            lip += len(lv)
            lost += bool(f or lv)
            jump = max(jump, largest_jump(rs))
            for k in contact_jumps(rs, scale=2 * max(wrapsim.ELLIPSOID_RADII)):
                if rs[k + 1].events:
                    flagged += 1
                else:
                    unflagged += 1
            if len(rs) > 2:
                v = (np.asarray(rs[1].origin) - rs[0].origin) / DT
                errors += list(rate_errors(rs, DT, v) / SPEED * 100)
            if (f or lv) and len(notes) < 6:
                where = lv[0].step if lv else next(k for k, r in enumerate(results)
                                                   if not isinstance(r, wrapsim.WrapResult) or not r.status.ok)
                notes.append(f"{name}, {kind} motion from O={np.round(rs[0].origin, 4).tolist()}, "
                             f"I={np.round(rs[0].insertion, 4).tolist()}: branch lost at step {where}"
                             + (f" (dL {lv[0].dL * 1e3:+.1f} mm over {lv[0].bound * 1e3:.1f} mm)" if lv else
                                " (failed step)"))
        e = np.array(errors) if errors else np.zeros(1)
        lines.append(f"| {name} | {statuses(firsts)} | {len(episodes)} | {len(seconds)} | {lost} | {failed} | {lip} "
                     f"| {jump[0]:.2f} ({jump[1] * 1e3:.1f}) | {flagged} / {unflagged} "
                     f"| {e.max():.2f} ({np.median(e):.3f}) | {ms(seconds)} |")
    return "\n".join(lines + [""] + [f"- {x}" for x in notes])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a short run (20 cases per bone, 150 warm steps)")
    parser.add_argument("--no-record", action="store_true", help="print only; leave docs/results.md alone")
    parser.add_argument("--cases", type=int, help="cases per bone and kind (default 100; quick 10)")
    parser.add_argument("--warm-steps", type=int, help="warm steps per bone over the three motions (default 2001)")
    parser.add_argument("--ellipsoid-cases", type=int, help="ellipsoid cases (default 10; quick 3)")
    args = parser.parse_args()
    n_shell, n_muscle, warm_steps, n_ell = (10, 10, 150, 3) if args.quick else (100, 100, 2001, 10)
    if args.cases is not None:
        n_shell = n_muscle = args.cases
    warm_steps = args.warm_steps if args.warm_steps is not None else warm_steps
    n_ell = args.ellipsoid_cases if args.ellipsoid_cases is not None else n_ell
    for name, value in (("--cases", n_shell), ("--warm-steps", warm_steps), ("--ellipsoid-cases", n_ell)):
        if value < 1:
            parser.error(f"{name} must be at least 1; got {value}")
    t_start = time.perf_counter()
    surfaces = {name: wrapsim.load_surface(MESHES / f"{name}.vtp") for name in BONES}
    per_bone, per_bone_warm = {}, {}
    for k, (name, surface) in enumerate(surfaces.items()):
        per_bone[name] = cold(name, surface, n_shell, n_muscle, seed=9000 + k)
        print(f"{name}: cold done ({time.perf_counter() - t_start:.0f} s)", file=sys.stderr)
        per_bone_warm[name] = warm(surface, per_bone[name], warm_steps)
        print(f"{name}: warm done ({time.perf_counter() - t_start:.0f} s)", file=sys.stderr)
    sections = [cold_table(per_bone, surfaces), warm_table(per_bone_warm, surfaces), ellipsoid(n_ell)]
    wall = time.perf_counter() - t_start
    body = "\n\n".join([
        "## Taut cable on real bones: validity, shortness, continuity (issue 9)",
        f"Measured at {library_commit()}, judged by the independent checkers of tests/invariants "
        f"({n_shell} + {n_muscle} cases and {warm_steps} warm steps per bone, {n_ell} ellipsoid cases; "
        f"wall time {wall / 60:.1f} min).",
        *sections,
    ])
    if args.no_record:
        print(body)
    else:
        record("bench_taut", body)


if __name__ == "__main__":
    main()
