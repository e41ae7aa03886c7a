"""The numba cache keeps a few folders: a new one removes the stale siblings, and nothing else (issue 9)."""

from __future__ import annotations

import os
import pathlib
import time

import pytest

import flexarm_env
from flexarm_env import _numba_cache
from flexarm_env.file_lock import exclusive_lock

DAY = 24 * 3600.0


def make_folder(base: pathlib.Path, index: int, age_days: float) -> pathlib.Path:
    """A fake cache folder ``numba-<16 hex>`` in numba's layout (a subfolder of entries), used ``age_days`` ago."""
    folder = base / f"numba-{index:016x}"
    sub = folder / "flexarm_env_simulation_abc"
    sub.mkdir(parents=True)
    (sub / "kernel-1.py311.nbi").write_bytes(b"index")
    stamp = time.time() - age_days * DAY
    for path in (sub, folder):
        os.utime(path, (stamp, stamp))
    return folder


@pytest.fixture
def cache(tmp_path) -> pathlib.Path:
    base = tmp_path / "flexarm"
    base.mkdir()
    return base


def test_only_the_oldest_beyond_the_newest_few_are_removed(cache):
    current = make_folder(cache, 99, age_days=30)  # the current folder, however old, stays
    folders = [make_folder(cache, i, age_days=2 + i) for i in range(8)]  # 0 is the most recent
    removed = _numba_cache.prune_stale(cache, current, keep=4)
    assert sorted(removed) == sorted(folders[4:])
    assert sorted(p.name for p in cache.iterdir()) == sorted(p.name for p in [current, *folders[:4]])


def test_a_recently_used_locked_or_foreign_folder_is_never_removed(cache):
    current = make_folder(cache, 99, age_days=0)
    recent = make_folder(cache, 1, age_days=0.5)  # used within a day: a process may run on it
    locked = make_folder(cache, 2, age_days=10)
    old = make_folder(cache, 3, age_days=10)
    foreign = [cache / "numba-notahash", cache / "numba-0123", cache / "other", cache / "numba-00000000000000aa.txt"]
    for path in foreign[:3]:
        path.mkdir()
    foreign[3].write_text("a file")
    stamp = time.time() - 10 * DAY
    for path in foreign:
        os.utime(path, (stamp, stamp))
    (cache / f"numba-{4:016x}").symlink_to(old)  # a link is not a folder of ours
    with exclusive_lock(locked / ".compile.lock"):  # a compile running into it
        for path in (locked, locked / ".compile.lock"):  # as old as the others: only the lock protects it
            os.utime(path, (stamp, stamp))
        removed = _numba_cache.prune_stale(cache, current, keep=0)
    assert removed == [old]
    assert current.is_dir() and recent.is_dir() and locked.is_dir() and all(p.exists() for p in foreign)
    assert not old.exists()
    assert not [p for p in cache.iterdir() if ".removing-" in p.name]  # renamed, then deleted
    assert _numba_cache.prune_stale(cache, current, keep=0) == [locked]  # the compile over, it goes


def test_a_folder_in_use_by_a_subfolder_write_or_its_lock_counts_as_recent(cache):
    current = make_folder(cache, 99, age_days=0)
    folder = make_folder(cache, 1, age_days=10)
    os.utime(folder / "flexarm_env_simulation_abc")  # numba wrote an entry just now
    locked_recently = make_folder(cache, 2, age_days=10)
    (locked_recently / ".compile.lock").write_text("123 host\n")  # a warm-up held it just now
    stamp = time.time() - 10 * DAY
    os.utime(locked_recently, (stamp, stamp))
    assert _numba_cache.prune_stale(cache, current, keep=0) == []


def test_errors_are_ignored(cache, monkeypatch):
    current = make_folder(cache, 99, age_days=0)
    for i in range(3):
        make_folder(cache, i, age_days=10)

    def refuse(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(os, "rename", refuse)  # e.g. another process removing it, a read-only folder
    assert _numba_cache.prune_stale(cache, current, keep=0) == []
    assert _numba_cache.prune_stale(cache / "missing", current) == []


def test_a_new_cache_folder_prunes_its_stale_siblings(tmp_path, monkeypatch):
    from numba.core import config

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    for name, value in (("resolved", False), ("folder", None), ("in_memory", False)):  # restored after the test
        monkeypatch.setattr(_numba_cache._State, name, value)
    numba_cache_dir = config.CACHE_DIR
    base = tmp_path / "xdg" / "flexarm"
    base.mkdir(parents=True)
    stale = [make_folder(base, i, age_days=2 + i) for i in range(_numba_cache.KEEP_FOLDERS + 3)]
    (base / "notes.txt").write_text("not a cache folder")

    package = pathlib.Path(flexarm_env.__file__).parent
    current = base / f"numba-{_numba_cache.source_hash(package)}"
    assert _numba_cache.cache_folder() == current and current.is_dir()  # the process's folder, decided now
    assert "NUMBA_CACHE_DIR" not in os.environ and config.CACHE_DIR == numba_cache_dir  # and nothing set
    kept = sorted(p.name for p in base.iterdir())
    assert kept == sorted([current.name, "notes.txt", *(p.name for p in stale[:_numba_cache.KEEP_FOLDERS])])

    # the folder exists now: locating it again (the next process) removes nothing more, and marks it used
    make_folder(base, 50, age_days=40)
    os.utime(current, (0, 0))
    assert _numba_cache.locate() == current
    assert (base / f"numba-{50:016x}").is_dir()
    assert time.time() - current.stat().st_mtime < 60


def test_an_interrupted_removal_is_finished(cache):
    current = make_folder(cache, 99, age_days=0)
    leftover = cache / f".numba-{7:016x}.removing-12345"
    (leftover / "sub").mkdir(parents=True)
    keep = cache / ".numba-cache-notes"
    keep.mkdir()
    assert _numba_cache.prune_stale(cache, current) == []
    assert not leftover.exists() and keep.is_dir() and current.is_dir()
