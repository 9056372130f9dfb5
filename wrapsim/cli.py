"""Command line of wrapsim: parses arguments and calls the library, nothing more.

    wrapsim study      the continuity study (the main job)
    wrapsim analyze    continuity figures of MCAP logs
    wrapsim plot       length and rate over time of MCAP logs (PNG)
    wrapsim replay     re-run a log's actions and compare lengths
    wrapsim demo       distance-field figures of a surface
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .errors import WrapsimError


class Progress:
    """Progress on stderr: a bar redrawn in place on a terminal, else one line per tenth of the work."""

    def __init__(self, label: str, width: int = 30, stream=None):
        self.label, self.width, self.start = label, width, time.perf_counter()
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())
        self._last_tenth = -1

    def __call__(self, done: int, total: int) -> None:
        elapsed = time.perf_counter() - self.start
        total = max(total, 1)
        if self.tty:
            filled = int(self.width * done / total)
            self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {done}/{total} "
                              f"{elapsed:5.1f}s")
            if done >= total:
                self.stream.write("\n")
        else:
            tenth = (10 * done) // total
            if tenth == self._last_tenth and done < total:
                return
            self._last_tenth = tenth
            self.stream.write(f"{self.label}: {done}/{total} ({100 * done // total}%) {elapsed:.1f}s\n")
        self.stream.flush()


def _study(args: argparse.Namespace) -> int:
    from .analysis.study import run_study  # lazy: each command loads only what it runs
    from .analysis.table import format_table

    rows, png = run_study(args.surface, args.motions, args.steps, args.speed, args.out, args.seed, args.methods,
                          progress=Progress("study"))
    print(format_table(rows))
    for r in rows:
        print(f"log: {r.log}")
    print(f"figure: {png}" if png else "figure: not written (pip install 'wrapsim[plot]')")
    return 0


def _analyze(args: argparse.Namespace) -> int:
    from .analysis.continuity import log_continuity  # lazy: each command loads only what it runs
    from .logs import read_log

    results, logs = {}, []
    progress = Progress("analyze")
    for k, path in enumerate(args.logs):
        log = read_log(path)
        logs.append(log)
        results[str(path)] = log_continuity(log).as_dict()
        progress(k + 1, len(args.logs))
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for path, figures in results.items():
            print(path)
            for key, value in figures.items():
                print(f"  {key:24s} {value if value is None else f'{value:.6g}'}")
    if args.png:
        from .analysis.figure import continuity_figure  # lazy: each command loads only what it runs

        print(f"figure: {continuity_figure(logs, args.png)}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _plot(args: argparse.Namespace) -> int:
    from .analysis.figure import continuity_figure  # lazy: each command loads only what it runs
    from .errors import LogError
    from .logs import read_log

    logs = []
    for path in args.logs:
        log = read_log(path)
        if len(log) == 0:
            raise LogError(f"{path}: the log holds no step (it was cut before its first /wrap/state message)")
        logs.append(log)
    out = Path(args.out) if args.out else Path(args.logs[0]).with_suffix(".png")
    print(f"figure: {continuity_figure(logs, out)}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from .analysis.replay import replay  # lazy: each command loads only what it runs

    surface = None
    if args.surface:
        from .mesh import load_surface  # lazy: each command loads only what it runs

        surface = load_surface(args.surface)
    report = replay(args.log, surface)
    print(report)
    return 0 if report.exact else 1


def _demo(args: argparse.Namespace) -> int:
    from .mesh import load_surface  # lazy: each command loads only what it runs

    surface = load_surface(args.surface)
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


def parser() -> argparse.ArgumentParser:
    from .analysis.study import METHODS, MOTIONS  # lazy: each command loads only what it runs

    top = argparse.ArgumentParser(prog="wrapsim", description="Muscle wrapping on bone meshes.")
    sub = top.add_subparsers(dest="command", required=True)

    p = sub.add_parser("study", help="continuity study: the paper's three motions, MCAP logs, table and figure",
                       description="Run the paper's continuity study (tangent, normal and bitangent motion of "
                                   "the origin, 50 steps of 0.02 s) with the paper's and wrapsim's length "
                                   "interpolation; write one MCAP log per episode and a Figure-6-style PNG.")
    p.add_argument("--surface", default="ellipsoid", help="built-in name or mesh file (default: ellipsoid)")
    p.add_argument("--motions", nargs="+", default=list(MOTIONS), choices=MOTIONS, help="motions to run")
    p.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS),
                   help="paper: linear length interpolation; wrapsim: gradient-corrected (default: both)")
    p.add_argument("--steps", type=int, default=50, help="steps per episode (default: 50)")
    p.add_argument("--speed", type=float, default=0.5, help="endpoint speed in m/s (default: 0.5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the start (default: 0)")
    p.add_argument("--out", default="logs", help="output folder for logs and figure (default: logs)")
    p.set_defaults(run=_study)

    p = sub.add_parser("analyze", help="continuity figures of MCAP logs",
                       description="Continuity metrics per log: FD rate against the Scholz and reference rates "
                                   "(max, RMS, relative to the endpoint speed), the largest step-to-step rate "
                                   "jump and the length error against the reference.")
    p.add_argument("logs", nargs="+", help="MCAP log files")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--png", help="also write a Figure-6-style PNG here")
    p.set_defaults(run=_analyze)

    p = sub.add_parser("plot", help="length and rate over time of MCAP logs (PNG)",
                       description="One column per log: the mesh and reference lengths over time, and the "
                                   "finite-difference, Scholz and reference rates; titles name the surface, "
                                   "motion and method.  Needs matplotlib (pip install 'wrapsim[plot]').")
    p.add_argument("logs", nargs="+", help="MCAP log files")
    p.add_argument("--out", help="PNG to write (default: the first log's name with .png)")
    p.set_defaults(run=_plot)

    p = sub.add_parser("replay", help="re-run a log's recorded actions and compare lengths",
                       description="Rebuild the environment from a log's metadata, apply its recorded actions "
                                   "and report whether the lengths match the log exactly (exit code 1 if not).")
    p.add_argument("log", help="MCAP log file")
    p.add_argument("--surface", help="mesh file, when the log was made from a Surface object")
    p.set_defaults(run=_replay)

    p = sub.add_parser("demo", help="distance-field figures of a surface",
                       description="Load a surface, build the heat method and print distance-field figures.")
    p.add_argument("--surface", default="ellipsoid", help="built-in name or mesh file (default: ellipsoid)")
    p.set_defaults(run=_demo)
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except (WrapsimError, OSError) as err:
        print(f"wrapsim {args.command}: error: {err}", file=sys.stderr)
        return 2
    except ImportError as err:  # an optional extra that is not installed
        print(f"wrapsim {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
