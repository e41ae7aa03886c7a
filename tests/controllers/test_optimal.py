"""The optimal-control baselines: the CasADi model, minimum-time slews, their cache, the
tracked slew and NMPC as policies, and their handling of bad input and failed solves."""

import dataclasses
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401
from controllers import make_controller, time_optimal_slew
from controllers.metrics import step_metrics
from controllers.optimal import (
    InfeasibleSlewError,
    NonlinearMPC,
    SolverOptions,
    TimeOptimalTracking,
    rigid_bound,
    solve_time_optimal,
    verify_on_mbd,
)
from controllers.optimal import time_optimal as time_optimal_module
from controllers.optimal.model import OptimalControlModel
from flexarm_env.model import ArmParameters
from flexarm_env.model.lagrange import LagrangeModel

STEP = math.pi / 2


@pytest.fixture
def cache(tmp_path):
    return tmp_path / "optimal"


def solve(cache, **kw):
    return solve_time_optimal(cache_dir=cache, **kw)


# -- the model ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n_modes", [1, 2, 4])
def test_casadi_model_matches_the_numpy_lagrange_model(n_modes, rng):
    p = ArmParameters(n_modes=n_modes, damping_ratio=0.02)
    m, lag = OptimalControlModel(p), LagrangeModel(p)
    lin = OptimalControlModel(p, linear=True)
    A, B = lag.linearize(np.zeros(m.n_states), 0.0)
    for _ in range(5):
        x = rng.normal(size=m.n_states) * np.r_[1.0, 0.03 * np.ones(n_modes), 5.0, 0.5 * np.ones(n_modes)]
        u = float(rng.normal() * 10)
        np.testing.assert_allclose(m.xdot(x, u), lag.rhs(0.0, x, u), rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(lin.xdot(x, u), A @ x + B[:, 0] * u, rtol=1e-10, atol=1e-9)
    assert m.frequencies[0] == pytest.approx(5.097, abs=1e-3)


# -- minimum-time slews -----------------------------------------------------------------------------------


def test_linear_one_mode_matches_the_closed_form(cache):
    """Singh, Kabamba and McClamroch's antisymmetric three-switch solution, solved from its two
    closed-form conditions by scipy, against the CasADi transcription and refinement."""
    p = ArmParameters(n_modes=1, geometric_stiffening=False)
    tf, switches = time_optimal_slew(STEP, 20.0, p)
    s = solve(cache, params=p, linear=True)
    assert s.method == "bang-bang"
    assert s.t_final == pytest.approx(tf, abs=1e-6)
    np.testing.assert_allclose(s.switching_times, switches, atol=1e-5)
    assert s.final_error < 1e-4


@pytest.mark.slow
def test_rigid_limit_as_the_beam_stiffens(cache):
    """As EI grows the minimum time falls to the rigid bound 2 sqrt(theta J / T) = 0.482 s."""
    times = [solve(cache, params=ArmParameters(n_modes=1, flexural_rigidity=ei)).t_final for ei in (60, 600, 60000)]
    rigid = rigid_bound(STEP, 20.0, ArmParameters().rigid_inertia)
    assert rigid == pytest.approx(0.4825, abs=1e-4)
    assert times[0] > times[1] > times[2] > rigid
    assert times[2] - rigid < 1e-5


def test_two_mode_slew_is_bang_bang_and_rests_on_the_multibody_model(cache):
    p = ArmParameters()
    s = solve(cache, params=p)
    assert s.method == "bang-bang" and s.switching_times.size == 5  # 2n + 1 switches
    assert s.t_final == pytest.approx(0.49146, abs=1e-4)
    assert np.all(np.abs(s.torques) == 20.0)
    # nearly antisymmetric about t_f / 2 (exactly so for the linear model)
    np.testing.assert_allclose(s.switching_times + s.switching_times[::-1], s.t_final, atol=2e-3)
    assert s.final_error < 1e-4
    check = verify_on_mbd(s, p, dt=1e-4)
    assert check["residual_tip"] < 5e-5  # the 0.05 mm
    assert check["rest_ratio"] <= 1.01
    assert abs(check["angle_error"]) < 1e-5 and abs(check["peak_tip"] - s.peak_tip) < 1e-4


@pytest.mark.slow
def test_fast_modes_refined_from_the_arm_with_fewer_modes(cache):
    """Three modes: the direct mesh hides the 85 Hz mode's arcs; the refinement starts from the
    one-mode slew with a switch pair added about t_f / 2: 2n + 1 = 7 switches, t_f no longer
    than the direct solution's and a few microseconds above the two-mode one (11 s)."""
    p = ArmParameters(n_modes=3)
    s = solve(cache, params=p)
    assert s.method == "bang-bang" and s.switching_times.size == 7
    two = solve(cache, params=ArmParameters(n_modes=2))
    assert 0 < s.t_final - two.t_final < 1e-5
    np.testing.assert_allclose(s.switching_times + s.switching_times[::-1], s.t_final, atol=2e-3)
    check = verify_on_mbd(s, p, dt=1e-4)
    assert check["residual_tip"] < 5e-5 and check["rest_ratio"] <= 1.01


def test_negative_step_mirrors_the_solution(cache):
    a, b = solve(cache, step=STEP), solve(cache, step=-STEP)
    assert b.t_final == a.t_final and np.array_equal(b.torques, -a.torques) and b.step == -STEP


def test_tip_bound_is_met_and_costs_time(cache):
    free = solve(cache)
    s = solve(cache, tip_bound=0.06)
    assert s.peak_tip <= 0.06 * (1 + 1e-6) and s.t_final > free.t_final
    assert verify_on_mbd(s, ArmParameters(), dt=1e-4)["peak_tip"] <= 0.0605
    loose = solve(cache, tip_bound=0.2)  # inactive: the unconstrained slew
    assert loose.method == "bang-bang" and loose.t_final == pytest.approx(free.t_final, abs=1e-9)


def test_sampled_slew_on_the_control_grid(cache):
    free = solve(cache)
    s = solve(cache, control_dt=0.005)
    assert s.method == "sampled"
    n = s.t_final / 0.005
    assert n == pytest.approx(round(n)) and free.t_final <= s.t_final < free.t_final + 0.005 + 1e-9
    assert s.final_error < 5e-4 and np.abs(s.torques).max() <= 20.0  # 8 RK4 substeps per 5 ms: 2e-4


# -- bad input ------------------------------------------------------------------------------------------------


def test_bad_inputs_are_named(cache):
    with pytest.raises(ValueError, match="step must be nonzero"):
        solve(cache, step=0.0)
    with pytest.raises(ValueError, match="max_torque"):
        solve(cache, max_torque=0.0)
    with pytest.raises(ValueError, match="tip_bound"):
        solve(cache, tip_bound=-0.01)
    with pytest.raises(ValueError, match=r"unknown solver option\(s\) \['n_interval'\]"):
        solve(cache, options={"n_interval": 50})
    with pytest.raises(ValueError, match="n_intervals"):
        solve(cache, options={"n_intervals": 3})
    with pytest.raises(InfeasibleSlewError, match="tip_bound 1e-06 m is too small"):
        solve(cache, tip_bound=1e-6)
    assert not cache.exists() or not any(cache.iterdir())  # nothing solved, nothing cached


@pytest.mark.slow
def test_infeasible_tip_bound_reported_by_the_solver(cache):
    """A bound the quick estimate lets through (it asks 0.531 s of the 0.555 s allowed) but no
    slew within the time limit meets (40 mm takes 0.588 s): IPOPT finds the problem infeasible."""
    with pytest.raises(InfeasibleSlewError, match="tip_bound"):
        solve(cache, tip_bound=0.04, options=SolverOptions(max_time_factor=1.15))


# -- the cache --------------------------------------------------------------------------------------------------


def test_cache_reuses_and_distrusts_its_entries(cache, monkeypatch):
    first = solve(cache, params=ArmParameters(n_modes=1))
    (entry,) = cache.iterdir()

    def no_solve(*a, **k):
        raise AssertionError("solved again")

    with monkeypatch.context() as m:
        m.setattr(time_optimal_module, "_solve", no_solve)
        again = solve(cache, params=ArmParameters(n_modes=1))
    assert again.t_final == first.t_final and np.array_equal(again.torques, first.torques)
    # every input is in the key: another payload or bound is a new entry
    solve(cache, params=ArmParameters(n_modes=1, payload_mass=0.2))
    assert len(list(cache.iterdir())) == 2
    # a corrupt entry, or one whose stored key or contents do not match, is solved again
    for content in (b"not an npz", None):
        if content is None:
            data = dict(np.load(entry, allow_pickle=False))
            data["torques"] = data["torques"] * 10  # beyond the torque bound
            np.savez(entry, **data)
        else:
            entry.write_bytes(content)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            redone = solve(cache, params=ArmParameters(n_modes=1))
        assert any("ignoring the optimal-control cache entry" in str(w.message) for w in caught)
        assert redone.t_final == pytest.approx(first.t_final, abs=1e-12)
    # an entry holding a pickle is never unpickled
    np.savez(entry, __key__=np.array([{"x": 1}], dtype=object))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        solve(cache, params=ArmParameters(n_modes=1))
    assert any("allow_pickle" in str(w.message) or "ignoring" in str(w.message) for w in caught)


# -- the policies --------------------------------------------------------------------------------------------------


def rollout_metrics(policy, env, options=None):
    from agents.evaluate import rollout

    r = rollout(policy, env, 0, options)
    return step_metrics(r["t"], r["theta"], r["tip_deflection"], r["torque"], r["target"], 0.0, 20.0), r


def test_tracked_slew_settles_the_nominal_step_within_the_goal():
    env = gym.make("FlexArm-v0")
    policy = make_controller("time_optimal", env)
    assert isinstance(policy, TimeOptimalTracking)
    m, r = rollout_metrics(policy, env)
    assert m["settling_time"] <= 0.60 and m["peak_tip_deflection"] <= 0.060
    assert np.abs(r["torque"]).max() <= 20.0
    # the SB3 form on a batch, and the simulate() form, agree with the env rollout
    obs = np.stack([env.reset(seed=0)[0]] * 2)
    actions, state = policy.predict(obs, episode_start=np.ones(2, dtype=bool))
    assert actions.shape == (2, 1) and np.all(np.abs(actions) <= 1) and state.shape == (2, policy.state_size)
    env.close()


@pytest.mark.slow
def test_tracked_slew_identifies_the_payload_and_settles_within_the_goal():
    """The issue's goal, <= 0.80 s for every payload in 0-0.3 kg, on and between the
    candidate grid (measured: 0.46 / 0.675 / 0.79 s; the estimate within 5 g)."""
    env = gym.make("FlexArm-v0")
    policy = make_controller("time_optimal", env)
    for mass in (0.0, 0.125, 0.3):
        m, _ = rollout_metrics(policy, env, {"payload_mass": mass})
        assert policy.identified_payload == pytest.approx(mass, abs=0.006)
        assert m["settling_time"] <= 0.80 and m["overshoot"] < 1.0 and m["torque_chatter"] < 0.01
    # without the identification (the nominal plan only) a 0.3 kg payload overshoots
    m, _ = rollout_metrics(TimeOptimalTracking.for_env(env, payloads=None), env, {"payload_mass": 0.3})
    assert m["overshoot"] > 5.0 and m["settling_time"] > 1.0
    env.close()


def test_nmpc_falls_back_to_the_safe_torque_and_says_so(monkeypatch):
    env = gym.make("FlexArm-v0")
    obs, _ = env.reset(seed=0)
    assert isinstance(make_controller("nmpc", env), NonlinearMPC)
    # without payload candidates there is no open-loop opening: the first step solves
    nmpc = NonlinearMPC.for_env(env, payloads=None)
    tracker = TimeOptimalTracking.for_env(env, payloads=None)

    def broken(*a, **k):
        raise RuntimeError("solver crashed")

    monkeypatch.setattr(nmpc, "_solve", broken)
    action, _ = nmpc.predict(obs, episode_start=np.ones(1, dtype=bool))
    expected, _ = tracker.predict(obs, episode_start=np.ones(1, dtype=bool))
    assert np.all(np.isfinite(action)) and action == pytest.approx(expected)
    assert nmpc.last_info["nmpc_fallback"] and "solver crashed" in nmpc.last_info["nmpc_status"]
    # an unconverged solve (one iteration allowed) also falls back, reported with IPOPT's status
    short = NonlinearMPC.for_env(env, max_iterations=1, payloads=None)
    x = obs.copy()
    short.predict(x, episode_start=np.ones(1, dtype=bool))
    info = short.last_info
    assert info["nmpc_fallback"] == (info["nmpc_status"] not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"))
    env.close()


def test_a_plan_that_cannot_be_solved_falls_back_without_raising(monkeypatch):
    from controllers.optimal import tracking

    def failing(*a, **k):
        raise time_optimal_module.SolveError("IPOPT gave up", "Restoration_Failed")

    monkeypatch.setattr(tracking, "solve_time_optimal", failing)
    env = gym.make("FlexArm-v0")
    for policy in (TimeOptimalTracking.for_env(env), NonlinearMPC.for_env(env)):
        m, r = rollout_metrics(policy, env)
        assert policy.last_info["plan_fallback"] and "IPOPT gave up" in policy.last_info["plan_status"]
        assert r["solver_fallbacks"] == r["torque"].size - 1  # every step, counted
        assert np.all(np.isfinite(r["torque"])) and np.abs(r["torque"]).max() <= 20.0
    env.close()


def test_nmpc_rejects_bad_settings():
    with pytest.raises(ValueError, match="horizon"):
        NonlinearMPC(horizon=0)
    with pytest.raises(ValueError, match="unknown NMPC solver 'acados'"):
        NonlinearMPC(solver="acados")
    with pytest.raises(ValueError, match="measurement_noise"):
        TimeOptimalTracking(measurement_noise=-1.0)
    with pytest.raises(ValueError, match="identify_time"):
        TimeOptimalTracking(identify_time=0.0123)
    with pytest.raises(ValueError, match="tip_bound"):
        TimeOptimalTracking(tip_bound=0.0)
    with pytest.raises(ValueError, match="increasing masses"):
        TimeOptimalTracking(payloads=(0.2, 0.1))
    with pytest.raises(ValueError, match="env observes 4"):
        TimeOptimalTracking.for_env(gym.make("FlexArm-v0", n_modes=4))


def test_torque_law_runs_in_simulate_at_its_period_only():
    from flexarm_env.simulation import simulate

    law = TimeOptimalTracking(payloads=None)
    r = simulate(law, 1.0, control_dt=law.control_dt)
    m = step_metrics(r.t, r.theta, r.tip_deflection, r.torque, STEP, 0.0, 20.0)
    assert m["settling_time"] <= 0.60 and m["peak_tip_deflection"] <= 0.060
    with pytest.raises(ValueError, match="sampled every control_dt = 0.005 s"):
        simulate(law, 0.1, control_dt=0.001)
    with pytest.raises(ValueError, match="tip_limit"):
        NonlinearMPC(tip_limit=-1.0)
    with pytest.raises(ValueError, match="torque_margin"):
        TimeOptimalTracking(torque_margin=1.5)


def test_nmpc_real_time_iteration_agrees_with_the_converged_solve():
    """solver='sqp' with one QP per period (the real-time iteration) against IPOPT to
    convergence, over the first periods after the opening."""
    env = gym.make("FlexArm-v0")
    policies = [NonlinearMPC.for_env(env, payloads=None), NonlinearMPC.for_env(env, payloads=None, solver="sqp",
                                                                              max_iterations=1)]
    torques = []
    for policy in policies:
        obs, _ = env.reset(seed=0)
        state, start, us = None, np.ones(1, dtype=bool), []
        for _ in range(20):
            action, state = policy.predict(obs, state=state, episode_start=start)
            start[:] = False
            obs, *_ = env.step(action)
            us.append(float(action[0]) * 20.0)
            assert not policy.last_info["nmpc_fallback"]
        torques.append(us)
    assert np.abs(np.subtract(*torques)).max() < 0.5  # N m
    env.close()


@pytest.mark.slow
def test_nmpc_episode_meets_the_goal_and_reports_its_solves():
    env = gym.make("FlexArm-v0")
    nmpc = make_controller("nmpc", env)
    m, r = rollout_metrics(nmpc, env)
    assert m["settling_time"] <= 0.60 and m["peak_tip_deflection"] <= 0.061
    assert r["solver_fallbacks"] == 0 and len(nmpc.solve_times) == r["torque"].size - 1 - nmpc.identify_index
    env.close()


def test_evaluate_counts_the_fallbacks():
    from agents.evaluate import evaluate
    from agents.policies import PolicySpec

    rows, _ = evaluate([PolicySpec("time_optimal", "controller")], ["nominal"])
    assert rows[0]["solver_fallbacks"] == 0 and rows[0]["settling_time"] <= 0.60


def test_solution_is_frozen_and_checked():
    with pytest.raises(ValueError, match="inconsistent"):
        time_optimal_module.TimeOptimalSlew.from_arrays(
            {**solve_time_optimal(params=ArmParameters(n_modes=1), cache=False).to_arrays(), "method": "magic"})
    s = solve_time_optimal(params=ArmParameters(n_modes=1), cache=False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.step = 1.0
    assert s.average_torque(0.0, s.t_final) == pytest.approx(np.sum(s.torques * np.diff(s.edges)) / s.t_final)
    with pytest.raises(ValueError, match="t1 > t0"):
        s.average_torque(0.1, 0.1)
