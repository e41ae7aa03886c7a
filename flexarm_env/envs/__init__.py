"""Gymnasium environments of flexarm; ``register_envs`` adds them to Gymnasium's registry."""

from __future__ import annotations

import math

__all__ = ["register_envs", "ENV_ID", "VARIANTS", "TASK_FAMILY", "UNMODELLED_MODES", "TWO_LINK_ENV_ID",
           "TWO_LINK_VARIANTS", "TWO_LINK_GOALS"]

ENV_ID = "FlexArm-v0"
#: The two-link arm (De Luca and Siciliano's), and its goal-conditioned variant.
TWO_LINK_ENV_ID = "FlexArm2-v0"
#: FlexArm2Goals-v0: target joint angles drawn in +-90 degrees for both joints at every reset.
TWO_LINK_GOALS = {"target_range": ((-math.pi / 2, math.pi / 2), (-math.pi / 2, math.pi / 2))}
TWO_LINK_VARIANTS = {"FlexArm2Goals-v0": TWO_LINK_GOALS}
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
    from .two_link_config import MAX_EPISODE_STEPS as TWO_LINK_STEPS

    for env_id, kwargs in {TWO_LINK_ENV_ID: {}, **TWO_LINK_VARIANTS}.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="flexarm_env.envs.two_link:FlexArm2Env",
                         vector_entry_point="flexarm_env.envs.two_link_vector:FlexArm2VectorEnv",
                         max_episode_steps=TWO_LINK_STEPS, kwargs=dict(kwargs))
    for env_id, kwargs in VARIANTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="flexarm_env.envs.flexarm:FlexArmEnv",
                         vector_entry_point="flexarm_env.envs.vector:FlexArmVectorEnv",
                         max_episode_steps=MAX_EPISODE_STEPS, kwargs=dict(kwargs))
