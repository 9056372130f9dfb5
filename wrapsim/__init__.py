"""wrapsim: muscle wrapping directly on bone triangle meshes with heat-method geodesics.

Public API::

    surface = wrapsim.load_surface("ellipsoid")        # or a .vtp/.stl path, or (V, F)
    d = surface.distance(0)                             # heat-method geodesic distance
    result = wrapsim.wrap(surface, origin, insertion)  # O -> P ~ Q -> I
    result.length, result.rate(v_origin, v_insertion)
"""

from .errors import ConvergenceError, InputError, LogError, MemoryLimitError, MeshError, WrapsimError
from .mesh import ELLIPSOID_RADII, RepairReport, Surface, SurfacePoint, load_surface, repair_mesh
from .wrap.result import ContactPoint, Status, WrapResult
from . import analytic

__version__ = "0.1.0"

__all__ = [
    "ConvergenceError", "ContactPoint", "ELLIPSOID_RADII", "InputError", "LogError", "MemoryLimitError",
    "MeshError", "RepairReport", "Status", "Surface", "SurfacePoint", "WrapResult", "WrapsimError",
    "__version__", "load_surface", "repair_mesh",
]
