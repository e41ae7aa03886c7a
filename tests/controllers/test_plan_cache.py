"""The plan cache trusts an entry only if it is the solution of its key: the right fields and
shapes, only the known arrays read (each checked before its data), and states that follow
from the torques on the key's arm. Anything else is solved again, with one warning."""

import dataclasses
import io
import math
import time
import warnings
import zipfile

import numpy as np
import pytest

from controllers.optimal import cache as plan_cache
from controllers.optimal import reproduce, solve_time_optimal
from controllers.optimal import time_optimal as time_optimal_module
from controllers.optimal.reproduce import REPRODUCTION_TOLERANCE, reproduction_error, state_scales
from flexarm_env.model import ArmParameters
from flexarm_env.model.lagrange import LagrangeModel

ONE_MODE = ArmParameters(n_modes=1)


@pytest.fixture
def cache(tmp_path):
    return tmp_path / "optimal"


def solve(cache, **kw):
    kw.setdefault("params", ONE_MODE)
    return solve_time_optimal(cache_dir=cache, **kw)


def rewrite(entry, **changes):
    """The entry with some arrays replaced (the stored key kept: the right key, wrong numbers)."""
    with np.load(entry, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update(changes)
    np.savez(entry, **arrays)


def solved_again(cache, expect: str, **kw):
    """Solve with ``_solve`` replaced by a counting stand-in (the real solution, solved once per
    module); assert one solve and a warning containing ``expect``; return the slew."""
    calls = []
    solution = SOLUTIONS[tuple(sorted(kw.items()))]

    def counting(*a, **k):
        calls.append(1)
        return solution

    with warnings.catch_warnings(record=True) as caught, pytest.MonkeyPatch.context() as m:
        warnings.simplefilter("always")
        m.setattr(time_optimal_module, "_solve", counting)
        slew = solve(cache, **kw)
    texts = [str(w.message) for w in caught]
    assert len(calls) == 1, f"expected one solve, got {len(calls)}"
    assert any(expect in t for t in texts), texts
    return slew


#: The real solutions (for the positive step, as ``_solve`` returns them), by request.
SOLUTIONS = {}


@pytest.fixture(scope="module")
def sampled_entry(tmp_path_factory):
    """The 1-mode arm's sampled slew (the tracker's kind of plan), solved once: its entry's bytes."""
    directory = tmp_path_factory.mktemp("optimal")
    SOLUTIONS[(("control_dt", 0.005),)] = solve(directory, control_dt=0.005)
    (entry,) = directory.iterdir()
    return entry.name, entry.read_bytes()


@pytest.fixture
def sampled(cache, sampled_entry):
    """That slew and its cache entry, a fresh copy in this test's cache."""
    name, data = sampled_entry
    cache.mkdir()
    (cache / name).write_bytes(data)
    return SOLUTIONS[(("control_dt", 0.005),)], cache / name


def test_zeroed_states_with_the_right_key_are_solved_again(cache, sampled):
    slew, entry = sampled
    rewrite(entry, states=np.zeros_like(slew.states))  # the arm would never move
    again = solved_again(cache, "does not end at rest on its step", control_dt=0.005)
    assert np.array_equal(again.states, slew.states) and np.array_equal(again.torques, slew.torques)
    interior = slew.states.copy()
    interior[1:-1] = 0.0  # the right ends, nothing in between
    rewrite(entry, states=interior)
    again = solved_again(cache, "do not follow from its torques", control_dt=0.005)
    assert np.array_equal(again.states, slew.states) and np.array_equal(again.torques, slew.torques)
    # the re-solved entry replaced the bad one: the next call reads it without solving
    with pytest.MonkeyPatch.context() as m:
        m.setattr(time_optimal_module, "_solve", lambda *a, **k: pytest.fail("solved again"))
        assert np.array_equal(solve(cache, control_dt=0.005).states, slew.states)


@pytest.mark.parametrize("change", ["torques_scaled", "states_of_another_payload", "shifted_start"])
def test_states_that_do_not_follow_from_the_torques_are_refused(cache, sampled, change):
    slew, entry = sampled
    if change == "torques_scaled":
        changes = {"torques": 0.9 * slew.torques}
    elif change == "states_of_another_payload":
        other = solve(cache / "other", control_dt=0.005, params=dataclasses.replace(ONE_MODE, payload_mass=0.2))
        changes = {"states": other.states, "torques": other.torques, "edges": other.edges}
    else:
        states = slew.states.copy()
        states[0, 0] = 1e-3
        changes = {"states": states}
    rewrite(entry, **changes)
    solved_again(cache, "ignoring the optimal-control cache entry", control_dt=0.005)


@pytest.mark.parametrize("field, value, expect", [
    ("step", 1.0, "its step is"),
    ("max_torque", 40.0, "its max_torque is"),
    ("control_dt", 0.01, "its control_dt is"),
    ("linear", True, "its linear is"),
    ("n_modes", 2, "inconsistent time-optimal solution"),  # the shapes no longer fit its n_modes
])
def test_fields_that_do_not_match_the_key_are_refused(cache, sampled, field, value, expect):
    _, entry = sampled
    rewrite(entry, **{field: np.asarray(value)})
    solved_again(cache, expect, control_dt=0.005)


def test_shape_inconsistent_entries_are_solved_again_not_a_traceback(cache, sampled):
    slew, entry = sampled
    for bad in ({"states": slew.states[:, :2]}, {"states": slew.states[:-1]}, {"torques": slew.torques[:, None]},
                {"n_modes": np.asarray(2), "states": np.zeros((slew.torques.size + 1, 6))},
                {"edges": np.asarray(1.0)}, {"step": np.zeros(3)}):
        rewrite(entry, **{k: np.asarray(v) for k, v in bad.items()})
        again = solved_again(cache, "ignoring the optimal-control cache entry", control_dt=0.005)
        assert np.array_equal(again.states, slew.states)


def test_only_the_known_arrays_are_read(cache, sampled, monkeypatch):
    slew, entry = sampled
    rewrite(entry, junk=np.zeros(3_000_000))  # an unknown array is never loaded
    read = []
    original = np.lib.format.read_array
    monkeypatch.setattr(np.lib.format, "read_array",
                        lambda f, *a, **k: read.append(getattr(f, "name", "?")) or original(f, *a, **k))
    monkeypatch.setattr(time_optimal_module, "_solve", lambda *a, **k: pytest.fail("solved again"))
    assert np.array_equal(solve(cache, control_dt=0.005).states, slew.states)
    assert "junk.npy" not in read and "__key__.npy" in read and "states.npy" in read


def npy_header_only(shape, dtype="<f8") -> bytes:
    """A .npy member whose header claims ``shape`` but holds no data."""
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(buffer, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buffer.getvalue()


def test_a_huge_array_is_refused_from_its_header(cache, sampled):
    _, entry = sampled
    with zipfile.ZipFile(entry) as z:
        members = {n: z.read(n) for n in z.namelist()}
    members["states.npy"] = npy_header_only((10**9, 4))  # 32 GB claimed
    with zipfile.ZipFile(entry, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    start = time.perf_counter()
    with pytest.raises(ValueError, match="more than 2000000 elements"):
        plan_cache.read_arrays(entry, ["states"])
    assert time.perf_counter() - start < 1.0
    solved_again(cache, "more than 2000000 elements", control_dt=0.005)


def test_an_object_array_is_never_unpickled(cache, sampled):
    _, entry = sampled
    rewrite(entry, torques=np.array([{"x": 1}], dtype=object))
    with pytest.raises(ValueError, match="not a number or text"):
        plan_cache.read_arrays(entry, ["torques"])
    solved_again(cache, "not a number or text", control_dt=0.005)


def test_too_many_periods_are_refused(cache, sampled, monkeypatch):
    monkeypatch.setattr(time_optimal_module, "MAX_PIECES", 10)
    solved_again(cache, "more than 10", control_dt=0.005)


def test_a_missing_array_or_a_truncated_file_is_solved_again(cache, sampled):
    slew, entry = sampled
    with np.load(entry, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files if k != "peak_tip"}
    np.savez(entry, **arrays)
    solved_again(cache, "it has no array 'peak_tip'", control_dt=0.005)
    entry.write_bytes(entry.read_bytes()[:200])
    solved_again(cache, "ignoring the optimal-control cache entry", control_dt=0.005)


def test_the_opening_is_part_of_what_is_checked(cache):
    slew = solve(cache, control_dt=0.005, opening=(1.0, 1.0))
    SOLUTIONS[(("control_dt", 0.005), ("opening", (1.0, 1.0)))] = slew
    (entry,) = cache.iterdir()
    torques = slew.torques.copy()
    torques[0] = 2.0
    rewrite(entry, torques=torques)
    solved_again(cache, "first torques are not the requested opening", control_dt=0.005, opening=(1.0, 1.0))


def test_a_fresh_solution_that_would_be_refused_is_not_cached(cache, monkeypatch):
    monkeypatch.setattr(reproduce, "REPRODUCTION_TOLERANCE", 0.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        solve(cache)
    assert any("is not cached" in str(w.message) for w in caught)
    assert not cache.exists() or not any(cache.iterdir())


@pytest.mark.parametrize("kw, method", [({}, "bang-bang"), ({"tip_bound": 0.06, "params": ArmParameters()}, "direct"),
                                        ({"control_dt": 0.005, "params": ArmParameters()}, "sampled"),
                                        ({"linear": True}, "bang-bang")])
def test_the_solvers_own_states_reproduce_well_inside_the_tolerance(cache, kw, method):
    """The measurement behind REPRODUCTION_TOLERANCE: the solvers' states against the
    re-integration, at least 10 times inside it; a tampered entry is far outside."""
    slew = solve(cache, **kw)
    assert slew.method == method
    params = kw.get("params", ONE_MODE)
    scales = state_scales(LagrangeModel(params), params.rigid_inertia, slew.step, slew.max_torque)
    error = reproduction_error(slew.edges, slew.torques, slew.states, params, params, kw.get("linear", False), scales)
    assert error < REPRODUCTION_TOLERANCE / 10
    tampered = reproduction_error(slew.edges, slew.torques, np.zeros_like(slew.states), params, params, False, scales)
    assert tampered > 100 * REPRODUCTION_TOLERANCE
    # the same slew read back from the cache (negative steps mirror it)
    again = solve(cache, **kw)
    assert np.array_equal(again.states, slew.states)
    mirrored = solve(cache, step=-math.pi / 2, **kw)
    assert np.array_equal(mirrored.states, -slew.states)
