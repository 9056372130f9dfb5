"""Many cables at once: 238 cables on one 2562-vertex ellipsoid, warm, against OpenSim 4.6.

The scene (issue 10, item 2: the 238 muscle elements of a lumbar spine model
on one surface): the builtin ``ellipsoid`` mesh (``sphere-2562`` scaled to
radii 1, 0.75, 0.5 m) fixed on the ground; 238 cables with endpoints drawn by
:func:`wrapsim.wrap.cases.random_cases` in the shell 1.1-1.6 bounding radii
(muscle-like: close to the bone, every segment O-I crossing it).  The
origins are fixed; the insertions ride on a "bone" turning about the z axis
through the centre, ``theta(t) = THETA sin(2 pi t / PERIOD)`` (a joint
flexing, insertions moving at up to ~0.6 m/s), sampled every 0.02 s.

Per step (all 238 cables), interleaved in one loop so the shared machine's
load hits all three alike:

- *OpenSim*: one model, 238 ``Scholz2015GeometryPath`` s over one
  ``ContactEllipsoid`` of the same radii, origins on the ground, insertions
  on a body on a ``PinJoint`` about z; set q = theta, u = theta', realize
  velocity, read every path's length and lengthening speed.  Each path's
  contact hint is the mesh's cold solution's entry point (so all three solve
  the same side).
- *wrapsim mesh*: ``wrap_many(surface, origins, insertions_k,
  warm_start=previous)`` and ``batch.rates(None, v_insertions)``.
- *wrapsim analytic*: the same on :class:`wrapsim.Ellipsoid` of those radii
  (per-cable hints as for OpenSim).

Reported: CPU time (this thread's, ``time.thread_time``, for OpenSim and
wrapsim alike: on the shared machine wall time mostly measures the other
processes) per 0.02 s step for all cables and per cable-step, median
[IQR] over the warm steps; the ratio wrapsim / OpenSim per step, median
[IQR]; the batch layer's own time (the step minus the per-cable solver
times in ``diagnostics["seconds"]``), statuses, and the agreement of the
lengths.  Issue 10's target: mesh ≤ 1.5x OpenSim per cable-step, about 10 ms
per 0.02 s step for the 238 cables.

Run from the repository root (BLAS pinned to one thread)::

    python benchmarks/bench_many.py [--steps K] [--cables N] [--no-record]
"""

from __future__ import annotations

import os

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

import wrapsim  # noqa: E402
from wrapsim.wrap.cache import model_of  # noqa: E402
from wrapsim.wrap.cases import random_cases  # noqa: E402

DT = 0.02
THETA = 0.1  # rad, amplitude of the joint angle
PERIOD = 1.0  # s
SHELL = (1.1, 1.6)
SEED = 238


#: Per-step times are this thread's CPU time, for OpenSim and wrapsim alike (module docstring).
clock = time.thread_time

def joint(t: float) -> tuple[np.ndarray, float, float]:
    """Rotation about z at time t, the angle and its rate."""
    w = 2.0 * np.pi / PERIOD
    theta, rate = THETA * np.sin(w * t), THETA * w * np.cos(w * t)
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), theta, rate


def insertions_at(I0: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Insertions and their velocities at time t (rotation about z through the origin), angle, rate."""
    R, theta, rate = joint(t)
    I = I0 @ R.T
    V = rate * np.stack([-I[:, 1], I[:, 0], np.zeros(len(I))], axis=1)  # omega z x r
    return I, V, theta, rate


class OpenSimCables:
    """238 Scholz2015GeometryPaths from ground points over one ContactEllipsoid to points on a pin-jointed body."""

    def __init__(self, radii, origins, insertions, hints):
        import opensim as osim  # only the benchmark needs OpenSim

        model = osim.Model()
        ground = model.getGround()
        body = osim.Body("bone", 1.0, osim.Vec3(0), osim.Inertia(1))
        model.addBody(body)
        pin = osim.PinJoint("knee", ground, osim.Vec3(0), osim.Vec3(0), body, osim.Vec3(0), osim.Vec3(0))
        model.addJoint(pin)
        geom = osim.ContactEllipsoid(osim.Vec3(*map(float, radii)), osim.Vec3(0), osim.Vec3(0), ground, "bone")
        model.addContactGeometry(geom)
        self.paths = []
        for k, (o, i, h) in enumerate(zip(origins, insertions, hints)):
            path = osim.Scholz2015GeometryPath()
            path.setName(f"cable{k}")
            model.addComponent(path)
            path.appendPathPoint(ground, osim.Vec3(*map(float, o)))
            path.appendObstacle(geom, osim.Vec3(*map(float, h)))
            path.appendPathPoint(body, osim.Vec3(*map(float, i)))
            self.paths.append(path)
        self.state = model.initSystem()
        self.model = model

    def evaluate(self, theta: float, rate: float) -> tuple[np.ndarray, np.ndarray]:
        """Every path's length and lengthening speed at joint angle theta turning at rate."""
        self.state.updQ().set(0, float(theta))
        self.state.updU().set(0, float(rate))
        self.model.realizeVelocity(self.state)
        s = self.state
        return (np.array([p.getLength(s) for p in self.paths]),
                np.array([p.getLengtheningSpeed(s) for p in self.paths]))


def opensim_single(repeats: int = 3) -> np.ndarray:
    """OpenSim's per-evaluation times on bench_analytic's ellipsoid scene (one path, 50 warm steps)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "analytic"))
    from opensim_scene import OpenSimScene, cases  # the benchmark's shared scene (needs OpenSim)

    case = next(c for c in cases() if c.name == "ellipsoid")
    out = []
    for _ in range(repeats):
        scene = OpenSimScene(case)
        scene.evaluate(case.origin, case.velocity)  # its cold solve, untimed
        for k in range(case.steps):
            t0 = clock()
            scene.evaluate(case.origin_at(k), case.velocity)
            out.append(clock() - t0)
    return np.asarray(out)


def iqr(x) -> tuple[float, float]:
    return float(np.percentile(x, 25)), float(np.percentile(x, 75))


def cell(x, scale=1.0, digits=2) -> str:
    x = np.asarray(x) * scale
    lo, hi = iqr(x)
    return f"{np.median(x):.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def statuses(counter: Counter) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(counter.items(), key=lambda kv: -kv[1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=50, help="warm steps of 0.02 s (default 50: one period)")
    parser.add_argument("--cables", type=int, default=238, help="number of cables (default 238)")
    parser.add_argument("--no-record", action="store_true", help="print only; leave docs/results.md alone")
    args = parser.parse_args()
    n, steps = args.cables, args.steps
    t_start = time.perf_counter()

    surface = wrapsim.load_surface("ellipsoid")
    t0 = time.perf_counter()
    surface.distance_table
    model_of(surface)
    surface.locator
    t_precompute = time.perf_counter() - t0
    shape = wrapsim.Ellipsoid(wrapsim.ELLIPSOID_RADII)
    cases = random_cases(surface, n, np.random.default_rng(SEED), inner=SHELL[0], outer=SHELL[1])
    O = np.array([c[0] for c in cases])
    I0 = np.array([c[1] for c in cases])

    # cold starts (untimed in the table; the mesh's gives every cable's side)
    t0 = time.perf_counter()
    mesh = wrapsim.wrap_many(surface, O, I0)
    t_cold_mesh = time.perf_counter() - t0
    # a cable the mesh did not solve cold: the surface point closest to its midpoint (off the line O-I)
    hints = np.array([r.entry.xyz if r.in_contact else surface.closest_point(0.5 * (o + i)).xyz
                      for r, o, i in zip(mesh, O, I0)])
    t0 = time.perf_counter()
    analytic = wrapsim.wrap_many(shape, O, I0, hint=hints)
    t_cold_analytic = time.perf_counter() - t0
    # one untimed warm step in place for each (loads every warm-path kernel before the clock runs)
    mesh = wrapsim.wrap_many(surface, O, I0, warm_start=mesh)
    analytic = wrapsim.wrap_many(shape, O, I0, warm_start=analytic)
    previous_loop, same_loop = list(analytic), True
    t0 = time.perf_counter()
    opensim = OpenSimCables(wrapsim.ELLIPSOID_RADII, O, I0, hints)
    opensim.evaluate(0.0, joint(0.0)[2])  # its cold solve
    t_cold_opensim = time.perf_counter() - t0

    t_os, t_mesh, t_an, t_loop = [], [], [], []
    t_ok, t_failed = [], []  # per-cable solver seconds of the mesh's ok and failed cable-steps
    mesh_status, an_status = Counter(), Counter()
    cold_fallbacks = 0
    handed = 0  # mesh cable-steps the compiled warm step handed to the Python path
    dev_mesh, dev_an, dev_rate = [], [], []
    for k in range(1, steps + 1):
        I, V, theta, rate = insertions_at(I0, k * DT)
        t0 = clock()
        os_len, os_speed = opensim.evaluate(theta, rate)
        t_os.append(clock() - t0)

        t0 = clock()
        mesh = wrapsim.wrap_many(surface, O, I, warm_start=mesh)
        mesh_rates = mesh.rates(None, V)
        t_mesh.append(clock() - t0)
        handed += sum("compiled_step" in r.diagnostics for r in mesh)
        for r in mesh:
            (t_ok if r.status.ok else t_failed).append(r.diagnostics["seconds"])

        def batch_step():
            t0 = clock()
            out = wrapsim.wrap_many(shape, O, I, warm_start=analytic)
            rates = out.rates(None, V)
            t_an.append(clock() - t0)
            return out, rates

        def loop_step():  # the same cables as a plain loop over wrapsim.wrap (what the batch layer adds)
            t0 = clock()
            out = [wrapsim.wrap(shape, O[j], I[j], warm_start=previous_loop[j]) for j in range(n)]
            rates = [r.rate((0.0, 0.0, 0.0), V[j]) for j, r in enumerate(out)]
            t_loop.append(clock() - t0)
            return out, rates

        if k % 2:  # alternate which runs first: the first one meets caches the mesh batch has cooled
            (analytic, an_rates), (loop, loop_rates) = batch_step(), loop_step()
        else:
            (loop, loop_rates), (analytic, an_rates) = loop_step(), batch_step()
        previous_loop = loop
        same_loop &= bool(np.array_equal(analytic.lengths, [r.length for r in loop], equal_nan=True))
        same_loop &= bool(np.allclose(an_rates, loop_rates, rtol=1e-14, atol=1e-15, equal_nan=True))

        mesh_status.update(mesh.statuses.tolist())
        an_status.update(analytic.statuses.tolist())
        cold_fallbacks += sum("cold" in r.diagnostics.get("fallbacks", ()) for r in mesh)
        dev_mesh.append(np.abs(mesh.lengths - os_len) / os_len)
        dev_an.append(np.abs(analytic.lengths - os_len) / os_len)
        dev_rate.append(np.abs(an_rates - os_speed))

    t_os, t_mesh, t_an, t_loop = map(np.asarray, (t_os, t_mesh, t_an, t_loop))
    t_ok, t_failed = np.asarray(t_ok), np.asarray(t_failed)
    t_single = opensim_single()
    dev_mesh, dev_an, dev_rate = (np.concatenate(x) for x in (dev_mesh, dev_an, dev_rate))
    pct = 100.0
    mesh_ok = np.isfinite(dev_mesh)
    lines = [
        f"## Many cables: {n} on one {surface.n_vertices}-vertex ellipsoid (benchmarks/bench_many.py)",
        "",
        f"wrapsim {wrapsim.__version__} at {library_commit()}; BLAS threads pinned to "
        f"{os.environ['OPENBLAS_NUM_THREADS']}; total run {time.perf_counter() - t_start:.0f} s.  "
        f"{n} cables with endpoints from `random_cases` (seed {SEED}) in the shell {SHELL[0]}-{SHELL[1]} bounding "
        f"radii, every segment O-I crossing the bone; origins fixed, insertions on a bone turning about z "
        f"through the centre, theta = {THETA} sin(2 pi t / {PERIOD} s); {steps} warm steps of {DT} s, "
        "OpenSim and the two wrapsim batches interleaved step by step.  One *step* = all cables solved and "
        "their rates of length change read (OpenSim 4.6: one model with "
        f"{n} `Scholz2015GeometryPath` s over one `ContactEllipsoid`, realizeVelocity, getLength and "
        "getLengtheningSpeed of every path; wrapsim: `wrap_many(..., warm_start=previous)` and "
        "`batch.rates(None, v_insertions)`).  Times: CPU time of the calling thread (the same clock for all), "
        "median [IQR] over the steps; ratio = wrapsim / OpenSim per step.  Issue 10's target: mesh ≤ 1.5x OpenSim per cable-step, about 10 ms per 0.02 s step.",
        "",
        "| solver | ms per 0.02 s step | µs per cable-step | ratio to OpenSim | statuses over all cable-steps |",
        "| --- | --- | --- | --- | --- |",
        f"| OpenSim 4.6 Scholz2015GeometryPath (analytic ellipsoid) | {cell(t_os, 1e3)} | {cell(t_os, 1e6 / n, 1)} "
        "| 1 | |",
        f"| wrapsim mesh, `wrap_many` on the 2562-vertex mesh | {cell(t_mesh, 1e3)} | {cell(t_mesh, 1e6 / n, 1)} "
        f"| {cell(t_mesh / t_os)} | {statuses(mesh_status)} |",
        f"| wrapsim analytic, `wrap_many` on `Ellipsoid` | {cell(t_an, 1e3)} | {cell(t_an, 1e6 / n, 1)} "
        f"| {cell(t_an / t_os)} | {statuses(an_status)} |",
        f"| wrapsim analytic, plain loop of `wrap` + `rate` | {cell(t_loop, 1e3)} | {cell(t_loop, 1e6 / n, 1)} "
        f"| {cell(t_loop / t_os)} | same lengths as the batch: {'yes' if same_loop else 'NO'} |",
        "",
        f"- OpenSim per evaluation on bench_analytic's one-path ellipsoid scene (origin at 0.22 m/s), in this "
        f"run: {cell(t_single, 1e6, 1)} µs; the mesh's per cable-step time is "
        f"{np.median(t_mesh) / n / np.median(t_single):.1f}x that, the analytic batch's "
        f"{np.median(t_an) / n / np.median(t_single):.2f}x.",
        f"- Mesh per-cable solve time (`diagnostics['seconds']`, wall time; in the compiled batch each cable's "
        f"share of the packing and the kernel call), µs: ok cable-steps {cell(t_ok, 1e6, 0)} "
        f"({len(t_ok)}), failed ones {cell(t_failed, 1e6, 0) if len(t_failed) else '-'} ({len(t_failed)}: a "
        "failed cable has no contacts to warm-start from, so every step is a cold solve); the failed "
        f"cable-steps take {t_failed.sum() / max(t_mesh.sum(), 1e-300) * pct:.0f} % of the mesh time.",
        f"- Mesh warm steps that fell back to a cold solve: {cold_fallbacks} of {n * steps} cable-steps; "
        f"handed by the compiled warm step (wrapsim/wrap/warm_kernel.py) to the Python path (a topology change, "
        f"a failed Newton, ...): {handed}.",
        f"- Cold starts (untimed above): mesh {t_cold_mesh:.1f} s, analytic {t_cold_analytic:.1f} s, OpenSim "
        f"{t_cold_opensim:.1f} s (model build and first realize) for all {n}; mesh precompute "
        f"{t_precompute:.1f} s (distance table, from the disk cache when present).",
        f"- Lengths against OpenSim's, relative, median [IQR] (max): mesh {cell(dev_mesh[mesh_ok], pct, 3)} % "
        f"({np.max(dev_mesh[mesh_ok]) * pct:.3f} %) over its {int(mesh_ok.sum())} ok cable-steps; analytic: "
        f"{int(np.sum(dev_an <= 1e-6))} of {dev_an.size} cable-steps within 1e-6 relative (largest "
        f"{np.nanmax(dev_an) * pct:.2g} %), rate within 1e-6 m/s of OpenSim's lengthening speed on "
        f"{int(np.sum(dev_rate <= 1e-6))} (largest difference {np.nanmax(dev_rate):.2g} m/s).",
    ]
    body = "\n".join(lines)
    if args.no_record:
        print(body)
    else:
        record("bench_many", body)


if __name__ == "__main__":
    main()
