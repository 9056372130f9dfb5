"""Verification of paths (wrapsim.wrap.verify): free-segment depths against hand-computed cube
geometry, the dip allowance's neighbourhood rule against a brute-force scan."""

from __future__ import annotations

import numpy as np
import pytest

import wrapsim
from wrapsim import defaults
from wrapsim.wrap.verify import face_sagitta, free_segment_depth, ring_sagitta

from conftest import bone_path


@pytest.fixture(scope="module")
def cube():
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    return wrapsim.Surface(np.asarray(box.vertices), np.asarray(box.faces), name="cube")


def test_deep_corner_cut_is_measured(cube):
    # (Tilted a little in y: no segment parallel to a face.)  The segment x + z = 0.5 cuts the corner region of the edge x = z = 0.5 from (0.5, 0, 0)
    # to (0, 0, 0.5): its middle (0.25, 0, 0.25) is 0.25 from the faces x = 0.5 and z = 0.5.
    depth, allowed = free_segment_depth(cube, np.array([0.6, -0.05, -0.1]), np.array([-0.1, 0.05, 0.6]),
                                        a_outside=True)
    assert depth == pytest.approx(0.25, rel=1e-9)
    assert allowed < depth


def test_shallow_corner_cut_is_bounded_without_sampling(cube):
    # x + z = 0.98: enters at x = 0.5 (t = 0.1 / 0.22), leaves at z = 0.5 (t = 0.12 / 0.22); 0.01 deep
    # at its middle, a stretch shorter than twice the dip floor: reported at its bound (half the stretch).
    a, b = np.array([0.6, -0.05, 0.38]), np.array([0.38, 0.05, 0.6])
    depth, allowed = free_segment_depth(cube, a, b, a_outside=True)
    half = 0.5 * (0.02 / 0.22) * np.linalg.norm(b - a)
    assert 2 * half < defaults.FREE_SEGMENT_DIP_FLOOR * cube.mean_edge_length
    assert 0.01 <= depth <= half * (1 + 1e-9)
    assert allowed == pytest.approx(defaults.FREE_SEGMENT_DIP_FLOOR * cube.mean_edge_length)


def test_segment_outside_has_no_depth(cube):
    assert free_segment_depth(cube, np.array([0.6, -1.0, 0.0]), np.array([0.7, 1.0, 0.1])) == (0.0, 0.0)


def test_ring_sagitta_is_the_smallest_around_each_face():
    s = wrapsim.load_surface(bone_path("humerus_rv"))
    ring, own = ring_sagitta(s), face_sagitta(s)
    F = s.faces
    rng = np.random.default_rng(3)
    for f in rng.choice(len(F), 40, replace=False):
        around = np.flatnonzero(np.isin(F, F[f]).any(axis=1))  # faces sharing a vertex with f
        assert ring[f] == own[around].min()
    assert np.all(ring <= own)


def test_nearest_faces_match_the_locator():
    """The compiled nearest-face distances against the point locator's exact closest points."""
    from wrapsim.wrap.verify import nearest_faces

    s = wrapsim.load_surface(bone_path("pelvis_rv"))
    rng = np.random.default_rng(8)
    c, R = s.vertices.mean(axis=0), np.linalg.norm(s.vertices - s.vertices.mean(axis=0), axis=1).max()
    X = c + rng.uniform(-1.2 * R, 1.2 * R, (60, 3))
    d, faces = nearest_faces(s, X)
    for x, dk, fk in zip(X, d, faces):
        p = s.closest_point(x)
        assert dk == pytest.approx(np.linalg.norm(p.xyz - x), rel=1e-9, abs=1e-12)
        assert 0 <= fk < s.n_faces
