"""Global stage and exact polyhedral geodesics: timings and accuracy on the shipped bones.

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=. python benchmarks/bench_global.py [--cases N]

All times are CPU times (time.process_time) of one thread: the machine these figures come from is
shared.  Prints, per surface: the visibility-graph precompute time; per cold query (muscle-like
endpoints 0.5-4 cm off the bone, and grazing cables) the median and IQR of the query time,
the number of candidates and contacts, the excess of the best candidate over |O-I| for grazing
cables, before and after it is pulled taut along its edges (``polish``) and the polish time; and for the strip geodesics the time per query and the agreement with potpourri3d's
EdgeFlipGeodesicSolver (both timed in the same loop).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import wrapsim
from wrapsim.geometry.strip_geodesic import StripGeodesicSolver
from wrapsim.wrap.global_stage import cable_candidates, polish, visibility_graph

MESHES = Path(__file__).resolve().parents[1] / "tests" / "data" / "meshes"
BONES = ["femur_r", "pelvis_rv", "humerus_rv", "tibia_r"]


def stats(x):
    x = np.asarray(x)
    q1, q2, q3 = np.percentile(x, [25, 50, 75])
    return f"{q2:.3g} [IQR {q1:.3g}-{q3:.3g}]"


def muscle_endpoints(s, rng):
    f = rng.integers(0, s.n_faces, 2)
    b = rng.dirichlet(np.ones(3), 2)
    x = np.einsum("ij,ijk->ik", b, s.vertices[s.faces[f]])
    return x + rng.uniform(0.005, 0.04, (2, 1)) * s.face_normals[f]


def grazing_endpoints(s, rng, dip):
    """A segment 10 cm long, tangent to the bone at a random point, lowered by `dip` m."""
    while True:
        f = int(rng.integers(0, s.n_faces))
        x = rng.dirichlet(np.ones(3)) @ s.vertices[s.faces[f]]
        n = s.face_normals[f]
        t = np.cross(n, rng.normal(size=3))
        t /= np.linalg.norm(t)
        O, I = x - dip * n - 0.05 * t, x - dip * n + 0.05 * t
        if s.signed_distance(O) > 1e-3 and s.signed_distance(I) > 1e-3:
            return O, I


def contact_length(c):
    pts = c.points
    # on-surface moves are the graph moves between consecutive contact nodes; approximate by the
    # polyline length minus the two free ends and the bridges: sum over runs is not stored, so use
    # total minus straight free pieces from O and to I
    return float(np.linalg.norm(np.diff(pts[1:-1], axis=0), axis=1).sum())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=50)
    ap.add_argument("--ellipsoid", action="store_true")
    ap.add_argument("--no-geodesic", action="store_true")
    args = ap.parse_args()
    import potpourri3d as pp

    # compile the kernels outside the timings
    warm = wrapsim.load_surface("sphere-162")
    cable_candidates(visibility_graph(warm.vertices, warm.faces), [2.0, 0, 0], [-2.0, 0.1, 0])
    StripGeodesicSolver(warm.vertices, warm.faces).shortest((0, [1, 0, 0]), (100, [0, 1, 0]))

    for name in BONES + (["ellipsoid"] if args.ellipsoid else []):
        s = wrapsim.load_surface(MESHES / f"{name}.vtp" if name != "ellipsoid" else name)
        t0 = time.process_time()
        g = visibility_graph(s.vertices, s.faces)
        pre = time.process_time() - t0
        rng = np.random.default_rng(1)
        times, ncand, ncont = [], [], []
        while len(times) < args.cases:
            O, I = muscle_endpoints(s, rng)
            if s.signed_distance(O) <= 0 or s.signed_distance(I) <= 0:
                continue
            t0 = time.process_time()
            cands = cable_candidates(g, O, I)
            times.append(time.process_time() - t0)
            ncand.append(len(cands))
            ncont.append(len(cands[0].contacts) if cands else -1)
        gtimes, excess, glen, ptimes, pexcess = [], [], [], [], []
        for _ in range(args.cases // 2):
            O, I = grazing_endpoints(s, rng, 0.1 * s.mean_edge_length)
            t0 = time.process_time()
            cands = cable_candidates(g, O, I)
            gtimes.append(time.process_time() - t0)
            excess.append(cands[0].length / np.linalg.norm(O - I) - 1)
            glen.append(contact_length(cands[0]))
            t0 = time.process_time()
            taut = polish(g, O, I, cands[0])
            ptimes.append(time.process_time() - t0)
            pexcess.append(taut.length / np.linalg.norm(O - I) - 1)
        print(f"{name}: {g.n_nodes} nodes, {len(g.rows)} moves, {len(g.bridges)} bridges, precompute {pre * 1e3:.0f} ms")
        print(f"  muscle-like cold queries: {stats(np.array(times) * 1e3)} ms; candidates {np.bincount(ncand).tolist()}; "
              f"contacts of the best {np.bincount(np.array(ncont) + 1).tolist()} (index = count + 1)")
        print(f"  grazing (dip 0.1 h): {stats(np.array(gtimes) * 1e3)} ms; excess over |O-I| {stats(np.array(excess) * 100)} %; "
              f"contact run {stats(np.array(glen) * 1e3)} mm, max {max(glen) * 1e3:.1f} mm")
        print(f"  polished (pulled taut along its edges): {stats(np.array(ptimes) * 1e3)} ms; excess over |O-I| "
              f"{stats(np.array(pexcess) * 100)} %, max {max(pexcess) * 100:.3f} % (graph path: max "
              f"{max(excess) * 100:.3f} %)")
        if name == "ellipsoid" or args.no_geodesic:
            continue
        sol = StripGeodesicSolver(s.vertices, s.faces, s.face_adjacency)
        flip = pp.EdgeFlipGeodesicSolver(s.vertices, s.faces)
        V, F = s.vertices, s.faces
        ours, peer, rel, lens, guided = [], [], [], [], []
        while len(ours) < args.cases:
            a, b = (int(x) for x in rng.integers(0, len(V), 2))
            if a == b or np.linalg.norm(V[a] - V[b]) > 0.06:
                continue
            fa = int(np.flatnonzero((F == a).any(1))[0])
            fb = int(np.flatnonzero((F == b).any(1))[0])
            t0 = time.process_time()
            path = flip.find_geodesic_path(a, b)
            peer.append(time.process_time() - t0)
            src, dst = (fa, (F[fa] == a).astype(float)), (fb, (F[fb] == b).astype(float))
            t0 = time.process_time()
            r = sol.shortest(src, dst)
            ours.append(time.process_time() - t0)
            t0 = time.process_time()
            sol.shortest(src, dst, guide=r.strip)
            guided.append(time.process_time() - t0)
            L = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
            rel.append(r.length / L - 1)
            lens.append(L)
        rel = np.array(rel)
        print(f"  strip geodesic (vertex pairs <= 6 cm, median {np.median(lens) * 100:.1f} cm): "
              f"cold {stats(np.array(ours) * 1e6)} us, guided by its own strip {stats(np.array(guided) * 1e6)} us, "
              f"edge-flip {stats(np.array(peer) * 1e6)} us (ratio cold/edge-flip {np.median(np.array(ours) / np.maximum(peer, 1e-9)):.1f}); "
              f"|rel| <= 1 %: {np.mean(np.abs(rel) <= 0.01) * 100:.0f} %, shorter than edge-flip by > 1 %: "
              f"{np.mean(rel < -0.01) * 100:.0f} %, longer by > 1 %: {np.mean(rel > 0.01) * 100:.0f} % (max {rel.max() * 100:.1f} %)")


if __name__ == "__main__":
    main()
