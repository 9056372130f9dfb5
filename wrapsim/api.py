"""``wrap``: one entry point for mesh surfaces and analytic shapes."""

from __future__ import annotations

from typing import Any

from .analytic.shapes import Shape
from .analytic.solver import wrap_shape
from .mesh.surface import Surface
from .errors import InputError
from .result import WrapResult
from .wrap.multi import wrap_obstacles
from .wrap.solver import wrap_mesh, wrap_meshes


def wrap(obstacle: Any, origin: Any, insertion: Any, *, warm_start: WrapResult | None = None,
         hint: Any = None, **options: Any) -> WrapResult:
    """Wrap a cable from ``origin`` to ``insertion`` over one obstacle or several.

    Parameters
    ----------
    obstacle : Surface, wrapsim.analytic.Shape, or a list of them
        A triangle mesh (solved with the paper's Newton method on heat-method
        distance fields, any number of contact segments), a smooth shape
        (solved with the Scholz et al. 2016 method), or a list: the cable may
        touch or miss each, in list order (the OpenSim convention), and
        ``ContactSegment.obstacle`` indexes the list.  A list of meshes only
        is solved jointly (:func:`wrapsim.wrap.solver.wrap_meshes`); a list
        with analytic shapes by :func:`wrapsim.wrap.multi.wrap_obstacles`.
    origin, insertion : (3,) array_like
        Endpoints O and I in metres, outside the obstacle.
    warm_start : WrapResult, optional
        The previous step's result; its contact points seed the solve.
    hint : (3,) array_like, optional
        A point near the side of the obstacle to wrap on (analytic shapes);
        over a list with shapes, one entry (None or a point) per obstacle.
    **options
        Solver options, see :func:`wrapsim.wrap.solver.wrap_mesh`,
        :func:`wrapsim.analytic.solver.wrap_shape` and
        :func:`wrapsim.wrap.multi.wrap_obstacles`.

    Returns
    -------
    WrapResult
    """
    if isinstance(obstacle, (list, tuple)):
        if len(obstacle) == 1:
            return wrap(obstacle[0], origin, insertion, warm_start=warm_start, hint=hint, **options)
        if obstacle and all(isinstance(o, Surface) for o in obstacle):
            if hint is not None:
                raise InputError(f"hint is only used by analytic shapes; got {hint!r}")
            return wrap_meshes(list(obstacle), origin, insertion, warm_start=warm_start, **options)
        return wrap_obstacles(list(obstacle), origin, insertion, warm_start=warm_start, hint=hint, **options)
    if isinstance(obstacle, Surface):
        return wrap_mesh(obstacle, origin, insertion, warm_start=warm_start, hint=hint, **options)
    if isinstance(obstacle, Shape):
        return wrap_shape(obstacle, origin, insertion, warm_start=warm_start, hint=hint, **options)
    raise InputError(f"obstacle must be a wrapsim.Surface or a wrapsim.analytic shape; got {type(obstacle).__name__}")
