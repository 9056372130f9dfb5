"""MCAP logs of wrapping episodes: schemas, writer, reader and validator.

One file per episode, readable in Foxglove and with the ``mcap`` Python reader::

    from wrapsim.logs import LogWriter, episode_path, read_log, validate_log

    path = episode_path("logs", "ellipsoid-tangent")   # a fresh, never-colliding name
    with LogWriter(path, metadata, obstacles=[surface]) as log:
        log.write_step(state, v_origin=vo, v_insertion=vi, path_points=points)
        ...
    log = read_log(path)                               # numpy arrays per field
    validate_log(path).ok                              # True, or a list of problems

Modules, in the order data flows: :mod:`~wrapsim.logs.state` (the one field
list of the step state), :mod:`~wrapsim.logs.schemas` (channels and their JSON
Schemas, derived from it, plus Foxglove's official
:mod:`~wrapsim.logs.foxglove_scene_update`), :mod:`~wrapsim.logs.encode`
(state in ``info`` conventions -> JSON), :mod:`~wrapsim.logs.scene` (Foxglove
scene messages), :mod:`~wrapsim.logs.metadata`, :mod:`~wrapsim.logs.paths`,
:mod:`~wrapsim.logs.mcap_file` (MCAP framing: the writer and the tolerant
scanner), :mod:`~wrapsim.logs.writer`; then :mod:`~wrapsim.logs.reader`
(through ``mcap``'s stream reader) and :mod:`~wrapsim.logs.validate`.
The Foxglove layout ``logs/foxglove_layout.json`` shows a log's scene and plots.
"""

from .metadata import METADATA_NAME, REQUIRED_KEYS, decode_metadata, encode_metadata
from .paths import episode_path
from .problem import CODES, Problem
from .reader import EpisodeLog, read_log
from .schemas import (ACTION_SCHEMA, ACTION_TOPIC, CHANNELS, OBSTACLES_TOPIC, SCENE_TOPIC, SCENE_UPDATE_SCHEMA,
                      STATE_SCHEMA, STATE_TOPIC)
from .state import STATE_FIELD_NAMES, STATE_FIELDS, Field, missing_state, state_schema
from .validate import ValidationReport, validate_log
from .writer import LogWriter, time_ns

__all__ = [
    "ACTION_SCHEMA", "ACTION_TOPIC", "CHANNELS", "CODES", "EpisodeLog", "Field", "LogWriter", "METADATA_NAME",
    "OBSTACLES_TOPIC", "Problem", "REQUIRED_KEYS", "SCENE_TOPIC", "SCENE_UPDATE_SCHEMA", "STATE_FIELDS",
    "STATE_FIELD_NAMES", "STATE_SCHEMA", "STATE_TOPIC", "ValidationReport", "decode_metadata", "encode_metadata",
    "episode_path", "missing_state", "read_log", "state_schema", "time_ns", "validate_log",
]
