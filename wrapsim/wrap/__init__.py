"""Wrapping on triangle meshes: surface points and walking, the residual and its Jacobian,
Marching initialization, the Newton solver, random cases and motions.

Data flows :mod:`~wrapsim.wrap.walk` -> :mod:`~wrapsim.wrap.residual` ->
:mod:`~wrapsim.wrap.marching` / :mod:`~wrapsim.wrap.silhouette` ->
:mod:`~wrapsim.wrap.solver`, which returns a :class:`~wrapsim.result.WrapResult`;
:func:`wrapsim.wrap` (in :mod:`wrapsim.api`) dispatches meshes and analytic shapes.
"""

from .solver import MeshWarmState, wrap_mesh

__all__ = ["MeshWarmState", "wrap_mesh"]
