"""Issue 9's physical properties of the taut cable, on the shipped bones and the ellipsoid.

Where the solver does not reach a property yet the case is marked
``xfail(strict=True)`` with the measured gap: the mark must go as soon as the
property holds (a strict xfail that passes fails the run).

Every check is independent of the solver (tests/invariants):

- every cold solve is ok and every ok result is a possible cable (free
  pieces outside the bone beyond the sagitta tolerance, geodesics on the
  surface and no shorter than their chords, total >= |O - I|, length = sum);
- cold solves are no longer than the Steiner-graph bound B:
  ``L <= B (1 + 0.005) + 0.01 G`` (G the result's geodesic length: the
  heat method's geodesic error, issue 9 §5's 1 % target);
- each contact geodesic within 1 % (+ 1 % of the mean edge) of the exact
  polyhedral geodesic (edge flips) and never below its chord;
- warm steps along the paper's tangent, normal and bitangent motions are ok
  and 1-Lipschitz: ``|dL| <= |dO| + |dI|`` (+ 2 % of the step + 1e-6 L);
- on the ellipsoid (analytic and its 2562-vertex twin) warm motions keep
  their branch (no failure, no Lipschitz break) and, on the analytic shape,
  the finite-difference rate matches the Scholz rate;
- the two known-bad cases of issue 9 as they are; far endpoints return.
"""

from __future__ import annotations

import math
import threading
from pathlib import Path

import numpy as np
import pytest

import wrapsim
from invariants import (MOTIONS, SteinerBound, circumscribed_mesh, exact_geodesic, lipschitz_violations,
                        muscle_cases, rate_errors, shell_cases, shortest_allowance, timed_wrap, violations,
                        warm_motion)

MESHES = Path(__file__).resolve().parents[1] / "data" / "meshes"
BONES = ("femur_r", "pelvis_rv", "humerus_rv", "tibia_r")


def _open(bone: str, reason: str):
    """``bone`` as a parameter whose property issue 9 has not reached yet (strict: it must fail)."""
    return pytest.param(bone, marks=pytest.mark.xfail(strict=True, reason=f"issue 9 not reached: {reason}"))


#: Measured on the merged solver (docs/results.md, bench_taut).
_COLD_OK = list(BONES)
_COLD_SHORTEST = list(BONES)
_WARM = list(BONES)
N_SHELL, N_MUSCLE = 5, 5  # cold cases per bone and kind
N_WARM, WARM_STEPS, STEP = 2, 12, 0.01  # motions from the first cold results; 0.5 m/s x 0.02 s steps
GEODESIC_RTOL = 0.01  # issue 9 §5
GEODESIC_ATOL_EDGES = 0.01  # plus 1 % of the mean edge: a relative error means nothing on a geodesic of ~0 length


@pytest.fixture(scope="session")
def bones(femur) -> dict:
    """The four bones as shipped (the femur shared with the suite's conftest fixture)."""
    return {name: femur if name == "femur_r" else wrapsim.load_surface(MESHES / f"{name}.vtp") for name in BONES}


@pytest.fixture(scope="session")
def cold(bones) -> dict:
    """Per bone: [(O, I, result or the exception wrap raised, bound length)] over shell and muscle-like cases."""
    out = {}
    for k, (name, surface) in enumerate(bones.items()):
        rng = np.random.default_rng(900 + k)
        cases = shell_cases(surface, N_SHELL, rng) + muscle_cases(surface, N_MUSCLE, rng)
        bound = SteinerBound(surface)
        out[name] = [(O, I, timed_wrap(surface, O, I)[0], bound(O, I).length) for O, I in cases]
    return out


@pytest.fixture(scope="session")
def warm(bones, cold) -> dict:
    """Per bone: lists of results along the three motions from the first contact results."""
    out = {}
    for name, surface in bones.items():
        firsts = [r for _, _, r, _ in cold[name] if solved(r) and r.segments][:N_WARM]
        out[name] = [(kind, warm_motion(surface, r, kind, WARM_STEPS, STEP)[0]) for r in firsts for kind in MOTIONS]
    return out


def solved(r) -> bool:
    """True for an ok WrapResult (False for a failed one or an exception)."""
    return isinstance(r, wrapsim.WrapResult) and r.status.ok


def describe(O, I, r) -> str:
    if not isinstance(r, wrapsim.WrapResult):
        return f"O={O.tolist()}, I={I.tolist()}: raised {type(r).__name__}: {r}"
    return f"O={O.tolist()}, I={I.tolist()}: {r.status.value}, L={r.length:.5f}"


@pytest.mark.parametrize("bone", _COLD_OK)
def test_cold_solves_are_ok(cold, bone):
    bad = [describe(O, I, r) for O, I, r, _ in cold[bone] if not solved(r)]
    assert not bad, f"{len(bad)} of {len(cold[bone])} cold solves failed: " + "; ".join(bad[:3])


@pytest.mark.parametrize("bone", BONES)
def test_ok_results_are_valid(bones, cold, bone):
    bad = []
    for O, I, r, _ in cold[bone]:
        if not isinstance(r, wrapsim.WrapResult):
            continue  # reported by test_cold_solves_are_ok
        v = violations(r, bones[bone])
        if v:
            bad.append(f"{describe(O, I, r)}: " + ", ".join(map(str, v[:2])))
    assert not bad, f"{len(bad)} of {len(cold[bone])} results are impossible cables: " + "; ".join(bad[:3])


@pytest.mark.parametrize("bone", _COLD_SHORTEST)
def test_cold_solves_are_shortest(cold, bone):
    over = [f"{describe(O, I, r)} vs bound {b:.5f} ({(r.length / b - 1) * 100:+.2f} %)"
            for O, I, r, b in cold[bone] if solved(r) and r.length > shortest_allowance(r, b)]
    assert not over, f"{len(over)} cold solves are longer than the bound: " + "; ".join(over[:3])


@pytest.mark.parametrize("bone", BONES)
def test_geodesics_match_exact_polyhedral_geodesics(bones, cold, bone):
    bad = []
    for O, I, r, _ in cold[bone]:
        for s in r.segments if solved(r) else ():
            exact, _ = exact_geodesic(bones[bone], s.entry, s.exit)
            chord = float(np.linalg.norm(s.exit.xyz - s.entry.xyz))
            atol = GEODESIC_ATOL_EDGES * bones[bone].mean_edge_length
            if abs(s.geodesic_length - exact) > GEODESIC_RTOL * exact + atol or s.geodesic_length < chord * (1 - 1e-9):
                bad.append(f"{s.geodesic_length:.4f} vs exact {exact:.4f} (chord {chord:.4f})")
    assert not bad, f"{len(bad)} contact geodesics off the exact one by > 1 %: " + "; ".join(bad[:4])


@pytest.mark.parametrize("bone", _WARM)
def test_warm_motions_are_ok_and_lipschitz(warm, bone):
    assert warm[bone], "no contact result to start a motion from"
    failed, jumps = [], []
    for kind, results in warm[bone]:
        failed += [f"{kind} step {k}: {getattr(r, 'status', r)}" for k, r in enumerate(results)
                   if not isinstance(r, wrapsim.WrapResult) or not r.status.ok]
        ok = [r for r in results if isinstance(r, wrapsim.WrapResult)]
        jumps += [f"{kind} step {j.step}: dL {j.dL * 1e3:+.2f} mm over a {j.bound * 1e3:.1f} mm step"
                  for j in lipschitz_violations(ok)]
    assert not failed and not jumps, f"failed warm steps: {failed[:3]}; Lipschitz breaks: {jumps[:3]}"


# --- the ellipsoid -----------------------------------------------------------------------------
@pytest.fixture(scope="session")
def ellipsoids(ellipsoid) -> dict:
    """The analytic ellipsoid and its 2562-vertex twin (conftest's, so its distance table is shared)."""
    return {"mesh": ellipsoid, "analytic": wrapsim.Ellipsoid(wrapsim.ELLIPSOID_RADII)}


@pytest.fixture(scope="session")
def ellipsoid_motions(ellipsoids) -> dict:
    cases = shell_cases(ellipsoids["analytic"], 4, np.random.default_rng(31))
    out = {}
    for name, shape in ellipsoids.items():
        runs = []
        for O, I in cases:
            first = wrapsim.wrap(shape, O, I)
            if first.status.ok and first.segments:
                runs += [(kind, warm_motion(shape, first, kind, 25, STEP)[0]) for kind in MOTIONS]
        out[name] = runs
    return out


@pytest.mark.parametrize("shape", ["analytic", "mesh"])
def test_ellipsoid_warm_motions_keep_their_branch(ellipsoid_motions, shape):
    runs = ellipsoid_motions[shape]
    assert len(runs) >= 9
    failed = [f"{kind} step {k}" for kind, rs in runs for k, r in enumerate(rs)
              if not isinstance(r, wrapsim.WrapResult) or not r.status.ok]
    jumps = [f"{kind} step {j.step}: dL {j.dL * 1e3:+.2f} mm over {j.bound * 1e3:.1f} mm" for kind, rs in runs
             for j in lipschitz_violations([r for r in rs if isinstance(r, wrapsim.WrapResult)])]
    assert not failed and not jumps, f"failed: {failed[:3]}; Lipschitz breaks: {jumps[:3]}"


def test_ellipsoid_results_are_valid_and_shortest(ellipsoids, ellipsoid_motions):
    mesh, analytic = ellipsoids["mesh"], ellipsoids["analytic"]
    outer = SteinerBound(circumscribed_mesh(mesh.vertices, mesh.faces, wrapsim.ELLIPSOID_RADII))
    firsts = [rs[0] for kind, rs in ellipsoid_motions["analytic"] if kind == "tangent"]
    for r in firsts:
        assert violations(r, analytic) == []
        assert r.length <= outer(r.origin, r.insertion).length * (1 + 1e-9)  # a path outside the shape
    for kind, rs in ellipsoid_motions["mesh"]:
        for r in rs[::5]:
            if isinstance(r, wrapsim.WrapResult) and r.status.ok:
                assert violations(r, mesh) == [], kind


def test_ellipsoid_fd_rate_matches_scholz_rate(ellipsoid_motions):
    """Central differences of L over 0.02 s steps at 0.5 m/s against rate(v_O, 0) on the analytic shape.

    The central difference's error is dt^2/6 |L'''| ~ 1e-4 m/s here; 1 % of the speed is generous
    for a smooth branch and far below a branch switch's jump.
    """
    worst = 0.0
    for kind, rs in ellipsoid_motions["analytic"]:
        rs = [r for r in rs if isinstance(r, wrapsim.WrapResult)]
        v = (np.asarray(rs[1].origin) - rs[0].origin) / 0.02
        errors = rate_errors(rs, 0.02, v)
        if len(errors):
            worst = max(worst, float(errors.max()))
    assert worst <= 0.01 * 0.5, f"largest |FD - Scholz| = {worst:.4f} m/s"


# --- issue 9's known-bad cases, as they are ---------------------------------------------------------
PELVIS_O = [0.036900656008575033, 0.15053606961741828, 0.1518149893974983]
PELVIS_I = [-0.29025995750680844, -0.20801780050098384, -0.06205767383816246]
HUMERUS_O = [0.16660211069023625, -0.5679971115226548, -0.13024581712243538]
HUMERUS_I = [-0.12280753007211508, 0.3833187143294563, 0.0982393818691729]


@pytest.mark.parametrize("bone, O, I", [
    ("pelvis_rv", PELVIS_O, PELVIS_I),
    ("humerus_rv", HUMERUS_O, HUMERUS_I)])
def test_known_bad_cases(bones, bone, O, I):
    surface = bones[bone]
    O, I = np.array(O), np.array(I)
    r = wrapsim.wrap(surface, O, I)
    assert r.status.ok, r.failure
    assert violations(r, surface) == []
    assert r.length >= np.linalg.norm(I - O)
    assert r.length <= shortest_allowance(r, SteinerBound(surface)(O, I).length)
    for s in r.segments:
        exact, _ = exact_geodesic(surface, s.entry, s.exit)
        assert s.geodesic_length == pytest.approx(exact, rel=GEODESIC_RTOL,
                                                  abs=GEODESIC_ATOL_EDGES * surface.mean_edge_length)


@pytest.mark.parametrize("motion", MOTIONS)
def test_femur_study_motions_have_no_jump(bones, tmp_path, motion):
    """`wrapsim study --surface femur_r.vtp`'s motions (seed 0, 50 steps at 0.5 m/s): 1-Lipschitz."""
    import gymnasium

    env = gymnasium.make("wrapsim:wrapsim/Wrap-v0", surface=bones["femur_r"], motion=motion, speed=0.5,
                         max_episode_steps=50, log_dir=str(tmp_path), disable_env_checker=True)
    _, info = env.reset(seed=0)
    states = [info]
    for _ in range(50):
        _, _, terminated, truncated, info = env.step(None)
        states.append(info)
        if terminated or truncated:
            break
    env.close()
    bad = []
    for k, (a, b) in enumerate(zip(states[:-1], states[1:])):
        if b["status"] not in ("converged", "no_contact"):
            bad.append(f"step {k + 1}: {b['status']}")
            continue
        # |dO| + |dI| from the velocities over the step (STATE_FIELDS: v_origin, v_insertion, t)
        step = (np.linalg.norm(b["v_origin"]) + np.linalg.norm(b["v_insertion"])) * (b["t"] - a["t"])
        dL = abs(b["length"] - a["length"])
        if math.isfinite(a["length"]) and dL > 1.02 * step + 1e-6 * b["length"]:
            bad.append(f"step {k + 1}: |dL| {dL * 1e3:.1f} mm over a {step * 1e3:.1f} mm step")
    assert not bad, "; ".join(bad[:4])


# Last in the file: a hung solve keeps its daemon thread busy until the session ends.
def test_far_endpoints_return(bones):
    """Issue 9: endpoints 1e6 m away return promptly (an InputError for absurd scales is fine)."""
    surface = bones["femur_r"]
    answer = {}

    def solve():
        try:
            answer["result"] = wrapsim.wrap(surface, [1e6, 0.0, 0.0], [-1e6, 0.01, 0.0])
        except wrapsim.InputError as e:
            answer["error"] = e

    worker = threading.Thread(target=solve, daemon=True)
    worker.start()
    worker.join(10.0)  # a hang guard, not a timing figure
    assert answer, "wrap did not return within 10 s for endpoints 1e6 m away"
    if "result" in answer:
        r = answer["result"]
        assert not r.status.ok or violations(r, surface, check_polylines=False) == []
        assert not r.status.ok or r.length >= 2e6 * (1 - 1e-12)
