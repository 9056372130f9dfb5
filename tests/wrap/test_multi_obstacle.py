"""A cable over several obstacles, analytic shapes and meshes mixed, in list order (wrapsim/wrap/multi.py).

Ground truth:
(a) two analytic shapes against OpenSim 4.6's Scholz2015GeometryPath over the
    same two obstacles (tests/wrap/opensim_multi.py);
(b) shape + mesh against the mesh-only chain over the shape's mesh twin,
    within the heat method's error on that twin;
(c) independent invariants (tests/invariants): every result a possible cable
    (free pieces outside every obstacle, contacts on their surfaces, length
    >= |O - I|), 1-Lipschitz along a warm motion, the rate against a central
    difference of the length;
(d) a cable that misses one obstacle is the single-obstacle result on the other.
Then the warm state, the events, the failures and every validation branch.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import wrapsim
from invariants import lipschitz_violations, obstacle_model, violations
from opensim_multi import OpenSimTwo, rotation_xyz, two_cases
from wrapsim import ConvergenceError, InputError, Status
from wrapsim.analytic import Cylinder, Ellipsoid, Sphere, wrap_shape
from wrapsim.result import ContactPoint, ContactSegment, Event, WrapResult
from wrapsim.wrap import multi
from wrapsim.wrap.solver import MeshWarmState, wrap_mesh, wrap_meshes

A = Sphere(0.5, (-0.8, 0.0, 0.0))
B = Sphere(0.4, (0.7, 0.1, 0.05))
O0 = np.array([-2.0, 0.3, 0.1])
I0 = np.array([2.0, 0.35, -0.1])


@pytest.fixture(scope="module")
def meshes():
    """The 642-vertex twins of A and B, and a three-obstacle row: shape, mesh, shape."""
    middle = Ellipsoid((0.4, 0.3, 0.3), (0.0, 0.05, 0.0)).to_mesh(3)
    row = [Sphere(0.45, (-1.0, 0.0, 0.0)), middle,
           Ellipsoid((0.5, 0.35, 0.3), (1.0, -0.05, 0.0), rotation_xyz((0.2, -0.3, 0.4)))]
    return {"A": A.to_mesh(3), "B": B.to_mesh(3), "row": row}


@pytest.fixture(scope="module")
def two_spheres():
    return wrapsim.wrap([A, B], O0, I0)


# --- (a) OpenSim --------------------------------------------------------------------------------
@pytest.mark.parametrize("case", two_cases(), ids=lambda c: c.name)
def test_two_shapes_match_opensim(case):
    pytest.importorskip("opensim")
    scene = OpenSimTwo(case)
    speed = float(np.linalg.norm(case.velocity))
    result, patterns = None, set()
    for k in range(case.steps):
        O = case.origin_at(k)
        L_osim, rate_osim = scene.evaluate(O, case.velocity)
        result = wrapsim.wrap(list(case.shapes), O, case.insertion, warm_start=result, hint=list(case.hints))
        assert result.status is Status.CONVERGED, (k, result.failure)
        patterns.add(tuple(s.obstacle for s in result.segments))
        # measured: 1e-12 relative on the lengths, 2e-7 of the speed on the rates
        assert abs(result.length - L_osim) <= 1e-9 * L_osim, (k, result.length, L_osim)
        assert abs(result.rate(case.velocity) - rate_osim) <= 1e-6 * speed, (k, result.rate(case.velocity), rate_osim)
    assert (0, 1) in patterns  # every scene wraps both obstacles for part of its motion


def test_opensim_scene_rejects_an_unknown_shape():
    case = two_cases()[0]
    case.shapes = (case.shapes[0], "box")
    pytest.importorskip("opensim")
    with pytest.raises(TypeError):
        OpenSimTwo(case)


# --- (b) shape + mesh against the mesh twin chain -----------------------------------------------
def test_shape_and_mesh_agree_with_the_twin_mesh_chain(meshes):
    Am, Bm = meshes["A"], meshes["B"]
    rng = np.random.default_rng(5)
    compared = 0
    for _ in range(4):
        O = O0 + rng.uniform(-0.15, 0.15, 3)
        I = I0 + rng.uniform(-0.15, 0.15, 3)
        exact = wrapsim.wrap([A, B], O, I)
        twin = wrap_meshes([Am, Bm], O, I)
        # The 642-vertex twins' heat-method error on this cable (0.05 % mean on the sphere,
        # docs/results.md), measured by exact - twin, bounds how far a half-mesh chain may be off.
        gap = abs(exact.length - twin.length)
        assert gap < 2e-3 * exact.length
        for mixed in (wrapsim.wrap([A, Bm], O, I), wrapsim.wrap([Am, B], O, I)):
            assert mixed.status is Status.CONVERGED, mixed.failure
            assert abs(mixed.length - twin.length) <= gap + 1e-4 * exact.length
            assert abs(mixed.length - exact.length) <= gap + 1e-4 * exact.length
            if [s.obstacle for s in mixed.segments] != [s.obstacle for s in exact.segments]:
                continue  # a cable grazing B: the twin may miss it by its discretization (length continuous)
            compared += 1
            # contact points within the twin's discretization (edge ~0.07 m on the 0.5 m sphere)
            for s, t in zip(mixed.segments, exact.segments):
                assert np.linalg.norm(s.entry.xyz - t.entry.xyz) < 0.05
                assert np.linalg.norm(s.exit.xyz - t.exit.xyz) < 0.05
    assert compared >= 6


# --- (c) invariants --------------------------------------------------------------------------------
def row_cases(n: int, rng: np.random.Generator):
    out = []
    while len(out) < n:
        O = np.array([-2.2, *rng.uniform(-0.5, 0.5, 2)])
        I = np.array([2.2, *rng.uniform(-0.5, 0.5, 2)])
        out.append((O, I))
    return out


def test_row_of_three_results_are_possible_cables(meshes):
    row = meshes["row"]
    patterns = set()
    for O, I in row_cases(10, np.random.default_rng(3)):
        r = wrapsim.wrap(row, O, I)
        assert r.status.ok, r.failure
        found = violations(r, row)
        assert not found, [str(v) for v in found]
        assert r.length >= np.linalg.norm(I - O)
        assert [s.obstacle for s in r.segments] == sorted(s.obstacle for s in r.segments)
        patterns.add(tuple(s.obstacle for s in r.segments))
    assert (0, 1, 2) in patterns  # the row is wrapped whole at least once


def test_warm_motion_over_the_row_is_1_lipschitz_and_valid(meshes):
    row = meshes["row"]
    O, I = np.array([-2.2, 0.25, 0.1]), np.array([2.2, 0.2, -0.1])
    results = [wrapsim.wrap(row, O, I)]
    direction = np.array([0.2, 1.0, 0.3]) / np.linalg.norm([0.2, 1.0, 0.3])
    for k in range(1, 41):
        results.append(wrapsim.wrap(row, O + 0.02 * k * direction, I, warm_start=results[-1]))
    assert all(r.status.ok for r in results), [r.failure for r in results if not r.status.ok]
    assert not lipschitz_violations(results)
    for r in results[::8]:
        assert not violations(r, row)
    assert any(r.events for r in results)  # the motion changes the contacts


@pytest.mark.parametrize("case", two_cases()[:3], ids=lambda c: c.name)
def test_rate_matches_finite_difference(case):
    # eps = 1e-5 s: truncation ~ eps^2 L''' ~ 1e-10; the sweeps' tolerance 1e-10 of the scale moves
    # the length only to second order.
    result = None
    for k in range(0, case.steps, 10):
        O = case.origin_at(k)
        result = wrapsim.wrap(list(case.shapes), O, case.insertion, warm_start=result, hint=list(case.hints))
        eps = 1e-5
        Lp = wrapsim.wrap(list(case.shapes), O + eps * case.velocity, case.insertion, warm_start=result).length
        Lm = wrapsim.wrap(list(case.shapes), O - eps * case.velocity, case.insertion, warm_start=result).length
        np.testing.assert_allclose(result.rate(case.velocity), (Lp - Lm) / (2 * eps), atol=1e-7)


def test_mixed_rate_matches_finite_difference(meshes):
    obstacles = [A, meshes["B"]]
    v_o, v_i = np.array([0.1, -0.4, 0.2]), np.array([0.0, 0.3, 0.1])
    r = wrapsim.wrap(obstacles, O0, I0)
    eps = 1e-4
    Lp = wrapsim.wrap(obstacles, O0 + eps * v_o, I0 + eps * v_i, warm_start=r).length
    Lm = wrapsim.wrap(obstacles, O0 - eps * v_o, I0 - eps * v_i, warm_start=r).length
    # On the mesh the rate formula holds to the heat field's tangent error: measured 2.5e-3 of the
    # speed here, 3.4e-3 for the mesh-only chain [twin of A, B] and 2.8e-3 for B alone (same motion).
    assert abs(r.rate(v_o, v_i) - (Lp - Lm) / (2 * eps)) < 5e-3 * np.linalg.norm(v_o)


# --- (d) a missed obstacle ------------------------------------------------------------------------
def test_missing_an_obstacle_is_the_single_obstacle_result(meshes):
    far_shape = Sphere(0.3, (0.0, 10.0, 0.0))
    far_mesh = Sphere(0.3, (0.0, -10.0, 0.0)).to_mesh(2)
    single = wrap_shape(A, O0, I0)
    for obstacles, index in (([A, far_shape], 0), ([far_shape, A], 1), ([far_mesh, A], 1), ([A, far_mesh], 0)):
        r = wrapsim.wrap(obstacles, O0, I0)
        assert r.status is Status.CONVERGED
        assert [s.obstacle for s in r.segments] == [index]
        assert r.length == pytest.approx(single.length, rel=1e-14)
        np.testing.assert_allclose(r.entry.xyz, single.entry.xyz, atol=1e-14)
        np.testing.assert_allclose(r.exit.xyz, single.exit.xyz, atol=1e-14)
        assert r.rate([0.1, 0.2, 0.3]) == pytest.approx(single.rate([0.1, 0.2, 0.3]), rel=1e-12)
    mesh_single = wrap_mesh(meshes["B"], O0, I0)
    r = wrapsim.wrap([far_shape, meshes["B"]], O0, I0)
    assert [s.obstacle for s in r.segments] == [1] * len(mesh_single.segments)
    assert r.length == pytest.approx(mesh_single.length, rel=1e-12)


def test_no_contact_at_all():
    r = wrapsim.wrap([A, B], [-2.0, 3.0, 0.0], [2.0, 3.0, 0.0])
    assert r.status is Status.NO_CONTACT and not r.segments
    assert r.length == pytest.approx(4.0, rel=1e-15)
    assert r.diagnostics["sweeps"] == 1


# --- the chain, indexes, warm state, events -------------------------------------------------------
def test_result_exposes_the_chain(two_spheres):
    r = two_spheres
    assert r.status is Status.CONVERGED and r.converged
    assert [s.obstacle for s in r.segments] == [0, 1]
    assert len(r.residual) == 8 and np.abs(r.residual).max() < 1e-10
    assert r.length == pytest.approx(r.straight_lengths.sum() + r.geodesic_length, rel=1e-14)
    # every contact point on its sphere, tangent continuity at each end
    for s, sphere in zip(r.segments, (A, B)):
        for p in (s.entry, s.exit):
            assert abs(np.linalg.norm(p.xyz - sphere.centre) - sphere.radius) < 1e-12
    ends = [r.origin] + [x for s in r.segments for x in (s.entry.xyz, s.exit.xyz)] + [r.insertion]
    for k, s in enumerate(r.segments):
        before, after = ends[2 * k], ends[2 * k + 3]
        np.testing.assert_allclose(s.entry.tangent, (s.entry.xyz - before) / np.linalg.norm(s.entry.xyz - before),
                                   atol=1e-9)
        np.testing.assert_allclose(s.exit.tangent, (s.exit.xyz - after) / np.linalg.norm(s.exit.xyz - after),
                                   atol=1e-9)
    lines = r.geodesic_points([A, B], 16)
    assert len(lines) == 2 and r.path_points([A, B], 16).shape[1] == 3
    d = r.diagnostics
    assert d["groups"] == [[0], [1]] and d["sweeps"] >= 2 and d["residuals"][-1] <= 1e-10 and d["seconds"] > 0


def test_meshes_only_keep_the_mesh_solver(meshes):
    r = wrapsim.wrap([meshes["A"], meshes["B"]], O0, I0)
    assert isinstance(r.warm, MeshWarmState)


def test_groups_of_runs_of_meshes(meshes):
    Am, Bm = meshes["A"], meshes["B"]
    groups = multi.groups_of([Am, Bm, A, Bm, B])
    assert [g.indices for g in groups] == [(0, 1), (2,), (3,), (4,)]
    assert [g.is_shape for g in groups] == [False, True, False, True]
    far = Sphere(0.3, (0.0, 10.0, 0.0))
    r = wrapsim.wrap([Am, far, Bm], O0, I0)  # two mesh groups around a missed shape
    assert r.status is Status.CONVERGED and [s.obstacle for s in r.segments] == [0, 2]
    twin = wrap_meshes([Am, Bm], O0, I0)
    assert r.length == pytest.approx(twin.length, rel=1e-3)


def test_warm_state_is_typed_and_pickles(two_spheres):
    w = two_spheres.warm
    assert isinstance(w, multi.MultiWarmState)
    assert w.obstacle_keys == (("shape", A.key), ("shape", B.key))
    assert len(w.parts) == 2 and all(isinstance(p, WrapResult) for p in w.parts)
    again = pickle.loads(pickle.dumps(two_spheres))
    r = wrapsim.wrap([A, B], O0 + 0.001, I0, warm_start=again)
    assert r.status is Status.CONVERGED
    assert r.length == pytest.approx(wrapsim.wrap([A, B], O0 + 0.001, I0).length, rel=1e-12)


def test_events_along_a_rising_insertion():
    seen, r = [], None
    ys = list(np.linspace(0.35, 2.0, 40)) + list(np.linspace(2.0, 0.35, 40))
    for y in ys:
        r = wrapsim.wrap([A, B], O0, [2.0, y, -0.1], warm_start=r)
        assert r.status.ok
        if r.events:
            seen.append((r.events, tuple(s.obstacle for s in r.segments)))
    assert seen == [((Event.CONTACT_REMOVED,), (0,)), ((Event.LIFT_OFF,), ()),
                    ((Event.TOUCH_DOWN,), (0,)), ((Event.CONTACT_ADDED,), (0, 1))]


def test_events_per_obstacle():
    def result(obstacles):
        segs = [ContactSegment(k, ContactPoint(np.zeros(3), [0, 0, 1], [1, 0, 0]),
                               ContactPoint(np.zeros(3), [0, 0, 1], [1, 0, 0]), 0.0) for k in obstacles]
        return WrapResult(np.zeros(3), np.ones(3), Status.CONVERGED, segs, 2.0, np.zeros(4 * len(segs)), 0, True)

    # the same count on other obstacles is both a removal and an addition
    assert multi._events(result([0]), result([1]).segments, 2) == (Event.CONTACT_ADDED, Event.CONTACT_REMOVED)
    assert multi._events(result([]), result([]).segments, 2) == ()


def sweeps_along(case, steps=12):
    r, total, lengths = None, 0, []
    for k in range(steps):
        r = wrapsim.wrap(list(case.shapes), case.origin_at(k), case.insertion, warm_start=r, hint=list(case.hints))
        total += r.diagnostics["sweeps"] if k else 0
        lengths.append(r.length)
    return total, lengths


def test_acceleration_cuts_the_sweeps(monkeypatch):
    # the sweeps' own acceleration: warm steps over shapes only go to the joint Newton unless it is off
    monkeypatch.setattr(wrapsim.defaults, "JOINT_NEWTON", False)
    case = two_cases()[0]
    accelerated, lengths = sweeps_along(case)
    monkeypatch.setattr(wrapsim.defaults, "MULTI_ANDERSON_DEPTH", 0)
    plain, plain_lengths = sweeps_along(case)
    np.testing.assert_allclose(plain_lengths, lengths, rtol=1e-12)
    # measured on this motion: 18 plain sweeps per warm step (median) against 7 accelerated
    assert plain > 1.8 * accelerated


def test_hints_choose_the_side():
    # The cable nearly through A's centre, B off the way: the hint alone picks A's side.
    off = Sphere(0.3, (0.7, 0.9, 0.0))
    O, I = np.array([-2.0, 0.02, 0.0]), np.array([2.0, 0.02, 0.0])
    up = wrapsim.wrap([A, off], O, I, hint=[[-0.8, 1.0, 0.0], None])
    down = wrapsim.wrap([A, off], O, I, hint=[[-0.8, -1.0, 0.0], [0.7, 1.0, 0.0]])
    for r, sign in ((up, 1.0), (down, -1.0)):
        assert r.status is Status.CONVERGED and [s.obstacle for s in r.segments] == [0]
        assert sign * r.entry.xyz[1] > 0.2
        assert r.length == pytest.approx(wrap_shape(A, O, I, hint=[-0.8, sign, 0.0]).length, rel=1e-14)


def test_cylinder_and_mesh():
    cyl = Cylinder(0.3, (-0.6, 0.0, 0.0), rotation_xyz((1.5707963267948966, 0.0, 0.0)))  # axis along world y
    mesh = Sphere(0.35, (0.6, 0.0, 0.0)).to_mesh(3)
    O, I = np.array([-1.8, 0.1, 0.2]), np.array([1.8, -0.1, 0.15])
    r = wrapsim.wrap([cyl, mesh], O, I)
    assert r.status is Status.CONVERGED and [s.obstacle for s in r.segments] == [0, 1]
    # the cylinder has no model in tests/invariants: its free pieces are sampled against its distance here
    model = obstacle_model(mesh)
    for a, b in r.free_segments():
        x = a + np.linspace(0, 1, 201)[:, None] * (b - a)
        assert np.all(np.linalg.norm((x - cyl.centre) @ cyl.rotation[:, :2], axis=1) > 0.3 - 1e-9)
        assert model.segment_depth(a, b)[1] <= 0.0
    assert model.surface_distance(r.segments[1].entry.xyz[None])[0] <= model.inside_tol(r.segments[1].entry.xyz[None])[0]
    assert r.length >= np.linalg.norm(I - O)


# --- failures ---------------------------------------------------------------------------------------
def test_out_of_sweeps_fails_without_a_length():
    r = wrapsim.wrap([A, B], O0, I0, max_sweeps=1)
    assert r.status is Status.NEWTON_FAILED and not r.status.ok
    assert math.isnan(r.length) and not r.segments and "sweeps" in r.failure
    assert isinstance(r.warm, multi.MultiWarmState)
    # a failed result still warm-starts (its groups start cold)
    assert wrapsim.wrap([A, B], O0, I0, warm_start=r).status is Status.CONVERGED
    with pytest.raises(ConvergenceError, match="sweeps"):
        wrapsim.wrap([A, B], O0, I0, max_sweeps=1, raise_on_failure=True)


def test_out_of_order_obstacles_are_an_invalid_path():
    r = wrapsim.wrap([B, A], O0, I0)  # the cable meets A first: no path in the list's order
    assert r.status is Status.INVALID_PATH and math.isnan(r.length)
    assert "enters obstacle 1" in r.failure


def test_a_group_failure_is_reported():
    r = wrapsim.wrap([A, B], O0, I0, shape_options={"max_iterations": 1, "tol_newton": 1e-300})
    assert not r.status.ok and "obstacle(s) [" in r.failure and math.isnan(r.length)


def test_solve_group_failures():
    group = multi.groups_of([A])[0]
    opts = multi.MultiOptions.from_options({}, False)
    diag = {"inner_iterations": 0, "cold_retries": 0}
    got, text = multi._solve_group(group, O0, O0, None, [None], opts, diag)
    assert got is None and "coincide" in text
    got, text = multi._solve_group(group, A.centre, I0, None, [None], opts, diag)  # inside: obstacles overlap
    assert got is None and "inside" in text


def test_chain_failure_branches(meshes):
    Bm = meshes["B"]
    O, I = np.array([-2.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0])

    def seg(k, p, q, g):
        return ContactSegment(k, ContactPoint(p, [0, 1, 0], [1, 0, 0]), ContactPoint(q, [0, 1, 0], [1, 0, 0]), g)

    top = seg(0, [-0.8, 0.5, 0.0], [-0.7, 0.49, 0.0], 0.2)
    assert multi.chain_failure([A], O, I, [top], math.nan).startswith("length nan")
    short = seg(0, [-0.8, 0.5, 0.0], [-0.6, 0.5, 0.0], 0.1)
    assert "shorter than its chord" in multi.chain_failure([A], O, I, [short], 10.0)
    # O-I straight through the sphere and through the mesh
    assert "enters obstacle 0" in multi.chain_failure([A], O, I, [], 4.0)
    assert "inside obstacle 1" in multi.chain_failure([Sphere(0.1, (0, 5, 0)), Bm], O, I, [], 4.0)
    assert "shorter than |O - I|" in multi.chain_failure([Sphere(0.1, (0, 5, 0))], O, I, [], 3.0)
    assert multi.chain_failure([Sphere(0.1, (0, 5, 0))], O, I, [], 4.0) == ""


# --- validation -----------------------------------------------------------------------------------
@pytest.mark.parametrize("options, match", [
    ({"marching_step": 0.1}, "unknown option"),
    ({"tol": -1.0}, "tol must be positive"),
    ({"max_sweeps": 0}, "max_sweeps"),
    ({"raise_on_failure": "yes"}, "raise_on_failure must be True or False"),
    ({"mesh_options": [1]}, "mesh_options must be a dict"),
    ({"shape_options": "fast"}, "shape_options must be a dict"),
    ({"mesh_options": {"raise_on_failure": True}}, "not in mesh_options"),
    ({"mesh_options": {"bogus": 1}}, "unknown mesh solver option"),
    ({"shape_options": {"tol": 1}}, "unknown shape option"),
])
def test_bad_options(meshes, options, match):
    with pytest.raises(InputError, match=match):
        wrapsim.wrap([A, meshes["B"]], O0, I0, **options)


def test_good_sub_solver_options_pass_through(meshes):
    r = wrapsim.wrap([A, meshes["B"]], O0, I0, shape_options={"tol_newton": 1e-12},
                     mesh_options={"max_contacts": 2}, tol=1e-9, max_sweeps=50)
    assert r.status is Status.CONVERGED


def test_bad_obstacles_and_endpoints(meshes):
    with pytest.raises(InputError, match="several obstacles must all be"):
        wrapsim.wrap([A, "bone"], O0, I0)
    with pytest.raises(InputError, match="several obstacles must all be"):
        wrapsim.wrap([], O0, I0)
    with pytest.raises(InputError, match="several obstacles must all be"):
        multi.wrap_obstacles([], O0, I0)
    with pytest.raises(InputError, match="must differ"):
        wrapsim.wrap([A, B], O0, O0)
    with pytest.raises(InputError, match="inside obstacle 1"):
        wrapsim.wrap([A, B], O0, B.centre)
    with pytest.raises(InputError, match="origin .obstacle 1. .* is inside"):
        wrapsim.wrap([A, meshes["B"]], B.centre, I0)
    with pytest.raises(InputError, match="origin"):
        wrapsim.wrap([A, B], [1.0, 2.0], I0)


@pytest.mark.parametrize("hint, match", [
    ((0.0, 1.0, 0.0), "one entry"),
    ([None], "one entry"),
    ([None, [0.0, 1.0, 0.0]], "is for a mesh"),
    (["up", None], "hint 0"),
])
def test_bad_hints(meshes, hint, match):
    with pytest.raises(InputError, match=match):
        wrapsim.wrap([A, meshes["B"]], O0, I0, hint=hint)


def test_bad_warm_starts(two_spheres):
    with pytest.raises(InputError, match="warm_start must be a WrapResult"):
        wrapsim.wrap([A, B], O0, I0, warm_start="previous")
    with pytest.raises(InputError, match="another list of obstacles"):
        wrapsim.wrap([B, A], O0, I0, warm_start=two_spheres)
    with pytest.raises(InputError, match="another list of obstacles"):
        wrapsim.wrap([A, B, Sphere(0.1, (0, 5, 0))], O0, I0, warm_start=two_spheres)
    with pytest.raises(InputError, match="single-solver state ShapeWarmState"):
        wrapsim.wrap([A, B], O0, I0, warm_start=wrap_shape(A, O0, I0))


# --- branches that end (found by random scenes: two shapes, sometimes a mesh between) ------------
def scene(descriptions, mesh_index=None):
    from wrapsim.analytic import shape_from_description
    shapes = [shape_from_description(d) for d in descriptions]
    if mesh_index is not None:
        shapes[mesh_index] = shapes[mesh_index].to_mesh(2)
    return shapes


#: A twisted branch over two shapes that is followed for five steps and ends within the sixth.
TWISTED = dict(
    shapes=[{"kind": "ellipsoid", "radii": (0.39277155988773527, 0.41971833136945547, 0.41498501595286785),
             "centre": (-0.9, 0.0154377813735036, 0.15509313148978865),
             "rotation": ((-0.9441844791867777, 0.32899529798609917, 0.016666228302514713),
                          (0.2099486291368963, 0.6399762701457732, -0.7391562397584442),
                          (-0.2538449179840552, -0.694400797488988, -0.6733277731241494))},
            {"kind": "sphere", "radius": 0.46047361724438707, "centre": (0.9, 0.14868095900741002, -0.14478553131498165)}],
    O=[-2.2, 0.11763416159853646, -0.0013882854961809743], I=[2.2, -0.10356510880563913, 0.22417556713919495],
    d=[0.5372008851935772, 0.799704654953646, -0.26811876807248525], steps=8, mesh=None)
#: A contact on the first shape shrinks to nothing; the branch's lift-off path would enter it.
LIFTING = dict(
    shapes=[{"kind": "ellipsoid", "radii": (0.3321256756685812, 0.5473482743231929, 0.49910795623653725),
             "centre": (-0.9, -0.1556716905814763, -0.025507233080236308),
             "rotation": ((-0.791331751956362, 0.0900976158668555, -0.6047118966588826),
                          (0.10029553251035808, -0.9565523852586243, -0.273766945438086),
                          (-0.603104356230444, -0.27729037825201364, 0.7479138865034642))},
            {"kind": "sphere", "radius": 0.25, "centre": (0.0, -0.12325115359911412, 0.0)},
            {"kind": "ellipsoid", "radii": (0.5765046281423407, 0.30677516729380566, 0.537705317779539),
             "centre": (0.9, -0.1196228717895826, 0.052700615655718264),
             "rotation": ((-0.7579129394104593, -0.5817881292309859, -0.29511107901959077),
                          (0.05074289567315876, 0.3984305926903322, -0.915793765728471),
                          (0.6503792238478259, -0.7090667355717234, -0.2724540873115311))}],
    O=[-2.2, 0.5485008387027027, -0.1655807304475727], I=[2.2, -0.25322867369946805, 0.2640133430456604],
    d=[0.08233751597739931, -0.3362317567136777, -0.9381730859707637], steps=18, mesh=1)


@pytest.mark.parametrize("case", [TWISTED, LIFTING], ids=["twisted", "lifting"])
def test_a_branch_that_ends_is_left_with_side_switch(case):
    obstacles = scene(case["shapes"], case["mesh"])
    O, I, d = np.array(case["O"]), np.array(case["I"]), np.array(case["d"])
    results = [wrapsim.wrap(obstacles, O, I)]
    for k in range(1, case["steps"] + 1):
        results.append(wrapsim.wrap(obstacles, O + 0.02 * k * d, I, warm_start=results[-1]))
    assert all(r.status.ok for r in results), [r.failure for r in results if not r.status.ok]
    for r in results[::4]:
        assert not violations(r, obstacles)
    switched = [k for k, r in enumerate(results) if Event.SIDE_SWITCH in r.events]
    assert switched  # the branch ends once in each scene
    # every jump beyond the Lipschitz bound is an announced branch change
    assert {j.step + 1 for j in lipschitz_violations(results)} <= set(switched)
    tried = [label for r in results for label, _, _ in r.diagnostics["starts"]]
    assert any(label.startswith("substep") for label in tried)  # the step was followed in sub-steps first


def test_other_side_hints():
    first = multi._Attempt([None], [None], "", Status.NO_CONTACT)
    # no contact yet: the surface point under O-I's deepest point, mirrored through the centre
    h = multi._other_side(A, first, 0, np.array([-2.0, 0.2, 0.0]), np.array([2.0, 0.2, 0.0]))
    np.testing.assert_allclose(h, [-0.8, -0.5, 0.0], atol=1e-12)
    assert multi._other_side(A, first, 0, np.array([-2.0, 3.0, 0.0]), np.array([2.0, 3.0, 0.0])) is None
    # with a contact: its midpoint mirrored across the span the group saw
    r = wrap_shape(A, [-2.0, 0.2, 0.0], [2.0, 0.2, 0.0])
    first = multi._Attempt([r], [(r.origin, r.insertion)], "", Status.CONVERGED)
    h = multi._other_side(A, first, 0, r.origin, r.insertion)
    assert h[1] < 0.2 - (r.segments[0].entry.xyz[1] - 0.2)  # below the span line, as far as the contact is above
    opts = multi.MultiOptions.from_options({}, False)
    assert not multi._side_screen(A, r, (r.origin, r.insertion), h, opts)  # the long way: not worth a start
    assert multi._side_screen(A, None, None, h, opts)  # nothing to compare with: try it
    assert not multi._side_screen(A, r, (r.origin, r.insertion), [-0.8, 0.2, 0.0], opts)  # hint on the line


def test_jumped():
    prev = multi._Previous(np.zeros(3), np.ones(3), 2.0, ())
    got = multi._Attempt([], [], "", Status.CONVERGED, length=2.0 + 0.1)
    assert multi._jumped(prev, got, np.array([0.05, 0, 0]), np.ones(3))       # 0.1 change for a 0.05 step
    assert not multi._jumped(prev, got, np.array([0.1, 0, 0]), np.ones(3))    # within the step
    assert not multi._jumped(None, got, np.zeros(3), np.ones(3))
