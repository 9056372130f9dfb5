"""Write one episode to one MCAP file.

Usage::

    from wrapsim.logs import LogWriter, episode_path

    path = episode_path("logs", "ellipsoid-tangent")           # unique, created exclusively
    meta = {"surface": {"name": "ellipsoid", "n_vertices": 2562}, "solver": {"tol": 1e-10},
            "dt": 0.02, "motion": {"kind": "tangent", "speed": 0.1}, "seed": 7}
    with LogWriter(path, meta, obstacles=[surface]) as log:
        log.write_step(state0, path_points=P0)                 # after reset: no action
        for k in range(1, 51):
            ...                                                # step the environment
            log.write_step(state, v_origin=vo, v_insertion=vi, path_points=result.path_points(surface))

``state`` is a mapping with exactly the names of
:data:`wrapsim.logs.state.STATE_FIELDS`, in the ``info`` conventions
documented there (a missing float or vec3 is the fill value with its
``has_*`` flag False, or NaN; ``""`` for a missing string, comma-separated
strings for a str_list); the writer turns it into the
``/wrap/state`` JSON message (``null`` for missing, arrays for lists; see
:mod:`wrapsim.logs.encode`).

Layout of the file
------------------
- The header, the metadata record ``"wrapsim"`` (see
  :mod:`wrapsim.logs.metadata`) and the schemas and channels of
  :data:`wrapsim.logs.schemas.CHANNELS`, flushed to the file before the
  constructor returns (see :mod:`wrapsim.logs.mcap_file`).
- Chunks holding the messages, each followed by its message indexes.  Every
  message has ``log_time == publish_time == round(t * 1e9)`` (simulation
  time in ns) and ``sequence`` = its index on its channel.  Log times never
  decrease: the writer refuses a message earlier than the previous one.
  Per step: ``/wrap/state``; ``/wrap/action`` (unless it is the step after
  reset); ``/wrap/scene`` when ``path_points`` is given; ``/wrap/obstacles``
  at the first step and then whenever ``obstacle_period`` seconds of
  simulation time have passed since the last one.
- On :meth:`close`: the summary (schemas, channels, statistics, chunk and
  metadata indexes), the footer and the closing magic.

Crash safety
------------
Messages are kept in memory until their chunk is closed.
:meth:`flush` closes the open chunk, writes it and flushes the file (a
``write`` system call, no ``fsync``): from then on those messages survive the
death of the process (not a power cut).  :meth:`write_step` flushes every
``flush_every`` steps, by default after every step.  A file whose process died
has no summary; :func:`wrapsim.logs.read_log` reads it sequentially and
returns every message flushed before the death, with ``complete=False``.

Errors: a bad value raises :class:`wrapsim.InputError` naming the field and
writes nothing; misuse of the file (closed, existing) raises
:class:`wrapsim.LogError`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, BinaryIO, Mapping, Sequence

import numpy as np

from .. import checks
from ..errors import InputError, LogError
from ..version import __version__
from . import scene as sc
from .encode import action_message, dumps, state_message, vec3
from .mcap_file import McapFileWriter
from .metadata import METADATA_NAME, REQUIRED_KEYS, encode_metadata
from .schemas import ACTION_TOPIC, CHANNELS, OBSTACLES_TOPIC, SCENE_TOPIC, STATE_TOPIC, schema_bytes

_COMPRESSION = {"zstd": "zstd", "lz4": "lz4", "none": ""}
_MAX_T = (2**64 - 1) / 1e9


def time_ns(t: Any, name: str = "t") -> int:
    """Simulation time ``t`` (s) as MCAP nanoseconds ``round(t * 1e9)``.

    Raises
    ------
    InputError
        When ``t`` is not a finite number in [0, 2**64 ns).
    """
    t = checks.non_negative(name, t)
    if not t < _MAX_T:
        raise InputError(f"{name} must be below {_MAX_T:.4g} s (2**64 ns); got {t!r}")
    return int(round(t * 1e9))


def _open_new(path: Path) -> BinaryIO:
    """Open ``path`` for writing; it must not exist or be empty (as reserved by episode_path)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return open(path, "xb")
    except FileExistsError:
        if path.is_file() and path.stat().st_size == 0:
            return open(path, "r+b")
        raise LogError(f"log path {path} must be new or an empty file (logs are never overwritten); "
                       f"got an existing {'file of ' + str(path.stat().st_size) + ' bytes' if path.is_file() else 'directory'}"
                       ) from None


class LogWriter:
    """Writes the MCAP log of one episode (see the module docstring for the file layout).

    Parameters
    ----------
    path : str or path-like
        The file to create.  It must not exist, or be an empty file such as
        :func:`wrapsim.logs.episode_path` reserves; logs are never overwritten.
    metadata : mapping of str to JSON-able values
        Must contain :data:`wrapsim.logs.metadata.REQUIRED_KEYS` except
        ``wrapsim_version``, which is filled in (``surface``, ``solver``,
        ``dt``, ``motion``, ``seed``; ``None`` is a fine value).  Any other
        keys are stored too.
    obstacles : sequence, optional
        The obstacles the cable wraps: :class:`wrapsim.Surface` meshes and
        analytic shapes (:class:`wrapsim.Sphere`, :class:`wrapsim.Cylinder`,
        :class:`wrapsim.Ellipsoid`, :class:`wrapsim.Torus`).  Each is drawn on
        ``/wrap/obstacles`` (see :mod:`wrapsim.logs.scene`).
    flush_every : int or None
        :meth:`write_step` flushes after this many steps (1: every step).
        None: only explicit :meth:`flush` calls and chunks reaching
        ``chunk_size`` reach the file before :meth:`close`.
    compression : {"zstd", "lz4", "none"}
        Compression of chunks of at least 8 KiB (the obstacles, or many
        steps per flush); the few-kilobyte chunk of a single step is stored
        uncompressed, see :data:`wrapsim.logs.mcap_file.MIN_COMPRESSED_CHUNK`.
    chunk_size : int
        A chunk is also closed when it reaches this many bytes.
    frame_id : str
        Frame of the scene entities.
    contact_diameter : float, optional
        Diameter of the contact-point spheres (m); by default 2 % of the
        bounding-box diagonal of the obstacles (or of the first path written).
    obstacle_period : float
        Simulation time (s) between two ``/wrap/obstacles`` messages.  One
        message is enough for a viewer that seeks (it shows the last message
        of each topic); the repeats serve viewers that join a stream late.

    Raises
    ------
    InputError
        For bad metadata, obstacles or options.
    LogError
        When ``path`` exists and is not an empty file.
    """

    def __init__(self, path: str | os.PathLike, metadata: Mapping[str, Any], *, obstacles: Sequence[Any] | None = None,
                 flush_every: int | None = 1, compression: str = "zstd", chunk_size: int = 1 << 20,
                 frame_id: str = sc.FRAME_ID, contact_diameter: float | None = None, obstacle_period: float = 1.0):
        if flush_every is not None:
            flush_every = checks.positive_int("flush_every", flush_every)
        checks.choice("compression", compression, _COMPRESSION)
        chunk_size = checks.positive_int("chunk_size", chunk_size)
        if not isinstance(frame_id, str) or not frame_id:
            raise InputError(f"frame_id must be a non-empty string; got {frame_id!r}")
        if contact_diameter is not None:
            contact_diameter = checks.positive("contact_diameter", contact_diameter)
        self._obstacle_period_ns = time_ns(checks.positive("obstacle_period", obstacle_period), "obstacle_period")
        if not isinstance(metadata, Mapping):
            raise InputError(f"metadata must be a mapping; got {type(metadata).__name__}")
        if obstacles is None:
            obstacles = ()
        elif isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, Sequence):
            raise InputError(f"obstacles must be a list of Surface / analytic shapes; got {type(obstacles).__name__}")
        self._obstacles = sc.obstacle_entities(obstacles, frame_id)
        if contact_diameter is None and obstacles:
            contact_diameter = sc.default_contact_diameter(sc.obstacle_extent(obstacles))
        missing = [k for k in REQUIRED_KEYS if k != "wrapsim_version" and k not in metadata]
        if missing:
            raise InputError(f"metadata is missing required key(s) {missing}; required: {list(REQUIRED_KEYS)}")
        encoded = encode_metadata({"wrapsim_version": __version__, **metadata})

        self._path = Path(path)
        self._flush_every = flush_every
        self._frame_id = frame_id
        self._contact_diameter = contact_diameter
        self._last_ns = 0
        self._next_obstacles_ns = 0
        self._steps = 0
        self._counts = {topic: 0 for topic in CHANNELS}
        self._file = _open_new(self._path)
        try:
            self._mcap = McapFileWriter(self._file, library=f"wrapsim {__version__}",
                                        compression=_COMPRESSION[compression], chunk_size=chunk_size)
            self._mcap.add_metadata(METADATA_NAME, encoded)
            self._channel = {}
            schema_ids: dict[str, int] = {}
            for topic, (name, schema) in CHANNELS.items():
                if name not in schema_ids:
                    schema_ids[name] = self._mcap.add_schema(name, "jsonschema", schema_bytes(schema))
                self._channel[topic] = self._mcap.add_channel(topic, "json", schema_ids[name])
            self._file.flush()
        except BaseException:
            self._file.close()
            raise
        self._closed = False

    # -- properties ---------------------------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        """The file being written."""
        return self._path

    @property
    def closed(self) -> bool:
        """True after :meth:`close`."""
        return self._closed

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        return dict(self._counts)

    # -- writing ------------------------------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise LogError(f"{self._path}: the log must be open to write to it; got a closed log")

    def _check_time(self, topic: str, t_ns: int) -> None:
        if t_ns < self._last_ns:
            raise InputError(f"{topic}: t must not be earlier than the previous message's {self._last_ns / 1e9!r} s "
                             f"(log times never decrease); got {t_ns / 1e9!r} s")

    def _add(self, topic: str, t_ns: int, data: bytes) -> None:
        self._mcap.add_message(self._channel[topic], self._counts[topic], t_ns, t_ns, data)
        self._counts[topic] += 1
        self._last_ns = t_ns

    def write_state(self, state: Mapping[str, Any]) -> None:
        """Write one ``/wrap/state`` message (see :meth:`write_step` for ``state``).

        Raises
        ------
        InputError
            For a missing or unknown field, a bad value, or a time earlier than the previous message.
        """
        self._check_open()
        obj = state_message(state)
        t_ns = time_ns(obj["t"], "state.t")
        self._check_time(STATE_TOPIC, t_ns)
        self._add(STATE_TOPIC, t_ns, dumps(obj))

    def write_action(self, t: float, step: int, v_origin: Any, v_insertion: Any) -> None:
        """Write one ``/wrap/action`` message: the endpoint velocities (m/s) applied over the step ending at ``t`` (s)."""
        self._check_open()
        t_ns = time_ns(t, "action.t")
        data = dumps(action_message(float(t), self._step_index(step), v_origin, v_insertion))
        self._check_time(ACTION_TOPIC, t_ns)
        self._add(ACTION_TOPIC, t_ns, data)

    @staticmethod
    def _step_index(step: Any) -> int:
        if isinstance(step, (bool, np.bool_)) or not isinstance(step, (int, np.integer)) or step < 0:
            raise InputError(f"step must be a non-negative integer; got {step!r}")
        return int(step)

    def write_scene(self, t: float, path_points: Any, entry: Any = None, exit: Any = None) -> None:
        """Write one ``/wrap/scene`` message (``foxglove.SceneUpdate``) with the cable and its contact points.

        Parameters
        ----------
        t : float
            Simulation time (s).
        path_points : (k, 3) array_like of float, k >= 2
            The cable polyline O, P, geodesic..., Q, I (m), e.g. ``WrapResult.path_points(obstacles)``.
        entry, exit : (3,) array_like of float, optional
            Contact points, drawn as spheres; None (or NaN) without contact.
        """
        self._check_open()
        t_ns = time_ns(t, "scene.t")
        data = self._scene_message(t_ns, path_points, vec3(entry, "entry", True), vec3(exit, "exit", True))
        self._check_time(SCENE_TOPIC, t_ns)
        self._add(SCENE_TOPIC, t_ns, data)

    def write_obstacles(self, t: float) -> None:
        """Write one ``/wrap/obstacles`` message (every obstacle; nothing without obstacles)."""
        self._check_open()
        t_ns = time_ns(t, "obstacles.t")
        self._check_time(OBSTACLES_TOPIC, t_ns)
        self._write_obstacles(t_ns)

    def _write_obstacles(self, t_ns: int) -> None:
        if self._obstacles:
            self._add(OBSTACLES_TOPIC, t_ns, sc.scene_update([sc.stamped(b, t_ns) for b in self._obstacles]))
            self._next_obstacles_ns = t_ns + self._obstacle_period_ns

    def _scene_message(self, t_ns: int, path_points: Any, entry: list | None, exit: list | None) -> bytes:
        P = sc.points_array("path_points", path_points, min_points=2)
        entry, exit = sc.point_list("entry", entry), sc.point_list("exit", exit)
        if self._contact_diameter is None:
            self._contact_diameter = sc.default_contact_diameter(P)
        return sc.scene_update([sc.path_entity(P, entry, exit, t_ns, self._contact_diameter, self._frame_id)])

    def write_step(self, state: Mapping[str, Any], *, v_origin: Any = None, v_insertion: Any = None,
                   path_points: Any = None) -> None:
        """Write one step: its state, its action, its scene (and the obstacles when due); flush every ``flush_every`` steps.

        Parameters
        ----------
        state : mapping
            Exactly the fields of :data:`wrapsim.logs.state.STATE_FIELDS`, in
            the ``info`` conventions (see the module docstring); its ``t``,
            ``step``, ``entry`` and ``exit`` are reused for the action and the scene.
        v_origin, v_insertion : (3,) array_like, optional
            The velocities that moved the endpoints over this step; both None
            (the step after reset) writes no action.
        path_points : (k, 3) array_like, optional
            The cable polyline; None writes no scene message.

        Raises
        ------
        InputError
            For a bad state, velocity or path, or a time earlier than the
            previous message.  Everything is checked before anything is
            written, so a bad value leaves the log as it was.
        LogError
            When the log is closed.
        """
        self._check_open()
        obj = state_message(state)
        t_ns = time_ns(obj["t"], "state.t")
        self._check_time(STATE_TOPIC, t_ns)
        if (v_origin is None) != (v_insertion is None):
            raise InputError("v_origin and v_insertion must be given together (or neither, after reset); "
                             f"got v_origin={'None' if v_origin is None else 'given'}, "
                             f"v_insertion={'None' if v_insertion is None else 'given'}")
        action = None
        if v_origin is not None:
            action = dumps(action_message(obj["t"], obj["step"], v_origin, v_insertion))
        scene = None
        if path_points is not None:
            scene = self._scene_message(t_ns, path_points, obj["entry"], obj["exit"])
        self._add(STATE_TOPIC, t_ns, dumps(obj))
        if action is not None:
            self._add(ACTION_TOPIC, t_ns, action)
        if scene is not None:
            self._add(SCENE_TOPIC, t_ns, scene)
        if t_ns >= self._next_obstacles_ns:
            self._write_obstacles(t_ns)
        self._steps += 1
        if self._flush_every is not None and self._steps % self._flush_every == 0:
            self.flush()

    # -- durability ---------------------------------------------------------------------------------------------
    def flush(self) -> None:
        """Close the open chunk and push everything written so far to the file (survives a process kill)."""
        if self._closed:
            raise LogError(f"{self._path}: the log must be open to flush it; got a closed log")
        self._mcap.flush()

    def close(self) -> None:
        """Write the summary, index and footer and close the file.  Closing twice is harmless."""
        if self._closed:
            return
        self._closed = True
        try:
            self._mcap.finish()
        finally:
            self._file.close()

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __getstate__(self) -> dict:
        raise LogError(f"a LogWriter must stay in its process (it holds the open file {self._path}); got a pickle "
                       "request; open a new one after unpickling (e.g. in reset())")

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"LogWriter({str(self._path)!r}, {state}, {self._counts})"
