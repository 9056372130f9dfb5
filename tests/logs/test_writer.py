"""LogWriter refuses bad values and misuse (naming what is wrong) and writes nothing when it does."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from log_helpers import METADATA, make_state

from wrapsim import Sphere
from wrapsim.errors import InputError, LogError
from wrapsim.logs import LogWriter, read_log, validate_log

EMPTY = {"/wrap/state": 0, "/wrap/action": 0, "/wrap/scene": 0, "/wrap/obstacles": 0}


@pytest.fixture
def log(tmp_path):
    with LogWriter(tmp_path / "ep.mcap", METADATA, obstacles=[Sphere(1.0)]) as w:
        yield w


@pytest.fixture
def state():
    return make_state(np.random.default_rng(0), 1)


def test_a_bad_state_writes_nothing(log, state):
    state["length"] = np.inf
    with pytest.raises(InputError, match=r"state\.length must be finite"):
        log.write_state(state)
    with pytest.raises(InputError, match=r"state\.length must be finite"):
        log.write_step(state, path_points=np.zeros((2, 3)))
    assert log.counts == EMPTY


def test_non_finite_action_and_scene_values_are_refused(log):
    with pytest.raises(InputError, match=r"v_insertion must be finite"):
        log.write_action(0.0, 1, [0.0, 0.0, 0.0], [0.0, np.inf, 0.0])
    with pytest.raises(InputError, match=r"action\.t must be finite"):
        log.write_action(np.nan, 1, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(InputError, match=r"step must be a non-negative integer; got 1.0"):
        log.write_action(0.0, 1.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    P = np.zeros((4, 3))
    P[2, 1] = np.nan
    with pytest.raises(InputError, match=r"path_points\[2\] must be finite"):
        log.write_scene(0.0, P)
    with pytest.raises(InputError, match=r"entry must be finite, or all NaN for a missing value"):
        log.write_scene(0.0, np.zeros((2, 3)), entry=[0.0, np.nan, 0.0])
    with pytest.raises(InputError, match=r"scene\.t must be finite"):
        log.write_scene(np.inf, np.zeros((2, 3)))
    with pytest.raises(InputError, match="below"):
        log.write_scene(0.0, np.full((2, 3), 1e12))
    with pytest.raises(InputError, match="below"):
        log.write_scene(0.0, np.zeros((2, 3)), entry=[1e12, 0.0, 0.0])
    with pytest.raises(InputError, match=r"obstacles\.t must be >= 0"):
        log.write_obstacles(-1.0)
    assert log.counts == EMPTY


def test_nan_contacts_draw_no_spheres(log):
    log.write_scene(0.0, np.zeros((2, 3)), entry=np.full(3, np.nan), exit=None)
    assert log.counts["/wrap/scene"] == 1


def test_times_must_never_decrease(log, state):
    state["t"] = 0.04
    log.write_state(state)
    log.write_action(0.04, 2, [0, 0, 0], [0, 0, 0])  # equal times are fine
    state["t"] = 0.02
    with pytest.raises(InputError, match=r"t must not be earlier than the previous message's 0.04 s .*got 0.02 s"):
        log.write_state(state)
    with pytest.raises(InputError, match="earlier"):
        log.write_step(state)
    with pytest.raises(InputError, match="earlier"):
        log.write_scene(0.0, np.zeros((2, 3)))
    with pytest.raises(InputError, match="earlier"):
        log.write_action(0.0, 1, [0, 0, 0], [0, 0, 0])
    with pytest.raises(InputError, match="earlier"):
        log.write_obstacles(0.0)
    with pytest.raises(InputError, match=r"state\.t must be >= 0"):
        log.write_state({**state, "t": -0.02})
    with pytest.raises(InputError, match=r"state\.t must be below"):
        log.write_state({**state, "t": 1e12})


def test_write_step_writes_nothing_when_any_part_is_bad(tmp_path, state):
    path = tmp_path / "ep.mcap"
    with LogWriter(path, METADATA, obstacles=[Sphere(1.0)]) as w:
        with pytest.raises(InputError, match=r"path_points must have shape \(k, 3\) with k >= 2"):
            w.write_step(state, v_origin=[0, 0, 0], v_insertion=[0, 0, 0], path_points=np.zeros((1, 3)))
        with pytest.raises(InputError, match="v_origin and v_insertion must be given together"):
            w.write_step(state, v_origin=[0, 0, 0])
        with pytest.raises(InputError, match=r"v_origin must be a \(3,\) array"):
            w.write_step(state, v_origin=[0, 0], v_insertion=[0, 0, 0], path_points=np.zeros((2, 3)))
        assert w.counts == EMPTY
        w.write_step(state, v_origin=[0, 0, 0], v_insertion=[0, 0, 0], path_points=np.zeros((2, 3)))
    log = read_log(path)
    assert log.counts == {"/wrap/state": 1, "/wrap/action": 1, "/wrap/scene": 1, "/wrap/obstacles": 1}
    assert validate_log(path).ok


def test_closed_writer_refuses_writes_and_closing_twice_is_harmless(tmp_path, state):
    w = LogWriter(tmp_path / "ep.mcap", METADATA)
    w.close()
    w.close()
    assert w.closed
    for call in (lambda: w.write_state(state), w.flush, lambda: w.write_step(state),
                 lambda: w.write_scene(0.0, np.zeros((2, 3))), lambda: w.write_action(0.0, 0, [0] * 3, [0] * 3),
                 lambda: w.write_obstacles(0.0)):
        with pytest.raises(LogError, match="must be open .*; got a closed log"):
            call()


def test_context_manager_closes_the_file_cleanly_on_error(tmp_path, state):
    path = tmp_path / "ep.mcap"
    with pytest.raises(RuntimeError, match="boom"):
        with LogWriter(path, METADATA) as w:
            w.write_state(state)
            raise RuntimeError("boom")
    log = read_log(path)
    assert log.complete and len(log) == 1


def test_writer_cannot_be_pickled(log):
    with pytest.raises(LogError, match="must stay in its process"):
        pickle.dumps(log)


@pytest.mark.parametrize("options, message", [
    ({"flush_every": 0}, "flush_every must be a positive integer"),
    ({"flush_every": 1.5}, "flush_every must be a positive integer"),
    ({"compression": "gzip"}, "compression must be one of"),
    ({"chunk_size": 0}, "chunk_size must be a positive integer"),
    ({"frame_id": ""}, "frame_id must be a non-empty string"),
    ({"contact_diameter": -1.0}, "contact_diameter must be positive"),
    ({"obstacle_period": 0.0}, "obstacle_period must be positive"),
    ({"obstacle_period": np.nan}, "obstacle_period must be positive"),
    ({"obstacles": Sphere(1.0)}, "obstacles must be a list"),
])
def test_options_are_checked(tmp_path, options, message):
    with pytest.raises(InputError, match=message):
        LogWriter(tmp_path / "a.mcap", METADATA, **options)
    assert not any(tmp_path.iterdir())  # no file is created for refused options


def test_metadata_is_checked(tmp_path):
    with pytest.raises(InputError, match=r"missing required key\(s\) \['seed'\]"):
        LogWriter(tmp_path / "a.mcap", {k: v for k, v in METADATA.items() if k != "seed"})
    with pytest.raises(InputError, match="must be JSON-able"):
        LogWriter(tmp_path / "b.mcap", {**METADATA, "seed": object()})
    with pytest.raises(InputError, match="metadata must be a mapping; got list"):
        LogWriter(tmp_path / "c.mcap", [])
    assert not any(tmp_path.iterdir())


def test_existing_files_are_never_overwritten(tmp_path):
    path = tmp_path / "ep.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(LogError, match="must be new or an empty file .*got an existing file of 8 bytes"):
        LogWriter(path, METADATA)
    assert path.read_bytes() == b"precious"
    with pytest.raises(LogError, match="got an existing directory"):
        LogWriter(tmp_path, METADATA)
    empty = tmp_path / "reserved.mcap"
    empty.touch()
    LogWriter(empty, METADATA).close()  # an empty reserved file is fine
    assert validate_log(empty).ok
