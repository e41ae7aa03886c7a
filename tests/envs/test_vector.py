"""The batched FlexArm-v0 against N single envs, and under SB3."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import flexarm_env  # noqa: F401
from flexarm_env.envs.flexarm import FlexArmEnv
from flexarm_env.envs.vector import FlexArmVectorEnv

N = 5


def compare(kwargs, mode, steps, actions_fn, seed=3):
    batched = FlexArmVectorEnv(N, autoreset_mode=mode, **kwargs)
    single = SyncVectorEnv([lambda: FlexArmEnv(**kwargs) for _ in range(N)], autoreset_mode=mode)
    o1, i1 = batched.reset(seed=seed)
    o2, i2 = single.reset(seed=seed)
    np.testing.assert_allclose(o1, o2, rtol=0, atol=1e-12)
    ends = 0
    for k in range(steps):
        a = actions_fn(k)
        r1, r2 = batched.step(a), single.step(a)
        np.testing.assert_allclose(r1[0], r2[0], rtol=0, atol=1e-12, err_msg=f"obs, step {k}")
        np.testing.assert_allclose(r1[1], r2[1], rtol=0, atol=1e-12, err_msg=f"reward, step {k}")
        np.testing.assert_array_equal(r1[2], r2[2])
        np.testing.assert_array_equal(r1[3], r2[3])
        for key in ("theta", "tip_deflection", "torque", "payload_mass", "reward_termination"):
            np.testing.assert_allclose(r1[4][key], r2[4][key], rtol=0, atol=1e-12, err_msg=key)
        if mode == AutoresetMode.SAME_STEP and (r1[2] | r1[3]).any():
            done = r1[2] | r1[3]
            for i in np.flatnonzero(done):
                np.testing.assert_allclose(r1[4]["final_obs"][i], r2[4]["final_obs"][i], atol=1e-12)
        assert r1[0] in batched.observation_space
        ends += int((r1[2] | r1[3]).sum())
    return ends


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("observation", ["state", "sensors"])
def test_matches_single_envs_across_autoresets(mode, observation):
    kwargs = dict(horizon=0.25, payload_mass_range=(0.0, 0.3), payload_inertia_range=(0.0, 0.003),
                  observation_noise=0.01, observation=observation)
    rng = np.random.default_rng(0)
    ends = compare(kwargs, mode, 160, lambda k: rng.uniform(-1, 1, (N, 1)).astype(np.float32))
    assert ends >= 2 * N  # several autoresets of every sub-environment


def test_a_simulation_error_in_one_env_does_not_disturb_the_others():
    kwargs = dict(max_torque=1e6, dt=1e-2, control_dt=5e-2, horizon=0.5)  # Newton fails at full torque
    actions = np.zeros((N, 1), dtype=np.float32)
    actions[2] = 1.0  # only env 2 gets the absurd torque

    batched = FlexArmVectorEnv(N, **kwargs)
    batched.reset(seed=0)
    obs, r, term, trunc, info = batched.step(actions)
    assert term.tolist() == [False, False, True, False, False]
    assert info["simulation_error"][2] and not any(info["simulation_error"][[0, 1, 3, 4]])
    ends = compare(kwargs, AutoresetMode.NEXT_STEP, 40, lambda k: actions)
    assert ends >= N


def test_partial_reset_with_reset_mask():
    v = FlexArmVectorEnv(3, observation_noise=0.01)
    obs0, _ = v.reset(seed=1)
    for _ in range(10):
        obs, *_ = v.step(np.full((3, 1), 0.5, dtype=np.float32))
    mask = np.array([False, True, False])
    obs2, info = v.reset(options={"reset_mask": mask, "target": 1.0})
    np.testing.assert_array_equal(obs2[[0, 2]], obs[[0, 2]])
    assert info["_theta"].tolist() == [False, True, False] and info["target"][1] == 1.0
    with pytest.raises(ValueError, match="reset_mask"):
        v.reset(options={"reset_mask": np.zeros(3, dtype=bool)})


def test_make_vec_and_spaces():
    v = gym.make_vec("FlexArm-v0", num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(v.unwrapped, FlexArmVectorEnv)
    assert v.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert v.observation_space.shape == (4, 8) and v.action_space.shape == (4, 1)
    obs, info = v.reset(seed=0)
    assert obs.dtype == np.float32 and obs in v.observation_space
    with pytest.raises(ValueError, match="finite"):
        v.step(np.array([[0.0], [np.nan], [0.0], [0.0]], dtype=np.float32))
    with pytest.raises(ValueError, match="lagrange"):
        FlexArmVectorEnv(2, model="lagrange")
    with pytest.raises(ValueError, match="num_envs"):
        FlexArmVectorEnv(0)


def test_sb3_adapter_infos_and_ppo_smoke_training():
    from stable_baselines3 import PPO

    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    venv = FlexArmSB3VecEnv(4, horizon=0.05)
    venv.seed(7)
    obs = venv.reset()
    assert obs.shape == (4, 8)
    for _ in range(10):
        obs, rewards, dones, infos = venv.step(np.zeros((4, 1), dtype=np.float32))
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)  # 10 steps = the horizon
    assert all(i["terminal_observation"].shape == (8,) for i in infos)
    model = PPO("MlpPolicy", FlexArmSB3VecEnv(4), n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16]})
    model.learn(256)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 1)
