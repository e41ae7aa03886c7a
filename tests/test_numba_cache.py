"""flexarm's numba cache: a corrupt entry is discarded and recompiled, a compile says so once.

The corrupted caches run in subprocesses, each with its own cache folder (``NUMBA_CACHE_DIR``,
or flexarm's own folder under ``XDG_CACHE_HOME``), on the cheapest kernels: the LU solver
(three cached functions).
"""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys

import pytest

import flexarm_env
from flexarm_env import _numba_cache

CHILD = """
import warnings
warnings.simplefilter("always")
import numpy as np
import flexarm_env
from flexarm_env.simulation.integrators.generalized_alpha import lu_solve_inplace

b = np.array([1.0, 2.0])
assert lu_solve_inplace(np.array([[4.0, 1.0], [2.0, 3.0]]), b, np.zeros(2, dtype=np.int64))
print("solution", b.tolist())
"""
SOLUTION = "solution [0.1, 0.6]"
NOTICE = "flexarm: compiling the simulator kernels"


def run_child(env: dict) -> subprocess.CompletedProcess:
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert SOLUTION in out.stdout
    return out


def child_env(tmp_path: pathlib.Path, cache_dir: pathlib.Path | None) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    return env


def corrupt_warnings(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "CorruptCacheWarning" in line]


@pytest.fixture(scope="module")
def populated(tmp_path_factory) -> pathlib.Path:
    """A cache folder holding the solver's entries, compiled once for the module."""
    tmp = tmp_path_factory.mktemp("populated")
    cache = tmp / "numba"
    out = run_child(child_env(tmp, cache))
    assert out.stderr.count(NOTICE) == 1, out.stderr  # it really compiled, and said so once
    assert len(list(cache.rglob("*.nbi"))) == 3
    return cache


def flexarm_folder(tmp_path: pathlib.Path) -> pathlib.Path:
    package = pathlib.Path(flexarm_env.__file__).parent
    return tmp_path / "xdg" / "flexarm" / f"numba-{_numba_cache.source_hash(package)}"


@pytest.mark.parametrize("where, damage", [("NUMBA_CACHE_DIR", "random bytes"), ("flexarm folder", "zero bytes")])
def test_a_corrupt_cache_is_discarded_recompiled_and_warned_about_once(tmp_path, populated, where, damage):
    cache = tmp_path / "numba" if where == "NUMBA_CACHE_DIR" else flexarm_folder(tmp_path)
    shutil.copytree(populated, cache)
    env = child_env(tmp_path, cache if where == "NUMBA_CACHE_DIR" else None)
    foreign = cache / "another_project" / "f-1.py311.nbi"  # not flexarm's: never touched
    foreign.parent.mkdir()
    foreign.write_bytes(b"not a pickle")
    entries = sorted(p for p in cache.rglob("*") if p.suffix in (".nbi", ".nbc") and p != foreign)
    assert len(entries) == 6  # three functions: an index and a data file each
    for path in entries:
        path.write_bytes(os.urandom(max(path.stat().st_size, 64)) if damage == "random bytes" else b"")

    out = run_child(env)
    warned = corrupt_warnings(out.stderr)
    assert len(warned) == 1, out.stderr
    assert str(cache) in warned[0]
    assert out.stderr.count(NOTICE) == 1, out.stderr

    again = run_child(env)  # the entries were rewritten: a cache hit, silent (no warning, no compile notice)
    assert again.stderr == ""
    assert foreign.read_bytes() == b"not a pickle"


def test_every_flexarm_kernel_has_the_guarded_cache():
    """A kernel compiled with a plain ``@njit(cache=True)`` would crash on a corrupt entry."""
    import importlib
    import pkgutil

    from numba.core.registry import CPUDispatcher

    from flexarm_env._jit import KERNELS, GuardedCache

    found = []
    for info in pkgutil.walk_packages(flexarm_env.__path__, "flexarm_env."):
        module = importlib.import_module(info.name)
        found += [v for v in vars(module).values()
                  if isinstance(v, CPUDispatcher) and v.py_func.__module__ == info.name]
    assert len(found) >= 20
    plain = [d.py_func.__qualname__ for d in found if not isinstance(d._cache, GuardedCache)]
    assert plain == []
    assert set(map(id, found)) <= set(map(id, KERNELS))
