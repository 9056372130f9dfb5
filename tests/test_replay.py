"""Replaying logs made on analytic shapes: the shape is rebuilt from the log's description."""

from __future__ import annotations

import numpy as np
import pytest

import wrapsim
from wrapsim.analysis.replay import replay
from wrapsim.cli import main
from wrapsim.envs.wrap_env import WrapEnv
from wrapsim.errors import LogError
from wrapsim.logs import read_log

#: A shape with every parameter off its default (centre, rotation), so a lost one shows.
ROTATION = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _episode(tmp_path, shape, steps: int = 6, metadata=None, monkeypatch=None):
    if metadata is not None:
        original = WrapEnv._metadata
        monkeypatch.setattr(WrapEnv, "_metadata", lambda self: metadata(original(self)))
    env = WrapEnv(shape, motion="tangent", log_dir=tmp_path)
    env.reset(seed=3)
    for _ in range(steps):
        env.step(None)
    env.close()
    return next(tmp_path.glob("*.mcap"))


@pytest.mark.parametrize("shape", [
    wrapsim.Ellipsoid((1.0, 0.75, 0.5), (0.1, -0.2, 0.05), ROTATION),
    wrapsim.Torus(1.0, 0.4, (0.0, 0.0, 0.2)),
], ids=["ellipsoid", "torus"])
def test_a_log_on_an_analytic_shape_replays_exactly(tmp_path, capsys, shape):
    path = _episode(tmp_path, shape)
    assert read_log(path).metadata["surface"]["description"]["kind"] == type(shape).__name__.lower()
    report = replay(path)
    assert report.exact and report.steps == 6 and report.max_length_difference == 0.0
    assert main(["replay", str(path)]) == 0
    assert "lengths identical" in capsys.readouterr().out


def test_replay_refuses_another_shape_or_a_mesh(tmp_path):
    path = _episode(tmp_path, wrapsim.Sphere(1.0, (0.0, 0.1, 0.0)), steps=2)
    with pytest.raises(LogError, match="made on Sphere"):
        replay(path, wrapsim.Sphere(1.5, (0.0, 0.1, 0.0)))
    with pytest.raises(LogError, match="analytic shape"):
        replay(path, wrapsim.load_surface("sphere-162"))
    assert replay(path, wrapsim.Sphere(1.0, (0.0, 0.1, 0.0))).exact  # the same shape, given


def test_replay_without_a_shape_description(tmp_path, monkeypatch):
    def drop(meta):
        meta["surface"].pop("description")
        return meta

    path = _episode(tmp_path, wrapsim.Sphere(1.0), steps=2, metadata=drop, monkeypatch=monkeypatch)
    with pytest.raises(LogError, match="does not describe its analytic shape"):
        replay(path)


def test_replay_of_an_unreadable_shape_description(tmp_path, monkeypatch):
    def spoil(meta):
        meta["surface"]["description"] = {"kind": "cone", "radius": 1.0}
        return meta

    path = _episode(tmp_path, wrapsim.Sphere(1.0), steps=2, metadata=spoil, monkeypatch=monkeypatch)
    with pytest.raises(LogError, match="cannot be read.*cone"):
        replay(path)
