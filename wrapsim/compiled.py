"""Numba set-up shared by every compiled kernel of wrapsim.

A kernel is a plain function over arrays and scalars decorated with
:func:`kernel`::

    from wrapsim.compiled import kernel

    @kernel
    def dot3(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

which is ``numba.njit(cache=True, error_model="numpy")``: compiled on first
call, kept on disk so that later processes load it instead of compiling, and
IEEE arithmetic inside (a division by zero gives inf or NaN, which the Python
wrapper turns into a status or a :class:`~wrapsim.errors.WrapsimError`; no
``ZeroDivisionError`` can escape a kernel).  ``fastmath`` stays off: kernels
give the same numbers as the equivalent float64 Python.

Where the compiled code is kept
    numba tries, in order, ``NUMBA_CACHE_DIR``, the ``__pycache__`` folder
    beside the source file, and its own user-wide folder, and refuses to
    decorate (``RuntimeError``) when none is writable.  :func:`kernel` checks
    the first two itself: when the user has not set ``NUMBA_CACHE_DIR`` and
    the package's ``__pycache__`` is not writable (a read-only install, a
    system site-packages), it sets ``NUMBA_CACHE_DIR`` to
    ``$XDG_CACHE_HOME/wrapsim/numba`` (``~/.cache/wrapsim/numba``), or to
    ``<tmp>/wrapsim-numba-<uid>`` when that is not writable either, and when
    nothing is writable compiles without a disk cache.  Setting the variable
    also hands the choice to child processes (vector environments).
    :func:`cache_location` says what was chosen.

The first compile
    Compiling all kernels takes tens of seconds of CPU, once per install or
    change of a kernel's source file.  The first compile in a process prints
    one line on stderr (:data:`NOTICE`); loading from the cache prints
    nothing.

Kernels calling kernels of other files
    numba invalidates a cached kernel when its own source file changes, not
    when a kernel it calls, defined in another file, does (the warm step's
    kernels call the contact, walk, chain and locator kernels of four other
    files).  So :func:`kernel` stamps every wrapsim kernel's cache with the
    contents of all of wrapsim's kernel modules (the files with a
    ``@kernel``) besides numba's own stamp: editing any kernel module
    recompiles every wrapsim kernel once.  Should numba's private cache
    layout change, the extra stamp is skipped (then, after editing a kernel
    module, ``python -m wrapsim.compiled --clear``).
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import numba
import numpy as np
from numba.core import config as _numba_config
from numba.core import event as _event

#: Printed (stderr) when a process starts compiling wrapsim's kernels.
NOTICE = ("wrapsim: compiling numba kernels (once per install or source change, up to a minute; "
          "cached in {where})")

_state: dict[str, Any] = {"location": None, "noticed": False, "dispatchers": set(), "writable": {}}


def _writable(path: str) -> bool:
    """True when ``path`` exists or can be made, and a file can be written in it (numba's own test)."""
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except OSError:
        return False


def user_cache_dir() -> str:
    """``$XDG_CACHE_HOME/wrapsim/numba``, or ``~/.cache/wrapsim/numba``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "wrapsim", "numba")


def _fallback_dirs() -> list[str]:
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    try:
        tmp = tempfile.gettempdir()  # the first writable of TMPDIR, /tmp, /var/tmp, ..., the working folder
    except (FileNotFoundError, OSError):
        return [user_cache_dir()]
    return [user_cache_dir(), os.path.join(tmp, f"wrapsim-numba-{uid}")]


def _choose_location(source_file: str) -> str | None:
    """Where the kernel of ``source_file`` is cached (module docstring); None: no disk cache."""
    if _numba_config.CACHE_DIR:
        return str(_numba_config.CACHE_DIR)
    in_tree = os.path.join(os.path.dirname(os.path.abspath(source_file)), "__pycache__")
    known = _state["writable"]
    if in_tree not in known:  # one test per folder, not per kernel
        known[in_tree] = _writable(in_tree)
    if known[in_tree]:
        return in_tree
    for candidate in _fallback_dirs():
        if _writable(candidate):
            os.environ["NUMBA_CACHE_DIR"] = candidate
            _numba_config.reload_config()
            return candidate
    return None


def cache_location() -> str | None:
    """The folder the last decorated kernel is cached in (None: compiled in memory only)."""
    return _state["location"]


class _CompileNotice(_event.Listener):
    """Prints :data:`NOTICE` once, when the first wrapsim kernel starts compiling."""

    def on_start(self, event: Any) -> None:
        data = event.data or {}
        if not _state["noticed"] and data.get("dispatcher") in _state["dispatchers"]:
            _state["noticed"] = True
            print(NOTICE.format(where=_state["location"] or "memory only: no writable cache folder"),
                  file=sys.stderr, flush=True)

    def on_end(self, event: Any) -> None:
        pass


_event.register("numba:compile", _CompileNotice())


def kernel(func: Callable | None = None, **options: Any) -> Callable:
    """Compile ``func`` with numba (``@kernel`` or ``@kernel(**numba_options)``), cached on disk.

    Parameters
    ----------
    func : callable
        A function of arrays and scalars that numba's nopython mode accepts.
    **options
        Extra ``numba.njit`` options (e.g. ``inline="always"``); ``cache``
        and ``error_model`` are set here.

    Returns
    -------
    numba dispatcher
        Callable like ``func``; ``.py_func`` is the original.
    """
    if func is None:
        return lambda f: kernel(f, **options)
    location = _choose_location(func.__code__.co_filename)
    _state["location"] = location
    dispatcher = numba.njit(cache=location is not None, error_model="numpy", **options)(func)
    _state["dispatchers"].add(dispatcher)
    if location is not None:
        _stamp_with_every_kernel_module(dispatcher, func.__code__.co_filename)
    return dispatcher


_PACKAGE = Path(__file__).resolve().parent


def kernel_sources_stamp() -> str:
    """A hash of the contents of every wrapsim module that defines kernels (computed once)."""
    stamp = _state.get("sources_stamp")
    if stamp is None:
        digest = hashlib.sha256()
        for path in sorted(_PACKAGE.rglob("*.py")):
            text = path.read_bytes()
            if b"@kernel" in text:
                digest.update(str(path.relative_to(_PACKAGE)).encode())
                digest.update(text)
        stamp = _state["sources_stamp"] = digest.hexdigest()
    return stamp


def _stamp_with_every_kernel_module(dispatcher: Any, source_file: str) -> None:
    """Make the kernel's cache entry depend on every kernel module of wrapsim (module docstring)."""
    try:
        inside = Path(source_file).resolve().is_relative_to(_PACKAGE)
    except OSError:
        return
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if not inside or cache_file is None or not hasattr(cache_file, "_source_stamp"):
        return
    cache_file._source_stamp = (cache_file._source_stamp, kernel_sources_stamp())


def frozen(a: Any, dtype) -> np.ndarray:
    """A read-only C-contiguous view (or copy) of ``a`` as ``dtype``: every array handed to a
    kernel has this one type, so each kernel compiles one signature."""
    out = np.ascontiguousarray(a, dtype=dtype).view()
    out.setflags(write=False)
    return out


def clear_cache(folders: list[str | os.PathLike] | None = None) -> int:
    """Delete compiled kernels (``*.nbi``, ``*.nbc``) under ``folders``: by default the package's
    ``__pycache__`` folders and wrapsim's fallback folders (not a user's ``NUMBA_CACHE_DIR``).

    Returns
    -------
    int
        How many files were removed.
    """
    if folders is None:
        folders = [*Path(__file__).resolve().parent.rglob("__pycache__"), *_fallback_dirs()]
    removed = 0
    for folder in map(Path, folders):
        if folder.is_dir():
            for f in list(folder.rglob("*.nbi")) + list(folder.rglob("*.nbc")):
                try:
                    f.unlink()
                    removed += 1
                except OSError:
                    pass
    return removed


if __name__ == "__main__":  # python -m wrapsim.compiled --clear
    if sys.argv[1:] == ["--clear"]:
        print(f"removed {clear_cache()} cached kernel files")
    else:
        print("usage: python -m wrapsim.compiled --clear", file=sys.stderr)
        sys.exit(2)
