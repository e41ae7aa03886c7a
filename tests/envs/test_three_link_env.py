"""FlexArm3-v0: the three-link arm from its description runs through the same env, batched env and checkers."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import flexarm_env  # noqa: F401
from flexarm_env.envs.chain import ChainEnv
from flexarm_env.envs.chain_vector import ChainVectorEnv
from flexarm_env.model.arms import THREE_LINK


def _smooth_actions(n, seed=0):
    rng = np.random.default_rng(seed)
    a = np.zeros((n, 3))
    for k in range(1, n):
        a[k] = 0.9 * a[k - 1] + 0.3 * rng.normal(size=3)
    return np.clip(a, -1.0, 1.0).astype(np.float32)


@pytest.mark.parametrize("kwargs", [{}, {"observation": "sensors"}], ids=["state", "sensors"])
def test_gymnasium_and_sb3_checkers_pass(kwargs):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("FlexArm3-v0", **kwargs)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped)
    assert env.action_space.shape == (3,) and env.spec.max_episode_steps == 1000
    assert env.unwrapped.config.params == THREE_LINK
    # 3 errors, 3 rates, 6 modes, 6 modal rates, 3 tips, 3 targets; or 5 sensor channels per joint
    assert env.observation_space.shape == ((24,) if not kwargs else (15,))


def test_info_reads_the_arm_as_the_multibody_system_does():
    env = gym.make("FlexArm3-v0").unwrapped
    env.reset(seed=0)
    system, sim = env.system, env.simulator
    for a in _smooth_actions(80):
        _, reward, terminated, truncated, info = env.step(a)
        assert not (terminated or truncated)
        joints = [system.joint_angle(name, sim.q, sim.qd) for name in ("shoulder", "elbow", "wrist")]
        np.testing.assert_allclose(info["joint_angles"], [j[0] for j in joints], atol=1e-14)
        np.testing.assert_allclose(info["joint_rates"], [j[1] for j in joints], atol=1e-13)
        np.testing.assert_allclose(info["tip_position"], system.point_position("link3", 0.5, sim.q), atol=1e-14)
        tips = [system.point_data(f"link{k}", 0.5).S @ sim.q[system.modal_slice(f"link{k}")] for k in (1, 2, 3)]
        np.testing.assert_allclose(info["tip_deflections"], tips, atol=1e-15)
        terms = [info[f"reward_{k}"] for k in ("angle", "tip", "rate", "torque", "settle")]
        assert reward == pytest.approx(sum(terms) + info["reward_termination"], rel=1e-12)
        np.testing.assert_allclose(info["torques"], np.clip(a, -1, 1) * np.array([0.3, 0.15, 0.05]))
    decoded = env.observation_spec.decode(env.step(np.zeros(3, dtype=np.float32))[0])
    assert decoded["wrist_error"] == pytest.approx(env.task.readout[2] - math.pi / 6, abs=1e-6)
    assert decoded["link3_tip_deflection"] == pytest.approx(env.task.readout[8], abs=1e-8)


def test_the_reset_puts_the_arm_at_rest_at_its_joint_angles():
    env = gym.make("FlexArm3-v0").unwrapped
    angles = (0.4, -1.1, 2.0)
    _, info = env.reset(options={"initial": angles})
    np.testing.assert_allclose(info["joint_angles"], angles, atol=1e-14)
    assert env.simulator.constraint_residual() < 1e-12
    tip = np.zeros(2)
    alpha = 0.0
    for angle in angles:  # the straight links' tip, by hand
        alpha += angle
        tip += 0.5 * np.array([math.cos(alpha), math.sin(alpha)])
    np.testing.assert_allclose(info["tip_position"], tip, atol=1e-14)
    with pytest.raises(ValueError, match=r"options\['target'\] must be 3 joint angles \(shoulder, elbow, wrist\)"):
        env.reset(options={"target": (0.1, 0.2)})
    with pytest.raises(ValueError, match="params has 2 links; the three-link arm has 3"):
        ChainEnv(arm="three-link", params=flexarm_env.model.TwoLinkParameters())
    with pytest.raises(ValueError, match=r"action must have shape \(3,\)"):
        env.step(np.zeros(2))


def test_the_batched_env_is_three_single_envs_bit_for_bit():
    N, steps = 3, 30
    actions = np.stack([_smooth_actions(steps, seed=s) for s in range(N)], axis=1)
    venv = gym.make_vec("FlexArm3-v0", num_envs=N, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, ChainVectorEnv)
    obs, _ = venv.reset(seed=10)
    singles = [ChainEnv(arm="three-link") for _ in range(N)]
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=10 + i)[0])
    for k in range(steps):
        o, r, te, tr, info = venv.step(actions[k])
        for i, env in enumerate(singles):
            so, sr, ste, _, sinfo = env.step(actions[k, i])
            np.testing.assert_array_equal(o[i], so)
            assert r[i] == sr and te[i] == ste
            np.testing.assert_array_equal(info["joint_angles"][i], sinfo["joint_angles"])
    venv.close()


def test_rendered():
    env = gym.make("FlexArm3-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.ones(3, dtype=np.float32))
    frame = env.render()
    assert frame.shape == (500, 500, 3) and frame.dtype == np.uint8 and frame.min() < 100
