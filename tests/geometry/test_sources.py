"""Heat sources on plain arrays: one-rings (built or reused from the Laplacian's pattern) and anchors."""

import numpy as np
import scipy.sparse as sp

from wrapsim.geometry import operators as ops
from wrapsim.geometry.sources import OneRing, point_source

V_TET = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
F_TET = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_one_ring_of_the_corner_tetrahedron():
    ring = OneRing(V_TET, F_TET)
    src = ring.vertex(0)
    np.testing.assert_array_equal(src.anchors, [1, 2, 3])
    np.testing.assert_allclose(src.anchor_distances, [1, 1, 1], rtol=1e-15)
    far = ring.vertex(1)
    np.testing.assert_array_equal(far.anchors, [0, 2, 3])
    np.testing.assert_allclose(far.anchor_distances, [1, np.sqrt(2), np.sqrt(2)], rtol=1e-15)
    both = ring.vertex_set(np.array([0, 1]))  # distance to the nearer of 0 and 1: 1 for 2 and 3
    np.testing.assert_array_equal(both.anchors, [2, 3])
    np.testing.assert_allclose(both.anchor_distances, [1, 1], rtol=1e-15)


def test_pattern_reuse_matches_and_bad_patterns_fall_back():
    L = ops.cotangent_laplacian(V_TET, F_TET)
    built, reused = OneRing(V_TET, F_TET), OneRing(V_TET, F_TET, pattern=L)
    np.testing.assert_array_equal(built.indptr, reused.indptr)
    np.testing.assert_array_equal(built.indices, reused.indices)
    wrong = OneRing(V_TET, F_TET, pattern=sp.identity(4, format="csr"))  # no edges at all: rebuilt
    np.testing.assert_array_equal(wrong.indices, built.indices)


def test_point_source_anchors_are_straight_distances():
    src = point_source(V_TET, F_TET, 3, np.array([1, 1, 1]) / 3)
    centroid = V_TET[[1, 2, 3]].mean(axis=0)
    np.testing.assert_allclose(src.anchor_distances, np.linalg.norm(V_TET[[1, 2, 3]] - centroid, axis=1))
    assert not src.at_source.any()
