"""Gymnasium environments of flexarm; ``register_envs`` adds them to Gymnasium's registry."""

from __future__ import annotations

import math

__all__ = ["register_envs", "ENV_ID", "VARIANTS", "TASK_FAMILY", "UNMODELLED_MODES", "CHAIN_ENVS"]

ENV_ID = "FlexArm-v0"
#: The reach on a flexible chain, one registration per arm (a key of flexarm_env.tasks.reach.REACH_ARMS) or
#: variant: id -> the keyword arguments it is made with. FlexArm2Goals-v0 draws the target joint angles
#: in +-90 degrees for both joints at every reset.
CHAIN_ENVS = {
    "FlexArm2-v0": {"arm": "two-link"},
    "FlexArm2Goals-v0": {"arm": "two-link", "target_range": ((-math.pi / 2, math.pi / 2),) * 2},
    "FlexArm3-v0": {"arm": "three-link"},
}
#: The task family: slews of 15 to 180 degrees either way from a start anywhere in +-180
#: degrees, the payload drawn in 0-0.3 kg (every draw from the env's np_random).
TASK_FAMILY = {"step_range": (math.radians(15.0), math.pi), "step_sign": "either",
               "initial_angle_range": (-math.pi, math.pi), "payload_mass_range": (0.0, 0.3)}
#: A plant richer than the observation: four bending modes simulated (5.1, 32.7, 85.5 and
#: 156.5 Hz for the paper's arm), the first two observed.
UNMODELLED_MODES = {"n_modes": 4, "observed_modes": 2}
#: Registered variants of FlexArm-v0: id -> the keyword arguments it is made with.
VARIANTS = {
    "FlexArmTargets-v0": TASK_FAMILY,
    "FlexArmUnmodelled-v0": UNMODELLED_MODES,
    "FlexArmTargetsUnmodelled-v0": {**TASK_FAMILY, **UNMODELLED_MODES},
}


def register_envs() -> None:
    import gymnasium as gym

    from .task import MAX_EPISODE_STEPS

    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="flexarm_env.envs.flexarm:FlexArmEnv",
            vector_entry_point="flexarm_env.envs.vector:FlexArmVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,  # the default horizon / control_dt
        )
    from ..tasks.reach import REACH_ARMS

    for env_id, kwargs in CHAIN_ENVS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="flexarm_env.envs.chain:ChainEnv",
                         vector_entry_point="flexarm_env.envs.chain_vector:ChainVectorEnv",
                         max_episode_steps=REACH_ARMS[kwargs["arm"]].max_episode_steps, kwargs=dict(kwargs))
    for env_id, kwargs in VARIANTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="flexarm_env.envs.flexarm:FlexArmEnv",
                         vector_entry_point="flexarm_env.envs.vector:FlexArmVectorEnv",
                         max_episode_steps=MAX_EPISODE_STEPS, kwargs=dict(kwargs))
