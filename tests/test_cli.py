"""The command line: help on every subcommand, the study, analyze, plot, replay, progress, and clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from wrapsim.analysis.continuity import log_continuity
from wrapsim.cli import Progress, main
from wrapsim.logs import read_log, validate_log


@pytest.mark.parametrize("command", [[], ["study"], ["analyze"], ["plot"], ["replay"], ["demo"]])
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


def test_replay_of_a_log_cut_before_its_first_step(study, tmp_path, capsys):
    out, _ = study
    data = next(out.glob("*.mcap")).read_bytes()
    # Keep the header, metadata, schemas and channels: everything before the first state message.
    first = data.index(b'{"t"')
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: first - 40])
    assert main(["replay", str(cut)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wrapsim replay: error:") and "Traceback" not in err
    assert "cut.mcap" in err and ("no step" in err or "before its first step" in err)
    assert main(["plot", str(cut), "--out", str(tmp_path / "p.png")]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_plot_writes_a_figure_titled_by_surface_motion_and_method(study, tmp_path, capsys):
    out, _ = study
    logs = sorted(str(p) for p in out.glob("*.mcap"))[:2]
    png = tmp_path / "plot.png"
    assert main(["plot", *logs, "--out", str(png)]) == 0
    assert str(png) in capsys.readouterr().out and png.stat().st_size > 10_000
    from wrapsim.analysis.figure import episode_figure, episode_title

    title = episode_title(read_log(logs[0]))
    assert title.startswith("sphere-642: ") and " motion, " in title
    assert ("paper (linear)" in title) or ("wrapsim (gradient-corrected)" in title)


def test_figure_titles_do_not_overlap_and_axes_have_no_offset(study):
    pytest.importorskip("matplotlib")
    from wrapsim.analysis.figure import episode_figure

    out, _ = study
    logs = [read_log(p) for p in sorted(out.glob("*.mcap"))]
    fig = episode_figure(logs)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [ax.title.get_window_extent(renderer) for ax in fig.axes[: len(logs)]]
    for a, b in zip(boxes, boxes[1:]):
        assert a.x1 <= b.x0, "titles overlap"
    for ax in fig.axes:
        assert ax.yaxis.get_offset_text().get_text() == ""
    import matplotlib.pyplot as plt

    plt.close(fig)


class _Stream:
    def __init__(self, tty):
        self.tty, self.text = tty, ""

    def isatty(self):
        return self.tty

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_progress_is_one_line_per_update_off_a_terminal():
    pipe = _Stream(False)
    progress = Progress("study", stream=pipe)
    for k in range(1, 101):
        progress(k, 100)
    lines = pipe.text.splitlines()
    assert "\r" not in pipe.text and len(lines) == 11  # the first update, then one line per tenth
    assert lines[-1].startswith("study: 100/100 (100%)")
    term = _Stream(True)
    progress = Progress("study", stream=term)
    for k in range(1, 4):
        progress(k, 3)
    assert term.text.count("\r") == 3 and term.text.endswith("\n") and term.text.count("\n") == 1
