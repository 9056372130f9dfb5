"""Shared fixtures: built-in surfaces, the OpenSim bone meshes and a subdivided femur."""

from __future__ import annotations

from pathlib import Path

import atexit
import shutil
import tempfile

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
