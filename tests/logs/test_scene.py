"""/wrap/scene and /wrap/obstacles: official foxglove.SceneUpdate JSON; obstacles drawn; the path and contacts."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from log_helpers import METADATA, steps
from mcap.reader import SeekingReader
from scipy.spatial.transform import Rotation

from wrapsim import Cylinder, Ellipsoid, Sphere, Torus
from wrapsim.errors import InputError
from wrapsim.logs import OBSTACLES_TOPIC, SCENE_TOPIC, SCENE_UPDATE_SCHEMA, LogWriter
from wrapsim.logs import scene as sc
from wrapsim.logs.foxglove_scene_update import SCENE_UPDATE_JSON

# The project's reference copy sits in ../shared beside the checkout (a worktree is one level deeper).
REFERENCE = next((p / "shared" / "reference" / "foxglove" / "SceneUpdate.json" for p in Path(__file__).resolve().parents[2:5]
                  if (p / "shared" / "reference" / "foxglove" / "SceneUpdate.json").exists()), Path("missing"))
#: The official schema, checked with a standard validator (jsonschema), independent of the writer's code.
OFFICIAL = jsonschema.Draft202012Validator(SCENE_UPDATE_SCHEMA)
R = Rotation.from_euler("xyz", [0.3, -0.7, 1.1]).as_matrix()


def messages(path, topic):
    with open(path, "rb") as f:
        return [json.loads(m.data) for _, _, m in SeekingReader(f).iter_messages(topics=[topic])]


@pytest.fixture(scope="module")
def obstacles(ellipsoid):
    return [ellipsoid, Sphere(0.02, (0.1, 0.0, 0.0)), Cylinder(0.01, (0.0, 0.1, 0.0), R),
            Ellipsoid((0.01, 0.02, 0.03), (0.0, 0.0, 0.1), R), Torus(0.03, 0.01, (0.1, 0.1, 0.1))]


@pytest.fixture(scope="module")
def episode(tmp_path_factory, obstacles):
    path = tmp_path_factory.mktemp("scene") / "ep.mcap"
    paths = []
    with LogWriter(path, METADATA, obstacles=obstacles) as w:
        for state, vo, vi, P in steps(4, 60):  # 60 steps of 0.02 s: 1.18 s, obstacles at 0 s and 1 s
            w.write_step(state, v_origin=vo, v_insertion=vi, path_points=P)
            paths.append((state, P))
    return path, paths


def test_embedded_schema_is_the_official_file():
    if not REFERENCE.exists():
        pytest.skip("reference copy ../shared/reference/foxglove/SceneUpdate.json not present")
    assert SCENE_UPDATE_JSON == REFERENCE.read_text()


def test_every_scene_message_validates_against_the_official_schema(episode):
    path, _ = episode
    found = messages(path, SCENE_TOPIC) + messages(path, OBSTACLES_TOPIC)
    assert len(found) == 62
    for message in found:
        OFFICIAL.validate(message)


def test_the_official_validator_rejects_what_foxglove_rejects():
    # the entity the old writer produced: no arrows/cubes/cylinders/models/texts arrays
    entity = json.loads(sc.path_entity(np.zeros((2, 3)), None, None, 0, 0.01))
    OFFICIAL.validate({"deletions": [], "entities": [entity]})
    for key in ("arrows", "cubes", "cylinders", "models", "texts"):
        bad = {k: v for k, v in entity.items() if k != key}
        with pytest.raises(jsonschema.ValidationError, match=key):
            OFFICIAL.validate({"deletions": [], "entities": [bad]})


def test_obstacles_sent_at_start_and_each_second(episode, obstacles):
    path, _ = episode
    found = messages(path, OBSTACLES_TOPIC)
    assert [m["entities"][0]["timestamp"] for m in found] == [{"sec": 0, "nsec": 0}, {"sec": 1, "nsec": 0}]
    ids = [e["id"] for e in found[0]["entities"]]
    assert ids == [f"obstacle-{i}" for i in range(len(obstacles))]
    kinds = [{kv["key"]: kv["value"] for kv in e["metadata"]}["kind"] for e in found[0]["entities"]]
    assert kinds == ["Surface", "Sphere", "Cylinder", "Ellipsoid", "Torus"]
    for a, b in zip(*[m["entities"] for m in found]):
        assert {**a, "timestamp": None} == {**b, "timestamp": None}


def _xyz(p):
    return np.array([p["x"], p["y"], p["z"]])


def _rotation(q):
    return Rotation.from_quat([q["x"], q["y"], q["z"], q["w"]]).as_matrix()


def test_each_obstacle_is_drawn_where_it_is(episode, obstacles):
    path, _ = episode
    surface, sphere, cylinder, ellipsoid, torus = messages(path, OBSTACLES_TOPIC)[0]["entities"]
    (tri,) = surface["triangles"]
    V = np.array([_xyz(p) for p in tri["points"]])
    # coordinates are rounded to the scene quantum (0.1 µm)
    assert np.abs(V - obstacles[0].vertices).max() <= sc.SCENE_QUANTUM / 2 * (1 + 1e-6)
    assert tri["indices"] == obstacles[0].faces.ravel().tolist()
    (s,) = sphere["spheres"]
    assert s["size"] == {"x": 0.04, "y": 0.04, "z": 0.04}
    np.testing.assert_allclose(_xyz(s["pose"]["position"]), [0.1, 0, 0], atol=1e-7)
    (c,) = cylinder["cylinders"]
    assert c["size"] == {"x": 0.02, "y": 0.02, "z": pytest.approx(sc.CYLINDER_LENGTH_RADII * 0.01)}
    # the primitive's z axis is the cylinder's axis (scipy's quaternion, independent of scene.quaternion)
    np.testing.assert_allclose(_rotation(c["pose"]["orientation"]), R, atol=1e-12)
    (e,) = ellipsoid["spheres"]
    assert [e["size"][k] for k in "xyz"] == pytest.approx([0.02, 0.04, 0.06])
    np.testing.assert_allclose(_rotation(e["pose"]["orientation"]), R, atol=1e-12)
    np.testing.assert_allclose(_xyz(e["pose"]["position"]), [0, 0, 0.1], atol=1e-7)
    (t,) = torus["triangles"]
    P = np.array([_xyz(p) for p in t["points"]]) - 0.1
    # every torus vertex is at tube distance `minor` from the ring of radius `major` (independent check)
    ring = np.hypot(P[:, 0], P[:, 1]) - 0.03
    np.testing.assert_allclose(np.hypot(ring, P[:, 2]), 0.01, atol=1e-6)
    assert len(t["indices"]) % 3 == 0 and max(t["indices"]) < len(P)


@pytest.mark.parametrize("seed", range(5))
def test_quaternion_matches_scipy(seed):
    M = Rotation.random(random_state=seed).as_matrix()
    q = sc.quaternion(M)
    np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), M, atol=1e-12)
    for diag in ([1, -1, -1], [-1, 1, -1], [-1, -1, 1]):  # trace -1: the three other branches
        np.testing.assert_allclose(Rotation.from_quat(sc.quaternion(np.diag(diag))).as_matrix(), np.diag(diag),
                                   atol=1e-12)


def test_path_points_and_contact_spheres(episode, obstacles):
    path, written = episode
    found = messages(path, SCENE_TOPIC)
    assert len(found) == len(written)
    for message, (state, P) in zip(found, written):
        (entity,) = message["entities"]
        assert entity["id"] == "path" and entity["frame_id"] == "world" and entity["lifetime"] == {"sec": 0, "nsec": 0}
        (line,) = entity["lines"]
        assert line["type"] == 0  # LINE_STRIP
        got = np.array([_xyz(p) for p in line["points"]])
        assert got.shape == P.shape and np.abs(got - P).max() <= sc.SCENE_QUANTUM / 2 * (1 + 1e-6)
        contact = not np.isnan(state["entry"]).any()
        assert len(entity["spheres"]) == (2 if contact else 0)
        if contact:
            np.testing.assert_allclose(_xyz(entity["spheres"][0]["pose"]["position"]), state["entry"], atol=1e-7)
            assert entity["spheres"][0]["color"] != entity["spheres"][1]["color"]  # entry and exit told apart
    corners = sc.obstacle_extent(obstacles)
    diagonal = np.linalg.norm(corners.max(0) - corners.min(0))
    size = next(m for m in found if m["entities"][0]["spheres"])["entities"][0]["spheres"][0]["size"]["x"]
    assert size == pytest.approx(sc.CONTACT_DIAMETER_FRACTION * diagonal)


def test_timestamps_are_sec_and_nsec(episode):
    path, _ = episode
    stamps = [m["entities"][0]["timestamp"] for m in messages(path, SCENE_TOPIC)]
    assert stamps[1] == {"sec": 0, "nsec": 20_000_000} and stamps[51] == {"sec": 1, "nsec": 20_000_000}


def test_integer_mantissas_are_exact_multiples_of_the_quantum():
    P = np.array([[0.0, -1.23456789e-3, 4.5e2], [-0.0, 1e-9, -7.00000005e-8]])
    text = sc._points(P)
    assert "e-7" in text and "." not in text
    got = np.array([_xyz(p) for p in json.loads(text)])
    np.testing.assert_allclose(got, P, rtol=0, atol=sc.SCENE_QUANTUM / 2)


def test_contact_diameter_without_obstacles_and_explicit(tmp_path):
    P = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]])
    for options, expected in (({}, 0.02 * 5.0), ({"contact_diameter": 0.25}, 0.25)):
        path = tmp_path / f"ep{len(options)}.mcap"
        with LogWriter(path, METADATA, **options) as w:
            w.write_scene(0.0, P, entry=P[0], exit=P[1])
        (message,) = messages(path, SCENE_TOPIC)
        OFFICIAL.validate(message)
        assert message["entities"][0]["spheres"][0]["size"] == {"x": expected, "y": expected, "z": expected}
        assert messages(path, OBSTACLES_TOPIC) == []


def test_obstacle_period(tmp_path, obstacles):
    path = tmp_path / "ep.mcap"
    with LogWriter(path, METADATA, obstacles=obstacles[1:2], obstacle_period=0.1) as w:
        for state, vo, vi, P in steps(0, 12):
            w.write_step(state, path_points=P)
    assert [m["entities"][0]["timestamp"]["nsec"] for m in messages(path, OBSTACLES_TOPIC)] == [0, 100_000_000,
                                                                                                  200_000_000]


@pytest.mark.parametrize("bad", [["not an obstacle"], [object()], "sphere", 3])
def test_bad_obstacles_are_refused(tmp_path, bad):
    with pytest.raises(InputError, match="obstacle"):
        LogWriter(tmp_path / "ep.mcap", METADATA, obstacles=bad)
    assert not (tmp_path / "ep.mcap").exists()


def test_bad_mesh_obstacle_is_refused(tmp_path):
    class Mesh:
        vertices = np.zeros((4, 3))
        faces = np.array([[0, 1, 9]])

    with pytest.raises(InputError, match="faces must index vertices 0..3"):
        LogWriter(tmp_path / "ep.mcap", METADATA, obstacles=[Mesh()])
