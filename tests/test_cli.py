"""The command line: help on every subcommand, the study, analyze, replay, and clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from wrapsim.analysis.continuity import log_continuity
from wrapsim.cli import main
from wrapsim.logs import read_log, validate_log


@pytest.mark.parametrize("command", [[], ["study"], ["analyze"], ["replay"], ["demo"]])
def test_help_everywhere(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([*command, "--help"])
    assert info.value.code == 0
    assert "usage: wrapsim" in capsys.readouterr().out


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    proc = subprocess.run(
        [sys.executable, "-m", "wrapsim.cli", "study", "--surface", "sphere-642", "--motions", "normal", "bitangent",
         "--steps", "12", "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    return out, proc.stdout


def test_study_writes_logs_table_and_figure(study):
    out, stdout = study
    logs = sorted(out.glob("*.mcap"))
    assert len(logs) == 4  # two motions x (paper, wrapsim)
    assert all(validate_log(p).ok for p in logs)
    assert len(list(out.glob("study-sphere-642-*.png"))) == 1
    lines = stdout.splitlines()
    assert lines[0].startswith("motion") and sum(line.startswith(("normal", "bitangent")) for line in lines) == 4
    # The printed figures are the logs' own continuity figures.
    row = next(line for line in lines if line.startswith("normal") and "wrapsim" in line)
    fig = log_continuity(read_log(next(p for p in logs if "normal" in p.name and
                                       read_log(p).metadata["solver"].get("length_interpolation") == "hermite")))
    assert f"{100 * fig.fd_vs_scholz_max_rel:6.2f}" in row


def test_analyze_json_matches_the_library(study, capsys):
    out, _ = study
    logs = sorted(str(p) for p in out.glob("*.mcap"))
    assert main(["analyze", *logs, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == set(logs)
    for path, figures in data.items():
        expected = log_continuity(read_log(path)).as_dict()
        assert figures == pytest.approx(expected)
        assert figures["steps"] == 12 and figures["speed"] == pytest.approx(0.5)


def test_analyze_writes_a_figure(study, tmp_path, capsys):
    out, _ = study
    png = tmp_path / "fig.png"
    assert main(["analyze", str(next(out.glob("*.mcap"))), "--png", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_replay_is_exact(study, capsys):
    out, _ = study
    for path in sorted(out.glob("*.mcap"))[:2]:
        assert main(["replay", str(path)]) == 0
        assert "lengths identical" in capsys.readouterr().out


def test_errors_are_messages_not_tracebacks(tmp_path, capsys):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"garbage" * 10)
    assert main(["analyze", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wrapsim analyze: error:") and "bad.mcap" in err and "Traceback" not in err
    assert main(["replay", str(tmp_path / "missing.mcap")]) == 2
    assert "wrapsim replay: error:" in capsys.readouterr().err
    assert main(["study", "--surface", "no-such-mesh", "--out", str(tmp_path)]) == 2
    assert "neither a file nor a built-in surface" in capsys.readouterr().err


def test_replay_refuses_another_surface(study, capsys):
    out, _ = study
    path = str(next(out.glob("*.mcap")))
    assert main(["replay", path, "--surface", "sphere-162"]) == 2
    assert "content hash" in capsys.readouterr().err


def test_demo(capsys):
    assert main(["demo", "--surface", "sphere-162"]) == 0
    assert "all finite: True" in capsys.readouterr().out
