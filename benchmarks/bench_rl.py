"""The tracking task is learnable: PPO (stable-baselines3) for a fixed budget against the zero action.

``wrapsim/Wrap-v0`` on the 2562-vertex ellipsoid, agent control of the
origin, the default target L0 (1 + 0.05 sin 2 pi t), 50-step episodes, no
reference solution.  PPO with stable-baselines3's defaults (MLP 64-64, 10
epochs) except for a shorter rollout (256 steps per env, 4 envs in
subprocesses, batch 256), a larger learning rate (1e-3), a horizon to match
the task (gamma 0.9: the reward of a step depends on that step's action)
and less initial exploration noise (log std -1.5: actions are in [-1, 1])
trains for ``--steps`` environment steps from seed 0; then the trained policy (deterministic), the zero action and
uniformly random actions are scored on the same evaluation episodes
(their own seeds, never seen in training).  Reported: mean episode return
(sum of -|L - L*| / L0 over 50 steps) with its standard deviation and the
mean relative tracking error |L - L*| / L0.

Needs the ``rl`` extra: ``pip install 'wrapsim[rl]'`` (stable-baselines3, torch).

    python benchmarks/bench_rl.py [--steps 40000] [--episodes 20]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
from _record import record

import wrapsim

ID = "wrapsim:wrapsim/Wrap-v0"
EVAL_SEED = 10_000  # evaluation episodes use seeds EVAL_SEED, EVAL_SEED + 1, ...


def make_env(surface):
    return gym.make(ID, surface=surface, reference=None, disable_env_checker=True)


def score(env, policy, episodes: int) -> np.ndarray:
    """Episode returns of ``policy(obs) -> action`` on the evaluation seeds."""
    returns = []
    for k in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + k)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
    return np.array(returns)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40_000, help="training budget in environment steps")
    parser.add_argument("--episodes", type=int, default=20, help="evaluation episodes per policy")
    args = parser.parse_args()
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import SubprocVecEnv
    except ImportError as err:
        raise SystemExit(f"bench_rl needs the rl extra: pip install 'wrapsim[rl]' ({err})")
    import stable_baselines3

    torch.set_num_threads(1)
    surface = wrapsim.load_surface("ellipsoid")
    surface.distance_table  # precompute once, outside the timings
    train = make_vec_env(make_env, n_envs=4, seed=0, vec_env_cls=SubprocVecEnv, env_kwargs={"surface": "ellipsoid"})
    model = PPO("MlpPolicy", train, n_steps=256, batch_size=256, learning_rate=1e-3, gamma=0.9,
                policy_kwargs={"log_std_init": -1.5}, seed=0, verbose=0, device="cpu")
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    train_s = time.perf_counter() - start  # wall time: the envs run in subprocesses
    train.close()

    env = make_env(surface)
    shape = env.action_space.shape
    rng = np.random.default_rng(0)
    policies = {
        "zero action (baseline)": lambda obs: np.zeros(shape, np.float32),
        "uniform random action": lambda obs: rng.uniform(-1, 1, shape).astype(np.float32),
        f"PPO, {args.steps:,} steps": lambda obs: model.predict(obs, deterministic=True)[0],
    }
    rows = {name: score(env, policy, args.episodes) for name, policy in policies.items()}
    env.close()
    steps = 50
    zero = rows["zero action (baseline)"]
    ppo = rows[f"PPO, {args.steps:,} steps"]
    lines = [
        "## The tracking task is learnable (issue 11)",
        "",
        f"`wrapsim/Wrap-v0` on the 2562-vertex ellipsoid, agent control of the origin, default target "
        f"L0 (1 + 0.05 sin 2πt), {steps}-step episodes, no reference.",
        f"PPO (stable-baselines3 {stable_baselines3.__version__}, torch {torch.__version__.split('+')[0]}, "
        f"defaults but n_steps 256 x 4 envs, batch 256, lr 1e-3, gamma 0.9, log std -1.5; seed 0) trained for {args.steps:,} steps in {train_s:.0f} s; each policy scored on "
        f"the same {args.episodes} evaluation episodes (seeds {EVAL_SEED}-{EVAL_SEED + args.episodes - 1}, "
        f"never trained on).",
        "",
        "| policy | episode return, mean ± sd | mean tracking error abs(L - L*)/L0 |",
        "|---|---|---|",
    ]
    for name, r in rows.items():
        lines.append(f"| {name} | {r.mean():.3f} ± {r.std():.3f} | {100 * -r.mean() / steps:.2f} % |")
    wins = int(np.sum(ppo > zero))
    lines += ["", f"PPO scores better than the zero action on {wins} of {args.episodes} episodes; its mean return is "
              f"{ppo.mean() / zero.mean():.2f}x the baseline's (lower magnitude is better)."]
    record("bench_rl", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":  # the guard SubprocVecEnv's workers need
    main()
