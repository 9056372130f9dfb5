"""Shared fixtures: built-in surfaces, the OpenSim bone meshes and a subdivided femur."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings
from hypothesis.configuration import set_hypothesis_home_dir

import wrapsim

# Hypothesis writes nothing into the checkout: no example database, and its other files
# (.hypothesis/constants) go to a temporary folder removed at exit.
_HYPOTHESIS_HOME = tempfile.mkdtemp(prefix="wrapsim-hypothesis-")
atexit.register(shutil.rmtree, _HYPOTHESIS_HOME, ignore_errors=True)
set_hypothesis_home_dir(_HYPOTHESIS_HOME)
settings.register_profile("wrapsim", database=None)
settings.load_profile("wrapsim")

DATA_DIR = Path(__file__).resolve().parent / "data"
MESH_DIR = DATA_DIR / "meshes"  # copies of ../shared/data/meshes, see its README
BONES = ["femur_r", "tibia_r", "humerus_rv", "pelvis_rv", "scapula_rv"]


@pytest.fixture(scope="session", autouse=True)
def _disk_cache_in_tmp(tmp_path_factory):
    """Keep wrapsim's disk cache (wrapsim.mesh.cache) out of the user's home: one empty cache
    directory per test session, inherited by subprocesses through the environment."""
    old = os.environ.get("WRAPSIM_CACHE_DIR")
    os.environ["WRAPSIM_CACHE_DIR"] = str(tmp_path_factory.mktemp("wrapsim-cache"))
    yield
    if old is None:
        os.environ.pop("WRAPSIM_CACHE_DIR", None)
    else:
        os.environ["WRAPSIM_CACHE_DIR"] = old


def bone_path(name: str) -> Path:
    return MESH_DIR / f"{name}.vtp"


def subdivided(surface: wrapsim.Surface, levels: int) -> wrapsim.Surface:
    """Midpoint (flat) subdivision: the same polyhedron with 4**levels times the faces."""
    return surface.subdivided(levels)


@pytest.fixture(scope="session")
def sphere_2562() -> wrapsim.Surface:
    return wrapsim.load_surface("sphere-2562")


@pytest.fixture(scope="session")
def ellipsoid() -> wrapsim.Surface:
    return wrapsim.load_surface("ellipsoid")


@pytest.fixture(scope="session")
def femur() -> wrapsim.Surface:
    return wrapsim.load_surface(bone_path("femur_r"))


@pytest.fixture(scope="session")
def femur_30k(femur) -> wrapsim.Surface:
    return subdivided(femur, 3)


@pytest.fixture
def no_taut_fallback(monkeypatch):
    """Cold solves without the global stage's taut path after the Newton starts: what is reported
    when nothing verifies (the taut path otherwise rescues a crippled Newton)."""
    from wrapsim.wrap import solver

    monkeypatch.setattr(solver._Solver, "_global_taut", lambda self, surface, O, I: [])
