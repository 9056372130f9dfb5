"""The result of one wrapping solve, shared by every solver.

A cable from origin O to insertion I is a chain of straight (free) segments
and surface (contact) segments::

    O -> [entry_1 ~geodesic~ exit_1] -> [entry_2 ~ exit_2] -> ... -> I

over one obstacle or several, in the order the cable meets them (paper §2.1
for one contact; several contacts and obstacles are wrapsim's extension, see
docs/method.md).  :class:`WrapResult` holds that chain, how it was found and
the analytic rate of length change of Scholz et al. (2016) §3.5.

A result is small and self-contained: it holds no reference to the obstacle
(drawing a geodesic takes the obstacle as an argument) and pickles in a few
kB.  What the next solve needs to warm-start is in :attr:`WrapResult.warm`,
an object owned and typed by the solver that made the result.
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping, Sequence

import numpy as np

from .checks import point
from .errors import InputError


class Status(str, enum.Enum):
    """How a solve ended.  The string values are what logs record."""

    #: Newton reached the tolerance on a verified path (tangent-continuous, free segments
    #: outside every obstacle, geodesics on the surface and no shorter than their chords).
    CONVERGED = "converged"
    #: The straight segment O-I misses every obstacle: the path is that segment.
    NO_CONTACT = "no_contact"
    #: The initialization (Marching or the global stage) found no start.
    INIT_FAILED = "init_failed"
    #: Newton did not reach its tolerance from any start.
    NEWTON_FAILED = "newton_failed"
    #: Newton converged on a path that fails verification (folds back, or passes through an obstacle).
    INVALID_PATH = "invalid_path"
    #: An endpoint is inside (or on) an obstacle, so no path exists.  The solvers refuse such
    #: endpoints with InputError; the environment reports this status when a step moves one in.
    ENDPOINT_INSIDE = "endpoint_inside"

    @property
    def ok(self) -> bool:
        """True when the result is a usable path (converged or no contact)."""
        return self in (Status.CONVERGED, Status.NO_CONTACT)


class Event(str, enum.Enum):
    """A change of the path's topology between a warm start and this step.

    Events tell a continuity analysis why the length's rate changed: at an
    event the length stays continuous but its rate may not.
    """

    #: The cable touched an obstacle where the warm start had no contact at all.
    TOUCH_DOWN = "touch_down"
    #: The cable left every obstacle (the warm start had contact).
    LIFT_OFF = "lift_off"
    #: A contact segment appeared while others persisted.
    CONTACT_ADDED = "contact_added"
    #: A contact segment vanished (its geodesic shrank to zero) while others persisted.
    CONTACT_REMOVED = "contact_removed"
    #: The cable moved to another side of an obstacle (another branch of the shortest path).
    SIDE_SWITCH = "side_switch"


def _frozen(x: Any) -> np.ndarray:
    a = np.array(x, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ContactPoint:
    """One end of a contact segment.

    Attributes
    ----------
    xyz : (3,) float
        Position in metres.
    normal : (3,) float
        Unit outward surface normal N at the point.
    tangent : (3,) float
        Unit geodesic tangent T at the point, pointing along the geodesic
        towards the segment's other end.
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

    @classmethod
    def _unchecked(cls, xyz: np.ndarray, normal: np.ndarray, tangent: np.ndarray, face: int | None = None,
                   bary: np.ndarray | None = None) -> "ContactPoint":
        """A point from read-only float64 (3,) arrays (and an int face), taken as they are (no copy,
        no check).

        For solvers on their warm path, which hand over arrays nobody else
        writes to; everyone else uses the constructor.
        """
        obj = object.__new__(cls)
        obj.__dict__.update(xyz=xyz, normal=normal, tangent=tangent, face=face, bary=bary)
        return obj


@dataclass(frozen=True)
class ContactSegment:
    """One contact region: the cable follows a surface geodesic from ``entry`` to ``exit``.

    Attributes
    ----------
    obstacle : int
        Index of the obstacle in the list given to :func:`wrapsim.wrap` (0 for a single obstacle).
    entry, exit : ContactPoint
        Where the cable lands on and leaves the surface.
    geodesic_length : float
        Length of the surface geodesic from entry to exit (m).
    """

    obstacle: int
    entry: ContactPoint
    exit: ContactPoint
    geodesic_length: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacle", int(self.obstacle))
        object.__setattr__(self, "geodesic_length", float(self.geodesic_length))

    @classmethod
    def _unchecked(cls, obstacle: int, entry: ContactPoint, exit: ContactPoint,
                   geodesic_length: float) -> "ContactSegment":
        """A segment from an int, two points and a float, taken as they are (solvers' warm paths)."""
        obj = object.__new__(cls)
        obj.__dict__.update(obstacle=obstacle, entry=entry, exit=exit, geodesic_length=geodesic_length)
        return obj


def _unit_or_zero(v: np.ndarray) -> np.ndarray:
    n = math.sqrt(float(v @ v))  # what np.linalg.norm computes for a vector, without its dispatch
    return v / n if n > 0.0 else np.zeros(3)


#: The default endpoint velocity of :meth:`WrapResult.rate` (read-only: the check copies it).
_ZERO_VELOCITY = np.zeros(3)
_ZERO_VELOCITY.setflags(write=False)


@dataclass(frozen=True)
class WrapResult:
    """One wrapping path and how it was found.

    Attributes
    ----------
    origin, insertion : (3,) float
        The endpoints O and I (metres).
    status : Status
        How the solve ended; ``status.ok`` tells whether the path is usable.
    segments : tuple of ContactSegment
        The contact segments in order from O to I; empty without contact and
        on a failed solve (a failed result claims no geometry).
    length : float
        Total path length (m): free segments plus geodesics.  NaN when the
        solve failed (``status.ok`` is False): a failed result carries no
        length that could be mistaken for a path's; see ``failure``.
    residual : (4 k,) float
        The residual of paper eq. (2) at every contact segment's ends, four
        values per segment (empty without contact).
    iterations : int
        Newton iterations of the solve that produced this result.
    converged : bool
        True when the residual reached the tolerance on a verified path.
    events : tuple of Event
        Topology changes since the warm start (empty on a cold solve).
    failure : str
        What failed, in words; empty when ``status.ok``.
    diagnostics : mapping
        Read-only facts about the solve for people and logs (iterations per
        attempt, fallbacks taken, timings).  No solver reads it back.
    warm : object or None
        Solver state for the next step's warm start, typed and documented by
        the solver that made the result; pass the whole result as
        ``warm_start``.
    """

    origin: np.ndarray
    insertion: np.ndarray
    status: Status
    segments: tuple[ContactSegment, ...]
    length: float
    residual: np.ndarray
    iterations: int
    converged: bool
    events: tuple[Event, ...] = ()
    failure: str = ""
    diagnostics: Mapping[str, Any] = field(default_factory=dict)
    warm: Any = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("origin", "insertion", "residual"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        status = Status(self.status)
        object.__setattr__(self, "status", status)
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "events", tuple(Event(e) for e in self.events))
        object.__setattr__(self, "iterations", int(self.iterations))
        object.__setattr__(self, "converged", bool(self.converged))
        object.__setattr__(self, "diagnostics", MappingProxyType(dict(self.diagnostics)))
        if status.ok:
            length = float(self.length)
            if not math.isfinite(length):
                raise InputError(f"an ok WrapResult must have a finite length; got {length}")
            if self.failure:
                raise InputError(f"an ok WrapResult carries no failure; got {self.failure!r}")
        else:
            length = math.nan
            if self.segments:
                raise InputError("a failed WrapResult claims no contact segments")
            if not self.failure:
                object.__setattr__(self, "failure", status.value.replace("_", " "))
        object.__setattr__(self, "length", length)

    @classmethod
    def _unchecked(cls, origin: np.ndarray, insertion: np.ndarray, status: Status,
                   segments: tuple[ContactSegment, ...] | None, length: float, residual: np.ndarray | None,
                   iterations: int, converged: bool, diagnostics: Mapping[str, Any], warm: Any,
                   directions: tuple[np.ndarray, np.ndarray] | None = None, lazy: tuple | None = None
                   ) -> "WrapResult":
        """A result of a usable path (``status.ok``) from values a solver has already made right.

        Read-only float64 arrays, a Status, a tuple of segments, a finite
        float length, int iterations, bool converged, a diagnostics dict the
        result takes over, and optionally :attr:`directions` as computed by
        the solver.  Nothing is copied or checked: for solvers on their warm
        path; everyone else uses the constructor.

        ``lazy`` = (function, arguments): ``segments`` and ``residual`` are
        then None here and built when first read, as ``function(*arguments)``
        returns them (a solver's warm step whose caller may only want the
        length and its rate does not pay for the segments' objects).
        """
        obj = object.__new__(cls)
        obj.__dict__.update(origin=origin, insertion=insertion, status=status, length=length,
                            iterations=iterations, converged=converged, events=(), failure="",
                            diagnostics=MappingProxyType(diagnostics), warm=warm)
        if lazy is None:
            obj.__dict__.update(segments=segments, residual=residual)
        else:
            obj.__dict__["_lazy"] = lazy
        if directions is not None:
            obj.__dict__["directions"] = directions
        return obj

    def __getattr__(self, name: str) -> Any:
        # Reached only for attributes missing from the instance: the lazily built fields (_unchecked).
        lazy = self.__dict__.get("_lazy") if name in ("segments", "residual") else None
        if lazy is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        segments, residual = lazy[0](*lazy[1])
        self.__dict__.update(segments=segments, residual=residual)
        self.__dict__.pop("_lazy", None)
        return self.__dict__[name]

    def __getstate__(self) -> dict:
        self.segments  # noqa: B018 (builds the lazy fields, if any)
        state = dict(self.__dict__)
        state["diagnostics"] = dict(self.diagnostics)
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        state["diagnostics"] = MappingProxyType(state["diagnostics"])
        self.__dict__.update(state)

    # --- the chain of segments ---------------------------------------------------------

    @property
    def in_contact(self) -> bool:
        """True when the path touches an obstacle."""
        return bool(self.segments)

    @property
    def entry(self) -> ContactPoint | None:
        """The first contact point on the way from O (None without contact)."""
        return self.segments[0].entry if self.segments else None

    @property
    def exit(self) -> ContactPoint | None:
        """The last contact point on the way to I (None without contact)."""
        return self.segments[-1].exit if self.segments else None

    @property
    def geodesic_length(self) -> float:
        """Total length of the contact segments (m); NaN on a failed solve."""
        if not self.status.ok:
            return math.nan
        return float(sum(s.geodesic_length for s in self.segments))

    def free_segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The straight pieces (start, end) in order: O to the first entry, exits to next entries, last exit to I."""
        ends = [self.origin]
        for s in self.segments:
            ends += [s.entry.xyz, s.exit.xyz]
        ends.append(self.insertion)
        return [(ends[k], ends[k + 1]) for k in range(0, len(ends), 2)]

    @property
    def straight_lengths(self) -> np.ndarray:
        """Lengths of the free segments (m), ``len(segments) + 1`` of them; NaN on a failed solve."""
        if not self.status.ok:
            return np.full(1, math.nan)
        return np.array([float(np.linalg.norm(b - a)) for a, b in self.free_segments()])

    @functools.cached_property
    def directions(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors e_O (from O along the first free segment) and e_I (along the last one, into I).

        Without contact both are the unit vector from O to I.  When O and I
        coincide they are zero.
        """
        if self.in_contact:
            return (_unit_or_zero(self.entry.xyz - self.origin), _unit_or_zero(self.insertion - self.exit.xyz))
        e = _unit_or_zero(self.insertion - self.origin)
        return e, e

    def rate(self, v_origin: Any = _ZERO_VELOCITY, v_insertion: Any = _ZERO_VELOCITY) -> float:
        """Analytic rate of length change dL/dt (Scholz et al. 2016, §3.5).

        For fixed obstacles, ``dL/dt = -e_O . v_O + e_I . v_I`` whatever the
        number of contacts: inner contact points move only along the path,
        which leaves the length stationary.

        Parameters
        ----------
        v_origin, v_insertion : (3,) float
            Velocities of O and I in m/s.

        Returns
        -------
        float
            dL/dt in m/s; NaN on a failed solve.  When O and I coincide
            (length 0, no contact) this is the one-sided derivative
            ``|v_I - v_O|``: the length can only grow.
        """
        vo = point("v_origin", v_origin)
        vi = point("v_insertion", v_insertion)
        if not self.status.ok:
            return math.nan
        e_o, e_i = self.directions
        if not (e_o[0] or e_o[1] or e_o[2]) and not self.segments:  # O = I: zero directions
            return float(np.linalg.norm(vi - vo))
        return float(e_i @ vi - e_o @ vo)  # -e_O . v_O + e_I . v_I (the same bits, one array fewer)

    # --- drawing --------------------------------------------------------------------------

    def geodesic_points(self, obstacles: Any, n: int = 64) -> list[np.ndarray]:
        """Polylines of the contact segments, one (k, 3) array each, in order.

        Parameters
        ----------
        obstacles : obstacle or sequence of obstacles
            What the result was solved over (as passed to :func:`wrapsim.wrap`).
        n : int
            Points requested per segment (a solver may return a few more or fewer).
        """
        obstacles = _as_list(obstacles)
        for s in self.segments:
            if s.obstacle >= len(obstacles):
                raise IndexError(f"the result has a contact on obstacle {s.obstacle}; "
                                 f"got {len(obstacles)} obstacle(s)")
        return [obstacles[s.obstacle].geodesic_polyline(s, int(n)) for s in self.segments]

    def path_points(self, obstacles: Any, n: int = 64) -> np.ndarray:
        """The whole path O, contact polylines..., I as one (k, 3) polyline."""
        return np.vstack([self.origin, *self.geodesic_points(obstacles, n), self.insertion])


def _as_list(obstacles: Any) -> Sequence[Any]:
    return list(obstacles) if isinstance(obstacles, (list, tuple)) else [obstacles]
