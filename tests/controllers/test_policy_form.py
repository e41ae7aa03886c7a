"""Controllers as SB3 policies on FlexArm-v0: the same numbers as the torque-law form."""

import math

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401
from controllers import make_controller
from controllers.metrics import step_metrics
from flexarm_env.simulation import simulate


def run_episode(env, policy):
    obs, info = env.reset(seed=0)
    state, start = None, np.ones(1, dtype=bool)
    rec = {"t": [0.0], "theta": [info["theta"]], "tip": [info["tip_deflection"]], "torque": [], "reward": []}
    done = False
    while not done:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, r, term, trunc, info = env.step(action)
        rec["torque"].append(info["torque"])
        rec["reward"].append(r)
        rec["t"].append(info["time"])
        rec["theta"].append(info["theta"])
        rec["tip"].append(info["tip_deflection"])
        done = term or trunc
    rec["torque"].append(rec["torque"][-1])
    return {k: np.array(v) for k, v in rec.items()}


@pytest.mark.parametrize("name", ["fl", "composite", "zvd"])
def test_predict_on_the_env_matches_the_torque_law_in_simulate(name):
    env = gym.make("FlexArm-v0")
    policy = make_controller(name, env)
    ep = run_episode(env, policy)
    ref = simulate(make_controller(name), 3.0, "mbd", "hht", 1e-3, control_dt=5e-3)
    # float32 observations are the only difference between the two paths
    np.testing.assert_allclose(ep["theta"], ref.theta[::5], atol=1e-5)
    np.testing.assert_allclose(ep["tip"], ref.tip_deflection[::5], atol=1e-5)


@pytest.mark.parametrize("name", ["composite", "zvd"])
def test_evaluate_policy_returns_the_episode_return(name):
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    env = gym.make("FlexArm-v0")
    policy = make_controller(name, env)
    ep = run_episode(env, policy)
    m = step_metrics(ep["t"], ep["theta"], ep["tip"], ep["torque"], math.pi / 2, 0.0, 20.0, rewards=ep["reward"])
    mean, std = evaluate_policy(policy, Monitor(gym.make("FlexArm-v0")), n_eval_episodes=2, deterministic=True)
    assert mean == pytest.approx(m["episode_return"], rel=1e-6) and std == pytest.approx(0.0, abs=1e-6)


def test_controller_keeps_its_nominal_model_whatever_the_env():
    env = gym.make("FlexArm-v0", payload_mass_range=(0.25, 0.3))
    policy = make_controller("composite", env)
    assert policy.model.params.payload_mass == 0.1  # never the env's true payload
    env.reset(seed=0)
    assert env.unwrapped.physics.params.payload_mass >= 0.25


def test_batched_predict():
    env = gym.make("FlexArm-v0")
    policy = make_controller("fl", env)
    obs, _ = env.reset(seed=0)
    single, _ = policy.predict(obs)
    batch, state = policy.predict(np.stack([obs, obs]))
    assert single.shape == (1,) and batch.shape == (2, 1) and state.shape == (2, 2)
    np.testing.assert_array_equal(batch[0], single)
    with pytest.raises(ValueError, match="observation"):
        make_controller("fl", gym.make("FlexArm-v0", observation="sensors"))
