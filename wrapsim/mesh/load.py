"""``load_surface``: a Surface from a file, a built-in name or arrays."""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MeshError
from .builtin import builtin_arrays, builtin_names, builtin_shape
from .surface import Surface
from .validation import repair_mesh
from .vtp import read_vtp

log = logging.getLogger("wrapsim")

#: File suffixes read through trimesh.
TRIMESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf")


def load_surface(source: Any, *, scale: float = 1.0, repair: bool = False, name: str | None = None,
                 **options: Any) -> Surface:
    """Load a closed triangle mesh as a :class:`Surface`.

    Parameters
    ----------
    source : str, path-like, Surface or (V, F)
        A mesh file (``.vtp`` read natively; STL, OBJ, PLY, OFF, GLB through
        trimesh), a built-in name (``sphere-162``, ``sphere-642``,
        ``sphere-2562``, ``sphere-10242``, ``sphere-40962``, ``ellipsoid``),
        a Surface (returned unchanged when ``scale == 1``) or a pair of arrays.
    scale : float
        Factor applied to the coordinates (e.g. 0.001 for a mesh in millimetres).
    repair : bool
        Apply :func:`~wrapsim.mesh.validation.repair_mesh` first; what it
        changed is logged and kept in ``surface.repair_report``.
    name : str, optional
        Label for logs; defaults to the built-in name or the file stem.
    **options
        Passed to :class:`Surface` (``heat_time_factor``, ``distance_mode``,
        ``matrix_max_bytes``, ``analytic``).  Built-in surfaces remember the
        smooth shape they approximate (``surface.analytic``: a unit
        :class:`~wrapsim.analytic.Sphere` or the
        :class:`~wrapsim.analytic.Ellipsoid` of ``ELLIPSOID_RADII``, scaled).

    Raises
    ------
    MeshError
        When the file cannot be read or the mesh is not a closed oriented manifold.
    FileNotFoundError
        When ``source`` names neither a file nor a built-in surface.
    """
    if not np.isfinite(scale) or scale <= 0:
        raise MeshError(f"scale must be a positive finite number; got {scale!r}")
    if isinstance(source, Surface):
        if scale == 1.0 and not repair and not options:
            return source
        V, F, label = source.vertices, source.faces, name or source.name
    elif isinstance(source, tuple) and len(source) == 2:
        V, F, label = source[0], source[1], name or "mesh"
    else:
        V, F, label = _read(source)
        label = name or label
        if "source" not in options:
            options["source"] = os.fspath(source) if scale == 1.0 else None
    V = np.asarray(V, dtype=np.float64) * scale
    report = None
    if repair:
        V, F, report = repair_mesh(V, F)
        log.info("%s: %s", label, report)
    if isinstance(source, str) and source in builtin_names() and "analytic" not in options:
        options["analytic"] = builtin_shape(source, scale)
    return Surface(V, F, name=label, repair_report=report, **options)


def _read(source) -> tuple[np.ndarray, np.ndarray, str]:
    text = os.fspath(source) if isinstance(source, (str, os.PathLike)) else None
    if text is None:
        raise MeshError(f"source must be a path, a built-in name, a Surface or (V, F); got {type(source).__name__}")
    if text in builtin_names():
        V, F = builtin_arrays(text)
        return V, F, text
    path = Path(text)
    if not path.is_file():
        raise FileNotFoundError(
            f"{text!r} is neither a file nor a built-in surface (built-ins: {', '.join(builtin_names())})"
        )
    suffix = path.suffix.lower()
    if suffix == ".vtp":
        V, F = read_vtp(path)
    elif suffix in TRIMESH_SUFFIXES:
        V, F = _read_trimesh(path)
    else:
        raise MeshError(f"{path}: unsupported file type {suffix!r}; expected .vtp or one of {TRIMESH_SUFFIXES}")
    return V, F, path.stem


def _read_trimesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    try:
        # process=False: trimesh must not merge or drop anything behind our back.
        loaded = trimesh.load(path, process=False, force="mesh")
    except Exception as err:  # trimesh raises many types for unreadable files
        raise MeshError(f"{path}: trimesh cannot read it ({type(err).__name__}: {err})") from None
    if not hasattr(loaded, "faces") or len(loaded.faces) == 0:
        raise MeshError(f"{path}: no triangles found")
    return np.asarray(loaded.vertices, dtype=np.float64), np.asarray(loaded.faces, dtype=np.int64)
