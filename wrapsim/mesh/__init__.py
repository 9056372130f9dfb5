"""Triangle-mesh surfaces: loading (trimesh formats, VTP), validation, repair, built-ins, point
location, and the :class:`Surface` that composes them with the heat method."""

from .builtin import ELLIPSOID_RADII, builtin_names, icosphere
from .load import load_surface
from .locate import SurfacePoint
from .repair import RepairReport, repair_mesh, weld_coincident
from .surface import Surface
from .validation import check_mesh
from .vtp import read_vtp

__all__ = ["ELLIPSOID_RADII", "RepairReport", "Surface", "SurfacePoint", "builtin_names", "check_mesh",
           "icosphere", "load_surface", "read_vtp", "repair_mesh", "weld_coincident"]
