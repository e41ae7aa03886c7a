"""Gymnasium environments of flexarm; ``register_envs`` adds them to Gymnasium's registry."""

from __future__ import annotations

__all__ = ["register_envs", "ENV_ID"]

ENV_ID = "FlexArm-v0"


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
