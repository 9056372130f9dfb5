"""Command line of wrapsim: parses arguments and calls the library, nothing more."""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def _demo(args: argparse.Namespace) -> int:
    import wrapsim

    surface = wrapsim.load_surface(args.surface)
    start = time.perf_counter()
    surface.heat
    build = time.perf_counter() - start
    start = time.perf_counter()
    d = surface.distance(0)
    query = time.perf_counter() - start
    print(f"{surface.name}: {surface.n_vertices} vertices, {surface.n_faces} faces, "
          f"mean edge {surface.mean_edge_length:.4g} m, area {surface.area:.4g} m^2")
    print(f"heat method: build {build * 1e3:.1f} ms, one distance field {query * 1e3:.2f} ms")
    print(f"distance from vertex 0: max {d.max():.4f} m, mean {d.mean():.4f} m, "
          f"all finite: {bool(np.all(np.isfinite(d)))}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="wrapsim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="load a surface and print distance-field figures")
    demo.add_argument("--surface", default="ellipsoid", help="built-in name or mesh file (default: ellipsoid)")
    demo.set_defaults(run=_demo)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
