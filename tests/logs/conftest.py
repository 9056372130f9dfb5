"""The log tests' hypothesis cache lives in a temporary folder, not in the checkout (.hypothesis/).

Set when this file is imported, before the test modules (whose ``@given``
decorators already touch the cache) are collected.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile

from hypothesis.configuration import set_hypothesis_home_dir

_HOME = tempfile.mkdtemp(prefix="wrapsim-hypothesis-")
set_hypothesis_home_dir(_HOME)
atexit.register(shutil.rmtree, _HOME, True)
