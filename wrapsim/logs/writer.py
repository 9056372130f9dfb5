"""Write one episode to one MCAP file.

Usage::

    from wrapsim.logs import LogWriter, episode_path

    path = episode_path("logs", "tangent")                 # unique, created exclusively
    meta = {"surface": {"name": "ellipsoid", "n_vertices": 2562, "n_faces": 5120, "content_hash": "..."},
            "solver": {"tol": 1e-10}, "dt": 0.02, "motion": {"kind": "tangent", "speed": 0.1}, "seed": 7}
    with LogWriter(path, meta) as log:
        log.write_step(state0, path_points=P0, mesh=(V, F))   # after reset: no action, the mesh once
        for k in range(1, 51):
            ...                                             # step the environment
            log.write_step(state, v_origin=vo, v_insertion=vi, path_points=result.path_points())

``state`` is a dict with the fields of :data:`wrapsim.logs.schemas.STATE_SCHEMA`
(``t``, ``origin``, ``insertion``, ``entry``, ``exit``, ``length``,
``length_rate_fd``, ``length_rate_scholz``, ``length_ref``,
``length_rate_ref``, ``iterations``, ``residual``, ``converged``, ``status``;
optionally ``step``, ``reference_status``, ``fallbacks``); numpy scalars and
arrays are fine.

Layout of the file
------------------
- The header, the metadata record ``"wrapsim"`` (see
  :mod:`wrapsim.logs.metadata`) and the schemas and channels ``/wrap/state``,
  ``/wrap/action``, ``/wrap/scene``, flushed to the file before the
  constructor returns (see :mod:`wrapsim.logs.mcap_write`).
- Chunks holding the messages, each followed by its message indexes.  Every message has
  ``log_time == publish_time == round(t * 1e9)`` (simulation time in ns) and
  ``sequence`` = its index on its channel.  Log times never decrease: the
  writer refuses a message earlier than the previous one.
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
writes nothing; NaN and infinity are always refused (JSON cannot hold them).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, BinaryIO, Mapping

import numpy as np

from ..errors import InputError, LogError
from . import scene as sc
from .encode import compile_encoder
from .mcap_write import McapFileWriter
from .metadata import METADATA_NAME, REQUIRED_KEYS, encode_metadata
from .schemas import ACTION_SCHEMA, ACTION_TOPIC, CHANNELS, SCENE_TOPIC, STATE_SCHEMA, STATE_TOPIC, schema_bytes

_COMPRESSION = {"zstd": "zstd", "lz4": "lz4", "none": ""}
_MAX_T = (2**64 - 1) / 1e9

_encode_state = compile_encoder(STATE_SCHEMA, "state")
_encode_action = compile_encoder(ACTION_SCHEMA, "action")


def time_ns(t: Any, name: str = "t") -> int:
    """Simulation time ``t`` (s) as MCAP nanoseconds ``round(t * 1e9)``.

    Raises
    ------
    InputError
        When ``t`` is not a finite number in [0, 2**64 ns).
    """
    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a number of seconds; got {type(t).__name__} {t!r}")
    t = float(t)
    if not (math.isfinite(t) and 0.0 <= t < _MAX_T):
        raise InputError(f"{name} must be finite and in [0, {_MAX_T:.4g}) s; got {t!r}")
    return int(round(t * 1e9))


def _open_new(path: Path) -> BinaryIO:
    """Open ``path`` for writing; it must not exist or be empty (as reserved by episode_path)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return open(path, "xb")
    except FileExistsError:
        if path.is_file() and path.stat().st_size == 0:
            return open(path, "r+b")
        raise FileExistsError(f"{path} already exists and is not empty; logs are never overwritten") from None


def _mesh_arrays(mesh: Any) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        V, F = mesh.vertices, mesh.faces
    elif isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        V, F = mesh
    else:
        raise InputError(f"mesh must be a (vertices, faces) pair or have .vertices and .faces; got {type(mesh).__name__}")
    V = sc.points_array("mesh vertices", V, min_points=3)
    return V, sc.faces_array(F, len(V))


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
    flush_every : int or None
        :meth:`write_step` flushes after this many steps (1: every step).
        None: only explicit :meth:`flush` calls and chunks reaching
        ``chunk_size`` reach the file before :meth:`close`.
    compression : {"zstd", "lz4", "none"}
        Compression of chunks of at least 8 KiB (the mesh message, or many
        steps per flush); the few-kilobyte chunk of a single step is stored
        uncompressed, see :data:`wrapsim.logs.mcap_write.MIN_COMPRESSED_CHUNK`.
    chunk_size : int
        A chunk is also closed when it reaches this many bytes.
    frame_id : str
        Frame of the scene entities.
    contact_diameter : float, optional
        Diameter of the contact-point spheres (m); by default 2 % of the
        bounding-box diagonal of the first mesh (or first path) written.

    Raises
    ------
    InputError
        For bad metadata or options.
    FileExistsError
        When ``path`` exists and is not empty.
    """

    def __init__(self, path: str | os.PathLike, metadata: Mapping[str, Any], *, flush_every: int | None = 1,
                 compression: str = "zstd", chunk_size: int = 1 << 20, frame_id: str = sc.FRAME_ID,
                 contact_diameter: float | None = None):
        if flush_every is not None and (isinstance(flush_every, bool) or not isinstance(flush_every, int)
                                        or flush_every < 1):
            raise InputError(f"flush_every must be a positive int or None; got {flush_every!r}")
        if compression not in _COMPRESSION:
            raise InputError(f"compression must be one of {sorted(_COMPRESSION)}; got {compression!r}")
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
            raise InputError(f"chunk_size must be a positive int (bytes); got {chunk_size!r}")
        if not isinstance(frame_id, str) or not frame_id:
            raise InputError(f"frame_id must be a non-empty string; got {frame_id!r}")
        if contact_diameter is not None and not (isinstance(contact_diameter, (int, float)) and
                                                 math.isfinite(contact_diameter) and contact_diameter > 0):
            raise InputError(f"contact_diameter must be a positive finite number (m); got {contact_diameter!r}")
        if not isinstance(metadata, Mapping):
            raise InputError(f"metadata must be a mapping; got {type(metadata).__name__}")
        from .. import __version__

        missing = [k for k in REQUIRED_KEYS if k != "wrapsim_version" and k not in metadata]
        if missing:
            raise InputError(f"metadata is missing required key(s) {missing}; required: {list(REQUIRED_KEYS)}")
        encoded = encode_metadata({"wrapsim_version": __version__, **metadata})

        self._path = Path(path)
        self._flush_every = flush_every
        self._frame_id = frame_id
        self._contact_diameter = None if contact_diameter is None else float(contact_diameter)
        self._last_ns = 0
        self._steps = 0
        self._counts = {topic: 0 for topic in CHANNELS}
        self._file = _open_new(self._path)
        try:
            self._mcap = McapFileWriter(self._file, library=f"wrapsim {__version__}",
                                        compression=_COMPRESSION[compression], chunk_size=chunk_size)
            self._mcap.add_metadata(METADATA_NAME, encoded)
            self._channel = {}
            for topic, (name, schema) in CHANNELS.items():
                schema_id = self._mcap.add_schema(name, "jsonschema", schema_bytes(schema))
                self._channel[topic] = self._mcap.add_channel(topic, "json", schema_id)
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
    def _add(self, topic: str, t_ns: int, data: bytes) -> None:
        if self._closed:
            raise LogError(f"{self._path}: cannot write to a closed log")
        if t_ns < self._last_ns:
            raise InputError(f"{topic}: t = {t_ns / 1e9!r} s is earlier than the previous message's "
                             f"{self._last_ns / 1e9!r} s; log times must never decrease")
        self._mcap.add_message(self._channel[topic], self._counts[topic], t_ns, t_ns, data)
        self._counts[topic] += 1
        self._last_ns = t_ns

    def write_state(self, state: Mapping[str, Any]) -> None:
        """Write one ``/wrap/state`` message.

        Parameters
        ----------
        state : mapping
            The fields of :data:`~wrapsim.logs.schemas.STATE_SCHEMA`; vectors
            as (3,) array_like, ``entry``/``exit`` None without contact, the
            ``*_ref`` fields None without reference, ``length_rate_fd`` None at
            the first step, ``status`` a :class:`wrapsim.Status` or its value.

        Raises
        ------
        InputError
            For a missing or unknown field, a wrong type or shape, a
            non-finite number, or a time earlier than the previous message.
        """
        obj, data = _encode_state(state)
        self._add(STATE_TOPIC, time_ns(obj["t"], "state.t"), data)

    def write_action(self, t: float, v_origin: Any, v_insertion: Any, *, step: int | None = None) -> None:
        """Write one ``/wrap/action`` message: the endpoint velocities (m/s) applied at time ``t`` (s).

        Parameters
        ----------
        t : float
            Simulation time (s).
        v_origin, v_insertion : (3,) array_like of float
            Endpoint velocities (m/s), stored exactly (floats round-trip through JSON).
        step : int, optional
            Step index.
        """
        record = {"t": t, "v_origin": v_origin, "v_insertion": v_insertion}
        if step is not None:
            record["step"] = step
        obj, data = _encode_action(record)
        self._add(ACTION_TOPIC, time_ns(obj["t"], "action.t"), data)

    def write_scene(self, t: float, *, path_points: Any, entry: Any = None, exit: Any = None,
                    mesh: Any = None) -> None:
        """Write one ``/wrap/scene`` message (``foxglove.SceneUpdate``).

        Parameters
        ----------
        t : float
            Simulation time (s).
        path_points : (k, 3) array_like of float, k >= 2
            The path polyline O, P, geodesic..., Q, I (m), e.g. ``WrapResult.path_points()``.
        entry, exit : (3,) array_like of float, optional
            Contact points, drawn as spheres; None without contact.
        mesh : (V, F) pair or Surface, optional
            The surface: (n, 3) float vertices and (m, 3) int faces.  Send it
            once, with the first scene message; later messages only replace the path.
        """
        t_ns = time_ns(t, "scene.t")
        self._add(SCENE_TOPIC, t_ns, self._scene_message(t_ns, path_points, entry, exit, mesh))

    def _scene_message(self, t_ns: int, path_points: Any, entry: Any, exit: Any, mesh: Any) -> bytes:
        P = sc.points_array("path_points", path_points, min_points=2)
        contacts = [sc.point_list(name, value) for name, value in (("entry", entry), ("exit", exit))]
        entities = []
        if mesh is not None:
            V, F = _mesh_arrays(mesh)
            if self._contact_diameter is None:
                self._contact_diameter = sc.default_contact_diameter(V)
            entities.append(sc.surface_entity(V, F, t_ns, self._frame_id))
        if self._contact_diameter is None:
            self._contact_diameter = sc.default_contact_diameter(P)
        entities.append(sc.path_entity(P, contacts[0], contacts[1], t_ns, self._contact_diameter, self._frame_id))
        return sc.scene_update(entities)

    def write_step(self, state: Mapping[str, Any], *, v_origin: Any = None, v_insertion: Any = None,
                   path_points: Any = None, mesh: Any = None) -> None:
        """Write one step: its state, its action, its scene; then flush every ``flush_every`` steps.

        Parameters
        ----------
        state : mapping
            As for :meth:`write_state`; its ``t``, ``step``, ``entry`` and
            ``exit`` are reused for the action and the scene.
        v_origin, v_insertion : (3,) array_like, optional
            The velocities that moved the endpoints over this step; both None
            (the step after reset) writes no action.
        path_points : (k, 3) array_like, optional
            The path polyline; None writes no scene message.
        mesh : optional
            As for :meth:`write_scene`.

        Notes
        -----
        Everything is checked before anything is written, so a bad value
        leaves the log as it was.
        """
        obj, state_data = _encode_state(state)
        t_ns = time_ns(obj["t"], "state.t")
        action = None
        if (v_origin is None) != (v_insertion is None):
            raise InputError("give both v_origin and v_insertion, or neither")
        if v_origin is not None:
            record = {"t": obj["t"], "v_origin": v_origin, "v_insertion": v_insertion}
            if "step" in obj:
                record["step"] = obj["step"]
            action = _encode_action(record)[1]
        scene = None
        if path_points is not None:
            scene = self._scene_message(t_ns, path_points, obj["entry"], obj["exit"], mesh)
        elif mesh is not None:
            raise InputError("a mesh needs path_points to go with it in the scene message")
        self._add(STATE_TOPIC, t_ns, state_data)
        if action is not None:
            self._add(ACTION_TOPIC, t_ns, action)
        if scene is not None:
            self._add(SCENE_TOPIC, t_ns, scene)
        self._steps += 1
        if self._flush_every is not None and self._steps % self._flush_every == 0:
            self.flush()

    # -- durability ---------------------------------------------------------------------------------------------
    def flush(self) -> None:
        """Close the open chunk and push everything written so far to the file (survives a process kill)."""
        if self._closed:
            raise LogError(f"{self._path}: cannot flush a closed log")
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
        raise TypeError(f"a LogWriter holds an open file ({self._path}) and cannot be pickled; "
                        "open a new one after unpickling (e.g. in reset())")

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"LogWriter({str(self._path)!r}, {state}, {self._counts})"
