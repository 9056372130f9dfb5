"""Every validation error, raised with counts and indices, and every repair."""

import numpy as np
import pytest
from conftest import bone_path

import wrapsim
from wrapsim.mesh.builtin import icosphere
from wrapsim.mesh.repair import repair_mesh
from wrapsim.mesh.validation import check_mesh

V_OCT = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
F_OCT = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])


def test_octahedron_is_valid():
    check_mesh(V_OCT, F_OCT)
    s = wrapsim.Surface(V_OCT, F_OCT)
    # Outward: every face normal points away from the origin.
    assert np.all(np.einsum("ij,ij->i", s.face_normals, V_OCT[F_OCT].mean(axis=1)) > 0)


def _raises(V, F, *fragments):
    with pytest.raises(wrapsim.MeshError) as info:
        wrapsim.Surface(V, F)
    for fragment in fragments:
        assert fragment in str(info.value), str(info.value)
    assert isinstance(info.value, ValueError)


def test_shape_errors():
    _raises(V_OCT[:, :2], F_OCT, "vertices must have shape (n, 3)", "(6, 2)")
    _raises(V_OCT, F_OCT[:, :2], "faces must have shape (m, 3)", "(8, 2)")
    _raises(V_OCT[:0], F_OCT[:0], "needs vertices and faces")
    _raises(V_OCT, F_OCT + 0.5, "integer vertex indices")


def test_float_faces_that_are_integers_are_accepted():
    wrapsim.Surface(V_OCT, F_OCT.astype(float))


def test_non_finite_coordinates():
    V = V_OCT.copy()
    V[3, 1] = np.nan
    V[5, 0] = np.inf
    _raises(V, F_OCT, "2 vertices have non-finite coordinates", "first: 3, 5")


def test_out_of_range_indices():
    F = F_OCT.copy()
    F[6, 2] = 6
    F[7, 0] = -1
    _raises(V_OCT, F, "2 faces have vertex indices outside [0, 5]", "first faces: 6, 7")


def test_repeated_indices():
    F = F_OCT.copy()
    F[2] = [1, 1, 4]
    _raises(V_OCT, F, "1 faces repeat a vertex index", "first: 2")


def test_unreferenced_vertices():
    _raises(np.vstack([V_OCT, [[5, 5, 5]]]), F_OCT, "1 vertices belong to no face", "first: 6")


def test_zero_area_faces():
    V = np.vstack([V_OCT, [[0.5, 0.5, 0.0]]])  # on the edge 0-2
    F = np.vstack([F_OCT[1:4], F_OCT[5:], [[0, 6, 4], [6, 2, 4], [6, 0, 5], [2, 6, 5], [0, 2, 6]]])
    _raises(V, F, "faces have zero area", "first: 10")


def test_non_manifold_edges():
    F = np.vstack([F_OCT, [[0, 4, 2]]])
    _raises(V_OCT, F, "3 non-manifold edges", "(0, 2); (0, 4); (2, 4)")


def test_open_boundary():
    _raises(V_OCT, F_OCT[1:], "the surface is open: 3 boundary edges", "(0, 2)")


def test_inconsistent_winding():
    F = F_OCT.copy()
    F[3] = F[3, [0, 2, 1]]
    _raises(V_OCT, F, "inconsistent winding: 4 faces", "first faces: 0, 2, 3, 7")


def test_non_manifold_vertex():
    # Two octahedra touching at one vertex: every edge is manifold, vertex 0 is not.
    V2 = V_OCT.copy()
    V2[:, 0] += 2.0  # second octahedron: its vertex 1 lands on the first's vertex 0
    F2 = F_OCT + 6
    F2[F2 == 7] = 0
    V = np.vstack([V_OCT, V2])
    F = np.vstack([F_OCT, F2])
    keep = np.ones(len(V), bool)
    keep[7] = False
    new = np.cumsum(keep) - 1
    _raises(V[keep], new[F], "1 non-manifold vertices", "first: 0")


def test_repair_merges_drops_and_reorients():
    V = np.vstack([V_OCT, V_OCT[2] + 1e-14])  # vertex 6 duplicates vertex 2
    F = F_OCT.copy()
    F[1] = [6, 1, 4]  # uses the duplicate
    F[3] = F[3, [0, 2, 1]]  # flipped
    F = np.vstack([F, F[0], [[0, 0, 1]]])  # a duplicate face and a repeated-index face
    with pytest.raises(wrapsim.MeshError):
        wrapsim.Surface(V, F)
    V2, F2, report = repair_mesh(V, F)
    check_mesh(V2, F2)
    assert report.merged_vertices == 1
    assert len(report.dropped_faces["duplicate"]) == 1 and report.dropped_faces["repeated-vertex"] == [9]
    assert report.flipped_faces == 1
    assert len(V2) == 6 and len(F2) == 8
    text = str(report)
    assert "merged 1 duplicate vertices" in text and "flipped 1 faces" in text


def test_repair_flips_inside_out_meshes():
    V2, F2, report = repair_mesh(V_OCT, F_OCT[:, [0, 2, 1]])
    assert report.flipped_faces == 8
    np.testing.assert_array_equal(np.sort(F2, axis=1), np.sort(F_OCT, axis=1))
    assert np.all(np.einsum("ij,ij->i", wrapsim.Surface(V2, F2).face_normals, V2[F2].mean(1)) > 0)


def test_repair_fills_holes():
    V, F = icosphere(2)
    V2, F2, report = repair_mesh(V, F[3:])
    check_mesh(V2, F2)
    assert report.filled_holes == 1 and report.added_faces >= 1


def test_repair_of_a_clean_mesh_changes_nothing():
    V2, F2, report = repair_mesh(V_OCT, F_OCT)
    assert not report.changed and str(report) == "repair: nothing to change"
    np.testing.assert_array_equal(F2, F_OCT)


def test_scapula_error_and_repair():
    path = bone_path("scapula_rv")
    with pytest.raises(wrapsim.MeshError, match="8 non-manifold edges"):
        wrapsim.load_surface(path)
    s = wrapsim.load_surface(path, repair=True)
    assert s.repair_report.dropped_faces == {"duplicate": s.repair_report.dropped_faces["duplicate"]}
    assert len(s.repair_report.dropped_faces["duplicate"]) == 3
    assert s.n_faces == 1595 - 3
    # The repaired bone is usable: distances are finite and grow away from the source.
    d = s.distance(0)
    assert np.all(np.isfinite(d)) and d.max() > 0.1


@pytest.mark.parametrize("name", ["femur_r", "tibia_r", "humerus_rv", "pelvis_rv"])
def test_clean_bones_load(name):
    s = wrapsim.load_surface(bone_path(name))
    assert s.name == name and s.repair_report is None
