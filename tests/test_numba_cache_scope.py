"""flexarm's numba cache is flexarm's alone, and set up on the first compile, not on import.

``import flexarm_env`` leaves ``NUMBA_CACHE_DIR`` and numba's ``config.CACHE_DIR`` as they were,
makes no folder and prunes none; flexarm's kernels cache (numba's files, numba's layout) in
``<cache>/flexarm/numba-<source hash>``, located by :class:`flexarm_env._jit.FlexarmCacheLocator`
on their first load or compile; a user's own ``numba.njit(cache=True)`` function caches where
numba puts it by default, its module's ``__pycache__``.

The subprocesses have a private ``XDG_CACHE_HOME`` (an empty cache) and compile the LU solver
only (three small kernels, about a second), but the slow one, which steps FlexArm-v0.
"""

from __future__ import annotations

import importlib
import json
import os
import pathlib
import subprocess
import sys
import time

import pytest
from numba.core import config
from numba.core.caching import _CacheLocator

import flexarm_env
from flexarm_env import _jit, _numba_cache

# the module (its package exports a function of the same name)
generalized_alpha = importlib.import_module("flexarm_env.simulation.integrators.generalized_alpha")

FOLDER_NAME = f"numba-{_numba_cache.source_hash(pathlib.Path(flexarm_env.__file__).parent)}"
LU_KERNELS = ("lu_factor_inplace", "lu_solve_factored", "lu_solve_inplace")

STATE = """
import json, os
from numba.core import config
def state():
    return {"NUMBA_CACHE_DIR": os.environ.get("NUMBA_CACHE_DIR"), "CACHE_DIR": config.CACHE_DIR}
before = state()
"""
LU_SOLVE = """
import numpy as np
from flexarm_env.simulation.integrators.generalized_alpha import lu_solve_inplace
b = np.array([1.0, 2.0])
assert lu_solve_inplace(np.array([[4.0, 1.0], [2.0, 3.0]]), b, np.zeros(2, dtype=np.int64))
assert b.tolist() == [0.1, 0.6], b
"""
USER_MODULE = """
from numba import njit


@njit(cache=True)
def plus_one(x):
    return x + 1
"""
USER_CALL = """
import usermod
assert usermod.plus_one(1) == 2
"""


def child_env(tmp_path: pathlib.Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    return env


def run_child(code: str, tmp_path: pathlib.Path, env: dict | None = None, timeout: float = 300) -> dict:
    """Run ``code`` (after :data:`STATE`) in a fresh interpreter; returns the JSON it prints last."""
    out = subprocess.run([sys.executable, "-c", STATE + code], capture_output=True, text=True, cwd=tmp_path,
                         env=child_env(tmp_path) if env is None else env, timeout=timeout)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def flexarm_folder(tmp_path: pathlib.Path) -> pathlib.Path:
    return tmp_path / "xdg" / "flexarm" / FOLDER_NAME


def index_files(folder: pathlib.Path) -> list[pathlib.Path]:
    return sorted(folder.rglob("*.nbi")) if folder.is_dir() else []


def test_import_changes_nothing_in_the_process(tmp_path):
    base = tmp_path / "xdg" / "flexarm"
    stale = []
    for i in range(_numba_cache.KEEP_FOLDERS + 2):  # prunable, were a new folder made
        folder = base / f"numba-{i:016x}"
        folder.mkdir(parents=True)
        old = time.time() - 2 * _numba_cache.MIN_AGE - i
        os.utime(folder, (old, old))
        stale.append(folder)
    code = """
import flexarm_env, flexarm_env.model, flexarm_env.simulation, flexarm_env.envs
print(json.dumps({"before": before, "after": state()}))
"""
    seen = run_child(code, tmp_path)
    assert seen["before"] == {"NUMBA_CACHE_DIR": None, "CACHE_DIR": ""}
    assert seen["after"] == seen["before"]
    assert sorted(base.iterdir()) == stale  # no folder made, none pruned


def test_flexarm_kernels_cache_in_flexarms_folder_in_numbas_layout(tmp_path):
    package_cache = pathlib.Path(generalized_alpha.__file__).parent / "__pycache__"
    start = time.time() - 1
    code = "import flexarm_env\n" + LU_SOLVE + f"""
import sys
ga = sys.modules["flexarm_env.simulation.integrators.generalized_alpha"]
kernels = [getattr(ga, name) for name in {LU_KERNELS!r}]
print(json.dumps({{"before": before, "after": state(),
                  "misses": sum(sum(k.stats.cache_misses.values()) for k in kernels),
                  "hits": sum(sum(k.stats.cache_hits.values()) for k in kernels)}}))
"""
    first = run_child(code, tmp_path)
    assert first["after"] == first["before"] == {"NUMBA_CACHE_DIR": None, "CACHE_DIR": ""}  # a compile neither
    assert first["misses"] == 3 and first["hits"] == 0
    # numba's subfolder for the source folder, as under NUMBA_CACHE_DIR
    subfolder = _CacheLocator.get_suitable_cache_subpath(generalized_alpha.__file__)
    found = index_files(tmp_path / "xdg")
    assert [p.relative_to(tmp_path / "xdg") for p in found] == [
        pathlib.Path("flexarm", FOLDER_NAME, subfolder, f"generalized_alpha.{name}-"
                     f"{getattr(generalized_alpha, name).py_func.__code__.co_firstlineno}.py"
                     f"{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}.nbi")
        for name in LU_KERNELS]
    assert not [p for p in package_cache.glob("generalized_alpha.*.nb[ic]") if p.stat().st_mtime >= start]
    again = run_child(code, tmp_path)  # the next process finds them there
    assert again["misses"] == 0 and again["hits"] >= 1  # the callees come linked into the cached caller


@pytest.mark.parametrize("order", ["user function first", "flexarm kernel first"])
def test_a_users_cached_function_caches_in_its_own_pycache(tmp_path, order):
    user = tmp_path / "user"
    user.mkdir()
    (user / "usermod.py").write_text(USER_MODULE)
    steps = [USER_CALL, LU_SOLVE] if order == "user function first" else [LU_SOLVE, USER_CALL]
    code = f"import sys\nsys.path.insert(0, {str(user)!r})\nimport flexarm_env\n" + "".join(steps) + """
print(json.dumps({"before": before, "after": state(), "path": usermod.plus_one.stats.cache_path}))
"""
    seen = run_child(code, tmp_path)
    assert seen["after"] == seen["before"]
    assert seen["path"] == str(user / "__pycache__")
    assert [p.name.split("-")[0] for p in (user / "__pycache__").glob("*.nbi")] == ["usermod.plus_one"]
    assert [p.name for p in index_files(tmp_path / "xdg") if "usermod" in p.name] == []
    assert len(index_files(flexarm_folder(tmp_path))) == 3  # flexarm's own, in its folder


def test_a_users_numba_cache_dir_is_used_and_left_as_it_is(tmp_path):
    env = child_env(tmp_path)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    seen = run_child("import flexarm_env\n" + LU_SOLVE + 'print(json.dumps({"before": before, "after": state()}))',
                     tmp_path, env)
    assert seen["after"] == seen["before"] == {"NUMBA_CACHE_DIR": str(tmp_path / "mine"),
                                               "CACHE_DIR": str(tmp_path / "mine")}
    subfolder = _CacheLocator.get_suitable_cache_subpath(generalized_alpha.__file__)
    assert len(list((tmp_path / "mine" / subfolder).glob("generalized_alpha.*.nbi"))) == 3
    assert not (tmp_path / "xdg" / "flexarm").exists()


@pytest.fixture
def undecided(monkeypatch):
    """This process's cache folder not decided yet (restored after the test)."""
    for name, value in (("resolved", False), ("folder", None), ("in_memory", False)):
        monkeypatch.setattr(_numba_cache._State, name, value)
    monkeypatch.setattr(_jit, "KERNELS", [])


def test_defining_a_kernel_decides_nothing_its_first_call_does(tmp_path, monkeypatch, undecided):
    before = (os.environ.get("NUMBA_CACHE_DIR"), config.CACHE_DIR)
    calls = []

    def refuse(environ=None):
        raise AssertionError("the cache folder was decided before the first compile")

    monkeypatch.setattr(_numba_cache, "locate", refuse)

    def thrice(x):
        return 3 * x

    kernel = _jit.cached_njit(thrice)
    assert isinstance(kernel._cache, _jit.GuardedCache) and _jit.KERNELS == [kernel]
    assert not _numba_cache._State.resolved

    def locate(environ=None):
        calls.append(environ)
        return tmp_path / "flexarm-folder"

    monkeypatch.setattr(_numba_cache, "locate", locate)
    assert kernel(2) == 6 and calls == [None]  # decided on the first compile
    subfolder = _CacheLocator.get_suitable_cache_subpath(__file__)
    assert kernel.stats.cache_path == str(tmp_path / "flexarm-folder" / subfolder)
    assert [p.name for p in kernel._cache.entry_files()] == [
        f"{pathlib.Path(__file__).stem}.{thrice.__qualname__.replace('<', '').replace('>', '')}-"
        f"{thrice.__code__.co_firstlineno}.py"
        f"{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}{suffix}"
        for suffix in (".1.nbc", ".nbi")]

    again = _jit.cached_njit(thrice)  # another dispatcher (the next process): loads the entry
    assert again(2) == 6 and sum(again.stats.cache_hits.values()) == 1 and calls == [None]  # decided once
    assert (os.environ.get("NUMBA_CACHE_DIR"), config.CACHE_DIR) == before


def test_the_folder_is_decided_once_per_process(tmp_path, monkeypatch, undecided):
    calls = []
    monkeypatch.setattr(_numba_cache, "locate", lambda environ=None: calls.append(1) or tmp_path)
    assert _numba_cache.cache_folder() == tmp_path and _numba_cache.cache_folder() == tmp_path
    assert calls == [1] and not _numba_cache.in_memory()
    monkeypatch.setattr(_numba_cache._State, "resolved", False)
    monkeypatch.setattr(_numba_cache, "locate", lambda environ=None: None)  # nothing writable
    assert _numba_cache.cache_folder() is None and _numba_cache.in_memory()


ENV_STEP = """
import gymnasium as gym
import numpy as np
import flexarm_env
env = gym.make("FlexArm-v0")
made = state()
env.reset(seed=0)
env.step(np.ones(1, dtype=np.float32))
print(json.dumps({"before": before, "made": made, "after": state()}))
"""


@pytest.mark.slow
def test_an_env_step_changes_nothing_and_caches_every_kernel_in_flexarms_folder(tmp_path):
    package = pathlib.Path(flexarm_env.__file__).parent
    start = time.time() - 1
    seen = run_child(ENV_STEP, tmp_path, timeout=600)
    assert seen["before"] == seen["made"] == seen["after"] == {"NUMBA_CACHE_DIR": None, "CACHE_DIR": ""}
    found = index_files(tmp_path / "xdg")
    assert len(found) >= 10
    assert all(p.is_relative_to(flexarm_folder(tmp_path)) for p in found)
    assert not [p for p in package.rglob("__pycache__/*.nb[ic]") if p.stat().st_mtime >= start]
