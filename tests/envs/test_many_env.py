"""wrapsim/WrapMany-v0: several cables over one obstacle, each exactly the single-cable env's cable."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wrapsim
from wrapsim.envs.many_env import ROW_SIZE, WrapManyEnv
from wrapsim.envs.wrap_env import WrapEnv

ID = "wrapsim:wrapsim/WrapMany-v0"


@pytest.fixture(scope="module")
def sphere():
    return wrapsim.load_surface("sphere-642")


def test_registered_with_a_time_limit(sphere):
    assert gym.spec("wrapsim/WrapMany-v0").max_episode_steps == 50
    env = gym.make(ID, surface=sphere, n_cables=2, motion="tangent", max_episode_steps=3, disable_env_checker=True)
    env.reset(seed=0)
    assert [env.step(None)[3] for _ in range(3)] == [False, False, True]


def test_check_env_passes(sphere):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Gymnasium warns about the infinite bounds of normalised entries
        check_env(WrapManyEnv(sphere, n_cables=3), skip_render_check=True)


@pytest.mark.parametrize("frame", ["cable", "world"])
def test_every_cable_is_the_single_cable_env(sphere, frame):
    """Same start, same action row: the same lengths, bit for bit, and the same observation entries."""
    env = WrapManyEnv(sphere, n_cables=3, action_frame=frame)
    obs, info = env.reset(seed=2)
    assert obs.shape == (3, ROW_SIZE) and env.observation_space.contains(obs)
    singles = [WrapEnv(sphere, origin=env._O[k], insertion=env._I[k], action_frame=frame, reference=None)
               for k in range(3)]
    for s in singles:
        s.reset()
    rng = np.random.default_rng(0)
    for _ in range(6):
        a = rng.uniform(-0.5, 0.5, (3, 3)).astype(np.float32)
        obs, reward, terminated, _, info = env.step(a)
        rewards = []
        for k, s in enumerate(singles):
            o, r, _, _, si = s.step(a[k])
            assert info["lengths"][k] == si["length"] and info["target_lengths"][k] == si["target_length"]
            np.testing.assert_array_equal(obs[k, :6], o[[0, 1, 2, 12, 13, 14]])
            assert obs[k, 8] == o[26]
            rewards.append(r)
        assert reward == pytest.approx(np.mean(rewards), rel=1e-12) and not terminated
    assert info["statuses"].split(",") == ["converged"] * 3 and info["has_length"].all()


def test_an_origin_entering_the_obstacle_terminates_and_names_the_cable(sphere):
    env = WrapManyEnv(sphere, n_cables=2, max_speed=60.0, action_frame="world")
    O = [[-1.8, 0.4, 0.3], [0.0, 1.9, 0.4]]
    I = [[1.9, -0.2, 0.5], [0.2, -1.9, 0.1]]
    env.reset(options={"origins": O, "insertions": I})
    a = np.array([[0.9, -0.2, -0.15], [0.0, 0.0, 0.0]], np.float32)  # 1.8 m to the sphere's middle
    obs, reward, terminated, _, info = env.step(a)
    assert terminated and info["statuses"] == "endpoint_inside,converged"
    assert info["has_length"].tolist() == [False, True] and info["lengths"][0] == 0.0
    assert np.isfinite(obs).all() and np.isfinite(reward)
    with pytest.raises(wrapsim.InputError, match="the episode has terminated"):
        env.step(np.zeros((2, 3), np.float32))


@pytest.mark.parametrize("action, message", [
    (np.zeros((2, 3)), r"action must have shape \(3, 3\)"),
    (np.full((3, 3), np.nan), "action must be finite"),
    (np.full((3, 3), np.inf), "action must be finite"),
    (None, "None is only for a scripted motion"),
])
def test_bad_actions(sphere, action, message):
    env = WrapManyEnv(sphere, n_cables=3)
    env.reset(seed=0)
    with pytest.raises(wrapsim.InputError, match=message):
        env.step(action)


@pytest.mark.parametrize("kwargs, message", [
    ({"n_cables": 0}, "n_cables"),
    ({"action_frame": "body"}, "action_frame must be"),
    ({"motion": "sideways"}, "motion must be"),
])
def test_bad_arguments(sphere, kwargs, message):
    with pytest.raises(wrapsim.InputError, match=message):
        WrapManyEnv(sphere, **kwargs)


@pytest.mark.parametrize("options, message", [
    ({"origins": [[-1.8, 0.4, 0.3]]}, "both 'origins' and 'insertions'"),
    ({"origins": [[-1.8, 0.4, 0.3]], "insertions": [[1.9, -0.2, 0.5]]}, r"must have shape \(2, 3\)"),
    ({"origins": [[0.0, 0, 0]] * 2, "insertions": [[1.9, -0.2, 0.5]] * 2}, "cold solves of cables"),
    ({"seeds": 1}, "reset options must be among"),
])
def test_bad_reset_options(sphere, options, message):
    with pytest.raises(wrapsim.InputError, match=message):
        WrapManyEnv(sphere, n_cables=2).reset(options=options)


def test_step_before_reset(sphere):
    with pytest.raises(wrapsim.InputError, match="call reset"):
        WrapManyEnv(sphere, n_cables=2).step(np.zeros((2, 3), np.float32))


def test_a_step_is_one_wrap_many_call(sphere, monkeypatch):
    import wrapsim.envs.many_env as many

    calls = []
    real = many.wrap_many

    def counting(obstacle, origins, insertions, **kwargs):
        calls.append((len(origins), kwargs.get("warm_start")))
        return real(obstacle, origins, insertions, **kwargs)

    monkeypatch.setattr(many, "wrap_many", counting)
    env = WrapManyEnv(sphere, n_cables=4, motion="normal")
    env.reset(seed=0)
    calls.clear()
    env.step(None)
    env.step(None)
    assert [n for n, _ in calls] == [4, 4]  # one batch per step, warm-started from the previous one
    assert all(isinstance(w, wrapsim.BatchResult) and len(w) == 4 for _, w in calls)
