"""MCAP logs of wrapping episodes: schemas, writer, reader and validator.

One file per episode, readable in Foxglove and with the ``mcap`` Python reader::

    from wrapsim.logs import LogWriter, episode_path, read_log, validate_log

    path = episode_path("logs", "tangent")            # a fresh, never-colliding name
    with LogWriter(path, metadata) as log:             # metadata: surface, solver, dt, motion, seed
        log.write_step(state, v_origin=vo, v_insertion=vi, path_points=points, mesh=(V, F))
        ...
    log = read_log(path)                               # numpy arrays per field
    validate_log(path).ok                              # True, or a list of problems

Modules, in the order data flows: :mod:`~wrapsim.logs.schemas` (channel
schemas), :mod:`~wrapsim.logs.encode` (checked values -> JSON),
:mod:`~wrapsim.logs.scene` (Foxglove scene messages),
:mod:`~wrapsim.logs.metadata`, :mod:`~wrapsim.logs.paths`,
:mod:`~wrapsim.logs.mcap_write` (chunked MCAP file writer),
:mod:`~wrapsim.logs.writer`; then :mod:`~wrapsim.logs.mcap_scan` (tolerant
record scanner), :mod:`~wrapsim.logs.reader`, :mod:`~wrapsim.logs.validate`,
with :mod:`~wrapsim.logs.jsonschema_lite` checking messages against schemas.
"""

from .jsonschema_lite import check_supported, is_valid, schema_errors
from .metadata import METADATA_NAME, REQUIRED_KEYS, decode_metadata, encode_metadata
from .paths import episode_path
from .problem import CODES, Problem
from .reader import EpisodeLog, read_log
from .schemas import (ACTION_SCHEMA, ACTION_TOPIC, CHANNELS, SCENE_TOPIC, SCENE_UPDATE_SCHEMA, STATE_SCHEMA,
                      STATE_TOPIC, STATUS_VALUES)
from .validate import ValidationReport, validate_log
from .writer import LogWriter, time_ns

__all__ = [
    "ACTION_SCHEMA", "ACTION_TOPIC", "CHANNELS", "CODES", "EpisodeLog", "LogWriter", "METADATA_NAME", "Problem",
    "REQUIRED_KEYS", "SCENE_TOPIC", "SCENE_UPDATE_SCHEMA", "STATE_SCHEMA", "STATE_TOPIC", "STATUS_VALUES",
    "ValidationReport", "check_supported", "decode_metadata", "encode_metadata", "episode_path", "is_valid",
    "read_log", "schema_errors", "time_ns", "validate_log",
]
