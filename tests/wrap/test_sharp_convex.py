"""Convex meshes with sharp edges (a box, the capped twin of a cylinder) are no smooth surfaces: the
interpolated-normal model's rounded path is longer than the polyhedral one and its tangents enter the
solid near a sharp edge, so the solver treats them like non-convex meshes (issue 9)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

import wrapsim
from invariants import SteinerBound, muscle_cases, shell_cases, shortest_allowance, violations


def _box(subdivisions: int) -> wrapsim.Surface:
    m = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    for _ in range(subdivisions):
        m = m.subdivide()
    return wrapsim.Surface(m.vertices, m.faces, name=f"box{subdivisions}")


def test_smoothness_of_the_builtin_and_sharp_meshes():
    assert wrapsim.load_surface("sphere-162").is_smooth_convex
    assert wrapsim.load_surface("ellipsoid").is_smooth_convex
    box = _box(0)
    assert box.is_convex and not box.is_smooth_convex
    assert box.max_turning_angle == pytest.approx(math.pi / 2)
    cylinder = wrapsim.Cylinder(0.3).to_mesh(2)
    assert cylinder.is_convex and not cylinder.is_smooth_convex


@pytest.mark.parametrize("subdivisions", [0, 2])
def test_a_cable_over_a_box_edge_is_the_unfolded_straight_line(subdivisions):
    """O in front of the face x = 0.5, I above the top face z = 0.5: the shortest cable bends over the
    edge x = z = 0.5; unfolding the two faces makes it straight, so its length is
    min over the edge point E of |O - E| + |E - I| (by hand: a one-dimensional minimum)."""
    box = _box(subdivisions)
    O, I = np.array([1.0, 0.1, 0.0]), np.array([-0.2, -0.1, 1.0])
    exact_edge = min(np.linalg.norm(np.array([0.5, y, 0.5]) - O) + np.linalg.norm(np.array([0.5, y, 0.5]) - I)
                     for y in np.linspace(-0.5, 0.5, 100001))
    r = wrapsim.wrap(box, O, I)
    assert r.status.ok and violations(r, box) == []
    assert r.length == pytest.approx(exact_edge, rel=2e-4)
    assert r.length >= exact_edge * (1 - 1e-9)  # no path is shorter than the polyhedral shortest
    assert r.segments and all(s.geodesic_length < 1e-3 for s in r.segments)  # it only touches the edge


def test_cables_over_a_capped_cylinder_are_valid_and_shortest():
    surface = wrapsim.Cylinder(0.3).to_mesh(2)
    rng = np.random.default_rng(11)
    cases = shell_cases(surface, 15, rng) + muscle_cases(surface, 15, rng)
    bound = SteinerBound(surface)
    for O, I in cases:
        r = wrapsim.wrap(surface, O, I)
        assert r.status.ok, r.failure
        assert violations(r, surface) == []
        assert r.length <= shortest_allowance(r, bound(O, I).length)
