"""The result of one wrapping solve, shared by the mesh and the analytic solvers.

A cable from origin O to insertion I wraps one obstacle as straight O->P,
surface geodesic P->Q, straight Q->I (paper §2.1).  :class:`WrapResult` holds
that path, the solver's diagnostics and the analytic rate of length change of
Scholz et al. (2016) §3.5.  It is immutable and cheap: everything that costs
memory (factorizations, distance rows) lives on the obstacle.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..checks import point


class Status(str, enum.Enum):
    """How a solve ended.  The string values are what logs record."""

    #: Newton reached the tolerance on a valid, tangent-continuous path.
    CONVERGED = "converged"
    #: The straight segment O-I misses the obstacle: the path is that segment.
    NO_CONTACT = "no_contact"
    #: The Marching initialization did not reach its tolerance.
    INIT_FAILED = "init_failed"
    #: Newton did not reach its tolerance (after its fallback).
    NEWTON_FAILED = "newton_failed"
    #: Newton converged to f = 0 on a path that folds back (D_P = -T_P or D_Q = -T_Q).
    INVALID_PATH = "invalid_path"

    @property
    def ok(self) -> bool:
        """True when the result is a usable path (converged or no contact)."""
        return self in (Status.CONVERGED, Status.NO_CONTACT)


def _frozen(x: Any) -> np.ndarray:
    a = np.array(x, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ContactPoint:
    """Entry point P or exit point Q of a wrapped path.

    Attributes
    ----------
    xyz : (3,) float
        Position in metres.
    normal : (3,) float
        Unit outward surface normal N at the point.
    tangent : (3,) float
        Unit geodesic tangent T at the point, pointing along the geodesic
        towards the other contact point (at P towards Q, at Q towards P).
    face : int or None
        Mesh face holding the point; None on analytic surfaces.
    bary : (3,) float or None
        Barycentric coordinates in ``face``; None on analytic surfaces.
    """

    xyz: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    face: int | None = None
    bary: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("xyz", "normal", "tangent"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        if self.bary is not None:
            object.__setattr__(self, "bary", _frozen(self.bary))
        if self.face is not None:
            object.__setattr__(self, "face", int(self.face))

    @property
    def binormal(self) -> np.ndarray:
        """Unit bitangent B = T x N (paper §2.1)."""
        return np.cross(self.tangent, self.normal)


def _unit_or_zero(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0.0 else np.zeros(3)


@dataclass(frozen=True)
class WrapResult:
    """One wrapping path O -> P -> (geodesic) -> Q -> I and how it was found.

    Attributes
    ----------
    origin, insertion : (3,) float
        The endpoints O and I (metres).
    status : Status
        How the solve ended; ``status.ok`` tells whether the path is usable.
    entry, exit : ContactPoint or None
        P and Q; None when there is no contact.
    length : float
        Total path length |P-O| + geodesic + |I-Q| (or |I-O| without contact).
    straight_lengths : (2,) float
        |P-O| and |I-Q| (|I-O| and 0 without contact).
    geodesic_length : float
        Length of the surface segment P->Q (0 without contact).
    residual : (4,) float
        The residual f(P,Q) of paper eq. (2) at the returned P and Q.
    iterations : int
        Newton iterations of the solve that produced this result.
    converged : bool
        True when the residual norm is below the tolerance on a valid path.
    diagnostics : dict
        Everything else the solver knows: Marching iterations, fallbacks
        taken, the last valid path when it failed, timings.
    """

    origin: np.ndarray
    insertion: np.ndarray
    status: Status
    entry: ContactPoint | None
    exit: ContactPoint | None
    length: float
    straight_lengths: np.ndarray
    geodesic_length: float
    residual: np.ndarray
    iterations: int
    converged: bool
    diagnostics: dict = field(default_factory=dict)
    #: Draws the surface segment; set by the solver, see :meth:`geodesic_points`.
    _draw_geodesic: Callable[[int], np.ndarray] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("origin", "insertion", "straight_lengths", "residual"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        object.__setattr__(self, "status", Status(self.status))
        object.__setattr__(self, "length", float(self.length))
        object.__setattr__(self, "geodesic_length", float(self.geodesic_length))
        object.__setattr__(self, "iterations", int(self.iterations))
        object.__setattr__(self, "converged", bool(self.converged))
        if (self.entry is None) != (self.exit is None):
            raise ValueError("entry and exit must both be given or both be None")
        values = [self.length, self.geodesic_length, *self.straight_lengths]
        if not np.all(np.isfinite(values)):
            raise ValueError(f"a WrapResult must have finite lengths; got {values}")

    @property
    def in_contact(self) -> bool:
        """True when the path touches the obstacle (entry and exit exist)."""
        return self.entry is not None

    @property
    def directions(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors e_O (from O towards P) and e_I (from Q towards I).

        Without contact both are the unit vector from O to I.  When O and I
        coincide they are zero.
        """
        if self.in_contact:
            return (_unit_or_zero(self.entry.xyz - self.origin), _unit_or_zero(self.insertion - self.exit.xyz))
        e = _unit_or_zero(self.insertion - self.origin)
        return e, e

    def rate(self, v_origin: Any = (0.0, 0.0, 0.0), v_insertion: Any = (0.0, 0.0, 0.0)) -> float:
        """Analytic rate of length change dL/dt (Scholz et al. 2016, §3.5).

        For a fixed obstacle, ``dL/dt = -e_O . v_O + e_I . v_I``.

        Parameters
        ----------
        v_origin, v_insertion : (3,) float
            Velocities of O and I in m/s.

        Returns
        -------
        float
            dL/dt in m/s.  When O and I coincide (length 0, no contact) this
            is the one-sided derivative ``|v_I - v_O|``: the length can only grow.
        """
        vo = point("v_origin", v_origin)
        vi = point("v_insertion", v_insertion)
        e_o, e_i = self.directions
        if not self.in_contact and not np.any(e_o):
            return float(np.linalg.norm(vi - vo))
        return float(-e_o @ vo + e_i @ vi)

    def path_points(self, n: int = 64) -> np.ndarray:
        """The whole path O, P, geodesic..., Q, I as a (k, 3) polyline."""
        if not self.in_contact:
            return np.stack([self.origin, self.insertion])
        return np.vstack([self.origin, self.geodesic_points(n), self.insertion])

    def geodesic_points(self, n: int = 64) -> np.ndarray:
        """A polyline of the surface segment from P to Q.

        Parameters
        ----------
        n : int
            Number of points requested (the solver may return a few more or
            fewer, e.g. one per crossed mesh edge).

        Returns
        -------
        (k, 3) float
            Points on the surface, first P and last Q; an empty (0, 3) array
            without contact.
        """
        if not self.in_contact:
            return np.zeros((0, 3))
        if self._draw_geodesic is None:
            return np.stack([self.entry.xyz, self.exit.xyz])
        return self._draw_geodesic(int(n))
