"""Agents on the two-link arm: the residual env, its evaluation cases and metrics, the sweep's arm checks."""

import math

import gymnasium as gym
import numpy as np
import pytest

import agents  # noqa: F401 - registers FlexArm2Residual-v1
import flexarm_env  # noqa: F401
from agents.config import ConfigError
from agents.evaluate import CASES, evaluate, rollout, run_metrics
from agents.policies import controller_spec
from agents.sweep.config import parse_sweep_config
from controllers.chain import ChainComposite


def test_the_residual_env_at_zero_correction_is_its_base_controller():
    plain = gym.make("FlexArm2-v0").unwrapped
    base = ChainComposite.for_env(plain)
    residual = gym.make("FlexArm2Residual-v1", residual_weight=0.1)
    obs_p, _ = plain.reset(seed=0)
    obs_r, _ = residual.reset(seed=0)
    assert residual.observation_space.shape == (plain.observation_space.shape[0] + 2,)
    assert residual.observation_space.contains(obs_r)
    for _ in range(60):
        action, _ = base.predict(obs_p)
        np.testing.assert_allclose(obs_r[-2:], action, rtol=1e-6)  # the base's action, observed
        obs_p, r_p, _, _, info_p = plain.step(action)
        obs_r, r_r, _, _, info_r = residual.step(np.zeros(2))
        np.testing.assert_array_equal(obs_r[:-2], obs_p)
        assert r_r == r_p and info_r["reward_residual"] == 0.0
    np.testing.assert_allclose(info_r["base_torques"], info_p["torques"])
    _, _, _, _, info = residual.step(np.ones(2))
    assert info["reward_residual"] == pytest.approx(-0.2)


@pytest.mark.parametrize("kwargs, message", [
    ({"base": "zvd"}, "base must be one of"),
    ({"residual_bound": 0.0}, "residual_bound"),
    ({"residual_weight": -1.0}, "residual_weight"),
    ({"observation": "sensors"}, "state observation"),
])
def test_bad_residual_arguments_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("FlexArm2Residual-v1", **kwargs)


def test_residual_actions_are_checked():
    from agents.residual import make_residual_env

    env = make_residual_env("FlexArm2-v0", observe_base=True, observe_time=False)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2))
    env.reset(seed=0)
    for bad in ([0.1], [math.nan, 0.0]):
        with pytest.raises(ValueError, match="two finite numbers"):
            env.step(bad)


def test_two_link_cases_and_metrics_through_flexarm_evaluate():
    rows, series = evaluate([controller_spec("two_link_composite")], ["two_link"])
    (row,) = rows
    assert row["case"] == "two_link" and row["policy"] == "two_link_composite"
    assert row["settling_time"] == pytest.approx(6.92, abs=0.011)  # controllers' bar test: 6.92 s
    assert row["peak_tip_deflection"] == pytest.approx(row["shoulder_peak_tip_deflection"])  # link 1's is the larger
    assert row["elbow_peak_tip_deflection"] < row["shoulder_peak_tip_deflection"]
    assert len(CASES["two_link_goals"]) == 6
    # run_metrics of a rollout is the arm's: its settling time equals the joints' joint settle
    env = gym.make("FlexArm2-v0")
    run = rollout(ChainComposite.for_env(env), env, seed=0)
    m = run_metrics(run)
    assert m["settling_time"] == row["settling_time"] and m["episode_return"] == pytest.approx(row["episode_return"])
    assert m["settling_time"] >= max(m["shoulder_settling_time"], m["elbow_settling_time"]) - 1e-12


def _config(**overrides):
    raw = {"name": "t", "algos": ["sac"], "seeds": [0], "env_ids": ["FlexArm2-v0"], "cases": ["two_link_goals"],
           "controllers": ["two_link_composite"], "hyperparams": {"sac": {"n_timesteps": 100}}}
    raw.update(overrides)
    return parse_sweep_config(raw, "test")


def test_a_sweep_is_of_one_arm():
    config = _config()
    assert config.cases == ("two_link", "two_link_goals")  # the two-link nominal move comes first
    with pytest.raises(ConfigError, match="mixes the one-link and the two-link arm"):
        _config(env_ids=["FlexArm2-v0", "FlexArm-v0"])
    with pytest.raises(ConfigError, match="not of the arm"):
        _config(cases=["targets"])
    with pytest.raises(ConfigError, match="not of the arm"):
        _config(controllers=["composite"])
    with pytest.raises(ConfigError, match="not of the arm"):
        _config(env_ids=["FlexArm-v0"], cases=["nominal"], controllers=["two_link_pd"])
    with pytest.raises(ConfigError, match="unknown controller"):
        controller_spec("two_link_lqr")


def test_flexarm_evaluate_runs_the_two_link_cases_and_draws_them(tmp_path, capsys):
    from agents.evaluate import main

    main(["--controllers", "two_link_pd", "--cases", "two_link", "--out", str(tmp_path)])
    assert "two_link_pd" in capsys.readouterr().out
    assert (tmp_path / "two_link.png").is_file() and (tmp_path / "metrics.csv").is_file()


def test_each_policy_runs_the_cases_of_its_own_arm():
    """flexarm evaluate's default is every case: a one-link policy runs FlexArm-v0's, a two-link one its own."""
    rows, series = evaluate([controller_spec("pd"), controller_spec("two_link_pd")], ["nominal", "two_link"])
    assert sorted((r["policy"], r["case"]) for r in rows) == [("pd", "nominal"), ("two_link_pd", "two_link")]
    rows, series = evaluate([controller_spec("pd")], ["nominal", "two_link", "two_link_goals"])
    assert {r["case"] for r in rows} == {"nominal"} and set(series) == {"nominal"}
