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
