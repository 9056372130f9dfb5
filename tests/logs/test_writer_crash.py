"""A writer killed with SIGKILL leaves a file whose flushed part reads back exactly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from log_helpers import steps

from wrapsim.errors import LogError
from wrapsim.logs import read_log, validate_log

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL (POSIX)")

CHILD = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, sys.argv[1])
    from log_helpers import METADATA, steps
    from wrapsim import Sphere
    from wrapsim.logs import LogWriter

    path, flush_every, n_flushed, n_pending = sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
    log = LogWriter(path, METADATA, flush_every=None if flush_every == "none" else int(flush_every),
                    obstacles=[Sphere(0.5)])
    for k, (state, vo, vi, P) in enumerate(steps(11, n_flushed + n_pending)):
        log.write_step(state, v_origin=vo, v_insertion=vi, path_points=P)
        if k == n_flushed - 1:
            log.flush()
    print("ready", flush=True)
    time.sleep(120)
""")


def run_and_kill(path: Path, flush_every: str, n_flushed: int, n_pending: int) -> None:
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(Path(__file__).parent), str(path), flush_every, str(n_flushed),
         str(n_pending)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = child.stdout.readline()
        assert line == "ready\n", (line, child.stderr.read() if child.poll() is not None else "")
        os.kill(child.pid, signal.SIGKILL)
        assert child.wait(timeout=30) == -signal.SIGKILL
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        child.stdout.close()
        child.stderr.close()


@pytest.mark.parametrize("flush_every, n_flushed, n_pending", [("none", 20, 7), ("1", 25, 0), ("4", 20, 3)])
def test_flushed_steps_survive_a_kill(tmp_path, flush_every, n_flushed, n_pending):
    path = tmp_path / "killed.mcap"
    run_and_kill(path, flush_every, n_flushed, n_pending)
    log = read_log(path)
    assert not log.complete
    assert "without a footer" in log.problem
    # flush_every=4 writes 20 + 3 steps: 20 are flushed by write_step or explicitly, the last 3 die with the process
    assert len(log) == n_flushed
    expected = list(steps(11, n_flushed))
    for field in ("length", "length_rate_scholz", "residual"):
        assert log.state[field].tolist() == [s[field] for s, *_ in expected]
    np.testing.assert_array_equal(log.state["origin"], np.array([s["origin"] for s, *_ in expected]))
    np.testing.assert_array_equal(log.actions["v_origin"], np.array([vo for _, vo, _, _ in expected]))
    assert log.counts["/wrap/scene"] == n_flushed and log.counts["/wrap/obstacles"] == 1
    report = validate_log(path)
    assert report.codes == {"truncated"}, str(report)
    assert not report.complete and report.counts["/wrap/state"] == n_flushed


def test_a_log_killed_before_its_first_step_says_what_is_missing(tmp_path):
    path = tmp_path / "killed.mcap"
    run_and_kill(path, "1", 0, 0)
    assert path.stat().st_size > 0  # header, metadata, schemas and channels were flushed by the constructor
    with pytest.raises(LogError, match=r"at least one /wrap/state message .*got none .*cut before its first step"):
        read_log(path)
    report = validate_log(path)
    assert report.codes == {"truncated"} and report.counts["/wrap/state"] == 0
