"""wrapsim/Wrap-v0: Gymnasium conventions, scripted motions, logs, failures, vector envs."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wrapsim
from wrapsim.envs.wrap_env import STATUS_CODES, WrapEnv
from wrapsim.logs import read_log, validate_log

ID = "wrapsim:wrapsim/Wrap-v0"


@pytest.fixture(scope="module")
def sphere():
    return wrapsim.load_surface("sphere-642")


def test_registered_on_import_and_made_by_id():
    assert "wrapsim/Wrap-v0" in gym.registry
    env = gym.make(ID, surface="sphere-162", disable_env_checker=True)
    assert isinstance(env.unwrapped, WrapEnv)
    assert env.metadata["render_fps"] == 50


def test_check_env_passes(sphere):
    env = WrapEnv(sphere, reference=None)
    check_env(env, skip_render_check=True)
    env = WrapEnv(sphere, motion="normal")
    check_env(env, skip_render_check=True)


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


def test_scripted_motion_and_observation(sphere):
    env = WrapEnv(sphere, motion="tangent", speed=0.5, origin=[-1.8, 0.4, 0.3], insertion=[1.9, -0.2, 0.5])
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (15,) and env.observation_space.contains(obs)
    assert obs[-1] == STATUS_CODES[wrapsim.Status.CONVERGED]
    L0 = info["length"]
    for k in range(1, 11):
        obs, reward, terminated, truncated, info = env.step(None)
        assert not terminated
    # Moving the origin towards P at 0.5 m/s shortens the cable at exactly 0.5 m/s.
    assert info["length"] == pytest.approx(L0 - 0.5 * 0.2, rel=1e-7)
    assert info["length_rate_scholz"] == pytest.approx(-0.5, rel=1e-9)
    assert info["length_rate_fd"] == pytest.approx(-0.5, rel=1e-6)
    # The reference (the analytic unit sphere) agrees within the 642-vertex mesh's discretization.
    assert info["length_ref"] == pytest.approx(info["length"], rel=2e-3)
    assert np.isfinite(obs).all() and reward <= 0


def test_action_moves_the_chosen_endpoint(sphere):
    env = WrapEnv(sphere, moving="insertion", max_speed=1.0, origin=[-1.8, 0.4, 0.3], insertion=[1.9, -0.2, 0.5])
    obs0, _ = env.reset()
    obs, *_ = env.step(np.array([5.0, 0.0, 0.0], np.float32))  # clipped to 1 m/s
    np.testing.assert_allclose(obs[:3], obs0[:3])
    np.testing.assert_allclose(obs[3:6] - obs0[3:6], [0.02, 0.0, 0.0], atol=1e-6)
    with pytest.raises(wrapsim.InputError, match="action must be a finite array of shape"):
        env.step(np.array([np.nan, 0.0, 0.0]))
    both = WrapEnv(sphere, moving="both")
    assert both.action_space.shape == (6,)


def test_episode_truncates_and_make_overrides_the_limit(sphere):
    env = gym.make(ID, surface=sphere, motion="normal", max_episode_steps=7, disable_env_checker=True)
    env.reset(seed=2)
    for k in range(7):
        _, _, terminated, truncated, _ = env.step(None)
    assert truncated and not terminated and k == 6


def test_failure_terminates_with_a_reason_and_finite_observation(sphere):
    # Drive the origin straight into the sphere: the step that enters it ends the episode.
    env = WrapEnv(sphere, max_speed=50.0, origin=[-1.8, 0.4, 0.3], insertion=[1.9, -0.2, 0.5], reference=None)
    env.reset()
    obs, reward, terminated, truncated, info = env.step(np.array([45.0, -10.0, -7.5], np.float32))
    assert terminated and "origin" in info["termination_reason"] and "inside" in info["termination_reason"]
    assert np.isfinite(obs).all() and np.isfinite(reward)
    # A solver failure after the fallbacks ends it too, flagged in the observation while the
    # path shown stays the last valid one.
    env = WrapEnv(sphere, max_speed=50.0, origin=[-1.8, 0.4, 0.3], insertion=[1.9, -0.2, 0.5], reference=None)
    _, info0 = env.reset()
    env.solver_options = {"max_iterations": 1, "marching_max_iterations": 1}
    obs, _, terminated, _, info = env.step(np.array([0.0, 45.0, 45.0], np.float32))
    assert terminated and "solver failed" in info["termination_reason"]
    assert obs[-1] == STATUS_CODES[wrapsim.Status(info["status"])] != STATUS_CODES[wrapsim.Status.CONVERGED]
    assert info["length"] == pytest.approx(info0["length"])
    env = WrapEnv(sphere, origin=[-1.8, 0.4, 0.3], insertion=[1.9, -0.2, 0.5], reference=None,
                  solver_options={"max_iterations": 1, "marching_max_iterations": 1})
    with pytest.raises(wrapsim.InputError, match="ended with status"):
        env.reset()


def test_reset_clears_the_warm_start(sphere):
    env = WrapEnv(sphere, motion="normal")
    env.reset(seed=5)
    env.step(None)
    _, info = env.reset(seed=5)
    assert info["marching_iterations"] is not None and info["step"] == 0


def test_logs_one_file_per_episode(sphere, tmp_path):
    env = WrapEnv(sphere, motion="bitangent", log_dir=tmp_path, max_episode_steps=10)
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
        assert log.metadata["surface"]["content_hash"] == sphere.content_hash
        assert log.metadata["dt"] == 0.02 and log.metadata["motion"]["kind"] == "bitangent"
        np.testing.assert_allclose(np.diff(log.state["t"]), 0.02, rtol=1e-9)
        assert np.isnan(log.state["length_rate_fd"][0]) and np.all(np.isfinite(log.state["length_rate_fd"][1:]))


def test_render_returns_an_image(sphere):
    env = WrapEnv(sphere, render_mode="rgb_array", motion="normal")
    env.reset(seed=0)
    env.step(None)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.std() > 0
    env.close()
    assert WrapEnv(sphere).render() is None


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs_write_their_own_logs(tmp_path, mode):
    envs = gym.make_vec(ID, num_envs=2, vectorization_mode=mode, surface="sphere-162", motion="normal",
                        max_episode_steps=4, log_dir=str(tmp_path))
    envs.reset(seed=7)
    for _ in range(6):  # past the end: autoreset starts new episodes (and files)
        obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert np.isfinite(obs).all()
    envs.close()
    files = list(tmp_path.glob("*.mcap"))
    assert len(files) >= 4 and len({f.name for f in files}) == len(files)
    assert all(validate_log(f).ok for f in files if read_log(f).complete)


@pytest.mark.parametrize("kwargs, message", [
    ({"dt": 0.0}, "dt must be a positive finite number"),
    ({"speed": -1.0}, "speed must be a positive finite number"),
    ({"max_speed": np.nan}, "max_speed must be a positive finite number"),
    ({"max_episode_steps": 0}, "max_episode_steps must be a positive integer"),
    ({"motion": "spin"}, "motion must be None or one of"),
    ({"moving": "middle"}, "moving must be one of"),
    ({"render_mode": "human"}, "render_mode must be None or 'rgb_array'"),
    ({"scene_every": 0}, "scene_every must be a positive integer"),
    ({"reference": "sphere"}, "reference must be 'auto', None or an analytic shape"),
    ({"origin": [1.0, 2.0]}, r"origin must have shape \(3,\)"),
])
def test_bad_arguments(sphere, kwargs, message):
    with pytest.raises(wrapsim.InputError, match=message):
        WrapEnv(sphere, **kwargs)


def test_step_before_reset(sphere):
    with pytest.raises(RuntimeError, match="call reset"):
        WrapEnv(sphere).step(None)


def test_analytic_obstacle(tmp_path):
    env = WrapEnv(wrapsim.Ellipsoid((1.0, 0.75, 0.5)), motion="normal", log_dir=tmp_path, max_episode_steps=5)
    obs, info = env.reset(seed=0)
    for _ in range(5):
        obs, *_ , info = env.step(None)
    env.close()
    assert info["status"] == "converged" and info["length_ref"] is None
    assert validate_log(next(tmp_path.glob("*.mcap"))).ok
