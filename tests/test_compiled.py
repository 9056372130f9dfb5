"""wrapsim.compiled: numba's disk cache, its fallback for read-only installs, the first-compile notice.

Each case runs in a subprocess (numba's cache location is decided when a
kernel is decorated, i.e. at import) on a read-only copy in tmp_path.  Root
writes through permission bits, so as root the subprocess runs in its own
user and mount namespace (``unshare -rm``) where the read-only folders are
read-only bind mounts, as on a read-only file system.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from wrapsim import compiled

ROOT = Path(__file__).resolve().parents[1]
AS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0

TINY = '''
from wrapsim.compiled import kernel, cache_location

@kernel
def twice(x):
    return 2.0 * x
'''

RUN_TINY = '''
import sys
sys.path.insert(0, sys.argv[1])
import tiny
print(tiny.twice(21.0), tiny.cache_location())
'''

RUN_PACKAGE = '''
from wrapsim.analytic import Sphere, sphere_wrap, wrap_shape
from wrapsim.compiled import cache_location
r = wrap_shape(Sphere(1.0), (-2.0, 0.5, 0.1), (2.0, 0.3, -0.1), hint=(0.0, 1.0, 0.0))
ref = sphere_wrap((0.0, 0.0, 0.0), 1.0, (-2.0, 0.5, 0.1), (2.0, 0.3, -0.1), hint=(0.0, 1.0, 0.0))
print(repr(r.length), repr(ref.length), cache_location())
'''


def _writable_dir(path: Path) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    return path


def _read_only_tree(path: Path) -> None:
    """Permission bits for a non-root user (a root run also bind-mounts ``path`` read-only)."""
    for p in [path, *path.rglob("*")]:
        os.chmod(p, 0o555 if p.is_dir() else 0o444)


def _run(code: str, env: dict, *args: str, cwd: Path, read_only: tuple[Path, ...] = ()) -> subprocess.CompletedProcess:
    base = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_") and k != "XDG_CACHE_HOME"}
    base.update(env)
    cmd = [sys.executable, "-c", code, *args]
    if AS_ROOT:
        if shutil.which("unshare") is None:
            pytest.skip("running as root without unshare: cannot make a folder read-only for this user")
        mounts = "".join(f"mount --bind -o ro {shlex.quote(str(p))} {shlex.quote(str(p))} && " for p in read_only)
        cmd = ["unshare", "-rm", "sh", "-c", mounts + 'exec "$@"', "sh", *cmd]
    return subprocess.run(cmd, env=base, cwd=cwd, capture_output=True, text=True, timeout=600)


@pytest.fixture
def read_only_tiny(tmp_path):
    """A read-only module with one kernel, and writable home/tmp folders for nobody."""
    mod = tmp_path / "ro"
    mod.mkdir()
    (mod / "tiny.py").write_text(TINY)
    _read_only_tree(mod)
    return tmp_path, mod


def test_read_only_module_falls_back_to_the_user_cache_and_loads_it_again(read_only_tiny):
    tmp, mod = read_only_tiny
    home = _writable_dir(tmp / "home")
    env = {"PYTHONPATH": str(ROOT), "HOME": str(home), "TMPDIR": str(_writable_dir(tmp / "tmp"))}
    first = _run(RUN_TINY, env, str(mod), cwd=tmp, read_only=(mod,))
    assert first.returncode == 0, first.stderr
    value, where = first.stdout.split()
    assert float(value) == 42.0
    assert where == str(home / ".cache" / "wrapsim" / "numba")
    assert first.stderr.count("wrapsim: compiling numba kernels") == 1, first.stderr
    assert list((home / ".cache" / "wrapsim" / "numba").rglob("*.nbi")), "nothing cached"
    assert not (mod / "__pycache__").exists()
    again = _run(RUN_TINY, env, str(mod), cwd=tmp, read_only=(mod,))
    assert again.returncode == 0, again.stderr
    assert again.stdout == first.stdout
    assert "compiling" not in again.stderr  # loaded from the cache: no notice


def test_unwritable_home_falls_back_to_tmp_then_to_no_cache(read_only_tiny):
    tmp, mod = read_only_tiny
    home = tmp / "home_ro"  # no .cache in it, and read-only
    home.mkdir()
    _read_only_tree(home)
    scratch = _writable_dir(tmp / "tmp")
    env = {"PYTHONPATH": str(ROOT), "HOME": str(home), "TMPDIR": str(scratch)}
    run = _run(RUN_TINY, env, str(mod), cwd=tmp, read_only=(mod, home))
    assert run.returncode == 0, run.stderr
    value, where = run.stdout.split()
    assert float(value) == 42.0 and Path(where).parent == scratch and Path(where).name.startswith("wrapsim-numba-")
    if not AS_ROOT:
        return  # making every temporary folder read-only needs the mount namespace
    # nothing writable at all (tempfile would fall back to /tmp, /var/tmp and the working folder):
    # compiled in memory, still correct
    everything = tuple(Path(p) for p in ("/tmp", "/var/tmp", "/usr/tmp") if Path(p).is_dir())
    run = _run(RUN_TINY, env, str(mod), cwd=tmp, read_only=(mod, home, scratch, *everything))
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["42.0", "None"]
    assert "memory only" in run.stderr


def test_user_choice_of_numba_cache_dir_is_kept(read_only_tiny):
    tmp, mod = read_only_tiny
    mine = _writable_dir(tmp / "mine")
    env = {"PYTHONPATH": str(ROOT), "HOME": str(_writable_dir(tmp / "home")), "NUMBA_CACHE_DIR": str(mine)}
    run = _run(RUN_TINY, env, str(mod), cwd=tmp, read_only=(mod,))
    assert run.returncode == 0, run.stderr
    assert run.stdout.split()[1] == str(mine) and list(mine.rglob("*.nbi"))


def test_read_only_install_of_the_package_solves(tmp_path):
    """The whole package, read-only: compiles into the user cache, then loads from it; the answers
    match the closed form."""
    install = tmp_path / "install"
    install.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "wrapsim", install / "wrapsim", ignore=ignore)
    shutil.copytree(ROOT / "envs", install / "envs", ignore=ignore)
    _read_only_tree(install)
    home = _writable_dir(tmp_path / "home")
    env = {"PYTHONPATH": str(install), "HOME": str(home), "TMPDIR": str(_writable_dir(tmp_path / "tmp"))}
    first = _run(RUN_PACKAGE, env, cwd=tmp_path, read_only=(install,))
    assert first.returncode == 0, first.stderr
    length, reference, where = first.stdout.split()
    assert abs(float(length) - float(reference)) < 1e-12
    assert where == str(home / ".cache" / "wrapsim" / "numba")
    assert first.stderr.count("wrapsim: compiling numba kernels") == 1
    assert not list(install.rglob("*.nbi"))
    again = _run(RUN_PACKAGE, env, cwd=tmp_path, read_only=(install,))
    assert again.returncode == 0, again.stderr
    assert again.stdout == first.stdout and "compiling" not in again.stderr


def test_clear_cache_removes_only_kernel_files(tmp_path):
    pkg = tmp_path / "pkg" / "__pycache__"
    pkg.mkdir(parents=True)
    for name in ("a.nbi", "a.1.nbc", "keep.pyc"):
        (pkg / name).write_text("x")
    assert compiled.clear_cache([tmp_path / "pkg"]) == 2
    assert [p.name for p in pkg.iterdir()] == ["keep.pyc"]


CALLER = '''
from wrapsim.compiled import kernel
from callee import base

@kernel
def caller(x):
    return base(x) + 1.0
'''

CALLEE = '''
from wrapsim.compiled import kernel

@kernel
def base(x):
    return {value} * x
'''

RUN_CALLER = '''
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import wrapsim.compiled as compiled
compiled._PACKAGE = Path(sys.argv[1])  # these two modules play wrapsim's kernel modules
compiled._state["sources_stamp"] = None  # (importing wrapsim stamped its own kernels already)
import caller
print(caller.caller(10.0))
'''


def test_editing_a_called_kernel_recompiles_its_callers(tmp_path):
    """numba alone would keep the cached caller with the old callee inlined (its own file did not
    change); the stamp over every kernel module recompiles it."""
    pkg = _writable_dir(tmp_path / "pkg")
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "callee.py").write_text(CALLEE.format(value=2.0))
    env = {"NUMBA_CACHE_DIR": str(_writable_dir(tmp_path / "cache"))}
    first = subprocess.run([sys.executable, "-c", RUN_CALLER, str(pkg)], env={**os.environ, **env}, cwd=ROOT,
                           capture_output=True, text=True, timeout=600)
    assert first.stdout.split() == ["21.0"], first.stderr
    (pkg / "callee.py").write_text(CALLEE.format(value=3.0))
    again = subprocess.run([sys.executable, "-c", RUN_CALLER, str(pkg)], env={**os.environ, **env}, cwd=ROOT,
                           capture_output=True, text=True, timeout=600)
    assert again.stdout.split() == ["31.0"], again.stderr
    assert any(tmp_path.joinpath("cache").rglob("*.nbi"))  # it was cached, not compiled in memory
