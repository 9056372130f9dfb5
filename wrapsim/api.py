"""``wrap``: one entry point for mesh surfaces and analytic shapes."""

from __future__ import annotations

from typing import Any

from .analytic.shapes import Shape
from .analytic.solver import wrap_shape
from .mesh.surface import Surface
from .errors import InputError
from .result import WrapResult
from .wrap.solver import wrap_mesh


def wrap(obstacle: Any, origin: Any, insertion: Any, *, warm_start: WrapResult | None = None,
         hint: Any = None, **options: Any) -> WrapResult:
    """Wrap a cable from ``origin`` to ``insertion`` over one obstacle.

    Parameters
    ----------
    obstacle : Surface or wrapsim.analytic.Shape
        A triangle mesh (solved with the paper's Newton method on heat-method
        distance fields) or a smooth shape (solved with the Scholz et al.
        2016 method).
    origin, insertion : (3,) array_like
        Endpoints O and I in metres, outside the obstacle.
    warm_start : WrapResult, optional
        The previous step's result; its contact points seed the solve.
    hint : (3,) array_like, optional
        A point near the side of the obstacle to wrap on (analytic shapes).
    **options
        Solver options, see :func:`wrapsim.wrap.solver.wrap_mesh` and
        :func:`wrapsim.analytic.solver.wrap_shape`.

    Returns
    -------
    WrapResult
    """
    if isinstance(obstacle, Surface):
        return wrap_mesh(obstacle, origin, insertion, warm_start=warm_start, hint=hint, **options)
    if isinstance(obstacle, Shape):
        return wrap_shape(obstacle, origin, insertion, warm_start=warm_start, hint=hint, **options)
    raise InputError(f"obstacle must be a wrapsim.Surface or a wrapsim.analytic shape; got {type(obstacle).__name__}")
