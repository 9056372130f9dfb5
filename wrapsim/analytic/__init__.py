"""Smooth analytic wrapping surfaces (sphere, cylinder, ellipsoid, torus) and the Scholz et al. (2016) solver.

::

    from wrapsim.analytic import Ellipsoid, wrap_shape
    shape = Ellipsoid((1.0, 0.75, 0.5))
    result = wrap_shape(shape, origin, insertion, hint=(0, 1, 0))
    result = wrap_shape(shape, origin2, insertion, warm_start=result)

:func:`sphere_wrap` and :func:`cylinder_wrap` are the closed-form references.
"""

from .closed_form import cylinder_wrap, sphere_wrap
from .shapes import Cylinder, Ellipsoid, Shape, Sphere, Torus
from .solver import wrap_shape

__all__ = ["Cylinder", "Ellipsoid", "Shape", "Sphere", "Torus", "cylinder_wrap", "sphere_wrap", "wrap_shape"]
