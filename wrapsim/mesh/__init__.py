"""Triangle-mesh surfaces: loading (trimesh formats, VTP), validation, repair, built-ins, point location."""

from .builtin import ELLIPSOID_RADII, builtin_names, icosphere
from .load import load_surface
from .locate import SurfacePoint
from .surface import Surface
from .validation import RepairReport, check_mesh, repair_mesh
from .vtp import read_vtp

__all__ = ["ELLIPSOID_RADII", "RepairReport", "Surface", "SurfacePoint", "builtin_names", "check_mesh",
           "icosphere", "load_surface", "read_vtp", "repair_mesh"]
