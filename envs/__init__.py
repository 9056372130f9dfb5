"""Gymnasium environments of wrapsim, installed as ``wrapsim.envs``.

This folder is the repository's top-level ``envs/``; pyproject.toml maps it to
the ``wrapsim.envs`` package so that it never clashes with other
distributions that own a top-level ``envs`` package.  The environments are
thin: all geometry lives in ``wrapsim``.

``import wrapsim`` registers ``wrapsim/Wrap-v0`` (see :func:`register`)::

    env = gymnasium.make("wrapsim:wrapsim/Wrap-v0", surface="ellipsoid", motion="normal")
"""

from __future__ import annotations

ENV_ID = "wrapsim/Wrap-v0"


def register() -> None:
    """Register ``wrapsim/Wrap-v0`` with Gymnasium (once per process)."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        # No TimeLimit from the registry: the environment truncates at its own
        # max_episode_steps (default 50), and gymnasium.make(..., max_episode_steps=N)
        # still works (it sets both).
        gymnasium.register(id=ENV_ID, entry_point="wrapsim.envs.wrap_env:WrapEnv")
