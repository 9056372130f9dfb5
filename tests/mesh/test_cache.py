"""The disk cache of distance matrices: reuse across processes, corrupt files rebuilt, concurrent
writers, turned off, unwritable, and the one-line notice of a slow build."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import wrapsim
from wrapsim import defaults
from wrapsim.mesh import cache
from wrapsim.mesh.tables import matrix_key

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("WRAPSIM_CACHE_DIR", str(d))
    monkeypatch.delenv("WRAPSIM_CACHE", raising=False)
    return d


def run(code: str, env_dir: Path) -> dict:
    env = dict(os.environ, WRAPSIM_CACHE_DIR=str(env_dir), PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


LOAD = """
    import json, numpy as np, wrapsim
    from wrapsim.mesh import cache
    s = wrapsim.load_surface("sphere-642")
    D = s.distance_matrix()
    print(json.dumps(dict(cache.stats, heat_built="heat" in s.__dict__, row=D[7].tolist())))
"""


def test_second_process_reads_the_cache_instead_of_rebuilding(cache_dir):
    first = run(LOAD, cache_dir)
    assert first["misses"] == 1 and first["writes"] == 1 and first["heat_built"]
    files = list(cache_dir.glob("*" + cache.SUFFIX))
    assert len(files) == 1 and files[0].stat().st_size > 4 * 642**2
    second = run(LOAD, cache_dir)
    assert second["hits"] == 1 and second["writes"] == 0 and second["misses"] == 0
    assert not second["heat_built"]  # the matrix came from disk: no heat solver was even factored
    assert second["row"] == first["row"]
    # ... and it is the heat method's distance, not just the same bytes.
    s = wrapsim.load_surface("sphere-642")
    np.testing.assert_allclose(second["row"], s.heat.distance(s.heat.vertex_source(7)), rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "empty", "header"])
def test_corrupt_file_is_rebuilt(cache_dir, damage):
    s = wrapsim.load_surface("sphere-162")
    D = s.distance_matrix()
    path = cache.path_of(matrix_key(s.content_hash, s.heat_time_factor))
    raw = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(raw[:-100])
    elif damage == "flip":
        path.write_bytes(raw[:-1] + bytes([raw[-1] ^ 1]))
    elif damage == "garbage":
        path.write_bytes(b"not a cache file at all")
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        path.write_bytes(cache.MAGIC + (5).to_bytes(8, "little") + b"{bad}" + raw[-1000:])
    before = dict(cache.stats)
    again = wrapsim.Surface(s.vertices, s.faces).distance_matrix()
    assert cache.stats["corrupt"] == before["corrupt"] + 1 and cache.stats["writes"] == before["writes"] + 1
    np.testing.assert_array_equal(again, D)
    np.testing.assert_array_equal(cache.load(matrix_key(s.content_hash, s.heat_time_factor)), D)  # valid again


WRITER = """
    import json, numpy as np
    from wrapsim.mesh import cache
    a = np.arange(1_000_000, dtype=np.float32).reshape(1000, 1000) * {seed}
    bad = 0
    for _ in range(25):
        assert cache.store("shared", a)
        got = cache.load("shared")
        bad += got is None or got.shape != (1000, 1000)
    print(json.dumps(dict(cache.stats, bad=bad)))
"""


def test_two_concurrent_writers_never_leave_a_corrupt_file(cache_dir):
    env = dict(os.environ, WRAPSIM_CACHE_DIR=str(cache_dir), PYTHONPATH=str(ROOT))
    procs = [subprocess.Popen([sys.executable, "-c", textwrap.dedent(WRITER.format(seed=k))], env=env, cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k in (1, 2)]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        results.append(json.loads(out.strip().splitlines()[-1]))
    # Every read in either process saw a whole file written by one of them.
    assert all(r["bad"] == 0 and r["corrupt"] == 0 and r["writes"] == 25 for r in results)
    final = cache.load("shared")
    base = np.arange(1_000_000, dtype=np.float32).reshape(1000, 1000)
    assert any(np.array_equal(final, base * k) for k in (1, 2))
    assert [p.name for p in cache_dir.iterdir()] == ["shared" + cache.SUFFIX]  # no temporary files left


def test_cache_off(cache_dir, monkeypatch):
    monkeypatch.setenv("WRAPSIM_CACHE", "off")
    assert cache.cache_dir() is None and cache.path_of("x") is None
    assert not cache.store("x", np.zeros(3)) and cache.load("x") is None
    wrapsim.load_surface("sphere-162").distance_matrix()
    assert not cache_dir.exists()


def test_default_location_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("WRAPSIM_CACHE_DIR", raising=False)
    monkeypatch.delenv("WRAPSIM_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache.cache_dir() == tmp_path / "wrapsim"


def test_unwritable_cache_never_raises(tmp_path, monkeypatch, caplog):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("WRAPSIM_CACHE_DIR", str(blocker / "cache"))
    before = cache.stats["write_errors"]
    D = wrapsim.load_surface("sphere-162").distance_matrix()
    assert D.shape == (162, 162) and cache.stats["write_errors"] == before + 1
    assert "the result is not cached" in caplog.text


def test_different_settings_do_not_share_a_file(cache_dir):
    a = wrapsim.load_surface("sphere-162")
    b = wrapsim.load_surface("sphere-162", heat_time_factor=1.0)
    assert matrix_key(a.content_hash, 2.0) != matrix_key(a.content_hash, 1.0)
    assert not np.array_equal(a.distance_matrix(), b.distance_matrix())
    assert len(list(cache_dir.glob("*" + cache.SUFFIX))) == 2


def test_slow_build_says_so_on_one_line(cache_dir, monkeypatch, capsys):
    monkeypatch.setattr(defaults, "BUILD_NOTICE_SECONDS", 0.0)  # read at call time: every build is "slow"
    monkeypatch.setattr(defaults, "DISTANCE_BATCH_BYTES", 8 * 3 * 320 * 40)  # 40 rows per batch: several batches
    wrapsim.load_surface("sphere-162").distance_matrix()
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("wrapsim: building the 162 x 162 distance table of 'sphere-162'")
    assert str(cache_dir) in err[0]
    wrapsim.load_surface("sphere-162").distance_matrix()  # from the cache: nothing to say
    assert capsys.readouterr().err == ""


def test_matrix_of_a_rows_mode_surface_comes_from_the_cache_without_a_heat_solver(cache_dir):
    s = wrapsim.load_surface("sphere-642", distance_mode="rows")
    D = s.distance_matrix()
    again = wrapsim.load_surface("sphere-642", distance_mode="rows")
    np.testing.assert_array_equal(again.distance_matrix(), D)
    assert "heat" not in again.__dict__ and again.distance_table.mode == "matrix"
