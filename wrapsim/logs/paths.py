"""File names for episode logs that never collide, across runs and concurrent processes.

A name is ``{stem}_{UTC time to the microsecond}_p{pid}_{counter}_{random}.mcap``,
e.g. ``tangent_20260513-101502.123456Z_p4242_0003_9f2c1a.mcap``: it sorts by
creation time, and two names can only coincide if the same process id draws
the same 24 random bits in the same microsecond with the same counter value.
Even then :func:`episode_path` cannot hand out a name twice, because it
creates the file exclusively (``O_CREAT | O_EXCL``) and draws again if the name
is taken.
"""

from __future__ import annotations

import datetime
import itertools
import os
import re
import secrets
from pathlib import Path
from typing import Any

from ..errors import InputError, LogError

_COUNTER = itertools.count()
_STEM = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
_ATTEMPTS = 100


def _candidate_name(stem: str) -> str:
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%d-%H%M%S.%fZ")
    return f"{stem}_{now}_p{os.getpid()}_{next(_COUNTER) % 10000:04d}_{secrets.token_hex(3)}.mcap"


def log_folder(log_dir: Any) -> Path:
    """``log_dir`` as a Path; raise :class:`InputError` unless it is a path that is a folder or does not exist yet."""
    try:
        directory = Path(log_dir)
    except TypeError:
        raise InputError(f"log_dir must be a folder path (str or path-like); got {log_dir!r}") from None
    if directory.exists() and not directory.is_dir():
        raise InputError(f"log_dir must be a folder; got {str(directory)!r}, which is a file")
    return directory


def episode_path(log_dir: str | os.PathLike, stem: str = "episode") -> Path:
    """Reserve a fresh ``.mcap`` file name in ``log_dir`` and return its path.

    Parameters
    ----------
    log_dir : str or path-like
        Directory of the logs; created (with parents) if missing.
    stem : str
        Leading part of the name, e.g. the motion or environment id: letters,
        digits, ``.``, ``_`` and ``-``, starting with a letter or digit.

    Returns
    -------
    pathlib.Path
        A path to a new empty file that this call created exclusively; pass it
        to :class:`wrapsim.logs.LogWriter`, which accepts an existing empty file.

    Raises
    ------
    InputError
        When ``stem`` has other characters (path separators, spaces...), or
        ``log_dir`` is no path or names a file.
    LogError
        When the folder cannot be created or written in.
    """
    if not isinstance(stem, str) or not _STEM.fullmatch(stem):
        raise InputError(f"stem must match {_STEM.pattern!r} (letters, digits, '.', '_', '-'); got {stem!r}")
    directory = log_folder(log_dir)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise LogError(f"log_dir must be a folder wrapsim can create; got {str(directory)!r} ({e.strerror})") from None
    for _ in range(_ATTEMPTS):
        path = directory / _candidate_name(stem)
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            continue
        except OSError as e:
            raise LogError(f"log_dir must be a folder wrapsim can write in; got {str(directory)!r} "
                           f"({e.strerror})") from None
        os.close(fd)
        return path
    raise LogError(f"episode_path must find a fresh file name in {directory}; got {_ATTEMPTS} names taken")
