"""Smooth wrapping shapes as implicit surfaces: sphere, infinite cylinder, ellipsoid, torus.

Each shape has a centre ``c`` and a rotation ``R`` whose columns are the
shape's axes in the world frame: a world point ``x`` has local coordinates
``p = R^T (x - c)``.  In the local frame

- :class:`Sphere`: ``|p| = r``;
- :class:`Cylinder`: ``p_x^2 + p_y^2 = r^2`` (infinite, axis = local z = ``R[:, 2]``);
- :class:`Ellipsoid`: ``sum(p_i^2 / a_i^2) = 1`` (semi-axes along local x, y, z);
- :class:`Torus`: ``(sqrt(p_x^2 + p_y^2) - R)^2 + p_z^2 = r^2`` (axis = local z).

A shape's :meth:`~Shape.value` is negative inside, zero on the surface and
positive outside; sphere, cylinder and torus use the signed distance
(metres), the ellipsoid ``(sum(p_i^2/a_i^2) - 1) / 2`` (dimensionless).
Normals and curvatures follow from the gradient and Hessian.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import checks as _checks
from .. import defaults
from ..errors import InputError
from ..mesh.surface import Surface
from . import geodesics, implicit, meshes
from .path import tangent


class Shape:
    """Base class of the analytic wrapping shapes (see the module docstring).

    Subclasses provide the local-frame implicit function, its gradient and
    Hessian, a projection onto the surface, the deepest point of a segment
    and a geodesic shot; everything else is shared.
    """

    #: The kernels' shape code (:mod:`wrapsim.analytic.implicit`).
    _kind = -1

    def __init__(self, centre: Any = (0.0, 0.0, 0.0), rotation: Any = None):
        self.centre = _readonly(_checks.point("centre", centre))
        self.rotation = _readonly(_checks.rotation("rotation", rotation))
        # computed once: read on every solve
        self._prm = _readonly(self._kernel_params())
        self.length_scale = float(self._length_scale())
        # everything the warm-step kernel needs, in one array: scale, centre, rotation (row-major), parameters
        self._geometry = _readonly(np.concatenate([[self.length_scale], self.centre, self.rotation.ravel(), self._prm]))
        self.key = (type(self).__name__, self._params(), tuple(self.centre.tolist()),
                    tuple(self.rotation.ravel().tolist()))

    def _kernel_params(self) -> np.ndarray:
        raise NotImplementedError

    def _length_scale(self) -> float:
        raise NotImplementedError

    # -- identity ---------------------------------------------------------------
    def _params(self) -> tuple:
        raise NotImplementedError

    def __eq__(self, other: object) -> bool:
        return (type(other) is type(self) and self._params() == other._params()
                and np.array_equal(self.centre, other.centre) and np.array_equal(self.rotation, other.rotation))

    def __hash__(self) -> int:
        return hash((type(self).__name__, self._params(), self.centre.tobytes(), self.rotation.tobytes()))

    #: key : tuple -- the shape's identity as plain values: kind, parameters, centre, rotation.
    #: length_scale : float -- a characteristic size in metres (the solver's tolerances are relative to it).

    @property
    def description(self) -> dict:
        """The shape as plain values (``kind``, its parameters, ``centre``, ``rotation``), e.g.
        ``{"kind": "sphere", "radius": 1.0, "centre": (0.0, 0.0, 0.0), "rotation": ((1.0, 0.0, 0.0), ...)}``;
        :func:`shape_from_description` makes the shape again.  A mesh's twin is stored like this."""
        return {"kind": type(self).__name__.lower(), **self._named_params(), "centre": tuple(self.centre.tolist()),
                "rotation": tuple(tuple(r) for r in self.rotation.tolist())}

    def geodesic_polyline(self, segment: Any, n: int = 64) -> np.ndarray:
        """A (k, 3) polyline along a result's contact segment on this shape (world frame).

        The geodesic is shot again from the segment's entry point along its
        tangent for its geodesic length.
        """
        P = self._project_local(self._to_local(segment.entry.xyz))
        t = tangent(self, P, segment.entry.tangent @ self.rotation)
        return geodesics.geodesic_points(self, P, t, segment.geodesic_length, int(n))

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self._named_params().items())
        return f"{type(self).__name__}({args}, centre={self.centre.tolist()})"

    def _named_params(self) -> dict:
        raise NotImplementedError

    # -- frames -------------------------------------------------------------------
    def _to_local(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=np.float64) - self.centre) @ self.rotation

    def _to_world(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p, dtype=np.float64) @ self.rotation.T + self.centre

    def _points(self, x: Any) -> tuple[np.ndarray, bool]:
        """Local (n, 3) points of a (3,) point or an (n, 3) array, and whether it was one point."""
        single = np.ndim(x) == 1
        a = _checks.point("points", x)[None] if single else _checks.points("points", x)
        return self._to_local(a), single

    # -- implicit function (world frame, vectorised) -------------------------------
    def value(self, x: Any) -> np.ndarray | float:
        """Implicit function at ``x``: negative inside, 0 on the surface, positive outside.

        Parameters
        ----------
        x : (3,) or (n, 3) float
            World points in metres.

        Returns
        -------
        float or (n,) float
        """
        p, single = self._points(x)
        v = self._value_local(p)
        return float(v[0]) if single else v

    def gradient(self, x: Any) -> np.ndarray:
        """Gradient of :meth:`value`, (3,) or (n, 3), world frame."""
        p, single = self._points(x)
        g = self._gradient_local(p) @ self.rotation.T
        return g[0] if single else g

    def hessian(self, x: Any) -> np.ndarray:
        """Hessian of :meth:`value`, (3, 3) or (n, 3, 3), world frame."""
        p, single = self._points(x)
        H = self.rotation @ self._hessian_local(p) @ self.rotation.T
        return H[0] if single else H

    def normal(self, x: Any) -> np.ndarray:
        """Unit outward normal of the level set through ``x``, (3,) or (n, 3)."""
        g = np.atleast_2d(self.gradient(x))
        n = g / np.linalg.norm(g, axis=1, keepdims=True)
        return n[0] if np.ndim(x) == 1 else n

    def curvatures(self, x: Any) -> tuple[np.ndarray, np.ndarray]:
        """Gaussian and mean curvature of the level set through ``x``.

        ``K = g^T adj(H) g / |g|^4`` and
        ``H_mean = (|g|^2 tr(H) - g^T H g) / (2 |g|^3)`` (positive on a sphere
        with the outward normal).

        Returns
        -------
        gaussian, mean : float or (n,) float
            In 1/m^2 and 1/m.
        """
        p, single = self._points(x)
        g = self._gradient_local(p)
        H = self._hessian_local(p)
        adj = _adjugate(H)
        gg = np.sum(g * g, axis=1)
        K = np.einsum("ni,nij,nj->n", g, adj, g) / gg**2
        gHg = np.einsum("ni,nij,nj->n", g, H, g)
        Hm = (gg * np.trace(H, axis1=1, axis2=2) - gHg) / (2.0 * gg**1.5)
        return (float(K[0]), float(Hm[0])) if single else (K, Hm)

    def contains(self, x: Any) -> np.ndarray | bool:
        """True where ``x`` is strictly inside the shape."""
        v = self.value(x)
        return bool(v < 0) if np.ndim(v) == 0 else v < 0

    def project(self, x: Any) -> np.ndarray:
        """A point of the surface near ``x`` (the closest one on sphere, cylinder and torus)."""
        p, single = self._points(x)
        q = implicit.projections(self._kind, self._prm, self.length_scale, np.ascontiguousarray(p),
                                 float(defaults.ANALYTIC_PROJECTION_RTOL),
                                 int(defaults.ANALYTIC_PROJECTION_MAX_ITERATIONS))
        w = self._to_world(q)
        return w[0] if single else w

    # -- local frame, through the kernels of wrapsim.analytic.implicit ----------------------
    #: True when :meth:`value` is a signed distance (metres), False for the ellipsoid's quadric.
    _value_is_distance = True
    #: True for sphere and cylinder, whose geodesics are closed forms (no integration error).
    _closed_form_geodesics = False

    def _value_local(self, p: np.ndarray) -> np.ndarray:
        return implicit.values(self._kind, self._prm, np.ascontiguousarray(p, dtype=np.float64))

    def _gradient_local(self, p: np.ndarray) -> np.ndarray:
        return implicit.gradients(self._kind, self._prm, np.ascontiguousarray(p, dtype=np.float64))

    def _hessian_local(self, p: np.ndarray) -> np.ndarray:
        return implicit.hessians(self._kind, self._prm, np.ascontiguousarray(p, dtype=np.float64))

    def _project_local(self, p: np.ndarray) -> np.ndarray:
        """A surface point near the local point p (3,)."""
        return np.array(implicit.project(self._kind, self._prm, self.length_scale, _tup(p),
                                         float(defaults.ANALYTIC_PROJECTION_RTOL),
                                         int(defaults.ANALYTIC_PROJECTION_MAX_ITERATIONS)))

    def _deepest_local(self, o: np.ndarray, i: np.ndarray) -> tuple[float, float]:
        """Segment parameter s in [0, 1] and value there; the value is < 0 iff the segment enters."""
        return implicit.deepest(self._kind, self._prm, _tup(o), _tup(i))

    def _shot(self, P: Any, t: Any, length: float, tol_geodesic: float | None = None,
              h0: float | None = None) -> geodesics.Shot:
        """The geodesic from local P along local unit t for ``length`` (:func:`~wrapsim.analytic.geodesics.shoot`)."""
        return geodesics.shoot(self, P, t, length, tol_geodesic, h0)

    # -- contact and extent -----------------------------------------------------
    def segment_hits(self, a: Any, b: Any) -> bool:
        """True when the segment a-b enters the shape (the wrapping contact test)."""
        a, b = _checks.point("a", a), _checks.point("b", b)
        return bool(self._deepest_local(self._to_local(a), self._to_local(b))[1] < 0.0)

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Centre and radius of a sphere holding the shape (the cylinder: its part within
        two radii of the centre, the infinite rest has no bound)."""
        return np.asarray(self.centre, dtype=np.float64).copy(), float(self._bounding_radius())

    def _bounding_radius(self) -> float:
        raise NotImplementedError

    # -- meshes --------------------------------------------------------------------
    def to_mesh(self, subdivisions: int = 3, **kwargs: Any):
        """A closed, outward-oriented triangle mesh of the shape (see each subclass).

        Returns
        -------
        wrapsim.mesh.Surface
            With ``analytic=self.description`` (:func:`twin` gives the shape back).
        """
        V, F = meshes.mesh_of(self, subdivisions, **kwargs)
        return Surface(self._to_world(V), F, name=f"{type(self).__name__.lower()}-{int(subdivisions)}",
                       analytic=self.description)


class Sphere(Shape):
    """Sphere of ``radius`` (metres) about ``centre``; ``rotation`` only orients its mesh.

    Parameters
    ----------
    radius : float
        Radius r > 0 in metres.
    centre : (3,) float
        Centre in metres.
    rotation : (3, 3) float, optional
        Proper rotation (identity by default).
    """

    _kind = implicit.SPHERE
    _closed_form_geodesics = True

    def __init__(self, radius: float, centre: Any = (0.0, 0.0, 0.0), rotation: Any = None):
        self.radius = _checks.positive("radius", radius)
        super().__init__(centre, rotation)

    def _params(self):
        return (self.radius,)

    def _named_params(self):
        return {"radius": self.radius}

    def _kernel_params(self):
        return np.array([self.radius])

    def _length_scale(self):
        return self.radius

    def _bounding_radius(self):
        return self.radius


class Cylinder(Shape):
    """Infinite circular cylinder of ``radius`` whose axis is ``rotation[:, 2]`` through ``centre``.

    Parameters
    ----------
    radius : float
        Radius r > 0 in metres.
    centre : (3,) float
        A point of the axis (metres); its mesh is centred there.
    rotation : (3, 3) float, optional
        Proper rotation; the axis is its third column (world z by default).
    """

    _kind = implicit.CYLINDER
    _closed_form_geodesics = True

    def __init__(self, radius: float, centre: Any = (0.0, 0.0, 0.0), rotation: Any = None):
        self.radius = _checks.positive("radius", radius)
        super().__init__(centre, rotation)

    def _params(self):
        return (self.radius,)

    def _named_params(self):
        return {"radius": self.radius}

    def _kernel_params(self):
        return np.array([self.radius])

    def _length_scale(self):
        return self.radius

    @property
    def axis(self) -> np.ndarray:
        """Unit axis direction in the world frame."""
        return self.rotation[:, 2].copy()

    def _bounding_radius(self):
        return 2.0 * self.radius


class Ellipsoid(Shape):
    """Ellipsoid with semi-axes ``radii`` along the local x, y, z axes.

    Parameters
    ----------
    radii : (3,) float
        Semi-axes a, b, c > 0 in metres.
    centre : (3,) float
        Centre in metres.
    rotation : (3, 3) float, optional
        Proper rotation; column k is the direction of semi-axis k.
    """

    _kind = implicit.ELLIPSOID
    _value_is_distance = False

    def __init__(self, radii: Any, centre: Any = (0.0, 0.0, 0.0), rotation: Any = None):
        try:
            r = np.array(radii, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f"radii must be three positive numbers; got {radii!r}") from exc
        if r.shape != (3,):
            raise InputError(f"radii must have shape (3,); got {r.shape}")
        if not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise InputError(f"radii must be positive and finite; got {r.tolist()}")
        self.radii = _readonly(r)
        super().__init__(centre, rotation)

    def _params(self):
        return tuple(self.radii.tolist())

    def _named_params(self):
        return {"radii": tuple(self.radii.tolist())}

    def _kernel_params(self):
        a2 = self.radii**2
        return np.array([*self.radii, 1 / a2[0], 1 / a2[1], 1 / a2[2], 1 / float(np.prod(a2))])

    def _length_scale(self):
        return float(np.mean(self.radii))

    def _bounding_radius(self):
        return float(np.max(self.radii))


class Torus(Shape):
    """Ring torus about the local z axis: tube radius ``minor`` around a circle of radius ``major``.

    Parameters
    ----------
    major : float
        Radius R of the core circle, metres, > ``minor``.
    minor : float
        Tube radius r > 0, metres.
    centre : (3,) float
        Centre in metres.
    rotation : (3, 3) float, optional
        Proper rotation; the axis is its third column.
    """

    _kind = implicit.TORUS

    def __init__(self, major: float, minor: float, centre: Any = (0.0, 0.0, 0.0), rotation: Any = None):
        self.major = _checks.positive("major", major)
        self.minor = _checks.positive("minor", minor)
        if self.minor >= self.major:
            raise InputError(
                f"minor must be smaller than major (a ring torus); got major={major!r}, minor={minor!r}")
        super().__init__(centre, rotation)

    def _params(self):
        return (self.major, self.minor)

    def _named_params(self):
        return {"major": self.major, "minor": self.minor}

    def _kernel_params(self):
        return np.array([self.major, self.minor])

    def _length_scale(self):
        return self.minor

    def _bounding_radius(self):
        return self.major + self.minor


_EYE = np.eye(3)
_KINDS = {"sphere": Sphere, "cylinder": Cylinder, "ellipsoid": Ellipsoid, "torus": Torus}


def shape_from_description(description: Any) -> Shape:
    """The shape a plain description stands for (:attr:`Shape.description`; ``centre`` and
    ``rotation`` may be left out).

    Raises
    ------
    InputError
        For a description that is not a mapping with a known ``kind`` and that kind's parameters.
    """
    if isinstance(description, Shape):
        return description
    if not isinstance(description, dict) or description.get("kind") not in _KINDS:
        raise InputError(f"a shape description must be a dict with kind one of {sorted(_KINDS)}; "
                         f"got {description!r}")
    args = {k: v for k, v in description.items() if k != "kind"}
    try:
        return _KINDS[description["kind"]](**args)
    except TypeError as exc:
        raise InputError(f"bad parameters for a {description['kind']}: {sorted(args)} ({exc})") from exc


def twin(surface: Any) -> Shape | None:
    """The smooth shape a mesh approximates (``surface.analytic``: a description or None), as a shape."""
    description = getattr(surface, "analytic", None)
    return None if description is None else shape_from_description(description)


def _tup(v) -> tuple:
    return (float(v[0]), float(v[1]), float(v[2]))


def _adjugate(H: np.ndarray) -> np.ndarray:
    a = H
    adj = np.empty_like(a)
    adj[:, 0, 0] = a[:, 1, 1] * a[:, 2, 2] - a[:, 1, 2] * a[:, 2, 1]
    adj[:, 0, 1] = a[:, 0, 2] * a[:, 2, 1] - a[:, 0, 1] * a[:, 2, 2]
    adj[:, 0, 2] = a[:, 0, 1] * a[:, 1, 2] - a[:, 0, 2] * a[:, 1, 1]
    adj[:, 1, 0] = a[:, 1, 2] * a[:, 2, 0] - a[:, 1, 0] * a[:, 2, 2]
    adj[:, 1, 1] = a[:, 0, 0] * a[:, 2, 2] - a[:, 0, 2] * a[:, 2, 0]
    adj[:, 1, 2] = a[:, 0, 2] * a[:, 1, 0] - a[:, 0, 0] * a[:, 1, 2]
    adj[:, 2, 0] = a[:, 1, 0] * a[:, 2, 1] - a[:, 1, 1] * a[:, 2, 0]
    adj[:, 2, 1] = a[:, 0, 1] * a[:, 2, 0] - a[:, 0, 0] * a[:, 2, 1]
    adj[:, 2, 2] = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    return adj


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a
