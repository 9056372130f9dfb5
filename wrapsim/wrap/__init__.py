"""Wrapping on triangle meshes: a chain of contact segments solved by Newton.

Data flows :mod:`~wrapsim.wrap.walker` (moving surface points) ->
:mod:`~wrapsim.wrap.contact_model` (one contact segment: paper eq. 2, its
Jacobian, the geodesic length) -> :mod:`~wrapsim.wrap.chain` (any number of
contacts, joint Newton) -> :mod:`~wrapsim.wrap.marching` /
:mod:`~wrapsim.wrap.silhouette` (starts) -> :mod:`~wrapsim.wrap.verify`
(no impossible path reported ok) -> :mod:`~wrapsim.wrap.solver`, which
returns a :class:`~wrapsim.result.WrapResult`.  Per-surface data live in
:mod:`~wrapsim.wrap.cache`; :mod:`~wrapsim.wrap.cases` draws random cases and
:mod:`~wrapsim.wrap.motions` gives the paper's motions; :func:`wrapsim.wrap`
(in :mod:`wrapsim.api`) dispatches meshes and analytic shapes.
"""

from .solver import MeshWarmState, wrap_mesh, wrap_meshes

__all__ = ["MeshWarmState", "wrap_mesh", "wrap_meshes"]
