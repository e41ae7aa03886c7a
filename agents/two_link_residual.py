"""Residual RL on the two-link arm: ``FlexArm2Residual-v0`` is FlexArm2-v0 whose action a in
[-1, 1]^2 corrects a classical controller's normalized torques (composite control by default):

    torques = max_torque * clip(u_base(obs) + residual_bound * a, -1, 1)   (per joint).

At a = 0 it behaves exactly as its base. ``residual_weight`` v adds ``-v |a|^2`` to the reward
(``info["reward_residual"]``: a correction must pay for itself); the observation is FlexArm2-v0's
with the base's two normalized torques appended (the base depends on the target, which a
goal-conditioned agent sees in the observation anyway).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import flexarm_env  # noqa: F401  (registers FlexArm2-v0, whose episode length this env keeps)
from controllers.registry import controllers_for, make_controller
from flexarm_env.envs.two_link import FlexArm2Env
from flexarm_env.validation import real, real_array

__all__ = ["TwoLinkResidual", "make_two_link_residual_env", "TWO_LINK_RESIDUAL_ID", "register"]

TWO_LINK_RESIDUAL_ID = "FlexArm2Residual-v0"


class TwoLinkResidual(gym.Wrapper):
    """The residual env of the two-link arm (see the module docstring)."""

    def __init__(self, env: gym.Env, residual_bound: float = 0.25, base: str = "composite",
                 residual_weight: float = 0.0):
        super().__init__(env)
        self.residual_bound = real("residual_bound", residual_bound, 0.0, 2.0, low_open=True)
        self.residual_weight = real("residual_weight", residual_weight, 0.0, 1e6)
        bases = controllers_for("two-link")
        if base not in bases:
            raise ValueError(f"base must be one of {', '.join(bases)}, got {base!r}")
        self.controller = make_controller(base, env)
        inner = env.observation_space
        self.observation_space = gym.spaces.Box(np.append(inner.low, [-1.0, -1.0]).astype(np.float32),
                                                np.append(inner.high, [1.0, 1.0]).astype(np.float32),
                                                dtype=np.float32)
        self._base = None

    def _observe(self, obs):
        self._base, _ = self.controller.predict(obs)
        self._base = np.asarray(self._base, dtype=np.float64)
        return np.concatenate([obs, self._base.astype(np.float32)])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self._observe(obs), info

    def step(self, action):
        a = real_array("action", action, "two finite numbers")
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be two finite numbers, got {action!r}")
        if self._base is None:
            raise gym.error.ResetNeeded("call reset before step")
        a = np.clip(a, -1.0, 1.0)
        total = np.clip(self._base + self.residual_bound * a, -1.0, 1.0)
        base = self._base
        obs, reward, terminated, truncated, info = self.env.step(total.astype(np.float32))
        info["base_torques"] = base * self.controller.max_torque
        info["reward_residual"] = -self.residual_weight * float(a @ a)
        return self._observe(obs), float(reward) + info["reward_residual"], terminated, truncated, info


def make_two_link_residual_env(residual_bound: float = 0.25, base: str = "composite", residual_weight: float = 0.0,
                               render_mode=None, **kwargs) -> gym.Env:
    """Entry point of FlexArm2Residual-v0; ``kwargs`` go to FlexArm2Env (state observation only)."""
    if kwargs.get("observation", "state") != "state":
        raise ValueError("FlexArm2Residual-v0's base controller acts on the state observation (observation='state')")
    return TwoLinkResidual(FlexArm2Env(render_mode=render_mode, **kwargs), residual_bound, base, residual_weight)


def register() -> None:
    if TWO_LINK_RESIDUAL_ID not in gym.registry:
        steps = gym.spec("FlexArm2-v0").max_episode_steps
        gym.register(id=TWO_LINK_RESIDUAL_ID, entry_point="agents.two_link_residual:make_two_link_residual_env",
                     max_episode_steps=steps)
