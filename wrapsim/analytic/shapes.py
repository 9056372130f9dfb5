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

from .. import defaults
from ..errors import InputError
from .. import checks as _checks
from . import geodesics
from .path import tangent_at


class Shape:
    """Base class of the analytic wrapping shapes (see the module docstring).

    Subclasses provide the local-frame implicit function, its gradient and
    Hessian, a projection onto the surface, the deepest point of a segment
    and a geodesic shot; everything else is shared.
    """

    def __init__(self, centre: Any = (0.0, 0.0, 0.0), rotation: Any = None):
        self.centre = _readonly(_checks.point("centre", centre))
        self.rotation = _readonly(_checks.rotation("rotation", rotation))

    # -- identity ---------------------------------------------------------------
    def _params(self) -> tuple:
        raise NotImplementedError

    def __eq__(self, other: object) -> bool:
        return (type(other) is type(self) and self._params() == other._params()
                and np.array_equal(self.centre, other.centre) and np.array_equal(self.rotation, other.rotation))

    def __hash__(self) -> int:
        return hash((type(self).__name__, self._params(), self.centre.tobytes(), self.rotation.tobytes()))

    @property
    def key(self) -> tuple:
        """The shape's identity as plain values: kind, parameters, centre, rotation."""
        return (type(self).__name__, self._params(), tuple(self.centre.tolist()),
                tuple(self.rotation.ravel().tolist()))

    def geodesic_polyline(self, segment: Any, n: int = 64) -> np.ndarray:
        """A (k, 3) polyline along a result's contact segment on this shape (world frame).

        The geodesic is shot again from the segment's entry point along its
        tangent for its geodesic length.
        """
        P = self._project_local(self._to_local(segment.entry.xyz))
        t = tangent_at(self, P, segment.entry.tangent @ self.rotation)
        return geodesics.geodesic_points(self, P, t, segment.geodesic_length, int(n))

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self._named_params().items())
        return f"{type(self).__name__}({args}, centre={self.centre.tolist()})"

    def _named_params(self) -> dict:
        raise NotImplementedError

    @property
    def length_scale(self) -> float:
        """A characteristic size in metres (the solver's tolerances are relative to it)."""
        raise NotImplementedError

    # -- frames -------------------------------------------------------------------
    def _to_local(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=np.float64) - self.centre) @ self.rotation

    def _to_world(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p, dtype=np.float64) @ self.rotation.T + self.centre

    def _points(self, x: Any) -> tuple[np.ndarray, bool]:
        a = np.asarray(x, dtype=np.float64)
        single = a.ndim == 1
        a = np.atleast_2d(a)
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f"points must have shape (3,) or (n, 3); got {np.shape(x)}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"points must be finite; got {np.asarray(x).tolist()}")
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
        q = np.array([self._project_local(row) for row in p])
        w = self._to_world(q)
        return w[0] if single else w

    # -- for the solver (local frame) ----------------------------------------------
    def _frame_local(self, p: Any) -> tuple[np.ndarray, np.ndarray]:
        """Unit normal n and shape operator S = P H P / |g| (P = I - n n^T) at a local point."""
        p = np.asarray(p, dtype=np.float64)[None]
        g = self._gradient_local(p)[0]
        H = self._hessian_local(p)[0]
        gn = math.sqrt(g @ g)
        n = g / gn
        Pt = _EYE - n[:, None] * n[None, :]
        return n, Pt @ H @ Pt / gn

    #: True when :meth:`value` is a signed distance (metres), False for the ellipsoid's quadric.
    _value_is_distance = True
    #: True for sphere and cylinder, whose geodesics are closed forms (no integration error).
    _closed_form_geodesics = False

    def _inside_tolerance(self) -> float:
        return defaults.ANALYTIC_INSIDE_RTOL

    def _project_local(self, p: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _deepest_local(self, o: np.ndarray, i: np.ndarray) -> tuple[float, float]:
        """Segment parameter s in [0, 1] and value there; the value is < 0 iff the segment enters."""
        raise NotImplementedError

    def _shot(self, P, t, length, tol_geodesic=defaults.ANALYTIC_GEODESIC_TOL, h0=None):
        raise NotImplementedError

    # -- contact and extent -----------------------------------------------------
    def segment_hits(self, a: Any, b: Any) -> bool:
        """True when the segment a-b enters the shape (the wrapping contact test)."""
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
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
            With ``analytic=self``.
        """
        from ..mesh.surface import Surface
        from . import meshes

        V, F = meshes.mesh_of(self, subdivisions, **kwargs)
        return Surface(self._to_world(V), F, name=f"{type(self).__name__.lower()}-{int(subdivisions)}", analytic=self)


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

    def __init__(self, radius: float, centre: Any = (0.0, 0.0, 0.0), rotation: Any = None):
        self.radius = _checks.positive("radius", radius)
        super().__init__(centre, rotation)
        self._closed_form_geodesics = True

    def _params(self):
        return (self.radius,)

    def _named_params(self):
        return {"radius": self.radius}

    @property
    def length_scale(self) -> float:
        return self.radius

    def _value_local(self, p):
        return np.linalg.norm(p, axis=1) - self.radius

    def _gradient_local(self, p):
        return p / np.linalg.norm(p, axis=1, keepdims=True)

    def _hessian_local(self, p):
        r = np.linalg.norm(p, axis=1)
        n = p / r[:, None]
        return (np.eye(3)[None] - n[:, :, None] * n[:, None, :]) / r[:, None, None]

    def _project_local(self, p):
        r = np.linalg.norm(p)
        return p * (self.radius / r) if r > 0 else np.array([0.0, 0.0, self.radius])

    def _deepest_local(self, o, i):
        return _deepest_sphere(o, i, self.radius)

    def _bounding_radius(self):
        return self.radius

    def _shot(self, P, t, length, tol_geodesic=None, h0=None):
        return geodesics.sphere_shot(self.radius, P, t, length)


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

    def __init__(self, radius: float, centre: Any = (0.0, 0.0, 0.0), rotation: Any = None):
        self.radius = _checks.positive("radius", radius)
        super().__init__(centre, rotation)
        self._closed_form_geodesics = True

    def _params(self):
        return (self.radius,)

    def _named_params(self):
        return {"radius": self.radius}

    @property
    def length_scale(self) -> float:
        return self.radius

    @property
    def axis(self) -> np.ndarray:
        """Unit axis direction in the world frame."""
        return self.rotation[:, 2].copy()

    def _value_local(self, p):
        return np.hypot(p[:, 0], p[:, 1]) - self.radius

    def _gradient_local(self, p):
        r = np.hypot(p[:, 0], p[:, 1])
        return np.stack([p[:, 0] / r, p[:, 1] / r, np.zeros(len(p))], axis=1)

    def _hessian_local(self, p):
        r = np.hypot(p[:, 0], p[:, 1])
        e = np.stack([-p[:, 1] / r, p[:, 0] / r, np.zeros(len(p))], axis=1)
        return e[:, :, None] * e[:, None, :] / r[:, None, None]

    def _project_local(self, p):
        r = math.hypot(p[0], p[1])
        if r == 0.0:
            return np.array([self.radius, 0.0, p[2]])
        return np.array([p[0] * self.radius / r, p[1] * self.radius / r, p[2]])

    def _deepest_local(self, o, i):
        s, v = _deepest_sphere(np.array([o[0], o[1], 0.0]), np.array([i[0], i[1], 0.0]), self.radius)
        return s, v

    def _shot(self, P, t, length, tol_geodesic=None, h0=None):
        return geodesics.cylinder_shot(self.radius, P, t, length)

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
        self._value_is_distance = False
        a2 = r**2
        self._rhs_params = (1 / a2[0], 1 / a2[1], 1 / a2[2], 1 / float(np.prod(a2)))

    def _params(self):
        return tuple(self.radii.tolist())

    def _named_params(self):
        return {"radii": tuple(self.radii.tolist())}

    @property
    def length_scale(self) -> float:
        return float(np.mean(self.radii))

    def _value_local(self, p):
        return 0.5 * (np.sum((p / self.radii) ** 2, axis=1) - 1.0)

    def _gradient_local(self, p):
        return p / self.radii**2

    def _hessian_local(self, p):
        return np.repeat(np.diag(1.0 / self.radii**2)[None], len(p), axis=0)

    def _project_local(self, p):
        # Newton on the level set along the gradient, then a radial polish in
        # scaled coordinates (exactly on the quadric up to round-off).
        u = p / self.radii
        nu = np.linalg.norm(u)
        if nu == 0.0:
            return np.array([0.0, 0.0, self.radii[2]])
        x = np.array(p, dtype=np.float64)
        for _ in range(50):
            g = x / self.radii**2
            f = 0.5 * (np.sum((x / self.radii) ** 2) - 1.0)
            step = f / (g @ g) * g
            x = x - step
            if np.linalg.norm(step) < 1e-15 * self.length_scale:
                break
        return x / np.linalg.norm(x / self.radii)

    def _deepest_local(self, o, i):
        s, v = _deepest_sphere(o / self.radii, i / self.radii, 1.0)
        uo, ui = o / self.radii, i / self.radii
        u = uo + s * (ui - uo)
        return s, 0.5 * (float(u @ u) - 1.0)

    def _shot(self, P, t, length, tol_geodesic=defaults.ANALYTIC_GEODESIC_TOL, h0=None):
        return geodesics.numeric_shot(geodesics.ellipsoid_rhs, self._rhs_params, P, t, length, tol_geodesic,
                                      self.length_scale, h0)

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

    def __init__(self, major: float, minor: float, centre: Any = (0.0, 0.0, 0.0), rotation: Any = None):
        self.major = _checks.positive("major", major)
        self.minor = _checks.positive("minor", minor)
        if self.minor >= self.major:
            raise InputError(
                f"minor must be smaller than major (a ring torus); got major={major!r}, minor={minor!r}")
        super().__init__(centre, rotation)
        self._rhs_params = (self.major, self.minor)

    def _params(self):
        return (self.major, self.minor)

    def _named_params(self):
        return {"major": self.major, "minor": self.minor}

    @property
    def length_scale(self) -> float:
        return self.minor

    def _tube(self, p):
        rho = np.hypot(p[:, 0], p[:, 1])
        q = rho - self.major
        d = np.hypot(q, p[:, 2])
        return rho, q, d

    def _value_local(self, p):
        return self._tube(p)[2] - self.minor

    def _gradient_local(self, p):
        rho, q, d = self._tube(p)
        return np.stack([q * p[:, 0] / (rho * d), q * p[:, 1] / (rho * d), p[:, 2] / d], axis=1)

    def _hessian_local(self, p):
        rho, q, d = self._tube(p)
        er = np.stack([p[:, 0] / rho, p[:, 1] / rho, np.zeros(len(p))], axis=1)
        ez = np.array([0.0, 0.0, 1.0])
        ephi = np.stack([-p[:, 1] / rho, p[:, 0] / rho, np.zeros(len(p))], axis=1)
        em = (-p[:, 2] / d)[:, None] * er + (q / d)[:, None] * ez
        return (em[:, :, None] * em[:, None, :] / d[:, None, None]
                + (q / (rho * d))[:, None, None] * ephi[:, :, None] * ephi[:, None, :])

    def _project_local(self, p):
        rho = math.hypot(p[0], p[1])
        er = np.array([p[0] / rho, p[1] / rho, 0.0]) if rho > 0 else np.array([1.0, 0.0, 0.0])
        core = self.major * er
        v = np.asarray(p, dtype=np.float64) - core
        nv = np.linalg.norm(v)
        if nv == 0.0:
            v, nv = er, 1.0
        return core + v * (self.minor / nv)

    def _deepest_local(self, o, i):
        # F(s) = (|x|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2) has the sign of the tube value
        # (it is that value times a positive factor); minimise it over [0, 1].
        R, r = self.major, self.minor
        D = i - o
        a2, a1, a0 = D @ D, 2 * (o @ D), o @ o + R * R - r * r
        b2, b1, b0 = D[0] ** 2 + D[1] ** 2, 2 * (o[0] * D[0] + o[1] * D[1]), o[0] ** 2 + o[1] ** 2
        quartic = np.polysub(np.polymul([a2, a1, a0], [a2, a1, a0]), 4 * R * R * np.array([b2, b1, b0]))
        cands = [0.0, 1.0]
        for root in np.roots(np.polyder(quartic)):
            if abs(root.imag) < 1e-12 and 0.0 < root.real < 1.0:
                cands.append(float(root.real))
        s = min(cands, key=lambda c: np.polyval(quartic, c))
        x = o + s * D
        return s, float(self._value_local(x[None])[0])

    def _shot(self, P, t, length, tol_geodesic=defaults.ANALYTIC_GEODESIC_TOL, h0=None):
        return geodesics.numeric_shot(geodesics.torus_rhs, self._rhs_params, P, t, length, tol_geodesic,
                                      self.length_scale, h0)

    def _bounding_radius(self):
        return self.major + self.minor


_EYE = np.eye(3)


def _deepest_sphere(o: np.ndarray, i: np.ndarray, radius: float) -> tuple[float, float]:
    """Closest point of segment o-i to the origin: parameter s and |x| - radius."""
    D = i - o
    dd = float(D @ D)
    s = 0.0 if dd == 0.0 else min(1.0, max(0.0, -float(o @ D) / dd))
    x = o + s * D
    return s, math.sqrt(float(x @ x)) - radius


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
