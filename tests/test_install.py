"""A plain, non-editable install works in a fresh interpreter and does not clash with
another distribution that owns a top-level ``envs`` package."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _top_level() -> set[str]:
    return {p.name for p in ROOT.iterdir()}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The wheel, built straight from the checkout (as `pip install .` does) into tmp_path."""
    before = _top_level()
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out),
                    str(ROOT)], check=True, timeout=600, cwd=out)
    _built["before"], _built["after"] = before, _top_level()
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
