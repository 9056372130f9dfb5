"""SuperLU settings for the heat method's two SPD systems: ordering and supernodes.

Factor and single right-hand-side solve times of ``M + t L`` on the unit
spheres for SuperLU's default options and for the ones wrapsim uses
(minimum degree on A^T + A, ``relax=1``, ``panel_size=1``), median of 7.

    python benchmarks/bench_factor.py
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from _record import record
from scipy.sparse.linalg import splu

import wrapsim

SETTINGS = {
    "SuperLU defaults (COLAMD)": dict(),
    "MMD(A^T+A), symmetric mode": dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                       options=dict(SymmetricMode=True)),
    "MMD(A^T+A), symmetric, relax=1, panel_size=1 (wrapsim)": dict(
        permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True), relax=1, panel_size=1),
}


def median_time(f, repeats=7):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    lines = ["## SuperLU settings for the heat method (issue 2)", "",
             "Median of 7 factorizations and single right-hand-side solves of `M + t L`, t = 2 h².", "",
             "| mesh | settings | factor (s) | solve (ms) | nnz(L+U) |", "|---|---|---|---|---|"]
    for name in ("sphere-2562", "sphere-10242", "sphere-40962"):
        s = wrapsim.load_surface(name)
        A = sp.csc_matrix(sp.diags(s.heat.M) + s.heat.t * s.heat.L)
        b = np.zeros(s.n_vertices)
        b[0] = 1.0
        for label, kw in SETTINGS.items():
            lu = splu(A, **kw)
            factor = median_time(lambda: splu(A, **kw), repeats=3)
            solve = median_time(lambda: lu.solve(b))
            lines.append(f"| {name} | {label} | {factor:.3f} | {solve * 1e3:.2f} | {lu.L.nnz + lu.U.nnz} |")
    record("bench_factor", "\n".join(lines))


if __name__ == "__main__":
    main()
