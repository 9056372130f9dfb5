"""Real logs, written by the environment: every scene message validates against Foxglove's official schema."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest
from mcap.reader import SeekingReader

import wrapsim
from wrapsim.envs.wrap_env import WrapEnv
from wrapsim.logs import OBSTACLES_TOPIC, SCENE_TOPIC, SCENE_UPDATE_SCHEMA, read_log, validate_log
from wrapsim.logs.scene import SCENE_QUANTUM

OFFICIAL = jsonschema.Draft202012Validator(SCENE_UPDATE_SCHEMA)


@pytest.fixture(scope="module")
def sphere_642():
    return wrapsim.load_surface("sphere-642")


@pytest.mark.parametrize("obstacle", ["mesh", "analytic"])
def test_env_logs_validate_and_draw_the_obstacle(tmp_path, sphere_642, obstacle):
    surface = sphere_642 if obstacle == "mesh" else wrapsim.Sphere(1.0)
    env = WrapEnv(surface, motion="bitangent", log_dir=tmp_path)
    env.reset(seed=1)
    lengths = []
    for _ in range(55):  # 1.1 s at dt = 0.02 s: the obstacles are sent at 0 s and 1 s
        _, _, terminated, truncated, info = env.step(None)
        lengths.append(info["length"])
        if terminated or truncated:
            break
    path = env.log_path
    env.close()
    report = validate_log(path)
    assert report.ok, str(report)
    with open(path, "rb") as f:
        scenes = [(c.topic, json.loads(m.data)) for _, c, m in SeekingReader(f).iter_messages(
            topics=[SCENE_TOPIC, OBSTACLES_TOPIC])]
    for _, message in scenes:
        OFFICIAL.validate(message)
    obstacles = [m for topic, m in scenes if topic == OBSTACLES_TOPIC]
    assert len(obstacles) == (2 if len(lengths) >= 50 else 1)
    (entity,) = obstacles[0]["entities"]
    if obstacle == "mesh":
        assert len(entity["triangles"][0]["points"]) == sphere_642.n_vertices
    else:
        assert entity["spheres"][0]["size"] == {"x": 2.0, "y": 2.0, "z": 2.0}
    log = read_log(path)
    assert report.counts[SCENE_TOPIC] == len(log) == len(lengths) + 1  # a scene at every step, reset included
    np.testing.assert_array_equal(log.state["length"][1:], np.array(lengths, dtype=float))


def test_the_logged_cable_stays_on_the_surface_and_the_polyline_solver_is_built_once(tmp_path):
    """The cable drawn every step is the exact strip geodesic (its corners on the faces, its length the
    contact's geodesic length within the heat method's error) traced by one solver kept per surface."""
    surface = wrapsim.load_surface("sphere-642")
    env = WrapEnv(surface, motion="tangent", log_dir=tmp_path, reference=None)
    env.reset(seed=3)
    solver = None
    for _ in range(5):
        env.step(None)
        solver = solver or surface.__dict__["strip_geodesics"]
        assert surface.__dict__["strip_geodesics"] is solver  # not rebuilt per polyline
    result = env._shown
    path = env.log_path
    env.close()
    with open(path, "rb") as f:
        *_, last = (json.loads(m.data) for _, _, m in SeekingReader(f).iter_messages(topics=[SCENE_TOPIC]))
    points = np.array([[p["x"], p["y"], p["z"]] for p in last["entities"][0]["lines"][0]["points"]])
    quantum = SCENE_QUANTUM * np.sqrt(3)  # the scene rounds each coordinate to SCENE_QUANTUM
    np.testing.assert_allclose(points[0], result.origin, atol=quantum)
    np.testing.assert_allclose(points[-1], result.insertion, atol=quantum)
    inner = points[1:-1]
    distances = np.abs([surface.signed_distance(p) for p in inner])
    assert len(inner) >= 2 and distances.max() <= quantum
    drawn = np.linalg.norm(np.diff(inner, axis=0), axis=1).sum()
    assert drawn == pytest.approx(result.geodesic_length, rel=2e-2)  # heat-method length vs exact polyline
