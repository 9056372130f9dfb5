"""Smooth analytic wrapping surfaces (sphere, cylinder, ellipsoid, torus) and the Scholz et al. (2016) solver.

::

    from wrapsim.analytic import Ellipsoid, wrap_shape
    shape = Ellipsoid((1.0, 0.75, 0.5))
    result = wrap_shape(shape, origin, insertion, hint=(0, 1, 0))
    result = wrap_shape(shape, origin2, insertion, warm_start=result)

:func:`sphere_wrap` and :func:`cylinder_wrap` are the closed-form references.
:func:`twin` gives the shape a mesh approximates (``surface.analytic`` is its plain
description, e.g. ``{"kind": "ellipsoid", "radii": (1.0, 0.75, 0.5)}``).

Module order (each imports only those above it): ``implicit`` (the shapes'
implicit functions, compiled), ``geodesics`` (geodesic shots, compiled),
``path`` (residual, Jacobian, update, results), ``side``, ``meshes``,
``shapes`` (the classes), ``closed_form``, ``solver`` (Newton and the warm step).
"""

from .closed_form import cylinder_wrap, sphere_wrap
from .shapes import Cylinder, Ellipsoid, Shape, Sphere, Torus, shape_from_description, twin
from .solver import wrap_shape

__all__ = ["Cylinder", "Ellipsoid", "Shape", "Sphere", "Torus", "cylinder_wrap", "shape_from_description",
           "sphere_wrap", "twin", "wrap_shape"]
