"""Per-surface solver data (walker, contact model and the arrays their compiled kernels read),
owned by the solver layer.

The data are built once per :class:`~wrapsim.Surface` on first use and kept in
a weak-keyed dictionary: they live as long as the surface does and are never
written into the surface.  Nothing in a cache entry refers back to its
surface strongly (that would keep every surface alive for ever).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np

from ..mesh.surface import Surface
from .contact_model import ContactModel
from .global_stage import VisibilityGraph, visibility_graph
from .walker import SurfaceWalker


@dataclass
class SolverCache:
    """What the mesh solver precomputes on one surface."""

    walker: SurfaceWalker
    model: ContactModel
    #: The global stage's visibility graph (non-convex surfaces), built on first use.
    graph: VisibilityGraph | None = field(default=None)
    #: Visibility graphs over this surface and the ones that follow it in a solve over several
    #: meshes (keyed by their content hashes), with each surface's first face in the union.
    union_graphs: dict = field(default_factory=dict)


_CACHE: "weakref.WeakKeyDictionary[Surface, SolverCache]" = weakref.WeakKeyDictionary()


def solver_cache(surface: Surface) -> SolverCache:
    """The surface's :class:`SolverCache`, built on first use."""
    hit = _CACHE.get(surface)
    if hit is None:
        walker = SurfaceWalker(surface)
        hit = _CACHE[surface] = SolverCache(walker, ContactModel(surface, walker))
    return hit



def graph_of(surface: Surface) -> VisibilityGraph:
    """The surface's visibility graph for the global stage (:mod:`wrapsim.wrap.global_stage`)."""
    cache = solver_cache(surface)
    if cache.graph is None:
        cache.graph = visibility_graph(surface.vertices, surface.faces)
    return cache.graph


def model_of(surface: Surface) -> ContactModel:
    """The surface's :class:`~wrapsim.wrap.contact_model.ContactModel` (from :func:`solver_cache`)."""
    return solver_cache(surface).model


def union_graph_of(surfaces) -> tuple[VisibilityGraph, tuple[int, ...]]:
    """One visibility graph over several surfaces together (their vertices and faces stacked), and
    the index of each surface's first face in it.  The graph's free moves then run between the
    surfaces too; it is kept with the first surface's cache."""
    surfaces = tuple(surfaces)
    cache = solver_cache(surfaces[0])
    key = tuple(s.content_hash for s in surfaces)
    hit = cache.union_graphs.get(key)
    if hit is None:
        offsets, vertex_offset, faces = [], 0, []
        for s in surfaces:
            offsets.append(sum(len(f) for f in faces))
            faces.append(s.faces + vertex_offset)
            vertex_offset += len(s.vertices)
        V = np.vstack([s.vertices for s in surfaces])
        hit = cache.union_graphs[key] = (visibility_graph(V, np.vstack(faces)), tuple(offsets))
    return hit
