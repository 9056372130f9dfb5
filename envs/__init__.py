"""Gymnasium environments of wrapsim, installed as ``wrapsim.envs``.

This folder is the repository's top-level ``envs/``; pyproject.toml maps it to
the ``wrapsim.envs`` package so that it never clashes with other
distributions that own a top-level ``envs`` package.  The environments are
thin: all geometry lives in ``wrapsim``.
"""
