"""Loading as a user meets it: STL welded on load, inside-out meshes refused or flipped."""

import numpy as np
import pytest
import trimesh
from conftest import bone_path

import wrapsim
from wrapsim.mesh import weld_coincident
from wrapsim.mesh.builtin import icosphere
from wrapsim.mesh.measures import signed_volume
from wrapsim.mesh.validation import check_mesh


def test_plain_stl_of_a_closed_bone_loads_without_repair(tmp_path, femur):
    path = tmp_path / "femur.stl"
    trimesh.Trimesh(np.array(femur.vertices), np.array(femur.faces), process=False).export(path)
    s = wrapsim.load_surface(path)
    # STL keeps 3 corners per face; welding restores the shared vertices exactly.
    assert s.n_vertices == femur.n_vertices and s.n_faces == femur.n_faces
    assert s.repair_report.welded_vertices == 3 * femur.n_faces - femur.n_vertices
    # float32 coordinates in STL: positions within float32 round-off of the original.
    np.testing.assert_allclose(s.vertices, femur.vertices, rtol=0, atol=1e-7 * np.abs(femur.vertices).max())
    np.testing.assert_array_equal(s.faces, femur.faces)
    assert s.volume > 0


def test_weld_hand_made_case():
    # Two triangles sharing an edge, stored STL-style with 6 corners; vertex order = first occurrence.
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    F = np.arange(6).reshape(2, 3)
    W, G, welded = weld_coincident(V, F)
    np.testing.assert_array_equal(W, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    np.testing.assert_array_equal(G, [[0, 1, 2], [1, 3, 2]])
    assert welded == 2


def test_signed_volume_of_the_corner_tetrahedron():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])  # outward
    assert signed_volume(V, F) == pytest.approx(1 / 6, rel=1e-14)
    assert signed_volume(V, F[:, ::-1]) == pytest.approx(-1 / 6, rel=1e-14)
    assert signed_volume(V + 1e3, F) == pytest.approx(1 / 6, rel=1e-9)  # centroid-relative: no cancellation


def test_inside_out_mesh_is_refused():
    V, F = icosphere(2)
    with pytest.raises(wrapsim.MeshError, match=r"inside out: .* got an enclosed volume of -4\.\d+ .*repair=True"):
        check_mesh(V, F[:, ::-1].copy())
    with pytest.raises(wrapsim.MeshError, match="inside out"):
        wrapsim.load_surface((V, F[:, ::-1]))


def test_inside_out_mesh_is_flipped_under_repair(tmp_path):
    V, F = icosphere(2)
    path = tmp_path / "inside_out.obj"
    trimesh.Trimesh(V, F[:, ::-1], process=False).export(path)
    s = wrapsim.load_surface(path, repair=True)
    report = s.repair_report
    assert report.inside_out and report.flipped_faces == len(F)
    assert "flipped 320 faces to a consistent outward winding (the mesh was inside out)" in str(report)
    good = wrapsim.Surface(V, F)
    assert s.volume == pytest.approx(good.volume, rel=1e-6)
    # Outside is outside again: a point at radius 2 has signed distance ~ +1.
    assert s.signed_distance([0, 0, 2.0]) > 0.9 and s.signed_distance([0, 0, 0.5]) < 0
    np.testing.assert_allclose(s.face_normals, good.face_normals, atol=1e-6)


def test_bad_vertex_arrays_are_mesh_errors():
    with pytest.raises(wrapsim.MeshError, match="vertices must be an \\(n, 3\\) array of numbers; got list"):
        wrapsim.Surface([["a", "b", "c"]], [[0, 0, 0]])


@pytest.mark.parametrize("bad", [-1, 1.5, True, "1"])
def test_subdivided_levels_checked(bad):
    with pytest.raises(wrapsim.InputError, match="levels must be a non-negative integer"):
        wrapsim.load_surface("sphere-162").subdivided(bad)


def test_bone_as_vtp_needs_no_report():
    s = wrapsim.load_surface(bone_path("femur_r"))
    assert s.repair_report is None and s.volume > 0
