"""One configuration, one task object, one info builder for both envs."""

import dataclasses

import numpy as np
import pytest

from flexarm_env.envs.config import FlexArmConfig, SlewTaskConfig
from flexarm_env.envs.flexarm import FlexArmEnv
from flexarm_env.envs.slew_task import INFO_KEYS, SlewTask
from flexarm_env.envs.vector import FlexArmVectorEnv


class RandomTargetTask(SlewTask):
    """A second task in a few lines: the target drawn in [0.5, 2] rad at every reset."""

    def episode_settings(self, options, rng):
        target, initial, mass, inertia = super().episode_settings(options, rng)
        if "target" not in (options or {}):
            target = float(rng.uniform(0.5, 2.0))
        return target, initial, mass, inertia


class RandomTargetEnv(FlexArmEnv):
    task_class = RandomTargetTask


class RandomTargetVectorEnv(FlexArmVectorEnv):
    env_class = RandomTargetEnv


def _rollout(env, seed, n=20):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for k in range(n):
        obs, r, *_ = env.step(np.array([0.8 if k < 10 else -0.8], dtype=np.float32))
        out.append(obs)
    return np.array(out), info


def test_a_second_task_is_a_new_class_and_runs_in_both_envs_with_the_same_numbers():
    single = RandomTargetEnv()
    batched = RandomTargetVectorEnv(2)
    obs_b, info_b = batched.reset(seed=7)
    s_obs, s_info = single.reset(seed=8)  # sub-environment 1 is seeded 7 + 1
    assert 0.5 <= s_info["target"] <= 2.0 and s_info["target"] == info_b["target"][1]
    np.testing.assert_array_equal(obs_b[1], s_obs)
    for k in range(10):
        a = np.float32(0.5 if k < 5 else -0.5)
        ob, rb, *_ = batched.step(np.full((2, 1), a))
        os_, rs, *_ = single.step(np.array([a]))
        np.testing.assert_array_equal(ob[1], os_)
        assert rb[1] == rs


def test_both_envs_build_info_with_the_same_keys_from_one_builder():
    _, info = FlexArmEnv().reset(seed=0)
    _, infos = FlexArmVectorEnv(3).reset(seed=0)
    assert tuple(info) == INFO_KEYS
    assert tuple(k for k in infos if not k.startswith("_")) == INFO_KEYS
    assert isinstance(info["settled"], bool) and infos["settled"].shape == (3,)


def test_the_env_is_built_from_a_frozen_validated_config():
    config = FlexArmConfig.from_arguments(max_torque=15.0, n_modes=3)
    assert config.params.n_modes == 3 and config.substeps == 5 and config.horizon_steps == 600
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.task.max_torque = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.task = None
    with pytest.raises(ValueError, match="max_torque"):
        FlexArmConfig.from_arguments(max_torque=-1.0)
    with pytest.raises(ValueError, match="max_torque"):
        SlewTaskConfig(max_torque=-1.0)  # each group checks its own fields
    with pytest.raises(TypeError, match="unknown argument.*max_torgue"):
        FlexArmConfig.from_arguments(max_torgue=15.0)
    a, b = FlexArmEnv(config=config), FlexArmEnv(max_torque=15.0, n_modes=3)
    assert a.config == b.config and a.config.task.max_torque == 15.0 and a.params.n_modes == 3
    assert FlexArmConfig.from_arguments(**config.arguments()) == config  # the flat arguments round-trip
    np.testing.assert_array_equal(_rollout(a, 3)[0], _rollout(b, 3)[0])
    with pytest.raises(ValueError, match="either config or keyword"):
        FlexArmEnv(config=config, max_torque=15.0)
    with pytest.raises(ValueError, match="config must be a FlexArmConfig"):
        FlexArmEnv(config={"max_torque": 15.0})
    with pytest.raises(AttributeError):
        a.params = None  # read-only: the configuration is the config's
    variant = FlexArmEnv(config=config.replace(observation="sensors"))
    assert variant.task.sensors is not None and variant.observation_space.shape == (6,)


def _protocol_members():
    from flexarm_env.envs.arm_env import Task

    methods = {name for name, value in vars(Task).items() if callable(value) and not name.startswith("_")}
    return methods, set(Task.__annotations__)


@pytest.mark.parametrize("task_class", ["slew", "reach"])
def test_both_tasks_implement_the_env_protocol(task_class):
    from flexarm_env.envs.reach_task import ReachTask

    cls = {"slew": SlewTask, "reach": ReachTask}[task_class]
    methods, attributes = _protocol_members()
    assert {"start", "advance", "reward", "observation", "episode_info", "frame"} <= methods
    task = cls(cls.config_class())
    for name in methods:
        assert callable(getattr(task, name)), name
    for name in attributes:
        assert hasattr(task, name) or hasattr(cls, name), name


@pytest.mark.parametrize("task_name, kwargs, env_id", [("slew", {}, "FlexArm-v0"),
                                                      ("reach", {"arm": "three-link"}, "FlexArm3-v0")])
def test_the_one_env_class_runs_either_task_as_the_named_envs_do(task_name, kwargs, env_id):
    import gymnasium as gym

    from flexarm_env.envs.arm_env import ArmEnv
    from flexarm_env.envs.reach_task import ReachTask

    task = {"slew": SlewTask, "reach": ReachTask}[task_name]
    generic, named = ArmEnv(task=task, **kwargs), gym.make(env_id).unwrapped
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (15,) + generic.action_space.shape).astype(np.float32)
    for env in (generic, named):
        env.reset(seed=4)
    for a in actions:
        one, two = generic.step(a), named.step(a)
        np.testing.assert_array_equal(one[0], two[0])
        assert one[1] == two[1] and one[2:4] == two[2:4]
        assert one[4].keys() == two[4].keys()
