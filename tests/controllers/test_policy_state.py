"""Controllers used as SB3 models are used: ``a, _ = model.predict(obs)``, no state passed."""

import math

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401
from controllers import make_controller
from controllers.metrics import step_metrics
from controllers.one_link import NEW_EPISODE_JUMP

TARGET = math.pi / 2


def episodes(env, policy, n, stateful, seed=0):
    """``n`` consecutive episodes of one env: series from ``info`` as agents.evaluate.rollout keeps them."""
    obs, info = env.reset(seed=seed)
    state, runs = None, []
    for i in range(n):
        if i:
            obs, info = env.reset()
        start = np.ones(1, dtype=bool)
        rec = {"t": [0.0], "theta": [info["theta"]], "tip": [info["tip_deflection"]], "torque": []}
        done = False
        while not done:
            if stateful:
                action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
                start = np.zeros(1, dtype=bool)
            else:
                action, _ = policy.predict(obs)
            obs, _, term, trunc, info = env.step(action)
            rec["torque"].append(info["torque"])
            rec["t"].append(info["time"])
            rec["theta"].append(info["theta"])
            rec["tip"].append(info["tip_deflection"])
            done = term or trunc
        rec["torque"].append(rec["torque"][-1])
        runs.append({k: np.array(v) for k, v in rec.items()})
    return runs


def settling(run):
    return step_metrics(run["t"], run["theta"], run["tip"], run["torque"], TARGET, 0.0, 20.0)["settling_time"]


def test_zvd_without_state_settles_as_with_state_over_two_episodes():
    env = gym.make("FlexArm-v0")
    plain = episodes(env, make_controller("zvd", env), 2, stateful=False)
    with_state = episodes(env, make_controller("zvd", env), 1, stateful=True)
    assert settling(with_state[0]) == pytest.approx(0.735, abs=1e-9)
    for run in plain:
        assert settling(run) == pytest.approx(0.735, abs=1e-9)
        np.testing.assert_array_equal(run["torque"], with_state[0]["torque"])


@pytest.mark.parametrize("name", ["fl", "composite", "pd", "zv"])
def test_without_state_every_controller_acts_as_with_state(name):
    env = gym.make("FlexArm-v0", horizon=1.0, max_episode_steps=200)
    policy = make_controller(name, env)
    assert policy.time_invariant == (name != "zv")
    plain = episodes(env, policy, 2, stateful=False)
    ref = episodes(env, make_controller(name, env), 2, stateful=True)
    for a, b in zip(plain, ref):
        np.testing.assert_array_equal(a["torque"], b["torque"])


@pytest.mark.parametrize("name", ["fl", "composite", "pd"])
def test_time_invariant_laws_read_neither_time_nor_start(name, rng):
    policy = make_controller(name)
    for _ in range(5):
        theta, rate = rng.uniform(-1, 2), rng.uniform(-3, 3)
        q, qd = rng.normal(0, 0.01, 2), rng.normal(0, 0.1, 2)
        ref = policy.control(0.0, theta, rate, q, qd, TARGET, 0.0)
        assert policy.control(rng.uniform(0, 3), theta, rate, q, qd, TARGET, rng.uniform(-1, 1)) == ref


def encode(env, angle_error=0.0, rate=0.0, q=(0.0, 0.0), q_rate=(0.0, 0.0), tip=0.0, target=TARGET):
    spec = env.unwrapped.observation_spec
    values = np.concatenate([[angle_error, rate], q, q_rate, [tip, target]])
    return (values / spec.scales).astype(np.float32)


def test_a_new_episode_is_seen_in_the_observation():
    env = gym.make("FlexArm-v0")
    policy = make_controller("zvd", env)
    dt = policy.control_dt

    def clock(obs, **kw):
        return policy.predict(obs, **kw)[1][:, 0]

    moving = {"rate": 1.0, "q": (0.01, 0.0), "tip": 0.004}
    assert clock(encode(env, -TARGET)) == pytest.approx(dt)  # the env's starting state
    assert clock(encode(env, -TARGET + 1e-3, **moving)) == pytest.approx(2 * dt)
    assert clock(encode(env, -TARGET + 6e-3, **moving)) == pytest.approx(3 * dt)
    # a new target, an angle jump: new episodes (as with noise, where the start is never exactly at rest)
    assert clock(encode(env, -1.0, target=1.0, **moving)) == pytest.approx(dt)
    assert clock(encode(env, -1.0 + 1e-3, target=1.0, **moving)) == pytest.approx(2 * dt)
    assert clock(encode(env, -0.4, target=1.0, **moving)) == pytest.approx(dt)  # 0.6 rad: more than step / 2
    # now from 0.6 rad to 1: the step is 0.4 rad, the smallest jump NEW_EPISODE_JUMP (0.005 rad the rate explains)
    assert clock(encode(env, -0.4 + 0.005 + 0.9 * NEW_EPISODE_JUMP, target=1.0, **moving)) == pytest.approx(2 * dt)
    assert clock(encode(env, -0.4 + 0.01 + 2.0 * NEW_EPISODE_JUMP, target=1.0, **moving)) == pytest.approx(dt)
    # a stale state passed without episode_start does not run its clock on at the start state
    assert clock(encode(env, -TARGET), state=np.array([[2.0, 0.3]])) == pytest.approx(dt)
    assert clock(encode(env, -TARGET + 1e-3, **moving), state=np.array([[2.0, 0.3]])) == pytest.approx(2.0 + dt)
    # batched: per environment
    start, move = encode(env, -TARGET), encode(env, -TARGET + 1e-3, **moving)
    np.testing.assert_allclose(clock(np.stack([start, start])), [dt, dt])
    np.testing.assert_allclose(clock(np.stack([move, move])), [2 * dt, 2 * dt])
    np.testing.assert_allclose(clock(np.stack([move, move]), episode_start=np.array([False, True])), [3 * dt, dt])
    np.testing.assert_allclose(clock(np.stack([move, start])), [4 * dt, dt])
    with pytest.raises(ValueError, match="episode_start"):
        policy.predict(np.stack([move] * 3))  # three envs after two, none starting
    np.testing.assert_allclose(clock(np.stack([move] * 3), episode_start=np.ones(3, dtype=bool)), [dt] * 3)


@pytest.mark.parametrize("noise", [0.0, pytest.param(0.01, marks=pytest.mark.slow)])
def test_evaluate_policy_on_a_batch_equals_the_loop_without_state(noise):
    from stable_baselines3.common.evaluation import evaluate_policy

    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    def venv():
        v = FlexArmSB3VecEnv(2, observation_noise=noise, payload_mass_range=(0.0, 0.3))
        v.seed(7)
        return v

    returns, _ = evaluate_policy(make_controller("zvd", gym.make("FlexArm-v0")), venv(), n_eval_episodes=4,
                                 deterministic=True, return_episode_rewards=True, warn=False)
    v, policy = venv(), make_controller("zvd", gym.make("FlexArm-v0"))
    obs, running, plain = v.reset(), np.zeros(2), []
    while len(plain) < 4:
        action, _ = policy.predict(obs)
        obs, r, dones, _ = v.step(action)
        running += r
        for i in np.flatnonzero(dones):
            plain.append(running[i])
            running[i] = 0.0
    assert plain == returns
    assert len(set(returns)) == 4  # four different episodes (payloads, noise)
