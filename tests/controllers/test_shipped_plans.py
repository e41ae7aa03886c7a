"""The package ships the time-optimal plans of its demo and standard cases: a fresh install solves none of
them, and a shipped plan is checked on load like any cache entry."""

import json
import shutil
import warnings

import numpy as np
import pytest

pytest.importorskip("casadi", reason="the optimal extra is not installed: pip install -e '.[optimal]'")

from agents.evaluate import evaluate  # noqa: E402
from agents.policies import PolicySpec  # noqa: E402
from controllers.optimal import cache as plan_cache  # noqa: E402
from controllers.optimal import time_optimal as time_optimal_module  # noqa: E402


def refuse_to_solve(*args, **kwargs):
    raise AssertionError("a plan was solved: the shipped plans (benchmarks/ship_plans.py) lack it")


@pytest.fixture
def fresh_install(tmp_path, monkeypatch):
    """An empty user cache (a fresh machine) and a solver that must not be called."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv(plan_cache.PLAN_CACHE_VARIABLE, raising=False)
    monkeypatch.setattr(time_optimal_module, "_solve", refuse_to_solve)
    return tmp_path


def test_plans_are_shipped_with_the_package():
    shipped = sorted(plan_cache.SHIPPED_DIR.glob("*.npz"))
    assert len(shipped) >= 8  # the nominal step's payload candidates at least
    assert sum(p.stat().st_size for p in shipped) < 2 * 2**20


def test_the_demos_time_optimal_step_solves_nothing_on_a_fresh_install(fresh_install):
    rows, _ = evaluate([PolicySpec("time_optimal", "controller")], ["nominal"])
    assert rows[0]["settling_time"] == pytest.approx(0.56, abs=0.01)
    assert not (fresh_install / "cache" / "flexarm" / "optimal").exists()  # nothing solved, nothing written


@pytest.mark.slow
def test_every_standard_case_of_time_optimal_solves_nothing_on_a_fresh_install(fresh_install):
    rows, _ = evaluate([PolicySpec("time_optimal", "controller")], ["nominal", "payload", "targets", "noise",
                                                                     "unmodelled"])
    assert len(rows) > 10


def test_a_tampered_shipped_plan_is_refused_and_solved_again(tmp_path, monkeypatch):
    shipped = tmp_path / "plans"
    shutil.copytree(plan_cache.SHIPPED_DIR, shipped)
    monkeypatch.setattr(plan_cache, "SHIPPED_DIR", shipped)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv(plan_cache.PLAN_CACHE_VARIABLE, raising=False)
    for path in shipped.glob("*.npz"):
        path.write_bytes(path.read_bytes()[:-200])  # truncated: not a readable archive
    calls = []
    monkeypatch.setattr(time_optimal_module, "_solve", lambda *a, **k: calls.append(1) or refuse_to_solve())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(AssertionError, match="a plan was solved"):
            evaluate([PolicySpec("time_optimal", "controller")], ["nominal"])
    assert calls and any("ignoring the optimal-control cache entry" in str(w.message) and str(shipped) in
                         str(w.message) for w in caught)


def test_an_explicit_plan_cache_is_used_alone(tmp_path, monkeypatch):
    """The default cache falls back on a shipped plan; a cache named by FLEXARM_PLAN_CACHE does not."""
    shipped = next(plan_cache.SHIPPED_DIR.glob("*.npz"))
    with np.load(shipped, allow_pickle=False) as entry:
        key = json.loads(str(entry["__key__"]))
    assert plan_cache.entry_path(key).name == shipped.name
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv(plan_cache.PLAN_CACHE_VARIABLE, raising=False)
    assert plan_cache.load(key, lambda arrays: arrays, []) is not None  # the shipped entry
    monkeypatch.setenv(plan_cache.PLAN_CACHE_VARIABLE, str(tmp_path / "mine"))
    assert plan_cache.cache_dir() == tmp_path / "mine"
    assert plan_cache.load(key, lambda arrays: arrays, []) is None  # not the shipped one
