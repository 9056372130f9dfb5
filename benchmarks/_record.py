"""Write a benchmark's figures into its own section of docs/results.md.

Each benchmark owns the text between ``<!-- begin NAME -->`` and
``<!-- end NAME -->``; running it replaces that section (appending it the
first time) and leaves every other section as it was.
"""

from __future__ import annotations

import datetime
import os
import platform
import re
import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results.md"


def machine() -> str:
    """One line describing where the figures were measured."""
    return (
        f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"{datetime.date.today().isoformat()}"
    )


def record(name: str, body: str, command: str | None = None) -> None:
    """Replace the section ``name`` of docs/results.md with ``body``.

    Parameters
    ----------
    name : str
        Section key, usually the benchmark's file stem.
    body : str
        Markdown, starting with a ``## `` heading.
    command : str, optional
        The command that made the figures; defaults to this process's command line.
    """
    command = command or "python " + " ".join([os.path.relpath(sys.argv[0], RESULTS.parents[1]), *sys.argv[1:]])
    section = (
        f"<!-- begin {name} -->\n{body.rstrip()}\n\nMade by `{command}` on {machine()}.\n<!-- end {name} -->"
    )
    text = RESULTS.read_text() if RESULTS.exists() else "# Measured results\n\nEvery figure below was written by the benchmark named under it.\n"
    pattern = re.compile(rf"<!-- begin {re.escape(name)} -->.*?<!-- end {re.escape(name)} -->", re.S)
    text = pattern.sub(lambda _: section, text) if pattern.search(text) else text.rstrip() + "\n\n" + section + "\n"
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text)
    print(body)


def library_commit() -> str:
    """The repository commit the figures were measured at, marked when wrapsim/ has local changes."""
    import subprocess

    root = RESULTS.parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "wrapsim"], cwd=root, capture_output=True,
                               text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "an unknown commit"
    return f"commit {head}" + (" with local changes in wrapsim/" if dirty else "")
