"""Residual RL on top of composite control: the agent adds a bounded correction.

``FlexArmResidual-v0`` is FlexArm-v0 whose action a in [-1, 1] is added to the composite
controller's normalized torque after scaling by ``residual_bound``:

    torque = max_torque * clip(u_composite(obs) + residual_bound * a, -1, 1).

At a = 0 the env behaves exactly like composite control, so learning starts from a policy
that already settles the slew and only has to find what improves it. The controller is
built from its own nominal model, like every classical baseline.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from controllers import make_controller
from flexarm_env.envs.flexarm import FlexArmEnv

__all__ = ["ResidualComposite", "make_residual_env", "RESIDUAL_ID", "BASES"]

RESIDUAL_ID = "FlexArmResidual-v0"


class ResidualComposite(gym.Wrapper):
    """The residual env: ``torque = max_torque * clip(u_base(obs) + residual_bound * a, -1, 1)``.

    ``action_rate_weight`` w adds the smoothness term ``-w (a_k - a_{k-1})^2`` to the reward
    (``info["reward_action_rate"]``; a_{-1} = 0): it penalises the agent's own step-to-step
    change, not the base controller's planned switches. 0 (the default) leaves the reward
    the env's.
    """

    def __init__(self, env: gym.Env, residual_bound: float = 0.25, controller: str = "composite",
                 action_rate_weight: float = 0.0):
        super().__init__(env)
        if isinstance(residual_bound, bool) or not isinstance(residual_bound, (int, float)) or not (
            math.isfinite(residual_bound) and 0 < residual_bound <= 2
        ):
            raise ValueError(f"residual_bound must be in (0, 2], got {residual_bound!r}")
        if isinstance(action_rate_weight, bool) or not isinstance(action_rate_weight, (int, float)) or not (
            math.isfinite(action_rate_weight) and 0 <= action_rate_weight <= 1e6
        ):
            raise ValueError(f"action_rate_weight must be in [0, 1e6], got {action_rate_weight!r}")
        self.residual_bound = float(residual_bound)
        self.action_rate_weight = float(action_rate_weight)
        self.controller = make_controller(controller, env)
        self._obs = None
        self._state = None
        self._start = np.ones(1, dtype=bool)
        self._last_action = 0.0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs, self._state = obs, None
        self._start = np.ones(1, dtype=bool)
        self._last_action = 0.0
        return obs, info

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.size != 1 or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be one finite number, got {action!r}")
        base, self._state = self.controller.predict(self._obs, self._state, self._start)
        self._start = np.zeros(1, dtype=bool)
        total = np.clip(base.astype(np.float64) + self.residual_bound * np.clip(a, -1.0, 1.0), -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(total.astype(np.float32))
        info["base_torque"] = float(base[0]) * self.controller.max_torque
        action = float(np.clip(a[0], -1.0, 1.0))
        rate = -self.action_rate_weight * (action - self._last_action) ** 2
        self._last_action = action
        info["reward_action_rate"] = rate
        self._obs = obs
        return obs, float(reward) + rate, terminated, truncated, info


#: The classical controllers a residual agent can act on: cheap for any target (the
#: optimal-control ones solve a plan per slew, see controllers.optimal).
BASES = ("composite", "zvd", "zv", "fl", "pd", "time_optimal")


def make_residual_env(residual_bound: float = 0.25, render_mode=None, base: str = "composite",
                      action_rate_weight: float = 0.0, **kwargs) -> gym.Env:
    """Entry point of FlexArmResidual-v0: the agent's action corrects ``base``'s torque
    (a classical controller's name, default composite control), with the smoothness term
    ``action_rate_weight`` (:class:`ResidualComposite`); kwargs go to FlexArmEnv."""
    if base not in BASES:
        raise ValueError(f"base must be one of {', '.join(BASES)}, got {base!r}")
    return ResidualComposite(FlexArmEnv(render_mode=render_mode, **kwargs), residual_bound, controller=base,
                             action_rate_weight=action_rate_weight)


def register() -> None:
    if RESIDUAL_ID not in gym.registry:
        import flexarm_env  # noqa: F401  (registers FlexArm-v0, whose episode length this env keeps)

        steps = gym.spec("FlexArm-v0").max_episode_steps
        gym.register(id=RESIDUAL_ID, entry_point="agents.residual:make_residual_env", max_episode_steps=steps)
