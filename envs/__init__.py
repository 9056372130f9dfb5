"""Gymnasium environments of wrapsim, installed as ``wrapsim.envs``.

This folder is the repository's top-level ``envs/``; pyproject.toml maps it to
the ``wrapsim.envs`` package so that it never clashes with other
distributions that own a top-level ``envs`` package.  The environments are
thin: all geometry lives in ``wrapsim``.

``import wrapsim`` registers ``wrapsim/Wrap-v0`` (see :func:`register`) by a
string entry point: the environment module is imported only when an
environment is made::

    env = gymnasium.make("wrapsim:wrapsim/Wrap-v0", surface="ellipsoid", motion="normal")
"""

from __future__ import annotations

ENV_ID = "wrapsim/Wrap-v0"
#: Several cables over one obstacle, stepped together (envs/many_env.py).
MANY_ENV_ID = "wrapsim/WrapMany-v0"
#: Episode length given to Gymnasium's TimeLimit wrapper (50 steps of 0.02 s, paper §2.4).
MAX_EPISODE_STEPS = 50


def register() -> None:
    """Register ``wrapsim/Wrap-v0`` and ``wrapsim/WrapMany-v0`` with Gymnasium (once per process).

    ``gymnasium.make`` wraps it in ``TimeLimit(max_episode_steps=50)``;
    ``gymnasium.make(..., max_episode_steps=N)`` sets another limit.
    """
    import gymnasium  # lazy: `import wrapsim.envs` for ENV_ID alone stays light

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="wrapsim.envs.wrap_env:WrapEnv",
                           max_episode_steps=MAX_EPISODE_STEPS)
    if MANY_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=MANY_ENV_ID, entry_point="wrapsim.envs.many_env:WrapManyEnv",
                           max_episode_steps=MAX_EPISODE_STEPS)
