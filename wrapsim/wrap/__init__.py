"""Wrapping on triangle meshes: surface points and walking, the residual and its Jacobian,
Marching initialization, the Newton solver, results, random cases and motions.

Data flows :mod:`~wrapsim.wrap.walk` -> :mod:`~wrapsim.wrap.residual` ->
:mod:`~wrapsim.wrap.marching` / :mod:`~wrapsim.wrap.silhouette` ->
:mod:`~wrapsim.wrap.solver` -> :mod:`~wrapsim.wrap.result`; :func:`wrap` in
:mod:`~wrapsim.wrap.api` dispatches meshes and analytic shapes.
"""

from .api import wrap
from .result import ContactPoint, Status, WrapResult
from .solver import wrap_mesh

__all__ = ["ContactPoint", "Status", "WrapResult", "wrap", "wrap_mesh"]
