"""A plain, non-editable install works in a fresh interpreter and does not clash with
another distribution that owns a top-level ``envs`` package."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: What a build reads: the project file, the README (its long description) and the two package folders.
SOURCES = ("pyproject.toml", "README.md", "wrapsim", "envs")
BUILD_LEFTOVERS = ("build", "dist", "wrapsim.egg-info")


def _leftovers() -> set[str]:
    return {name for name in BUILD_LEFTOVERS if (ROOT / name).exists()}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The wheel, built from a copy of the sources in tmp_path: the checkout is never written."""
    before = _leftovers()
    src = tmp_path_factory.mktemp("src")
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(ROOT / name, src / name)
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out),
                    str(src)], check=True, timeout=600, cwd=src)
    _built["before"], _built["after"] = before, _leftovers()
    return next(out.glob("wrapsim-*.whl"))


_built: dict = {}


def test_building_leaves_nothing_in_the_checkout(wheel):
    assert wheel.is_file()
    assert _built["after"] == _built["before"], f"the build wrote {_built['after'] - _built['before']} into the checkout"


def test_wheel_ships_envs_under_the_wrapsim_namespace(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert "wrapsim/envs/__init__.py" in names and "wrapsim/envs/wrap_env.py" in names
    assert not any(n.startswith("envs/") for n in names)
    assert not any(n.startswith("tests/") or n.endswith(".mcap") for n in names)


def test_installed_copy_coexists_with_a_foreign_envs_package(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
                   check=True, timeout=600)
    assert not (target / "envs").exists()
    other = tmp_path / "other"
    (other / "envs").mkdir(parents=True)
    (other / "envs" / "__init__.py").write_text("OWNER = 'someone else'\n")
    script = (
        "import envs, gymnasium, wrapsim, wrapsim.envs\n"
        "assert envs.OWNER == 'someone else'\n"
        "assert wrapsim.__file__.startswith(%r)\n"
        "env = gymnasium.make('wrapsim:wrapsim/Wrap-v0', surface='sphere-162', motion='normal',"
        " disable_env_checker=True)\n"
        "obs, info = env.reset(seed=0)\n"
        "print(info['status'])\n" % str(target)
    )
    env = {"PYTHONPATH": f"{target}:{other}", "PATH": "/usr/bin:/bin",
           "WRAPSIM_CACHE_DIR": os.environ["WRAPSIM_CACHE_DIR"]}  # the session's tmp cache (conftest)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "converged"
