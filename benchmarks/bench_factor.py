"""Factorizations for the heat method's two SPD systems: SuperLU (wrapsim's former settings) against
the sparse Cholesky wrapsim uses now (CHOLMOD through cholespy), interleaved in one process.

Per unit sphere: factor time of ``M + t L`` (t = 2 h²), one right-hand-side solve, a 64-column
batch solve (the distance table's unit of work), and how far the distances of 20 random vertex
sources are apart when the whole heat method runs on one factorization or the other.

    python benchmarks/bench_factor.py [--quick] [--no-record]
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
import scipy.sparse as sp  # noqa: E402
from scipy.sparse.linalg import splu  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _record import library_commit, record  # noqa: E402

import wrapsim  # noqa: E402
from wrapsim.geometry.factor import cholesky  # noqa: E402
from wrapsim.geometry.heat import HeatSolver  # noqa: E402


#: CPU time of this process: the machine is shared, and both factorizations run on one thread.
clock = time.process_time


def superlu(A):
    """SuperLU as wrapsim used it before the Cholesky factor: minimum degree on A^T + A, no pivoting,
    relax=1, panel_size=1 (4x faster to factor than default supernodes on sphere-40962)."""
    return splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, relax=1, panel_size=1,
                options=dict(SymmetricMode=True))


FACTORS = {"SuperLU (MMD, relax=1, panel 1)": superlu, "Cholesky (cholespy)": cholesky}


def median_iqr(x, scale=1e3) -> str:
    x = np.asarray(x) * scale
    return f"{np.median(x):.3g} [{np.percentile(x, 25):.3g}, {np.percentile(x, 75):.3g}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--no-record", action="store_true")
    args = parser.parse_args()
    start = time.perf_counter()
    reps = 3 if args.quick else 7
    lines = ["## Factorizations for the heat method (benchmarks/bench_factor.py)", "",
             f"wrapsim {wrapsim.__version__} at {library_commit()}; BLAS threads pinned to "
             f"{os.environ['OPENBLAS_NUM_THREADS']}.  Times in ms, median [IQR] of {reps} (factor) and "
             f"{5 * reps} (solves), the two factorizations taking turns.  *max |Δd|* = the largest difference "
             "between the distances of 20 random vertex sources computed by the whole heat method on either "
             "factorization, relative to the largest distance (issue 10: the same to ~1e-12).", "",
             "| mesh | factorization | factor ms | 1 rhs solve ms | 64 rhs solve ms | solve ratio (1 rhs) | max abs Δd / max d |",
             "|---|---|---|---|---|---|---|"]
    for name in ("sphere-2562", "sphere-10242", "sphere-40962"):
        s = wrapsim.load_surface(name)
        h = s.heat
        A = sp.diags(h.M) + h.t * h.L
        n = s.n_vertices
        b = np.zeros(n)
        b[0] = 1.0
        B = np.zeros((n, 64))
        B[np.arange(64), np.arange(64)] = 1.0
        made = {k: f(A) for k, f in FACTORS.items()}
        t = {k: {"factor": [], "one": [], "batch": []} for k in FACTORS}
        for r in range(reps):
            for k in (list(FACTORS) if r % 2 == 0 else list(FACTORS)[::-1]):
                t0 = clock()
                FACTORS[k](A)
                t[k]["factor"].append(clock() - t0)
                for _ in range(5):
                    t0 = clock()
                    made[k].solve(b)
                    t[k]["one"].append(clock() - t0)
                t0 = clock()
                made[k].solve(B)
                t[k]["batch"].append(clock() - t0)
        sources = np.random.default_rng(0).choice(n, 5 if args.quick else 20, replace=False)
        lu = HeatSolver(s.vertices, s.faces, factor=superlu)
        diff = max(float(np.abs(h.distance(h.vertex_source(int(i))) - lu.distance(lu.vertex_source(int(i)))).max()
                         / lu.distance(lu.vertex_source(int(i))).max()) for i in sources)
        ref = np.median(t[list(FACTORS)[0]]["one"])
        for k in FACTORS:
            ratio = np.median(t[k]["one"]) / ref
            lines.append(f"| {name} | {k} | {median_iqr(t[k]['factor'])} | {median_iqr(t[k]['one'])} "
                         f"| {median_iqr(t[k]['batch'])} | {ratio:.2f} | {diff:.1e} |")
        print(lines[-2], lines[-1], sep="\n", flush=True)
    lines += ["", f"Times are CPU time of the process (`time.process_time`); load average {os.getloadavg()[0]:.1f} "
              f"at the end; total run {time.perf_counter() - start:.0f} s wall" + (" (--quick)" if args.quick else "") + "."]
    body = "\n".join(lines)
    if args.no_record:
        print(body)
    else:
        record("bench_factor", body)


if __name__ == "__main__":
    main()
