"""The README's "Use" snippets run as pasted, each in a fresh interpreter in an empty folder."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _use_snippets() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Use\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_use_section_has_snippets():
    assert len(_use_snippets()) >= 3


@pytest.mark.parametrize("index", range(len(_use_snippets())))
def test_use_snippet_runs_as_pasted(index, tmp_path):
    code = _use_snippets()[index]
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "OPENBLAS_NUM_THREADS": "1",
           "HOME": str(tmp_path), "WRAPSIM_CACHE_DIR": os.environ["WRAPSIM_CACHE_DIR"]}  # the session's tmp cache
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip(), "every snippet prints what it shows"
    if 'log_dir="logs"' in code:
        assert len(list((tmp_path / "logs").glob("*.mcap"))) == 1
