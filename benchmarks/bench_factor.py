"""Factorizations for the heat method's SPD systems: SuperLU (wrapsim's first settings), CHOLMOD
through cholespy (wrapsim's second, when cholespy is installed: no longer a dependency) and
wrapsim's own supernodal Cholesky (wrapsim.geometry.factor), interleaved in one process.

Per unit sphere: the analysis (ordering and symbolic factorization, done once per sparsity pattern
and shared by every matrix of the heat method: wrapsim only), the factor time of ``M + t L``
(t = 2 h²; for wrapsim the numeric factorization on the shared analysis, for the others everything
they do), one right-hand-side solve, a 64-column batch solve (the distance table's unit of work),
the non-zeros of L, and how far the distances of 20 random vertex sources are apart when the whole
heat method runs on one factorization or on SuperLU.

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
from wrapsim.geometry.factor import CholeskyAnalysis, CholeskyFactor  # noqa: E402
from wrapsim.geometry.heat import HeatSolver  # noqa: E402

try:  # the former factorization, as a peer
    import cholespy
except ImportError:  # pragma: no cover
    cholespy = None

#: CPU time of this process: the machine is shared, and every factorization runs on one thread.
clock = time.process_time


def superlu(A):
    """SuperLU as wrapsim used it before the Cholesky factor: minimum degree on A^T + A, no pivoting,
    relax=1, panel_size=1 (4x faster to factor than default supernodes on sphere-40962)."""
    return splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, relax=1, panel_size=1,
                options=dict(SymmetricMode=True))


class Cholmod:
    """CHOLMOD through cholespy (its own nested dissection + CAMD ordering on every factorization)."""

    def __init__(self, A):
        C = sp.csc_matrix(A)
        self.n = C.shape[0]
        self._arrays = (C.indptr.astype(np.int32), C.indices.astype(np.int32), np.array(C.data))  # kept alive
        self._solver = cholespy.CholeskySolverD(self.n, *self._arrays, cholespy.MatrixType.CSC)

    def solve(self, b):
        b = np.ascontiguousarray(b, dtype=np.float64)
        x = np.empty_like(b)
        self._solver.solve(b, x)
        return x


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
    peers = "SuperLU" + (", CHOLMOD (cholespy " + _version("cholespy") + ")" if cholespy else "")
    lines = ["## Factorizations for the heat method (benchmarks/bench_factor.py)", "",
             f"wrapsim {wrapsim.__version__} at {library_commit()} against {peers}; BLAS threads pinned to "
             f"{os.environ['OPENBLAS_NUM_THREADS']}.  Times in ms, median [IQR] of {reps} (analysis, factor) and "
             f"{5 * reps} (solves), the factorizations taking turns.  *analysis* = wrapsim's ordering and symbolic "
             "factorization, once per sparsity pattern and shared by the heat method's matrices (the others "
             "order inside every factorization); *factor* = wrapsim's numeric factorization on it, everything for "
             "the others.  A heat-method build factors two matrices: wrapsim's cost is analysis + 2 factor.  "
             "*nnz L* = non-zeros of L with the diagonal (wrapsim's relaxed supernodes store the second figure).  "
             "*max |Δd|* = the largest difference between the distances of 20 random vertex sources computed by "
             "the whole heat method on this factorization and on SuperLU, relative to the largest distance "
             "(issue 10: the same to ~1e-12).", "",
             "| mesh | factorization | analysis ms | factor ms | 1 rhs solve ms | 64 rhs solve ms "
             "| solve ratio to SuperLU (1 rhs) | nnz L | max abs Δd / max d |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name in ("sphere-2562", "sphere-10242", "sphere-40962"):
        s = wrapsim.load_surface(name)
        h = s.heat
        A = (sp.diags(h.M) + h.t * h.L).tocsr()
        n = s.n_vertices
        analysis = CholeskyAnalysis(A)
        factors = {"SuperLU (MMD, relax=1, panel 1)": superlu}
        if cholespy is not None:
            factors["CHOLMOD (cholespy)"] = Cholmod
        factors["wrapsim supernodal (nested dissection)"] = lambda M, a=analysis: CholeskyFactor(M, a)
        b = np.zeros(n)
        b[0] = 1.0
        B = np.zeros((n, 64))
        B[np.arange(64), np.arange(64)] = 1.0
        made = {k: f(A) for k, f in factors.items()}
        t = {k: {"analysis": [], "factor": [], "one": [], "batch": []} for k in factors}
        for r in range(reps):
            keys = list(factors)
            for k in keys[r % len(keys):] + keys[:r % len(keys)]:
                if k.startswith("wrapsim"):
                    t0 = clock()
                    CholeskyAnalysis(A)
                    t[k]["analysis"].append(clock() - t0)
                t0 = clock()
                factors[k](A)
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
        reference = [lu.distance(lu.vertex_source(int(i))) for i in sources]
        solvers = {"SuperLU (MMD, relax=1, panel 1)": lu, "wrapsim supernodal (nested dissection)": h}
        if cholespy is not None:
            solvers["CHOLMOD (cholespy)"] = HeatSolver(s.vertices, s.faces, factor=Cholmod)
        nnz = {"SuperLU (MMD, relax=1, panel 1)": f"{made['SuperLU (MMD, relax=1, panel 1)'].L.nnz:,}",
               "CHOLMOD (cholespy)": "-",
               "wrapsim supernodal (nested dissection)": f"{analysis.nnz:,} ({analysis.stored:,})"}
        ref = np.median(t["SuperLU (MMD, relax=1, panel 1)"]["one"])
        for k in factors:
            solver = solvers[k]
            diff = max(float(np.abs(solver.distance(solver.vertex_source(int(i))) - d).max() / d.max())
                       for i, d in zip(sources, reference))
            ana = median_iqr(t[k]["analysis"]) if t[k]["analysis"] else "-"
            lines.append(f"| {name} | {k} | {ana} | {median_iqr(t[k]['factor'])} | {median_iqr(t[k]['one'])} "
                         f"| {median_iqr(t[k]['batch'])} | {np.median(t[k]['one']) / ref:.2f} | {nnz[k]} "
                         f"| {diff:.1e} |")
            print(lines[-1], flush=True)
    lines += ["", f"Times are CPU time of the process (`time.process_time`); load average {os.getloadavg()[0]:.1f} "
              f"at the end; total run {time.perf_counter() - start:.0f} s wall" + (" (--quick)" if args.quick else "") + "."]
    body = "\n".join(lines)
    if args.no_record:
        print(body)
    else:
        record("bench_factor", body)


def _version(package: str) -> str:
    from importlib.metadata import version
    return version(package)


if __name__ == "__main__":
    main()
