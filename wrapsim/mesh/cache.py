"""On-disk cache of per-surface precomputation (the all-pairs distance matrix).

Files live in a user cache directory, one per key; the key hashes the mesh
content and every setting the stored result depends on, so a changed mesh or
setting never reads a stale file.

- Where: ``$WRAPSIM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/wrapsim``, else
  ``~/.cache/wrapsim``.  ``WRAPSIM_CACHE=off`` (or ``0``, ``no``, ``false``)
  turns the cache off.  Both are read at every call.
- Concurrent writers: each writes a private temporary file in the cache
  directory and renames it into place (``os.replace``, atomic on POSIX and
  Windows), so a reader sees a whole file or none.
- Corrupt files: a file carries its payload's SHA-256; a file that is short,
  has a bad header or a wrong checksum is logged, removed and rebuilt.
  No cache problem (unwritable directory, full disk) ever raises: the
  computation simply is not stored.

``stats`` counts hits, misses, rebuilds of corrupt files and writes in this
process (tests use it to check that a second process did not rebuild).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import struct
import tempfile
from pathlib import Path

import numpy as np

log = logging.getLogger("wrapsim")

#: First bytes of every cache file; bump the digit when the layout changes.
MAGIC = b"WRAPSIM-CACHE-1\n"
SUFFIX = ".npcache"
_OFF = {"0", "off", "no", "false"}

#: Counters for this process: hits, misses, corrupt (files found bad and rebuilt), writes, write_errors.
stats = {"hits": 0, "misses": 0, "corrupt": 0, "writes": 0, "write_errors": 0}


def cache_dir() -> Path | None:
    """The cache directory, or None when the cache is turned off (``WRAPSIM_CACHE=off``)."""
    if os.environ.get("WRAPSIM_CACHE", "").strip().lower() in _OFF:
        return None
    explicit = os.environ.get("WRAPSIM_CACHE_DIR")
    if explicit:
        return Path(explicit).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "wrapsim"


def key(*parts: object) -> str:
    """A file-name-safe key (SHA-256 hex) of ``parts`` (their ``repr``)."""
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def path_of(name: str) -> Path | None:
    """Where the entry ``name`` (a :func:`key`) is or would be stored; None when the cache is off."""
    d = cache_dir()
    return None if d is None else d / f"{name}{SUFFIX}"


def load(name: str) -> np.ndarray | None:
    """The array stored under ``name`` (read-only), or None when absent, off or corrupt."""
    path = path_of(name)
    if path is None:
        return None
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        stats["misses"] += 1
        return None
    except OSError as err:
        log.warning("wrapsim cache: cannot read %s (%s); computing instead", path, err)
        stats["misses"] += 1
        return None
    array = _decode(raw)
    if array is None:
        stats["corrupt"] += 1
        log.warning("wrapsim cache: %s is corrupt (bad header, length or checksum); rebuilding it", path)
        try:
            path.unlink()
        except OSError:
            pass
        return None
    stats["hits"] += 1
    return array


def store(name: str, array: np.ndarray) -> bool:
    """Store ``array`` under ``name`` atomically; False (and a log line) when it cannot be written."""
    path = path_of(name)
    if path is None:
        return False
    a = np.ascontiguousarray(array)
    payload = a.tobytes()
    header = json.dumps({"dtype": a.dtype.str, "shape": list(a.shape),
                         "sha256": hashlib.sha256(payload).hexdigest()}).encode()
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{name[:16]}-", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as fh:
            fh.write(MAGIC)
            fh.write(struct.pack("<Q", len(header)))
            fh.write(header)
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as err:
        stats["write_errors"] += 1
        log.warning("wrapsim cache: cannot write %s (%s); the result is not cached", path, err)
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        return False
    stats["writes"] += 1
    return True


def _decode(raw: bytes) -> np.ndarray | None:
    head = len(MAGIC) + 8
    if len(raw) < head or not raw.startswith(MAGIC):
        return None
    (size,) = struct.unpack("<Q", raw[len(MAGIC):head])
    try:
        meta = json.loads(raw[head:head + size])
        dtype, shape, digest = np.dtype(meta["dtype"]), tuple(int(x) for x in meta["shape"]), meta["sha256"]
    except (ValueError, KeyError, TypeError):
        return None
    payload = memoryview(raw)[head + size:]
    if len(payload) != dtype.itemsize * int(np.prod(shape)) or hashlib.sha256(payload).hexdigest() != digest:
        return None
    return np.frombuffer(payload, dtype=dtype).reshape(shape)
