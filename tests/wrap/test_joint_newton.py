"""The joint Newton over a chain of analytic shapes (wrapsim/wrap/joint.py), the warm step of wrap_obstacles.

Ground truth:
(a) the chain's Jacobian (diagonal blocks and the couplings through the free
    segments) against central differences of its residual along the natural
    variations (wrapsim.analytic.path.update_at);
(b) the block Gauss-Seidel sweeps of wrapsim/wrap/multi.py (``JOINT_NEWTON``
    off), an independent solve of the same chain, along the OpenSim motions
    and a three-shape motion;
(c) OpenSim 4.6's Scholz2015GeometryPath over the same two obstacles;
(d) the chain's own invariants (tests/invariants, multi.chain_failure);
then the fallbacks (touch-down, lift-off, no convergence, endpoint inside).
"""

from __future__ import annotations

import numpy as np
import pytest

import wrapsim
from invariants import lipschitz_violations, violations
from opensim_multi import OpenSimTwo, rotation_xyz, two_cases
from wrapsim import InputError, Status
from wrapsim.analytic import Ellipsoid, Sphere, Torus, path
from wrapsim.result import Event
from wrapsim.wrap import joint, multi

#: A chain that wraps all three shapes along its motion (the middle one lower than the cable's line).
THREE = dict(shapes=(Sphere(0.45, (-1.0, 0.0, 0.0)), Ellipsoid((0.4, 0.3, 0.3), (0.0, -0.2, 0.0)),
                     Ellipsoid((0.5, 0.35, 0.3), (1.0, -0.05, 0.0), rotation_xyz((0.2, -0.3, 0.4)))),
             O=np.array([-2.2, -0.3, 0.1]), I=np.array([2.2, -0.3, -0.1]),
             d=np.array([0.2, 0.3, 0.9]) / np.linalg.norm([0.2, 0.3, 0.9]))


def motion(shapes, O_of, I, steps, hints=None, joint_on=True, monkeypatch=None):
    """Warm results along O_of(k) (cold at k = 0), with the joint Newton on or off."""
    if monkeypatch is not None:
        monkeypatch.setattr(wrapsim.defaults, "JOINT_NEWTON", joint_on)
    out, r = [], None
    for k in range(steps):
        r = wrapsim.wrap(list(shapes), O_of(k), I, warm_start=r, hint=hints)
        out.append(r)
    if monkeypatch is not None:
        monkeypatch.setattr(wrapsim.defaults, "JOINT_NEWTON", True)
    return out


def solved_jointly(r) -> bool:
    return r.diagnostics.get("joint", {}).get("code") == "solved" and r.diagnostics["sweeps"] == 0


def local_parameters(shapes, result):
    """(contacting shapes, P, T, L) of a result, each shape's parameters in its local frame."""
    on = [s.obstacle for s in result.segments]
    P = np.array([shapes[k]._to_local(s.entry.xyz) for k, s in zip(on, result.segments)])
    T = np.array([s.entry.tangent @ shapes[k].rotation for k, s in zip(on, result.segments)])
    L = np.array([s.geodesic_length for s in result.segments])
    return [shapes[k] for k in on], P, T, L


# --- (a) the Jacobian -------------------------------------------------------------------------
#: Steps of the OpenSim motions where both shapes are touched.
BOTH = {"sphere_sphere": 20, "sphere_ellipsoid": 40, "cylinder_ellipsoid": 20, "ellipsoid_torus": 45}
CHAINS = [(c.name, c.shapes, c.origin_at(BOTH[c.name]), c.insertion, list(c.hints)) for c in two_cases()] + [
    ("three", THREE["shapes"], THREE["O"], THREE["I"], None)]


@pytest.mark.parametrize("chain", CHAINS, ids=[c[0] for c in CHAINS])
def test_chain_jacobian_matches_finite_differences(chain):
    _, shapes, O, I, hints = chain
    r = wrapsim.wrap(list(shapes), O, I, hint=hints)
    on, P, T, L = local_parameters(list(shapes), r)
    assert len(on) >= 2  # the couplings are what this test is for
    # off the solution, where every residual and coupling is non-trivial
    rng = np.random.default_rng(3)
    for a, s in enumerate(on):
        P[a], T[a], L[a] = path.update_at(s, P[a], T[a], L[a], rng.uniform(-0.02, 0.02, 4))
    F, J = joint.evaluate_chain(on, O, I, P, T, L, geodesic_tol=1e-13)
    h = 1e-6
    fd = np.zeros_like(J)
    for a, s in enumerate(on):
        for j in range(4):
            d = np.zeros(4)
            d[j] = h
            f = []
            for sign in (1.0, -1.0):
                Pm, Tm, Lm = P.copy(), T.copy(), L.copy()
                Pm[a], Tm[a], Lm[a] = path.update_at(s, P[a], T[a], L[a], sign * d)
                f.append(joint.evaluate_chain(on, O, I, Pm, Tm, Lm, geodesic_tol=1e-13)[0])
            fd[:, 4 * a + j] = (f[0] - f[1]) / (2 * h)
    # central differences: truncation ~ h^2; integration noise 1e-13 / h ~ 1e-7 (as in tests/analytic)
    np.testing.assert_allclose(J, fd, atol=1e-6)
    # the couplings are there (neighbours turn each other's D) and nothing couples beyond neighbours
    assert np.abs(J[0:2, 4:8]).max() == 0.0 and np.abs(J[2:4, 4:8]).max() > 1e-3
    assert np.abs(J[4:6, 0:4]).max() > 1e-3 and np.abs(J[6:8, 0:4]).max() == 0.0
    if len(on) > 2:
        assert np.abs(J[0:4, 8:12]).max() == 0.0 and np.abs(J[8:12, 0:4]).max() == 0.0


# --- (b) the sweeps ---------------------------------------------------------------------------
@pytest.mark.parametrize("case", two_cases(), ids=lambda c: c.name)
def test_joint_steps_agree_with_the_sweeps(case, monkeypatch):
    steps = 25
    joint_run = motion(case.shapes, case.origin_at, case.insertion, steps, list(case.hints))
    sweeps = motion(case.shapes, case.origin_at, case.insertion, steps, list(case.hints), False, monkeypatch)
    assert all("joint" not in r.diagnostics for r in sweeps)
    used = [solved_jointly(r) for r in joint_run[1:]]
    assert sum(used) >= steps - 3, used  # the warm steps keep their contact pattern but at touch-downs
    for k, (r, s) in enumerate(zip(joint_run, sweeps)):
        assert r.status is s.status is Status.CONVERGED, (k, r.failure, s.failure)
        assert [x.obstacle for x in r.segments] == [x.obstacle for x in s.segments]
        # both solve to |f| ~ 1e-10 or below: lengths (second order) to round-off, points (first order) ~1e-10 m
        assert abs(r.length - s.length) <= 1e-10 * s.length, (k, r.length - s.length)
        for x, y in zip(r.segments, s.segments):
            np.testing.assert_allclose(x.entry.xyz, y.entry.xyz, atol=1e-8)
            np.testing.assert_allclose(x.exit.xyz, y.exit.xyz, atol=1e-8)
        assert r.rate(case.velocity) == pytest.approx(s.rate(case.velocity), abs=1e-8)


def test_three_shapes_agree_with_the_sweeps_and_are_valid(monkeypatch):
    shapes, O, I, d = THREE["shapes"], THREE["O"], THREE["I"], THREE["d"]
    joint_run = motion(shapes, lambda k: O + 0.01 * k * d, I, 20)
    sweeps = motion(shapes, lambda k: O + 0.01 * k * d, I, 20, None, False, monkeypatch)
    assert len(joint_run[0].segments) == 3
    assert sum(solved_jointly(r) for r in joint_run[1:]) == 19
    for r, s in zip(joint_run, sweeps):
        assert abs(r.length - s.length) <= 1e-10 * s.length
        assert not violations(r, list(shapes))
        assert multi.chain_failure(list(shapes), r.origin, r.insertion, r.segments, r.length) == ""
    assert not lipschitz_violations(joint_run)


# --- (c) OpenSim ------------------------------------------------------------------------------
@pytest.mark.parametrize("case", two_cases(), ids=lambda c: c.name)
def test_joint_steps_match_opensim(case):
    pytest.importorskip("opensim")
    scene = OpenSimTwo(case)
    speed = float(np.linalg.norm(case.velocity))
    r, jointly = None, 0
    for k in range(case.steps):
        O = case.origin_at(k)
        L_osim, rate_osim = scene.evaluate(O, case.velocity)
        r = wrapsim.wrap(list(case.shapes), O, case.insertion, warm_start=r, hint=list(case.hints))
        jointly += solved_jointly(r)
        # measured: 1.4e-12 relative on the lengths (the torus scene; the others 1e-13 and below)
        assert abs(r.length - L_osim) <= 1e-10 * L_osim, (k, r.length, L_osim)
        assert abs(r.rate(case.velocity) - rate_osim) <= 1e-6 * speed
    assert jointly >= case.steps - 4


# --- fallbacks --------------------------------------------------------------------------------
def test_touch_down_and_lift_off_fall_back_to_the_sweeps():
    A, B = Sphere(0.5, (-0.8, 0.0, 0.0)), Sphere(0.4, (0.7, 0.1, 0.05))
    ys = list(np.linspace(0.35, 2.0, 30)) + list(np.linspace(2.0, 0.35, 30))
    results, r = [], None
    for y in ys:
        r = wrapsim.wrap([A, B], [-2.0, 0.3, 0.1], [2.0, y, -0.1], warm_start=r)
        results.append(r)
    codes = {r.diagnostics["joint"]["code"] for r in results[1:]}
    # lift-off: a contact's neighbours see each other past it; touch-down: a free segment enters a shape
    assert joint.CODE_TEXT[joint.LIFTS_OFF] in codes or joint.CODE_TEXT[joint.INVALID] in codes
    assert joint.CODE_TEXT[joint.CROSSES] in codes
    events = [e for r in results for e in r.events]
    assert events.count(Event.LIFT_OFF) == 1 and events.count(Event.TOUCH_DOWN) == 1
    assert Event.SIDE_SWITCH not in events
    for r in results:
        assert r.status.ok and not violations(r, [A, B])
        cold = wrapsim.wrap([A, B], r.origin, r.insertion)
        assert r.length == pytest.approx(cold.length, rel=1e-10)
    # the insertion moves along y only: every step within the 1-Lipschitz bound
    assert not lipschitz_violations(results)


def test_no_convergence_falls_back_to_the_sweeps(monkeypatch):
    case = two_cases()[0]
    r0 = wrapsim.wrap(list(case.shapes), case.origin_at(0), case.insertion, hint=list(case.hints))
    reference = wrapsim.wrap(list(case.shapes), case.origin_at(1), case.insertion, warm_start=r0)
    monkeypatch.setattr(wrapsim.defaults, "JOINT_NEWTON_MAX_ITERATIONS", 0)
    r = wrapsim.wrap(list(case.shapes), case.origin_at(1), case.insertion, warm_start=r0)
    assert r.diagnostics["joint"]["code"] == joint.CODE_TEXT[joint.FAILED] and r.diagnostics["sweeps"] > 0
    assert r.length == pytest.approx(reference.length, rel=1e-12)
    # shape_options' max_iterations reaches the joint Newton too
    monkeypatch.setattr(wrapsim.defaults, "JOINT_NEWTON_MAX_ITERATIONS", 20)
    r = wrapsim.wrap(list(case.shapes), case.origin_at(1), case.insertion, warm_start=r0,
                     shape_options={"max_iterations": 0})
    assert r.diagnostics["joint"]["code"] == joint.CODE_TEXT[joint.FAILED]


def test_warm_endpoint_inside_a_shape_is_refused():
    case = two_cases()[0]
    r0 = wrapsim.wrap(list(case.shapes), case.origin_at(0), case.insertion, hint=list(case.hints))
    with pytest.raises(InputError, match="inside obstacle 1"):
        wrapsim.wrap(list(case.shapes), case.origin_at(0), case.shapes[1].centre, warm_start=r0)
    with pytest.raises(InputError, match="within"):
        wrapsim.wrap(list(case.shapes), [1e10, 0.0, 0.0], case.insertion, warm_start=r0)


def test_meshes_keep_the_sweeps():
    A = Sphere(0.5, (-0.8, 0.0, 0.0))
    Bm = Sphere(0.4, (0.7, 0.1, 0.05)).to_mesh(2)
    r0 = wrapsim.wrap([A, Bm], [-2.0, 0.3, 0.1], [2.0, 0.35, -0.1])
    r1 = wrapsim.wrap([A, Bm], [-2.0, 0.31, 0.1], [2.0, 0.35, -0.1], warm_start=r0)
    assert r1.status.ok and "joint" not in r1.diagnostics and r1.diagnostics["sweeps"] >= 1


def test_no_contact_warm_step_and_torus_chain():
    # no shape touched: the kernel checks O-I against every shape and returns the straight segment
    A, T = Sphere(0.5, (-0.8, 0.0, 0.0)), Torus(0.5, 0.2, (1.0, 0.0, 0.0))
    r0 = wrapsim.wrap([A, T], [-2.0, 3.0, 0.0], [2.0, 3.0, 0.0])
    r1 = wrapsim.wrap([A, T], [-2.0, 3.1, 0.0], [2.0, 3.0, 0.0], warm_start=r0)
    assert r1.status is Status.NO_CONTACT and solved_jointly(r1)
    assert r1.length == pytest.approx(np.hypot(4.0, 0.1), rel=1e-15)
    np.testing.assert_allclose(r1.directions[0], np.array([4.0, -0.1, 0.0]) / np.hypot(4.0, 0.1), rtol=1e-15)
    assert r1.warm.parts[0].status is Status.NO_CONTACT


# --- a branch that ends is a fold ---------------------------------------------------------------
def smallest_singular_value(shapes, r) -> float:
    on, P, T, L = local_parameters(shapes, r)
    return float(np.linalg.svd(joint.evaluate_chain(on, r.origin, r.insertion, P, T, L)[1], compute_uv=False)[-1])


def test_the_twisted_branch_ends_at_a_fold():
    from test_multi_obstacle import TWISTED, scene

    shapes = scene(TWISTED["shapes"], None)
    O, I, d = np.array(TWISTED["O"]), np.array(TWISTED["I"]), np.array(TWISTED["d"])
    r = wrapsim.wrap(shapes, O, I)
    for k in range(1, 6):  # followed for five steps ...
        r = wrapsim.wrap(shapes, O + 0.02 * k * d, I, warm_start=r)
        assert solved_jointly(r)
    n, samples = 100, []
    for j in range(1, n + 1):  # ... and ends within the sixth: follow it in sub-steps of 1/100
        x = wrapsim.wrap(shapes, O + 0.02 * (5 + j / n) * d, I, warm_start=r)
        if not solved_jointly(x):
            break
        samples.append((j / n, smallest_singular_value(shapes, x)))
        r = x
    assert 5 <= len(samples) < n
    s, v = np.array(samples).T
    assert np.all(np.diff(v[-5:]) < 0)  # the Jacobian tends to singular as the branch nears its end
    # a fold: v^2 falls linearly to zero; extrapolated from the last two samples, where the joint Newton stopped
    end = s[-1] + v[-1] ** 2 * (s[-1] - s[-2]) / (v[-2] ** 2 - v[-1] ** 2)
    assert s[-1] < end <= s[-1] + 2.0 / n, (s[-1], end)


# --- the warm state -----------------------------------------------------------------------------
def test_joint_warm_state_parts_are_the_single_shape_solutions(monkeypatch):
    import pickle

    from wrapsim.analytic import wrap_shape

    case = two_cases()[0]
    shapes = list(case.shapes)
    r0 = wrapsim.wrap(shapes, case.origin_at(0), case.insertion, hint=list(case.hints))
    r1 = wrapsim.wrap(shapes, case.origin_at(1), case.insertion, warm_start=r0)
    w = r1.warm
    assert isinstance(w, multi.JointWarmState) and isinstance(w, multi.MultiWarmState) and solved_jointly(r1)
    assert "parts" not in w.__dict__  # built only when read
    # each part is the shape alone between its neighbouring contact points, as wrap_shape solves it
    ends = [r1.origin] + [x for s in r1.segments for x in (s.entry.xyz, s.exit.xyz)] + [r1.insertion]
    for k, part in enumerate(w.parts):
        np.testing.assert_array_equal(part.origin, ends[2 * k])
        np.testing.assert_array_equal(part.insertion, ends[2 * k + 3])
        alone = wrap_shape(shapes[k], part.origin, part.insertion, warm_start=part)
        assert alone.length == pytest.approx(part.length, rel=1e-12)
        np.testing.assert_allclose(alone.entry.xyz, part.entry.xyz, atol=1e-9)
    # the next step reads the same whether or not the parts were built, and after pickling
    again = pickle.loads(pickle.dumps(r1))
    assert isinstance(again.warm, multi.JointWarmState)
    steps = [wrapsim.wrap(shapes, case.origin_at(2), case.insertion, warm_start=x) for x in (r1, again)]
    assert steps[0].length == steps[1].length
    assert multi._state_ends(w)[0][0].tolist() == r1.segments[0].entry.xyz.tolist()
    # a warm start the joint Newton cannot use goes to the sweeps with the built parts
    monkeypatch.setattr(wrapsim.defaults, "JOINT_NEWTON_MAX_ITERATIONS", 0)
    off = wrapsim.wrap(shapes, case.origin_at(2), case.insertion, warm_start=r1)
    assert off.diagnostics["sweeps"] > 0 and off.length == pytest.approx(steps[0].length, rel=1e-12)
