"""A cache folder or home that cannot be written never stops a run: the kernels cache into a
private temporary folder (or compile in memory), with one warning saying so.

The fast tests call :func:`flexarm_env._numba_cache.locate` on a mapping of their own, which it
only reads (this process's ``NUMBA_CACHE_DIR``, numba config and cache folder are never touched,
so the session's warm cache stays in use); the slow one imports and steps FlexArm-v0 in a fresh
interpreter.
"""

from __future__ import annotations

import os
import pathlib
import stat
import subprocess
import sys
import tempfile
import warnings

import pytest

import flexarm_env
from flexarm_env import _jit, _numba_cache
from flexarm_env.errors import CacheNotWritableWarning

ROOT = hasattr(os, "geteuid") and os.geteuid() == 0
FOLDER_NAME = f"numba-{_numba_cache.source_hash(pathlib.Path(flexarm_env.__file__).parent)}"


def unwritable(tmp_path: pathlib.Path, name: str) -> pathlib.Path:
    """A path where nothing can be created: under a read-only folder (chmod 0o555), or, as root
    (whom chmod does not stop), under a regular file."""
    if ROOT:
        blocker = tmp_path / f"{name}.file"
        blocker.write_text("a file, not a folder")
        return blocker / name
    folder = tmp_path / f"{name}.readonly"
    folder.mkdir()
    folder.chmod(0o555)
    return folder / name


@pytest.fixture
def temporary(tmp_path, monkeypatch) -> pathlib.Path:
    """tempfile's folder for this test (tempfile.tempdir, restored after it)."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def configure(env: dict):
    """(folder, [warning messages]) of locate on ``env``, every warning recorded; ``env`` is only read."""
    given = dict(env)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        folder = _numba_cache.locate(env)
    assert all(w.category is CacheNotWritableWarning for w in caught), [str(w.message) for w in caught]
    assert env == given  # nothing set (NUMBA_CACHE_DIR above all)
    return folder, [str(w.message) for w in caught]


@pytest.fixture
def untouched():
    """The process's cache settings: the same after the test as before it."""
    from numba.core import config

    def settings():
        state = _numba_cache._State
        return os.environ.get("NUMBA_CACHE_DIR"), config.CACHE_DIR, state.resolved, state.folder, state.in_memory

    before = settings()
    yield
    assert settings() == before


def test_an_unwritable_home_falls_back_to_a_private_temporary_folder(tmp_path, temporary, untouched):
    env = {"HOME": str(unwritable(tmp_path, "home")), "XDG_CACHE_HOME": str(unwritable(tmp_path, "xdg"))}
    folder, said = configure(env)
    assert folder == temporary / f"flexarm-{os.getuid()}" / FOLDER_NAME and folder.is_dir()
    assert len(said) == 1
    assert "not writable" in said[0] and env["XDG_CACHE_HOME"] in said[0] and str(folder) in said[0]
    assert "\n" not in said[0]
    mode = stat.S_IMODE(folder.parent.stat().st_mode)
    assert mode == 0o700, oct(mode)  # no other user can plant an entry
    (folder / "entry.nbi").write_bytes(b"kept")
    again, said_again = configure(env)  # the next process
    assert again == folder and (folder / "entry.nbi").read_bytes() == b"kept" and len(said_again) == 1


def test_the_temporary_folders_of_older_sources_are_pruned(tmp_path, temporary, untouched):
    import time

    base = temporary / f"flexarm-{os.getuid()}"
    base.mkdir(mode=0o700)
    old = time.time() - 2 * _numba_cache.MIN_AGE
    stale = []
    for i in range(_numba_cache.KEEP_FOLDERS + 2):
        folder = base / f"numba-{i:016x}"
        folder.mkdir()
        os.utime(folder, (old - i, old - i))
        stale.append(folder)
    folder, said = configure({"XDG_CACHE_HOME": str(unwritable(tmp_path, "xdg"))})
    assert folder.parent == base and len(said) == 1
    assert sorted(p.name for p in base.iterdir()) == sorted([folder.name] + [p.name for p in stale[:-2]])


def test_home_alone_unwritable_is_the_same(tmp_path, temporary, untouched):
    env = {"HOME": str(unwritable(tmp_path, "home"))}
    folder, said = configure(env)
    assert folder.parent.parent == temporary and len(said) == 1
    assert str(pathlib.Path(env["HOME"]) / ".cache" / "flexarm" / FOLDER_NAME) in said[0]


def test_a_shared_temporary_folder_not_private_to_the_user_is_not_used(tmp_path, temporary, untouched):
    shared = temporary / f"flexarm-{os.getuid()}"
    shared.mkdir()
    shared.chmod(0o777)  # anyone could write entries there: a fresh folder of this process instead
    folder, said = configure({"XDG_CACHE_HOME": str(unwritable(tmp_path, "xdg"))})
    assert folder.parent == temporary and folder.name.startswith(f"flexarm-{FOLDER_NAME}-")
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    assert len(said) == 1 and str(folder) in said[0]


def test_an_unwritable_numba_cache_dir_is_replaced_too(tmp_path, temporary, untouched):
    given = str(unwritable(tmp_path, "numba"))
    env = {"NUMBA_CACHE_DIR": given}
    folder, said = configure(env)
    assert folder.parent.parent == temporary and env == {"NUMBA_CACHE_DIR": given}
    assert len(said) == 1 and f"NUMBA_CACHE_DIR {given!r} is not writable" in said[0]


def test_nothing_writable_compiles_in_memory(tmp_path, monkeypatch, untouched):
    monkeypatch.setattr(tempfile, "tempdir", str(unwritable(tmp_path, "tmp")))
    env = {"HOME": str(unwritable(tmp_path, "home"))}
    folder, said = configure(env)
    assert folder is None and "NUMBA_CACHE_DIR" not in env
    assert len(said) == 1 and "not writable" in said[0] and "in memory" in said[0]


def test_writable_folders_are_used_silently(tmp_path, temporary, untouched):
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    folder, said = configure(env)
    assert folder == tmp_path / "xdg" / "flexarm" / FOLDER_NAME and said == []
    mine = {"NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    folder, said = configure(mine)
    assert folder == tmp_path / "mine" and said == []
    assert list(temporary.iterdir()) == []


def test_in_memory_kernels_compile_without_a_cache(monkeypatch):
    from numba.core.caching import NullCache

    monkeypatch.setattr(_numba_cache._State, "in_memory", True)
    monkeypatch.setattr(_jit, "KERNELS", [])

    @_jit.cached_njit
    def twice(x):
        return 2 * x

    assert twice(3) == 6 and isinstance(twice._cache, NullCache) and _jit.KERNELS == [twice]
    assert _numba_cache.cache_folder() is None


def test_a_kernel_defined_before_nothing_turns_out_writable_compiles_without_a_cache(tmp_path, monkeypatch):
    """The folder is decided on the first compile: a kernel defined earlier has flexarm's cache,
    which then stores nothing (and says nothing: the warning said it)."""
    for name, value in (("resolved", False), ("folder", None), ("in_memory", False)):
        monkeypatch.setattr(_numba_cache._State, name, value)
    monkeypatch.setattr(_jit, "KERNELS", [])
    monkeypatch.setattr(_numba_cache, "locate", lambda environ=None: None)  # nothing writable
    monkeypatch.setattr(_jit._Notices, "compiling", False)

    @_jit.cached_njit
    def thrice(x):
        return 3 * x

    assert isinstance(thrice._cache, _jit.GuardedCache) and not _numba_cache.in_memory()
    assert thrice(3) == 9 and _numba_cache.in_memory() and _numba_cache.cache_folder() is None
    assert thrice.stats.cache_path is None and thrice._cache.entry_files() == []
    assert sum(thrice.stats.cache_misses.values()) == 1 and not _jit._Notices.compiling


CHILD = """
import gymnasium as gym
import numpy as np
import flexarm_env
env = gym.make("FlexArm-v0")
env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(np.ones(1, dtype=np.float32))
print("stepped", bool(np.isfinite(reward)), info["time"])
"""


@pytest.mark.slow
def test_flexarm_imports_and_steps_with_an_unwritable_home_and_cache(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(HOME=str(unwritable(tmp_path, "home")), XDG_CACHE_HOME=str(unwritable(tmp_path, "xdg")), TMPDIR=str(tmp))
    expected = tmp / f"flexarm-{os.getuid()}" / FOLDER_NAME

    def run():
        out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=600,
                             cwd=tmp_path)
        assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr
        assert "stepped True 0.005" in out.stdout
        said = [line for line in out.stderr.splitlines() if "Warning" in line]
        assert len(said) == 1 and "CacheNotWritableWarning" in said[0], out.stderr
        assert "not writable" in said[0] and env["XDG_CACHE_HOME"] in said[0] and str(expected) in said[0]
        return out

    first = run()
    assert "flexarm: compiling the simulator kernels" in first.stderr
    assert list(expected.rglob("*.nbi"))  # the kernels were cached there
    second = run()  # the next process loads them: no compile
    assert "compiling" not in second.stderr, second.stderr
