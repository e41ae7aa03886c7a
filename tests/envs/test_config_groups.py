"""The configurations are typed groups, built from the envs' flat keyword arguments and back."""

import dataclasses
import inspect
import math

import gymnasium as gym
import pytest

from flexarm_env.envs.chain import ChainEnv
from flexarm_env.envs.chain_config import ChainConfig, ChainPhysicsConfig, ReachTaskConfig
from flexarm_env.envs.config import ArmPhysicsConfig, FlexArmConfig, ObservationConfig, RenderingConfig
from flexarm_env.envs.flexarm import FlexArmEnv
from flexarm_env.model.arms import THREE_LINK
from flexarm_env.tasks.reach import REACH_ARMS


@pytest.mark.parametrize("config_class", [FlexArmConfig, ChainConfig])
def test_every_argument_belongs_to_one_group_and_round_trips(config_class):
    groups = [f.name for f in dataclasses.fields(config_class)]
    assert groups == ["physics", "task", "observation", "rendering"]
    table = config_class.argument_fields()
    assert len(table) == len(set(table))  # no argument in two groups
    config = config_class()
    assert config_class.from_arguments(**config.arguments()) == config
    for name, (group, field, _, doc) in table.items():
        assert doc, name
        if group is not None:
            assert getattr(getattr(config, group), field) == config.arguments()[name]


def test_the_env_signature_lists_the_flat_arguments():
    for env_class, config_class in ((FlexArmEnv, FlexArmConfig), (ChainEnv, ChainConfig)):
        names = list(inspect.signature(env_class).parameters)
        assert names == ["render_mode", *config_class.argument_fields(), "config"]


def test_a_chain_config_takes_the_arms_defaults_where_the_task_leaves_none():
    config = ChainConfig.from_arguments(arm="three-link")
    arm = REACH_ARMS["three-link"]
    assert config.params == THREE_LINK and config.task.target == tuple(arm.target)
    assert config.task.max_torque == tuple(arm.max_torque) and config.task.initial == (0.0, 0.0, 0.0)
    assert (config.dt, config.control_dt, config.substeps) == (arm.dt, arm.control_dt, 5)
    assert ChainConfig(physics=ChainPhysicsConfig(arm="three-link")) == config  # the groups, directly
    stiff = config.replace(geometric_stiffening=False)
    assert not stiff.params.geometric_stiffening and stiff.params.lengths == THREE_LINK.lengths
    with pytest.raises(ValueError, match="max_torque must be 3 torques"):
        config.replace(max_torque=(0.3, 0.1))
    with pytest.raises(ValueError, match="observed_modes"):
        ChainConfig.from_arguments(observed_modes=1)
    with pytest.raises(ValueError, match=r"target\[0\]"):
        ReachTaskConfig(target=(7.0, 0.0)).for_arm("two-link", ("shoulder", "elbow"))


def test_each_group_checks_its_fields_at_construction():
    for make, match in ((lambda: ArmPhysicsConfig(model="ode"), "model"),
                        (lambda: ArmPhysicsConfig(dt=-1.0), "dt"),
                        (lambda: ObservationConfig(kind="pixels"), "observation"),
                        (lambda: ObservationConfig(noise=math.inf), "observation_noise"),
                        (lambda: RenderingConfig(exaggeration=0.0), "render_exaggeration"),
                        (lambda: ChainPhysicsConfig(arm="four-link"), "arm"),
                        (lambda: FlexArmConfig(task="fast"), "task must be a SlewTaskConfig")):
        with pytest.raises(ValueError, match=match):
            make()
    with pytest.raises(ValueError, match="observed_modes"):  # across groups: at most the simulated modes
        FlexArmConfig(observation=ObservationConfig(observed_modes=3))
    with pytest.raises(TypeError, match="unknown argument"):
        gym.make("FlexArm3-v0", payload_mass_range=(0.0, 0.3))  # the slew's argument, not the reach's
