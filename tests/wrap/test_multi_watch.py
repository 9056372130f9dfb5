"""The watch over several meshes (warm steps keep the shortest path): the variant search from a
distance field against the cold solve's, the compiled polish against scipy, warm motions over two
convex meshes whose branches swap, and a motion with both endpoints moving."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

import wrapsim
from invariants import lipschitz_violations, violations
from knee_scene import knee_bones
from wrapsim.errors import InputError
from wrapsim.mesh.builtin import icosphere
from wrapsim.wrap.cache import graph_of, union_graph_of
from wrapsim.wrap.global_stage import _taut_parameters, cable_candidates, distance_field, field_variants, polish


@pytest.fixture(scope="module")
def knee():
    """The femur with the tibia 1 cm below its condyles (as tests/wrap/test_two_bones.py)."""
    return knee_bones("below")


#: Knee cables (O, I) whose O-I crosses a bone (bench_multiwatch's seed 5 cables).
CABLES = [
    ([-0.014996989555395674, -0.37482144527212025, -0.029616137509521585],
     [0.04483477978585323, -0.4582838054274125, 0.01380278399143812]),
    ([0.04646887747393978, -0.39963719960511956, -0.04829516356452074],
     [-0.04499982215308281, -0.47653480724708414, 0.022370117281166512]),
    ([0.044931724169917836, -0.38568790232823275, -0.027403510534931667],
     [-0.013757611582976916, -0.5666209441548982, 0.03355296950451035]),
]


@pytest.mark.parametrize("at_insertion", [True, False])
def test_field_variants_are_the_cold_solves_candidates(knee, at_insertion):
    """With the distances from one endpoint read from its field, the shortest graph path and its
    local variants are those cable_candidates searches from both endpoints."""
    graph, _ = union_graph_of(knee)
    for O, I in CABLES:
        O, I = np.array(O), np.array(I)
        field = distance_field(graph, I if at_insertion else O, at_insertion=at_insertion)
        got = field_variants(graph, field, O if at_insertion else I, 8)
        want = cable_candidates(graph, O, I, count=1, variants=8)
        assert len(got) == len(want) > 1
        assert np.allclose([c.length for c in got], [c.length for c in want], rtol=1e-12, atol=0.0)
        assert {tuple(c.nodes) for c in got} == {tuple(c.nodes) for c in want}
        assert np.allclose(got[0].points[[0, -1]], [O, I])


def test_field_variants_of_a_clear_segment_is_the_segment(knee):
    graph, _ = union_graph_of(knee)
    femur, _ = knee
    top = femur.vertices[np.argmax(femur.vertices[:, 1])]
    O, I = top + [0.0, 0.05, 0.0], top + [0.03, 0.06, 0.0]
    field = distance_field(graph, I, at_insertion=True)
    (only,) = field_variants(graph, field, O, 8)
    assert only.contacts == () and only.length == pytest.approx(np.linalg.norm(I - O), rel=1e-15)


def test_field_variants_refuses_a_bad_endpoint(knee):
    graph, _ = union_graph_of(knee)
    O, I = map(np.array, CABLES[0])
    field = distance_field(graph, I, at_insertion=True)
    with pytest.raises(InputError):
        field_variants(graph, field, [0.0, np.nan, 0.0], 8)
    with pytest.raises(InputError):
        field_variants(graph, field, [0.0, 1.0], 8)


def _length(O, I, A, U, t):
    X = np.concatenate([O[None], A + t[:, None] * U, I[None]])
    return float(np.linalg.norm(np.diff(X, axis=0), axis=1).sum())


def test_polish_reaches_the_convex_minimum(knee, femur):
    """polish's minimizer (compiled projected Newton on the edge parameters) against scipy's L-BFGS-B
    on the same convex function (the polyline's length over t in [0, 1]^k), from the graph path's nodes."""
    checked = 0
    scenes = [(union_graph_of(knee)[0], CABLES),
              (graph_of(femur), [([0.05, -0.2, 0.06], [-0.05, -0.3, -0.04]), ([0.06, -0.05, 0.0], [-0.04, -0.35, 0.02])])]
    for graph, cables in scenes:
        for O, I in cables:
            O, I = np.array(O), np.array(I)
            for cand in cable_candidates(graph, O, I, count=1, variants=4):
                inner = np.asarray(cand.nodes, np.int64)
                ends = graph.node_ends[inner]
                movable = ends[:, 0] != ends[:, 1]
                if not movable.any():
                    continue
                A, U = graph.V[ends[:, 0]], graph.V[ends[:, 1]] - graph.V[ends[:, 0]]
                t0 = graph.node_t[inner].astype(float)
                bounds = [(0.0, 1.0) if m else (t, t) for m, t in zip(movable, t0)]
                ref = minimize(lambda t: _length(O, I, A, U, t), t0, method="L-BFGS-B", bounds=bounds,
                               options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 2000})
                t = _taut_parameters(O, I, A, U, t0, np.flatnonzero(movable), cand.length)
                assert np.all((t >= 0.0) & (t <= 1.0)) and np.array_equal(t[~movable], t0[~movable])
                assert _length(O, I, A, U, t) <= ref.fun * (1.0 + 1e-9), (_length(O, I, A, U, t), ref.fun)
                # polish takes that minimum, or steps back towards the graph path while a free move from
                # O or to I would meet a face: never longer than the graph path
                assert polish(graph, O, I, cand).length <= cand.length + 1e-15
                checked += 1
    assert checked >= 10


@pytest.fixture(scope="module")
def two_spheres():
    """Two smooth convex meshes side by side: a 642-vertex sphere of radius 4 cm and a stretched one."""
    V, F = icosphere(3)
    return [wrapsim.Surface(V * 0.04, F, name="sphere_a"),
            wrapsim.Surface(V * [0.04, 0.052, 0.04] + [0.1, 0.02, 0.0], F, name="sphere_b")]


#: Origin motions (O, I, direction; 25 steps of 5 mm) over the two spheres whose length jumped by
#: 0.9-1.8 cm in one step on main at 61536db (the followed side of the first sphere kept after the
#: other side had become shorter).
CONVEX_MOTIONS = [
    ([-0.07247221407302612, 0.022606915125280857, 0.03413643776753344],
     [0.1834922657812303, -0.019177398317292635, -0.024007236810903054], [0.0, 0.6841975613389674, -0.7292967140045332]),
    ([-0.08555865780793555, -0.03513470502076629, -0.04005032872678148],
     [0.18524983234564224, 0.025524090983356576, 0.000275241626474706], [0.0, 0.6413946959631495, 0.767211081769769]),
    ([-0.09198055985931922, 0.03360791071041065, 0.0380978024196376],
     [0.16048974219478743, 0.004347503710976693, -0.003790917665002681], [0.0, 0.7550396127738713, -0.6556791769930493]),
]


@pytest.mark.parametrize("motion", range(len(CONVEX_MOTIONS)))
def test_warm_motions_over_two_convex_meshes_are_lipschitz(two_spheres, motion):
    O, I, d = (np.array(x) for x in CONVEX_MOTIONS[motion])
    results = [wrapsim.wrap(two_spheres, O, I)]
    for _ in range(25):
        O = O + 0.005 * d
        results.append(wrapsim.wrap(two_spheres, O, I, warm_start=results[-1]))
    assert all(r.status.ok for r in results)
    assert all(violations(r, two_spheres) == [] for r in results)
    jumps = lipschitz_violations(results)
    assert not jumps, [f"step {j.step}: dL {j.dL * 1e3:+.2f} mm in {j.bound * 1e3:.1f} mm" for j in jumps]


def test_both_endpoints_moving_over_two_bones(knee):
    """Both endpoints move every step (no still endpoint to keep a field of): still Lipschitz and
    valid; a field is built only while one endpoint stays put, and then once."""
    obstacles = list(knee)
    O, I = map(np.array, CABLES[1])
    results = [wrapsim.wrap(obstacles, O, I)]
    for k in range(8):
        O, I = O + [0.0, 0.004, 0.0], I + [0.0, -0.003, 0.0]
        results.append(wrapsim.wrap(obstacles, O, I, warm_start=results[-1]))
    assert all(r.status.ok and violations(r, obstacles) == [] for r in results)
    assert not lipschitz_violations(results)
    assert not any("watch_field" in r.diagnostics for r in results[1:])
    for k in range(4):  # now only the origin moves: one field of I, kept
        O = O + [0.0, 0.004, 0.0]
        results.append(wrapsim.wrap(obstacles, O, I, warm_start=results[-1]))
    assert not lipschitz_violations(results)
    built = ["watch_field" in r.diagnostics for r in results[-4:]]
    assert built.count(True) <= 1 and results[-1].warm.field is not None
    assert np.array_equal(results[-1].warm.field.source, I)


def test_contour_nodes_against_numpy(knee):
    """The compiled contour (nodes whose faces are some facing the viewer, some not) against the
    same rule written with numpy, from random viewpoints around the two bones."""
    from wrapsim import defaults
    from wrapsim.wrap.global_stage import _contour_nodes

    graph, _ = union_graph_of(knee)
    tol = defaults.GLOBAL_FACING_RTOL * graph.mean_edge_length
    rng = np.random.default_rng(0)
    lo, hi = graph.V.min(0) - 0.05, graph.V.max(0) + 0.05
    for X in rng.uniform(lo, hi, size=(50, 3)):
        h = np.einsum("fc,c->f", graph.face_normals, X) - graph.face_offsets
        pad = graph.node_faces < 0
        h_nodes = h[np.where(pad, 0, graph.node_faces)]
        facing = np.where(pad, -np.inf, h_nodes).max(axis=1) >= -tol
        away = np.where(pad, np.inf, h_nodes).min(axis=1) <= tol
        assert np.array_equal(_contour_nodes(graph.node_faces, graph.face_normals, graph.face_offsets, X, tol),
                              np.flatnonzero(facing & away))
