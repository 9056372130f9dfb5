"""LogWriter refuses bad values (naming the field) and writes nothing when it does."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from log_helpers import METADATA, make_state

from wrapsim import Status
from wrapsim.errors import InputError, LogError
from wrapsim.logs import LogWriter, read_log, validate_log


@pytest.fixture
def log(tmp_path):
    with LogWriter(tmp_path / "ep.mcap", METADATA) as w:
        yield w


@pytest.fixture
def state():
    return make_state(np.random.default_rng(0), 1)


SCALARS = ["t", "length", "length_rate_fd", "length_rate_scholz", "length_ref", "length_rate_ref", "residual"]
VECTORS = ["origin", "insertion", "entry", "exit"]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("field", SCALARS)
def test_non_finite_scalar_is_refused_with_the_field_name(log, state, field, bad):
    state[field] = bad
    with pytest.raises(InputError, match=rf"state\.{field} must be finite; got (nan|inf|-inf)"):
        log.write_state(state)
    assert log.counts["/wrap/state"] == 0


@pytest.mark.parametrize("field", VECTORS)
@pytest.mark.parametrize("index", [0, 2])
def test_non_finite_vector_component_is_refused_with_its_index(log, state, field, index):
    v = np.array(state[field], dtype=float)
    v[index] = np.nan
    state[field] = v
    with pytest.raises(InputError, match=rf"state\.{field}\[{index}\] must be finite"):
        log.write_state(state)


def test_non_finite_action_and_scene_values_are_refused(log):
    with pytest.raises(InputError, match=r"action\.v_insertion\[1\] must be finite"):
        log.write_action(0.0, [0.0, 0.0, 0.0], [0.0, np.inf, 0.0])
    with pytest.raises(InputError, match=r"action\.t must be finite"):
        log.write_action(np.nan, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    P = np.zeros((4, 3))
    P[2, 1] = np.nan
    with pytest.raises(InputError, match=r"path_points\[2\] must be finite"):
        log.write_scene(0.0, path_points=P)
    with pytest.raises(InputError, match=r"entry must be finite"):
        log.write_scene(0.0, path_points=np.zeros((2, 3)), entry=[0.0, np.nan, 0.0])
    V = np.eye(3)
    V[0, 0] = np.inf
    with pytest.raises(InputError, match=r"mesh vertices\[0\] must be finite"):
        log.write_scene(0.0, path_points=np.zeros((2, 3)), mesh=(V, [[0, 1, 2]]))
    with pytest.raises(InputError, match=r"scene\.t must be finite"):
        log.write_scene(np.inf, path_points=np.zeros((2, 3)))
    assert log.counts == {"/wrap/state": 0, "/wrap/action": 0, "/wrap/scene": 0}


@pytest.mark.parametrize("field, value, message", [
    ("origin", [1.0, 2.0], r"state\.origin must have exactly 3 items; got 2"),
    ("origin", np.zeros((1, 3)), r"state\.origin must be a 1-d array of numbers"),
    ("insertion", ["a", "b", "c"], r"state\.insertion must be a 1-d array of numbers"),
    ("entry", [1.0, None, 2.0], r"state\.entry must be a 1-d array of numbers"),
    ("length", "0.1", r"state\.length must be a number; got str"),
    ("length", True, r"state\.length must be a number; got bool"),
    ("length", None, r"state\.length must not be null"),
    ("length_rate_scholz", None, r"state\.length_rate_scholz must not be null"),
    ("iterations", 2.0, r"state\.iterations must be an integer; got float"),
    ("iterations", -1, r"state\.iterations must be at least 0"),
    ("residual", -1e-3, r"state\.residual must be at least 0"),
    ("converged", 1, r"state\.converged must be a boolean; got int"),
    ("status", "ok", r"state\.status must be one of \['converged'"),
    ("status", 3, r"state\.status must be a string"),
    ("reference_status", "maybe", r"state\.reference_status must be one of"),
    ("fallbacks", "restart", r"state\.fallbacks must be a list"),
    ("fallbacks", ["restart", 2], r"state\.fallbacks\[1\] must be a string"),
    ("t", -0.02, r"state\.t must be at least 0"),
    ("step", -1, r"state\.step must be at least 0"),
])
def test_wrong_types_and_shapes_are_refused(log, state, field, value, message):
    state[field] = value
    with pytest.raises(InputError, match=message):
        log.write_state(state)


def test_missing_and_unknown_fields_are_refused(log, state):
    del state["length"]
    with pytest.raises(InputError, match=r"state is missing required field\(s\) \['length'\]"):
        log.write_state(state)
    state["length"] = 0.1
    state["lenght_ref"] = 0.1
    with pytest.raises(InputError, match=r"state has unknown field\(s\) \['lenght_ref'\]"):
        log.write_state(state)
    with pytest.raises(InputError, match=r"state must be a mapping"):
        log.write_state([1, 2, 3])


def test_numpy_scalars_enums_and_tuples_are_accepted(tmp_path, state):
    state.update(length=np.float32(0.25), iterations=np.int64(7), converged=np.bool_(True), status=Status.CONVERGED,
                 origin=tuple(float(x) for x in state["origin"]), insertion=list(np.float32([1, 2, 3])),
                 residual=np.array(0.5), fallbacks=np.array(["restart", "marching"]))
    with LogWriter(tmp_path / "ep.mcap", METADATA) as w:
        w.write_state(state)
    log = read_log(tmp_path / "ep.mcap")
    assert log.state["length"][0] == 0.25
    assert log.state["iterations"][0] == 7 and log.state["iterations"].dtype == np.int64
    assert log.state["status"][0] == "converged"
    assert log.state["insertion"][0].tolist() == [1.0, 2.0, 3.0]
    assert log.state["fallbacks"][0] == ("restart", "marching")


def test_times_must_never_decrease(log, state):
    state["t"] = 0.04
    log.write_state(state)
    log.write_action(0.04, [0, 0, 0], [0, 0, 0])  # equal times are fine
    state["t"] = 0.02
    with pytest.raises(InputError, match=r"t = 0.02 s is earlier than the previous message's 0.04 s"):
        log.write_state(state)
    with pytest.raises(InputError, match="earlier"):
        log.write_scene(0.0, path_points=np.zeros((2, 3)))


def test_write_step_writes_nothing_when_any_part_is_bad(tmp_path, state):
    path = tmp_path / "ep.mcap"
    with LogWriter(path, METADATA) as w:
        with pytest.raises(InputError, match=r"path_points must have shape \(k, 3\) with k >= 2"):
            w.write_step(state, v_origin=[0, 0, 0], v_insertion=[0, 0, 0], path_points=np.zeros((1, 3)))
        with pytest.raises(InputError, match="v_origin and v_insertion"):
            w.write_step(state, v_origin=[0, 0, 0])
        with pytest.raises(InputError, match=r"action\.v_origin"):
            w.write_step(state, v_origin=[0, 0], v_insertion=[0, 0, 0], path_points=np.zeros((2, 3)))
        with pytest.raises(InputError, match="mesh needs path_points"):
            w.write_step(state, mesh=(np.eye(3), [[0, 1, 2]]))
        assert w.counts == {"/wrap/state": 0, "/wrap/action": 0, "/wrap/scene": 0}
        w.write_step(state, v_origin=[0, 0, 0], v_insertion=[0, 0, 0], path_points=np.zeros((2, 3)))
    log = read_log(path)
    assert log.counts == {"/wrap/state": 1, "/wrap/action": 1, "/wrap/scene": 1}
    assert validate_log(path).ok


def test_bad_meshes_are_refused(log):
    P = np.zeros((2, 3))
    V = np.eye(3)
    with pytest.raises(InputError, match=r"indices 0\.\.3"):
        log.write_scene(0.0, path_points=P, mesh=(V, [[0, 1, 3]]))
    with pytest.raises(InputError, match="integer array of shape"):
        log.write_scene(0.0, path_points=P, mesh=(V, [[0.0, 1.0, 2.0]]))
    with pytest.raises(InputError, match=r"shape \(k, 3\)"):
        log.write_scene(0.0, path_points=P, mesh=(V[:, :2], [[0, 1, 2]]))
    with pytest.raises(InputError, match="vertices, faces"):
        log.write_scene(0.0, path_points=P, mesh="ellipsoid")
    with pytest.raises(InputError, match="below"):
        log.write_scene(0.0, path_points=np.full((2, 3), 1e12))


def test_closed_writer_refuses_writes_and_closing_twice_is_harmless(tmp_path, state):
    w = LogWriter(tmp_path / "ep.mcap", METADATA)
    w.close()
    w.close()
    assert w.closed
    with pytest.raises(LogError, match="closed"):
        w.write_state(state)
    with pytest.raises(LogError, match="closed"):
        w.flush()


def test_context_manager_closes_the_file_cleanly_on_error(tmp_path, state):
    path = tmp_path / "ep.mcap"
    with pytest.raises(RuntimeError, match="boom"):
        with LogWriter(path, METADATA) as w:
            w.write_state(state)
            raise RuntimeError("boom")
    log = read_log(path)
    assert log.complete and len(log) == 1


def test_writer_cannot_be_pickled(log):
    with pytest.raises(TypeError, match="cannot be pickled"):
        pickle.dumps(log)


def test_metadata_and_options_are_checked(tmp_path):
    with pytest.raises(InputError, match=r"missing required key\(s\) \['seed'\]"):
        LogWriter(tmp_path / "a.mcap", {k: v for k, v in METADATA.items() if k != "seed"})
    with pytest.raises(InputError, match="must be JSON-able"):
        LogWriter(tmp_path / "b.mcap", {**METADATA, "seed": object()})
    with pytest.raises(InputError, match="flush_every"):
        LogWriter(tmp_path / "c.mcap", METADATA, flush_every=0)
    with pytest.raises(InputError, match="compression"):
        LogWriter(tmp_path / "d.mcap", METADATA, compression="gzip")
    with pytest.raises(InputError, match="contact_diameter"):
        LogWriter(tmp_path / "e.mcap", METADATA, contact_diameter=-1.0)
    assert not any(tmp_path.iterdir())  # no file is created for refused options


def test_existing_files_are_never_overwritten(tmp_path):
    path = tmp_path / "ep.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(FileExistsError, match="not empty"):
        LogWriter(path, METADATA)
    assert path.read_bytes() == b"precious"
    empty = tmp_path / "reserved.mcap"
    empty.touch()
    LogWriter(empty, METADATA).close()  # an empty reserved file is fine
    assert validate_log(empty).ok
