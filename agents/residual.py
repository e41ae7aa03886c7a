"""Residual RL on top of a classical controller: the agent adds a bounded correction.

``FlexArmResidual-v0`` is FlexArm-v0 whose action a in [-1, 1] is added to a base
controller's normalized torque (``base``: composite control by default) after scaling by
``residual_bound``:

    torque = max_torque * clip(u_base(obs) + residual_bound * a, -1, 1).

At a = 0 the env behaves exactly like its base controller, so learning starts from a policy
that already settles the slew and only has to find what improves it. The controller is
built from its own nominal model, like every classical baseline.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

import flexarm_env  # noqa: F401  (registers FlexArm-v0, whose episode length this env keeps)
from controllers import make_controller
from flexarm_env.envs.flexarm import FlexArmEnv
from flexarm_env.validation import flag, real, real_array

__all__ = ["ResidualComposite", "make_residual_env", "RESIDUAL_ID", "BASES"]

RESIDUAL_ID = "FlexArmResidual-v0"


class ResidualComposite(gym.Wrapper):
    """The residual env: ``torque = max_torque * clip(u_base(obs) + residual_bound * a, -1, 1)``.

    ``action_rate_weight`` w adds the smoothness term ``-w (a_k - a_{k-1})^2`` to the reward
    (``info["reward_action_rate"]``; a_{-1} = 0): it penalises the agent's own step-to-step
    change, not the base controller's planned switches. 0 (the default) leaves the reward
    the env's.

    ``residual_weight`` v adds ``-v a_k^2`` (``info["reward_residual"]``): a correction must
    pay for itself, so that the agent stays at its base (a = 0) where its critic knows no
    better (action regularisation; early critics otherwise drag a good base away).

    ``observe_base=True`` appends to the observation what the agent cannot otherwise know of a
    time-varying base (a shaped slew, a tracked plan) once targets and starts vary: the base's
    normalised torque for this step (in [-1, 1]) and the elapsed fraction of the horizon
    (in [0, 1]), as residual policy learning does (Silver et al. 2018, Johannink et al. 2019).
    """

    def __init__(self, env: gym.Env, residual_bound: float = 0.25, controller: str = "composite",
                 action_rate_weight: float = 0.0, observe_base: bool = False, residual_weight: float = 0.0):
        super().__init__(env)
        if isinstance(residual_bound, bool) or not isinstance(residual_bound, (int, float)) or not (
            math.isfinite(residual_bound) and 0 < residual_bound <= 2
        ):
            raise ValueError(f"residual_bound must be in (0, 2], got {residual_bound!r}")
        self.residual_bound = float(residual_bound)
        self.action_rate_weight = real("action_rate_weight", action_rate_weight, 0.0, 1e6)
        self.residual_weight = real("residual_weight", residual_weight, 0.0, 1e6)
        self.observe_base = flag("observe_base", observe_base)
        self.controller = make_controller(controller, env)
        if self.observe_base:
            inner = env.observation_space
            self.observation_space = gym.spaces.Box(np.append(inner.low, [-1.0, 0.0]).astype(np.float32),
                                                    np.append(inner.high, [1.0, 1.0]).astype(np.float32),
                                                    dtype=np.float32)
        self._horizon = float(env.unwrapped.config.horizon)
        self._state = None
        self._base = None
        self._last_action = 0.0

    def _next_base(self, obs, start: bool):
        """The base's action for the coming step (its policy state advanced), from ``obs``."""
        base, self._state = self.controller.predict(obs, self._state, np.full(1, start))
        self._base = np.asarray(base, dtype=np.float64).reshape(1)

    def _observe(self, obs, time: float):
        if not self.observe_base:
            return obs
        extra = np.array([min(max(self._base[0], -1.0), 1.0), min(time / self._horizon, 1.0)], dtype=np.float32)
        return np.concatenate([obs, extra])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._state = None
        self._last_action = 0.0
        self._next_base(obs, True)
        return self._observe(obs, 0.0), info

    def step(self, action):
        a = real_array("action", action, "one finite number").reshape(-1)
        if a.size != 1 or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be one finite number, got {action!r}")
        if self._base is None:
            raise gym.error.ResetNeeded("call reset before step")
        base = self._base
        total = np.clip(base + self.residual_bound * np.clip(a, -1.0, 1.0), -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(total.astype(np.float32))
        info["base_torque"] = float(base[0]) * self.controller.max_torque
        action = float(np.clip(a[0], -1.0, 1.0))
        rate = -self.action_rate_weight * (action - self._last_action) ** 2
        self._last_action = action
        info["reward_action_rate"] = rate
        size = -self.residual_weight * action**2
        info["reward_residual"] = size
        self._next_base(obs, False)
        return self._observe(obs, info["time"]), float(reward) + rate + size, terminated, truncated, info


#: The classical controllers a residual agent can act on: cheap for any target (the
#: optimal-control ones solve a plan per slew, see controllers.optimal).
BASES = ("composite", "zvd", "zv", "fl", "pd", "time_optimal")


def make_residual_env(residual_bound: float = 0.25, render_mode=None, base: str = "composite",
                      action_rate_weight: float = 0.0, observe_base: bool = False, residual_weight: float = 0.0,
                      **kwargs) -> gym.Env:
    """Entry point of FlexArmResidual-v0: the agent's action corrects ``base``'s torque
    (a classical controller's name, default composite control), with the smoothness term
    ``action_rate_weight``, the residual's cost ``residual_weight`` and the base in the
    observation with ``observe_base``
    (:class:`ResidualComposite`); kwargs go to FlexArmEnv."""
    if base not in BASES:
        raise ValueError(f"base must be one of {', '.join(BASES)}, got {base!r}")
    return ResidualComposite(FlexArmEnv(render_mode=render_mode, **kwargs), residual_bound, controller=base,
                             action_rate_weight=action_rate_weight, observe_base=observe_base,
                             residual_weight=residual_weight)


def register() -> None:
    if RESIDUAL_ID not in gym.registry:
        steps = gym.spec("FlexArm-v0").max_episode_steps
        gym.register(id=RESIDUAL_ID, entry_point="agents.residual:make_residual_env", max_episode_steps=steps)
