"""episode_path: names that never collide, across calls and concurrent processes."""

from __future__ import annotations

import multiprocessing
import os
import re

import pytest

from wrapsim.errors import InputError, LogError
from wrapsim.logs import episode_path

NAME = re.compile(r"(?P<stem>.+)_\d{8}-\d{6}\.\d{6}Z_p(?P<pid>\d+)_\d{4}_[0-9a-f]{6}\.mcap")


def test_names_are_unique_reserved_and_sortable(tmp_path):
    paths = [episode_path(tmp_path / "logs", "tangent") for _ in range(300)]
    assert len(set(paths)) == 300
    assert all(p.exists() and p.stat().st_size == 0 for p in paths)
    match = NAME.fullmatch(paths[0].name)
    assert match and match["stem"] == "tangent" and int(match["pid"]) == os.getpid()
    assert sorted(p.name.split("_p")[0] for p in paths) == [p.name.split("_p")[0] for p in paths]


def test_a_taken_name_is_skipped_never_reused(tmp_path, monkeypatch):
    import wrapsim.logs.paths as paths

    first = episode_path(tmp_path, "x")
    first.write_bytes(b"someone's log")
    names = iter([first.name, first.name, "x_fresh.mcap"])
    monkeypatch.setattr(paths, "_candidate_name", lambda stem: next(names))
    second = episode_path(tmp_path, "x")
    assert second.name == "x_fresh.mcap"
    assert first.read_bytes() == b"someone's log"
    monkeypatch.setattr(paths, "_candidate_name", lambda stem: first.name)
    with pytest.raises(LogError, match="must find a fresh file name in .*; got 100 names taken"):
        episode_path(tmp_path, "x")


def _reserve_many(directory: str, n: int, queue) -> None:
    queue.put([str(episode_path(directory, "vec")) for _ in range(n)])


def test_concurrent_processes_never_collide(tmp_path):
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    workers = [ctx.Process(target=_reserve_many, args=(str(tmp_path), 100, queue)) for _ in range(4)]
    for w in workers:
        w.start()
    names = [name for _ in workers for name in queue.get(timeout=60)]
    for w in workers:
        w.join(timeout=60)
        assert w.exitcode == 0
    assert len(names) == len(set(names)) == 400
    assert len(list(tmp_path.iterdir())) == 400
    assert len({NAME.fullmatch(os.path.basename(n))["pid"] for n in names}) == 4


@pytest.mark.parametrize("stem", ["", "a/b", "../x", "with space", ".hidden", "-x", "é", None])
def test_bad_stems_are_refused(tmp_path, stem):
    with pytest.raises(InputError, match="stem must match"):
        episode_path(tmp_path, stem)


def test_a_log_dir_that_is_a_file_or_no_path_is_refused(tmp_path):
    afile = tmp_path / "notes.txt"
    afile.write_text("x")
    with pytest.raises(InputError, match=r"log_dir must be a folder; got .*notes.txt', which is a file"):
        episode_path(afile)
    with pytest.raises(InputError, match="log_dir must be a folder path"):
        episode_path(5)
    # the env says so when it is made, not at its first reset
    import wrapsim
    from wrapsim.envs.wrap_env import WrapEnv

    with pytest.raises(InputError, match="which is a file"):
        WrapEnv(wrapsim.Sphere(1.0), log_dir=afile)
    assert not any(p.suffix == ".mcap" for p in tmp_path.iterdir())


def test_a_log_dir_that_cannot_be_made_or_written_is_a_log_error(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("x")
    with pytest.raises(LogError, match="log_dir must be a folder wrapsim can create"):
        episode_path(tmp_path / "file" / "below")  # a parent is a file
    real_open = os.open

    def refuse(path, flags, mode=0o777):
        if str(path).startswith(str(tmp_path / "locked")):
            raise PermissionError(13, "Permission denied")
        return real_open(path, flags, mode)

    (tmp_path / "locked").mkdir()
    monkeypatch.setattr(os, "open", refuse)
    with pytest.raises(LogError, match=r"log_dir must be a folder wrapsim can write in; .*Permission denied"):
        episode_path(tmp_path / "locked")
