"""wrapsim: muscle wrapping directly on bone triangle meshes with heat-method geodesics.

Public API::

    surface = wrapsim.load_surface("ellipsoid")        # or a .vtp/.stl path, or (V, F)
    d = surface.distance(0)                             # heat-method geodesic distance
    result = wrapsim.wrap(surface, origin, insertion)  # O -> P ~ Q -> I
    result.length, result.rate(v_origin, v_insertion)
    shape = wrapsim.Ellipsoid((1.0, 0.75, 0.5))         # smooth shapes: Scholz et al. (2016)
    wrapsim.wrap(shape, origin, insertion)
    batch = wrapsim.wrap_many(surface, origins, insertions)  # (N, 3) each; batch.lengths
    env = gymnasium.make("wrapsim:wrapsim/Wrap-v0")     # registered on import (string entry point)

Subpackages: :mod:`wrapsim.mesh` (surfaces), :mod:`wrapsim.geometry`
(operators, heat method), :mod:`wrapsim.wrap` (the mesh solver),
:mod:`wrapsim.analytic` (smooth shapes), :mod:`wrapsim.logs` (MCAP),
:mod:`wrapsim.envs` (Gymnasium), :mod:`wrapsim.analysis` (continuity
metrics, the study, replay, figures), :mod:`wrapsim.cli` (command line).
"""

import importlib.util
import sys
from pathlib import Path

from .version import __version__


def _mount_checkout_envs() -> None:
    """Make ``wrapsim.envs`` importable from a source checkout that was not installed.

    Installed, pyproject.toml maps the repository's top-level ``envs/`` folder
    to ``wrapsim.envs``.  A bare checkout on ``sys.path`` (``python -m`` or
    ``python -c`` run from the repository root) has no such subpackage, so the
    folder beside this package is loaded under that name.
    """
    if importlib.util.find_spec(f"{__name__}.envs") is not None:
        return
    folder = Path(__file__).resolve().parent.parent / "envs"
    if not (folder / "__init__.py").is_file():
        return
    spec = importlib.util.spec_from_file_location(f"{__name__}.envs", folder / "__init__.py",
                                                  submodule_search_locations=[str(folder)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    globals()["envs"] = module


_mount_checkout_envs()

from . import analytic, logs
from .analytic import Cylinder, Ellipsoid, Shape, Sphere, Torus, sphere_wrap
from .errors import ConvergenceError, InputError, LogError, MemoryLimitError, MeshError, WrapsimError
from .mesh import ELLIPSOID_RADII, RepairReport, Surface, SurfacePoint, load_surface, repair_mesh
from .api import wrap
from .batch import BatchResult, wrap_many
from .result import ContactPoint, ContactSegment, Event, Status, WrapResult
from .envs import register as _register_envs

_register_envs()  # by a string entry point: the env module is imported only by gymnasium.make

__all__ = [
    "BatchResult", "ConvergenceError", "ContactPoint", "ContactSegment", "Event", "Cylinder", "ELLIPSOID_RADII", "Ellipsoid", "InputError", "LogError",
    "MemoryLimitError", "MeshError", "RepairReport", "Shape", "Sphere", "Status", "Surface", "SurfacePoint",
    "Torus", "WrapResult", "WrapsimError", "__version__", "analytic", "load_surface", "logs", "repair_mesh",
    "sphere_wrap", "wrap", "wrap_many",
]
