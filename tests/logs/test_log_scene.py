"""/wrap/scene: foxglove.SceneUpdate JSON with the mesh once, then the path and contact points."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest
from log_helpers import METADATA
from mcap.reader import SeekingReader

from wrapsim.logs import SCENE_TOPIC, SCENE_UPDATE_SCHEMA, LogWriter, schema_errors
from wrapsim.logs import scene as sc

# Field names of Foxglove's JSON schemas (foxglove/schemas, schemas/jsonschema/*.json), by message type.
FOXGLOVE_FIELDS = {
    "SceneUpdate": {"deletions", "entities"},
    "SceneEntity": {"timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows", "cubes",
                    "spheres", "cylinders", "lines", "triangles", "texts", "models"},
    "LinePrimitive": {"type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"},
    "SpherePrimitive": {"pose", "size", "color"},
    "TriangleListPrimitive": {"pose", "points", "color", "colors", "indices"},
    "Pose": {"position", "orientation"},
    "Time": {"sec", "nsec"},
}


def scene_messages(path):
    with open(path, "rb") as f:
        return [json.loads(m.data) for _, _, m in SeekingReader(f).iter_messages(topics=[SCENE_TOPIC])]


@pytest.fixture(scope="module")
def episode(tmp_path_factory, ellipsoid):
    path = tmp_path_factory.mktemp("scene") / "ep.mcap"
    rng = np.random.default_rng(2)
    paths = [rng.normal(size=(n, 3)) * 0.05 for n in (66, 2, 10)]
    with LogWriter(path, METADATA) as w:
        w.write_scene(0.0, path_points=paths[0], entry=paths[0][1], exit=paths[0][-2], mesh=ellipsoid)
        w.write_scene(0.02, path_points=paths[1])  # no contact
        w.write_scene(1.5, path_points=paths[2], entry=paths[2][1], exit=paths[2][-2])
    return path, paths, scene_messages(path)


def _check_fields(value, kind):
    assert set(value) <= FOXGLOVE_FIELDS[kind], (kind, set(value) - FOXGLOVE_FIELDS[kind])


def test_messages_use_foxglove_names_and_conventions(episode):
    _, _, messages = episode
    validator = jsonschema.Draft202012Validator(SCENE_UPDATE_SCHEMA)
    for message in messages:
        assert schema_errors(message, SCENE_UPDATE_SCHEMA) == []
        validator.validate(message)
        _check_fields(message, "SceneUpdate")
        for entity in message["entities"]:
            _check_fields(entity, "SceneEntity")
            _check_fields(entity["timestamp"], "Time")
            assert entity["frame_id"] == "world"
            assert entity["lifetime"] == {"sec": 0, "nsec": 0}
            for line in entity["lines"]:
                _check_fields(line, "LinePrimitive")
                assert line["type"] == 0  # LINE_STRIP
            for sphere in entity["spheres"]:
                _check_fields(sphere, "SpherePrimitive")
                _check_fields(sphere["pose"], "Pose")
                assert set(sphere["pose"]["orientation"]) == {"x", "y", "z", "w"}
                assert set(sphere["color"]) == {"r", "g", "b", "a"}
            for triangles in entity["triangles"]:
                _check_fields(triangles, "TriangleListPrimitive")


def test_mesh_is_sent_once_then_only_the_path(episode, ellipsoid):
    _, _, messages = episode
    assert [[e["id"] for e in m["entities"]] for m in messages] == [["surface", "path"], ["path"], ["path"]]
    (triangles,) = messages[0]["entities"][0]["triangles"]
    assert len(triangles["points"]) == ellipsoid.n_vertices
    assert triangles["indices"] == ellipsoid.faces.ravel().tolist()
    V = np.array([[p["x"], p["y"], p["z"]] for p in triangles["points"]])
    assert np.abs(V - ellipsoid.vertices).max() <= sc.SCENE_QUANTUM / 2 * (1 + 1e-6)


def test_path_points_and_contact_spheres(episode, ellipsoid):
    _, paths, messages = episode
    for message, P in zip(messages, paths):
        path_entity = message["entities"][-1]
        (line,) = path_entity["lines"]
        got = np.array([[p["x"], p["y"], p["z"]] for p in line["points"]])
        # coordinates are rounded to the scene quantum (0.1 µm); the exact values are in /wrap/state
        assert got.shape == P.shape and np.abs(got - P).max() <= sc.SCENE_QUANTUM / 2 * (1 + 1e-6)
    spheres = [m["entities"][-1]["spheres"] for m in messages]
    assert [len(s) for s in spheres] == [2, 0, 2]
    centre = spheres[2][0]["pose"]["position"]
    assert np.allclose([centre["x"], centre["y"], centre["z"]], paths[2][1], atol=1e-7)
    diagonal = np.linalg.norm(ellipsoid.vertices.max(0) - ellipsoid.vertices.min(0))
    assert spheres[0][0]["size"]["x"] == pytest.approx(sc.CONTACT_DIAMETER_FRACTION * diagonal)
    assert spheres[0][0]["color"] != spheres[0][1]["color"]  # entry and exit are told apart


def test_timestamps_are_sec_and_nsec(episode):
    _, _, messages = episode
    stamps = [m["entities"][-1]["timestamp"] for m in messages]
    assert stamps == [{"sec": 0, "nsec": 0}, {"sec": 0, "nsec": 20_000_000}, {"sec": 1, "nsec": 500_000_000}]


def test_integer_mantissas_are_exact_multiples_of_the_quantum():
    P = np.array([[0.0, -1.23456789e-3, 4.5e2], [-0.0, 1e-9, -7.00000005e-8]])
    text = sc._points(P)
    assert "e-7" in text and "." not in text
    got = np.array([[p["x"], p["y"], p["z"]] for p in json.loads(text)])
    np.testing.assert_allclose(got, P, rtol=0, atol=sc.SCENE_QUANTUM / 2)


def test_contact_diameter_without_a_mesh_and_explicit(tmp_path):
    P = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]])
    for options, expected in (({}, 0.02 * 5.0), ({"contact_diameter": 0.25}, 0.25)):
        path = tmp_path / f"ep{len(options)}.mcap"
        with LogWriter(path, METADATA, **options) as w:
            w.write_scene(0.0, path_points=P, entry=P[0], exit=P[1])
        (message,) = scene_messages(path)
        assert message["entities"][0]["spheres"][0]["size"] == {"x": expected, "y": expected, "z": expected}
