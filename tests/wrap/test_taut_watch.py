"""The warm step's watch for a shorter path (wrapsim.wrap.solver._Solver._watch, issue 9 §4).

A shortest path's length is 1-Lipschitz in its endpoints; a followed branch
that becomes longer than another path must hand over where the lengths meet.
Checked here:

- the global stage's distance field against scipy's Dijkstra on the same
  graph, and its per-step bound against a brute-force minimum over the nodes;
- the bound is a path outside the bone (independent validity checker);
- warm motions on the bones: every warm result is as short as the
  independent Steiner bound allows (not only the cold ones), and 1-Lipschitz;
- a pelvis normal motion whose followed branch used to end 31 mm longer than
  the shortest path (a jump of -31 mm in one 10 mm step).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

import wrapsim
from invariants import MOTIONS, SteinerBound, lipschitz_violations, shell_cases, shortest_allowance, violations, warm_motion
from wrapsim.wrap.cache import graph_of
from wrapsim.wrap.global_stage import distance_field, field_bound, field_path, segments_clear

MESHES = Path(__file__).resolve().parents[1] / "data" / "meshes"
STEP = 0.01  # the paper's motions: 0.5 m/s x 0.02 s


@pytest.fixture(scope="module")
def pelvis():
    return wrapsim.load_surface(MESHES / "pelvis_rv.vtp")


def visible_nodes(g, X, contour_only=False):
    """Nodes joined to X by a segment (from just off the node) that touches no face; with
    ``contour_only``, those with faces both facing X and facing away (the silhouette seen from X)."""
    d = X - g.nodes
    n = np.linalg.norm(d, axis=1)
    start = g.nodes + (1e-6 * g.mean_edge_length / n)[:, None] * d
    keep = segments_clear(g.V, g.F, g.centroids, g.radii, start, np.broadcast_to(X, start.shape).copy())
    if contour_only:
        tri = g.V[g.F]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        height = np.einsum("ij,ij->i", normal / np.linalg.norm(normal, axis=1, keepdims=True), X - tri[:, 0])
        faces = g.node_faces
        h = np.where(faces >= 0, height[np.maximum(faces, 0)], np.nan)
        tol = 1e-9 * g.mean_edge_length
        keep &= (np.nanmax(h, axis=1) >= -tol) & (np.nanmin(h, axis=1) <= tol)
    return np.flatnonzero(keep), n


def test_distance_field_is_dijkstra_from_the_visible_nodes(femur):
    g = graph_of(femur)
    I = femur.vertices.mean(axis=0) + np.array([0.0, 0.0, 1.5]) * np.ptp(femur.vertices, axis=0).max()
    field = distance_field(g, I, at_insertion=True)
    # scipy on the same moves plus a virtual source joined to the silhouette nodes I sees
    src, n = visible_nodes(g, I, contour_only=True)
    N = g.n_nodes
    A = sp.coo_matrix((g.weights, (g.rows, g.cols)), shape=(N + 1, N + 1)).tocsr()
    A = A + A.T + sp.coo_matrix((n[src], (np.full(len(src), N), src)), shape=(N + 1, N + 1)).tocsr()
    ref = dijkstra(A, directed=True, indices=N)[:N]
    reach = np.isfinite(ref)
    assert reach.mean() > 0.99
    np.testing.assert_allclose(field.dist, ref, rtol=1e-9, atol=1e-12)
    # pred chains walk back to a node joined to I with the distances adding up
    x = int(np.argmax(np.where(reach, ref, -1)))
    total, node = 0.0, x
    while field.pred[node] >= 0:
        total += np.linalg.norm(g.nodes[node] - g.nodes[field.pred[node]])
        node = field.pred[node]
    total += np.linalg.norm(g.nodes[node] - I)
    assert total == pytest.approx(field.dist[x], rel=1e-9)


def test_field_bound_is_the_least_clear_move(femur):
    g = graph_of(femur)
    rng = np.random.default_rng(4)
    cases = shell_cases(femur, 6, rng)
    for O, I in cases:
        field = distance_field(g, I, at_insertion=True)
        found = field_bound(g, field, O)
        src, n = visible_nodes(g, O, contour_only=True)
        best = float(np.min(n[src] + field.dist[src]))
        assert found is not None
        assert found[0] == pytest.approx(best, rel=1e-9)
        assert field_bound(g, field, O, below=best * (1 - 1e-9)) is None
        assert field_bound(g, field, O, below=best * (1 + 1e-9))[0] == pytest.approx(best, rel=1e-12)
        path = field_path(g, field, O)
        np.testing.assert_allclose(path.points[0], O)
        np.testing.assert_allclose(path.points[-1], I)
        assert path.length == pytest.approx(best, rel=1e-9)
        # the field from O gives the same path length from the other end
        back = field_bound(g, distance_field(g, O, at_insertion=False), I)
        assert back[0] == pytest.approx(best, rel=1e-6)


def test_field_bound_is_a_path_outside_the_bone(femur):
    """The bound is a real path: its pieces off the surface stay outside (winding numbers of samples)."""
    from invariants.geometry import triangle_distance, triangles, winding_number

    g = graph_of(femur)
    T = triangles(femur.vertices, femur.faces)
    h = femur.mean_edge_length
    for O, I in shell_cases(femur, 4, np.random.default_rng(8)):
        field = distance_field(g, O, at_insertion=False)
        cand = field_path(g, field, I)
        assert cand.length >= np.linalg.norm(I - O)
        t = np.linspace(0.0, 1.0, 21)[1:-1, None]
        pts = cand.points
        samples = np.concatenate([a + t * (b - a) for a, b in zip(pts[:-1], pts[1:])])
        inside = winding_number(samples, T) > 0.5
        # points on faces (on-surface moves) may count either way: inside means deeper than round-off
        depth = triangle_distance(samples[inside], T) if inside.any() else np.zeros(0)
        assert depth.size == 0 or depth.max() < 1e-6 * h, depth.max()


@pytest.mark.parametrize("bone", ["femur_r", "humerus_rv"])
def test_warm_results_are_as_short_as_cold_ones(femur, bone):
    """Every warm step's length, not only the cold start's, is within the shortest-path allowance of
    the independent Steiner bound; and the motion is 1-Lipschitz and valid."""
    surface = femur if bone == "femur_r" else wrapsim.load_surface(MESHES / f"{bone}.vtp")
    bound = SteinerBound(surface)
    rng = np.random.default_rng(77)
    firsts = [r for r in (wrapsim.wrap(surface, O, I) for O, I in shell_cases(surface, 3, rng))
              if r.status.ok and r.segments][:2]
    assert firsts
    over, bad = [], []
    for first in firsts:
        for kind in MOTIONS:
            results, _ = warm_motion(surface, first, kind, 10, STEP)
            assert all(r.status.ok for r in results), [r.status for r in results]
            bad += [f"{kind}: {j.dL * 1e3:+.2f} mm over {j.bound * 1e3:.1f}" for j in lipschitz_violations(results)]
            for k, r in enumerate(results[1:], 1):
                assert not violations(r, surface, check_polylines=False), (kind, k)
                b = bound(r.origin, r.insertion).length
                if r.length > shortest_allowance(r, b):
                    over.append(f"{kind} step {k}: L {r.length:.5f} vs bound {b:.5f}")
    assert not bad and not over, (bad[:3], over[:3])


def test_pelvis_normal_motion_hands_over_where_the_lengths_meet(pelvis):
    """bench_taut (seed 9001) pelvis normal motion: the followed branch became longer than the shortest
    path and ended at step 17, 31 mm longer (-31 mm in a 10 mm step).  Now every step is within the
    shortest-path allowance of the Steiner bound and the motion is 1-Lipschitz."""
    O = np.array([-0.2968265429138701, 0.03697755597891836, 0.21031646842270613])
    I = np.array([0.050402662609508736, 0.025796926999531178, -0.11488860155185737])
    first = wrapsim.wrap(pelvis, O, I)
    assert first.status.ok and first.segments
    results, _ = warm_motion(pelvis, first, "normal", 25, STEP)
    assert all(r.status.ok for r in results)
    jumps = lipschitz_violations(results)
    assert not jumps, [(j.step, j.dL) for j in jumps]
    bound = SteinerBound(pelvis)
    for k in (10, 14, 17, 20):
        r = results[k]
        assert r.length <= shortest_allowance(r, bound(r.origin, r.insertion).length), k


def test_pelvis_cold_case_finds_the_taut_shortest_variant(pelvis):
    """bench_taut's pelvis muscle case (seed 9001) was 1.57 % over the Steiner bound: the graph's
    shortest path (2 Steiner points per edge) pulled taut is longer than a variant 0.7 % longer in
    the graph.  With the local variants pulled taut the cold solve is within the allowance."""
    O = np.array([-0.07580503493880365, -0.05306852326013607, 0.026134847176965056])
    I = np.array([-0.0525303447918327, -0.09534219434234656, 0.06721130839905366])
    r = wrapsim.wrap(pelvis, O, I)
    assert r.status.ok and not violations(r, pelvis)
    assert r.length <= shortest_allowance(r, SteinerBound(pelvis)(O, I).length)
    assert r.length <= 1.005 * SteinerBound(pelvis)(O, I).length


def test_variants_are_distinct_paths_outside_the_bone(pelvis):
    from invariants.geometry import triangle_distance, triangles, winding_number
    from wrapsim.wrap.global_stage import cable_candidates

    g = graph_of(pelvis)
    T = triangles(pelvis.vertices, pelvis.faces)
    for O, I in shell_cases(pelvis, 3, np.random.default_rng(12)):
        best = cable_candidates(g, O, I, count=1)
        cands = cable_candidates(g, O, I, count=1, variants=4)
        assert 1 < len(cands) <= 5
        assert min(c.length for c in cands) == pytest.approx(best[0].length, rel=1e-12)
        assert len({tuple(c.nodes) for c in cands}) == len(cands)
        for c in cands:
            assert c.length <= best[0].length * (1 + wrapsim.defaults.GLOBAL_VARIANT_EXCESS) + 1e-12
            assert c.length == pytest.approx(np.linalg.norm(np.diff(c.points, axis=0), axis=1).sum(), rel=1e-12)
            t = np.linspace(0.0, 1.0, 11)[1:-1, None]
            samples = np.concatenate([a + t * (b - a) for a, b in zip(c.points[:-1], c.points[1:])])
            inside = winding_number(samples, T) > 0.5
            if inside.any():
                assert triangle_distance(samples[inside], T).max() < 1e-6 * pelvis.mean_edge_length


def test_reroute_keeps_a_path_or_refuses_a_blocked_one(femur):
    from wrapsim.wrap.global_stage import cable_candidates, reroute

    g = graph_of(femur)
    O, I = shell_cases(femur, 1, np.random.default_rng(3))[0]
    c = cable_candidates(g, O, I, count=1)[0]
    again = reroute(g, O, I, c.nodes)
    assert again.length == pytest.approx(c.length, rel=1e-12)
    np.testing.assert_array_equal(again.nodes, c.nodes)
    # O moved round the bone: the first free move is clear from some places, crosses it from others
    centre = femur.vertices.mean(axis=0)
    x = g.nodes[c.nodes[0]]
    outcomes = set()
    for d in np.random.default_rng(5).normal(size=(12, 3)):
        far = centre + 1.5 * np.linalg.norm(O - centre) * d / np.linalg.norm(d)
        clear = segments_clear(g.V, g.F, g.centroids, g.radii, (x + 1e-9 * (far - x))[None], far[None])[0]
        assert (reroute(g, far, I, c.nodes) is None) == (not clear)
        outcomes.add(bool(clear))
    assert outcomes == {True, False}
    assert reroute(g, O, I, []) is None
