"""wrapsim/Wrap-v0: Gymnasium conventions, the tracking task, refusals, failures, logs, rendering."""

import ast
import math
import pickle
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wrapsim
from conftest import BONES, bone_path
from wrapsim.envs.wrap_env import OBS_SIZE, STATUS_CODES, WrapEnv
from wrapsim.logs import read_log, validate_log
from wrapsim.logs.state import STATE_FIELD_NAMES, STATE_FIELDS

ID = "wrapsim:wrapsim/Wrap-v0"
ROOT = Path(__file__).resolve().parents[2]
# A start on the unit sphere whose segment crosses it (hand-picked, converges cold).
O0, I0 = [-1.8, 0.4, 0.3], [1.9, -0.2, 0.5]
KIND_TYPES = {"float": float, "int": int, "bool": bool, "str": str, "str_list": str, "vec3": np.ndarray}


@pytest.fixture(scope="module")
def sphere():
    return wrapsim.load_surface("sphere-642")


def _check_info(info):
    assert list(info) == list(STATE_FIELD_NAMES)
    for f in STATE_FIELDS:
        assert type(info[f.name]) is KIND_TYPES[f.kind], f.name
        if f.kind == "vec3":
            assert info[f.name].shape == (3,) and info[f.name].dtype == np.float64


# --- registration --------------------------------------------------------------------------------

def test_registered_on_import_by_a_string_entry_point():
    spec = gym.spec("wrapsim/Wrap-v0")
    assert spec.entry_point == "wrapsim.envs.wrap_env:WrapEnv" and spec.max_episode_steps == 50
    env = gym.make(ID, surface="sphere-162", disable_env_checker=True)
    assert isinstance(env.unwrapped, WrapEnv)
    assert env.metadata["render_fps"] == 50


def test_import_registers_without_importing_the_env_module():
    code = ("import sys, gymnasium, wrapsim\n"
            "assert 'wrapsim/Wrap-v0' in gymnasium.registry\n"
            "assert 'wrapsim.envs.wrap_env' not in sys.modules, 'registration imported the env module'\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("module", ["wrap_env.py", "render.py", "__init__.py"])
def test_env_modules_import_one_way(module):
    """No root names (no envs <-> wrapsim cycle) and nothing downstream (analysis, CLI), lazy imports included."""
    tree = ast.parse((ROOT / "envs" / module).read_text())
    for node in ast.walk(tree):
        names = [node.module or ""] if isinstance(node, ast.ImportFrom) else (
            [a.name for a in node.names] if isinstance(node, ast.Import) else [])
        for name in names:
            assert not name.startswith(("wrapsim.analysis", "wrapsim.cli")), f"line {node.lineno}: {name}"
        if isinstance(node, ast.ImportFrom) and node.module == "wrapsim":  # only submodules, no root names
            for alias in node.names:
                sub = ROOT / "wrapsim" / alias.name
                assert sub.with_suffix(".py").is_file() or sub.is_dir(), f"line {node.lineno}: {alias.name}"
        if isinstance(node, ast.Import):
            assert all(a.name != "wrapsim" for a in node.names), f"line {node.lineno}: import wrapsim"


# --- Gymnasium conventions -------------------------------------------------------------------------

def test_check_env_passes(sphere):
    check_env(WrapEnv(sphere), skip_render_check=True)
    check_env(WrapEnv(sphere, motion="normal"), skip_render_check=True)
    check_env(WrapEnv(sphere, moving="both"), skip_render_check=True)


@pytest.mark.parametrize("bone", BONES)
def test_check_env_passes_on_every_bone(bone):
    """Bones have no analytic twin: the missing reference is 0.0 with has_reference False, never NaN
    (check_env's determinism check compares infos with ==)."""
    surface = wrapsim.load_surface(bone_path(bone), repair=bone == "scapula_rv")  # its file is non-manifold
    env = WrapEnv(surface)
    assert env.reference is None
    check_env(env, skip_render_check=True)
    _, info = env.reset(seed=0)
    assert not info["has_reference"] and info["length_ref"] == 0.0
    _check_info(info)


def test_check_env_passes_without_matplotlib():
    code = ("import sys; sys.modules['matplotlib'] = None\n"
            "import gymnasium\nfrom gymnasium.utils.env_checker import check_env\nimport wrapsim\n"
            "env = gymnasium.make('wrapsim:wrapsim/Wrap-v0', surface='sphere-162')\n"
            "check_env(env.unwrapped)\n"
            "print('ok')\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"


def _rollout(env, seed, steps=12):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append(np.concatenate([obs, [reward]]))
        if terminated or truncated:
            break
    return out


def test_seeded_rollouts_are_identical(sphere):
    a = _rollout(WrapEnv(sphere, max_speed=0.5), seed=3)
    b = _rollout(WrapEnv(sphere, max_speed=0.5), seed=3)
    c = _rollout(WrapEnv(sphere, max_speed=0.5), seed=4)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], c[0])


def test_pickling_keeps_the_episode(sphere, tmp_path):
    env = WrapEnv(sphere, motion="bitangent", log_dir=tmp_path)
    env.reset(seed=1)
    env.step(None)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.log_path is None  # the open log stays with the original
    a = env.step(None)
    b = clone.step(None)
    np.testing.assert_array_equal(a[0], b[0])
    env.close()


def test_time_limit_is_gymnasiums():
    env = gym.make(ID, surface="sphere-162", motion="normal", disable_env_checker=True)
    env.reset(seed=2)
    for k in range(50):
        _, _, terminated, truncated, _ = env.step(None)
        assert truncated == (k == 49) and not terminated
    for n in (7, 63):
        env = gym.make(ID, surface="sphere-162", motion="bitangent", max_episode_steps=n, disable_env_checker=True)
        env.reset(seed=2)
        steps = 0
        while True:
            *_, terminated, truncated, _ = env.step(None)
            steps += 1
            if terminated or truncated:
                break
        assert steps == n and truncated and not terminated


def test_a_bare_env_never_truncates():
    env = WrapEnv("sphere-162", motion="bitangent", speed=0.1)
    env.reset(seed=0)
    for _ in range(60):
        *_, terminated, truncated, _ = env.step(None)
        assert not truncated and not terminated


# --- info ------------------------------------------------------------------------------------------

def test_info_has_exactly_the_state_fields_with_one_type(sphere):
    env = WrapEnv(sphere, motion="tangent", origin=O0, insertion=I0)
    _, info = env.reset()
    _check_info(info)
    assert not info["has_length_rate_fd"] and info["length_rate_fd"] == 0.0  # the fill, never NaN
    assert info["has_reference"] and info["reference_status"] == "converged"
    assert info["has_length"] and info["has_contact"] and info["contacts"] == 1
    np.testing.assert_array_equal(info["v_origin"], 0.0)
    for _ in range(3):
        _, _, _, _, info = env.step(None)
        _check_info(info)
    assert info["has_length_rate_fd"] and info["contacts"] == 1 and info["events"] == ""
    no_ref = WrapEnv(sphere, origin=O0, insertion=I0, reference=None)
    _, info = no_ref.reset()
    _check_info(info)
    assert not info["has_reference"] and info["reference_status"] == "" and info["length_ref"] == 0.0


def test_scripted_motion_matches_hand_computed_lengths(sphere):
    env = WrapEnv(sphere, motion="tangent", speed=0.5, origin=O0, insertion=I0, reference="auto")
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (OBS_SIZE,) and env.observation_space.contains(obs)
    assert obs[24] == STATUS_CODES[wrapsim.Status.CONVERGED] and obs[25] == 0
    L0 = info["length"]
    for k in range(1, 11):
        obs, reward, terminated, truncated, info = env.step(None)
        assert not terminated and env.observation_space.contains(obs)
    # Moving the origin towards P at 0.5 m/s shortens the cable at exactly 0.5 m/s.
    assert info["length"] == pytest.approx(L0 - 0.5 * 0.2, rel=1e-7)
    assert info["length_rate_scholz"] == pytest.approx(-0.5, rel=1e-9)
    assert info["length_rate_fd"] == pytest.approx(-0.5, rel=1e-6)
    assert obs[20] == pytest.approx(-0.5 / 2.0, rel=1e-6)  # in units of max_speed (2 m/s)
    # The reference (the analytic unit sphere) agrees within the 642-vertex mesh's discretization.
    assert info["length_ref"] == pytest.approx(info["length"], rel=2e-3)


# --- the tracking task -----------------------------------------------------------------------------

def test_observation_holds_what_the_reward_depends_on(sphere):
    env = WrapEnv(sphere, origin=O0, insertion=I0, max_speed=1.0)
    obs, info = env.reset()
    L0 = info["length"]
    assert obs[18] == pytest.approx(1.0) and obs[19] == pytest.approx(1.0)  # default target: L0 at t = 0
    for k in range(1, 6):
        obs, reward, _, _, info = env.step(np.array([0.3, -0.2, 0.1], np.float32))
        t = 0.02 * k
        target = L0 * (1 + 0.05 * np.sin(2 * np.pi * t))
        assert info["target_length"] == pytest.approx(target, rel=1e-12)
        # central difference over dt: exact to O(dt^2) against the analytic derivative
        assert info["target_rate"] == pytest.approx(L0 * 0.05 * 2 * np.pi * np.cos(2 * np.pi * t), rel=1e-3)
        assert reward == pytest.approx(-abs(info["length"] - target) / L0, rel=1e-12)
        assert reward == pytest.approx(-abs(obs[18] - obs[19]), abs=1e-6)  # float32 observation
        assert obs[19] * L0 == pytest.approx(target, rel=1e-6)
        assert obs[21] * 1.0 == pytest.approx(info["target_rate"], rel=1e-6)  # max_speed 1 m/s
        assert (obs[22], obs[23]) == pytest.approx((np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)), abs=1e-6)
        e_o = (info["entry"] - info["origin"]) / np.linalg.norm(info["entry"] - info["origin"])
        np.testing.assert_allclose(obs[12:15], e_o, atol=1e-6)
        assert obs[26] == pytest.approx((info["length"] - target) / L0, abs=1e-7)  # the tracking error
        assert reward == pytest.approx(-abs(obs[26]), abs=1e-6)


@pytest.mark.parametrize("moving", ["origin", "insertion", "both"])
def test_cable_frame_action_sets_the_rate(sphere, moving):
    """Component 0 along d (-e_O at O, +e_I at I) lengthens the cable at max_speed times it (Scholz rate
    -e_O.v_O + e_I.v_I, computed here from the applied velocities); 1 and 2 are normal to d."""
    env = WrapEnv(sphere, origin=O0, insertion=I0, max_speed=0.5, moving=moving, action_frame="cable")
    obs, info = env.reset()
    e_o, e_i = obs[12:15].astype(float), obs[15:18].astype(float)
    a = {"origin": [0.6, 0.3, -0.2], "insertion": [-0.4, 0.1, 0.5], "both": [0.6, 0.3, -0.2, -0.4, 0.1, 0.5]}[moving]
    _, _, _, _, info = env.step(np.array(a, np.float32))
    v_o, v_i = info["v_origin"], info["v_insertion"]
    rate = -e_o @ v_o + e_i @ v_i
    expected = 0.5 * ({"origin": 0.6, "insertion": -0.4, "both": 0.2}[moving])
    assert rate == pytest.approx(expected, abs=1e-6)  # e_O, e_I from the float32 observation
    for v, n in ((v_o, 3 if moving != "insertion" else 0), (v_i, 3 if moving != "origin" else 0)):
        assert np.linalg.norm(v) == pytest.approx(0.5 * np.linalg.norm(a[:3] if v is v_o else a[-3:]) if n else 0.0)


def test_cable_frame_is_orthonormal_with_d_first():
    from wrapsim.envs.wrap_env import cable_frame
    rng = np.random.default_rng(0)
    for d in [*rng.normal(size=(20, 3)), [1.0, 0, 0], [0, 0, -1.0]]:
        d = np.asarray(d) / np.linalg.norm(d)
        R = cable_frame(d)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(R[:, 0], d, atol=1e-15)
    np.testing.assert_array_equal(cable_frame(np.zeros(3)), np.eye(3))


@pytest.mark.parametrize("target, expected", [
    (3.0, lambda k: (3.0, 0.0)),
    ([3.0, 3.1, 3.3], lambda k: ([3.0, 3.1, 3.3, 3.3][k], [5.0, 7.5, 10.0, 0.0][k])),
    (lambda t: 3.0 + t, lambda k: (3.0 + 0.02 * k, 1.0)),
])
def test_target_length_forms(sphere, target, expected):
    env = WrapEnv(sphere, origin=O0, insertion=I0, target_length=target)
    _, info = env.reset()
    for k in range(4):
        if k:
            _, _, _, _, info = env.step(np.zeros(3, np.float32))
        L, rate = expected(k)
        assert (info["target_length"], info["target_rate"]) == pytest.approx((L, rate), rel=1e-9)


def test_actions_are_normalised_and_scaled_by_max_speed(sphere):
    env = WrapEnv(sphere, moving="insertion", max_speed=1.5, origin=O0, insertion=I0)
    obs0, _ = env.reset()
    assert env.action_space.low.tolist() == [-1.0] * 3 and env.action_space.high.tolist() == [1.0] * 3
    obs, _, _, _, info = env.step(np.array([1.0, -0.5, 0.0], np.float32))
    np.testing.assert_allclose(obs[:3], obs0[:3])
    np.testing.assert_allclose(obs[3:6] - obs0[3:6], [1.5 * 0.02, -0.75 * 0.02, 0.0], atol=1e-6)
    np.testing.assert_allclose(info["v_insertion"], [1.5, -0.75, 0.0], rtol=1e-9)
    obs1, _, _, _, info = env.step(np.array([4.0, 0.0, 0.0], np.float32))  # clipped to 1
    np.testing.assert_allclose(obs1[3:6] - obs[3:6], [0.03, 0.0, 0.0], atol=1e-6)
    assert WrapEnv(sphere, moving="both").action_space.shape == (6,)


@pytest.mark.parametrize("action, message", [
    ([np.nan, 0.0, 0.0], "action must be finite"),
    ([np.inf, 0.0, 0.0], "action must be finite"),
    ([0.0, -np.inf, 0.0], "action must be finite"),
    ([0.0, 0.0], r"action must have shape \(3,\)"),
    (None, "None is only for a scripted motion"),
    ("fast", "action must be an array"),
])
def test_bad_actions_are_refused(sphere, action, message):
    env = WrapEnv(sphere, origin=O0, insertion=I0)
    env.reset()
    with pytest.raises(wrapsim.InputError, match=message):
        env.step(action)


# --- refusals at reset and construction ------------------------------------------------------------

@pytest.mark.parametrize("options, message", [
    ({"origin": [100.0, 0.0, 0.0], "insertion": I0}, "origin must lie in the workspace"),
    ({"origin": O0, "insertion": [0.0, -30.0, 0.0]}, "insertion must lie in the workspace"),
    ({"origin": O0, "insertion": O0}, "origin and insertion must differ"),
    ({"origin": O0}, "both 'origin' and 'insertion'"),
    ({"insertion": I0}, "both 'origin' and 'insertion'"),
    ({"origin": O0, "insertion": I0, "target_length": np.nan}, "target_length must be positive and finite"),
    ({"origin": O0, "insertion": I0, "target_length": 0.0}, "target_length must be positive and finite"),
    ({"origin": O0, "insertion": I0, "target_length": -2.0}, "target_length must be positive and finite"),
    ({"origin": O0, "insertion": I0, "target_length": [3.0, np.nan]}, "target_length as a sequence"),
    ({"origin": O0, "insertion": I0, "target_length": lambda t: np.nan}, r"target_length\(0.0\) must return"),
    ({"origin": [0.0, 0.0, 0.5], "insertion": I0}, "inside"),
    ({"speed": 1.0}, "reset options must be among"),
])
def test_reset_refuses_bad_starts(sphere, options, message):
    env = WrapEnv(sphere)
    with pytest.raises(wrapsim.InputError, match=message):
        env.reset(options=options)


@pytest.mark.parametrize("kwargs, message", [
    ({"dt": 0.0}, "dt must be positive"),
    ({"speed": -1.0}, "speed must be positive"),
    ({"max_speed": np.nan}, "max_speed must be positive"),
    ({"target_period": 0}, "target_period must be positive"),
    ({"motion": "spin"}, "motion must be one of"),
    ({"moving": "middle"}, "moving must be one of"),
    ({"render_mode": "human"}, "render_mode must be one of"),
    ({"scene_every": 0}, "scene_every must be a positive integer"),
    ({"reference": "sphere"}, "reference must be 'auto', None or an analytic shape"),
    ({"origin": [1.0, 2.0], "insertion": I0}, r"origin must have shape \(3,\)"),
    ({"origin": O0}, "give both origin and insertion"),
    ({"insertion": I0}, "give both origin and insertion"),
    ({"origin": [100.0, 0, 0], "insertion": I0}, "origin must lie in the workspace"),
    ({"target_length": np.nan}, "target_length must be positive and finite"),
    ({"action_frame": "body"}, "action_frame must be"),
    ({"target_length": "long"}, "target_length must be"),
])
def test_bad_arguments(sphere, kwargs, message):
    with pytest.raises(wrapsim.InputError, match=message):
        WrapEnv(sphere, **kwargs)


def test_step_before_reset(sphere):
    with pytest.raises(wrapsim.InputError, match="call reset"):
        WrapEnv(sphere).step(None)


# --- failures and termination ----------------------------------------------------------------------

def test_entering_the_obstacle_terminates_with_the_real_reason(sphere):
    env = WrapEnv(sphere, max_speed=50.0, origin=O0, insertion=I0)
    _, info0 = env.reset()
    obs, reward, terminated, truncated, info = env.step(np.array([0.9, -0.2, -0.15], np.float32))
    assert terminated and not truncated
    assert info["status"] == "endpoint_inside" and not info["converged"]
    assert wrapsim.Status(info["status"]) is wrapsim.Status.ENDPOINT_INSIDE and not wrapsim.Status.ENDPOINT_INSIDE.ok
    assert info["failure"].startswith("origin entered the obstacle")
    assert not info["has_length"] and info["length"] == 0.0 and not info["has_length_rate_fd"]
    assert info["contacts"] == 0 and not info["has_contact"] and not info["entry"].any()
    _check_info(info)
    # The observation shows the last valid path, flagged; nothing non-finite reaches it or the reward.
    assert obs[24] == STATUS_CODES[wrapsim.Status.ENDPOINT_INSIDE] == 5 and obs[25] == 1
    assert np.isfinite(obs).all() and np.isfinite(reward) and env.observation_space.contains(obs)
    assert obs[18] == pytest.approx(1.0)  # the last valid length is the reset's: L / L0 = 1
    np.testing.assert_allclose(obs[:3], [-0.9, 0.2, 0.15], atol=1e-6)  # the endpoint is where it went
    with pytest.raises(wrapsim.InputError, match="the episode has terminated"):
        env.step(np.zeros(3, np.float32))
    obs, info = env.reset()
    assert info["status"] == "converged" and obs[25] == 0


def test_a_failed_solve_shows_the_last_valid_path(sphere, no_taut_fallback):
    # Crippled Newton and Marching, and no global-stage taut path to fall back on: the solve fails.
    env = WrapEnv(sphere, max_speed=50.0, origin=O0, insertion=I0)
    _, info0 = env.reset()
    env.solver_options = {"max_iterations": 1, "marching_max_iterations": 1}
    obs, reward, terminated, _, info = env.step(np.array([0.0, 0.9, 0.9], np.float32))
    assert terminated and info["status"] not in ("converged", "no_contact") and info["failure"]
    assert not info["has_length"] and info["length"] == 0.0 and info["length_rate_scholz"] == 0.0
    assert not info["has_length_rate_fd"]
    assert obs[24] == STATUS_CODES[wrapsim.Status(info["status"])] and obs[25] == 1
    assert obs[18] == pytest.approx(1.0) and np.isfinite(reward)
    assert reward == pytest.approx(-abs(info0["length"] - info["target_length"]) / info0["length"])
    env = WrapEnv(sphere, origin=O0, insertion=I0, solver_options={"max_iterations": 1, "marching_max_iterations": 1})
    with pytest.raises(wrapsim.InputError, match="ended with status"):
        env.reset()


def test_topology_events_reach_info_and_the_log(sphere, tmp_path):
    # Lift the insertion off to the side: the cable leaves the sphere (lift_off), then comes back (touch_down).
    env = WrapEnv(sphere, moving="insertion", max_speed=10.0, origin=O0, insertion=I0, log_dir=tmp_path)
    env.reset()
    events = []
    for a in ([0.0, 0.0, 1.0],) * 12 + ([0.0, 0.0, -1.0],) * 12:
        _, _, terminated, _, info = env.step(np.array(a, np.float32))
        assert not terminated
        events.append(info["events"])
    assert "lift_off" in events and "touch_down" in events
    assert events.index("lift_off") < events.index("touch_down")
    assert all(e in ("", "lift_off", "touch_down") for e in events)
    env.close()
    log = read_log(next(tmp_path.glob("*.mcap")))
    assert [str(e) for e in log.state["events"][1:]] == events


def test_reset_clears_the_warm_start(sphere):
    env = WrapEnv(sphere, motion="normal")
    env.reset(seed=5)
    env.step(None)
    _, info = env.reset(seed=5)
    assert info["marching_iterations"] > 0 and info["step"] == 0 and info["events"] == ""


# --- vector envs -----------------------------------------------------------------------------------

@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs_with_unequal_episodes_through_autoresets(tmp_path, mode):
    envs = gym.make_vec(ID, num_envs=2, vectorization_mode=mode, surface="sphere-162", max_episode_steps=4,
                        log_dir=str(tmp_path))
    envs.reset(seed=7)
    envs.action_space.seed(7)
    resets = np.zeros(2, int)
    for k in range(13):
        if k == 2:  # reset env 0 alone: from here on the two episodes are out of step
            envs.reset(options={"reset_mask": np.array([True, False])})
        obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert np.isfinite(obs).all() and np.isfinite(reward).all()
        assert set(STATE_FIELD_NAMES) <= set(info)
        assert info["length"].dtype == np.float64 and info["step"].dtype.kind == "i"
        assert info["origin"].shape == (2, 3) and info["status"].shape == (2,)
        resets += info["step"] == 0
    envs.close()
    assert resets.min() >= 2  # several autoresets in each sub-env
    files = list(tmp_path.glob("*.mcap"))
    assert len(files) >= 6 and len({f.name for f in files}) == len(files)
    assert all(validate_log(f).ok for f in files if read_log(f).complete)


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_scripted_motion_in_a_vector_env(mode):
    envs = gym.make_vec(ID, num_envs=2, vectorization_mode=mode, surface="sphere-162", motion="tangent",
                        max_episode_steps=3)
    _, info0 = envs.reset(seed=[1, 2])
    lengths = [info0["length"]]
    for _ in range(2):
        _, _, terminated, truncated, info = envs.step([None] * 2)
        lengths.append(info["length"])
        assert not terminated.any()
    envs.close()
    # Tangent motion at 0.5 m/s shortens each cable by exactly 0.01 m per step.
    np.testing.assert_allclose(np.diff(lengths, axis=0), -0.01, rtol=1e-6)


# --- logs ------------------------------------------------------------------------------------------

def test_logs_one_file_per_episode(sphere, tmp_path):
    env = gym.make(ID, surface=sphere, motion="bitangent", log_dir=tmp_path, max_episode_steps=10,
                   disable_env_checker=True)
    for seed in (0, 1):
        env.reset(seed=seed)
        done = False
        while not done:
            *_, terminated, truncated, _ = env.step(None)
            done = terminated or truncated
    env.close()
    files = sorted(tmp_path.glob("*.mcap"))
    assert len(files) == 2
    for f in files:
        assert validate_log(f).ok
        log = read_log(f)
        assert log.complete and len(log) == 11 and len(log.actions["t"]) == 10
        assert log.counts["/wrap/scene"] == 11  # the cable drawn every step
        assert log.metadata["surface"]["content_hash"] == sphere.content_hash
        assert log.metadata["dt"] == 0.02 and log.metadata["motion"]["kind"] == "bitangent"
        np.testing.assert_allclose(np.diff(log.state["t"]), 0.02, rtol=1e-9)
        assert np.isnan(log.state["length_rate_fd"][0]) and np.all(np.isfinite(log.state["length_rate_fd"][1:]))


def test_a_terminated_episode_leaves_a_complete_log(sphere, tmp_path):
    env = WrapEnv(sphere, max_speed=50.0, origin=O0, insertion=I0, log_dir=tmp_path)
    env.reset()
    env.step(np.array([0.1, 0.0, 0.0], np.float32))
    *_, terminated, _, _ = env.step(np.array([0.9, -0.2, -0.15], np.float32))
    assert terminated and env.log_path is None  # closed at termination
    (f,) = tmp_path.glob("*.mcap")
    log = read_log(f)
    assert validate_log(f).ok and log.complete and len(log) == 3
    assert log.state["status"][-1] == "endpoint_inside" and "origin entered the obstacle" in log.state["failure"][-1]
    assert np.isnan(log.state["length"][-1]) and np.isnan(log.state["entry"][-1]).all()  # null in the log


# --- rendering and analytic obstacles --------------------------------------------------------------

def test_render_shows_surface_cable_and_contacts(sphere):
    pytest.importorskip("matplotlib")
    env = WrapEnv(sphere, render_mode="rgb_array", motion="normal", origin=O0, insertion=I0)
    env.reset()
    env.step(None)
    img = env.render().astype(int)
    env.close()
    assert img.dtype.kind == "i" and img.ndim == 3 and img.shape[2] == 3
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    surface = (abs(r - g) < 30) & (r > 60) & (b < r) & (r < 240)  # shaded bone colour
    cable = (r > 180) & (g < 90) & (b < 90)                         # red
    contact = (b > 150) & (r < 90)                                  # blue
    assert surface.mean() > 0.05 and cable.sum() > 200 and contact.sum() > 20
    assert WrapEnv(sphere).render() is None


def test_analytic_obstacle(tmp_path):
    env = WrapEnv(wrapsim.Ellipsoid((1.0, 0.75, 0.5)), motion="normal", log_dir=tmp_path)
    obs, info = env.reset(seed=0)
    for _ in range(5):
        obs, *_, info = env.step(None)
    env.close()
    # A smooth obstacle is its own reference.
    assert info["status"] == "converged" and info["has_reference"] and info["length_ref"] == info["length"]
    assert validate_log(next(tmp_path.glob("*.mcap"))).ok
    check_env(WrapEnv(wrapsim.Sphere(1.0)), skip_render_check=True)


@pytest.mark.parametrize("moving, action, named", [
    ("origin", [0.9, -0.2, -0.15], "origin"),
    ("insertion", [-0.95, 0.1, -0.25], "insertion"),
])
def test_entering_an_analytic_obstacle_is_endpoint_inside(moving, action, named):
    env = WrapEnv(wrapsim.Sphere(1.0), origin=O0, insertion=I0, moving=moving, max_speed=50.0)
    env.reset()
    obs, reward, terminated, _, info = env.step(np.array(action, np.float32))  # 1 m moves: into the unit sphere
    assert terminated and info["status"] == "endpoint_inside" and not info["has_length"]
    assert info["failure"].startswith(f"{named} entered the obstacle")
    assert obs[24] == STATUS_CODES[wrapsim.Status.ENDPOINT_INSIDE] and np.isfinite(reward)
    assert not info["has_reference"]  # the reference is the failed solve itself: no reference fields


def test_coincident_endpoints_after_a_step_are_an_invalid_path():
    # Move the origin exactly onto the insertion: the analytic solver refuses equal endpoints, and no
    # endpoint is inside (the mesh solver returns a zero-length no_contact path instead).
    O, I = np.array([-2.0, 0.0, 0.0]), np.array([-2.0, 1.0, 0.0])  # the segment misses the sphere
    env = WrapEnv(wrapsim.Sphere(1.0), origin=O, insertion=I, max_speed=50.0, action_frame="world")
    env.reset()
    _, _, terminated, _, info = env.step(np.array([0.0, 1.0 / (50.0 * 0.02), 0.0], np.float32))
    assert terminated and info["status"] == "invalid_path"
    assert info["failure"].startswith("origin and insertion coincide")
