"""``load_surface``: a Surface from a file, a built-in name or arrays."""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

import numpy as np

from .. import defaults
from ..checks import positive
from ..errors import InputError, MeshError
from .builtin import builtin_arrays, builtin_names, builtin_shape
from .repair import RepairReport, repair_mesh, weld_coincident
from .surface import Surface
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
        STL files store every triangle's corners separately: their exactly
        coincident vertices are welded on load, and the count is kept in
        ``surface.repair_report.welded_vertices`` (and logged).
    scale : float
        Factor applied to the coordinates (e.g. 0.001 for a mesh in millimetres).
    repair : bool
        Apply :func:`~wrapsim.mesh.repair.repair_mesh` first (which also flips an
        inside-out mesh); what it changed is logged and kept in ``surface.repair_report``.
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
        When the file cannot be read or the mesh is not a closed, outward
        oriented manifold (an inside-out mesh is refused unless ``repair=True``).
    InputError
        When ``scale`` is not positive and finite, or ``source`` names neither
        a file nor a built-in surface.
    """
    try:
        scale = positive("scale", scale)
    except InputError as err:
        raise MeshError(f"scale must be a positive finite number; got {scale!r}") from err
    welded = 0
    if isinstance(source, Surface):
        if scale == 1.0 and not repair and not options:
            return source
        V, F, label = source.vertices, source.faces, name or source.name
    elif isinstance(source, tuple) and len(source) == 2:
        V, F, label = source[0], source[1], name or "mesh"
    else:
        V, F, label, welded = _read(source)
        label = name or label
        if "source" not in options:
            options["source"] = os.fspath(source) if scale == 1.0 else None
    V = np.asarray(V, dtype=np.float64) * scale
    report = None
    if repair:
        V, F, report = repair_mesh(V, F)
    if welded:
        report = report or RepairReport()
        report.welded_vertices = welded
    if report is not None:
        log.info("%s: %s", label, report)
    if isinstance(source, str) and source in builtin_names() and "analytic" not in options:
        options["analytic"] = builtin_shape(source, scale)
    return Surface(V, F, name=label, repair_report=report, **options)


def _read(source) -> tuple[np.ndarray, np.ndarray, str, int]:
    """Vertices, faces, label and the number of vertices welded on load."""
    text = os.fspath(source) if isinstance(source, (str, os.PathLike)) else None
    if text is None:
        raise MeshError(f"source must be a path, a built-in name, a Surface or (V, F); got {type(source).__name__}")
    if text in builtin_names():
        V, F = builtin_arrays(text)
        return V, F, text, 0
    path = Path(text)
    if not path.is_file():
        raise InputError(
            f"source must be a mesh file or a built-in surface ({', '.join(builtin_names())}); "
            f"got {text!r}, which is neither a file nor a built-in surface"
        )
    suffix = path.suffix.lower()
    if suffix == ".vtp":
        V, F = read_vtp(path)
    elif suffix in TRIMESH_SUFFIXES:
        V, F = _read_trimesh(path)
    else:
        raise MeshError(f"{path}: unsupported file type {suffix!r}; expected .vtp or one of {TRIMESH_SUFFIXES}")
    welded = 0
    if suffix in defaults.WELD_SUFFIXES:
        V, F, welded = weld_coincident(V, F)
    return V, F, path.stem, welded


def _read_trimesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh  # lazy: importing trimesh costs 0.8 s of CPU here; built-in and .vtp surfaces do not need it

    try:
        # process=False: trimesh must not merge or drop anything behind our back (STL welding is ours).
        loaded = trimesh.load(path, process=False, force="mesh")
    except Exception as err:  # trimesh raises many types for unreadable files
        raise MeshError(f"{path}: trimesh cannot read it ({type(err).__name__}: {err})") from None
    if not hasattr(loaded, "faces") or len(loaded.faces) == 0:
        raise MeshError(f"{path}: no triangles found")
    return np.asarray(loaded.vertices, dtype=np.float64), np.asarray(loaded.faces, dtype=np.int64)
