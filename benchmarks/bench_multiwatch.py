"""Warm motions over two bones at a joint keep the shortest path (1-Lipschitz length).

Scene (as tests/wrap/test_two_bones.py): the femur and the tibia as shipped, the
tibia 1 cm below the femur's condyles (``--scene below``), or the tibia turned
upside down 1 cm above the femoral head (``--scene above``: the reverse scene).
``--order`` gives the obstacles to the solver femur first or tibia first.

Cables: the cold-solvable knee cables of that test (endpoints 0.5-4 cm off
each bone, O-I crossing a bone); from each one's cold result an endpoint
(``--endpoint``) moves in a random direction in ``--step`` steps, each step
warm-started from the last ok result, until ``--steps`` steps or the moving
endpoint comes within 3 mm of a bone.  Every result is judged by the
independent checkers of tests/invariants (no solver code shared): failed
steps, invalid paths (``violations``), Lipschitz violations
(``lipschitz_violations``: |dL| > |dO| + |dI| + 2 % of the step + 1e-6 L) and
warm results above the Steiner allowance over both meshes
(``shortest_allowance``).

Run from the repository root::

    python benchmarks/bench_multiwatch.py [--no-record] [--seed N] [--scene below|above]
        [--order femur|tibia] [--endpoint origin|insertion] [--motions N] [--steps N] [--step M]
        [--no-bound]

The default (seed 5, below, femur first, origin, 24 motions of up to 12 steps of 5 mm) measured
on main at 61536db, before the watch ran over several meshes: 3 Lipschitz violations (-12.2,
-8.1, -6.1 mm in 5 mm steps) and 34 warm results over the Steiner allowance in 230 warm steps
(the session-3 closing note's one-off script, 2 violations in 271 steps, is not kept; with its
cables, test_two_bones' HARD ones and 20 of seed 5, this motion rule gives 2 in 284).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: the machine is shared

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "wrap"))

from _record import library_commit, record  # noqa: E402

import wrapsim  # noqa: E402
from invariants import SteinerBound, lipschitz_violations, shortest_allowance, violations  # noqa: E402
from knee_scene import knee_bones, knee_cables  # noqa: E402

CLEARANCE = 0.003  # a moving endpoint stops this close to a bone (m)


def motion(obstacles, first, direction, steps, step, endpoint):
    """Warm results from ``first`` with one endpoint moving along ``direction``; seconds per step."""
    results, seconds, warm = [first], [], first
    O, I = np.array(first.origin, float), np.array(first.insertion, float)
    for _ in range(steps):
        if endpoint == "origin":
            O = O + step * direction
            x = O
        else:
            I = I + step * direction
            x = I
        if min(s.signed_distance(x) for s in obstacles) < CLEARANCE:
            break
        t0 = time.perf_counter()
        r = wrapsim.wrap(obstacles, O, I, warm_start=warm)
        seconds.append(time.perf_counter() - t0)
        results.append(r)
        if r.status.ok:
            warm = r
    return results, seconds


def run(args) -> dict:
    femur, tibia = knee_bones(args.scene)
    obstacles = [femur, tibia] if args.order == "femur" else [tibia, femur]
    both = wrapsim.Surface(np.vstack([femur.vertices, tibia.vertices]),
                           np.vstack([femur.faces, tibia.faces + len(femur.vertices)]), name="both")
    bound = None if args.no_bound else SteinerBound(both)
    rng = np.random.default_rng(args.seed + 1000)
    out = {"cables": 0, "cold_failed": 0, "steps": 0, "failed": 0, "invalid": 0, "lipschitz": 0, "over": 0,
           "jumps": [], "seconds": [], "cold_seconds": []}
    for O, I in knee_cables(femur, tibia, args.motions, args.seed, args.scene, CLEARANCE):
        t0 = time.perf_counter()
        first = wrapsim.wrap(obstacles, O, I)
        out["cold_seconds"].append(time.perf_counter() - t0)
        out["cables"] += 1
        if not first.status.ok or not first.segments:
            out["cold_failed"] += int(not first.status.ok)
            continue
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        results, seconds = motion(obstacles, first, direction, args.steps, args.step, args.endpoint)
        out["seconds"] += seconds
        warm = results[1:]
        out["steps"] += len(warm)
        out["failed"] += sum(not r.status.ok for r in warm)
        out["invalid"] += sum(bool(violations(r, obstacles)) for r in warm if r.status.ok)
        jumps = lipschitz_violations(results)
        out["lipschitz"] += len(jumps)
        out["jumps"] += [(j.dL, j.bound) for j in jumps]
        if bound is not None:
            out["over"] += sum(r.length > shortest_allowance(r, bound(r.origin, r.insertion).length)
                               for r in warm if r.status.ok)
    return out


def ms(seconds) -> str:
    t = np.asarray(seconds) * 1e3
    if len(t) == 0:
        return "-"
    return f"{np.median(t):.1f} [{np.percentile(t, 25):.1f}, {np.percentile(t, 75):.1f}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--no-record", action="store_true", help="print only; leave docs/results.md alone")
    p.add_argument("--seed", type=int, default=5)
    p.add_argument("--scene", choices=("below", "above"), default="below")
    p.add_argument("--order", choices=("femur", "tibia"), default="femur")
    p.add_argument("--endpoint", choices=("origin", "insertion"), default="origin")
    p.add_argument("--motions", type=int, default=24)
    p.add_argument("--steps", type=int, default=12)
    p.add_argument("--step", type=float, default=0.005)
    p.add_argument("--no-bound", action="store_true", help="skip the Steiner allowance check (faster)")
    args = p.parse_args()
    out = run(args)
    jumps = ", ".join(f"{dL * 1e3:+.2f} mm in {b * 1e3:.1f} mm" for dL, b in out["jumps"]) or "none"
    over = "-" if args.no_bound else str(out["over"])
    body = (
        "## Warm motions over two bones (bench_multiwatch)\n\n"
        f"Scene {args.scene}, obstacles {args.order} first, seed {args.seed}; {out['cables']} cables "
        f"({out['cold_failed']} cold failed), the {args.endpoint} moving {args.step * 1e3:g} mm a step, "
        f"up to {args.steps} steps.  Library at {library_commit()}.\n\n"
        "| warm steps | failed | invalid | Lipschitz violations | over the Steiner allowance | warm ms | cold ms |\n"
        "|---|---|---|---|---|---|---|\n"
        f"| {out['steps']} | {out['failed']} | {out['invalid']} | {out['lipschitz']} | {over} | "
        f"{ms(out['seconds'])} | {ms(out['cold_seconds'])} |\n\n"
        f"Lipschitz violations: {jumps}.\n"
    )
    if args.no_record:
        print(body)
    else:
        record("bench_multiwatch", body)


if __name__ == "__main__":
    main()
